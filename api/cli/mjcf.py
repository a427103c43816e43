"""``spm-planner mjcf``: the MuJoCo model (MJCF) of a mechanism, the bytes ``GET
/v1/mechanism/mjcf`` answers with the same values (the route's own function, here).

The options are the route's query parameters: ``--mechanism`` (its alpha1, alpha2, beta in the
angle unit, mass, radius, cog_height, gravity SI), ``--working-mode``, ``--deg``, and a plan's
drive and torque limit, SI, each one number for both actuators or a pair ``a,b``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from api.cli.options import emit, fail, mechanism_option, working_mode_option
from api.cli.request import RequestFailed, members_of, problem

__all__ = ["MECHANISM_MEMBERS", "PATH", "mjcf", "mjcf_query", "mjcf_text"]

PATH = "/v1/mechanism/mjcf"
# the members of --mechanism the route takes as query parameters
MECHANISM_MEMBERS = ("alpha1", "alpha2", "beta", "mass", "radius", "cog_height", "gravity")
DRIVE_FLAGS = ("inertia", "viscous", "coulomb", "torque")


def _numbers(text: str, name: str) -> list[float]:
    """One number or a pair ``a,b``."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) not in (1, 2):
        raise click.BadParameter(f"expected a number or a pair a,b, got {text!r}", param_hint=name)
    return values


def mjcf_query(
    mechanism: str | None, working_mode: str | None, deg: bool, flags: dict[str, str | None]
) -> dict[str, Any]:
    """The route's query parameters of the options (those given)."""
    query: dict[str, Any] = {"angle_unit": "deg" if deg else "rad"}
    members = members_of(mechanism, "--mechanism") or {}
    unknown = sorted(set(members) - set(MECHANISM_MEMBERS))
    if unknown:
        raise click.BadParameter(
            f"unknown members {', '.join(unknown)}: the model takes {', '.join(MECHANISM_MEMBERS)}",
            param_hint="--mechanism",
        )
    query |= members
    if working_mode is not None:
        query["working_mode"] = working_mode
    for name in DRIVE_FLAGS:
        text = flags.get(name)
        if text is not None:
            query[name] = _numbers(text, f"--{name}")
    return query


def mjcf_text(query: dict[str, Any]) -> bytes:
    """The body ``GET /v1/mechanism/mjcf`` answers ``query`` with; RequestFailed with the
    service's problem if it is refused."""
    from fastapi.exceptions import RequestValidationError
    from pydantic import ValidationError

    from api.routes.sim import mechanism_mjcf
    from api.schemas_sense import MjcfQuery
    from planner.errors import PlannerError

    raw = json.dumps(query).encode()  # what the problem handlers read the angle unit from
    try:
        parsed = MjcfQuery.model_validate(query)
    except ValidationError as exc:
        errors = [{**e, "loc": ("query", *e["loc"])} for e in exc.errors(include_url=False)]
        raise problem(RequestValidationError(errors), raw, PATH) from None
    try:
        return bytes(mechanism_mjcf(parsed).body)
    except PlannerError as exc:
        raise problem(exc, raw, PATH) from None


@click.command()
@mechanism_option
@working_mode_option
@click.option("--deg", is_flag=True, help="the mechanism's angles in deg")
@click.option("--inertia", help="[kg m^2] drive.inertia: the actuator joints' armature (a or a,b)")
@click.option("--viscous", help="[N m s/rad] drive.viscous: the joints' damping (a or a,b)")
@click.option("--coulomb", help="[N m] drive.coulomb: the joints' frictionloss (a or a,b)")
@click.option("--torque", help="[N m] limits.torque: the motors' force range (a or a,b)")
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), help="write here")
def mjcf(
    mechanism: str | None,
    working_mode: str | None,
    deg: bool,
    output: Path | None,
    **flags: str | None,
) -> None:
    """The MJCF (MuJoCo) model of the mechanism, with a plan's drive and force range: the
    XML of GET /v1/mechanism/mjcf.

    \b
    Example:
      spm-planner mjcf --deg --mechanism '{"alpha1": 35}' --inertia 0.05 --torque 5 -o spm.xml
    """
    query = mjcf_query(mechanism, working_mode, deg, flags)
    try:
        body = mjcf_text(query)
    except RequestFailed as failed:
        fail(failed)
    emit(body, output)
