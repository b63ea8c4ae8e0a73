"""Adaptive regression-matrix-based fixed-time control (Wu 2022 eqs. 9-19; docs/model.md section 5).

With e = eta_d - eta and sig(e)^a = |e|^a sign(e):

  s            = e_dot + K1 e + K2 int e + Fn sig(e)^alpha                        (9)
  eta_dot_r    = eta_dot + s
  eta_ddot_r   = eta_ddot_d + K1 e_dot + K2 e + alpha Fn |e|^(alpha-1) e_dot     (d/dt of it)
  tau*         = Z phi_hat + G1(s) s + G2(s) s ||s||^(beta-1) / (||s||^(1+beta) + mu)   (17)
  G1           = (60 + 0.3 ||s||^-0.05) I,   G2 = (5 + 0.1 ||s||^1.9) I           (sec. 4)
  phi_hat_dot  = Psi [Z^T s - phi_hat (sigma^T |s|) ||s||^beta]  (+ projection)  (11-14)
  tau          = J(psi)^-1 tau*   (body frame; the plant saturates it)

Assumptions where the paper is silent or garbled (all are constructor parameters):
  * |e|^(alpha-1) is singular at e = 0: regularised as max(|e|, e_min)^(alpha-1).
  * ||s|| = 0 makes ||s||^-0.05 and ||s||^(beta-1) infinite: evaluated at max(||s||, s_min);
    every such term multiplies s, so the command is continuous and zero at s = 0.
  * sigma^T s in the e-modification is read as sigma^T |s| (a positive leakage rate).
  * mu = 0.01, delta = 1 (not given in the paper).
  * Integral states (int e, phi_hat) are advanced by explicit Euler with the actual control
    period, as a digital controller would.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from armftc.controllers.compiled import CompiledController, state_view
from armftc.engine import kernels
from armftc.model.params import AUVParams
from armftc.model.regressor import N_PARAMS, known_phi, regressor

__all__ = ["ARMFTCGains", "ARMFTC", "KnownParameterFTC"]


def _positive4(name, value) -> tuple[float, ...]:
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (4,))
    except (ValueError, TypeError):
        raise ValueError(f"ARMFTCGains.{name}: expected 4 values (or one), got {value!r}") from None
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"ARMFTCGains.{name}: expected 4 finite values > 0 (or one), got {value!r}")
    return tuple(float(v) for v in arr)


@dataclasses.dataclass(frozen=True)
class ARMFTCGains:
    """Gains of ARM-FTC; defaults are the paper's section 4 values (and docs/model.md section 5)."""

    alpha: float = 0.85          # exponent of the surface's sig(e)^alpha, 0 < alpha < 1
    beta: float = 0.85           # exponent of the fixed-time terms, 0 < beta < 1
    K1: tuple = (8.0,) * 4       # 1/s, proportional surface gain (diagonal)
    K2: tuple = (6.0,) * 4       # 1/s^2, integral surface gain (diagonal)
    Fn: tuple = (0.1,) * 4       # m^(1-alpha)/s, fractional-power surface gain (diagonal)
    g1: tuple[float, float] = (60.0, 0.3)   # G1 = (g1[0] + g1[1] ||s||^g1_exp) I
    g1_exp: float = -0.05
    g2: tuple[float, float] = (5.0, 0.1)    # G2 = (g2[0] + g2[1] ||s||^g2_exp) I
    g2_exp: float = 1.9
    mu: float = 0.01             # small positive constant of eq. (17)
    psi_gain: float = 0.005      # Psi = psi_gain I_32, adaptation rate
    sigma: tuple = (0.005,) * 4  # e-modification gains
    phi0: float = 0.01           # phi_hat(0) = phi0 (all entries)
    phi_max: float = 30.0        # projection upper bound phi_M
    phi_min: float = -10.0       # projection lower bound phi_m
    eps: float = 0.1             # projection smoothing epsilon
    delta: float = 1.0           # projection gain
    e_min: float = 1e-4          # regularisation of |e|^(alpha-1), m or rad
    s_min: float = 1e-9          # regularisation of ||s|| in negative powers
    freeze_when_saturated: bool = False
    # Not in the paper (off by default): hold phi_hat while any axis of the body command
    # exceeds params.tau_max (conditional integration, a standard anti-windup). The paper's
    # law integrates as if the unsaturated command had been applied; with fast adaptation
    # (psi_gain = 0.5) that winds the estimates up and the loop diverges.

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        for name in ("alpha", "beta"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0.0 < v < 1.0):
                raise ValueError(f"ARMFTCGains.{name}: expected 0 < {name} < 1, got {v!r}")
        for name in ("K1", "K2", "Fn", "sigma"):
            set_(name, _positive4(name, getattr(self, name)))
        for name in ("mu", "psi_gain", "eps", "e_min", "s_min"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"ARMFTCGains.{name}: expected a finite number > 0, got {v!r}")
        for name in ("g1", "g2"):
            v = tuple(float(x) for x in getattr(self, name))
            if len(v) != 2 or v[0] <= 0 or v[1] < 0 or not all(map(math.isfinite, v)):
                raise ValueError(f"ARMFTCGains.{name}: expected (constant > 0, coefficient >= 0),"
                                 f" got {getattr(self, name)!r}")
            set_(name, v)
        set_("freeze_when_saturated", bool(self.freeze_when_saturated))
        if not self.delta >= 0:
            raise ValueError(f"ARMFTCGains.delta: expected >= 0, got {self.delta!r}")
        if not self.phi_min < self.phi_max:
            raise ValueError(f"ARMFTCGains: phi_min ({self.phi_min}) must be < phi_max "
                             f"({self.phi_max})")


class ARMFTC(CompiledController):
    """ARM-FTC with adaptive phi_hat (``adaptive=True``) or phi_hat frozen (``phi_fixed``).

    Attributes readable for logging: ``s`` (4,), ``phi_hat`` (32,), ``integral`` (4,) =
    int e dt, ``tau_world`` (4,) = tau*, ``Z`` (4, 32).
    """

    name = "armftc"

    def __init__(self, params: AUVParams | None = None, gains: ARMFTCGains | None = None, *,
                 adaptive: bool = True, phi_fixed=None):
        self.params = AUVParams() if params is None else params
        self.gains = ARMFTCGains() if gains is None else gains
        if not isinstance(self.gains, ARMFTCGains):
            raise ValueError(f"gains: expected ARMFTCGains, got {type(self.gains).__name__}")
        self.adaptive = bool(adaptive)
        if phi_fixed is not None:
            phi_fixed = np.asarray(phi_fixed, dtype=float)
            if phi_fixed.shape != (N_PARAMS,):
                raise ValueError(f"phi_fixed: expected shape ({N_PARAMS},), found {phi_fixed.shape}")
        self._phi_fixed = phi_fixed
        g = self.gains
        law_params = np.array([g.alpha, g.beta, *g.K1, *g.K2, *g.Fn, *g.g1, g.g1_exp, *g.g2,
                               g.g2_exp, g.mu, g.psi_gain, *g.sigma, g.phi_max, g.phi_min,
                               g.eps, g.delta, g.e_min, g.s_min,
                               float(g.freeze_when_saturated), float(self.adaptive), 0.0, 0.0],
                              dtype=float)
        assert law_params.shape == (kernels.ARMFTC_GAINS,)
        super().__init__(self.params, law_params=law_params, state_size=kernels.ARMFTC_STATE)

    law = staticmethod(kernels.armftc_law)
    telemetry_layout = {"s": (72, 76), "phi_hat": (4, 36), "integral": (0, 4)}

    # views of the law's state (layout in armftc.engine.kernels)
    integral = state_view(0, 4, "(4,) int e dt")
    phi_hat = state_view(4, 36, "(32,) the estimate phi_hat")
    phi_hat_dot = state_view(36, 68, "(32,) its rate, applied over the next control period")
    tau_world = state_view(76, 80, "(4,) tau* of the last call, world frame")

    def initial_state(self, state: np.ndarray) -> None:
        if self.adaptive:
            state[4:36] = self.gains.phi0
        else:
            state[4:36] = (known_phi(self.params) if self._phi_fixed is None
                           else self._phi_fixed)

    @property
    def Z(self) -> np.ndarray:
        """(4, 32) the regression matrix of the last call."""
        return self._cs[kernels.ARMFTC_Z:kernels.ARMFTC_Z + 128].reshape(4, N_PARAMS).copy()

    # -------------------------------------------------------------- analysis
    def lemma1_bound(self, s0_norm: float, *, t0: float = 0.0) -> float:
        """Fixed-time bound on the time for s to reach 0 (paper Lemma 1 / eq. 23), computed
        from the gains for the nominal case.

        Nominal case: phi_hat = phi_bar, no disturbance, no saturation, and the plant's own
        term s^T (F* - M*_dot / 2) s dropped (the paper's alpha). With V = s^T M* s / 2,
        lambda_m ||s||^2 / 2 <= V <= lambda_M ||s||^2 / 2 (lambda = extreme m_ii) and
        min G1 = g1[0], min G2 = g2[0]:

          V_dot <= -G1 ||s||^2 - G2 ||s||^(1+beta) / (||s||^(1+beta) + mu).

        Phase 1 (||s|| > 1, the fraction is only >= 1/(1+mu)): V_dot <= -l1 V with
        l1 = 2 g1[0] / lambda_M, until V <= lambda_m / 2, which guarantees ||s|| <= 1:
        t_a = ln(V0 / V1) / l1 with V0 = lambda_M ||s0||^2 / 2, V1 = lambda_m / 2.
        Phase 2 (||s|| <= 1): V_dot <= -l1 V - l2 V^gamma, l2 = g2[0] (2 / lambda_M)^gamma /
        (1 + mu), gamma = (1 + beta) / 2, and Lemma 1 gives
        t_b = ln(1 + l1 V^(1-gamma) / l2) / (l1 (1 - gamma)) from V = min(V0, V1).
        Returns t0 + t_a + t_b.
        """
        g = self.gains
        lam_max, lam_min = float(np.max(self.params.m4)), float(np.min(self.params.m4))
        gam = 0.5 * (1.0 + g.beta)
        l1 = 2.0 * g.g1[0] / lam_max
        l2 = g.g2[0] * (2.0 / lam_max) ** gam / (1.0 + g.mu)
        V0, V1 = 0.5 * lam_max * s0_norm ** 2, 0.5 * lam_min
        t_a = math.log(V0 / V1) / l1 if V0 > V1 else 0.0
        V = min(V0, V1)
        t_b = math.log1p(l1 * V ** (1.0 - gam) / l2) / (l1 * (1.0 - gam))
        return t0 + t_a + t_b


class KnownParameterFTC(ARMFTC):
    """The paper's Fig. 3 case: the same law with phi_hat frozen at phi_bar (known_phi)."""

    name = "known"

    def __init__(self, params: AUVParams | None = None, gains: ARMFTCGains | None = None, *,
                 phi_fixed=None):
        super().__init__(params, gains, adaptive=False, phi_fixed=phi_fixed)
