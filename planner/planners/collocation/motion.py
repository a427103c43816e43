"""The motion a collocation solution describes: the platform jerk constant on each interval.

On interval k, of length h_k and local time tau in [0, h_k], the platform acceleration is the
line through the knot values u_k and u_{k+1}: ``phi_ddot = a0 + a1 tau`` with ``a0 = u_k``
[rad/s^2] and the jerk ``a1 = (u_{k+1} - u_k) / h_k`` [rad/s^3]. phi is then a C2 piecewise
cubic, evaluated here exactly (``CollocationMotion``); the NLP (``nlp``) states the same
polynomial symbolically, through ``_polynomial``, so the motion returned is exactly the one
optimised.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypeVar

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from planner.model.mechanism import Mechanism, WorkingMode
from planner.model.symbolic import actuator_state_function

__all__ = ["CollocationMotion"]

FloatArray = NDArray[np.float64]
T = TypeVar("T", ca.MX, ca.SX, NDArray[np.float64])


@dataclass(frozen=True)
class CollocationMotion:
    """Piecewise-cubic platform motion: on interval k, ``phi_ddot = a0 + a1 tau``.

    times: (K + 1,) [s]; phi (K + 1, 2) [rad], dphi (K + 1, 2) [rad/s] at the knots;
    a0 (K, 2) [rad/s^2] the acceleration at the interval's start, a1 (K, 2) [rad/s^3] its jerk.
    """

    times: FloatArray
    phi: FloatArray
    dphi: FloatArray
    a0: FloatArray
    a1: FloatArray
    model: str
    mech: Mechanism
    mode: WorkingMode
    gravity: bool

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def knots(self) -> FloatArray:
        return self.times

    def _interval(self, t: FloatArray, left: bool) -> tuple[NDArray[np.intp], FloatArray]:
        """The interval index (N,) of each time t (N,) [s] and the local time (N, 1) [s] in it;
        at a knot, the interval that ends there with ``left``, else the one that starts there."""
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        side = np.searchsorted(self.times, t, side="left" if left else "right")
        k = np.clip(side - 1, 0, len(self.a0) - 1)
        return k, (t - self.times[k])[:, None]

    def platform_state(
        self, t: FloatArray, left: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """phi [rad], phi_dot [rad/s], phi_ddot [rad/s^2], each (N, 2), at the times t (N,)."""
        k, tau = self._interval(t, left)
        a0, a1 = self.a0[k], self.a1[k]
        phi = self.phi[k] + self.dphi[k] * tau + a0 * tau**2 / 2 + a1 * tau**3 / 6
        return phi, self.dphi[k] + a0 * tau + a1 * tau**2 / 2, a0 + a1 * tau

    def actuator_jerk(self, t: FloatArray, left: bool = False) -> FloatArray:
        """theta_dddot [rad/s^3] (N, 2), exactly, through the CasADi model."""
        k, _ = self._interval(t, left)
        phi, dphi, ddphi = self.platform_state(t, left)
        dddphi = self.a1[k]
        f = actuator_state_function(self.model, self.mech, self.mode, self.gravity)
        out = f.map(len(phi))(phi.T, dphi.T, ddphi.T, dddphi.T)
        return np.asarray(out[3]).T


def _polynomial(u0: T, u1: T, h: T) -> tuple[T, T]:
    """Acceleration and jerk of the line through u0, u1 at tau = 0, h (numpy or CasADi)."""
    return u0, (u1 - u0) / h
