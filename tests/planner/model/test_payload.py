"""Payload ranges: the worst torque over the box of mass, radius and cog height, and plans that
keep their limits at every value in it."""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner import InvalidInput
from planner.model.dynamics import actuator_torque
from planner.model.mechanism import Mechanism
from planner.model.payload import PayloadRange, worst_torque
from planner.planning import plan
from planner.problem import PlanInput
from planner.trajectory import LIMIT_TOLERANCE, Limits, Trajectory
from tests.helpers.workspace import random_workspace_poses

MECH = Mechanism(alpha1=math.radians(35), alpha2=math.radians(40), beta=math.radians(45), mass=8.0)
BOX = PayloadRange(mass=(8.0, 11.0), radius=(0.25, 0.3), cog_height=(0.0, 0.06))
GRID = 7  # values per parameter of the dense check of the box
TABLE1_MECH = Mechanism(mass=8.0)  # the geometry random_workspace_poses draws poses of


def box_grid(box: PayloadRange, mech: Mechanism, grid: int = GRID) -> list[Mechanism]:
    """grid x grid x 4 grid mechanisms spanning the box (the cog height the finest)."""
    axes = [np.linspace(*box.interval(name, mech), grid) for name in ("mass", "radius")]
    heights = np.linspace(*box.interval("cog_height", mech), 4 * grid)
    return [
        replace(mech, mass=float(m), radius=float(r), cog_height=float(h))
        for m in axes[0]
        for r in axes[1]
        for h in heights
    ]


@settings(max_examples=10, deadline=None)
@given(st.sampled_from(["rigid_body", "paper"]), st.integers(0, 10_000), st.floats(0.0, 0.2))
def test_worst_torque_is_the_largest_over_a_dense_grid_of_the_box(
    model: str, seed: int, h_low: float
) -> None:
    rng = np.random.default_rng(seed)
    phi = random_workspace_poses(6, seed=seed)
    phi_dot, phi_ddot = rng.normal(0, 2, (6, 2)), rng.normal(0, 40, (6, 2))
    box = replace(BOX, cog_height=(h_low, h_low + 0.1))

    def torque_of(mech: Mechanism) -> np.ndarray:
        return actuator_torque(phi, phi_dot, phi_ddot, model, mech)

    worst, where = worst_torque(torque_of, TABLE1_MECH, box)
    grid = np.max([np.abs(torque_of(m)) for m in box_grid(box, TABLE1_MECH, 4)], axis=0)
    assert np.all(worst >= grid * (1 - 1e-12))
    # the worst is reached: the torque at the reported values is it
    for n in range(6):
        for i in range(2):
            m, r, h = where[n, i]
            at = actuator_torque(
                phi[n : n + 1], phi_dot[n : n + 1], phi_ddot[n : n + 1], model,
                replace(TABLE1_MECH, mass=m, radius=r, cog_height=h),
            )  # fmt: skip
            assert abs(at[0, i]) == pytest.approx(worst[n, i], rel=1e-9, abs=1e-12)


def test_the_box_corners_do_not_suffice_for_the_cog_height() -> None:
    """Where gravity opposes the inertial torque, |tau| peaks at an interior cog height."""
    phi = random_workspace_poses(400, seed=3)
    rng = np.random.default_rng(3)
    phi_dot, phi_ddot = rng.normal(0, 2, (400, 2)), rng.normal(0, 40, (400, 2))
    box = replace(BOX, cog_height=(0.0, 0.3))

    def torque_of(mech: Mechanism) -> np.ndarray:
        return actuator_torque(phi, phi_dot, phi_ddot, "rigid_body", mech)

    worst, where = worst_torque(torque_of, TABLE1_MECH, box)
    corners = np.max(
        [
            np.abs(torque_of(replace(TABLE1_MECH, mass=m, radius=r, cog_height=h)))
            for m in (8.0, 11.0)
            for r in (0.25, 0.3)
            for h in (0.0, 0.3)
        ],
        axis=0,
    )
    interior = (worst > corners * (1 + 1e-6)) & (where[..., 2] > 0.0) & (where[..., 2] < 0.3)
    assert interior.sum() >= 10, interior.sum()


@pytest.mark.parametrize(
    ("kwargs", "field", "index"),
    [
        ({"mass": (11.0, 8.0)}, "mechanism.mass", None),
        ({"mass": (0.0, 8.0)}, "mechanism.mass", 0),
        ({"cog_height": (0.0, math.inf)}, "mechanism.cog_height", 1),
        ({"radius": (0.1, 0.2, 0.3)}, "mechanism.radius", None),
    ],
)
def test_bad_ranges_name_the_field(
    kwargs: dict[str, object], field: str, index: int | None
) -> None:
    with pytest.raises(InvalidInput) as raised:
        PayloadRange(**kwargs)  # type: ignore[arg-type]
    assert (raised.value.field, raised.value.index) == (field, index)


def test_an_rms_limit_over_a_payload_range_is_refused() -> None:
    limits = Limits((6.0, 6.0), (3.0, 3.0), rms_torque=(2.0, 2.0))
    with pytest.raises(InvalidInput) as raised:
        PlanInput(np.radians([[20.0, -10.0], [-10.0, 12.0]]), limits, mech=MECH, payload=BOX)
    assert raised.value.field == "limits.rms_torque"


WAYPOINTS = np.radians([[20.0, -10.0], [-10.0, 12.0]])
KINEMATIC = {"acceleration": (50.0, 50.0), "jerk": (500.0, 500.0)}


@functools.cache
def planned(method: str, box: PayloadRange | None = BOX) -> Trajectory:
    extra = KINEMATIC if method == "ruckig" else {}
    limits = Limits((6.0, 6.0), (3.0, 3.0), **extra)  # type: ignore[arg-type]
    return plan(
        PlanInput(WAYPOINTS, limits, method=method, mech=MECH, payload=box, sample_period=0.002)
    )


@pytest.mark.parametrize("method", ["toppra", "socp", "collocation", "ruckig"])
def test_every_limit_holds_on_a_dense_grid_of_the_box(method: str) -> None:
    trajectory = planned(method)
    s = trajectory.samples
    assert s is not None and trajectory.verification is not None
    assert trajectory.verification.ok
    worst = 0.0
    for mech in box_grid(BOX, MECH):
        tau = actuator_torque(s.phi, s.phi_dot, s.phi_ddot, trajectory.model, mech)
        worst = max(worst, float(np.abs(tau).max() / 6.0))
    assert worst <= 1 + LIMIT_TOLERANCE
    assert worst >= 0.99  # time-optimal for the worst of the box: the limit is reached
    assert worst <= max(trajectory.verification.max_torque_ratio) * (1 + 1e-9)
    named = trajectory.verification.worst_payload
    assert named is not None and all(set(p) == {"mass", "radius", "cog_height"} for p in named)
    for values in named:
        assert 8.0 <= values["mass"] <= 11.0 and 0.0 <= values["cog_height"] <= 0.06
    # planned for the mechanism's own values alone, the motion is faster (and unsafe)
    assert planned(method, None).duration < trajectory.duration
