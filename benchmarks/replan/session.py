"""What ``benchmarks.replan`` asks of the server besides the loop's session: warm solver
processes before a method's loop, and the server's own time per plan (its metrics).

- ``warm_up``: one plan of the method from a moving start on every solver process at once
  (``POST /v1/plan``), untimed, so that first-call costs (imports, an NLP's build) are not
  counted as re-plan latency.
- ``server_counts``: from the server's metrics (api.metrics), the sum [s] and count of
  ``spm_plan_duration_seconds`` (a plan's request to its answer inside the service) of each
  method's 200s, and ``spm_worker_restarts_total`` by cause; the difference of two readings
  gives the server's mean per plan over a loop, to set against the client's latency, and the
  solver processes it replaced meanwhile.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import httpx
import numpy as np

from benchmarks.replan.task import HOME, METHODS, plan_request, waypoints_ahead
from planner.model.kinematics import inverse_kinematics
from planner.model.mechanism import TABLE1

__all__ = ["PLAN_METRIC", "RESTART_METRIC", "server_counts", "warm_up"]

PLAN_METRIC = "spm_plan_duration_seconds"  # api.metrics.PLAN_DURATION
RESTART_METRIC = "spm_worker_restarts_total"  # api.metrics.WORKER_RESTARTS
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


def _labels(text: str) -> dict[str, str]:
    """``{a="x",b="y"}``'s labels."""
    pairs = (item.split("=", 1) for item in text.strip("{}").split(",") if "=" in item)
    return {k: v.strip('"') for k, v in pairs}


def server_counts(base_url: str) -> dict[str, float]:
    """``plan_sum/<method>`` [s], ``plan_count/<method>`` of the 200s (every objective), and
    ``restarts/<cause>`` since the server started (module docstring)."""
    text = httpx.get(f"{base_url}/metrics", timeout=HTTP_TIMEOUT).text
    out: dict[str, float] = {}
    for line in text.splitlines():
        if line.startswith("#") or " " not in line:
            continue
        series, _, value = line.rpartition(" ")
        name, _, labels = series.partition("{")
        label = _labels(labels)
        if name in (f"{PLAN_METRIC}_sum", f"{PLAN_METRIC}_count") and label.get("status") == "200":
            key = f"plan_{name.rsplit('_', 1)[1]}/{label.get('method')}"
        elif name == RESTART_METRIC:
            key = f"restarts/{label.get('cause')}"
        else:
            continue
        out[key] = out.get(key, 0.0) + float(value)
    return out
