"""The command line, ``spm-planner``: a thin layer over the service's own request models.

    spm-planner plan REQUEST.json [-o OUT]     one plan: the body of POST /v1/plan in, its
                                               response out (OUT's suffix picks the format)
    spm-planner batch REQUESTS... -o DIR       many plans in the service's solver processes
    spm-planner ik / fk POSE...                quick look-ups (the bodies of /v1/ik, /v1/fk)
    spm-planner serve                          the service (what ``make serve`` runs)
    spm-planner bench paper|planners|perf      the benchmarks

A request is validated by ``api.schemas.PlanRequest`` and converted by ``api.convert`` as the
route does, planned and rendered by ``api.solve``; an error is rendered by the service's own
problem handlers (``api.problems``), so the bytes on stdout or stderr are the service's.

Exit status: 0 success; 2 bad input (the service's 422 invalid-input or unreachable, or a
usage error); 3 the solver failed (infeasible, solver-failed, time limit); ``batch`` exits 1
when any request failed. Heavy imports (numpy, the planner) happen inside the commands, so that
a solver process of ``batch`` pins its BLAS threads before numpy is imported (api.pool).
"""

from __future__ import annotations

import asyncio
import json
import math
import sys
import time
from collections.abc import Coroutine, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import click

if TYPE_CHECKING:
    from api.convert import Output, PlanJob
    from api.schemas import PlanRequest
    from api.solve import Rendered

__all__ = [
    "EXIT_INVALID",
    "EXIT_OK",
    "EXIT_SOLVER",
    "EXIT_SOME_FAILED",
    "SUFFIX_OUTPUTS",
    "cli",
    "main",
]

EXIT_OK = 0
EXIT_SOME_FAILED = 1  # batch: at least one request failed (each is in the summary)
EXIT_INVALID = 2  # the request is invalid or unreachable (also click's usage errors)
EXIT_SOLVER = 3  # the solver failed: infeasible, solver-failed, time limit
SUFFIX_OUTPUTS: dict[str, str] = {".csv": "csv", ".png": "png", ".mcap": "mcap"}  # else JSON
EXTENSIONS = {"json": ".json", "joint_trajectory": ".json", "csv": ".csv", "png": ".png"}
SUMMARY_WIDTH = 110  # [characters] of the summary table at least, also when piped
BATCH_QUEUE_TIMEOUT = 7 * 24 * 3600.0  # [s] a batch's request waits for a solver process
BENCHMARKS = ("paper", "planners", "perf")
R = TypeVar("R")
SUMMARY_COLUMNS = (
    "request",
    "status",
    "duration [s]",
    "torque ratio",
    "velocity ratio",
    "solve [s]",
    "output",
)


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


# ------------------------------------------------------------------------------ the request


def _problem(exc: Exception, raw: bytes, path: str) -> RequestFailed:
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


def _validate(model: type[Any], raw: bytes, path: str) -> Any:
    """``raw`` (a JSON body) as ``model``, as FastAPI validates a body; else RequestFailed."""
    from fastapi.exceptions import RequestValidationError
    from pydantic import ValidationError

    try:
        data = json.loads(raw)
    except ValueError as exc:  # JSONDecodeError, or bytes that are not UTF-8
        position = getattr(exc, "pos", 0)
        error = {
            "type": "json_invalid",
            "loc": ("body", position),
            "msg": "JSON decode error",
            "input": {},
            "ctx": {"error": getattr(exc, "msg", str(exc))},
        }
        raise _problem(RequestValidationError([error]), raw, path) from None
    try:
        return model.model_validate(data, from_attributes=True)
    except ValidationError as exc:
        errors = [{**e, "loc": ("body", *e["loc"])} for e in exc.errors(include_url=False)]
        raise _problem(RequestValidationError(errors, body=data), raw, path) from None


def plan_job(raw: bytes, output: str | None) -> PlanJob:
    """The SI job of a plan request body, checked as ``POST /v1/plan`` checks it.

    ``output``: csv, png, mcap, or None for the request's own JSON ``format``.
    """
    from api import convert
    from api.routes.plan import preferred_output
    from api.settings import Settings
    from planner.errors import PlannerError

    body: PlanRequest = _validate(_plan_request_model(), raw, "/v1/plan")
    chosen: Output = preferred_output(None, body.format)
    if output is not None:
        chosen = output  # type: ignore[assignment]
    try:
        return convert.plan_job(body, Settings.from_env(), chosen)
    except PlannerError as exc:
        raise _problem(exc, raw, "/v1/plan") from None


def _plan_request_model() -> type[PlanRequest]:
    from api.schemas import PlanRequest

    return PlanRequest


def _output_for(path: Path | None, fmt: str | None) -> str | None:
    """The output a file name's suffix (or ``--format``) asks for; None for the JSON format."""
    if fmt is not None:
        return None if fmt == "json" else fmt
    if path is None:
        return None
    suffix = path.suffix.lower()
    if suffix in SUFFIX_OUTPUTS:
        output = SUFFIX_OUTPUTS[suffix]
        if output not in _outputs():
            raise click.BadParameter(f"{suffix} is not an output of this version", param_hint="-o")
        return output
    if suffix != ".json":
        raise click.BadParameter(
            f"the suffix of {path} picks the format: .json, {', '.join(SUFFIX_OUTPUTS)}",
            param_hint="-o",
        )
    return None


def _outputs() -> tuple[str, ...]:
    from typing import get_args

    from api.convert import Output

    return get_args(Output)


def _pair(text: str | None, name: str) -> list[float] | None:
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 2:
        raise click.BadParameter(f"expected two numbers a,b, got {text!r}", param_hint=name)
    return values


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
    for name in ("torque", "velocity", "acceleration"):
        value = _pair(given.pop(name, None), f"--{name}")
        if value is not None:
            limits[name] = value
    body.update(given)
    return json.dumps(body).encode()


# ------------------------------------------------------------------------------ commands


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option("0.1.0", prog_name="spm-planner")
def cli() -> None:
    """Plan trajectories of the 2-DOF spherical parallel manipulator from the shell.

    Every request is the JSON body of the service's endpoint (see docs/cli.md)."""


@cli.command()
@click.argument(
    "request", type=click.Path(exists=True, dir_okay=False, path_type=Path), required=False
)
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, path_type=Path),
    help="write here; the suffix picks the format: .json, .csv, .png (.mcap)",
)
@click.option(
    "-f",
    "--format",
    "fmt",
    type=click.Choice(["json", "csv", "png", "mcap"]),
    help="the format, whatever the suffix (default: from -o, else json)",
)
@click.option(
    "--waypoints",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="CSV of waypoints phi_y,phi_x (one per line; a header is skipped)",
)
@click.option("--deg", is_flag=True, help="angles in deg (angle_unit deg)")
@click.option("--method", help="toppra, socp, collocation or ruckig")
@click.option("--objective", help="time, time_effort, peak_torque or effort")
@click.option("--torque", help="torque limits [N m] of actuators 1,2, e.g. 2.5,2.5")
@click.option("--velocity", help="velocity limits [angle_unit/s] of actuators 1,2, e.g. 2,2")
@click.option("--acceleration", help="acceleration limits [angle_unit/s^2], e.g. 50,50")
@click.option("--duration", type=float, help="[s] for the objectives that take one")
@click.option("--sample-period", type=float, help="[s] of the returned samples")
@click.option("--path", "path_kind", type=click.Choice(["spline", "linear"]), help="path type")
@click.option("--model", type=click.Choice(["rigid_body", "paper"]), help="dynamics model")
def plan(
    request: Path | None,
    output: Path | None,
    fmt: str | None,
    waypoints: Path | None,
    **flags: Any,
) -> None:
    """Plan REQUEST.json (the body of POST /v1/plan) and print or write the response.

    \b
    Examples:
      spm-planner plan request.json -o plan.csv
      spm-planner plan --waypoints path.csv --deg --torque 2.5,2.5 --velocity 114.6,114.6
    """
    from api.solve import render_plan

    flags["path"] = flags.pop("path_kind")
    raw = build_request(request, flags, waypoints)
    wanted = _output_for(output, fmt)
    try:
        job = plan_job(raw, wanted)
        rendered = _run_plan(render_plan, job, raw)
    except RequestFailed as failed:
        sys.stderr.buffer.write(failed.body + b"\n")
        sys.stderr.flush()
        raise SystemExit(failed.exit_code) from None
    if output is None:
        sys.stdout.buffer.write(rendered.body)
        sys.stdout.flush()
    else:
        output.write_bytes(rendered.body)
        click.echo(f"wrote {output} ({len(rendered.body)} bytes)", err=True)


def _run_plan(fn: Any, job: PlanJob, raw: bytes) -> Rendered:
    from planner.errors import PlannerError

    try:
        rendered: Rendered = fn(job)
    except PlannerError as exc:
        raise _problem(exc, raw, "/v1/plan") from None
    return rendered


# ------------------------------------------------------------------------------ batch


@dataclass
class Item:
    """One request of a batch, and what became of it."""

    name: str
    raw: bytes
    status: str = "pending"  # ok, or the problem type's last segment, or error
    duration: float | None = None  # [s]
    torque_ratio: float | None = None  # [-] the larger actuator's
    velocity_ratio: float | None = None  # [-]
    solve_time: float | None = None  # [s]
    output: str | None = None
    detail: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def row(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "status": self.status,
            "duration": self.duration,
            "max_torque_ratio": self.torque_ratio,
            "max_velocity_ratio": self.velocity_ratio,
            "solve_time": self.solve_time,
            "output": self.output,
            "detail": self.detail,
        }


def collect(paths: Sequence[Path]) -> list[Item]:
    """The requests of files, JSON-lines files (one request a line) and directories (their
    ``*.json`` and ``*.jsonl`` files, sorted), named after their file (and line)."""
    files: list[Path] = []
    for path in paths:
        if path.is_dir():
            files += sorted(p for p in path.iterdir() if p.suffix in (".json", ".jsonl"))
        else:
            files.append(path)
    items: list[Item] = []
    seen: set[str] = set()

    def add(name: str, raw: bytes) -> None:
        unique, k = name, 2
        while unique in seen:
            unique, k = f"{name}-{k}", k + 1
        seen.add(unique)
        items.append(Item(unique, raw))

    for path in files:
        if path.suffix == ".jsonl":
            for number, line in enumerate(path.read_bytes().splitlines(), start=1):
                if line.strip():
                    add(f"{path.stem}-{number}", line)
        else:
            add(path.stem, path.read_bytes())
    return items


async def _run_batch(
    items: list[Item], out: Path, workers: int, output: str | None, progress: Any
) -> None:
    from api.pool import SolverPool, WorkerTimeout
    from api.settings import Settings
    from api.tasks import solve_and_render  # what the service's solver processes run
    from planner.errors import PlannerError, SolverTimeout

    settings = Settings.from_env()
    pool = SolverPool(workers, BATCH_QUEUE_TIMEOUT)
    task = progress.add_task("planning", total=len(items))

    def failed(item: Item, problem: RequestFailed) -> None:
        item.status = str(problem.problem.get("type", "error")).rsplit("/", 1)[-1]
        item.detail = str(problem.problem.get("detail", ""))
        target = out / f"{item.name}.problem.json"
        target.write_bytes(problem.body + b"\n")
        item.output = target.name

    async def one(item: Item) -> None:
        try:
            job = plan_job(item.raw, output)
            try:
                result, rendered = await pool.run(
                    solve_and_render, job, job.time_limit + settings.solve_margin
                )
            except WorkerTimeout:
                raise SolverTimeout(
                    f"the plan did not finish within its time_limit of {job.time_limit:g} s "
                    f"and the margin of {settings.solve_margin:g} s",
                    field="time_limit",
                ) from None
            except PlannerError as exc:
                raise _problem(exc, item.raw, "/v1/plan") from None
            target = out / f"{item.name}{EXTENSIONS.get(job.output, '.' + job.output)}"
            target.write_bytes(rendered.body)
            v = result.verification
            item.status, item.output = "ok", target.name
            item.duration = result.duration
            item.torque_ratio = max(v.max_torque_ratio)
            item.velocity_ratio = max(v.max_velocity_ratio)
            solve_time = result.stats.get("solve_time")
            item.solve_time = float(solve_time) if isinstance(solve_time, int | float) else None
        except RequestFailed as problem:
            failed(item, problem)
        except SolverTimeout as exc:
            failed(item, _problem(exc, item.raw, "/v1/plan"))
        except Exception as exc:  # a worker that died, ...: reported, the others go on
            item.status, item.detail = "error", f"{type(exc).__name__}: {exc}"
        finally:
            progress.advance(task)

    try:
        await asyncio.gather(*(one(item) for item in items))
    finally:
        pool.close()


def _number(value: float | None, digits: int = 4) -> str:
    return "–" if value is None or not math.isfinite(value) else f"{value:.{digits}g}"


@cli.command()
@click.argument("requests", nargs=-1, required=True, type=click.Path(exists=True, path_type=Path))
@click.option(
    "-o",
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    required=True,
    help="directory for one output per request and summary.json",
)
@click.option(
    "-w",
    "--workers",
    type=click.IntRange(1, 64),
    default=2,
    show_default=True,
    help="solver processes",
)
@click.option(
    "-f",
    "--format",
    "fmt",
    type=click.Choice(["json", "csv", "png", "mcap"]),
    default="json",
    show_default=True,
    help="format of every output",
)
def batch(requests: tuple[Path, ...], out: Path, workers: int, fmt: str) -> None:
    """Plan many requests (files, JSON-lines files, directories) in solver processes.

    Each request gets DIR/NAME.json (or .csv, .png), or DIR/NAME.problem.json with the
    service's problem when it fails; a failed request does not stop the others. At the end a
    summary table (and DIR/summary.json); the exit status is 1 when any request failed.

    \b
    Example:
      spm-planner batch requests/ -o plans/ --workers 2
    """
    from rich.console import Console
    from rich.markup import escape
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn
    from rich.table import Table

    if fmt == "mcap" and "mcap" not in _outputs():
        raise click.BadParameter("mcap is not an output of this version", param_hint="--format")
    items = collect(requests)
    if not items:
        raise click.UsageError("no requests found (*.json, *.jsonl)")
    out.mkdir(parents=True, exist_ok=True)
    err = Console(stderr=True)
    started = time.perf_counter()
    columns = ("{task.description}", BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, console=err) as progress:
        asyncio.run(_run_batch(items, out, workers, None if fmt == "json" else fmt, progress))
    elapsed = time.perf_counter() - started
    rows = [item.row() for item in items]
    (out / "summary.json").write_text(json.dumps(rows, indent=2, allow_nan=False) + "\n")
    table = Table(title=f"{len(items)} requests in {elapsed:.1f} s ({workers} workers)")
    for name in SUMMARY_COLUMNS:
        table.add_column(escape(name))  # "[s]" would be rich markup
    for item in items:
        cells = (
            item.name,
            item.status,
            _number(item.duration),
            _number(item.torque_ratio),
            _number(item.velocity_ratio),
            _number(item.solve_time, 3),
            item.output or (item.detail or ""),
        )
        table.add_row(*(escape(cell) for cell in cells))
    Console(width=max(SUMMARY_WIDTH, err.width)).print(table)
    if any(item.status != "ok" for item in items):
        raise SystemExit(EXIT_SOME_FAILED)


# ------------------------------------------------------------------------------ look-ups


def _look_up(route: str, body: dict[str, Any]) -> None:
    from api.routes import model as routes
    from api.schemas import FKRequest, IKRequest
    from planner.errors import PlannerError

    raw = json.dumps(body).encode()
    path = f"/v1/{route}"
    try:
        request = _validate(IKRequest if route == "ik" else FKRequest, raw, path)
        try:
            response = routes.ik(request) if route == "ik" else routes.fk(request)
        except PlannerError as exc:
            raise _problem(exc, raw, path) from None
    except RequestFailed as failed:
        sys.stderr.buffer.write(failed.body + b"\n")
        raise SystemExit(failed.exit_code) from None
    click.echo(response.model_dump_json(exclude_none=True))


def _poses(values: tuple[str, ...], name: str) -> list[list[float]]:
    poses = [_pair(v, name) for v in values]
    return [p for p in poses if p is not None]


_LOOK_UP = {"ignore_unknown_options": True}  # so that -10,5 is a pose, not an option


@cli.command(context_settings=_LOOK_UP)
@click.argument("orientations", nargs=-1, required=True)
@click.option("--deg", is_flag=True, help="angles in deg")
@click.option("--working-mode", type=click.Choice(["positive", "negative"]), default="positive")
@click.option("--null-unreachable", is_flag=True, help="null rows instead of an error")
def ik(orientations: tuple[str, ...], deg: bool, working_mode: str, null_unreachable: bool) -> None:
    """Actuator angles of platform orientations PHI_Y,PHI_X ... (the body of /v1/ik).

    \b
    Example:
      spm-planner ik --deg 0,0 10,-10 -25,0 --null-unreachable
    """
    body: dict[str, Any] = {
        "orientations": _poses(orientations, "ORIENTATIONS"),
        "angle_unit": "deg" if deg else "rad",
        "working_mode": working_mode,
    }
    if null_unreachable:
        body["on_unreachable"] = "null"
    _look_up("ik", body)


@cli.command(context_settings=_LOOK_UP)
@click.argument("actuators", nargs=-1, required=True)
@click.option("--deg", is_flag=True, help="angles in deg")
def fk(actuators: tuple[str, ...], deg: bool) -> None:
    """Platform orientations of actuator angles THETA1,THETA2 ... (the body of /v1/fk).

    \b
    Example:
      spm-planner fk --deg 56.22,56.22
    """
    _look_up(
        "fk", {"actuators": _poses(actuators, "ACTUATORS"), "angle_unit": "deg" if deg else "rad"}
    )


# ------------------------------------------------------------------------------ serve, bench


@cli.command()
@click.option("--host", default="127.0.0.1", show_default=True)
@click.option("--port", type=int, default=8000, show_default=True)
def serve(host: str, port: int) -> None:
    """Serve the API and the playground (http://HOST:PORT/), as ``make serve`` does."""
    import uvicorn

    uvicorn.run("api.main:app", host=host, port=port)


@cli.command(context_settings={"ignore_unknown_options": True, "allow_extra_args": True})
@click.argument("name", type=click.Choice(BENCHMARKS))
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    required=True,
    help="directory for the benchmark's json, md and figures",
)
@click.argument("extra", nargs=-1, type=click.UNPROCESSED)
def bench(name: str, out: Path, extra: tuple[str, ...]) -> None:
    """Run a benchmark (python -m benchmarks.NAME --out DIR); other options go to it.

    \b
    Example:
      spm-planner bench paper --out out/bench --quick
    """
    import importlib

    from rich.console import Console
    from rich.progress import Progress, SpinnerColumn, TimeElapsedColumn

    _find_benchmarks()
    try:
        module = importlib.import_module(f"benchmarks.{name}")
    except ImportError as exc:
        raise click.ClickException(
            f"the benchmarks are not importable ({exc}): they live in the project's checkout, "
            "not in the installed package; run from the checkout"
        ) from None
    columns = (SpinnerColumn(), "{task.description}", TimeElapsedColumn())
    with Progress(*columns, console=Console(stderr=True), transient=True) as progress:
        progress.add_task(f"benchmarks.{name}", total=None)
        code = int(module.main(["--out", str(out), *extra]) or 0)
    raise SystemExit(code)


def _find_benchmarks() -> None:
    """Put the checkout holding ``benchmarks/`` on sys.path: the working directory, or the one
    this (editable) package was installed from. The console script's sys.path has neither."""
    import api

    for root in (Path.cwd(), Path(api.__file__).resolve().parent.parent):
        if (root / "benchmarks" / "__init__.py").is_file():
            if str(root) not in sys.path:
                sys.path.insert(0, str(root))
            return


def main() -> None:
    """The console script ``spm-planner``."""
    cli(prog_name="spm-planner")


if __name__ == "__main__":
    main()
