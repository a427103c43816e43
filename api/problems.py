"""Errors as RFC 9457 problem details (``application/problem+json``), in one place.

Every error response of the service has the members ``type``, ``title``, ``status`` and
``detail``; one about the request's content adds ``field`` (the input it is about, dotted for
nested members, e.g. ``"orientations"`` or ``"mechanism.alpha1"``) and ``index`` (the row of that
input, or null), and a schema violation adds ``errors``, one entry per violation with its JSON
pointer (RFC 6901) into the request body.

Which status each error gets:

    planner.PlannerError
    ├── InvalidInput          422  invalid-input
    │   └── Unreachable       422  unreachable
    ├── Infeasible            422  infeasible
    └── SolverFailed          422  solver-failed
        └── SolverTimeout     422  time-limit      (the request's own time_limit ran out)
    api.plan.pool.PoolBusy         503  busy            (no solver process free in time)
    api.plan.pool.WorkerFailed     503  worker-failed   (its solver process died, twice)
    api.drain.Draining        503  draining        (the service is stopping)
    api.plan.clients.TooManyPlans  429  too-many-plans  (the client's cap of plans in flight)
    no or a wrong bearer token     401  unauthorized    (api.access)
    over the rate limit            429  rate-limited    (api.rate_limit)
    GET /readyz, not ready    503  starting or draining (api.routes.health)
    RequestValidationError    422  invalid-input   (the request does not match its schema)
    body over the limit       413  body-too-large  (api.body_limit)
    body not declared JSON    415  unsupported-media-type (api.media_type)
    HTTPException             its status, type about:blank (404, 405, 400 ...)
    anything else             500  about:blank     (a bug of the service; logged)

A 503 is only where waiting helps, and carries ``Retry-After`` (RETRY_AFTER seconds); so does a
429 (RETRY_AFTER_IN_FLIGHT, or the rate limit's own wait). Every 5xx
carries ``request_id`` (the response's X-Request-ID, on every log line of the request). Problem
types other than ``about:blank`` are tag URIs (RFC 4151): identifiers, not links.

``problem_of`` gives the problem of an exception as a dict: the handlers answer with it, and
``/v1/stream`` (api.routes.stream) sends it in a frame. ``refuse`` answers a problem from an ASGI
middleware, on HTTP or on a WebSocket handshake.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from http import HTTPStatus
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.responses import Response
from starlette.types import Receive, Scope, Send

from api.drain import Draining
from api.limits import RETRY_AFTER, RETRY_AFTER_IN_FLIGHT
from api.messages import in_unit, request_angle_unit
from api.plan.clients import TooManyPlans
from api.plan.pool import PoolBusy, WorkerFailed
from api.request_id import current_request_id
from api.schemas import AngleUnit
from planner.errors import (
    Infeasible,
    InvalidInput,
    PlannerError,
    SolverFailed,
    SolverTimeout,
    Unreachable,
)

__all__ = [
    "BODY_TOO_LARGE",
    "DRAINING",
    "FASTAPI_PARSE_ERROR",
    "INVALID_INPUT",
    "MAX_REPORTED_ERRORS",
    "PLAN_PROBLEM_RESPONSES",
    "PROBLEM_MEDIA_TYPE",
    "PROBLEM_RESPONSES",
    "RATE_LIMITED",
    "STARTING",
    "TOO_MANY_PLANS",
    "UNAUTHORIZED",
    "UNSUPPORTED_MEDIA_TYPE",
    "WEBSOCKET_POLICY_VIOLATION",
    "ProblemType",
    "add_problem_handlers",
    "internal_error_handler",
    "problem_body",
    "problem_of",
    "problem_response",
    "refuse",
    "status_of",
]

PROBLEM_MEDIA_TYPE = "application/problem+json"
TYPE_PREFIX = "tag:spm-planner,2026:problems/"
BLANK = "about:blank"

log = logging.getLogger(__name__)
MAX_REPORTED_ERRORS = 100  # schema violations listed in one problem; the count names the rest
FASTAPI_PARSE_ERROR = "There was an error parsing the body"  # its 400 for unreadable JSON
WEBSOCKET_POLICY_VIOLATION = 1008  # close code of a refused handshake (RFC 6455, 7.4.1)
DENIAL_EXTENSION = "websocket.http.response"  # ASGI: an HTTP answer to a WebSocket handshake


@dataclass(frozen=True)
class ProblemType:
    """One kind of problem: its type URI's last segment, HTTP status and short title."""

    slug: str
    status: int
    title: str

    @property
    def uri(self) -> str:
        return TYPE_PREFIX + self.slug


INVALID_INPUT = ProblemType("invalid-input", 422, "Invalid input")
UNREACHABLE = ProblemType("unreachable", 422, "Unreachable pose")
INFEASIBLE = ProblemType("infeasible", 422, "Infeasible motion")
SOLVER_FAILED = ProblemType("solver-failed", 422, "Solver failed")
TIME_LIMIT = ProblemType("time-limit", 422, "Time limit reached")
BUSY = ProblemType("busy", 503, "Service busy")
WORKER_FAILED = ProblemType("worker-failed", 503, "Solver process failed")
DRAINING = ProblemType("draining", 503, "Service stopping")
STARTING = ProblemType("starting", 503, "Service starting")  # GET /readyz before it is ready
BODY_TOO_LARGE = ProblemType("body-too-large", 413, "Content too large")
UNSUPPORTED_MEDIA_TYPE = ProblemType("unsupported-media-type", 415, "Unsupported media type")
UNAUTHORIZED = ProblemType("unauthorized", 401, "Unauthorized")  # api.access
RATE_LIMITED = ProblemType("rate-limited", 429, "Too many requests")  # api.rate_limit
TOO_MANY_PLANS = ProblemType("too-many-plans", 429, "Too many plans in flight")

# Most specific class first is not needed: the lookup walks each error's MRO.
_PLANNER_PROBLEMS: dict[type[PlannerError], ProblemType] = {
    PlannerError: INVALID_INPUT,
    InvalidInput: INVALID_INPUT,
    Unreachable: UNREACHABLE,
    Infeasible: INFEASIBLE,
    SolverFailed: SOLVER_FAILED,
    SolverTimeout: TIME_LIMIT,
}
# Errors of the service itself, each one kind (503 or 429: waiting helps).
_SERVICE_PROBLEMS: dict[type[Exception], ProblemType] = {
    PoolBusy: BUSY,
    WorkerFailed: WORKER_FAILED,
    Draining: DRAINING,
    TooManyPlans: TOO_MANY_PLANS,
}
_RETRY_AFTER = {503: RETRY_AFTER, 429: RETRY_AFTER_IN_FLIGHT}  # [s] by status, by default

_PROBLEM_REF = {"$ref": "#/components/schemas/Problem"}
# OpenAPI ``responses`` of every route that takes a body (main.py adds the Problem schema).
PROBLEM_RESPONSES: dict[int | str, dict[str, Any]] = {
    status: {"description": text, "content": {PROBLEM_MEDIA_TYPE: {"schema": _PROBLEM_REF}}}
    for status, text in (
        (400, "The request body cannot be read as JSON at all (not UTF-8, nested too deeply)"),
        (413, "The request body is larger than the documented limit"),
        (415, "The request body is not declared as JSON (send Content-Type: application/json)"),
        (422, "Invalid or unreachable input; `field` and `index` name it"),
    )
}
_RETRY_AFTER_HEADER = {
    "Retry-After": {
        "description": "[s] when to try again",
        "required": True,
        "schema": {"type": "integer"},
    }
}
# ... and of POST /v1/plan, which can also be infeasible, time out or find the service busy.
PLAN_PROBLEM_RESPONSES: dict[int | str, dict[str, Any]] = {
    **PROBLEM_RESPONSES,
    422: {
        "description": "Invalid, unreachable or infeasible input, or a solver that failed; "
        "`field` and `index` name the input (the binding limit of an infeasible plan)",
        "content": {PROBLEM_MEDIA_TYPE: {"schema": _PROBLEM_REF}},
    },
    503: {
        "description": "No solver process was free in time (busy), a solver process died "
        "twice (worker-failed), or the service is stopping (draining): try again later",
        "headers": _RETRY_AFTER_HEADER,
        "content": {PROBLEM_MEDIA_TYPE: {"schema": _PROBLEM_REF}},
    },
}


def problem_body(
    status: int,
    title: str,
    detail: str,
    type_uri: str = BLANK,
    extensions: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The members of a problem; ``extensions`` are added as top-level members."""
    body: dict[str, Any] = {"type": type_uri, "title": title, "status": status, "detail": detail}
    body.update(extensions or {})
    if status >= 500:
        body["request_id"] = current_request_id()
    return body


def problem_response(
    status: int,
    title: str,
    detail: str,
    type_uri: str = BLANK,
    extensions: Mapping[str, Any] | None = None,
    headers: Mapping[str, str] | None = None,
) -> JSONResponse:
    """A problem+json response; ``extensions`` are added as top-level members."""
    return _respond(problem_body(status, title, detail, type_uri, extensions), headers)


def _respond(problem: dict[str, Any], headers: Mapping[str, str] | None = None) -> JSONResponse:
    """``problem`` as a problem+json response; a 503 or 429 says when to retry (unless
    ``headers``)."""
    status = problem["status"]
    if headers is None and status in _RETRY_AFTER:
        headers = {"Retry-After": str(_RETRY_AFTER[status])}
    return JSONResponse(problem, status_code=status, media_type=PROBLEM_MEDIA_TYPE, headers=headers)


def _typed_problem(
    kind: ProblemType, detail: str, extensions: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    return problem_body(kind.status, kind.title, detail, kind.uri, extensions)


def _problem_type(exc: PlannerError) -> ProblemType:
    for cls in type(exc).__mro__:
        if cls in _PLANNER_PROBLEMS:
            return _PLANNER_PROBLEMS[cls]
    return INVALID_INPUT  # unreachable: PlannerError itself is in the table


def problem_of(exc: Exception, angle_unit: AngleUnit = "rad") -> dict[str, Any]:
    """The problem the handlers below answer ``exc`` with (api.routes.stream sends it in a
    frame); ``angle_unit``: the request's, that of a PlannerError's detail. A 404 or 405 says
    more in its handler, which knows the request's path and method."""
    if isinstance(exc, PlannerError):
        detail = in_unit(exc.message, angle_unit)  # one unit per response
        return _typed_problem(_problem_type(exc), detail, {"field": exc.field, "index": exc.index})
    for cls, kind in _SERVICE_PROBLEMS.items():
        if isinstance(exc, cls):
            detail = _SERVICE_DETAILS[kind].format(exc)
            return _typed_problem(kind, detail, {"field": None, "index": None})
    if isinstance(exc, RequestValidationError):
        return _validation_problem(exc)
    if isinstance(exc, StarletteHTTPException):
        return _http_problem(exc.status_code, str(exc.detail))
    return _internal_problem()


async def planner_error_handler(request: Request, exc: Exception) -> JSONResponse:
    """A library error: its kind's status, its message, field and index."""
    assert isinstance(exc, PlannerError)
    return _respond(problem_of(exc, request_angle_unit(request)))


def status_of(exc: Exception) -> int:
    """The HTTP status the handlers below answer ``exc`` with."""
    if isinstance(exc, PlannerError):
        return _problem_type(exc).status
    for cls, kind in _SERVICE_PROBLEMS.items():
        if isinstance(exc, cls):
            return kind.status
    if isinstance(exc, RequestValidationError):
        return INVALID_INPUT.status
    if isinstance(exc, StarletteHTTPException):
        return exc.status_code
    return 500


_SERVICE_DETAILS = {
    BUSY: "the service is busy: {}",
    WORKER_FAILED: "the plan's solver process died, and so did the fresh one it was run on "
    "again ({}); the plan is not at fault, try again later",
    DRAINING: "{}: send the plan to another replica, or again after the restart",
    TOO_MANY_PLANS: "{}: wait for one of them to be answered",
}


async def service_error_handler(request: Request, exc: Exception) -> JSONResponse:
    """The service cannot take the plan now (busy, its solver process died, stopping): 503."""
    return _respond(problem_of(exc))


def _pointer(parts: Sequence[str | int]) -> str:
    """RFC 6901 JSON pointer of a location."""
    return "".join("/" + str(p).replace("~", "~0").replace("/", "~1") for p in parts)


def _field_and_index(parts: Sequence[str | int]) -> tuple[str | None, int | None]:
    """``("orientations", 3, 0)`` -> ``("orientations", 3)``; ``("mechanism", "beta")`` ->
    ``("mechanism.beta", None)``: the named members, and the first list index."""
    names = [p for p in parts if isinstance(p, str)]
    index = next((p for p in parts if isinstance(p, int)), None)
    return (".".join(names) or None), index


def _where(loc: Sequence[str | int]) -> tuple[str | int, ...]:
    """A location without its leading ``"body"`` (or ``"query"``, ...)."""
    return tuple(loc[1:] if loc[:1] in (("body",), ("query",), ("path",), ("header",)) else loc)


def _issue(error: Mapping[str, Any]) -> dict[str, Any]:
    """One schema violation, JSON-safe (the offending input is left out: it may be NaN)."""
    loc = tuple(error.get("loc", ()))
    where = _where(loc)
    if error.get("type") == "json_invalid":
        position = where[0] if where and isinstance(where[0], int) else None
        reason = (error.get("ctx") or {}).get("error", "")
        return {
            "pointer": "",
            "position": position,
            "type": "json_invalid",
            "msg": f"request body is not valid JSON: {reason} at character {position}",
            "loc": list(loc),
        }
    return {
        "pointer": _pointer(where),
        "type": str(error.get("type", "")),
        "msg": str(error.get("msg", "")),
        "loc": list(loc),
    }


async def validation_error_handler(request: Request, exc: Exception) -> JSONResponse:
    """A request that does not match its schema: 422 with every violation listed."""
    assert isinstance(exc, RequestValidationError)
    return _respond(problem_of(exc))


def _validation_problem(exc: RequestValidationError) -> dict[str, Any]:
    errors = exc.errors()
    issues = [_issue(e) for e in errors[:MAX_REPORTED_ERRORS]]
    if not issues:  # not raised by FastAPI, but keep the handler total
        return _typed_problem(INVALID_INPUT, "invalid request", {"field": None, "index": None})
    first = issues[0]
    if first["type"] == "json_invalid":
        field, index, detail = None, None, first["msg"]
    else:
        field, index = _field_and_index(_where(tuple(errors[0].get("loc", ()))))
        detail = f"{first['pointer'] or 'request body'}: {first['msg']}"
    if len(errors) > 1:
        shown = f"; the first {len(issues)} are listed" if len(errors) > len(issues) else ""
        detail += f" (and {len(errors) - 1} more{shown})"
    return _typed_problem(INVALID_INPUT, detail, {"field": field, "index": index, "errors": issues})


def _http_problem(status: int, detail: str) -> dict[str, Any]:
    """``about:blank`` with the status's own title."""
    try:
        phrase = HTTPStatus(status).phrase
    except ValueError:
        phrase = "Error"
    if status == 400 and detail == FASTAPI_PARSE_ERROR:
        detail = "the request body could not be parsed as JSON (not UTF-8, or nested too deeply)"
    return problem_body(status, phrase, detail)


async def http_error_handler(request: Request, exc: Exception) -> JSONResponse:
    """404, 405 and the like: ``about:blank`` with the status's own title."""
    assert isinstance(exc, StarletteHTTPException)
    problem = problem_of(exc)
    if problem["detail"] == problem["title"]:  # Starlette's default detail: say which route
        if exc.status_code == 404:
            problem["detail"] = f"{request.url.path} is not a route of this service (see /docs)"
        elif exc.status_code == 405:
            allowed = (exc.headers or {}).get("Allow", "")
            problem["detail"] = (
                f"{request.method} is not allowed on {request.url.path}; allowed: {allowed}"
            )
    return _respond(problem, exc.headers)


def _internal_problem() -> dict[str, Any]:
    return problem_body(
        500,
        HTTPStatus.INTERNAL_SERVER_ERROR.phrase,
        "the service failed on this request; the failure has been logged",
    )


async def internal_error_handler(request: Request, exc: Exception) -> JSONResponse:
    """Anything not handled above is a bug of the service: log it, say nothing about it."""
    log.error("unhandled error on %s %s", request.method, request.url.path, exc_info=exc)
    return _respond(_internal_problem())


def add_problem_handlers(app: FastAPI) -> None:
    """Route every error of ``app`` through the handlers above."""
    app.add_exception_handler(PlannerError, planner_error_handler)
    for service_error in _SERVICE_PROBLEMS:
        app.add_exception_handler(service_error, service_error_handler)
    app.add_exception_handler(RequestValidationError, validation_error_handler)
    app.add_exception_handler(StarletteHTTPException, http_error_handler)
    app.add_exception_handler(Exception, internal_error_handler)


async def refuse(scope: Scope, receive: Receive, send: Send, response: Response) -> None:
    """Answer ``response`` in place of the app, from an ASGI middleware: on HTTP as it is; on a
    WebSocket handshake as the HTTP answer that refuses it where the server can send one (ASGI's
    denial-response extension: uvicorn, the TestClient), else by closing the handshake with
    WEBSOCKET_POLICY_VIOLATION (the server answers 403)."""
    if scope["type"] == "websocket" and DENIAL_EXTENSION not in scope.get("extensions", {}):
        await send({"type": "websocket.close", "code": WEBSOCKET_POLICY_VIOLATION})
        return
    await response(scope, receive, send)
