"""``X-Request-ID``: every response carries one, and every log line of its request.

The client's id is kept when it is well formed (WELL_FORMED: 1 to 128 characters of letters,
digits and ``._:-``, which covers UUIDs and most tracing ids); otherwise, or when there is none,
the service makes one (32 hex digits). The id lives in a context variable for the time of the
request, where ``api.logs`` and the problem details of 5xx answers read it.
"""

from __future__ import annotations

import re
import uuid
from contextvars import ContextVar

from starlette.datastructures import MutableHeaders
from starlette.types import ASGIApp, Message, Receive, Scope, Send

__all__ = ["HEADER", "WELL_FORMED", "RequestId", "current_request_id"]

HEADER = "X-Request-ID"
WELL_FORMED = re.compile(r"[A-Za-z0-9._:-]{1,128}")

_request_id: ContextVar[str | None] = ContextVar("spm_request_id", default=None)


def current_request_id() -> str | None:
    """The id of the request being answered, None outside one."""
    return _request_id.get()


def _chosen(scope: Scope) -> str:
    for name, value in scope.get("headers", ()):
        if name.lower() == b"x-request-id":
            candidate = value.decode("latin-1").strip()
            if WELL_FORMED.fullmatch(candidate):
                return candidate
            break
    return uuid.uuid4().hex


class RequestId:
    """ASGI middleware: choose the request's id, expose it, add it to the response."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        request_id = _chosen(scope)
        token = _request_id.set(request_id)

        async def send_with_id(message: Message) -> None:
            if message["type"] == "http.response.start":
                MutableHeaders(scope=message)[HEADER] = request_id
            await send(message)

        try:
            await self.app(scope, receive, send_with_id)
        finally:
            _request_id.reset(token)
