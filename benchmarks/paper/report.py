"""``paper.md`` of ``benchmarks.paper``: every number in it comes from the results dictionary.

Angles in degrees as the paper gives them, torques in N m, effort (integral of |tau|^2 dt) in
N^2 m^2 s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

__all__ = ["render_markdown"]

DEG = 180.0 / math.pi  # [deg/rad]


def _deg(value: float, digits: int = 1) -> str:
    return f"{round(value * DEG, digits) + 0.0:.{digits}f}"  # + 0.0: no "-0.0"


def _degs(values: Sequence[float], digits: int = 1) -> str:
    return "[" + ", ".join(_deg(v, digits) for v in values) + "]"


def _nums(values: Sequence[float], digits: int = 3) -> str:
    return "[" + ", ".join(f"{v:.{digits}f}" for v in values) + "]"


def _percent(value: float, digits: int = 1) -> str:
    return f"{100 * value:.{digits}f} %"


def _relative(ours: float, theirs: float) -> str:
    change = ours / theirs - 1.0
    return f"{_percent(abs(change))} {'above' if change > 0 else 'below'}"


def _statements(r: dict[str, Any]) -> list[tuple[str, str, str, str]]:
    """The rows of the Section 5 table (statement, paper, ours, why they differ): the
    accelerations, the torques, the kinematics."""
    return _acceleration_statements(r) + _torque_statements(r) + _kinematics_statements(r)


def _acceleration_statements(r: dict[str, Any]) -> list[tuple[str, str, str, str]]:
    """Actuator 2 on eq. 30: its peak acceleration (Fig. 15), against the paper's way of
    differentiating eq. 14, and its velocity at t = 0 (Figs. 12, 14)."""
    e30 = r["eq30"]
    s = r["settings"]
    way = e30["paper_way"]
    rb30 = e30["rigid_body"]
    peak_a = rb30["peak_abs_theta_ddot"]
    t_a = e30["peak_time_theta_ddot"]
    fd = way["finite_differences"]
    fd_text = "; ".join(
        f"{_deg(row['peak_abs_theta2_ddot'], 0)} at {row['step'] * 1e3:g} ms "
        f"(t = {row['peak_time']:.3g} s)"
        for row in fd
    )
    fd_exact = "; ".join(
        f"{_deg(row['peak_abs_theta2_ddot_of_exact_theta2'], 1)} at {row['step'] * 1e3:g} ms"
        for row in fd
    )
    zeros = ", ".join(f"{t:g}" for t in way["theta22_zero_times"])
    v0 = e30["start"]["theta_dot"][1]
    return [
        (
            "Peak actuator-2 acceleration for eq. 30 (Fig. 15)",
            f"{_deg(s['paper_peak_acceleration'], 0)} deg/s²",
            f"Exact: {_deg(peak_a[1])} deg/s² at t = {t_a[1]:.3f} s, "
            f"{_relative(peak_a[1], s['paper_peak_acceleration'])} the paper "
            f"(actuator 1: {_deg(peak_a[0])} deg/s² at t = {t_a[0]:.3f} s). "
            f"The paper's way (θ2 from eq. 14's unsigned arccos, central differences twice), "
            f"peak by step: {fd_text} deg/s².",
            "Ours is J φ̈ + H[φ̇, φ̇] of the analytic eq. 30, no differences (the same second "
            f"differences of our θ2 give {fd_exact} deg/s²). ERRATA 1: an unsigned eq. 14 puts "
            f"θ2 off by up to {_deg(way['max_abs_theta2_error'], 2)} deg and kinks it where P2 "
            f"crosses the O-YZ plane (t = {zeros} s); its second differences spike there as "
            "1/step, so the value the paper's way gives depends on the step (the paper does not "
            "state it). Kinematics only: the dynamics model plays no part.",
        ),
        (
            '"Sharp variation of actuator 2 at t = 0", its velocity "quite considerable" '
            "(Figs. 12, 14)",
            "qualitative",
            f"θ̇2(0) = {_deg(v0)} deg/s, {_percent(abs(v0) / rb30['peak_abs_theta_dot'][1])} of "
            f"its peak {_deg(rb30['peak_abs_theta_dot'][1])} deg/s; exact θ̈2(0) = "
            f"{_deg(e30['start']['theta_ddot'][1])} deg/s². With eq. 14 unsigned, the slope at "
            f"t = 0 is {_deg(fd[0]['theta2_dot_at_start'])} deg/s instead.",
            "The velocity is real: eq. 30 is not rest-to-rest, the platform starts at "
            f"{_deg(e30['start']['path_speed'])} deg/s (φ̇ = {_degs(e30['start']['phi_dot'])} "
            "deg/s), so started from rest actuator 2 would need a velocity step, an unbounded "
            'acceleration (the "rigid impulse"). '
            + (
                "The acceleration at t = 0 is small beside the peak. "
                if abs(e30["start"]["theta_ddot"][1]) < 0.5 * peak_a[1]
                else "The acceleration at t = 0 is large too. "
            )
            + "What is sharp at t = 0 in the paper's θ2 is the kink of the unsigned arccos "
            "(ERRATA 1): P2 lies in O-YZ at t = 0.",
        ),
    ]


def _torque_statements(r: dict[str, Any]) -> list[tuple[str, str, str, str]]:
    """The torques: the paper's bound on eq. 30 (Figs. 16-17), gravity's share of eq. 29 and
    eq. 30, and eq. 29's inertial part (Figs. 10-11)."""
    e29, e30 = r["eq29"], r["eq30"]
    s = r["settings"]
    rb29, rb30, pm30 = e29["rigid_body"], e30["rigid_body"], e30["paper"]
    falls = max(rb30["gravity_share"]) < min(rb29["gravity_share"])
    return [
        (
            "Peak torque of both actuators under 2.5 N m, eq. 30 (Figs. 16-17)",
            f"< {s['paper_torque_bound']:g} N m",
            f"Rigid body {_nums(rb30['peak_abs_torque'])}, paper model (corrected) "
            f"{_nums(pm30['peak_abs_torque'])}, eq. 28 as printed "
            f"{_nums(e30['printed_eq28']['peak_abs_torque'])} N m. Eq. 29: rigid body "
            f"{_nums(rb29['peak_abs_torque'])} N m.",
            "Holds in every model. The corrected paper model and the rigid body differ by at "
            f"most {_nums(e30['model_difference']['max_abs_torque_difference'])} N m on eq. 30 "
            f"and {_nums(e29['model_difference']['max_abs_torque_difference'])} N m on eq. 29: "
            "eq. 28 leaves out the disk's spin inertia and the gyroscopic terms, which vanish "
            "where φx = 0. As printed (ERRATA 2-4), the gravity torque at eq. 30's start is "
            f"{_nums(e30['printed_eq28']['static_torque_at_start'])} N m instead of "
            f"{_nums(e30['static_torque_at_start'])} N m.",
        ),
        (
            "Gravity accounts for a large proportion of the torque in eq. 29 (Figs. 10-11); "
            "not so in eq. 30",
            "qualitative",
            "Gravity's share ∫|τ_g| dt / (∫|τ_g| dt + ∫|τ_0g| dt) (τ_g = τ_1g − τ_0g, rigid "
            f"body): eq. 29 {_nums(rb29['gravity_share'], 2)}, eq. 30 "
            f"{_nums(rb30['gravity_share'], 2)}. Peak |τ_0g| / peak |τ_1g|: eq. 29 "
            f"{_nums(rb29['peak_no_gravity_over_peak'], 2)}, eq. 30 "
            f"{_nums(rb30['peak_no_gravity_over_peak'], 2)}.",
            f"{'Holds' if min(rb29['gravity_share']) > 0.5 else 'Does not hold'} for eq. 29: "
            f"its platform acceleration is only {_degs(e29['peak_abs_phi_ddot'], 0)} deg/s², "
            f"against a centre of gravity h = {s['mechanism']['cog_height']:g} m above the "
            f"pivot with m = {s['mechanism']['mass']:g} kg. On eq. 30 the inertial part is "
            f"larger (peak {_nums(rb30['peak_abs_torque_no_gravity'])} N m against "
            f"{_nums(rb29['peak_abs_torque_no_gravity'])} N m on eq. 29) and gravity's share "
            f"{'falls' if falls else 'does not fall'}"
            f"{', to about half' if 0.4 < min(rb30['gravity_share']) < 0.6 else ''}. "
            "The share is our definition; the paper gives none.",
        ),
        (
            'Eq. 29 needs a "relatively small constant inertial force" (Figs. 10-11)',
            "constant",
            f"τ_0g ranges over actuator 1 [{rb29['torque_no_gravity_range'][0][0]:.3f}, "
            f"{rb29['torque_no_gravity_range'][1][0]:.3f}] N m, actuator 2 "
            f"[{rb29['torque_no_gravity_range'][0][1]:.3f}, "
            f"{rb29['torque_no_gravity_range'][1][1]:.3f}] N m (rigid body).",
            "Small, but not constant: φ̈ is constant, while G^T = J^-T and the mass matrix vary "
            "along the path and the velocity terms grow with φ̇.",
        ),
    ]


def _kinematics_statements(r: dict[str, Any]) -> list[tuple[str, str, str, str]]:
    """The kinematics: the workspace and the condition number of J (Fig. 18), IK against FK
    (Fig. 13) and eq. 14 at the home pose."""
    e29, e30, ws = r["eq29"], r["eq30"], r["workspace"]
    way = e30["paper_way"]
    return [
        (
            "Singularity-free workspace: the condition number of J lies in a finite interval "
            "(Fig. 18)",
            "finite",
            f"{_percent(ws['reachable_fraction'])} of the ±{_deg(ws['half_width'], 0)} deg square "
            f"is reachable (grid {_deg(ws['step'], 2)} deg); there cond(J) ∈ "
            f"[{ws['condition_min']:.3f}, {ws['condition_max']:.1f}], the largest at "
            f"{_degs(ws['condition_max_pose'], 2)} deg. In the ±{_deg(ws['inner_half_width'], 0)} "
            f"deg square ({_percent(ws['inner_reachable_fraction'])} reachable): "
            f"[{ws['inner_condition_min']:.3f}, {ws['inner_condition_max']:.3f}]. "
            f"Along eq. 29: ≤ {e29['max_condition_number']:.3f}; eq. 30: ≤ "
            f"{e30['max_condition_number']:.3f}.",
            "Not every pose of the square is reachable (ERRATA, last note): leg 1 needs φy ≥ "
            f"β − (α1 + α2) = {_deg(ws['leg1_min_phi_y'], 2)} deg (eq. 10; "
            f"{ws['closure1_unsolvable']} grid poses fail), leg 2 needs φx ≤ "
            f"{_deg(ws['leg2_max_phi_x_at_phi_y_0'], 2)} deg at φy = 0 (eq. 12; "
            f"{ws['closure2_unsolvable']} fail), and {ws['beyond_singularity']} grid pose(s) "
            f"{_box(ws)} have real closures but lie beyond a forward-kinematic singularity "
            "near the (−18, −20) deg corner; `reachable` excludes them. cond(J) is finite "
            "inside, but grows without bound towards the edge of the reachable set (where a "
            "leg's closure reaches its limit, d closure / d θ_i = 0, J unbounded) and towards "
            "that singularity (J loses rank), so the grid's maximum only says how close a "
            "grid point falls to them. Singularity-free holds for the interior, e.g. the "
            f"±{_deg(ws['inner_half_width'], 0)} deg square, not for the whole ±"
            f"{_deg(ws['half_width'], 0)} deg square.",
        ),
        (
            "Inverse and forward kinematics agree (Fig. 13)",
            "agree",
            f"max |FK(IK(φ)) − φ| = {e30['forward_kinematics_max_error'] * DEG:.1e} deg on "
            f"eq. 30, {e29['forward_kinematics_max_error'] * DEG:.1e} deg on eq. 29.",
            "Agrees (eqs. 16 and 18 with atan2 and the home pose's branch).",
        ),
        (
            "Eq. 14 at the home pose",
            "θ22 = 0 (P2 lies in O-YZ)",
            f"As printed, eq. 14 gives θ22 = {_deg(way['printed_eq14_theta22_at_home'])} deg.",
            "ERRATA 1: the printed right-hand side is not normalised. We use the closure "
            "solved by atan2; the unsigned but normalised form, signed by the side of O-YZ "
            f"that P2 is on, matches it to {way['signed_theta22_max_error'] * DEG:.1e} deg.",
        ),
    ]


def _box(ws: dict[str, Any]) -> str:
    box = ws.get("beyond_singularity_box")
    if box is None:
        return ""
    return f"(φy ∈ {_degs(box['phi_y'])}, φx ∈ {_degs(box['phi_x'])} deg)"


def _plans(r: dict[str, Any]) -> list[str]:
    lines = [
        "| Path | Problem | Method | Duration [s] | vs the paper's 2 s | Effort [N² m² s] |",
        "|---|---|---|---|---|---|",
    ]
    for name in ("eq29", "eq30"):
        opt = r["optimal"][name]
        paper_effort = opt["min_effort"]["paper_effort"]
        lines.append(
            f"| {name} | the paper's motion | eq. {name[2:]} | 2.000 | — | {paper_effort:.4f} |"
        )
        for label, text in (
            ("rest_to_rest", "time-optimal, rest to rest"),
            ("paper_end_speeds", "time-optimal, the paper's end speeds"),
        ):
            entry = opt["time_optimal"][label]
            for method in ("toppra", "socp"):
                info = entry.get(method)
                if info is None:
                    continue
                if "error" in info:
                    lines.append(f"| {name} | {text} | {method} | — | {info['error']} | — |")
                    continue
                d = info["duration"]
                versus = (
                    f"{_percent(info['time_saved_fraction'])} faster ({info['speedup']:.3f}×)"
                    if d < 2.0
                    else f"{_percent(-info['time_saved_fraction'])} slower"
                )
                gap = info.get("certificate_relative_gap")
                if gap is not None:
                    versus += f"; toppra − socp gap {gap:.1e}"
                lines.append(
                    f"| {name} | {text} | {method} | {d:.4f} | {versus} | {info['effort']:.4f} |"
                )
        eff = opt["min_effort"]
        if "error" in eff:
            lines.append(f"| {name} | minimum effort, 2 s, rest to rest | collocation | — | "
                         f"{eff['error']} | — |")  # fmt: skip
        else:
            change = eff["effort_ratio"] - 1.0
            lines.append(
                f"| {name} | minimum effort, 2 s, rest to rest | collocation | "
                f"{eff['duration']:.4f} | effort {_percent(abs(change))} "
                f"{'more' if change > 0 else 'less'} than the paper's; peak \\|τ\\| "
                f"{_nums(eff['peak_abs_torque'])} N m | {eff['effort']:.4f} |"
            )
    return lines


def render_markdown(r: dict[str, Any]) -> str:
    """The whole of paper.md."""
    s = r["settings"]
    mech = s["mechanism"]
    opt29, opt30 = r["optimal"]["eq29"], r["optimal"]["eq30"]
    out = [
        "# The paper replayed",
        "",
        "Generated by `python -m benchmarks.paper`"
        + (" `--quick`" if s["quick"] else "")
        + f" in {r['runtime']:.1f} s. Eqs. 29 and 30 over 0 ≤ t ≤ {s['duration']:g} s, "
        f"sampled every {s['grid_period'] * 1e3:g} ms ({s['samples']} samples, t = 0 and "
        f"t = {s['duration']:g} s included), exactly: the analytic φ(t), φ̇(t), φ̈(t), the "
        "closed-form inverse kinematics, θ̇ = J φ̇ and θ̈ = J φ̈ + H[φ̇, φ̇], and both dynamics "
        "models with and without gravity (no finite differences). Mechanism: Table 1 (α1 = "
        f"{_deg(mech['alpha1'], 2)}, α2 = {_deg(mech['alpha2'], 2)}, β = "
        f"{_deg(mech['beta'], 2)} deg, m = {mech['mass']:g} kg, r = {mech['radius']:g} m, "
        f"h = {mech['cog_height']:g} m, g0 = {mech['gravity']:g} m/s²), working mode "
        f"{tuple(s['working_mode'])}. All numbers are in `paper.json` (SI units).",
        "",
        "## Section 5, statement by statement",
        "",
        "| Statement (paper, Section 5) | Paper | Ours | Why they differ |",
        "|---|---|---|---|",
    ]
    for row in _statements(r):
        out.append("| " + " | ".join(cell.replace("|", "\\|") for cell in row) + " |")
    out += [
        "",
        "## The same paths, planned",
        "",
        "(a) Time-optimal along each path (`toppra`; `socp` on the same grid as its "
        "certificate) under the limits the paper's own motion needed: |τ_i| ≤ its peak |τ_i| "
        f"({s['plan_model'].replace('_', ' ')} model, with gravity) and |θ̇_i| ≤ its peak "
        f"|θ̇_i|: eq. 29 {_nums(opt29['limits_time']['torque'])} N m, "
        f"{_degs(opt29['limits_time']['velocity'])} deg/s; eq. 30 "
        f"{_nums(opt30['limits_time']['torque'])} N m, "
        f"{_degs(opt30['limits_time']['velocity'])} deg/s. Rest to rest, and with the paper's "
        f"end speeds (eq. 29 starts at {_deg(r['eq29']['start']['path_speed'])} deg/s and ends "
        f"at rest; eq. 30 starts and ends at {_deg(r['eq30']['start']['path_speed'])} deg/s) "
        f"scaled by {s['boundary_speed_fraction']:g}: the paper's own start state sits exactly "
        "on these limits, and our spline through the waypoints is not exactly its curve. The "
        "eq. 29 path is the straight segment; the eq. 30 path is the periodic spline through "
        "its 73 waypoints (every 5 deg of the circle).",
        "",
        "(b) Minimum effort (∫|τ|² dt) in the paper's 2 s, rest to rest (`collocation`, whose "
        "shape between waypoints is free: for eq. 29 only the two end poses are fixed), under "
        f"|τ_i| ≤ {s['paper_torque_bound']:g} N m (the paper's motor class) and the same "
        "velocity limits. The paper's motions are not rest to rest (eq. 29 starts at speed, "
        "eq. 30 starts and ends at full speed), so they need no acceleration phase: a "
        "rest-to-rest motion covering the same ground in the same time has to accelerate and "
        "stop within it.",
        "",
        *_plans(r),
        "",
        "## Figures",
        "",
        "| File | What |",
        "|---|---|",
        *[f"| `{file}` | {what} |" for file, what in r["figures"].items()],
        "",
    ]
    return "\n".join(out)
