"""``python -m benchmarks.replan``: see its ``run`` module."""
