"""Robust integral of the sign of the error (RISE), the project's robust asymptotic baseline.

Fischer, Hughes, Walters, Schwartz, Dixon, "Nonlinear RISE-Based Control of an Autonomous
Underwater Vehicle", IEEE T-RO 30(4), 2014 (docs/model.md section 6; the paper's ref. [26] could not
be recovered):

  e1 = eta_d - eta,  e2 = e1_dot + a1 e1
  mu(t) = (ks + 1) e2(t) - (ks + 1) e2(0) + int_0^t [(ks + 1) a2 e2 + b sgn(e2)]
  tau* = mu (+ M* eta_ddot_d feedforward if ``feedforward``),  tau = J(psi)^-1 tau*

``s`` is e2, the filtered error that plays the sliding variable's role.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from armftc.controllers.compiled import CompiledController, state_view
from armftc.engine import kernels
from armftc.model.params import AUVParams

__all__ = ["RISEGains", "RISE"]


@dataclasses.dataclass(frozen=True)
class RISEGains:
    """RISE gains, tuned for the paper's vehicle (the original start gains a1 = a2 = 2, ks = 20,
    b = 30 are unstable here, see below).

    Linearised about the reference, each axis obeys M e''' + (D + ks + 1) e'' +
    (ks + 1)(a1 + a2) e' + (ks + 1) a1 a2 e = (sign term), whose Routh condition is
    ks + 1 > M a1 a2 / (a1 + a2) - D. With a1 = a2 = 2 it needs ks > 37, 74, 35, 77 in surge,
    sway, heave and yaw (M = 44, 85, 43, 92): ks = 20 diverges on every axis. Defaults:
    a1 = 4, a2 = 2 (more damping of e2, slower integral), ks = 200 (ks + 1 is 1.85 times the
    bound in yaw, 1.95 in sway), b = 30 (above the disturbance's
    amplitude of 20 N), chosen by a sweep on the 60 s helix (docs/results.md).
    """

    a1: float = 4.0     # 1/s, filtered-error gain
    a2: float = 2.0     # 1/s, integral gain
    ks: float = 200.0   # N s/m, proportional gain on e2
    b: float = 30.0     # N, sign-term gain (bounds the disturbance derivative)

    def __post_init__(self):
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"RISEGains.{f.name}: expected a finite number > 0, got {v!r}")


class RISE(CompiledController):
    name = "rise"

    def __init__(self, params: AUVParams | None = None, gains: RISEGains | None = None, *,
                 feedforward: bool = False):
        self.params = AUVParams() if params is None else params
        self.gains = RISEGains() if gains is None else gains
        if not isinstance(self.gains, RISEGains):
            raise ValueError(f"gains: expected RISEGains, got {type(self.gains).__name__}")
        self.feedforward = bool(feedforward)
        g = self.gains
        super().__init__(self.params, law_params=[g.a1, g.a2, g.ks, g.b,
                                                  float(self.feedforward), *self.params.m4],
                         state_size=kernels.RISE_STATE)

    law = staticmethod(kernels.rise_law)
    telemetry_layout = {"s": (12, 16), "integral": (0, 4)}

    integral = state_view(0, 4, "(4,) the integral part of mu")
    tau_world = state_view(16, 20, "(4,) tau* of the last call, world frame")
