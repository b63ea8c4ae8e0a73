"""The paper's 4-DOF model as a plant: fixed-step RK4 on [eta, q] (docs/model.md section 3)."""

from __future__ import annotations

import math

import numpy as np

from previous import model4
from previous.plants_base import Plant

__all__ = ["SimplifiedPlant"]


def _eta_dot(psi: float, q: np.ndarray) -> np.ndarray:
    """J(psi) q with scalar trigonometry (the RK4 stages call it four times a step)."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([c * q[0] - s * q[1], s * q[0] + c * q[1], q[2], q[3]])


class SimplifiedPlant(Plant):
    """M q_dot + C(q) q + D q + d(q) + tau_u = sat(tau), eta_dot = J(psi) q.

    Classic fourth-order Runge-Kutta with step ``dt`` (default 1 ms). The saturated command is
    held over the step (zero-order hold); the disturbance is evaluated at every RK4 stage on
    the stage's time and state, so it is integrated as the continuous-time model prescribes.
    ``tau_disturbance`` reports its value at the start of the step.
    """

    name = "simplified"

    def __init__(self, params=None, *, dt: float = 1e-3, disturbance=None):
        super().__init__(params, dt=dt, disturbance=disturbance)
        self._eta = np.zeros(4)
        self._q = np.zeros(4)

    def _reset(self, eta, nu):
        self._eta = eta.copy()
        self._q = np.zeros(4) if nu is None else nu.copy()

    def _deriv(self, t, eta, q, tau):
        tau_u = self.disturbance_force(t, eta, q)
        return _eta_dot(eta[3], q), model4.acceleration(self.params, q, tau, tau_u), tau_u

    def _integrate(self, tau):
        h, t, e, q = self.dt, self.t, self._eta, self._q
        k1e, k1q, tau_u = self._deriv(t, e, q, tau)
        k2e, k2q, _ = self._deriv(t + h / 2, e + h / 2 * k1e, q + h / 2 * k1q, tau)
        k3e, k3q, _ = self._deriv(t + h / 2, e + h / 2 * k2e, q + h / 2 * k2q, tau)
        k4e, k4q, _ = self._deriv(t + h, e + h * k3e, q + h * k3q, tau)
        self._eta = e + h / 6 * (k1e + 2 * k2e + 2 * k3e + k4e)
        self._q = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        self.tau_disturbance = tau_u

    @property
    def eta(self):
        return self._eta.copy()

    @property
    def eta_dot(self):
        return _eta_dot(self._eta[3], self._q)

    @property
    def nu(self):
        return self._q.copy()

    @property
    def nu4(self):
        return self._q.copy()
