"""What ``benchmarks.replan`` asks of the server besides the loop's session: warm solver
processes before a method's loop, and the server's own time per plan (its metrics).

- ``warm_up``: one plan of the method from a moving start on every solver process at once
  (``POST /v1/plan``), untimed, so that first-call costs (imports, an NLP's build) are not
  counted as re-plan latency.
- ``server_plan_seconds``: the sum and count of ``spm_plan_duration_seconds`` (a plan's request
  to its answer inside the service, api.metrics) of a method's 200s; the difference of two
  readings gives the server's mean over a loop, to set against the client's latency.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import httpx
import numpy as np

from benchmarks.replan.task import HOME, METHODS, plan_request, waypoints_ahead
from planner.model.kinematics import inverse_kinematics
from planner.model.mechanism import TABLE1

__all__ = ["PLAN_METRIC", "server_plan_seconds", "warm_up"]

PLAN_METRIC = "spm_plan_duration_seconds"  # api.metrics.PLAN_DURATION
WARM_UP_SPEED = 0.1  # [rad/s] of each actuator at the moving start the warm-up plans leave from
WARM_UP_TARGET = (0.05, -0.05)  # [rad] where they go
HTTP_TIMEOUT = 120.0  # [s] of a warm-up plan (a cold NLP build included) or a metrics read


def warm_up(base_url: str, method: str, workers: int) -> None:
    """``workers`` plans of ``method`` at once, one per solver process (module docstring)."""
    theta = inverse_kinematics(np.array([HOME]), TABLE1)[0]
    ahead = waypoints_ahead(
        np.array(HOME), np.zeros(2), np.array(WARM_UP_TARGET), METHODS[method].waypoints
    )
    body = plan_request(method, theta, np.full(2, WARM_UP_SPEED), np.zeros(2), ahead)
    with httpx.Client(base_url=base_url, timeout=HTTP_TIMEOUT) as http:
        with ThreadPoolExecutor(workers) as pool:
            list(pool.map(lambda _: http.post("/v1/plan", json=body), range(workers)))


def server_plan_seconds(base_url: str, method: str) -> tuple[float, int]:
    """(sum [s], count) of the server's ``spm_plan_duration_seconds`` of ``method``'s 200s, over
    every objective, since it started."""
    text = httpx.get(f"{base_url}/metrics", timeout=HTTP_TIMEOUT).text
    total, count = 0.0, 0
    for line in text.splitlines():
        name, _, rest = line.partition("{")
        if name not in (f"{PLAN_METRIC}_sum", f"{PLAN_METRIC}_count"):
            continue
        labels, _, value = rest.rpartition("} ")
        if f'method="{method}"' in labels and 'status="200"' in labels:
            if name.endswith("_sum"):
                total += float(value)
            else:
                count += int(float(value))
    return total, count
