"""The cap on plans in flight per client (``SPM_CLIENT_MAX_INFLIGHT``).

``ClientPlans(cap).hold(client)`` counts one plan of ``client`` (its address, api.client) for
the block, and raises ``TooManyPlans`` (429 too-many-plans, with Retry-After) when the client
already has ``cap`` plans being answered: one client sending many expensive plans at once then
cannot hold every solver process and the queue while other clients wait. A cap of 0, or an
unknown client (a plan from outside a request), counts nothing. It lives in the server process,
on its event loop, with the service (api.plan.service); every ``POST /v1/plan`` and every frame
of ``/v1/stream`` (one plan at a time per session) is a plan.
"""

from __future__ import annotations

import contextlib
from collections import Counter
from collections.abc import Iterator

__all__ = ["ClientPlans", "TooManyPlans"]


class TooManyPlans(Exception):
    """The client already has as many plans in flight as it may."""


class ClientPlans:
    """Plans in flight by client address, at most ``cap`` each (0: no cap)."""

    def __init__(self, cap: int) -> None:
        self.cap = cap
        self.in_flight: Counter[str] = Counter()

    @contextlib.contextmanager
    def hold(self, client: str | None) -> Iterator[None]:
        """Count one plan of ``client`` for the block; TooManyPlans past the cap."""
        if self.cap <= 0 or client is None:
            yield
            return
        if self.in_flight[client] >= self.cap:
            raise TooManyPlans(
                f"this client ({client}) already has {self.in_flight[client]} plans in flight, "
                f"the most one client may have at once (SPM_CLIENT_MAX_INFLIGHT)"
            )
        self.in_flight[client] += 1
        try:
            yield
        finally:
            self.in_flight[client] -= 1
            if self.in_flight[client] <= 0:
                del self.in_flight[client]
