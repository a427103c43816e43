"""What several ``spm-planner`` commands share: the options that set a request's mechanism,
working mode and target service (``--mechanism``, ``--working-mode``, ``--url``), the flags
that build a plan request (``plan_request_options``: plan, replay), and how an answer or a
problem is printed (``emit``, ``fail``)."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import click

from api.cli.request import RequestFailed

__all__ = [
    "WORKING_MODES",
    "emit",
    "fail",
    "mechanism_option",
    "plan_request_options",
    "url_option",
    "working_mode_option",
]

WORKING_MODES = ("positive", "negative")
F = TypeVar("F", bound=Callable[..., Any])


def mechanism_option(command: F) -> F:
    return click.option(
        "--mechanism",
        help="the request's mechanism: JSON text or a JSON file, e.g. "
        '\'{"alpha1": 35, "alpha2": 40, "beta": 45}\' (angles in angle_unit; mass, radius, '
        "cog_height, gravity SI; the others keep Table 1)",
    )(command)


def working_mode_option(command: F) -> F:
    return click.option(
        "--working-mode",
        type=click.Choice(WORKING_MODES),
        help="the inverse-kinematics branch (default positive)",
    )(command)


_PLAN_REQUEST_FLAGS = (
    click.option(
        "--waypoints",
        type=click.Path(exists=True, dir_okay=False, path_type=Path),
        help="CSV of waypoints phi_y,phi_x (one per line; a header is skipped)",
    ),
    click.option("--deg", is_flag=True, help="angles in deg (angle_unit deg)"),
    click.option("--method", help="toppra, socp, collocation or ruckig"),
    click.option("--objective", help="time, time_effort, peak_torque or effort"),
    click.option("--torque", help="torque limits [N m] of actuators 1,2, e.g. 2.5,2.5"),
    click.option("--velocity", help="velocity limits [angle_unit/s] of actuators 1,2, e.g. 2,2"),
    click.option("--acceleration", help="acceleration limits [angle_unit/s^2], e.g. 50,50"),
    click.option("--rms-torque", help="RMS torque limits [N m] over the duty cycle, e.g. 1.2,1.2"),
    click.option("--dwell", type=float, help="[s] rest at the end pose in the duty cycle (duty)"),
    click.option(
        "--torque-speed",
        help="torque-speed envelope (limits.torque_speed) as JSON, [[speed, torque], ...] or a "
        "pair of such curves, e.g. '[[0,6],[1.5,6],[3,2]]'; speed in the angle unit per s",
    ),
    click.option("--duration", type=float, help="[s] for the objectives that take one"),
    click.option("--sample-period", type=float, help="[s] of the returned samples"),
    click.option("--path", "path_kind", type=click.Choice(["spline", "linear"]), help="path type"),
    click.option("--model", type=click.Choice(["rigid_body", "paper"]), help="dynamics model"),
    click.option(
        "--start-position", help="start at these actuator angles [angle_unit] (a moving robot's)"
    ),
    click.option("--start-velocity", help="the start's actuator rates [angle_unit/s], e.g. 0.5,-1"),
    click.option(
        "--start-acceleration", help="the start's actuator accelerations [angle_unit/s^2]"
    ),
    click.option(
        "--fallback",
        type=click.Choice(["allow", "never"]),
        help="never: the method's error instead of another method's plan",
    ),
    click.option(
        "--end-on-grid",
        is_flag=True,
        help="slow the plan down to a whole number of sample periods: the last sample on the grid",
    ),
    click.option(
        "--drive",
        help="the drive's terms, SI: JSON text or a JSON file, e.g. '{\"inertia\": 1e-3, "
        '"viscous": [0.01, 0.02], "coulomb": 0.05}\' (kg m^2, N m s/rad, N m)',
    ),
)


def plan_request_options(command: F) -> F:
    """The flags that build or change a plan request (``api.cli.request.plan_body``), from
    --waypoints to --drive, and --mechanism, --working-mode: ``plan`` and ``replay`` take the
    same."""
    command = mechanism_option(working_mode_option(command))
    for option in reversed(_PLAN_REQUEST_FLAGS):
        command = option(command)
    return command


def url_option(command: F) -> F:
    return click.option(
        "--url",
        help="send the request to the service at this URL (e.g. http://127.0.0.1:8000) and "
        "print what it answers, instead of answering here",
    )(command)


def fail(failed: RequestFailed) -> None:
    """Print the service's problem on stderr and exit with its status."""
    sys.stderr.buffer.write(failed.body.rstrip(b"\n") + b"\n")
    sys.stderr.flush()
    raise SystemExit(failed.exit_code) from None


def emit(body: bytes, output: Path | None) -> None:
    """``body`` on stdout, or into ``output``."""
    if output is None:
        sys.stdout.buffer.write(body)
        sys.stdout.flush()
    else:
        output.write_bytes(body)
        click.echo(f"wrote {output} ({len(body)} bytes)", err=True)
