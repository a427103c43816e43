"""The request side of ``spm-planner``: a body validated, converted and refused exactly as the
service does it.

``validate`` parses and validates a JSON body as FastAPI does (``json.loads``, then the model in
python mode, locations under ``body``); ``plan_job`` converts a plan request with
``api.plan.request.plan_job``; every refusal is rendered by the service's own problem handlers
(``api.problems``) into a ``RequestFailed`` carrying the service's status and bytes, and the
exit status: EXIT_INVALID for invalid input, EXIT_SOLVER for a plan the solver could not make.
``build_request`` applies the ``plan`` command's convenience flags to a request body, and
``plan_body`` the flags of ``api.cli.options.plan_request_options`` as ``plan`` and ``replay``
take them.
"""

from __future__ import annotations

import json
from collections.abc import Coroutine
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import click

if TYPE_CHECKING:
    from api.plan.job import Output, PlanJob
    from api.schemas import PlanRequest

__all__ = [
    "EXIT_INTERRUPTED",
    "EXIT_INVALID",
    "EXIT_OK",
    "EXIT_SATURATED",
    "EXIT_SOLVER",
    "EXIT_SOME_FAILED",
    "SUFFIX_OUTPUTS",
    "RequestFailed",
    "build_request",
    "members_of",
    "output_for",
    "outputs",
    "pair",
    "plan_body",
    "plan_job",
    "problem",
    "validate",
]

EXIT_OK = 0
EXIT_SOME_FAILED = 1  # batch: at least one request failed (each is in the summary)
EXIT_INVALID = 2  # the request is invalid or unreachable (also click's usage errors)
EXIT_SOLVER = 3  # the solver failed: infeasible, solver-failed, time limit
EXIT_SATURATED = 4  # replay: a step of the run commanded more torque than the actuator gives
EXIT_INTERRUPTED = 130  # batch: stopped by SIGINT or SIGTERM (128 + SIGINT, as a shell says)
SUFFIX_OUTPUTS: dict[str, str] = {".csv": "csv", ".png": "png", ".mcap": "mcap"}  # else JSON
R = TypeVar("R")


class RequestFailed(Exception):
    """A request the service would answer with a problem: its status, body and exit code."""

    def __init__(self, status: int, body: bytes, exit_code: int) -> None:
        super().__init__(body.decode(errors="replace"))
        self.status = status
        self.body = body
        self.exit_code = exit_code

    @property
    def problem(self) -> dict[str, Any]:
        parsed: dict[str, Any] = json.loads(self.body)
        return parsed


def problem(exc: Exception, raw: bytes, path: str) -> RequestFailed:
    """``exc`` as the service answers it, through the service's own handlers."""
    from fastapi.exceptions import RequestValidationError
    from starlette.requests import Request

    from api.problems import planner_error_handler, validation_error_handler
    from planner.errors import InvalidInput

    scope = {"type": "http", "method": "POST", "path": path, "headers": [], "query_string": b""}
    request = Request(scope)
    request._body = raw  # the handlers read the request's angle_unit from its body
    invalid = isinstance(exc, RequestValidationError | InvalidInput)
    handler = (
        validation_error_handler
        if isinstance(exc, RequestValidationError)
        else planner_error_handler
    )
    response = _completed(handler(request, exc))
    return RequestFailed(
        response.status_code, bytes(response.body), EXIT_INVALID if invalid else EXIT_SOLVER
    )


def _completed(coroutine: Coroutine[Any, Any, R]) -> R:
    """The value of a coroutine that never suspends (the problem handlers), on any thread and
    inside or outside a running event loop."""
    try:
        coroutine.send(None)
    except StopIteration as done:
        value: R = done.value
        return value
    coroutine.close()
    raise RuntimeError("a problem handler suspended: it cannot be run synchronously")


def validate(model: type[Any], raw: bytes, path: str) -> Any:
    """``raw`` (a JSON body) as ``model``, as FastAPI validates a body; else RequestFailed."""
    from pydantic import ValidationError

    try:
        data = json.loads(raw)
    except ValueError as exc:  # JSONDecodeError, or bytes that are not UTF-8
        from fastapi.exceptions import RequestValidationError  # fastapi only for a refusal

        position = getattr(exc, "pos", 0)
        error = {
            "type": "json_invalid",
            "loc": ("body", position),
            "msg": "JSON decode error",
            "input": {},
            "ctx": {"error": getattr(exc, "msg", str(exc))},
        }
        raise problem(RequestValidationError([error]), raw, path) from None
    try:
        return model.model_validate(data, from_attributes=True)
    except ValidationError as exc:
        from fastapi.exceptions import RequestValidationError

        errors = [{**e, "loc": ("body", *e["loc"])} for e in exc.errors(include_url=False)]
        raise problem(RequestValidationError(errors, body=data), raw, path) from None


def plan_job(raw: bytes, output: str | None) -> PlanJob:
    """The SI job of a plan request body, checked as ``POST /v1/plan`` checks it.

    ``output``: csv, png, mcap, or None for the request's own JSON ``format``.
    """
    from api.plan.formats import preferred_output
    from api.plan.request import plan_job as job_of
    from api.settings import Settings
    from planner.errors import PlannerError

    body: PlanRequest = validate(_plan_request_model(), raw, "/v1/plan")
    chosen: Output = preferred_output(None, body.format)
    if output is not None:
        chosen = output  # type: ignore[assignment]
    try:
        return job_of(body, Settings.from_env(), chosen)
    except PlannerError as exc:
        raise problem(exc, raw, "/v1/plan") from None


def _plan_request_model() -> type[PlanRequest]:
    from api.schemas import PlanRequest

    return PlanRequest


def output_for(path: Path | None, fmt: str | None) -> str | None:
    """The output a file name's suffix (or ``--format``) asks for; None for the JSON format."""
    if fmt is not None:
        return None if fmt == "json" else fmt
    if path is None:
        return None
    suffix = path.suffix.lower()
    if suffix in SUFFIX_OUTPUTS:
        output = SUFFIX_OUTPUTS[suffix]
        if output not in outputs():
            raise click.BadParameter(f"{suffix} is not an output of this version", param_hint="-o")
        return output
    if suffix != ".json":
        raise click.BadParameter(
            f"the suffix of {path} picks the format: .json, {', '.join(SUFFIX_OUTPUTS)}",
            param_hint="-o",
        )
    return None


def outputs() -> tuple[str, ...]:
    from typing import get_args

    from api.plan.job import Output

    return get_args(Output)


def pair(text: str | None, name: str) -> list[float] | None:
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 2:
        raise click.BadParameter(f"expected two numbers a,b, got {text!r}", param_hint=name)
    return values


def members_of(text: str | None, name: str) -> dict[str, Any] | None:
    """The JSON object of an option such as ``--mechanism``: JSON text, or the path of a file
    holding it; None when the option is not given."""
    if text is None:
        return None
    source = text
    if not text.lstrip().startswith("{") and Path(text).is_file():
        source = Path(text).read_text()
    try:
        value = json.loads(source)
    except ValueError as exc:
        raise click.BadParameter(
            f"neither a JSON object nor the path of a file holding one: {exc}", param_hint=name
        ) from None
    if not isinstance(value, dict):
        raise click.BadParameter(
            f'must be a JSON object such as {{"alpha1": 35}}, got {text!r}', param_hint=name
        )
    return value


def _read_waypoints(path: Path) -> list[list[float]]:
    """Waypoints (K, 2) from a CSV file of two columns (phi_y, phi_x); a header is skipped."""
    rows: list[list[float]] = []
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        cells = [c.strip() for c in line.replace(";", ",").split(",") if c.strip()]
        if not cells or line.lstrip().startswith("#"):
            continue
        try:
            rows.append([float(cells[0]), float(cells[1])])
        except (ValueError, IndexError):
            if rows or number > 1:
                raise click.BadParameter(
                    f"line {number} of {path} is not two numbers phi_y,phi_x: {line!r}",
                    param_hint="--waypoints",
                ) from None
    return rows


def build_request(request: Path | None, flags: dict[str, Any], waypoints: Path | None) -> bytes:
    """The request body: REQUEST's bytes as they are, or with the convenience flags applied."""
    given = {k: v for k, v in flags.items() if v is not None and v is not False}
    if request is not None and not given and waypoints is None:
        return request.read_bytes()
    if request is None and waypoints is None:
        raise click.UsageError("give a REQUEST.json, or --waypoints FILE.csv")
    body: dict[str, Any] = {}
    if request is not None:
        loaded = json.loads(request.read_text())
        if not isinstance(loaded, dict):
            raise click.BadParameter(f"{request} is not a JSON object", param_hint="REQUEST")
        body = loaded
    if waypoints is not None:
        body["waypoints"] = _read_waypoints(waypoints)
    if given.pop("deg", False):
        body["angle_unit"] = "deg"
    limits = body.setdefault("limits", {})
    for name in ("torque", "velocity", "acceleration", "rms_torque"):
        value = pair(given.pop(name, None), f"--{name.replace('_', '-')}")
        if value is not None:
            limits[name] = value
    envelope = given.pop("torque_speed", None)
    if envelope is not None:
        try:
            limits["torque_speed"] = json.loads(envelope)
        except ValueError as exc:
            raise click.BadParameter(
                f"not JSON ([[speed, torque], ...]): {exc}", param_hint="--torque-speed"
            ) from None
    if "dwell" in given:
        body.setdefault("duty", {})["dwell"] = given.pop("dwell")
    for name in ("position", "velocity", "acceleration"):
        value = pair(given.pop(f"start_{name}", None), f"--start-{name}")
        if value is not None:
            body.setdefault("start", {})[name] = value
    body.update(given)
    return json.dumps(body).encode()


def plan_body(request: Path | None, flags: dict[str, Any], waypoints: Path | None) -> bytes:
    """The body of a plan request from REQUEST and the flags of
    ``api.cli.options.plan_request_options`` (``flags`` as click passes them; changed)."""
    flags["path"] = flags.pop("path_kind")
    flags["mechanism"] = members_of(flags["mechanism"], "--mechanism")
    flags["drive"] = members_of(flags["drive"], "--drive")
    return build_request(request, flags, waypoints)
