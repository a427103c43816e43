"""``python -m benchmarks.paper``: see its ``run`` module."""
