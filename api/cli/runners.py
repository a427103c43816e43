"""Where ``spm-planner batch`` plans: the service's solver processes here, or a Dask cluster.

A runner solves and renders one ``PlanJob`` with the service's own worker task
(``api.plan.worker.solve_and_render``) and says how many it can have in flight (``slots``):

- ``LocalRunner(workers)``: an ``api.plan.pool.SolverPool`` of ``workers`` processes, as the
  service plans (spawned, BLAS on one thread, a plan past its ``time_limit`` plus the margin
  stopped with its process, a process over ``SPM_WORKER_MAX_RSS_MB`` replaced).
- ``ClusterRunner(address)``: the tasks go to the Dask scheduler at ``address``
  (``tcp://HOST:PORT``) through a ``distributed.Client``'s executor; each cluster worker imports
  this project to run them. Its slots are the cluster's threads (at start; at least one worker
  is waited for, CLUSTER_WAIT), unless given. A plan past its bound is reported as past its time
  limit and its task cancelled; a task cannot be stopped in the middle on a Dask worker, so the
  planner's own ``time_limit`` is what bounds it there.

``solve`` raises what the task raised (a ``PlannerError``), or ``WorkerTimeout`` past the bound;
``abandon`` gives up what is in flight at once (a second Ctrl-C); ``close`` releases the runner.
"""

from __future__ import annotations

import asyncio
import concurrent.futures as cf
from typing import TYPE_CHECKING, Any, Protocol, cast

if TYPE_CHECKING:
    from api.plan.job import PlanJob
    from api.plan.result import PlanResult, Rendered

__all__ = ["BATCH_QUEUE_TIMEOUT", "CLUSTER_WAIT", "ClusterRunner", "LocalRunner", "Runner"]

BATCH_QUEUE_TIMEOUT = 7 * 24 * 3600.0  # [s] a batch's request waits for a solver process
CLUSTER_WAIT = 60.0  # [s] for the scheduler to answer and to have a worker

Solved = tuple["PlanResult", "Rendered"]


class Runner(Protocol):
    slots: int  # [-] plans in flight at once
    description: str  # for the summary's title

    async def solve(self, job: PlanJob, bound: float) -> Solved: ...

    def abandon(self) -> None: ...

    def close(self) -> None: ...


class LocalRunner:
    """The service's solver processes, ``workers`` of them, in this machine."""

    def __init__(self, workers: int, max_rss: int | None = None) -> None:
        from api.plan.pool import SolverPool

        self.pool = SolverPool(workers, BATCH_QUEUE_TIMEOUT, max_rss=max_rss)
        self.slots = workers
        self.description = f"{workers} workers"

    async def solve(self, job: PlanJob, bound: float) -> Solved:
        from api.plan.worker import solve_and_render

        return await self.pool.run(solve_and_render, job, bound)

    def abandon(self) -> None:
        self.pool.close()  # the plans still running end at once (WorkerFailed)

    def close(self) -> None:
        self.pool.close()


class ClusterRunner:
    """The workers of the Dask cluster whose scheduler is at ``address``."""

    def __init__(self, address: str, slots: int | None = None) -> None:
        from distributed import Client

        # distributed is untyped: its client is Any here
        self.client: Any = cast(Any, Client(address, timeout=CLUSTER_WAIT))  # type: ignore[no-untyped-call]
        try:
            self.client.wait_for_workers(1, timeout=CLUSTER_WAIT)
            threads = sum(self.client.nthreads().values())
        except BaseException:
            self.client.close()
            raise
        self.slots = slots if slots is not None else max(1, threads)
        self.executor: Any = self.client.get_executor(pure=False)
        self.description = f"dask cluster at {address}, {self.slots} in flight"

    async def solve(self, job: PlanJob, bound: float) -> Solved:
        from api.plan.pool import WorkerTimeout
        from api.plan.worker import solve_and_render

        future: cf.Future[Solved] = self.executor.submit(solve_and_render, job)
        try:
            return await asyncio.wait_for(asyncio.wrap_future(future), bound)
        except TimeoutError:  # wait_for cancelled the future, and so the task
            raise WorkerTimeout(f"the task did not finish within {bound:g} s") from None

    def abandon(self) -> None:
        self.executor.shutdown(wait=False)  # cancels every task still pending or running

    def close(self) -> None:
        self.client.close()
