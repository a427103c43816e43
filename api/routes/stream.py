"""Online re-planning: ``/v1/stream``, a WebSocket session of plan requests where the latest wins.

The protocol (docs/api.md, "Streaming: /v1/stream"):

- Each text frame of the client is a plan request: the body of ``POST /v1/plan`` plus an
  optional ``id`` (a JSON string or number) that its answer echoes, answered in its
  ``format`` (both are JSON; an ``Accept`` of the session is not read).
- Each frame of the service is a text frame: ``{"id", "status": 200, "plan"}`` with ``plan`` the
  very body ``POST`` answers, ``{"id", "status": 4xx or 503, "problem"}`` with the problem
  ``POST`` answers (api.problems.problem_of), or ``{"id", "status": "superseded"}``.
- Latest wins. A session solves one plan at a time (its solver task); a plan received meanwhile
  waits in one slot (``Session.pending``), and a plan that arrives while another waits there
  takes its place: the one it replaces is answered ``superseded`` and never solved. The plan
  being solved is finished and answered. A plan that finds the solver idle is taken up before
  the next frame is read, so it never waits.
- A frame refused before its solve (not JSON, invalid, binary, too large, the service draining)
  is answered at once by the receiver task and leaves the slot as it is.
- The rate limit (``SPM_RATE_LIMIT``, api.rate_limit): each frame takes a token of its client's
  bucket, the one its HTTP requests take (the handshake took one too). A frame that finds none
  is refused so, ``{"id", "status": 429, "problem"}`` with the ``rate-limited`` problem and its
  ``retry_after`` [s], before it is read any further; the session goes on.
- Plans go through the app's PlanService as ``POST``'s do: the same warm solver processes,
  result cache, ``time_limit`` and metrics (api.plan.service).
- A session keeps its last plan's ``warm_start`` (planner.warm_start: collocation's optimum)
  and hands it to its next request of the same method (``Session._warm``); the planner takes
  it only where it fits, and the plan's ``stats["initial_point"]`` says whether it did.
- Draining (api.drain): a new session is accepted and closed with 1013 (try again later); an
  open session's new frames are answered 503 ``draining``; once the plans in flight are done
  (``Drain.closing``) every session answers what it has taken, then closes with 1001 (going
  away).

Frames over ``max_body_bytes`` (api.settings) are answered 413; uvicorn closes a connection with
1009 on a frame over its own ``--ws-max-size`` (16 MiB by default) before the app sees it.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import math
import time
from dataclasses import dataclass, replace
from typing import Any

from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from fastapi.exceptions import RequestValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import Message

from api.access import accepted_protocol
from api.body import parse_json, validate_body
from api.client import client_address
from api.deps import PlanServiceDep, RateLimitDep, SettingsDep
from api.drain import Drain
from api.metrics import (
    STREAM_SESSIONS,
    STREAM_SESSIONS_OPEN,
    STREAM_UPDATE_SECONDS,
    STREAM_UPDATES,
)
from api.plan.formats import preferred_output
from api.plan.job import PlanJob
from api.plan.request import plan_job
from api.plan.service import PlanService
from api.problems import BODY_TOO_LARGE, problem_body, problem_of
from api.rate_limit import TokenBuckets, rate_limited
from api.schemas import AngleUnit, PlanRequest
from api.settings import Settings
from planner.warm_start import WarmStart

__all__ = ["GOING_AWAY", "SUPERSEDED", "TRY_AGAIN_LATER", "Session", "router"]

log = logging.getLogger(__name__)
router = APIRouter(prefix="/v1", tags=["plan"])

GOING_AWAY = 1001  # close code at the service's stop (RFC 6455, section 7.4.1)
TRY_AGAIN_LATER = 1013  # close code of a session refused while draining (IANA registry)
SUPERSEDED = "superseded"  # the status of a waiting plan that a later one replaced
NO_ID = "null"  # the id, as JSON, of a frame without one (or whose id could not be read)


@dataclass(frozen=True)
class Frame:
    """A plan request of a session, validated, to be solved."""

    id_json: str  # its id as JSON text (NO_ID without one)
    job: PlanJob
    angle_unit: AngleUnit  # of its error messages
    arrived: float  # [s] time.perf_counter() when it was received


class Refused(Exception):
    """A frame answered with a problem before any solve."""

    def __init__(self, problem: dict[str, Any], id_json: str = NO_ID) -> None:
        super().__init__(problem["detail"])
        self.problem = problem
        self.id_json = id_json


def read_frame(
    message: Message,
    settings: Settings,
    drain: Drain,
    arrived: float,
    limited: dict[str, Any] | None = None,
) -> Frame:
    """The plan of a received message; Refused with the problem POST would answer if it has
    none to solve. ``limited``: the rate limit's problem, when the frame found no token: it is
    refused with it, its id echoed if it can be read."""
    text = message.get("text")
    if limited is not None:
        raise Refused(limited, _id_of(text, settings.max_body_bytes))
    if text is None:
        detail = "a binary frame: send each plan request as a text frame of JSON"
        raise Refused(problem_of(StarletteHTTPException(400, detail)))
    size = len(text) if text.isascii() else len(text.encode())
    if size > settings.max_body_bytes:
        raise Refused(_too_large(size, settings.max_body_bytes))
    id_json = NO_ID
    unit: AngleUnit = "rad"  # the request's, once it is read
    try:
        data = parse_json(text)
        id_json = _take_id(data)
        body = validate_body(PlanRequest, data)
        unit = body.angle_unit
        job = plan_job(body, settings, preferred_output(None, body.format))
        drain.check()
    except Exception as exc:  # each is answered as POST /v1/plan answers it
        raise Refused(_problem(exc, unit), id_json) from None
    return Frame(id_json, job, unit, arrived)


def _id_of(text: str | None, max_bytes: int) -> str:
    """The id of a frame's text as JSON text; NO_ID when it has none or cannot be read (binary,
    over the size limit, not JSON, an id of the wrong type)."""
    if text is None or len(text.encode()) > max_bytes:
        return NO_ID
    try:
        return _take_id(parse_json(text))
    except Exception:  # the frame is refused all the same; only its id is missing
        return NO_ID


def _take_id(data: Any) -> str:
    """The frame's ``id`` as JSON text, removed from ``data``; NO_ID if it has none."""
    if not isinstance(data, dict) or "id" not in data:
        return NO_ID
    value = data.pop("id")
    number = isinstance(value, int | float) and not isinstance(value, bool)
    if not (isinstance(value, str) or (number and math.isfinite(value))):
        error = {
            "type": "id_type",
            "loc": ("body", "id"),
            "msg": "id should be a JSON string or a finite number",
            "input": value,
        }
        raise RequestValidationError([error])
    return json.dumps(value)


def _too_large(size: int, limit: int) -> dict[str, Any]:
    kind = BODY_TOO_LARGE
    detail = f"the frame ({size} bytes) exceeds the limit of {limit} bytes"
    return problem_body(kind.status, kind.title, detail, kind.uri, {"max_body_bytes": limit})


def _problem(exc: Exception, unit: AngleUnit) -> dict[str, Any]:
    """The problem of ``exc``; a bug of the service (500) is logged."""
    problem = problem_of(exc, unit)
    if problem["status"] == 500:
        log.error("unhandled error on a /v1/stream frame", exc_info=exc)
    return problem


def _dumps(value: Any) -> str:
    """JSON text as Starlette's JSONResponse renders it."""
    return json.dumps(value, ensure_ascii=False, allow_nan=False, separators=(",", ":"))


class Session:
    """One open ``/v1/stream`` connection: a receiver task, a solver task, one waiting slot."""

    def __init__(
        self,
        websocket: WebSocket,
        plans: PlanService,
        settings: Settings,
        buckets: TokenBuckets | None = None,
    ) -> None:
        self.websocket = websocket
        self.plans = plans
        self.settings = settings
        self.buckets = buckets  # the rate limit's (api.rate_limit); None: no limit
        self.client = client_address(websocket.scope, settings.trusted_proxies)
        self.pending: Frame | None = None  # received, not yet started: the one slot
        self.wake = asyncio.Event()  # set when pending is filled, or when the session ends
        self.ending = False  # no more frames: the solver task ends once pending is empty
        self.gone = False  # the client went away: nothing more is sent
        self._sending = asyncio.Lock()  # one frame at a time on the socket
        self.warm_start: WarmStart | None = None  # the last plan's optimum (planner.warm_start)

    async def run(self) -> None:
        """Serve the session until the client leaves (the plan being solved is finished, its
        answer dropped) or the service stops (answer what was taken, then close 1001)."""
        receiver = asyncio.ensure_future(self._receive())
        solver = asyncio.ensure_future(self._solve())
        closing = asyncio.ensure_future(self.plans.drain.closing.wait())
        try:
            await asyncio.wait((receiver, closing), return_when=asyncio.FIRST_COMPLETED)
            if receiver.done():
                receiver.result()  # a failure of the receiver is the service's: raise it
                self.gone, self.pending = True, None
            else:
                receiver.cancel()
            self.ending = True
            self.wake.set()
            await solver
            if not self.gone:
                with contextlib.suppress(WebSocketDisconnect):  # it left meanwhile
                    await self.websocket.close(GOING_AWAY, "the service is stopping")
        finally:
            for task in (receiver, solver, closing):
                task.cancel()

    async def _receive(self) -> None:
        """Read frames until the client leaves: a plan to the slot, a refused frame answered."""
        while True:
            message = await self.websocket.receive()
            if message["type"] == "websocket.disconnect":
                return
            arrived = time.perf_counter()
            try:
                limited = self._take_token()
                frame = read_frame(message, self.settings, self.plans.drain, arrived, limited)
            except Refused as refused:
                await self._send_problem(refused.id_json, refused.problem, arrived)
                continue
            superseded, self.pending = self.pending, frame
            self.wake.set()
            await asyncio.sleep(0)  # an idle solver takes it up now, before the next frame
            if superseded is not None:
                text = f'{{"id":{superseded.id_json},"status":"{SUPERSEDED}"}}'
                await self._send(text, SUPERSEDED, superseded.arrived)

    def _take_token(self) -> dict[str, Any] | None:
        """A token of the client's bucket for a frame: None if there was one (or no limit),
        else the rate limit's problem."""
        if self.buckets is None:
            return None
        wait = self.buckets.take(self.client)
        return None if wait == 0.0 else rate_limited(self.buckets, self.client, wait)

    async def _solve(self) -> None:
        """Solve the waiting plan, one at a time, until the session ends and none waits."""
        while True:
            frame, self.pending = self.pending, None
            if frame is not None:
                await self._answer(frame)
            elif self.ending:
                return
            else:
                await self.wake.wait()
                self.wake.clear()

    async def _answer(self, frame: Frame) -> None:
        try:
            answer = await self.plans.answer(self._warm(frame.job))
        except Exception as exc:  # as POST answers it: a problem
            await self._send_problem(frame.id_json, _problem(exc, frame.angle_unit), frame.arrived)
            return
        if answer.warm_start is not None:
            self.warm_start = answer.warm_start
        plan = answer.rendered.body.decode()  # the body POST answers, not parsed again
        text = f'{{"id":{frame.id_json},"status":200,"plan":{plan}}}'
        await self._send(text, "200", frame.arrived)

    def _warm(self, job: PlanJob) -> PlanJob:
        """``job`` starting from the session's last optimum of its method, where there is
        one (the planner takes it only where it fits: ``stats["initial_point"]``)."""
        warm = self.warm_start
        if warm is None or warm.method != job.input.method:
            return job
        return replace(job, input=replace(job.input, warm_start=warm))

    async def _send_problem(self, id_json: str, problem: dict[str, Any], arrived: float) -> None:
        status = str(problem["status"])
        text = f'{{"id":{id_json},"status":{status},"problem":{_dumps(problem)}}}'
        await self._send(text, status, arrived)

    async def _send(self, text: str, status: str, arrived: float) -> None:
        """Send one answer, counted by ``status``, timed from its frame's arrival."""
        if self.gone:
            return
        async with self._sending:
            try:
                await self.websocket.send_text(text)
            except WebSocketDisconnect:  # the client went away meanwhile
                self.gone = True
                return
        STREAM_UPDATES.labels(status).inc()
        STREAM_UPDATE_SECONDS.observe(time.perf_counter() - arrived)


@router.websocket("/stream")
async def stream(
    websocket: WebSocket, settings: SettingsDep, plans: PlanServiceDep, buckets: RateLimitDep
) -> None:
    """A session of plan requests, one per text frame, each answered in a frame; the latest
    waiting plan wins (see the module's docstring and docs/api.md)."""
    await websocket.accept(accepted_protocol(websocket.scope.get("subprotocols", ())))
    if plans.drain.draining:
        reason = "the service is stopping: connect to another replica, or again later"
        await websocket.close(TRY_AGAIN_LATER, reason)
        return
    STREAM_SESSIONS.inc()
    STREAM_SESSIONS_OPEN.inc()
    try:
        with plans.drain.session():
            await Session(websocket, plans, settings, buckets).run()
    finally:
        STREAM_SESSIONS_OPEN.dec()
