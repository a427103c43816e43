"""ASGI middleware that refuses request bodies over a size limit with 413, before parsing.

It checks the declared ``Content-Length`` first, then counts the bytes actually received (a
chunked body declares none, and a client may under-declare), and hands the application a body
it has read whole. The application therefore never parses more than ``max_body_bytes``.

The 413 does not ask to close the connection: uvicorn then reads and drops the rest of the body,
so a client still sending it gets the 413 instead of a reset connection.
"""

from __future__ import annotations

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from api.problems import BODY_TOO_LARGE, problem_response

__all__ = ["BodySizeLimit"]


class BodySizeLimit:
    """Refuse HTTP requests whose body exceeds ``max_body_bytes`` [B]."""

    def __init__(self, app: ASGIApp, max_body_bytes: int) -> None:
        self.app = app
        self.max_body_bytes = max_body_bytes

    async def _refuse(self, scope: Scope, receive: Receive, send: Send, size: str) -> None:
        response = problem_response(
            BODY_TOO_LARGE.status,
            BODY_TOO_LARGE.title,
            f"the request body ({size}) exceeds the limit of {self.max_body_bytes} bytes",
            BODY_TOO_LARGE.uri,
            {"max_body_bytes": self.max_body_bytes},
        )
        await response(scope, receive, send)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        for name, value in scope.get("headers", ()):
            if name.lower() == b"content-length":
                declared = value.decode("latin-1").strip()
                if declared.isdigit() and int(declared) > self.max_body_bytes:
                    await self._refuse(scope, receive, send, f"Content-Length {declared} bytes")
                    return
        chunks: list[bytes] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] != "http.request":  # the client went away
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.max_body_bytes:
                await self._refuse(scope, receive, send, f"more than {self.max_body_bytes} bytes")
                return
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)
