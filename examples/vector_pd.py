"""A controller of your own for N vehicles at once, in NumPy: the PD law with mass
feedforward of ``examples/pd_controller.py``, over arrays of shape (N, 4).

    tau* = M* eta_ddot_d + Kp e + Kd e_dot,   tau = J(psi)^-1 tau*

A :class:`armftc.controllers.vector.VectorController` is called once per control period for every
vehicle of a batch, so the Python call is paid once for N vehicles: ``simulate_batch`` runs
it in the lockstep engine at nearly the compiled laws' speed (docs/engine.md). It runs alone
too (``armftc.simulate``, ``helix.py --controller examples/vector_pd.py:VectorPD``), through
the Python loop with (1, 4) arrays. Under the same commands every vehicle flies what
``simulate`` flies, bit for bit: this controller gives the compiled PD's answers exactly
(tests/test_vector.py).

    from armftc.sim.batch import BatchRun, simulate_batch
    pd = VectorPD()
    batch = simulate_batch("mujoco", [BatchRun(pd, params=p) for p in drawn], 60.0)
"""

from __future__ import annotations

import math

import numpy as np

from armftc.model.params import AUVParams
from armftc.controllers.vector import VectorController


class VectorPD(VectorController):
    """PD with mass feedforward over N vehicles; gains kp (N/m, N m/rad) and kd (N s/m).
    Telemetry "s" (N, 4): the filtered error e_dot + (kp / kd) e."""

    name = "vector-pd"
    telemetry_widths = {"s": 4}

    def __init__(self, params: AUVParams | None = None, *, kp: float = 40.0, kd: float = 30.0):
        if not (kp > 0 and kd > 0 and math.isfinite(kp) and math.isfinite(kd)):
            raise ValueError(f"VectorPD: expected gains kp, kd > 0, got {kp!r}, {kd!r}")
        p = AUVParams() if params is None else params
        self.kp, self.kd, self.m4 = float(kp), float(kd), np.array(p.m4, dtype=float)
        self.s = None

    def reset(self, mask) -> None:
        self.s = None

    def __call__(self, t, states, references):
        kp, kd, m4 = self.kp, self.kd, self.m4
        c, s = np.cos(states.eta[:, 3]), np.sin(states.eta[:, 3])
        dd = references.eta_ddot
        ax = c * dd[:, 0] + s * dd[:, 1]            # the desired acceleration, body frame
        ay = -s * dd[:, 0] + c * dd[:, 1]
        e = references.eta - states.eta
        e_dot = references.eta_dot - states.eta_dot
        self.s = e_dot + (kp / kd) * e
        w = kp * e + kd * e_dot
        tau = np.empty_like(w)
        tau[:, 0] = c * w[:, 0] + s * w[:, 1] + m4[0] * ax
        tau[:, 1] = -s * w[:, 0] + c * w[:, 1] + m4[1] * ay
        tau[:, 2] = w[:, 2] + m4[2] * dd[:, 2]
        tau[:, 3] = w[:, 3] + m4[3] * dd[:, 3]
        return tau

    def telemetry(self) -> dict:
        return {"s": self.s}
