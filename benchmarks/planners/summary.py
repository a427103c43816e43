"""The summaries of benchmarks.planners' runs, per limit set (``summarize``).

The ``toppra`` vs ``socp`` gap on the same grid (the certificate of ``socp``), the time the free
path saves (``1 - T_collocation / T_toppra``), the effort minimum effort saves at ``T_eq`` over
the slowed time-optimal motion and over ``peak_torque`` (``1 - E_collocation / E_other``),
``ruckig``'s time over ``toppra``'s, solve times, and failures counted by run and by reason.
"""

from __future__ import annotations

import statistics
from collections import Counter
from collections.abc import Sequence
from typing import Any

from benchmarks.planners.setup import EFFORT_WEIGHT, EQUAL_DURATION_FACTOR

__all__ = ["summarize"]


def _median(values: Sequence[float]) -> float | None:
    return statistics.median(values) if values else None


def _spread(values: Sequence[float]) -> dict[str, float | None]:
    return {
        "median": _median(values),
        "min": min(values) if values else None,
        "max": max(values) if values else None,
        "count": len(values),
    }


def summarize(results: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The comparisons of the module docstring, per limit set."""
    summary: dict[str, Any] = {}
    for limit_set in dict.fromkeys(r["limit_set"] for r in results):
        rows = [r for r in results if r["limit_set"] == limit_set]
        ok = {(r["problem"], r["method"], r["run"]): r for r in rows if r["status"] == "ok"}
        problems = list(dict.fromkeys(r["problem"] for r in rows))

        def get(problem: str, method: str, run: str) -> dict[str, Any] | None:
            return ok.get((problem, method, run))  # noqa: B023 (used in this iteration only)

        gaps, savings, ruckig, effort_ratio, te_time, te_effort = {}, {}, {}, {}, {}, {}
        equal: dict[str, dict[str, Any]] = {}
        for p in problems:
            top = get(p, "toppra", "time")
            socp = get(p, "socp", "time")
            if socp and socp.get("certificate"):
                gaps[p] = socp["certificate"]["relative_gap"]
            if top is None:
                continue
            col = get(p, "collocation", "time")
            if col:
                savings[p] = 1.0 - col["duration"] / top["duration"]
            ruck = get(p, "ruckig", "time")
            if ruck:
                ruckig[p] = ruck["duration"] / top["duration"]
            te = get(p, "socp", "time_effort")
            if te:
                te_time[p] = te["duration"] / top["duration"]
                te_effort[p] = te["effort"] / top["effort"]
            slow = top.get("slowed")
            eff = get(p, "collocation", "effort@T_eq")
            peak = get(p, "socp", "peak_torque@T_eq")
            entry: dict[str, Any] = {
                "duration": EQUAL_DURATION_FACTOR * top["duration"],
                "toppra_slowed": slow,
                "socp_peak_torque": None if peak is None else _brief(peak),
                "collocation_effort": None if eff is None else _brief(eff),
            }
            if eff and slow:
                entry["saving_vs_slowed"] = 1.0 - eff["effort"] / slow["effort"]
                effort_ratio[p] = entry["saving_vs_slowed"]
            if eff and peak:
                entry["saving_vs_peak_torque"] = 1.0 - eff["effort"] / peak["effort"]
            if peak and slow:
                entry["peak_torque_vs_slowed"] = 1.0 - peak["effort"] / slow["effort"]
            equal[p] = entry
        failures = [r for r in rows if r["status"] == "failed"]
        skipped = [r for r in rows if r["status"] == "skipped"]
        solve: dict[str, Any] = {}
        for r in rows:
            if r["status"] == "ok" and r.get("solve_time") is not None:
                solve.setdefault(f"{r['method']} {r['run']}", []).append(r["solve_time"])
        summary[limit_set] = {
            "certificate": {
                "per_problem": gaps,
                "max_abs_relative_gap": max((abs(g) for g in gaps.values()), default=None),
            },
            "free_path_saving": {"per_problem": savings, **_spread(list(savings.values()))},
            "ruckig_over_toppra": {"per_problem": ruckig, **_spread(list(ruckig.values()))},
            "time_effort": {
                "effort_weight": EFFORT_WEIGHT,
                "duration_over_toppra": _spread(list(te_time.values())),
                "effort_over_toppra": _spread(list(te_effort.values())),
            },
            "equal_duration": {
                "factor": EQUAL_DURATION_FACTOR,
                "per_problem": equal,
                "saving_vs_slowed": _spread(list(effort_ratio.values())),
                "saving_vs_peak_torque": _spread(
                    [
                        e["saving_vs_peak_torque"]
                        for e in equal.values()
                        if "saving_vs_peak_torque" in e
                    ]
                ),
            },
            "solve_time": {k: _spread(v) for k, v in solve.items()},
            "runs": len(rows),
            "succeeded": len(rows) - len(failures) - len(skipped),
            "skipped": {
                "count": len(skipped),
                "reasons": sorted({r["error"]["message"] for r in skipped}),
            },
            "failures": {
                "count": len(failures),
                "by_run": dict(Counter(f"{r['method']} {r['run']}" for r in failures)),
                "by_reason": dict(Counter(r.get("error", {}).get("type", "?") for r in failures)),
                "list": [
                    {
                        "problem": r["problem"],
                        "run": f"{r['method']} {r['run']}",
                        "type": r.get("error", {}).get("type"),
                        "message": r.get("error", {}).get("message"),
                    }
                    for r in failures
                ],
            },
        }
    return summary


def _brief(row: dict[str, Any]) -> dict[str, Any]:
    keys = ("duration", "effort", "peak_torque_ratio", "peak_velocity_ratio", "verify_ok")
    return {k: row.get(k) for k in keys}
