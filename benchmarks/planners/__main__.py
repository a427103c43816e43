from benchmarks.planners.run import main

raise SystemExit(main())
