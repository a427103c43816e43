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
from planner.duty import Duty, _largest_on_unit_interval, duty_rms, rms_torque
from planner.model.dynamics import actuator_torque
from planner.model.mechanism import Mechanism
from planner.model.payload import PayloadRange, worst_torque
from planner.planning import plan
from planner.problem import PlanInput, PlanProblem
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


def rms_at(trajectory: Trajectory, mech: Mechanism, dwell: float) -> np.ndarray:
    """The RMS (2,) of the same motion under one mechanism of the box (no range)."""
    return rms_torque(replace(trajectory, mech=mech, payload=None), dwell)


@pytest.mark.parametrize("dwell", [0.0, 0.4])
def test_the_rms_over_the_box_is_the_largest_of_a_dense_grid_and_is_reached(dwell: float) -> None:
    trajectory = replace(planned("toppra"), payload=BOX)
    box = duty_rms(trajectory, dwell)
    assert box.worst_payload is not None
    grid = np.array([rms_at(trajectory, m, dwell) for m in box_grid(BOX, MECH, grid=3)])
    assert np.all(grid <= box.rms * (1 + 1e-9))  # no value of the box above it
    assert np.all(grid.max(axis=0) >= box.rms * (1 - 1e-3))  # and the grid comes close
    for i in range(2):  # at the parameters it names, one mechanism's RMS is the box's
        worst = replace(MECH, **box.worst_payload[i])
        assert rms_at(trajectory, worst, dwell)[i] == pytest.approx(box.rms[i], rel=1e-9)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(-10.0, 10.0), min_size=5, max_size=5),
)
def test_the_quartic_s_largest_value_on_the_interval_is_found(coefficients: list[float]) -> None:
    poly = np.array([coefficients])
    best, at = _largest_on_unit_interval(poly)
    t = np.linspace(-1.0, 1.0, 20001)
    dense = np.polynomial.polynomial.polyval(t, poly[0])
    assert best[0] >= dense.max() - 1e-9 * (1 + abs(dense.max()))
    assert np.polynomial.polynomial.polyval(at[0], poly[0]) == pytest.approx(best[0], abs=1e-12)
    assert -1.0 <= at[0] <= 1.0


# socp, not collocation (10 s): collocation's NLP imposes the RMS limit for the upper corner,
# and the same slow-down (planner.rms_limit) covers the box, as for these
@pytest.mark.parametrize("method", ["toppra", "socp"])
def test_an_rms_limit_holds_over_the_whole_payload_box(method: str) -> None:
    dwell = 0.3
    free = plan(
        PlanInput(
            WAYPOINTS,
            Limits((6.0, 6.0), (3.0, 3.0)),
            mech=MECH,
            payload=BOX,
            method=method,
            duty=Duty(dwell),
        )
    )
    rms = tuple(0.85 * np.asarray(free.stats["rms_torque"]))
    limits = Limits((6.0, 6.0), (3.0, 3.0), rms_torque=rms)  # type: ignore[arg-type]
    limited = plan(
        PlanInput(WAYPOINTS, limits, mech=MECH, payload=BOX, method=method, duty=Duty(dwell))
    )
    got = np.asarray(limited.stats["rms_torque"])
    assert np.all(got <= np.asarray(rms) * (1 + LIMIT_TOLERANCE))
    assert np.max(got / rms) >= 1 - 1e-3  # just enough: the limit is reached somewhere
    assert limited.duration > free.duration
    grid = np.array([rms_at(limited, m, dwell) for m in box_grid(BOX, MECH, grid=3)])
    assert np.all(grid <= np.asarray(rms) * (1 + LIMIT_TOLERANCE))
    assert limited.verification is not None and limited.verification.ok
    worst = limited.stats["rms_worst_payload"]
    assert [set(w) for w in worst] == [{"mass", "radius", "cog_height"}] * 2


@settings(max_examples=30, deadline=None)
@given(st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_the_box_rows_hold_every_torque_coefficient_of_the_box(
    fm: float, fr: float, fh: float
) -> None:
    """``ActuatorPath.box_coefficients``: each path coefficient (a, b, c) of any mechanism of
    the box lies between the smallest and largest of the upper corner's and the box rows'."""
    problem = PlanProblem.of(
        PlanInput(WAYPOINTS, Limits((6.0, 6.0), (3.0, 3.0)), mech=MECH, payload=BOX)
    )
    path = problem.actuator_paths()[0]
    s = np.linspace(0.0, path.piece.length, 40)
    top, box = path.coefficients(s)[0], path.box_coefficients(s)
    assert box is not None
    point = {
        name: lo + f * (hi - lo)
        for (name, (lo, hi)), f in zip(
            ((n, BOX.interval(n, MECH)) for n in ("mass", "radius", "cog_height")),
            (fm, fr, fh),
            strict=True,
        )
    }
    inside = replace(path, mech=replace(path.mech, **point), payload=None).coefficients(s)[0]
    for name in ("a", "b", "c"):
        sets = np.concatenate([getattr(top, name), getattr(box, name)], axis=1)
        sets = sets.reshape(len(s), -1, 2)
        value = getattr(inside, name)
        scale = 1e-12 * (1.0 + np.abs(sets).max())
        assert np.all(value >= sets.min(axis=1) - scale)
        assert np.all(value <= sets.max(axis=1) + scale)
    # and so every torque of a path motion (u, x): a convex combination of the sets', the
    # same weights for a, b and c, so never larger than the largest of them
    u, x = 3.0 * (fm - 0.5), 2.0 * fr

    def torque(c: object) -> np.ndarray:
        return c.a * u + c.b * x + c.c  # type: ignore[attr-defined,no-any-return]

    sets = np.concatenate([torque(top), torque(box)], axis=1).reshape(len(s), -1, 2)
    largest = np.abs(sets).max(axis=1)
    assert np.all(np.abs(torque(inside)) <= largest * (1 + 1e-12) + 1e-12)
