"""One module per planning method: toppra, socp, collocation, ruckig (see planner.plan)."""

__all__: list[str] = []
