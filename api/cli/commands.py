"""The command line, ``spm-planner``: a thin layer over the service's own request models.

    spm-planner plan REQUEST.json [-o OUT]     one plan: the body of POST /v1/plan in, its
                                               response out (OUT's suffix picks the format)
    spm-planner batch REQUESTS... -o DIR       many plans in the service's solver processes (or
                                               on a Dask cluster), resumable
    spm-planner ik / fk POSE...                quick look-ups (the bodies of /v1/ik, /v1/fk)
    spm-planner workspace [REQUEST.json]       the workspace map (the body of /v1/workspace):
                                               a text summary, its JSON or its picture
    spm-planner size REQUEST.json --candidates C.json
                                               candidate drives sized for a plan (the body of
                                               /v1/sizing): a table or its JSON
    spm-planner replay REQUEST.json            the plan replayed in MuJoCo with its drive and
                                               force range: tracking and saturation
    spm-planner mjcf                           the mechanism's MuJoCo model (GET
                                               /v1/mechanism/mjcf)
    spm-planner serve                          the service (what ``make serve`` runs)
    spm-planner bench paper|planners|perf      the benchmarks

A request is validated by ``api.schemas.PlanRequest`` and converted by ``api.convert`` as the
route does, planned and rendered by ``api.plan.worker``; an error is rendered by the service's own
problem handlers (``api.problems``), so the bytes on stdout or stderr are the service's. With
``--url`` (plan, ik, fk, workspace, size) the request goes to a running service instead, and what it
answers is printed as it is (api.cli.remote). ``--mechanism`` and ``--working-mode`` set those
members of the request on every command.

Exit status: 0 success; 2 bad input (the service's 422 invalid-input or unreachable, or a
usage error; ``replay`` without mujoco); 3 the solver failed (infeasible, solver-failed, time
limit); ``batch`` exits 1 when any request failed, 130 when it was stopped (SIGINT, SIGTERM);
``replay`` exits 4 when a step of the run saturated. Heavy imports (numpy, the
planner) happen inside the commands, so that a solver process of ``batch`` pins its BLAS
threads before numpy is imported (api.plan.pool), and each command imports only what it uses:
``plan`` solves its one request in process, without a pool, fastapi or matplotlib unless it
renders a problem or a picture, and without scipy (the paths' splines are planner.spline's);
its imports and its request's validation run with the garbage collector off (their objects
then frozen out of later collections in the console script's own process), with its
dataclasses' methods from their bytecode cache (api.cli.dataclass_code) and no pydantic plugin
looked for (benchmarks/perf/cli.py measures it against Python's own import of numpy and scipy,
docs/cli.md the breakdown). ``plan`` also
runs the toppra method's two scans interpreted (``NUMBA_DISABLE_JIT=1`` unless the environment
sets it), so that numba is not even imported: its import and the loading of their compiled
code, cached or not, cost a one-shot process more than half a second, while one plan's scans
take milliseconds as Python, with the same results bit for bit (the same double operations in
the same order, planner.planners.reachability). The service's and ``batch``'s solver
processes, which plan many times, keep them compiled.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from api.cli.mjcf import mjcf
from api.cli.one_shot import (
    console_script,
    interpreted_scans,
    is_console_script,
    one_blas_thread,
    one_shot,
    uncollected,
)
from api.cli.options import (
    WORKING_MODES,
    emit,
    fail,
    mechanism_option,
    plan_request_options,
    url_option,
    working_mode_option,
)
from api.cli.replay import replay
from api.cli.request import (
    EXIT_OK,
    RequestFailed,
    members_of,
    output_for,
    outputs,
    pair,
    plan_body,
    plan_job,
    problem,
    validate,
)
from api.cli.sizing import size
from api.cli.workspace import OUTPUTS, SUFFIXES, workspace_request

if TYPE_CHECKING:
    from api.cli.runners import Runner
    from api.plan.job import PlanJob
    from api.plan.result import Rendered

__all__ = ["BENCHMARKS", "cli", "main"]

BENCHMARKS = ("paper", "planners", "perf")
DEFAULT_BATCH_WORKERS = 2  # [-] solver processes of ``batch`` here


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
    type=click.Choice(["json", "joint_trajectory", "csv", "png", "mcap"]),
    help="the format, whatever the suffix (default: from -o, else json; joint_trajectory: "
    "the JSON of format joint_trajectory)",
)
@plan_request_options
@url_option
def plan(
    request: Path | None,
    output: Path | None,
    fmt: str | None,
    waypoints: Path | None,
    url: str | None,
    **flags: Any,
) -> None:
    """Plan REQUEST.json (the body of POST /v1/plan) and print or write the response.

    \b
    Examples:
      spm-planner plan request.json -o plan.csv
      spm-planner plan --waypoints path.csv --deg --torque 2.5,2.5 --velocity 114.6,114.6
      spm-planner plan request.json --url http://127.0.0.1:8000 -o plan.json
    """
    if fmt == "joint_trajectory":
        flags["format"], fmt = "joint_trajectory", "json"
    with one_blas_thread():
        raw = plan_body(request, flags, waypoints)
        wanted = output_for(output, fmt)
        try:
            if url is not None:
                from api.cli.remote import post

                body = post(url, "/v1/plan" if wanted is None else f"/v1/plan.{wanted}", raw)
            else:
                with one_shot("plan"), interpreted_scans():
                    with uncollected():
                        from api.plan.worker import solve_and_render

                        job = plan_job(raw, wanted)
                    body = _run_plan(solve_and_render, job, raw).body
        except RequestFailed as failed:
            fail(failed)
    emit(body, output)
    _end_one_shot()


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
    default=None,
    help="solver processes [default: 2]; with --scheduler, plans in flight on the cluster "
    "[default: its threads]",
)
@click.option(
    "--scheduler",
    metavar="tcp://HOST:PORT",
    help="plan on the workers of this Dask scheduler instead of here",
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
@mechanism_option
@working_mode_option
def batch(
    requests: tuple[Path, ...],
    out: Path,
    workers: int | None,
    scheduler: str | None,
    fmt: str,
    mechanism: str | None,
    working_mode: str | None,
) -> None:
    """Plan many requests (files, JSON-lines files, directories) in solver processes.

    Each request gets DIR/NAME.json (or .csv, .png), or DIR/NAME.problem.json with the
    service's problem when it fails; a failed request does not stop the others. At the end a
    summary table (and DIR/summary.json); the exit status is 1 when any request failed.

    Resumable: outputs are written whole; run again with the same arguments, it skips the
    requests whose outputs are whole and from the same request. Ctrl-C (or SIGTERM) stops
    taking requests and lets those in flight finish (twice: abandons them), writes the
    summary and exits with 130.

    \b
    Examples:
      spm-planner batch requests/ -o plans/ --workers 2
      spm-planner batch requests/ -o plans/ --scheduler tcp://10.0.0.5:8786
    """
    from api.cli.batch import collect, run

    if fmt == "mcap" and "mcap" not in outputs():
        raise click.BadParameter("mcap is not an output of this version", param_hint="--format")
    items = collect(requests)
    if not items:
        raise click.UsageError("no requests found (*.json, *.jsonl)")
    members = {
        "mechanism": members_of(mechanism, "--mechanism"),
        "working_mode": working_mode,
    }
    for item in items:
        item.raw = _with_members(item.raw, members)
    out.mkdir(parents=True, exist_ok=True)
    code = run(items, out, _runner(scheduler, workers), None if fmt == "json" else fmt)
    if code:
        raise SystemExit(code)


def _runner(scheduler: str | None, workers: int | None) -> Runner:
    """Where ``batch`` plans: the Dask cluster of ``scheduler``, or solver processes here."""
    from api.cli.runners import ClusterRunner, LocalRunner
    from api.settings import Settings

    if scheduler is None:
        count = DEFAULT_BATCH_WORKERS if workers is None else workers
        return LocalRunner(count, Settings.from_env().worker_max_rss)
    try:
        return ClusterRunner(scheduler, workers)
    except (OSError, TimeoutError, ValueError) as exc:
        raise click.ClickException(
            f"the Dask scheduler at {scheduler} cannot be used: {exc}"
        ) from None


def _with_members(raw: bytes, members: dict[str, Any]) -> bytes:
    """The request ``raw`` with the given ``members`` (those not None) set; a body that is not
    a JSON object stays as it is, to be refused as the service refuses it."""
    given = {name: value for name, value in members.items() if value is not None}
    if not given:
        return raw
    try:
        body = json.loads(raw)
    except ValueError:
        return raw
    return json.dumps({**body, **given}).encode() if isinstance(body, dict) else raw


# ------------------------------------------------------------------------------ look-ups


def _look_up(route: str, body: dict[str, Any], url: str | None = None) -> None:
    raw = json.dumps(body).encode()
    path = f"/v1/{route}"
    try:
        if url is not None:
            from api.cli.remote import post

            text = post(url, path, raw).decode()
        else:
            with one_shot(route):
                text = _answer_look_up(route, raw, path)
    except RequestFailed as failed:
        fail(failed)
    click.echo(text)


def _answer_look_up(route: str, raw: bytes, path: str) -> str:
    from api.routes import model as routes
    from api.schemas import FKRequest, IKRequest
    from planner.errors import PlannerError

    request = validate(IKRequest if route == "ik" else FKRequest, raw, path)
    try:
        response = routes.ik(request) if route == "ik" else routes.fk(request)
    except PlannerError as exc:
        raise problem(exc, raw, path) from None
    return response.model_dump_json(exclude_none=True)


def _model_members(deg: bool, mechanism: str | None) -> dict[str, Any]:
    """The members every look-up takes: angle_unit and, when given, mechanism."""
    body: dict[str, Any] = {"angle_unit": "deg" if deg else "rad"}
    parsed = members_of(mechanism, "--mechanism")
    if parsed is not None:
        body["mechanism"] = parsed
    return body


def _poses(values: tuple[str, ...], name: str) -> list[list[float]]:
    poses = [pair(v, name) for v in values]
    return [p for p in poses if p is not None]


_LOOK_UP = {"ignore_unknown_options": True}  # so that -10,5 is a pose, not an option


@cli.command(context_settings=_LOOK_UP)
@click.argument("orientations", nargs=-1, required=True)
@click.option("--deg", is_flag=True, help="angles in deg")
@click.option("--working-mode", type=click.Choice(WORKING_MODES), default="positive")
@click.option("--null-unreachable", is_flag=True, help="null rows instead of an error")
@mechanism_option
@url_option
def ik(
    orientations: tuple[str, ...],
    deg: bool,
    working_mode: str,
    null_unreachable: bool,
    mechanism: str | None,
    url: str | None,
) -> None:
    """Actuator angles of platform orientations PHI_Y,PHI_X ... (the body of /v1/ik).

    \b
    Example:
      spm-planner ik --deg 0,0 10,-10 -25,0 --null-unreachable
    """
    body: dict[str, Any] = {
        "orientations": _poses(orientations, "ORIENTATIONS"),
        **_model_members(deg, mechanism),
        "working_mode": working_mode,
    }
    if null_unreachable:
        body["on_unreachable"] = "null"
    _look_up("ik", body, url)


@cli.command(context_settings=_LOOK_UP)
@click.argument("actuators", nargs=-1, required=True)
@click.option("--deg", is_flag=True, help="angles in deg")
@mechanism_option
@url_option
def fk(actuators: tuple[str, ...], deg: bool, mechanism: str | None, url: str | None) -> None:
    """Platform orientations of actuator angles THETA1,THETA2 ... (the body of /v1/fk; it has
    no working mode: forward kinematics gives the home pose's assembly mode).

    \b
    Example:
      spm-planner fk --deg 56.22,56.22
    """
    body = {"actuators": _poses(actuators, "ACTUATORS"), **_model_members(deg, mechanism)}
    _look_up("fk", body, url)


# ------------------------------------------------------------------------------ workspace


@cli.command(context_settings=_LOOK_UP)
@click.argument(
    "request", type=click.Path(exists=True, dir_okay=False, path_type=Path), required=False
)
@click.option("--phi-y", help="LOW,HIGH of phi_y [angle_unit], e.g. -40,40")
@click.option("--phi-x", help="LOW,HIGH of phi_x [angle_unit]")
@click.option("--step", type=float, help="the grid's spacing [angle_unit]")
@click.option("--deg", is_flag=True, help="angles in deg")
@click.option(
    "--max-condition", type=float, help="the usable region: reachable with cond(J) at most this"
)
@mechanism_option
@working_mode_option
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, path_type=Path),
    help="write here; the suffix picks the format: .txt, .json, .png",
)
@click.option(
    "-f", "--format", "fmt", type=click.Choice(OUTPUTS), help="the format (default: text)"
)
@url_option
def workspace(
    request: Path | None, output: Path | None, fmt: str | None, url: str | None, **members: Any
) -> None:
    """The workspace of a grid of platform orientations (the body of /v1/workspace): a text
    summary, the route's JSON, or its picture.

    \b
    Example:
      spm-planner workspace --deg --phi-y -40,40 --phi-x -40,40 --step 0.5 \\
        --mechanism '{"alpha1": 35, "alpha2": 40, "beta": 45}' --max-condition 10
    """
    from api.cli.workspace import answer, summary

    raw = workspace_request(request, members)
    kind = fmt or SUFFIXES.get(output.suffix.lower() if output else "", "text")
    try:
        if url is None:
            body = answer(raw, kind)
        else:
            from api.cli.remote import post

            body = post(url, "/v1/workspace.png" if kind == "png" else "/v1/workspace", raw)
            if kind == "text":
                body = summary(json.loads(body)).encode()
    except RequestFailed as failed:
        fail(failed)
    emit(body, output)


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


cli.add_command(size)  # api.cli.sizing
cli.add_command(replay)  # api.cli.replay
cli.add_command(mjcf)  # api.cli.mjcf


def _end_one_shot() -> None:
    """A one-shot plan's process ended once its output is out (``emit`` flushed stdout and
    closed any file): ``os._exit(0)`` after stdout and stderr are flushed, sparing the 20 to 30 ms
    the interpreter's teardown of every module takes (benchmarks/perf/cli.py). Nothing is left to
    run at exit: no pool, no log handler with a buffer, no temporary file. Inside another program
    (``cli`` called by a test's CliRunner or a script) it returns."""
    if is_console_script():
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(EXIT_OK)


def main() -> None:
    """The console script ``spm-planner``."""
    console_script()
    cli(prog_name="spm-planner")


if __name__ == "__main__":
    main()
