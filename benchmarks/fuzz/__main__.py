from benchmarks.fuzz.run import main

raise SystemExit(main())
