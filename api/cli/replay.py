"""``spm-planner replay``: a plan request planned here and replayed in MuJoCo with the plan's
drive and force range (planner.mujoco.plan_replay), its summary as JSON or as a text table.

The request is the body of ``POST /v1/plan``, built from REQUEST.json and the flags exactly as
``spm-planner plan`` builds it (api.cli.options.plan_request_options, api.cli.request.plan_body)
and refused as the service refuses it (exit EXIT_INVALID, or EXIT_SOLVER for a plan the solver
cannot make). A replay in which any step commands more torque than the actuator gives exits
EXIT_SATURATED, after the summary. MuJoCo is the ``sim`` extra; without it the command says how
to install it and exits EXIT_INVALID.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from api.cli.options import emit, fail, plan_request_options
from api.cli.request import (
    EXIT_INVALID,
    EXIT_SATURATED,
    RequestFailed,
    plan_body,
    plan_job,
    problem,
)

if TYPE_CHECKING:
    from api.plan.job import PlanJob
    from planner.mujoco.plan_replay import PlanReplay, Tracking

__all__ = ["NO_MUJOCO", "answer", "replay", "summary", "table"]

NO_MUJOCO = (
    "spm-planner replay needs MuJoCo, the optional extra sim: pip install -e '.[sim]' (in a "
    "checkout; pip install 'spm-planner[sim]' otherwise)"
)
ERRORS = ("max_error", "rms_error")  # the tracking figures per actuator, [rad]


def _errors(tracking: Tracking, i: int, prefix: str, deg: bool) -> dict[str, float]:
    values = {"max_error": tracking.max_error[i], "rms_error": tracking.rms_error[i]}
    out = {f"{prefix}{name}": value for name, value in values.items()}
    if deg:
        out |= {f"{prefix}{name}_deg": math.degrees(value) for name, value in values.items()}
    return out


def summary(method: str, replayed: PlanReplay, deg: bool) -> dict[str, Any]:
    """The JSON summary of a replay: SI, and with ``deg`` the tracking errors in deg too."""
    sat = replayed.saturation
    actuators = []
    for i in range(2):
        allowed = None if replayed.force_range is None else replayed.force_range[i]
        actuators.append({
            "actuator": i + 1,
            **_errors(replayed.fed, i, "", deg),
            **_errors(replayed.drive_left_out, i, "drive_left_out_", deg),
            "saturated_steps": sat.steps[i],
            "peak_torque": replayed.peak_torque[i],
            "force_range": allowed,
            "peak_ratio": sat.max_ratio[i],
        })  # fmt: skip
    return {
        "method": method,
        "duration": replayed.duration,
        "timestep": replayed.timestep,
        "steps": replayed.steps,
        "gains": {"kp": list(replayed.gains.kp), "kd": list(replayed.gains.kd)},
        "actuators": actuators,
        "max_orientation_error": replayed.fed.max_orientation_error,
        "drive_left_out_max_orientation_error": replayed.drive_left_out.max_orientation_error,
        "saturated_steps": sat.count,
        "angle_unit": "deg" if deg else "rad",
    }


def _cells(row: dict[str, Any], prefix: str, deg: bool) -> list[str]:
    cells = [f"{row[prefix + name]:.2e}" for name in ERRORS]
    if deg:
        cells += [f"{row[prefix + name + '_deg']:.2e}" for name in ERRORS]
    return cells


def table(body: dict[str, Any]) -> str:
    """The text of a replay's JSON summary: a line on the run, one row per actuator (the
    tracking error with the plan's feedforward, and with the drive's terms left out of it;
    the saturation), the platform's error and the verdict."""
    deg = body["angle_unit"] == "deg"
    kp, kd = body["gains"]["kp"], body["gains"]["kd"]
    units = ["rad", "deg"] if deg else ["rad"]
    errors = [f"{kind} [{unit}]" for unit in units for kind in ("max", "RMS")]
    head = ["actuator", *errors, *(f"left out: {e}" for e in errors)]
    head += ["saturated steps", "peak torque [N m]", "allowed [N m]", "peak / allowed"]
    lines = [
        f"{body['method']} plan of {body['duration']:.4f} s replayed in MuJoCo with its drive: "
        f"{body['steps']} steps of {body['timestep'] * 1e3:g} ms, PD kp {kp[0]:g} {kp[1]:g} "
        f"N m/rad, kd {kd[0]:g} {kd[1]:g} N m s/rad; left out: the feedforward without the "
        "drive's terms",
        "| " + " | ".join(head) + " |",
        "|" + "|".join("---" for _ in head) + "|",
    ]
    for row in body["actuators"]:
        allowed = "-" if row["force_range"] is None else f"{row['force_range']:g}"
        cells = [str(row["actuator"]), *_cells(row, "", deg), *_cells(row, "drive_left_out_", deg)]
        cells += [str(row["saturated_steps"]), f"{row['peak_torque']:.4f}", allowed]
        cells.append(f"{row['peak_ratio']:.5f}")
        lines.append("| " + " | ".join(cells) + " |")
    lines.append(
        f"platform orientation error: max {body['max_orientation_error']:.2e} rad, drive "
        f"left out {body['drive_left_out_max_orientation_error']:.2e} rad"
    )
    count = body["saturated_steps"]
    lines.append("no step saturates" if count == 0 else f"{count} steps saturate")
    return "\n".join(lines) + "\n"


def answer(job: PlanJob, raw: bytes) -> dict[str, Any]:
    """The summary of the replay of ``job``'s plan (of the request body ``raw``); RequestFailed
    with the service's problem if it cannot be planned. Needs mujoco."""
    from planner.errors import PlannerError
    from planner.mujoco.plan_replay import replay_plan
    from planner.planning import plan

    try:
        trajectory = plan(job.input)
        replayed = replay_plan(job.input, trajectory)
    except PlannerError as exc:
        raise problem(exc, raw, "/v1/plan") from None
    return summary(trajectory.method, replayed, job.angle_unit == "deg")


@click.command()
@click.argument(
    "request", type=click.Path(exists=True, dir_okay=False, path_type=Path), required=False
)
@click.option("--json", "as_json", is_flag=True, help="the summary as JSON instead of the table")
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, path_type=Path),
    help="write here (a .json name: the JSON)",
)
@plan_request_options
def replay(
    request: Path | None,
    as_json: bool,
    output: Path | None,
    waypoints: Path | None,
    **flags: Any,
) -> None:
    """Plan REQUEST.json (the body of POST /v1/plan) and replay the plan in MuJoCo with its
    drive and force range: the tracking error per actuator with the plan's feedforward and
    with the drive's terms left out of it, and the saturated steps. Exit status 4 when a step
    saturates. Needs the sim extra (mujoco).

    \b
    Example:
      spm-planner replay request.json --drive '{"inertia": 0.05, "coulomb": 0.2}' --json
    """
    from planner.mujoco.simulation import import_mujoco

    raw = plan_body(request, flags, waypoints)
    try:
        job = plan_job(raw, None)  # refused as the service refuses it, before MuJoCo is needed
        try:
            import_mujoco()
        except ImportError:
            click.echo(NO_MUJOCO, err=True)
            raise SystemExit(EXIT_INVALID) from None
        body = answer(job, raw)
    except RequestFailed as failed:
        fail(failed)
    as_json = as_json or (output is not None and output.suffix.lower() == ".json")
    text = json.dumps(body, indent=2) + "\n" if as_json else table(body)
    emit(text.encode(), output)
    if body["saturated_steps"]:
        raise SystemExit(EXIT_SATURATED)
