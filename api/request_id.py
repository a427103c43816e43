"""``X-Request-ID``: every response carries one, and every log line of its request.

The client's id is kept when it is well formed (WELL_FORMED: 1 to 128 characters of letters,
digits and ``._:-``, which covers UUIDs and most tracing ids); otherwise, or when there is none,
the service makes one (32 hex digits). The id lives in a context variable for the time of the
request, where ``api.logs`` and the problem details of 5xx answers read it. An exception that
no handler took (a bug: a 500) is answered here, by ``on_error``, while the id is still set, so
that the 500 carries it too (Starlette's own last-resort handler runs outside this middleware).
"""

from __future__ import annotations

import re
import uuid
from collections.abc import Awaitable, Callable
from contextvars import ContextVar
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from starlette.requests import Request
    from starlette.responses import Response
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

    def __init__(
        self,
        app: ASGIApp,
        on_error: Callable[[Request, Exception], Awaitable[Response]] | None = None,
    ) -> None:
        self.app = app
        self.on_error = on_error

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        # starlette's here, not at the top: api.logs reads the id, and api.settings imports
        # api.logs into processes that serve nothing (a CLI plan: 40 ms of it)
        from starlette.datastructures import MutableHeaders
        from starlette.requests import Request

        request_id = _chosen(scope)
        token = _request_id.set(request_id)
        started = False

        async def send_with_id(message: Message) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
                MutableHeaders(scope=message)[HEADER] = request_id
            await send(message)

        try:
            await self.app(scope, receive, send_with_id)
        except Exception as exc:
            if started or self.on_error is None:
                raise
            response = await self.on_error(Request(scope), exc)
            await response(scope, receive, send_with_id)
        finally:
            _request_id.reset(token)
