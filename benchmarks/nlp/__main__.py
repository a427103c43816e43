from benchmarks.nlp.solvers import main

raise SystemExit(main())
