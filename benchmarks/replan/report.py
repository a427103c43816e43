"""``replan.md``: the results of ``benchmarks.replan`` as Markdown (``render_markdown``).

``render_markdown(results, detail=True, level=1)`` has the signature of the other benchmarks'
renderers, so that a page can include it: the settings, the targets with their verdicts, the
table per method, and (with ``detail``) how to read it and the figure.
"""

from __future__ import annotations

import math
from typing import Any

from benchmarks.markdown import figures_section

__all__ = ["COLUMNS", "render_markdown"]


def _ms(value: float | None) -> str:
    return "-" if value is None else f"{value * 1e3:.1f}"


def _ratio(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"


def _sci(value: float | None) -> str:
    return "-" if value is None else f"{value:.1e}"


def _int(value: int | None) -> str:
    return "-" if value is None else str(value)


def _steal(shares: dict[str, float] | None) -> str:
    return "-" if shares is None else f"{100 * shares['steal']:.0f}%"


COLUMNS = (  # key of a method's figures, heading, format
    ("updates", "updates", _int),
    ("core_seconds", "core [ms]", _ms),
    ("latency_p50", "p50 [ms]", _ms),
    ("latency_p99", "p99 [ms]", _ms),
    ("latency_p50_ratio", "p50 / core", _ratio),
    ("latency_p99_ratio", "p99 / core", _ratio),
    ("missed_updates", "missed", _int),
    ("discontinuities", "discontinuities", _int),
    ("limit_violations", "plan samples over a limit", _int),
    ("feedforward_torque_ratio_max", "feedforward / limit", _ratio),
    ("executed_torque_ratio_max", "executed torque / limit", _ratio),
    ("executed_velocity_ratio_max", "executed rate / limit", _ratio),
    ("tracking_error_rms", "tracking rms [rad]", _sci),
    ("tracking_error_max", "tracking max [rad]", _sci),
    ("declined", "declined", _int),
    ("fallbacks", "fallbacks", _int),
    ("cpu", "CPU steal", _steal),
)


def _verdict(met: bool | None) -> str:
    return {True: "met", False: "NOT met", None: "not judged (shorter run)"}[met]


def _target_lines(results: dict[str, Any]) -> list[str]:
    lines = ["| method | figure | measured | target | verdict |", "|---|---|---|---|---|"]
    for row in results["targets"]:
        value = row["value"]
        shown = "-" if value is None else (f"{value:.3g}" if isinstance(value, float) else value)
        bound = f"<= {row['bound']:g}" + (" (over 12,000 updates)" if row["full_run"] else "")
        lines.append(
            f"| {row['method']} | {row['figure']} | {shown} | {bound} | {_verdict(row['met'])} |"
        )
    return lines


def _diverged(at: float | None) -> str:
    return "" if at is None else f" (MuJoCo found it unstable at {at:.3f} s: the run ended there)"


def _lost(at: float | None) -> str:
    return "" if at is None else f" (the robot left its working mode at {at:.3f} s: run ended)"


def _deg(value: float | None) -> str:
    return "-" if value is None else f"{math.degrees(value):.1f}"


def _restarts(restarts: dict[str, int] | None) -> str:
    return ", ".join(f"{n} ({cause})" for cause, n in (restarts or {}).items()) or "none"


def _cpu(shares: dict[str, float] | None) -> str:
    if shares is None:
        return "not measured"
    return ", ".join(f"{k} {100 * shares[k]:.0f}%" for k in ("busy", "steal", "idle"))


def _detail_lines(results: dict[str, Any]) -> list[str]:
    methods = results["methods"]
    lines = [
        "",
        "Columns: updates sent (one a tick); the core the ratios divide by; the latency from "
        "sending a frame to receiving its answer, over the answers that are plans, and over the "
        "core; updates whose answer came after the next tick (or was superseded, or never "
        "came); plans whose first sample is more than 1e-9 rad or 1e-6 rad/s from the measured "
        "state sent; samples of the plans received beyond a torque or velocity limit (relative "
        "1e-6); over their limits, the largest feedforward torque (the plans' torques as "
        "executed), applied torque and measured rate of the simulator; |theta - theta_ref| over "
        "every 1 ms step; 422s naming start.velocity; plans that were a fallback; the share of the "
        "machine's cores that the hypervisor gave to other guests while ours were ready to "
        "run, over the loop.",
        "",
    ]
    for name, m in methods.items():
        refused = ", ".join(f"{n} {k.rsplit('/', 1)[-1]}" for k, n in m["refused"].items())
        lines.append(
            f"- {name}: {m['simulated_seconds']:g} s simulated"
            f"{_diverged(m['diverged_at'])}{_lost(m['lost_at'])}, {m['plans']} plans "
            f"({m['spliced']} spliced, {m['stale']} stale), {m['superseded']} superseded, "
            f"{m['unanswered']} "
            f"unanswered, refused: {refused or 'none'}; executed steps over the torque limit "
            f"{m['executed_torque_violations']}, over the rate limit "
            f"{m['executed_velocity_violations']}; largest change of the reference at a splice "
            f"{_sci(m['splice_jump_position_max'])} rad, "
            f"{_sci(m['splice_jump_velocity_max'])} rad/s; the simulation at most "
            f"{_ms(m['lag_max'])} ms late at a tick; the platform at most "
            f"{_deg(m.get('pose_max'))} deg from home; the server's own time per plan "
            f"{_ms(m.get('server_plan_mean'))} ms (the planner's solve_time p50 "
            f"{_ms(m.get('solve_time_p50'))} ms), solver processes replaced: "
            f"{_restarts(m.get('server_restarts'))}; the machine's cores over the loop: "
            f"{_cpu(m.get('cpu'))} (steal: a core of ours ready to run while the hypervisor "
            "ran another guest)"
        )
    return lines


def render_markdown(results: dict[str, Any], detail: bool = True, level: int = 1) -> str:
    """The results as markdown (module docstring); figures linked relative to the results."""
    h = "#" * level
    s = results["settings"]
    load = ", ".join(f"{a[0]:.2f}" for a in s["load_average"])
    lines = [
        f"{h} Online re-planning in a closed loop",
        "",
        f"`python -m benchmarks.replan`{' --quick' if s['quick'] else ''}: MuJoCo "
        f"{s['mujoco']} ({s['timestep'] * 1e3:g} ms steps, {s['integrator']}), PD kp = "
        f"{s['kp'][0]:g} N m/rad, kd = {s['kd'][0]:g} N m s/rad plus the plan's torque; a "
        f"re-plan every {s['tick'] * 1e3:g} ms over /v1/stream of a server on loopback; the "
        f"target a random walk (seed {s['seed']}) of {s['walk_step'] * 180 / math.pi:g}"
        f" deg steps in +-{s['walk_bound'] * 180 / math.pi:g} deg. The core, toppra's "
        f"bare core at N = {s['core_gridpoints']}, measured before the first loop and after "
        f"each: {', '.join(f'{c * 1e3:.1f}' for c in results['core_measurements'])} ms; a "
        "method's ratios are to the lower of the two either side of its loop. "
        f"{s['cpus']} CPUs, load average {load} (1 min, at the start and the end).",
        "",
        f"{h}# Targets",
        "",
        *_target_lines(results),
        "",
        f"{h}# Per method",
        "",
        "| method | " + " | ".join(c[1] for c in COLUMNS) + " |",
        "|---" * (len(COLUMNS) + 1) + "|",
    ]
    for name, m in results["methods"].items():
        lines.append(f"| {name} | " + " | ".join(fmt(m.get(k)) for k, _, fmt in COLUMNS) + " |")
    if detail:
        lines += _detail_lines(results)
        lines += ["", *figures_section(results, f"{h}#")]
    return "\n".join(lines).rstrip()
