from benchmarks.replan.run import main

raise SystemExit(main())
