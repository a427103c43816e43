"""The command line, ``spm-planner``: a thin layer over the service's own request models.

    spm-planner plan REQUEST.json [-o OUT]     one plan: the body of POST /v1/plan in, its
                                               response out (OUT's suffix picks the format)
    spm-planner batch REQUESTS... -o DIR       many plans in the service's solver processes
    spm-planner ik / fk POSE...                quick look-ups (the bodies of /v1/ik, /v1/fk)
    spm-planner serve                          the service (what ``make serve`` runs)
    spm-planner bench paper|planners|perf      the benchmarks

A request is validated by ``api.schemas.PlanRequest`` and converted by ``api.convert`` as the
route does, planned and rendered by ``api.plan.worker``; an error is rendered by the service's own
problem handlers (``api.problems``), so the bytes on stdout or stderr are the service's.

Exit status: 0 success; 2 bad input (the service's 422 invalid-input or unreachable, or a
usage error); 3 the solver failed (infeasible, solver-failed, time limit); ``batch`` exits 1
when any request failed. Heavy imports (numpy, the planner) happen inside the commands, so that
a solver process of ``batch`` pins its BLAS threads before numpy is imported (api.plan.pool).
"""

from __future__ import annotations

import asyncio
import json
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from api.cli.batch import collect, run_batch, summary
from api.cli.request import (
    EXIT_SOME_FAILED,
    RequestFailed,
    build_request,
    output_for,
    outputs,
    pair,
    plan_job,
    problem,
    validate,
)

if TYPE_CHECKING:
    from api.plan.job import PlanJob
    from api.plan.result import Rendered

__all__ = ["BENCHMARKS", "cli", "main"]

BENCHMARKS = ("paper", "planners", "perf")
SUMMARY_WIDTH = 110  # [characters] of the summary table at least, also when piped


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
@click.option(
    "--start-position", help="start at these actuator angles [angle_unit] (a moving robot's)"
)
@click.option("--start-velocity", help="the start's actuator rates [angle_unit/s], e.g. 0.5,-1")
@click.option("--start-acceleration", help="the start's actuator accelerations [angle_unit/s^2]")
@click.option(
    "--fallback",
    type=click.Choice(["allow", "never"]),
    help="never: the method's error instead of another method's plan",
)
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
    from api.plan.worker import solve_and_render

    flags["path"] = flags.pop("path_kind")
    raw = build_request(request, flags, waypoints)
    wanted = output_for(output, fmt)
    try:
        job = plan_job(raw, wanted)
        rendered = _run_plan(solve_and_render, job, raw)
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
    """``fn(job)``'s rendered body (``fn``: the worker's ``solve_and_render``), or its problem."""
    from planner.errors import PlannerError

    try:
        solved: tuple[Any, Rendered] = fn(job)
    except PlannerError as exc:
        raise problem(exc, raw, "/v1/plan") from None
    return solved[1]


# ------------------------------------------------------------------------------ batch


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
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

    if fmt == "mcap" and "mcap" not in outputs():
        raise click.BadParameter("mcap is not an output of this version", param_hint="--format")
    items = collect(requests)
    if not items:
        raise click.UsageError("no requests found (*.json, *.jsonl)")
    out.mkdir(parents=True, exist_ok=True)
    err = Console(stderr=True)
    started = time.perf_counter()
    columns = ("{task.description}", BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, console=err) as progress:
        asyncio.run(run_batch(items, out, workers, None if fmt == "json" else fmt, progress))
    elapsed = time.perf_counter() - started
    rows = [item.row() for item in items]
    (out / "summary.json").write_text(json.dumps(rows, indent=2, allow_nan=False) + "\n")
    title = f"{len(items)} requests in {elapsed:.1f} s ({workers} workers)"
    Console(width=max(SUMMARY_WIDTH, err.width)).print(summary(items, title))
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
        request = validate(IKRequest if route == "ik" else FKRequest, raw, path)
        try:
            response = routes.ik(request) if route == "ik" else routes.fk(request)
        except PlannerError as exc:
            raise problem(exc, raw, path) from None
    except RequestFailed as failed:
        sys.stderr.buffer.write(failed.body + b"\n")
        raise SystemExit(failed.exit_code) from None
    click.echo(response.model_dump_json(exclude_none=True))


def _poses(values: tuple[str, ...], name: str) -> list[list[float]]:
    poses = [pair(v, name) for v in values]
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
        module = importlib.import_module(f"benchmarks.{name}.run")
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
