"""``python -m planner.planners.collocation``: compile the default model's point functions into
the cache (``warmup.compile_points``), once, as the Docker image's build does."""

from planner.planners.collocation.warmup import compile_points

__all__: list[str] = []

compile_points()
