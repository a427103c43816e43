"""Who sent a request, and whether it asks the API: what the access rules key on.

``client_address(scope, trusted_proxies)`` is the address a request is counted under (by the
rate limit, api.rate_limit, and the cap on plans in flight, api.plan.service): the peer of the
connection (``scope["client"]``), unless ``trusted_proxies`` (``SPM_TRUSTED_PROXIES``) says that
many proxies stand in front, each appending the address it received the request from to
``X-Forwarded-For``; then it is the address the outermost trusted proxy saw. What a client
writes into ``X-Forwarded-For`` itself is never believed: with one trusted proxy, a forged
``X-Forwarded-For: 1.2.3.4`` arrives as ``1.2.3.4, <client>`` and ``<client>`` is taken.

``ClientAddress`` (ASGI middleware) puts it, for the time of the request or WebSocket session,
where ``current_client()`` reads it.

``is_api(path)``: the routes the token guards and the rate limit counts, ``/v1`` and below.
"""

from __future__ import annotations

from contextvars import ContextVar

from starlette.types import ASGIApp, Receive, Scope, Send

__all__ = [
    "API_PREFIX",
    "UNKNOWN_CLIENT",
    "ClientAddress",
    "client_address",
    "current_client",
    "is_api",
]

API_PREFIX = "/v1"
UNKNOWN_CLIENT = "unknown"  # a connection without a peer address (a Unix socket)

_client: ContextVar[str | None] = ContextVar("spm_client", default=None)


def is_api(path: str) -> bool:
    """Whether ``path`` is a route of the API (``/v1`` and below)."""
    return path == API_PREFIX or path.startswith(API_PREFIX + "/")


def _forwarded_for(scope: Scope) -> list[str]:
    """The addresses of every ``X-Forwarded-For`` header, in order."""
    addresses: list[str] = []
    for name, value in scope.get("headers", ()):
        if name.lower() == b"x-forwarded-for":
            addresses += [a.strip() for a in value.decode("latin-1").split(",") if a.strip()]
    return addresses


def client_address(scope: Scope, trusted_proxies: int = 0) -> str:
    """The address ``scope``'s request is counted under (see the module's docstring)."""
    peer = scope.get("client")
    address = str(peer[0]) if peer else UNKNOWN_CLIENT
    if trusted_proxies <= 0:
        return address
    hops = [*_forwarded_for(scope), address]
    # hops[-1] is the nearest proxy, hops[-1 - k] what the k-th trusted proxy received from
    return hops[max(0, len(hops) - 1 - trusted_proxies)]


def current_client() -> str | None:
    """The address of the request being answered (set by ``ClientAddress``), None outside one."""
    return _client.get()


class ClientAddress:
    """ASGI middleware: make the request's ``client_address`` the ``current_client()``."""

    def __init__(self, app: ASGIApp, trusted_proxies: int = 0) -> None:
        self.app = app
        self.trusted_proxies = trusted_proxies

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        token = _client.set(client_address(scope, self.trusted_proxies))
        try:
            await self.app(scope, receive, send)
        finally:
            _client.reset(token)
