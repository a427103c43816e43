"""The RMS torque of a plan played over and over (a duty cycle), over its payload's range.

A duty cycle plays the plan (duration T) and then rests ``dwell`` at its end pose, again and
again. Per actuator:

    ``RMS_i = sqrt((integral of tau_i^2 dt + tau_static_i^2 dwell) / (T + dwell))``

with tau_static the torque that holds the end pose: the mechanism's static (gravity) torque,
the drive adding nothing at rest. The integral is Simpson's rule on the dense check's segments
(``Trajectory.check_times``), each with its own one-sided values (``TorqueParts``).

With a payload range (``planner.model.payload``) the RMS reported and limited is the largest
over the whole box. For a fixed motion every torque is ``m (r^2 P + h^2 Q + h R) + tau_drive``:
affine in m and in r^2, so tau^2 and its integral are convex in each, largest at an interval's
end; quadratic in h, so the integral of tau^2 (and the held torque's square) is a quartic in
h, known exactly from the torque at three heights and maximised exactly (its derivative's real
roots and the interval's ends). The largest RMS is the largest over the four (m, r) corners of
that quartic's maximum. ``limits.rms_torque`` bounds it (``planner.rms_limit``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.errors import InvalidInput
from planner.model.dynamics import actuator_forces, dynamics_model, generalized_forces
from planner.model.kinematics import differential_kinematics
from planner.model.mechanism import Mechanism
from planner.model.payload import RANGED, PayloadRange, heights
from planner.trajectory import VERIFY_PERIOD, Trajectory, TrajectorySample

__all__ = [
    "NO_DWELL",
    "Duty",
    "DutyRms",
    "TorqueParts",
    "duty_rms",
    "holding_torque",
    "rms_torque",
    "static_torque_at",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Duty:
    """How a plan is repeated: ``dwell`` [s] at rest at its end pose before the next time."""

    dwell: float = 0.0  # [s]

    def __post_init__(self) -> None:
        if isinstance(self.dwell, bool) or not (
            isinstance(self.dwell, int | float) and math.isfinite(self.dwell) and self.dwell >= 0
        ):
            raise InvalidInput(
                f"duty.dwell must be a finite number >= 0 [s], got {self.dwell!r}",
                field="duty.dwell",
            )


NO_DWELL = Duty()  # the plan repeated at once


def static_torque_at(trajectory: Trajectory, phi: FloatArray) -> FloatArray:
    """The mechanism's torque [N m] (N, 2) holding poses phi (N, 2) [rad] at rest."""
    return _static_torque(trajectory, trajectory.mech, phi)


def _static_torque(trajectory: Trajectory, mech: Mechanism, phi: FloatArray) -> FloatArray:
    """The torque [N m] (N, 2) of mechanism ``mech`` holding poses phi (N, 2) [rad] at rest."""
    state = differential_kinematics(phi, mech, trajectory.mode, field="trajectory")
    zero = np.zeros_like(phi)
    model = dynamics_model(trajectory.model, mech)
    return actuator_forces(state, generalized_forces(model, phi, zero, zero, trajectory.gravity))


def holding_torque(trajectory: Trajectory) -> FloatArray:
    """The torque (2,) [N m] that holds ``trajectory``'s end pose at rest (its mechanism's)."""
    return static_torque_at(trajectory, _end_pose(trajectory))[0]


def _end_pose(trajectory: Trajectory) -> FloatArray:
    """The end pose (1, 2) [rad]."""
    return trajectory.motion.platform_state(np.array([trajectory.duration]), left=True)[0]


@dataclass(frozen=True)
class DutyRms:
    """The RMS torque (2,) [N m] over the duty cycle, the largest over the payload box, and per
    actuator the parameter values where it is reached (with a payload range, else None)."""

    rms: FloatArray
    worst_payload: tuple[dict[str, float], dict[str, float]] | None


@dataclass(frozen=True)
class TorqueParts:
    """A plan's torque on its Simpson nodes (M), split by how a uniform slow-down by k
    (t -> k t) scales it: ``tau = static + inertial / k^2 + viscous / k``, at every parameter
    point of the payload box the RMS is maximised over (module docstring).

    ``static`` (gravity and Coulomb friction, whose sign a slow-down keeps) and ``inertial``
    (the mechanism's and the drive's inertia): (C, H, M, 2) [N m], for C (mass, radius)
    corners ``corners`` (C, 2) [kg, m] and H cog heights ``heights`` (H,) [m] (1, or 3:
    the interval's ends and middle); ``viscous`` (M, 2) [N m] the drive's, the same for every
    point; ``held`` (C, H, 2) [N m] the torque holding the end pose; ``weights`` (M,) [s]:
    ``sum(weights f)`` is Simpson's rule of f over the plan of ``duration`` [s].
    """

    static: FloatArray
    inertial: FloatArray
    viscous: FloatArray
    held: FloatArray
    weights: FloatArray
    corners: FloatArray
    heights: FloatArray
    duration: float

    @staticmethod
    def of(trajectory: Trajectory, period: float = VERIFY_PERIOD) -> TorqueParts:
        """The parts of ``trajectory`` on the Simpson nodes of its dense check's segments
        (ends and midpoints, a segment's end taken from the left: its own value)."""
        sample, weights = _simpson_nodes(trajectory, period)
        payload = trajectory.payload or PayloadRange()
        mech = trajectory.mech
        masses = sorted(set(payload.interval("mass", mech)))
        radii = sorted(set(payload.interval("radius", mech)))
        cog = np.asarray(heights(*payload.interval("cog_height", mech)))
        state = differential_kinematics(sample.phi, mech, trajectory.mode, field="trajectory")
        inertia, viscous, coulomb = trajectory.drive.as_arrays()
        friction = coulomb * np.sign(sample.theta_dot)
        end = _end_pose(trajectory)
        static, inertial, held, corners = [], [], [], []
        for m in masses:
            for r in radii:
                corners.append((m, r))
                s_row, i_row, h_row = [], [], []
                for height in cog:
                    point = replace(mech, mass=m, radius=r, cog_height=float(height))
                    model = dynamics_model(trajectory.model, point)
                    zero = np.zeros_like(sample.phi)
                    gravity = actuator_forces(
                        state,
                        generalized_forces(model, sample.phi, zero, zero, trajectory.gravity),
                    )
                    total = actuator_forces(
                        state,
                        generalized_forces(
                            model, sample.phi, sample.phi_dot, sample.phi_ddot, trajectory.gravity
                        ),
                    )
                    s_row.append(gravity + friction)
                    i_row.append(total - gravity + inertia * sample.theta_ddot)
                    h_row.append(_static_torque(trajectory, point, end)[0])
                static.append(s_row)
                inertial.append(i_row)
                held.append(h_row)
        return TorqueParts(
            static=np.asarray(static),
            inertial=np.asarray(inertial),
            viscous=viscous * sample.theta_dot,
            held=np.asarray(held),
            weights=weights,
            corners=np.asarray(corners, dtype=float),
            heights=cog,
            duration=trajectory.duration,
        )

    def rms(self, k: FloatArray, dwell: float) -> tuple[FloatArray, FloatArray]:
        """The largest RMS (K, 2) [N m] over the box of the plan slowed by each k (K,) and
        repeated with ``dwell`` [s], and where each is reached, (K, 2, 3): mass [kg],
        radius [m], cog height [m]."""
        k = np.asarray(k, dtype=float)
        u, w = 1.0 / k**2, 1.0 / k
        lagrange = _LAGRANGE[len(self.heights)]  # (H, H): L_j(t) = sum_q lagrange[j, q] t^q
        n_h = len(self.heights)
        # the integral of tau^2 dt of the slowed plan is c^T G c, G the Gram matrix of the
        # basis (static_j, inertial_j, viscous) and c = (L_j(t), u L_j(t), w), times k
        basis = np.concatenate(
            [self.static, self.inertial, np.broadcast_to(self.viscous, self.static[:, :1].shape)],
            axis=1,
        )  # (C, 2H + 1, M, 2)
        gram = np.einsum("cjmi,m,clmi->cijl", basis, self.weights, basis)  # (C, 2, 2H+1, 2H+1)
        a = np.zeros((len(k), 2 * n_h + 1, n_h))  # c = a @ (1, t, .., t^(H-1))
        a[:, :n_h] = lagrange
        a[:, n_h : 2 * n_h] = u[:, None, None] * lagrange
        a[:, 2 * n_h, 0] = w
        quad = np.einsum("kjp,cijl,klq->kcipq", a, gram, a) * k[:, None, None, None, None]
        held = np.einsum("jq,cji->ciq", lagrange, self.held)  # (C, 2, H) coefficients in t
        quad = quad + dwell * np.einsum("cip,ciq->cipq", held, held)[None]
        poly = np.zeros((*quad.shape[:3], 2 * n_h - 1))  # coefficients of t^0 .. t^(2H-2)
        for p in range(n_h):
            for q in range(n_h):
                poly[..., p + q] += quad[..., p, q]
        best, at = _largest_on_unit_interval(poly)  # (K, C, 2) each
        corner = np.argmax(best, axis=1)  # (K, 2)
        pick = np.take_along_axis
        squares = pick(best, corner[:, None, :], axis=1)[:, 0]  # (K, 2)
        t = pick(at, corner[:, None, :], axis=1)[:, 0]
        rms: FloatArray = np.sqrt(squares / (k * self.duration + dwell)[:, None])
        low, high = self.heights[0], self.heights[-1]
        height = low + 0.5 * (high - low) * (t + 1.0)
        where = np.stack([self.corners[corner, 0], self.corners[corner, 1], height], axis=-1)
        return rms, where

    def static_floor(self, dwell: float) -> FloatArray:
        """A lower bound (2,) [N m] of the largest RMS over the box of any slow-down: the static
        part's alone, whose RMS over k is a weighted mean of the path's (k -> inf) and the
        end pose's over the dwell, so at least the smaller of the two ends at each box point
        (taken at the three heights)."""
        squares = np.einsum("m,chmi->chi", self.weights, self.static**2)
        at_one = np.sqrt((squares + self.held**2 * dwell) / (self.duration + dwell))
        at_inf = np.sqrt(squares / self.duration)
        floor: FloatArray = np.minimum(at_one, at_inf).max(axis=(0, 1))
        return floor


# Lagrange bases on the heights t = (0) or (-1, 0, 1), as coefficients of 1, t, t^2
_LAGRANGE = {
    1: np.array([[1.0]]),
    3: np.array([[0.0, -0.5, 0.5], [1.0, 0.0, -1.0], [0.0, 0.5, 0.5]]),
}


def _largest_on_unit_interval(poly: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The largest value of each polynomial (..., D + 1) (coefficients of t^0 .. t^D) on
    t in [-1, 1], and where: at an end or at a real root of its derivative inside."""
    shape, degree = poly.shape[:-1], poly.shape[-1] - 1
    flat = poly.reshape(-1, degree + 1)
    candidates = np.full((len(flat), max(degree + 1, 2)), -1.0)  # ends, then the derivative's roots
    candidates[:, 1] = 1.0
    if degree >= 2:
        derivative = flat[:, 1:] * np.arange(1, degree + 1)  # (F, D): t^0 .. t^(D-1)
        lead = derivative[:, -1]
        regular = np.abs(lead) > ROOT_LEAD * np.abs(derivative).max(axis=1)
        roots = np.zeros((len(flat), degree - 1), dtype=complex)
        if np.any(regular):  # the eigenvalues of the monic derivative's companion matrix
            monic = derivative[regular, :-1] / lead[regular, None]
            companion = np.zeros((len(monic), degree - 1, degree - 1))
            companion[:, 1:, :-1] = np.eye(degree - 2)
            companion[:, :, -1] = -monic
            roots[regular] = np.linalg.eigvals(companion)
        for n in np.flatnonzero(~regular):  # a derivative of lower degree: rare
            trimmed = derivative[n]
            while len(trimmed) > 1 and abs(trimmed[-1]) <= ROOT_LEAD * np.abs(trimmed).max():
                trimmed = trimmed[:-1]
            found: Any = np.polynomial.polynomial.polyroots(trimmed) if len(trimmed) > 1 else []
            roots[n] = -1.0
            roots[n, : len(found)] = found
        real = np.abs(roots.imag) <= 1e-9 * (1.0 + np.abs(roots.real))
        inside = real & (roots.real > -1.0) & (roots.real < 1.0)
        candidates[:, 2:] = np.where(inside, roots.real, -1.0)
    values = np.einsum("fcd,fd->fc", candidates[:, :, None] ** np.arange(degree + 1), flat)
    j = np.argmax(values, axis=1)
    rows = np.arange(len(flat))
    return values[rows, j].reshape(shape), candidates[rows, j].reshape(shape)


ROOT_LEAD = 1e-12  # [-] a derivative whose leading coefficient is this small has a lower degree


def _simpson_nodes(
    trajectory: Trajectory, period: float = VERIFY_PERIOD
) -> tuple[TrajectorySample, FloatArray]:
    """The states at the Simpson nodes of the dense check's segments (M): every segment's start,
    its midpoint, its end from the left (its own value), in that order; and their weights
    (M,) [s], ``sum(weights f)`` Simpson's rule of f over the plan."""
    t, knot = trajectory.check_times(period)
    h = np.diff(t)
    m = len(t)
    # One evaluation: every segment end and midpoint from the right, and from the left only the
    # ends that are knots; elsewhere a motion's two sides are the same polynomial, its own value.
    left_ends = np.flatnonzero(knot[1:]) + 1
    right, left = trajectory.both_sides(np.concatenate([t, 0.5 * (t[:-1] + t[1:])]), left_ends)
    order = np.concatenate([np.arange(m - 1), np.arange(m, 2 * m - 1), np.arange(1, m)])
    fields = {}
    for name in right.__dataclass_fields__:
        values = getattr(right, name)[order]
        values[2 * (m - 1) + left_ends - 1] = getattr(left, name)  # those ends from the left
        fields[name] = values
    return type(right)(**fields), np.concatenate([h / 6.0, 4.0 * h / 6.0, h / 6.0])


def duty_rms(trajectory: Trajectory, dwell: float = 0.0) -> DutyRms:
    """The RMS torque over the duty cycle (module docstring), the largest over the payload
    box, and where it is reached."""
    if trajectory.payload is None or trajectory.payload.is_empty:
        return DutyRms(_mechanism_rms(trajectory, dwell), None)
    rms, where = TorqueParts.of(trajectory).rms(np.ones(1), dwell)
    pair = [{name: float(where[0, i, j]) for j, name in enumerate(RANGED)} for i in range(2)]
    return DutyRms(rms[0], (pair[0], pair[1]))


def _mechanism_rms(
    trajectory: Trajectory, dwell: float, period: float = VERIFY_PERIOD
) -> FloatArray:
    """The RMS (2,) [N m] of one mechanism (no payload range): what ``TorqueParts`` gives at
    k = 1, from the trajectory's own torques on the same Simpson nodes (each segment's end
    from the left), without their split. Those are the nodes and values of the trajectory's
    dense check, whose integral per actuator (``Verification.torque_squared``, where the
    check is this motion's own) is taken instead of evaluating them again: the same to
    rounding (measured: within 9e-16 relative for every method, with and without a drive's
    friction, from rest and from a moving start; tests/planner/test_duty.py), 1.2 ms less of
    a 7 ms re-plan."""
    check = trajectory.verification
    if check is not None and check.torque_squared is not None and check.sample_period == period:
        squares = np.asarray(check.torque_squared)  # the dense check's, on the same nodes
    else:
        sample, weights = _simpson_nodes(trajectory, period)
        squares = weights @ sample.torque**2
    held = holding_torque(trajectory)
    rms: FloatArray = np.sqrt((squares + dwell * held**2) / (trajectory.duration + dwell))
    return rms


def rms_torque(trajectory: Trajectory, dwell: float = 0.0) -> FloatArray:
    """RMS torque (2,) [N m] per actuator of ``trajectory`` repeated with ``dwell`` [s] at rest
    at its end pose, the largest over its payload box (module docstring)."""
    return duty_rms(trajectory, dwell).rms
