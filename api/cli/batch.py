"""``spm-planner batch``: many plan requests, planned here or on a Dask cluster; resumable.

Requests come from files, JSON-lines files and directories (``collect``); each is validated and
converted as the service does (api.cli.request), then solved and rendered by the service's own
worker task (``api.plan.worker.solve_and_render``) on a runner (api.cli.runners: the service's
solver processes here, or the workers of a Dask cluster), ``runner.slots`` at a time, the
progress shown by a rich progress bar. Each request gets one output file, or its problem;
``summary`` is the table of them all (duration, peak ratios, solve time, status).

Resumable (api.cli.resume): every output is written whole (a temporary file, then renamed) and
then recorded with its request's key (the sha256 of the canonical request and the format) in
``DIR/.batch/``. A run with the same arguments skips the requests whose outputs are there, whole
and made from the same request (``skip_done``), and says how many; a request changed since is
planned again, and so is one cut by its time limit or whose solver process failed.

Stopping (``run``): the first SIGINT (Ctrl-C) or SIGTERM stops taking requests and lets those in
flight finish and be written; a second one abandons them (nothing partial is left: they are
planned on the next run). Then ``summary.json`` and the table are written as after a whole run,
the requests not planned marked ``interrupted``, and the exit status is EXIT_INTERRUPTED (130).
The progress bar counts the requests planned, nothing else.
"""

from __future__ import annotations

import asyncio
import json
import math
import signal
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from api.cli.request import (
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_SOME_FAILED,
    RequestFailed,
    plan_job,
    problem,
)
from api.cli.resume import (
    Record,
    done,
    remove_stale,
    remove_temporaries,
    request_key,
    write_whole,
)

if TYPE_CHECKING:
    from api.cli.runners import Runner
    from api.plan.result import PlanResult

__all__ = [
    "SUMMARY_COLUMNS",
    "SUMMARY_FILE",
    "Item",
    "Stop",
    "collect",
    "run",
    "run_batch",
    "skip_done",
    "summary",
]

EXTENSIONS = {"json": ".json", "joint_trajectory": ".json", "csv": ".csv", "png": ".png"}
PROBLEM_SUFFIX = ".problem.json"
# the file names a request's output may have had in an earlier run, by suffix
OUTPUT_SUFFIXES = (".json", ".csv", ".png", ".mcap", PROBLEM_SUFFIX)
SUMMARY_FILE = "summary.json"
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
SUMMARY_WIDTH = 110  # [characters] of the summary table at least, also when piped
SUMMARY_COLUMNS = (
    "request",
    "status",
    "duration [s]",
    "torque ratio",
    "velocity ratio",
    "solve [s]",
    "output",
)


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
    key: str = ""  # api.cli.resume.request_key of raw and the output format
    skipped: bool = False  # its output is an earlier run's, kept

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
            "skipped": self.skipped,
            "request_sha256": self.key,
        }

    def keep(self, row: dict[str, Any]) -> None:
        """Take an earlier run's ``row`` of this request (its output is kept)."""
        self.status, self.output, self.detail = row["status"], row["output"], row.get("detail")
        self.duration, self.solve_time = row.get("duration"), row.get("solve_time")
        self.torque_ratio = row.get("max_torque_ratio")
        self.velocity_ratio = row.get("max_velocity_ratio")
        self.skipped = True

    def solved(self, result: PlanResult) -> None:
        """Take the figures of its plan."""
        v = result.verification
        self.status = "ok"
        self.duration = result.duration
        self.torque_ratio = max(v.max_torque_ratio)
        self.velocity_ratio = max(v.max_velocity_ratio)
        solve_time = result.stats.get("solve_time")
        self.solve_time = float(solve_time) if isinstance(solve_time, int | float) else None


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


def skip_done(items: Sequence[Item], out: Path, output: str | None) -> int:
    """Key every item; take the row of each whose output an earlier run left whole
    (api.cli.resume.done). The number of them. A killed run's temporary files are removed."""
    remove_temporaries(out)
    skipped = 0
    for item in items:
        item.key = request_key(item.raw, output)
        record = done(out, item.name, item.key)
        if record is not None:
            item.keep(record.row)
            skipped += 1
    return skipped


def _keep(item: Item, out: Path, target: Path, data: bytes) -> None:
    """Write ``item``'s output whole, remove what an earlier run wrote instead, record it."""
    previous = Record.read(out, item.name)
    write_whole(target, data)
    item.output = target.name
    candidates = tuple(f"{item.name}{suffix}" for suffix in OUTPUT_SUFFIXES)
    if previous is not None and Path(previous.output).name == previous.output:
        candidates += (previous.output,)
    remove_stale(out, item.name, target.name, candidates)
    Record.of_output(item.key, target, data, item.row()).write(out, item.name)


def _failed(item: Item, out: Path, refused: RequestFailed) -> None:
    item.status = str(refused.problem.get("type", "error")).rsplit("/", 1)[-1]
    item.detail = str(refused.problem.get("detail", ""))
    _keep(item, out, out / f"{item.name}{PROBLEM_SUFFIX}", refused.body + b"\n")


async def _plan_one(
    item: Item, out: Path, runner: Runner, output: str | None, margin: float
) -> None:
    """Plan ``item`` on ``runner`` and write its output, or its problem."""
    from api.plan.pool import WorkerTimeout
    from planner.errors import PlannerError, SolverTimeout

    try:
        job = plan_job(item.raw, output)
        try:
            result, rendered = await runner.solve(job, job.input.time_limit + margin)
        except WorkerTimeout:
            raise SolverTimeout(
                f"the plan did not finish within its time_limit of {job.input.time_limit:g} s "
                f"and the margin of {margin:g} s",
                field="time_limit",
            ) from None
        except PlannerError as exc:
            raise problem(exc, item.raw, "/v1/plan") from None
        item.solved(result)
        extension = EXTENSIONS.get(job.output, "." + job.output)
        _keep(item, out, out / f"{item.name}{extension}", rendered.body)
    except RequestFailed as refused:
        _failed(item, out, refused)
    except SolverTimeout as exc:
        _failed(item, out, problem(exc, item.raw, "/v1/plan"))
    except Exception as exc:  # a worker that died, ...: reported, the others go on
        task = asyncio.current_task()
        if task is not None and task.cancelling():  # abandoned: the failure is the abandoning
            raise asyncio.CancelledError from exc
        item.status, item.detail = "error", f"{type(exc).__name__}: {exc}"


@dataclass
class Stop:
    """The stop signals received: the first stops taking requests, the second abandons the
    requests in flight (``abandon`` is set)."""

    signals: int = 0
    abandon: asyncio.Event = field(default_factory=asyncio.Event)
    on_first: Callable[[], object] | None = None  # at the first signal (the progress bar)

    def __call__(self) -> None:
        self.signals += 1
        if self.signals == 1 and self.on_first is not None:
            self.on_first()
        if self.signals >= 2:
            self.abandon.set()


async def run_batch(
    items: Sequence[Item],
    out: Path,
    runner: Runner,
    output: str | None,
    progress: Any,
    stop: Stop | None = None,
    margin: float | None = None,
) -> None:
    """Plan the items not skipped, ``runner.slots`` at a time, until all are planned or
    ``stop`` says (module docstring); the ones not planned are marked ``interrupted``."""
    if margin is None:
        from api.settings import Settings

        margin = Settings.from_env().solve_margin
    stop = Stop() if stop is None else stop
    todo = [item for item in items if not item.skipped]
    task = progress.add_task("planning", total=len(todo))
    queue = iter(todo)
    in_flight: set[str] = set()
    stop.on_first = lambda: progress.update(
        task, description=f"stopping: {len(in_flight)} in flight (again: abandon them)"
    )

    async def feed() -> None:
        while not stop.signals:
            item = next(queue, None)
            if item is None:
                return
            in_flight.add(item.name)
            await _plan_one(item, out, runner, output, margin)
            in_flight.discard(item.name)
            progress.advance(task)

    feeders = [asyncio.ensure_future(feed()) for _ in range(min(runner.slots, len(todo)))]
    abandoned = asyncio.ensure_future(stop.abandon.wait())
    try:
        if feeders:
            everything = asyncio.gather(*feeders)
            await asyncio.wait((everything, abandoned), return_when=asyncio.FIRST_COMPLETED)
            if everything.done():
                everything.result()  # a failure of the batch itself (each plan's is caught)
        if stop.abandon.is_set():
            for feeder in feeders:
                feeder.cancel()
            runner.abandon()
            await asyncio.gather(*feeders, return_exceptions=True)
    finally:
        abandoned.cancel()
    for item in todo:
        if item.status == "pending" or item.name in in_flight:
            item.status, item.output = "interrupted", None
            item.detail = "stopped before it was planned; planned on the next run"


def _number(value: float | None, digits: int = 4) -> str:
    return "–" if value is None or not math.isfinite(value) else f"{value:.{digits}g}"


def summary(items: Sequence[Item], title: str) -> Any:
    """The rich Table of a batch: one row per request (SUMMARY_COLUMNS)."""
    from rich.markup import escape
    from rich.table import Table

    table = Table(title=title)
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
    return table


async def _run_stoppable(
    items: Sequence[Item], out: Path, runner: Runner, output: str | None, progress: Any
) -> Stop:
    """``run_batch`` with SIGINT and SIGTERM taken as stop signals while it runs."""
    stop = Stop()
    loop = asyncio.get_running_loop()
    for signum in STOP_SIGNALS:
        loop.add_signal_handler(signum, stop)
    try:
        await run_batch(items, out, runner, output, progress, stop)
    finally:
        for signum in STOP_SIGNALS:
            loop.remove_signal_handler(signum)
    return stop


def run(items: Sequence[Item], out: Path, runner: Runner, output: str | None) -> int:
    """The whole command after its arguments: skip what is done, plan the rest on ``runner``
    (closed at the end), write ``summary.json`` and print the table; the exit status."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

    err = Console(stderr=True)
    skipped = skip_done(items, out, output)
    if skipped:
        err.print(
            f"skipped {skipped} of {len(items)} requests: their outputs in {out} are whole "
            "and from the same requests"
        )
    started = time.perf_counter()
    columns = ("{task.description}", BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    try:
        with Progress(*columns, console=err) as progress:
            stop = asyncio.run(_run_stoppable(items, out, runner, output, progress))
    finally:
        runner.close()
    elapsed = time.perf_counter() - started
    rows = [item.row() for item in items]
    write_whole(out / SUMMARY_FILE, json.dumps(rows, indent=2, allow_nan=False).encode() + b"\n")
    title = f"{len(items)} requests in {elapsed:.1f} s ({runner.description})"
    interrupted = sum(item.status == "interrupted" for item in items)
    if skipped or interrupted:
        title += f": {skipped} skipped, {interrupted} not planned"
    Console(width=max(SUMMARY_WIDTH, err.width)).print(summary(items, title))
    if stop.signals:
        return EXIT_INTERRUPTED
    return EXIT_SOME_FAILED if any(item.status != "ok" for item in items) else EXIT_OK
