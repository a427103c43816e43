"""``python -m benchmarks.planners``: see its ``run`` module."""
