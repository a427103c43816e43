"""The markdown of ``benchmarks.simulate``'s results: the thresholds and the table per motion.

``render_markdown(results, detail=True, level=1)`` has the signature of the other benchmarks'
renderers (benchmarks.planners, benchmarks.perf), so benchmarks.readme can include it.
"""

from __future__ import annotations

from typing import Any

__all__ = ["render_markdown"]

COLUMNS = (  # key in a motion's figures, heading, format
    ("kinematics_max_error", "kinematics [rad]", "{:.1e}"),
    ("torque_agreement_max_abs", "rigid_body vs MuJoCo [N m]", "{:.1e}"),
    ("torque_agreement_paper_max_abs", "paper vs MuJoCo [N m]", "{:.3f}"),
    ("torque_soft_engine_max_abs", "soft engine [N m]", "{:.1e}"),
    ("link_mass_effect_max_abs", "links of {link} kg [N m]", "{:.3f}"),
    ("tracking_error_max_feedforward", "PD + feedforward [rad]", "{:.1e}"),
    ("tracking_error_max_pd_only", "PD only [rad]", "{:.1e}"),
    ("tracking_ratio", "ratio", "{:.0f}"),
    ("open_loop_drift_max", "open loop [rad]", "{:.1e}"),
)


DRIVE_COLUMNS = (  # key in a plan's drive figures, heading, format
    ("duration", "duration [s]", "{:.4f}"),
    ("torque_agreement_max_abs", "MuJoCo vs ours [N m]", "{:.1e}"),
    ("friction_band_samples", "band samples", "{:d}"),
    ("friction_band_max_abs", "in the band [N m]", "{:.3f}"),
    ("tracking_error_max_no_drive", "no drive: max [rad]", "{:.1e}"),
    ("tracking_error_rms_no_drive", "RMS [rad]", "{:.1e}"),
    ("tracking_error_max_feedforward", "drive: max [rad]", "{:.1e}"),
    ("tracking_error_rms_feedforward", "RMS [rad]", "{:.1e}"),
    ("tracking_error_max_omitted", "drive left out: max [rad]", "{:.1e}"),
    ("tracking_error_rms_omitted", "RMS [rad]", "{:.1e}"),
    ("saturated_steps", "saturated steps", "{:d}"),
    ("max_torque_ratio", "peak / range", "{:.5f}"),
)


def render_drive(drive: dict[str, Any]) -> list[str]:
    """The drive table (benchmarks.simulate.drive) as markdown lines."""
    d, t = drive["drive"], drive["thresholds"]
    met = (
        drive["tracking_factor_max"] <= t["tracking_factor"]
        and drive["omitted_ratio_min"] >= t["omitted_ratio"]
        and drive["saturated_steps"] == t["saturated_steps"]
    )
    lines = [
        f"Every plan made with a drive (inertia {d['inertia'][0]:g} kg m^2, viscous "
        f"{d['viscous'][0]:g} N m s/rad, coulomb {d['coulomb'][0]:g} N m on both actuators) and "
        f"replayed in the model with it, the torque limit as force range: the drive's "
        f"feedforward tracks within {drive['tracking_factor_max']:.2g} times the no-drive "
        f"plan's error (at most {t['tracking_factor']:g}), leaving the drive out of it is "
        f"{drive['omitted_ratio_min']:.0f} times worse or more (at least "
        f"{t['omitted_ratio']:g}), {drive['saturated_steps']} saturated steps "
        f"({'met' if met else 'NOT met'}).",
        "",
        "| plan | " + " | ".join(c[1] for c in DRIVE_COLUMNS) + " |",
        "|---" * (len(DRIVE_COLUMNS) + 1) + "|",
    ]
    for name, m in drive["plans"].items():
        cells = [_cell(m.get(key), fmt) for key, _, fmt in DRIVE_COLUMNS]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    b = drive["friction_rate"]
    lines += [
        "",
        "Inverse dynamics apart from the friction band, the samples where MuJoCo's dry friction "
        f"takes the side of theta_ddot + {b:.0f} theta_dot instead of theta_dot (at rest and "
        "just before a stop); in the band the two differ by up to 2 coulomb.",
    ]
    return lines


def _cell(value: Any, fmt: str) -> str:
    return "-" if value is None else fmt.format(value)


def render_markdown(results: dict[str, Any], detail: bool = True, level: int = 1) -> str:
    """The results as markdown: headline figures against their thresholds, then one row per
    motion; with ``detail``, how to read each column, the motions and the figures' links
    (relative to the results folder: a caller that copies figures links them itself)."""
    h = "#" * level
    s, t, ok = results["settings"], results["thresholds"], results["passed"]

    def verdict(passed: bool) -> str:
        return "met" if passed else "NOT met"

    lines = [
        f"{h} The plans replayed in MuJoCo",
        "",
        f"MuJoCo {s['mujoco']}, time step {s['timestep'] * 1e3:g} ms ({s['integrator']}), loops "
        f"closed by equality constraints with solref ({s['solref'][0]:g} s, "
        f"{s['solref'][1]:g}) and impedance {s['solimp_d']:g}; PD gains kp = "
        f"{s['kp'][0]:g} N m/rad, kd = {s['kd'][0]:g} N m s/rad on both actuators.",
        "",
        f"- kinematics: {results['kinematics_max_error']:.1e} rad (at most "
        f"{t['kinematics_max_error']:g}: {verdict(ok['kinematics'])})",
        f"- inverse dynamics, rigid_body vs MuJoCo: {results['torque_agreement_max_abs']:.1e} N m "
        f"(at most {t['torque_agreement_max_abs']:g}: {verdict(ok['inverse_dynamics'])})",
        f"- tracking: {results['tracking_error_max_feedforward']:.1e} rad with feedforward, "
        f"{results['tracking_error_max_pd_only']:.1e} rad PD only; the smallest ratio "
        f"{results['tracking_ratio_min']:.0f} (at least {t['tracking_ratio']:g}: "
        f"{verdict(ok['tracking'])})",
        f"- open loop (torques only): drift up to {results['open_loop_drift_max']:.1e} rad",
        "",
    ]
    headings = [c[1].format(link=s["link_mass_real"]) for c in COLUMNS]
    lines += [
        "| motion | " + " | ".join(headings) + " |",
        "|---" * (len(COLUMNS) + 1) + "|",
    ]
    for name, m in results["motions"].items():
        cells = [_cell(m.get(key), fmt) for key, _, fmt in COLUMNS]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    if detail:
        lines += [
            "",
            "Columns: the largest |phi_MuJoCo - phi| of MuJoCo's assembly at our IK angles; the "
            "largest |tau| difference between the torques for which MuJoCo's forward dynamics "
            "(rigid limit) gives the planned actuator accelerations and our rigid_body torques, "
            "then the paper model's (which omits the disk's spin inertia and gyroscopic terms, "
            "so it differs where phi_x is not 0), then the soft engine as it steps; the torque "
            f"the massless-link model leaves out when each link weighs {s['link_mass_real']:g} "
            "kg; the largest orientation error of the tracking runs (angle between MuJoCo's "
            "platform frame and the plan's).",
        ]
        for name, m in results["motions"].items():
            lines.append(f"- {name}: {m['source']}, {m['duration']:g} s, {m['samples']} samples")
    if "drive" in results:
        lines += ["", *render_drive(results["drive"])]
    figures = results.get("figures", {}) if detail else {}
    if figures:
        lines.append("")
        lines += [f"![{caption}]({name})" for name, caption in figures.items()]
    return "\n".join(lines)
