"""406 for an ``Accept`` header that a route cannot serve, on every route.

``acceptable`` is a dependency of every route of the service (api.routes): a request whose
``Accept`` header gives none of the media types its route answers a quality above 0 (RFC 9110,
section 12.5.1, with api.plan.formats' ``quality``) is answered 406, an
``application/problem+json`` naming what the route serves, instead of a body the client said it
cannot take. A missing or empty ``Accept``, ``*/*`` and any range that covers a served type are
served as before. The check runs before the body is validated.

What a route serves (``served``) is read from the route itself: the media type of its response
class (JSON, unless it says otherwise), the media types of its documented 200 response, and
those it also answers by content negotiation (NEGOTIATED, by operation id: ``POST /v1/plan``
answers CSV, PNG and MCAP, ``POST /v1/workspace`` PNG, to an ``Accept`` that prefers them). A
route whose response class names no media type and that documents none (``/metrics``) is not
checked.
"""

from __future__ import annotations

from fastapi.datastructures import DefaultPlaceholder
from fastapi.routing import APIRoute
from starlette.exceptions import HTTPException
from starlette.requests import HTTPConnection

from api.plan.formats import FORMATS, quality
from api.plan.render import PNG_MEDIA_TYPE

__all__ = ["NEGOTIATED", "NOT_ACCEPTABLE", "OCTET_STREAM", "acceptable", "served"]

NOT_ACCEPTABLE = 406
# What a binary body is too: every binary operation also lists it, so that clients generated
# from the schema (openapi-python-client) read its body as bytes.
OCTET_STREAM = "application/octet-stream"
# Media types an operation answers by content negotiation besides those its OpenAPI operation
# describes (a generated client calls the operation of each format instead: plan_csv, ...).
NEGOTIATED: dict[str, tuple[str, ...]] = {
    "plan": tuple(f.media_type.split(";")[0] for f in FORMATS.values() if f.negotiable),
    "workspace": (PNG_MEDIA_TYPE,),
}


def served(route: APIRoute) -> tuple[str, ...]:
    """The media types ``route`` answers a successful request with, in order, no parameters."""
    response_class = route.response_class
    if isinstance(response_class, DefaultPlaceholder):
        response_class = response_class.value
    own: str | None = getattr(response_class, "media_type", None)
    ok = route.responses.get(200, route.responses.get("200", {}))
    content = ok.get("content", {}) if isinstance(ok, dict) else {}
    types = ([] if own is None else [own]) + list(content)
    types += NEGOTIATED.get(route.operation_id or "", ())
    return tuple(dict.fromkeys(t.split(";")[0].strip() for t in types))


async def acceptable(connection: HTTPConnection) -> None:
    """Refuse (406) a request whose Accept header takes none of its route's media types."""
    if connection.scope["type"] != "http":
        return
    accept = connection.headers.get("accept", "").strip()
    route = connection.scope.get("route")
    if not accept or not isinstance(route, APIRoute):
        return
    types = served(route)
    if not types or any(quality(accept, media_type) > 0 for media_type in types):
        return
    raise HTTPException(
        NOT_ACCEPTABLE,
        f"{route.path} answers {', '.join(types)}; the Accept header {accept!r} takes none of "
        "them: accept one (or */*), or leave Accept out",
    )
