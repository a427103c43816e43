"""``python -m benchmarks.simulate``: see its ``run`` module."""
