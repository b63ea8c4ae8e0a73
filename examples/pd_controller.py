"""A controller of your own that runs compiled: a PD law with gravity-free feedforward.

    tau* = M* eta_ddot_d + Kp e + Kd e_dot,   tau = J(psi)^-1 tau*

written as a numba kernel, so that ``armftc.simulate`` and ``armftc.sim.batch.simulate_batch``
run it inside their compiled loop (about 4 us per 1 ms control step on the 6-DOF plant)
instead of calling back into Python every step (about 60 us). Use it like any controller:

    python scenarios/helix.py --controller examples/pd_controller.py:PD --no-render

or from Python:

    from examples.pd_controller import PD
    armftc.simulate(armftc.make_plant("mujoco"), PD(kp=40.0, kd=30.0), armftc.Helix(), 60.0)

The recipe (armftc.controllers.compiled):
1. Write the law as ``@numba.njit`` with the signature below; read constants from
   ``params``, keep everything that lasts between calls in ``state``, write ``tau``.
2. Subclass CompiledController: set ``law``, say which state slices to record in
   ``telemetry_layout`` ("s" feeds the reaching-time metric), and pass the constants and the
   state size to ``super().__init__``.
A law that is not compiled still works: subclass ``armftc.Controller`` and write
``__call__`` in Python; it runs through the Python loop (the per-vehicle fallback in a
batch), with the same answers, slower.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from armftc.controllers.compiled import CompiledController


@numba.njit(cache=True, nogil=True)
def pd_law(t, eta, eta_dot, nu, ref_eta, ref_eta_dot, ref_eta_ddot, tau_max, params, state,
           tau):
    """params = [kp, kd, m11, m22, m33, m44]; state = [s(4), t_prev, has_t]."""
    if state[5] != 0.0 and t < state[4]:
        return 1                                   # time went backwards
    state[4] = t
    state[5] = 1.0
    kp, kd = params[0], params[1]
    c, s = math.cos(eta[3]), math.sin(eta[3])
    # the desired acceleration in the body frame, times the 4-DOF mass
    ax = c * ref_eta_ddot[0] + s * ref_eta_ddot[1]
    ay = -s * ref_eta_ddot[0] + c * ref_eta_ddot[1]
    ff = (params[2] * ax, params[3] * ay, params[4] * ref_eta_ddot[2],
          params[5] * ref_eta_ddot[3])
    w = np.empty(4)
    for i in range(4):
        e = ref_eta[i] - eta[i]
        e_dot = ref_eta_dot[i] - eta_dot[i]
        state[i] = e_dot + (kp / kd) * e           # the filtered error, recorded as "s"
        w[i] = kp * e + kd * e_dot
    tau[0] = c * w[0] + s * w[1] + ff[0]
    tau[1] = -s * w[0] + c * w[1] + ff[1]
    tau[2] = w[2] + ff[2]
    tau[3] = w[3] + ff[3]
    return 0


class PD(CompiledController):
    """PD with mass feedforward; gains kp (N/m, N m/rad) and kd (N s/m)."""

    name = "pd"
    law = staticmethod(pd_law)
    telemetry_layout = {"s": (0, 4)}

    def __init__(self, params=None, *, kp: float = 40.0, kd: float = 30.0):
        if not (kp > 0 and kd > 0 and math.isfinite(kp) and math.isfinite(kd)):
            raise ValueError(f"PD: expected gains kp, kd > 0, got {kp!r}, {kd!r}")
        from armftc.model.params import AUVParams
        p = AUVParams() if params is None else params
        super().__init__(p, law_params=[kp, kd, *p.m4], state_size=6)
