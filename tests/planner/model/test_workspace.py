"""planner.model.workspace: the reachable grid, the reason of each unreachable pose, cond(J), the
boundary polygons; checked against the kinematics and an independent statement of eqs. 10, 12."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import (
    InvalidInput,
    Mechanism,
    Unreachable,
    WorkingMode,
    condition_number,
    differential_kinematics,
    inverse_kinematics,
    reachable,
)
from planner.model.workspace import (
    MAX_GRID_CELLS,
    REASONS,
    boundary_polygons,
    classify,
    grid_axis,
    workspace_grid,
)

DEG = math.pi / 180.0
TABLE1 = Mechanism()
MODES = (WorkingMode(1, 1), WorkingMode(-1, -1))
OTHER = Mechanism(alpha1=30 * DEG, alpha2=35 * DEG, beta=40 * DEG)  # a mechanism other than Table 1


def code(name: str) -> int:
    return REASONS.index(name)


def shoelace(ring: np.ndarray) -> float:
    """Signed area of a closed ring (K, 2)."""
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]))


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("mech", [TABLE1, OTHER])
def test_classify_agrees_with_reachable_and_with_the_kinematics(
    mech: Mechanism, mode: WorkingMode
) -> None:
    rng = np.random.default_rng(11)
    phi = rng.uniform(-40 * DEG, 40 * DEG, (4000, 2))
    codes = classify(phi, mech, mode)
    inside = codes == 0
    assert 0.2 < inside.mean() < 0.95  # the box holds both kinds
    np.testing.assert_array_equal(inside, reachable(phi, mech, mode) & (codes != code("singular")))
    # where classify says reachable, J exists; elsewhere inverse kinematics refuses the pose
    cond = condition_number(differential_kinematics(phi[inside], mech, mode).jacobian)
    assert np.isfinite(cond).all() and cond.min() >= 1.0
    for i in np.flatnonzero(~inside)[:25]:
        with pytest.raises(Unreachable):
            inverse_kinematics(phi[i : i + 1], mech, mode)


def test_reasons_name_the_closure_and_the_assembly_mode() -> None:
    poses = np.radians([[0.0, 0.0], [-25.0, 0.0], [0.0, 25.0], [-25.0, 25.0], [-17.5, -19.5]])
    codes = classify(poses)
    assert [REASONS[c] for c in codes] == [
        "reachable",
        "closure1",  # phi_y below beta - (alpha1 + alpha2) = -18.13 deg (eq. 10)
        "closure2",  # phi_x above alpha1 + alpha2 - beta = 18.13 deg at phi_y = 0 (eq. 12)
        "closures",
        "assembly_mode",
    ]
    with pytest.raises(Unreachable, match="closure 1"):
        inverse_kinematics(poses[1])
    with pytest.raises(Unreachable, match="closure 2"):
        inverse_kinematics(poses[2])
    with pytest.raises(Unreachable, match="assembly mode"):
        inverse_kinematics(poses[4])


def test_table1_grid_matches_eqs_10_and_12() -> None:
    """Fig. 18's square: leg i's closure is real iff the angle between B_i and P_i lies in
    [|alpha1 - alpha2|, alpha1 + alpha2] (eqs. 10, 12), written here independently."""
    grid = workspace_grid((-20 * DEG, 20 * DEG), (-20 * DEG, 20 * DEG), 0.25 * DEG)
    assert grid.reason.shape == (161, 161)
    assert grid.phi_y[-1] == pytest.approx(20 * DEG) and grid.phi_x[0] == pytest.approx(-20 * DEG)
    py, px = np.meshgrid(grid.phi_y, grid.phi_x, indexing="xy")
    b, lo, hi = TABLE1.beta, abs(TABLE1.alpha1 - TABLE1.alpha2), TABLE1.alpha1 + TABLE1.alpha2
    a31 = np.arccos(np.cos(py) * np.cos(b) + np.sin(py) * np.sin(b))
    a32 = np.arccos(np.cos(px) * np.cos(b) - np.cos(py) * np.sin(px) * np.sin(b))
    leg1, leg2 = (a31 >= lo) & (a31 <= hi), (a32 >= lo) & (a32 <= hi)
    r = grid.reason
    np.testing.assert_array_equal(np.isin(r, [code("closure1"), code("closures")]), ~leg1)
    np.testing.assert_array_equal(np.isin(r, [code("closure2"), code("closures")]), ~leg2)
    counts = {name: int(np.sum(r == k)) for k, name in enumerate(REASONS)}
    assert counts == {
        "reachable": 23529,
        "closure1": 1248,
        "closure2": 1076,
        "closures": 40,
        "assembly_mode": 28,
        "singular": 0,
    }
    assert grid.reachable_fraction == pytest.approx(23529 / 161**2)
    # cond(J) on the reachable cells only; the largest near the assembly-mode corner
    cond = grid.condition
    assert np.isnan(cond[~grid.reachable]).all() and np.isfinite(cond[grid.reachable]).all()
    assert np.nanmin(cond) == pytest.approx(1.0, abs=1e-9)
    assert np.nanmax(cond) == pytest.approx(867.2869, rel=1e-4)
    j, i = np.unravel_index(np.nanargmax(cond), cond.shape)
    assert (np.degrees(grid.phi_y[i]), np.degrees(grid.phi_x[j])) == pytest.approx((-18, -18.25))


def test_boundary_rings_enclose_the_reachable_area() -> None:
    step = 0.25 * DEG
    grid = workspace_grid((-20 * DEG, 20 * DEG), (-20 * DEG, 20 * DEG), step)
    assert len(grid.boundary) == 1
    ring = grid.boundary[0]
    np.testing.assert_array_equal(ring[0], ring[-1])
    assert np.all(np.any(np.diff(ring, axis=0) != 0, axis=1))  # no point repeated
    assert (np.abs(ring) <= 20 * DEG + 1e-15).all()
    # the ring's area is the reachable cells' area, within half a cell along the perimeter
    area = abs(shoelace(ring))
    box = (40 * DEG) ** 2
    perimeter = float(np.sum(np.linalg.norm(np.diff(ring, axis=0), axis=1)))
    assert area == pytest.approx(grid.reachable_fraction * box, abs=perimeter * step)
    assert 0.90 * box < area < 0.92 * box
    # points of the ring away from the box edge separate reachable and unreachable poses
    inner = ring[(np.abs(ring) < 20 * DEG - 1e-9).all(axis=1)]
    assert len(inner) > 100
    centre = np.zeros(2)
    toward = inner + 0.05 * DEG * (centre - inner) / np.linalg.norm(inner, axis=1)[:, None]
    away = inner - 0.05 * DEG * (centre - inner) / np.linalg.norm(inner, axis=1)[:, None]
    assert reachable(toward).mean() > 0.95 and reachable(away).mean() < 0.05


def test_a_fully_reachable_box_is_its_own_boundary() -> None:
    grid = workspace_grid((-15 * DEG, 15 * DEG), (-10 * DEG, 10 * DEG), 1 * DEG)
    assert grid.reachable.all() and grid.reason.shape == (21, 31)
    (ring,) = grid.boundary
    assert abs(shoelace(ring)) == pytest.approx(30 * DEG * 20 * DEG, rel=1e-12)
    assert np.nanmax(grid.condition) < 7.1  # the paper's singularity-free interior


def test_other_mechanism_and_negative_mode() -> None:
    grid = workspace_grid((-30 * DEG, 30 * DEG), (-30 * DEG, 30 * DEG), 1 * DEG, OTHER, MODES[1])
    assert grid.reason.shape == (61, 61)
    py, px = np.meshgrid(grid.phi_y, grid.phi_x, indexing="xy")
    phi = np.column_stack([py.ravel(), px.ravel()])
    np.testing.assert_array_equal(
        grid.reachable.ravel(), reachable(phi, OTHER, MODES[1]) & (grid.reason.ravel() != 5)
    )
    assert 0.3 < grid.reachable_fraction < 1.0
    assert grid.boundary and all(np.array_equal(r[0], r[-1]) for r in grid.boundary)


def test_grid_axis_and_its_errors() -> None:
    np.testing.assert_allclose(grid_axis(0.0, 1.0, 0.25, "phi_y"), [0, 0.25, 0.5, 0.75, 1.0])
    np.testing.assert_allclose(grid_axis(0.0, 0.9, 0.25, "phi_y"), [0, 0.25, 0.5, 0.75])
    assert len(grid_axis(-20 * DEG, 20 * DEG, 0.1 * DEG, "phi_x")) == 401  # rounding kept
    with pytest.raises(InvalidInput) as info:
        grid_axis(1.0, 0.0, 0.1, "phi_x")
    assert info.value.field == "phi_x"
    with pytest.raises(InvalidInput) as info:
        grid_axis(0.0, 1.0, 1e-300, "phi_x")  # refused before anything is allocated
    assert info.value.field == "step"
    with pytest.raises(InvalidInput) as info:
        grid_axis(1.0, 0.0, 0.1, "phi_x")
    assert info.value.field == "phi_x"
    with pytest.raises(InvalidInput) as info:
        grid_axis(0.0, 1.0, 0.0, "phi_x")
    assert info.value.field == "step"
    side = math.isqrt(MAX_GRID_CELLS) + 1
    with pytest.raises(InvalidInput) as info:
        workspace_grid((0.0, side - 1.0), (0.0, side - 1.0), 1.0)
    assert info.value.field == "step"


def test_boundary_of_a_single_row_is_empty() -> None:
    assert boundary_polygons(np.zeros(1), np.zeros(3), np.ones((3, 1))) == ()


NEWCOMER = Mechanism(alpha1=35 * DEG, alpha2=40 * DEG, beta=45 * DEG)  # the mechanism


@pytest.mark.parametrize(
    ("low", "high", "step", "shown"),
    [
        (-60.0, 0.0, 0.5, [-60.0, -59.5, -59.0, -58.5]),  # deg
        (-20.0, 20.0, 0.25, [-20.0, -19.75, -19.5, -19.25]),  # deg
        (-0.5, 0.5, 0.01, [-0.5, -0.49, -0.48, -0.47]),  # rad
        (-1.05, 1.05, 0.15, [-1.05, -0.9, -0.75, -0.6]),  # rad
    ],
)
def test_grid_axis_values_are_exact_to_the_step(
    low: float, high: float, step: float, shown: list[float]
) -> None:
    axis = grid_axis(low, high, step, "phi_y")
    assert axis.tolist()[:4] == shown and axis[-1] == high
    # every value prints as the decimal low + k step: no -59.99999999999999, no 0.07000000000000001
    digits = max(len(repr(step).split(".")[1]), len(repr(low).split(".")[1]))
    for k, value in enumerate(axis.tolist()):
        assert value == round(low + k * step, digits), (k, value)
        assert len(repr(value).split(".")[1]) <= digits, repr(value)


def test_grid_axis_of_a_step_without_a_short_decimal() -> None:
    axis = grid_axis(-20 * DEG, 20 * DEG, 1 * DEG, "phi_y")  # pi / 180: as low + k step
    np.testing.assert_allclose(axis, -20 * DEG + DEG * np.arange(41), rtol=0, atol=1e-15)


def test_usable_region_is_the_reachable_one_below_max_condition() -> None:
    bounds = (-40 * DEG, 40 * DEG)
    grid = workspace_grid(bounds, bounds, 0.5 * DEG, NEWCOMER, max_condition=10.0)
    assert grid.usable is not None and grid.usable_fraction is not None
    cond = grid.condition
    expected = grid.reachable & (np.nan_to_num(cond, nan=np.inf) <= 10.0)
    np.testing.assert_array_equal(grid.usable, expected)
    assert np.nanmax(cond) > 1e8  # near-singular poses are reachable, and not usable
    assert 0.3 < grid.usable_fraction < grid.reachable_fraction
    assert grid.usable_boundary
    # each ring closes, lies in the box and encloses only usable poses as far as the grid sees
    for ring in grid.usable_boundary:
        assert np.array_equal(ring[0], ring[-1]) and np.all(np.abs(ring) <= 40 * DEG + 1e-15)
    total = sum(abs(shoelace(r)) for r in grid.usable_boundary)
    cell = (0.5 * DEG) ** 2
    assert total == pytest.approx(grid.usable.sum() * cell, rel=0.05)  # the area it encloses
    assert total < sum(abs(shoelace(r)) for r in grid.boundary)


def test_usable_rings_grow_with_max_condition() -> None:
    bounds = (-40 * DEG, 40 * DEG)
    areas = []
    for limit in (3.0, 10.0, 100.0):
        grid = workspace_grid(bounds, bounds, 1 * DEG, NEWCOMER, max_condition=limit)
        areas.append(sum(abs(shoelace(r)) for r in grid.usable_boundary))
    assert areas[0] < areas[1] < areas[2]
    without = workspace_grid(bounds, bounds, 1 * DEG, NEWCOMER)
    assert (
        without.usable is None and without.usable_boundary == () and without.usable_fraction is None
    )
    with pytest.raises(InvalidInput) as info:
        workspace_grid(bounds, bounds, 1 * DEG, NEWCOMER, max_condition=0.5)
    assert info.value.field == "max_condition"
