"""``ruckig``: time-optimal jerk-limited motion in actuator space through the waypoints.

The waypoints' actuator images are joined by ruckig segments, chained at rest (``"stop"``) or
through searched waypoint states (``"pass_through"``), then slowed uniformly until the torque
limits hold; from rest at the first waypoint or from the robot's measured state. The method,
its choices and its ``stats``: docs/ruckig.md. The modules, one concern each:

- ``motion``: a segment's constant-jerk phases, evaluated exactly; the chain as a JerkMotion;
- ``segment``: one ruckig segment between two waypoint states, and whether it is admissible;
- ``reference``: the reference motion and the dynamic programme that starts the search;
- ``search``: the local search of the pass-through states (why it is built so, measured);
- ``torque``: the uniform slow-down that meets the torque limits, and the static check;
- ``start``: a moving start (the measured state as waypoint 0's), and the check that excuses
  its brake;
- ``head``: a chain from a moving start made torque-feasible (its tail slowed, its head
  planned again);
- ``brake``: the fallback from a moving start, braking to rest first;
- ``chaining``: ``plan_ruckig``, the entry point.
"""

from planner.planners.ruckig.chaining import CHAININGS, Chaining, plan_ruckig
from planner.planners.ruckig.motion import ActuatorMotion, RuckigSegment, actuator_jerk
from planner.planners.ruckig.segment import (
    OVERSHOOT,
    KinematicLimits,
    WaypointStates,
    kinematic_limits,
)
from planner.planners.ruckig.torque import MAX_SCALE_STEPS, SCALE_RTOL

__all__ = [
    "CHAININGS",
    "MAX_SCALE_STEPS",
    "OVERSHOOT",
    "SCALE_RTOL",
    "ActuatorMotion",
    "Chaining",
    "KinematicLimits",
    "RuckigSegment",
    "WaypointStates",
    "actuator_jerk",
    "kinematic_limits",
    "plan_ruckig",
]
