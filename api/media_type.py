"""ASGI middleware: a request body must be declared as JSON, else 415 naming what to send.

Every route of the service that takes a body takes JSON. A ``POST``, ``PUT`` or ``PATCH`` with a
body (a non-zero ``Content-Length``, or chunked) whose ``Content-Type`` is missing or is not
``application/json`` (nor a ``+json`` type; parameters such as ``charset`` are ignored) is
answered 415 ``unsupported-media-type`` with ``Accept-Post: application/json`` (RFC 9110,
15.5.16), before the body is read, instead of a schema error about a string that is not an
object.
"""

from __future__ import annotations

from starlette.types import ASGIApp, Receive, Scope, Send

__all__ = ["JSON_MEDIA_TYPE", "RequireJson", "is_json"]

JSON_MEDIA_TYPE = "application/json"
BODY_METHODS = frozenset({"POST", "PUT", "PATCH"})


def is_json(content_type: str) -> bool:
    """Whether a Content-Type value names JSON: application/json or application/*+json."""
    media = content_type.split(";", 1)[0].strip().lower()
    structured = media.startswith("application/") and media.endswith("+json")
    return media == JSON_MEDIA_TYPE or structured


class RequireJson:
    """Answer 415 to a body that is not declared as JSON (see the module's docstring)."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] not in BODY_METHODS:
            await self.app(scope, receive, send)
            return
        headers = {
            name.decode("latin-1").lower(): value.decode("latin-1")
            for name, value in scope["headers"]
        }
        length = headers.get("content-length", "").strip()
        has_body = "transfer-encoding" in headers or (length.isdigit() and int(length) > 0)
        content_type = headers.get("content-type", "")
        if not has_body or is_json(content_type):
            await self.app(scope, receive, send)
            return
        # here, not at the top: the CLI imports JSON_MEDIA_TYPE without the service's handlers
        from api.problems import UNSUPPORTED_MEDIA_TYPE, problem_response

        declared = f"Content-Type {content_type!r}" if content_type else "no Content-Type"
        response = problem_response(
            UNSUPPORTED_MEDIA_TYPE.status,
            UNSUPPORTED_MEDIA_TYPE.title,
            f"the request body is sent with {declared}: send it as JSON, with "
            f"Content-Type: {JSON_MEDIA_TYPE}",
            UNSUPPORTED_MEDIA_TYPE.uri,
            {"field": None, "index": None, "accept": JSON_MEDIA_TYPE},
            headers={"Accept-Post": JSON_MEDIA_TYPE},
        )
        await response(scope, receive, send)
