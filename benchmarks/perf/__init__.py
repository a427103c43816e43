"""``python -m benchmarks.perf``: see its ``run`` module."""
