"""Access control: with a token set (``SPM_API_TOKEN`` or ``SPM_API_TOKEN_FILE``), the API asks
for it.

``BearerToken`` (ASGI middleware) lets a request to a route of the API (``/v1`` and below,
api.client.is_api: HTTP and the ``/v1/stream`` WebSocket handshake), and to ``/metrics`` unless
it is public (``SPM_METRICS_PUBLIC``), through only with ``Authorization: Bearer <token>``. The
token is compared in constant time (``hmac.compare_digest``), so the time of a refusal says
nothing about how much of a guess was right. Anything else is refused with 401, an
``unauthorized`` problem and ``WWW-Authenticate: Bearer`` (RFC 6750: ``error="invalid_token"``
when a token was sent and is wrong); a WebSocket handshake gets the same 401 (api.problems.refuse).

Left open: the probes (``/healthz``, ``/readyz``), the playground page (``/``) and its files
(``/static/``, ``/playground/``), the API's documentation (``/docs``, ``/redoc``,
``/openapi.json``). The playground's own calls go to ``/v1`` and need the token: it works on a
service without one, or behind a proxy that adds the header (docs/operations.md). A browser's
CORS preflight (``OPTIONS`` with ``Access-Control-Request-Method``) carries no credentials; it is
answered by api.browser's CORS middleware, outside this one.
"""

from __future__ import annotations

import hmac

from starlette.types import ASGIApp, Receive, Scope, Send

from api.client import is_api
from api.problems import UNAUTHORIZED, problem_response, refuse

__all__ = ["METRICS_PATH", "REALM", "BearerToken", "presented_token"]

METRICS_PATH = "/metrics"
REALM = "spm-planner"  # the realm of WWW-Authenticate


def presented_token(scope: Scope) -> str | None:
    """The token of the request's ``Authorization: Bearer <token>`` header, None without one
    (the scheme's case does not matter, RFC 7235)."""
    for name, value in scope.get("headers", ()):
        if name.lower() == b"authorization":
            scheme, _, token = value.decode("latin-1").strip().partition(" ")
            if scheme.lower() == "bearer" and token.strip():
                return token.strip()
            return None
    return None


class BearerToken:
    """Refuse requests to the API (and to /metrics unless ``metrics_public``) without the
    bearer ``token``."""

    def __init__(self, app: ASGIApp, token: str, metrics_public: bool = True) -> None:
        if not token:
            raise ValueError("the API token must not be empty")
        self.app = app
        self._token = token.encode()
        self.metrics_public = metrics_public

    def guards(self, path: str) -> bool:
        """Whether ``path`` needs the token."""
        return is_api(path) or (path == METRICS_PATH and not self.metrics_public)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket") or not self.guards(scope["path"]):
            await self.app(scope, receive, send)
            return
        presented = presented_token(scope)
        # the header's own bytes (read as latin-1) against the token's UTF-8 bytes
        if presented is not None and hmac.compare_digest(presented.encode("latin-1"), self._token):
            await self.app(scope, receive, send)
            return
        if presented is None:
            detail = f"{scope['path']} needs the header Authorization: Bearer <token>"
            challenge = f'Bearer realm="{REALM}"'
        else:
            detail = f"the bearer token sent to {scope['path']} is not the service's"
            challenge = f'Bearer realm="{REALM}", error="invalid_token"'
        response = problem_response(
            UNAUTHORIZED.status,
            UNAUTHORIZED.title,
            detail,
            UNAUTHORIZED.uri,
            {"field": None, "index": None},
            headers={"WWW-Authenticate": challenge},
        )
        await refuse(scope, receive, send, response)
