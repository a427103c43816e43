"""One module per planning method: toppra, socp, collocation, ruckig (see planner.planning)."""

__all__: list[str] = []
