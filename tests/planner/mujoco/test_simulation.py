"""The MuJoCo checks at small size: kinematics, inverse dynamics, tracking, the benchmark."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from planner import actuator_torque, inverse_kinematics, reachable
from planner.mujoco.replay import (
    check_inverse_dynamics,
    check_kinematics,
    motion_reference,
    reference,
    track,
)
from planner.mujoco.simulation import Simulation, platform_angles
from planner.paper_motions import eq29, eq30
from planner.planning import plan
from planner.problem import PlanInput
from planner.trajectory import Limits, TrajectorySample

KINEMATICS_TOL = 1e-9  # [rad] the benchmark's threshold is 1e-6; MuJoCo reaches 1e-12
TORQUE_TOL = 1e-4  # [N m] the benchmark's threshold is 1e-3; the 1e-6 kg links cost ~5e-6


@pytest.fixture(scope="module")
def sim() -> Simulation:
    return Simulation()


def _every(ref: TrajectorySample, stride: int) -> TrajectorySample:
    rows = np.arange(0, len(ref.time), stride)
    return TrajectorySample(*(getattr(ref, f)[rows] for f in ref.__dataclass_fields__))


def test_platform_angles_invert_the_rotation() -> None:
    from planner.model.rotations import AXIS_X, AXIS_Y, axis_rotation

    phi = np.radians([[10.0, -20.0], [-35.0, 5.0], [0.0, 0.0]])
    rot = axis_rotation(AXIS_Y, phi[:, 0]) @ axis_rotation(AXIS_X, phi[:, 1])
    assert platform_angles(rot) == pytest.approx(phi, abs=1e-15)


def test_mujoco_assembles_our_ik_angles_at_the_requested_orientation(sim: Simulation) -> None:
    rng = np.random.default_rng(7)
    phi = np.radians(rng.uniform(-20.0, 20.0, (40, 2)))
    phi = phi[reachable(phi)]
    assert len(phi) > 20
    theta = inverse_kinematics(phi)
    errors = [np.abs(sim.assemble(t) - p).max() for t, p in zip(theta, phi, strict=True)]
    assert max(errors) < KINEMATICS_TOL
    ref = _every(motion_reference(eq29, 2.0, 1e-3), 100)
    assert check_kinematics(sim, ref).max() < KINEMATICS_TOL


@pytest.mark.parametrize("motion", [eq29, eq30])
def test_mujoco_inverse_dynamics_equals_rigid_body_not_paper(
    sim: Simulation, motion: object
) -> None:
    ref = _every(motion_reference(motion, 2.0, 1e-3), 100)  # type: ignore[arg-type]
    ident = check_inverse_dynamics(sim, ref)
    assert np.abs(ident.rigid - ref.torque).max() < TORQUE_TOL
    assert np.abs(ident.soft - ref.torque).max() < TORQUE_TOL
    paper = actuator_torque(ref.phi, ref.phi_dot, ref.phi_ddot, "paper")
    off_axis = np.abs(ref.phi[:, 1]) > math.radians(2.0)
    assert np.abs(ident.rigid - paper)[off_axis].max() > 10 * TORQUE_TOL
    on_axis = np.abs(ref.phi[:, 1]) < 1e-12
    if on_axis.any():  # eq. 30 passes phi_x = 0 at t = 0, 1, 2 s: the models agree there
        assert np.abs(ident.rigid - paper)[on_axis].max() < TORQUE_TOL


def test_mujoco_inverse_dynamics_of_a_plan(sim: Simulation) -> None:
    limits = Limits(torque=(5.0, 5.0), velocity=(2.0, 2.0))
    trajectory = plan(PlanInput(np.radians([[5.0, -5.0], [-5.0, 5.0]]), limits, method="toppra"))
    ref = _every(reference(trajectory, 1e-3), 25)
    assert np.abs(check_kinematics(sim, ref)).max() < KINEMATICS_TOL
    assert np.abs(check_inverse_dynamics(sim, ref).rigid - ref.torque).max() < TORQUE_TOL


def test_feedforward_tracks_far_better_than_pd_alone(sim: Simulation) -> None:
    ref = motion_reference(eq30, 0.4, sim.options.timestep)
    ff = track(sim, ref)
    pd = track(sim, ref, feedforward=False)
    assert ff.orientation_error[0] < 1e-12 and pd.orientation_error[0] < 1e-12
    assert ff.orientation_error.max() < 1e-5
    assert pd.orientation_error.max() > 1e-3
    assert pd.orientation_error.max() > 10 * ff.orientation_error.max()
    assert np.all(np.isfinite(ff.theta_ddot))


def test_benchmark_quick_writes_the_four_keys_and_meets_the_thresholds(tmp_path: Path) -> None:
    from benchmarks.simulate.run import main

    assert main(["--out", str(tmp_path), "--quick"]) == 0
    results = json.loads((tmp_path / "simulate.json").read_text())
    assert results["kinematics_max_error"] <= 1e-6
    assert results["torque_agreement_max_abs"] <= 1e-3
    ratio = results["tracking_error_max_pd_only"] / results["tracking_error_max_feedforward"]
    assert ratio >= 10
    assert set(results["motions"]) == {"eq30", "plan_toppra"}
    assert results["motions"]["eq30"]["torque_agreement_paper_max_abs"] > 1e-3
    assert results["open_loop_drift_max"] > 0
    drive = results["drive"]  # the toppra plan with a drive, in the model with it
    assert results["passed"]["drive"] and set(drive["plans"]) == {"toppra"}
    toppra = drive["plans"]["toppra"]
    assert toppra["duration"] > toppra["duration_no_drive"]  # the drive's torque slows it
    assert toppra["torque_agreement_max_abs"] <= 1e-3 and toppra["saturated_steps"] == 0
    assert toppra["tracking_error_max_omitted"] >= 10 * toppra["tracking_error_max_feedforward"]
    markdown = (tmp_path / "simulate.md").read_text()
    assert "| eq30 |" in markdown and "| plan_toppra |" in markdown
    assert "| toppra | 0.5" in markdown  # the drive table's row
    for name in results["figures"]:
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
