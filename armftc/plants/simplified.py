"""The paper's 4-DOF model as a plant: fixed-step RK4 on [eta, q] (docs/model.md section 3)."""

from __future__ import annotations

import numpy as np

from armftc.model.disturbances import compiled_disturbance
from armftc.engine import effects, kernels
from armftc.plants.base import Plant

__all__ = ["SimplifiedPlant"]


class SimplifiedPlant(Plant):
    """M q_dot + C(q) q + D q + d(q) + tau_u = sat(tau), eta_dot = J(psi) q.

    Classic fourth-order Runge-Kutta with step ``dt`` (default 1 ms). The saturated command is
    held over the step (zero-order hold); the disturbance is evaluated at every RK4 stage on
    the stage's time and state, so it is integrated as the continuous-time model prescribes.
    ``tau_disturbance`` reports its value at the start of the step.

    ``thrusters`` (:class:`~armftc.vehicles.actuators.Thrusters`, from the vehicle's 6-DOF MJCF):
    the command is allocated to them and their lagging thrust (MuJoCo's ``filterexact``,
    mirrored) is the applied force; ``current`` (:class:`~armftc.model.environment.Current`): the
    model in the velocity relative to the water (docs/model.md section 12).

    The step is the compiled :func:`armftc.engine.kernels.simplified_step`; with a
    disturbance that is not one of armftc's (any callable), the same stages run from Python
    so that the disturbance can be called at each of them.
    """

    name = "simplified"

    def __init__(self, params=None, *, dt: float = 1e-3, disturbance=None, thrusters=None,
                 current=None):
        super().__init__(params, dt=dt, disturbance=disturbance)
        self._init_effects(thrusters, current)
        p = self.params
        self._mp = np.concatenate([p.m4, p.d4_linear, p.d4_quadratic]).astype(float)
        self._state = np.zeros(8)                 # [eta, q]
        self._ws = np.zeros(64)
        self._buf = np.zeros(8)

    def kernel_args(self) -> tuple:
        """The compiled loop's plant arguments (:mod:`armftc.engine.loop`): this plant's own
        arrays, advanced in place, and its per-axis limits."""
        from armftc.engine import layout as Y
        from armftc.engine import loop as L
        return Y.PlantArgs(Y.PLANT_SIMPLIFIED, Y.Simplified(self._state, self._mp, self._ws),
                           L.NO_MUJOCO, self._fx, self._tau_max)

    def _reset(self, eta, nu):
        self._reset_effects()
        self._state[0:4] = eta
        self._state[4:8] = 0.0 if nu is None else nu

    def _integrate(self, tau):
        tau = np.ascontiguousarray(tau, dtype=float)
        kind = compiled_disturbance(self.disturbance)
        if kind is not None:
            tau_u = np.zeros(4)
            effects.simplified_step_full(
                self.t, self.dt, self._state[0:4], self._state[4:8],
                np.ascontiguousarray(self.tau_commanded, dtype=float), self._tau_max,
                self._mp, kind[0], kind[1], tau_u, self._ws, self._fx)
            self.tau_applied = self._fx.tau_a.copy()
        else:
            if self.thrusters is not None or self.current is not None:
                raise ValueError("a Python disturbance runs on the ideal actuator without a "
                                 "current (thrusters and currents need armftc's disturbances)")
            tau_u = self._rk4_python(tau)
        self.tau_disturbance = tau_u

    def _rk4_python(self, tau):
        """The stages of simplified_step with a Python disturbance called at each."""
        h, t, mp = self.dt, self.t, self._mp
        e, q = self._state[0:4].copy(), self._state[4:8].copy()

        def deriv(ts, es, qs):
            tau_u = np.ascontiguousarray(self.disturbance_force(ts, es, qs), dtype=float)
            ke, kq = np.empty(4), np.empty(4)
            kernels.simplified_readout(es, qs, ke, np.empty(4))
            kernels.model4_acceleration(mp[0:4], mp[4:8], mp[8:12], qs, tau, tau_u, kq)
            return ke, kq, tau_u

        k1e, k1q, tau_u = deriv(t, e, q)
        k2e, k2q, _ = deriv(t + h / 2, e + h / 2 * k1e, q + h / 2 * k1q)
        k3e, k3q, _ = deriv(t + h / 2, e + h / 2 * k2e, q + h / 2 * k2q)
        k4e, k4q, _ = deriv(t + h, e + h * k3e, q + h * k3q)
        self._state[0:4] = e + h / 6 * (k1e + 2 * k2e + 2 * k3e + k4e)
        self._state[4:8] = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        return tau_u

    @property
    def eta(self):
        return self._state[0:4].copy()

    @property
    def eta_dot(self):
        out = np.empty(4)
        kernels.simplified_readout(self._state[0:4], self._state[4:8], out, self._buf[4:8])
        return out

    @property
    def nu(self):
        return self._state[4:8].copy()

    @property
    def nu4(self):
        return self._state[4:8].copy()
