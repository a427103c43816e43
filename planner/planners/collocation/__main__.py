"""``python -m planner.planners.collocation``: compile the default model's point functions into
the cache (``warmup.compile_points``), once, as the Docker image's build does."""

from planner.planners.collocation.warmup import compile_points

compile_points()
