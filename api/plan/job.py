"""``PlanJob``: what a solver process is given for one plan, as plain, picklable data."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from api.schemas import AngleUnit
from planner.problem import PlanInput

__all__ = ["Output", "PlanJob"]

# How a plan's body is rendered: the names of api.plan.formats.FORMATS
Output = Literal["json", "joint_trajectory", "csv", "png", "mcap"]


@dataclass(frozen=True)
class PlanJob:
    """One plan: the library's input (SI) and how to render its result."""

    input: PlanInput
    output: Output
    angle_unit: AngleUnit  # of the rendered body, where the format is not SI-only
    joint_names: tuple[str, str] = ("actuator1", "actuator2")  # of the ROS-shaped outputs
