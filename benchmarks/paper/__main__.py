from benchmarks.paper.run import main

raise SystemExit(main())
