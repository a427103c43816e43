from benchmarks.simulate.run import main

raise SystemExit(main())
