"""``python -m benchmarks.nlp``: the NLP solvers CasADi ships, compared on collocation (see
its ``solvers`` module)."""
