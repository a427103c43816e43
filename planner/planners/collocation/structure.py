"""What one collocation NLP serves: its structure, its decision vector and its parameters.

An NLP is built once per ``_Structure`` (``nlp._build``) and serves every problem of it: the
structure holds only what changes the NLP's sizes or rows (the model and gravity, the working
mode, the segment and interval counts, the objective, which limits there are, whether the
motion leaves a moving start); every number of a problem is a parameter (``parameters``):

- the waypoints (S + 1, 2) [rad], row by row (with a start, row 0 is the start pose);
- the limits (2, 4), column by column: torque [N m], velocity [rad/s], acceleration [rad/s^2],
  jerk [rad/s^3], each actuator a row (1 where a limit is not asked for: its rows are not built);
- the duration [s] (0 for ``time``);
- the mechanism: ``planner.model.symbolic.mechanism_parameters`` (MECHANISM_PARAMETERS);
- the start's platform rates phi_dot (2,) [rad/s] and phi_ddot (2,) [rad/s^2] (0 at rest);
- the drive (``planner.model.drive``): inertia [kg m^2], viscous [N m s/rad] and Coulomb [N m]
  friction, each (2,) (0 without a drive);
- the duty cycle (``planner.duty``): the RMS torque limit (2,) [N m] (1 without one), the
  torque holding the end pose (2,) [N m] and the dwell [s];
- the torque-speed envelope's L lines (``planner.torque_speed``): a [N m] and b [N m s/rad],
  each (2, L), ``|tau| + b |theta_dot| <= a`` (none without an envelope).

The decision vector (``_Layout``), for K intervals over S segments: phi, phi_dot and the
platform acceleration u at the K + 1 knots, each (2, K + 1) [rad], [rad/s], [rad/s^2]; with
an RMS limit, E (2, K + 1) [N^2 m^2 s], the integral of tau^2 dt up to each knot; the
segment durations T (S,) [s]; and p, the peak torque ratio (``peak_torque``; held at 0
otherwise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from planner.model.mechanism import WorkingMode
from planner.model.symbolic import MECHANISM_PARAMETERS, mechanism_parameters
from planner.planners.path_problem import static_torque
from planner.problem import PlanProblem
from planner.trajectory import Limits

__all__ = [
    "DRIVE_PARAMETERS",
    "DUTY_PARAMETERS",
    "MIN_INTERVALS",
    "MIN_PER_SEGMENT",
    "MIN_SEGMENT_TIME",
    "START_PARAMETERS",
    "bounds_and_parameters",
    "parameter_count",
]

FloatArray = NDArray[np.float64]

MIN_INTERVALS = 40  # collocation intervals over the whole trajectory, at the least
MIN_PER_SEGMENT = 2  # collocation intervals per waypoint-to-waypoint segment, at the least
MIN_SEGMENT_TIME = 1e-3  # [s] lower bound of a segment's duration
START_PARAMETERS = 4  # the start's phi_dot (2,) [rad/s] and phi_ddot (2,) [rad/s^2]
DRIVE_PARAMETERS = 6  # the drive's inertia, viscous and Coulomb friction, each (2,)
DUTY_PARAMETERS = 5  # the RMS torque limit (2,), the end pose's holding torque (2,), the dwell


@dataclass(frozen=True)
class _Structure:
    """What the cached NLP depends on; everything else is a parameter (module docstring)."""

    model: str
    mode: WorkingMode
    gravity: bool
    segments: int
    per_segment: int
    objective: str
    acceleration: bool
    jerk: bool
    moving: bool = False  # from a measured start: phi_dot(0) (and with jerk phi_ddot(0)) fixed
    rms: bool = False  # with a limit on the RMS torque over the duty cycle
    envelope_lines: int = 0  # the torque-speed envelope's lines per actuator (0: none)

    @property
    def intervals(self) -> int:
        return self.segments * self.per_segment


def parameter_count(segments: int, envelope_lines: int = 0) -> int:
    """The size of the parameter vector of an NLP of ``segments`` segments (and
    ``envelope_lines`` lines of a torque-speed envelope)."""
    return (
        2 * (segments + 1)
        + 8
        + 1
        + MECHANISM_PARAMETERS
        + START_PARAMETERS
        + DRIVE_PARAMETERS
        + DUTY_PARAMETERS
        + 4 * envelope_lines
    )


@dataclass(frozen=True)
class _Parameters:
    """The parameter vector's blocks, symbolic (``split``)."""

    waypoints: ca.MX  # (2, S + 1) [rad]
    limits: ca.MX  # (2, 4): columns torque, velocity, acceleration, jerk
    duration: ca.MX  # [s]
    mech: ca.MX  # (MECHANISM_PARAMETERS,)
    start_rate: ca.MX  # (2,) [rad/s] phi_dot at t = 0
    start_acceleration: ca.MX  # (2,) [rad/s^2] phi_ddot at t = 0
    drive: ca.MX  # (2, 3): columns inertia [kg m^2], viscous [N m s/rad], Coulomb [N m]
    rms_limit: ca.MX  # (2,) [N m]
    holding: ca.MX  # (2,) [N m] the torque holding the end pose
    dwell: ca.MX  # [s]
    envelope_a: ca.MX  # (2, L) [N m]
    envelope_b: ca.MX  # (2, L) [N m s/rad]

    @staticmethod
    def split(params: ca.MX, segments: int, lines: int = 0) -> _Parameters:
        sizes = [2 * (segments + 1), 8, 1, MECHANISM_PARAMETERS, 2, 2, DRIVE_PARAMETERS, 2, 2, 1]
        sizes += [2 * lines, 2 * lines]
        offsets = np.concatenate([[0], np.cumsum(sizes)]).tolist()
        block = [params[offsets[i] : offsets[i + 1]] for i in range(len(sizes))]
        return _Parameters(
            ca.reshape(block[0], 2, segments + 1),
            ca.reshape(block[1], 2, 4),
            block[2],
            block[3],
            block[4],
            block[5],
            ca.reshape(block[6], 2, 3),
            block[7],
            block[8],
            block[9],
            ca.reshape(block[10], 2, lines),
            ca.reshape(block[11], 2, lines),
        )


@dataclass(frozen=True)
class _Layout:
    """Offsets of the variable blocks in the NLP's decision vector."""

    k: int  # intervals
    s: int  # segments
    rms: bool = False  # with the block E of the RMS limit (``_Structure.rms``)

    @staticmethod
    def of(structure: _Structure) -> _Layout:
        """The layout of ``structure``'s decision vector."""
        return _Layout(structure.intervals, structure.segments, structure.rms)

    @property
    def size(self) -> int:
        return 2 * (self.k + 1) * (4 if self.rms else 3) + self.s + 1

    @property
    def energy_offset(self) -> int:
        """Where the block E begins (with ``rms``)."""
        return 2 * (self.k + 1) * 3

    def split(self, x: ca.MX) -> dict[str, ca.MX]:
        """The symbolic blocks: phi, dphi, u (2, K + 1), T (S,), p (scalar)."""
        blocks, start = {}, 0
        for name, size in self._sizes():
            block = x[start : start + size]
            blocks[name] = block if name in ("T", "p") else ca.reshape(block, 2, size // 2)
            start += size
        return blocks

    def unpack(self, x: FloatArray) -> dict[str, FloatArray]:
        """The numeric blocks: phi, dphi, u (K + 1, 2), T (S,), p (1,)."""
        blocks, start = {}, 0
        for name, size in self._sizes():
            block = np.asarray(x[start : start + size], dtype=float)
            blocks[name] = block if name in ("T", "p") else block.reshape(size // 2, 2)
            start += size
        return blocks

    def pack(self, blocks: dict[str, FloatArray]) -> FloatArray:
        """The decision vector (size,) of the numeric blocks ``unpack`` returns."""
        return np.concatenate([np.ravel(blocks[name]) for name, _ in self._sizes()])

    def _sizes(self) -> list[tuple[str, int]]:
        k, s = self.k, self.s
        return [
            ("phi", 2 * (k + 1)),
            ("dphi", 2 * (k + 1)),
            ("u", 2 * (k + 1)),
            *([("E", 2 * (k + 1))] if self.rms else []),
            ("T", s),
            ("p", 1),
        ]


def _structure(problem: PlanProblem, objective: str, per_segment: int | None) -> _Structure:
    """The structure of ``problem``'s NLP for ``objective``, with ``per_segment`` intervals per
    segment (or enough for MIN_INTERVALS in all, at least MIN_PER_SEGMENT each)."""
    segments = len(problem.geometry.waypoints) - 1
    envelope = problem.limits.torque_speed
    n = per_segment or max(MIN_PER_SEGMENT, math.ceil(MIN_INTERVALS / segments))
    return _Structure(
        model=problem.model,
        mode=problem.mode,
        gravity=problem.gravity,
        segments=segments,
        per_segment=n,
        objective=objective,
        acceleration=problem.limits.acceleration is not None,
        jerk=problem.limits.jerk is not None,
        moving=problem.platform is not None,
        rms=problem.limits.rms_torque is not None,
        envelope_lines=0 if envelope is None else len(envelope.lines()[0]),
    )


def bounds_and_parameters(
    problem: PlanProblem, structure: _Structure, limits: Limits, duration: float | None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The NLP's variable bounds lbx, ubx (size,) and its parameter vector (module docstring)
    for ``problem`` under ``limits`` in ``duration`` [s] (None for ``time``)."""
    layout = _Layout.of(structure)
    lbx, ubx = np.full(layout.size, -np.inf), np.full(layout.size, np.inf)
    if structure.rms:  # the integral of tau^2 starts at 0
        start_energy = slice(layout.energy_offset, layout.energy_offset + 2)
        lbx[start_energy], ubx[start_energy] = 0.0, 0.0
    lbx[layout.size - 1 - layout.s : layout.size - 1] = MIN_SEGMENT_TIME
    lbx[-1], ubx[-1] = (0.0, np.inf) if structure.objective == "peak_torque" else (0.0, 0.0)
    unit = (1.0, 1.0)  # a limit not asked for: its rows are not built
    table = np.column_stack(
        [limits.torque, limits.velocity, limits.acceleration or unit, limits.jerk or unit]
    )
    platform = problem.platform
    start = (
        np.zeros(START_PARAMETERS) if platform is None else [*platform.phi_dot, *platform.phi_ddot]
    )
    params = np.concatenate(
        [
            problem.geometry.waypoints.ravel(),
            table.ravel(order="F"),
            [duration or 0.0],
            mechanism_parameters(problem.mech),
            start,
            np.ravel(problem.drive.as_arrays()),
            limits.rms_torque or unit,
            static_torque(problem, problem.geometry.waypoints[-1:])[0],
            [problem.duty.dwell],
            *_envelope_parameters(structure, limits),
        ]
    )
    return lbx, ubx, params


def _envelope_parameters(structure: _Structure, limits: Limits) -> list[FloatArray]:
    """The envelope's lines a, b, each (2, L) flattened column by column (``_Parameters``);
    none without an envelope. ``limits``' envelope, scaled as its torque limit is."""
    if not structure.envelope_lines:
        return []
    assert limits.torque_speed is not None
    a, b = limits.torque_speed.lines()  # (L, 2): the transposes, column-major = row-major here
    return [a.ravel(), b.ravel()]
