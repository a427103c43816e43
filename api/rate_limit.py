"""The rate limit: ``SPM_RATE_LIMIT`` requests per second to the API per client address.

One token bucket per client address (api.client.client_address: the connection's peer, or what
``SPM_TRUSTED_PROXIES`` trusted proxies say): it holds at most ``burst`` tokens
(``SPM_RATE_BURST``, by default 2 s of the rate), refills at ``rate`` tokens per second, and
each request to the API (``/v1`` and below, a ``/v1/stream`` handshake included) takes one, and
so does each frame of a ``/v1/stream`` session (a plan request, api.routes.stream). A request
that finds less than one token is refused with 429, a ``rate-limited`` problem (``rate_limited``)
and ``Retry-After``: the whole seconds, rounded up, until a token is there, also the problem's
``retry_after`` member; a frame is answered ``{"id", "status": 429, "problem"}`` with the same
problem, and its session goes on. The probes, ``/metrics``, the playground and the documentation
are not counted.

``RateLimit`` (ASGI middleware) sits outside api.access: a request with a wrong token costs a
token too, so guessing is as slow as asking. The app holds one ``TokenBuckets`` (its state's
``rate_limit``, None without a limit) that the middleware and the stream's sessions share. The
buckets live in the server process (with ``uvicorn --workers N`` each process has its own: the
limit is then N times the rate). Memory is bounded: past MAX_TRACKED_CLIENTS addresses, the full
buckets (clients idle long enough) are forgotten, then the least recently seen.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

from fastapi.responses import JSONResponse
from starlette.types import ASGIApp, Receive, Scope, Send

from api.client import client_address, is_api
from api.problems import PROBLEM_MEDIA_TYPE, RATE_LIMITED, problem_body, refuse

__all__ = ["MAX_TRACKED_CLIENTS", "RateLimit", "TokenBuckets", "rate_limited"]

MAX_TRACKED_CLIENTS = 65_536  # [-] client buckets kept at most (~200 B each)


class TokenBuckets:
    """A bucket of ``burst`` tokens per client, refilled at ``rate`` [1/s]."""

    def __init__(
        self,
        rate: float,
        burst: float,
        clock: Callable[[], float] = time.monotonic,
        max_clients: int = MAX_TRACKED_CLIENTS,
    ) -> None:
        if not (rate > 0 and burst >= 1):
            raise ValueError(f"a rate limit needs rate > 0 and burst >= 1, got {rate}, {burst}")
        self.rate = rate  # [1/s]
        self.burst = burst  # [-]
        self.clock = clock  # [s], monotonic
        self.max_clients = max_clients
        self._buckets: OrderedDict[str, tuple[float, float]] = OrderedDict()  # (tokens, at [s])

    def __len__(self) -> int:
        return len(self._buckets)

    def take(self, client: str) -> float:
        """Take one token of ``client``'s bucket: 0 if there was one, else the wait [s] until
        there is (nothing is taken then)."""
        now = self.clock()
        tokens, at = self._buckets.pop(client, (self.burst, now))
        tokens = min(self.burst, tokens + (now - at) * self.rate)
        wait = 0.0 if tokens >= 1.0 else (1.0 - tokens) / self.rate
        self._buckets[client] = (tokens - 1.0 if wait == 0.0 else tokens, now)  # most recent last
        if len(self._buckets) > self.max_clients:
            self._forget(now)
        return wait

    def _forget(self, now: float) -> None:
        """Drop the full buckets (a full bucket is what a new client gets), then the least
        recently seen, down to ``max_clients``."""
        for client, (tokens, at) in list(self._buckets.items()):
            if tokens + (now - at) * self.rate >= self.burst:
                del self._buckets[client]
        while len(self._buckets) > self.max_clients:
            self._buckets.popitem(last=False)


def rate_limited(buckets: TokenBuckets, client: str, wait: float) -> dict[str, Any]:
    """The problem of a request or stream frame of ``client`` that found no token, ``wait``
    [s] before one is there: ``retry_after`` [s] is that wait in whole seconds, rounded up
    (what an HTTP answer's Retry-After says)."""
    retry_after = max(1, math.ceil(wait))
    detail = (
        f"this client ({client}) sent more than {buckets.rate:g} requests per second (a burst "
        f"of {buckets.burst:g}): try again in {retry_after} s"
    )
    extensions = {"field": None, "index": None, "rate_limit": buckets.rate}
    extensions["retry_after"] = retry_after
    return problem_body(
        RATE_LIMITED.status, RATE_LIMITED.title, detail, RATE_LIMITED.uri, extensions
    )


class RateLimit:
    """ASGI middleware: at most ``buckets.rate`` requests per second to the API per client
    address."""

    def __init__(self, app: ASGIApp, buckets: TokenBuckets, trusted_proxies: int = 0) -> None:
        self.app = app
        self.buckets = buckets
        self.trusted_proxies = trusted_proxies

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket") or not is_api(scope["path"]):
            await self.app(scope, receive, send)
            return
        client = client_address(scope, self.trusted_proxies)
        wait = self.buckets.take(client)
        if wait == 0.0:
            await self.app(scope, receive, send)
            return
        problem = rate_limited(self.buckets, client, wait)
        headers = {"Retry-After": str(problem["retry_after"])}
        response = JSONResponse(
            problem, status_code=problem["status"], media_type=PROBLEM_MEDIA_TYPE, headers=headers
        )
        await refuse(scope, receive, send, response)
