"""Access control: with a token set (``SPM_API_TOKEN`` or ``SPM_API_TOKEN_FILE``), the API asks
for it.

``BearerToken`` (ASGI middleware) lets a request to a route of the API (``/v1`` and below,
api.client.is_api: HTTP and the ``/v1/stream`` WebSocket handshake), and to ``/metrics`` unless
it is public (``SPM_METRICS_PUBLIC``), through only with ``Authorization: Bearer <token>``. The
token is compared in constant time (``hmac.compare_digest``), so the time of a refusal says
nothing about how much of a guess was right. Anything else is refused with 401, an
``unauthorized`` problem and ``WWW-Authenticate: Bearer`` (RFC 6750: ``error="invalid_token"``
when a token was sent and is wrong); a WebSocket handshake gets the same 401 (api.problems.refuse).

A browser cannot set ``Authorization`` on a WebSocket, so the ``/v1/stream`` handshake (a
``websocket`` scope; HTTP requests never) may carry the token as a subprotocol instead:
``Sec-WebSocket-Protocol: spm-planner, bearer.<token as base64url, unpadded>`` (STREAM_PROTOCOL
and BEARER_PROTOCOL; ``new WebSocket(url, ["spm-planner", "bearer." + ...])``, as Kubernetes'
API server takes its ``base64url.bearer.authorization.k8s.io.`` protocol). base64url keeps any
token within the characters a subprotocol may have. The stream accepts with ``spm-planner``
(``accepted_protocol``), never echoing the token's protocol; a browser refuses a handshake
whose answer names none of the protocols it offered. Unlike a ``token`` query parameter, the
subprotocol is not written to access logs or a browser's history. It is compared in constant
time as the header is; the header wins when both are sent.

Left open: the probes (``/healthz``, ``/readyz``), the playground page (``/``) and its files
(``/static/``, ``/playground/``), the API's documentation (``/docs``, ``/redoc``,
``/openapi.json``). The playground's own calls go to ``/v1`` and need the token: it works on a
service without one, or behind a proxy that adds the header (docs/operations.md). A browser's
CORS preflight (``OPTIONS`` with ``Access-Control-Request-Method``) carries no credentials; it is
answered by api.browser's CORS middleware, outside this one.
"""

from __future__ import annotations

import base64
import binascii
import hmac
from collections.abc import Collection, Iterable

from starlette.types import ASGIApp, Receive, Scope, Send

from api.client import is_api
from api.problems import UNAUTHORIZED, problem_response, refuse

__all__ = [
    "BEARER_PROTOCOL",
    "METRICS_PATH",
    "REALM",
    "STREAM_PROTOCOL",
    "BearerToken",
    "accepted_protocol",
    "presented_token",
    "protocol_token",
]

METRICS_PATH = "/metrics"
REALM = "spm-planner"  # the realm of WWW-Authenticate
STREAM_PROTOCOL = "spm-planner"  # the subprotocol /v1/stream accepts, offered with the token's
BEARER_PROTOCOL = "bearer."  # + the token as unpadded base64url: a subprotocol carrying it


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


def protocol_token(subprotocols: Iterable[str]) -> bytes | None:
    """The token of the first BEARER_PROTOCOL subprotocol offered, as bytes; None without one.
    Not base64url: ``b""`` (no token is empty, so it is wrong)."""
    for protocol in subprotocols:
        if protocol.startswith(BEARER_PROTOCOL):
            encoded = protocol.removeprefix(BEARER_PROTOCOL)
            try:
                return base64.urlsafe_b64decode(encoded + "=" * (-len(encoded) % 4))
            except (binascii.Error, ValueError):
                return b""
    return None


def accepted_protocol(subprotocols: Collection[str]) -> str | None:
    """The subprotocol a /v1/stream handshake is accepted with: STREAM_PROTOCOL when offered
    (a browser that sent its token as a subprotocol needs one named back), else none."""
    return STREAM_PROTOCOL if STREAM_PROTOCOL in subprotocols else None


def _presented(scope: Scope) -> bytes | None:
    """The token a request presents, as bytes: its Authorization header's (read as latin-1),
    else, on a WebSocket handshake, its BEARER_PROTOCOL subprotocol's."""
    header = presented_token(scope)
    if header is not None:
        return header.encode("latin-1")
    if scope["type"] == "websocket":
        return protocol_token(scope.get("subprotocols", ()))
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
        presented = _presented(scope)
        # the header's own bytes, or the subprotocol's decoded ones, against the token's UTF-8
        if presented is not None and hmac.compare_digest(presented, self._token):
            await self.app(scope, receive, send)
            return
        if presented is None:
            detail = f"{scope['path']} needs the header Authorization: Bearer <token>"
            if scope["type"] == "websocket":
                detail += (
                    f" (from a browser: the subprotocols {STREAM_PROTOCOL} and "
                    f"{BEARER_PROTOCOL}<the token as unpadded base64url>)"
                )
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
