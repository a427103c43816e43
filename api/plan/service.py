"""How the service answers one plan: drain check, cache, solver process, metrics.

``PlanService.answer(job)`` is the whole of ``POST /v1/plan`` after validation:

1. While draining (api.drain) a plan is refused: ``Draining`` (503 with Retry-After); so is a
   plan of a client that already has ``SPM_CLIENT_MAX_INFLIGHT`` plans in flight:
   ``TooManyPlans`` (429, api.plan.clients; the client is api.client's ``current_client``).
2. The plan's canonical key (api.plan.cache) is looked up: a body already rendered in this format
   is returned as it is; a cached plan in another format is rendered in a solver process from
   its cached arrays; a plan being solved for another request is waited for; otherwise it is
   solved and rendered in one round trip to a solver process (api.plan.worker), and kept. A
   plan predicted cheap (api.plan.cost) may also use the solver processes kept for cheap plans
   (api.plan.pool's lanes), so that it never waits behind expensive ones.
3. What the solver process answers past the request's own ``time_limit`` is a ``SolverTimeout``
   naming ``time_limit`` (422): retrying the same request cannot succeed. A dead solver process
   is the pool's business (retried once, then ``WorkerFailed``, 503).
4. ``spm_plan_duration_seconds`` (by method, objective and status), the plan's size and the
   cache's hits and misses are recorded (api.metrics), and one log line says how it went.
"""

from __future__ import annotations

import asyncio
import logging
import time
from dataclasses import dataclass, field

from api.client import current_client
from api.drain import Drain
from api.metrics import PLAN_CACHE, PLAN_DURATION, PLAN_GRIDPOINTS
from api.plan.cache import PlanCache, plan_key, render_key
from api.plan.clients import ClientPlans
from api.plan.cost import is_cheap
from api.plan.job import PlanJob
from api.plan.pool import SolverPool, WorkerTimeout
from api.plan.result import PlanResult, Rendered
from api.plan.worker import render_solved, solve_and_render
from api.problems import status_of
from api.settings import Settings
from planner.errors import SolverTimeout
from planner.warm_start import WarmStart

__all__ = ["RENDER_TIMEOUT", "Answer", "PlanService"]

log = logging.getLogger(__name__)
RENDER_TIMEOUT = 60.0  # [s] for a solver process to render a cached plan (a PNG: ~1 s)
SIZE_STATS = ("gridpoints", "intervals")  # stats keys that give a plan's size, first found
CLIENT_CLOSED = 499  # status label of a plan whose request was cancelled (nginx's convention)


@dataclass(frozen=True)
class Answer:
    rendered: Rendered
    cached: bool  # whether the plan came from the cache (no solve for this request)
    # the solver's optimum for a session's next plan (planner.warm_start; None where the
    # body came from the cache)
    warm_start: WarmStart | None = None


@dataclass
class PlanService:
    """The parts of a running app that answer plans (built by the app's lifespan)."""

    settings: Settings
    pool: SolverPool
    cache: PlanCache
    drain: Drain
    clients: ClientPlans = field(default_factory=lambda: ClientPlans(0))  # per-client cap

    async def answer(self, job: PlanJob) -> Answer:
        """The body of ``job`` (see the module's docstring)."""
        started = time.perf_counter()
        status = 500
        cached = False
        try:
            with self.drain.plan(), self.clients.hold(current_client()):
                answer = await self._answer(job)
            cached = answer.cached
            status = 200
            return answer
        except Exception as exc:
            status = status_of(exc)
            raise
        except asyncio.CancelledError:
            status = CLIENT_CLOSED  # the request was abandoned (its client went away)
            raise
        finally:
            seconds = time.perf_counter() - started
            PLAN_DURATION.labels(job.input.method, job.input.objective, str(status)).observe(
                seconds
            )
            log.info(
                "plan %s/%s as %s: %d in %.1f ms%s",
                job.input.method,
                job.input.objective,
                job.output,
                status,
                1e3 * seconds,
                " (cached)" if cached else "",
                extra={"method": job.input.method, "status": status, "seconds": seconds},
            )

    async def _answer(self, job: PlanJob) -> Answer:
        key = plan_key(job)
        rendered_as = render_key(job)
        body = self.cache.rendered(key, rendered_as)
        if body is not None:
            PLAN_CACHE.labels("hit").inc()
            return Answer(body, cached=True)
        bound = job.input.time_limit + self.settings.solve_margin
        cheap = is_cheap(job)

        async def solve() -> tuple[PlanResult, Rendered]:
            try:
                return await self.pool.run(solve_and_render, job, bound, cheap=cheap)
            except WorkerTimeout:
                raise SolverTimeout(
                    f"method {job.input.method!r} did not finish within the request's time_limit "
                    f"of {job.input.time_limit:g} s, nor within the service's margin of "
                    f"{self.settings.solve_margin:g} s after it: its solver process was stopped",
                    field="time_limit",
                ) from None
            except SolverTimeout as exc:
                raise SolverTimeout(
                    f"method {job.input.method!r} reached the request's time_limit of "
                    f"{job.input.time_limit:g} s before a verified plan: {exc.message}; a larger "
                    "time_limit may succeed, the same request again cannot",
                    field="time_limit",
                ) from None

        result, rendered = await self.cache.solve_once(key, solve)
        cached = rendered is None
        if rendered is None:
            rendered = await self.pool.run(
                render_solved, (result, job), RENDER_TIMEOUT, cheap=cheap
            )
        else:
            self._observe_size(result)
        PLAN_CACHE.labels("hit" if cached else "miss").inc()
        self.cache.put(key, result, rendered_as, rendered)
        return Answer(rendered, cached=cached, warm_start=result.warm_start)

    @staticmethod
    def _observe_size(result: PlanResult) -> None:
        for name in SIZE_STATS:
            value = result.stats.get(name)
            if isinstance(value, int | float) and value > 0:
                PLAN_GRIDPOINTS.labels(result.method).observe(float(value))
                return
