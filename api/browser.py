"""What browsers may do with the service: a Content-Security-Policy on the playground, no MIME
sniffing anywhere, and CORS only for the origins the operator names.

``SecurityHeaders`` (ASGI middleware) adds ``X-Content-Type-Options: nosniff`` to every answer,
and to the playground's (``/``, ``/static/``, ``/playground/``) the policy PLAYGROUND_CSP: scripts,
styles, images and connections (``fetch``, the ``/v1/stream`` WebSocket) from this origin only,
no inline script, no plugin, not framed by any page. The one allowance is ``style-src-attr
'unsafe-inline'``: the page sets colours through ``style`` attributes in markup it builds (the
map's legend), which is not script. ``/docs`` and ``/redoc`` (Swagger UI and ReDoc run inline
scripts) get no policy.

``add_cors(app, origins)``: CORS stays closed (no ``Access-Control-Allow-Origin`` on any answer,
so a page of another origin cannot read one) unless ``SPM_CORS_ORIGINS`` names origins; then
Starlette's CORSMiddleware answers their preflights and lets them send the API's methods and
headers (``Authorization`` included) and read the headers CORS_EXPOSED. No credentials mode
(cookies): the service has none; the token goes in the ``Authorization`` header.
"""

from __future__ import annotations

from collections.abc import Sequence

from fastapi import FastAPI
from starlette.datastructures import MutableHeaders
from starlette.middleware.cors import CORSMiddleware
from starlette.types import ASGIApp, Message, Receive, Scope, Send

__all__ = [
    "CORS_EXPOSED",
    "PLAYGROUND_CSP",
    "PLAYGROUND_PREFIXES",
    "SecurityHeaders",
    "add_cors",
]

PLAYGROUND_CSP = "; ".join(
    (
        "default-src 'self'",
        "script-src 'self'",
        "style-src 'self'",
        "style-src-attr 'unsafe-inline'",
        "img-src 'self' data:",
        "connect-src 'self'",
        "object-src 'none'",
        "frame-ancestors 'none'",
        "base-uri 'none'",
        "form-action 'self'",
    )
)
PLAYGROUND_PREFIXES = ("/static/", "/playground/")  # besides the page itself, "/"
CORS_METHODS = ("GET", "POST")
CORS_HEADERS = ("Authorization", "Content-Type", "Accept", "X-Request-ID")
# what a page of an allowed origin may read of an answer, besides the CORS-safelisted headers
CORS_EXPOSED = (
    "X-Request-ID",
    "X-Plan-Cache",
    "X-Plan-Fallback",
    "Angle-Unit",
    "Retry-After",
    "WWW-Authenticate",
    "Content-Disposition",
)
CORS_MAX_AGE = 600  # [s] a browser may keep a preflight's answer


def _is_playground(path: str) -> bool:
    return path == "/" or path.startswith(PLAYGROUND_PREFIXES)


class SecurityHeaders:
    """ASGI middleware: nosniff on every HTTP answer, PLAYGROUND_CSP on the playground's."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        playground = _is_playground(scope["path"])

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = MutableHeaders(scope=message)
                headers["X-Content-Type-Options"] = "nosniff"
                if playground:
                    headers["Content-Security-Policy"] = PLAYGROUND_CSP
            await send(message)

        await self.app(scope, receive, send_with_headers)


def add_cors(app: FastAPI, origins: Sequence[str]) -> None:
    """Open CORS to ``origins`` (none: add nothing, CORS stays closed)."""
    if not origins:
        return
    app.add_middleware(
        CORSMiddleware,
        allow_origins=list(origins),
        allow_methods=list(CORS_METHODS),
        allow_headers=list(CORS_HEADERS),
        expose_headers=list(CORS_EXPOSED),
        max_age=CORS_MAX_AGE,
    )
