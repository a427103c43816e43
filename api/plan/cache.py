"""Recent plan results, kept in the server process: one solve per plan, whatever the format.

Solves are deterministic, so a plan is keyed by its canonical request: the job's
``PlanInput`` (SI, after validation), without how it is rendered (``render_key``: output,
angle_unit, joint names). The cache
keeps each plan's ``PlanResult`` (plain arrays, the worker's own result) and the bodies already
rendered from it, least recently used first out, within ``max_bytes`` [B] of arrays and bodies.
A second format of a cached plan is only rendered (in a worker, from the cached arrays), and
requests for a plan that is being solved wait for that solve instead of starting another.

Each result is kept pickled, one bytes object, not as its objects (its stats alone are dozens
of dicts and lists): the garbage collector traverses every container the server holds at each
full collection, and a cache of small plans holds thousands. Measured in a 100 s toppra loop of
benchmarks.replan (2026-12-21, re-plans sampled at 10 ms, 1,818 of them kept, 65,000 objects
the collector traversed): a full collection of the server process took 41-80 ms of CPU and
freed nothing, the event loop held up as long. A hit unpickles its result (tens of microseconds).

It lives in the server process, on its event loop (one per server process), so it is sound with
any number of solver processes: they never share state, they only return results. With
``uvicorn --workers N`` every server process has a cache of its own.
"""

from __future__ import annotations

import asyncio
import dataclasses
import hashlib
import pickle
from collections import OrderedDict
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field

import numpy as np

from api.plan.job import PlanJob
from api.plan.result import PlanResult, Rendered

__all__ = ["PlanCache", "RenderKey", "plan_key", "render_key"]

ENTRY_OVERHEAD = 2048  # [B] counted per entry besides its arrays and bodies (dicts, objects)

RenderKey = tuple[str, ...]  # (output, angle_unit, joint names): how a body was rendered


def plan_key(job: PlanJob) -> bytes:
    """The canonical request of ``job``: its SI input, without how it is rendered."""
    return hashlib.sha256(pickle.dumps(job.input, protocol=pickle.HIGHEST_PROTOCOL)).digest()


def render_key(job: PlanJob) -> RenderKey:
    """How ``job``'s body is rendered: its output format, angle unit and joint names."""
    return (job.output, job.angle_unit, *job.joint_names)


def _result_bytes(result: PlanResult) -> int:
    arrays = [getattr(result.sample, f.name) for f in dataclasses.fields(result.sample)]
    arrays.append(result.waypoint_times)
    return ENTRY_OVERHEAD + sum(np.asarray(a).nbytes for a in arrays)


@dataclass
class _Entry:
    result: bytes  # the PlanResult, pickled (the module docstring says why)
    rendered: dict[RenderKey, Rendered] = field(default_factory=dict)
    size: int = 0  # [B]


class PlanCache:
    """At most ``max_bytes`` [B] of recent results (0: keep nothing, solve every request)."""

    def __init__(self, max_bytes: int) -> None:
        self.max_bytes = max_bytes
        self.size = 0  # [B] now held
        self._entries: OrderedDict[bytes, _Entry] = OrderedDict()
        self._solving: dict[bytes, asyncio.Future[PlanResult]] = {}

    def __len__(self) -> int:
        return len(self._entries)

    def get(self, key: bytes) -> PlanResult | None:
        entry = self._entries.get(key)
        if entry is None:
            return None
        self._entries.move_to_end(key)
        result: PlanResult = pickle.loads(entry.result)
        return result

    def rendered(self, key: bytes, render: RenderKey) -> Rendered | None:
        """A body already rendered from the cached plan ``key``."""
        entry = self._entries.get(key)
        return None if entry is None else entry.rendered.get(render)

    def put(self, key: bytes, result: PlanResult, render: RenderKey, body: Rendered) -> None:
        """Keep ``result`` and one body rendered from it; drop the oldest beyond max_bytes."""
        entry = self._entries.get(key)
        if entry is None:
            pickled = pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL)
            entry = _Entry(pickled, size=_result_bytes(result))
            self._entries[key] = entry
            self.size += entry.size
        if render not in entry.rendered:
            entry.rendered[render] = body
            entry.size += len(body.body)
            self.size += len(body.body)
        self._entries.move_to_end(key)
        while self.size > self.max_bytes and self._entries:
            _, dropped = self._entries.popitem(last=False)
            self.size -= dropped.size

    async def solve_once(
        self, key: bytes, solve: Callable[[], Awaitable[tuple[PlanResult, Rendered]]]
    ) -> tuple[PlanResult, Rendered | None]:
        """The plan ``key``: cached, or being solved by another request (then its body is None),
        or solved now by ``solve()``. What ``solve`` raises is raised to every waiter."""
        cached = self.get(key)
        if cached is not None:
            return cached, None
        pending = self._solving.get(key)
        if pending is not None:
            return await asyncio.shield(pending), None
        future: asyncio.Future[PlanResult] = asyncio.get_running_loop().create_future()
        self._solving[key] = future
        try:
            result, body = await solve()
        except BaseException as exc:
            future.set_exception(exc if isinstance(exc, Exception) else RuntimeError("cancelled"))
            future.exception()  # retrieved: no "never retrieved" warning without waiters
            raise
        else:
            future.set_result(result)
            return result, body
        finally:
            del self._solving[key]
