"""A plan with a drive replayed in MuJoCo with it: MuJoCo's torques against the plan's (the
mechanism's and the drive's), and the tracking of its feedforward against a plan without a
drive, without saturating the force range."""

from __future__ import annotations

import contextlib
import io
import re
from dataclasses import astuple
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from planner.model.drive import NO_DRIVE, Drive
from planner.mujoco.actuators import plan_options, saturation
from planner.mujoco.replay import (
    TrackingRun,
    check_inverse_dynamics,
    friction_band,
    friction_rate,
    reference,
    step_feedforward,
    track,
    without_drive,
)
from planner.mujoco.simulation import Simulation
from planner.planning import plan
from planner.problem import JERK_METHODS, PlanInput
from planner.trajectory import Limits, TrajectorySample

DRIVE = Drive(inertia=0.05, viscous=0.5, coulomb=(0.2, 0.15))  # [kg m^2], [N m s/rad], [N m]
LIMITS = Limits((5.0, 5.0), (2.0, 2.0), (20.0, 20.0), (400.0, 400.0))
WAYPOINTS = np.radians([[6.0, -6.0], [-4.0, 4.0]])
# [N m] MuJoCo against our torques: the benchmark's threshold is 1e-3; the 1e-6 kg links and
# the soft solver's 1e-4 leave ~1e-5
TORQUE_TOL = 1e-4
TRACKING_FACTOR = 10.0  # the drive's plan tracks within this times the no-drive plan's error
OMITTED_RATIO = 30.0  # the drive left out of the feedforward: at least this much worse


def _plan(method: str, drive: Drive) -> tuple[PlanInput, TrajectorySample]:
    limits = LIMITS if method in JERK_METHODS else Limits(*astuple(LIMITS)[:3])
    inp = PlanInput(WAYPOINTS, limits, method=method, drive=drive)
    return inp, reference(plan(inp), plan_options(inp).timestep)


def _max_rms(run: TrackingRun) -> tuple[float, float]:
    return float(run.orientation_error.max()), float(np.sqrt(np.mean(run.orientation_error**2)))


@pytest.mark.parametrize("method", ["toppra", "ruckig"])
def test_mujoco_with_the_drive_needs_our_torques_but_in_the_friction_band(method: str) -> None:
    inp, ref = _plan(method, DRIVE)
    sim = Simulation(options=plan_options(inp))
    rows = np.unique(np.r_[np.arange(0, len(ref.time), 10), len(ref.time) - 1])
    sub = TrajectorySample(*(getattr(ref, f)[rows] for f in ref.__dataclass_fields__))
    ident = check_inverse_dynamics(sim, sub)
    band = friction_band(sub, sim.options.timestep)
    # toppra leaves rest accelerating (MuJoCo holds against it), ruckig with no acceleration
    assert band[0].all() if method == "toppra" else not band[0].any()
    assert band[-1].all()  # both actuators brake into the stop faster than b |theta_dot|
    difference = ident.rigid - sub.torque
    assert np.abs(difference[~band]).max() < TORQUE_TOL
    assert np.abs(ident.soft - sub.torque)[~band].max() < TORQUE_TOL
    # in the band, MuJoCo's friction takes the side of theta_ddot + b theta_dot
    side = np.sign(sub.theta_ddot + friction_rate(sim.options.timestep) * sub.theta_dot)
    predicted = np.asarray(DRIVE.coulomb) * (side - np.sign(sub.theta_dot))
    assert np.abs(difference - predicted).max() < TORQUE_TOL
    assert np.abs(predicted[band]).min() >= min(DRIVE.coulomb)  # a coulomb or two off


@pytest.mark.parametrize("method", ["toppra", "ruckig"])
def test_the_drive_feedforward_tracks_as_well_as_without_a_drive_never_saturating(
    method: str,
) -> None:
    bare_input, bare_ref = _plan(method, NO_DRIVE)
    inp, ref = _plan(method, DRIVE)
    bare_options, options = plan_options(bare_input), plan_options(inp)
    assert options.drive == DRIVE and options.force_range == LIMITS.torque
    bare = track(Simulation(options=bare_options), bare_ref)
    sim = Simulation(options=options)
    fed = track(sim, ref, drive=DRIVE)
    omitted = track(sim, without_drive(ref, DRIVE))
    (bare_max, bare_rms), (fed_max, fed_rms) = _max_rms(bare), _max_rms(fed)
    omitted_max, omitted_rms = _max_rms(omitted)
    assert fed_max <= TRACKING_FACTOR * bare_max and fed_rms <= TRACKING_FACTOR * bare_rms
    assert omitted_max >= OMITTED_RATIO * fed_max and omitted_rms >= OMITTED_RATIO * fed_rms
    sat = saturation(fed.torque, fed.theta_dot, options)
    assert sat.count == 0 and max(sat.max_ratio) > 0.9  # close to the range, never beyond
    assert np.abs(ref.torque).max() <= max(LIMITS.torque)


@pytest.mark.parametrize(
    ("rates", "mean_side"),
    [
        ((0.0, 0.004), 1.0),  # a start from rest: the whole step moves forward
        ((1e-35, -0.004), -1.0),  # a rounding error's rate at rest does not set the side
        ((0.003, -0.001), 0.5),  # a reversal at 3/4 of the step
        ((-0.5, -0.6), -1.0),
        ((0.0, 0.0), 0.0),
    ],
)
def test_the_step_feedforward_takes_the_dry_friction_over_the_step(
    rates: tuple[float, float], mean_side: float
) -> None:
    theta_dot = np.array([[rates[0], 0.0], [rates[1], 0.0]])
    theta_ddot = np.array([[1.0, 0.0], [2.0, 0.0]])
    mechanism = np.array([[0.5, -0.25], [1.5, -0.75]])
    drive = Drive(inertia=0.05, viscous=0.5, coulomb=(0.2, 0.15))
    zeros = np.zeros((2, 2))
    ref = TrajectorySample(
        np.array([0.0, 1e-3]), zeros, zeros, zeros, zeros, theta_dot, theta_ddot,
        mechanism + drive.torque(theta_dot, theta_ddot),
    )  # fmt: skip
    held = step_feedforward(ref, drive)
    linear = 0.05 * 1.5 + 0.5 * (rates[0] + rates[1]) / 2  # inertia and viscous, their mean
    assert held[0, 0] == pytest.approx(1.0 + linear + 0.2 * mean_side, rel=1e-12)
    assert held[0, 1] == pytest.approx(-0.5, rel=1e-12)  # at rest throughout: no friction
    assert step_feedforward(ref)[0] == pytest.approx(ref.torque.mean(axis=0), rel=1e-12)


DOC = Path(__file__).resolve().parents[3] / "docs" / "simulation.md"
DOC_RTOL = 1e-2  # the doc prints 3 significant digits
NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def test_the_documented_replay_prints_what_the_doc_shows() -> None:
    blocks = re.findall(r"^```(\w*)\n(.*?)^```", DOC.read_text(), re.S | re.M)
    found = [
        (code, blocks[k + 1][1])
        for k, (lang, code) in enumerate(blocks[:-1])
        if lang == "python" and "plan_options(inp)" in code and blocks[k + 1][0] == "text"
    ]
    assert len(found) == 1, "docs/simulation.md has no drive replay example and its output"
    code, shown_output = found[0]
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, str(DOC), "exec"), {})
    got, want = out.getvalue().splitlines(), shown_output.splitlines()
    assert len(got) == len(want)
    for line, shown in zip(got, want, strict=True):
        assert NUMBER.sub("#", line) == NUMBER.sub("#", shown)
        values = [float(x) for x in NUMBER.findall(line)]
        assert values == pytest.approx([float(x) for x in NUMBER.findall(shown)], rel=DOC_RTOL)
