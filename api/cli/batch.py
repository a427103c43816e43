"""``spm-planner batch``: many plan requests in the service's solver processes.

Requests come from files, JSON-lines files and directories (``collect``); each is validated and
converted as the service does (api.cli.request), then solved and rendered by the service's own
worker task (``api.plan.worker.solve_and_render``) in an ``api.plan.pool.SolverPool``, the
progress shown by a rich progress bar. Each request gets one output file, or its problem;
``summary`` is the table of them all (duration, peak ratios, solve time, status).
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from api.cli.request import RequestFailed, plan_job, problem

__all__ = ["BATCH_QUEUE_TIMEOUT", "SUMMARY_COLUMNS", "Item", "collect", "run_batch", "summary"]

EXTENSIONS = {"json": ".json", "joint_trajectory": ".json", "csv": ".csv", "png": ".png"}
BATCH_QUEUE_TIMEOUT = 7 * 24 * 3600.0  # [s] a batch's request waits for a solver process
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


async def run_batch(
    items: list[Item], out: Path, workers: int, output: str | None, progress: Any
) -> None:
    from api.plan.pool import SolverPool, WorkerTimeout
    from api.plan.worker import solve_and_render  # what the service's solver processes run
    from api.settings import Settings
    from planner.errors import PlannerError, SolverTimeout

    settings = Settings.from_env()
    pool = SolverPool(workers, BATCH_QUEUE_TIMEOUT)
    task = progress.add_task("planning", total=len(items))

    def failed(item: Item, refused: RequestFailed) -> None:
        item.status = str(refused.problem.get("type", "error")).rsplit("/", 1)[-1]
        item.detail = str(refused.problem.get("detail", ""))
        target = out / f"{item.name}.problem.json"
        target.write_bytes(refused.body + b"\n")
        item.output = target.name

    async def one(item: Item) -> None:
        try:
            job = plan_job(item.raw, output)
            try:
                result, rendered = await pool.run(
                    solve_and_render, job, job.input.time_limit + settings.solve_margin
                )
            except WorkerTimeout:
                raise SolverTimeout(
                    f"the plan did not finish within its time_limit of {job.input.time_limit:g} s "
                    f"and the margin of {settings.solve_margin:g} s",
                    field="time_limit",
                ) from None
            except PlannerError as exc:
                raise problem(exc, item.raw, "/v1/plan") from None
            target = out / f"{item.name}{EXTENSIONS.get(job.output, '.' + job.output)}"
            target.write_bytes(rendered.body)
            v = result.verification
            item.status, item.output = "ok", target.name
            item.duration = result.duration
            item.torque_ratio = max(v.max_torque_ratio)
            item.velocity_ratio = max(v.max_velocity_ratio)
            solve_time = result.stats.get("solve_time")
            item.solve_time = float(solve_time) if isinstance(solve_time, int | float) else None
        except RequestFailed as refused:
            failed(item, refused)
        except SolverTimeout as exc:
            failed(item, problem(exc, item.raw, "/v1/plan"))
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
