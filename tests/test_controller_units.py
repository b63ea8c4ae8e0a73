"""Controller laws at fixed, hand-chosen states against the formulas written out again here.

Every expected number is computed in this file from the paper's formulas (ARM-FTC: Wu 2022,
eqs. 9-19 as read in the module docstring of armftc/controllers/armftc.py; RISE: Fischer et al.
2014 as in armftc/controllers/rise.py), with plain Python arithmetic and an independent copy
of the 4 x 32 regressor, never with the module's internals.

Tolerances: the reference computations differ from the module's only in the order of the
floating-point operations, so agreement is to a few ulp; RTOL = 1e-10 leaves a margin of
about 1e4 on that.
"""

from __future__ import annotations

import dataclasses
import math
import sys

import numpy as np
import pytest

from armftc.controllers import (ARMFTC, CONTROLLERS, RISE, ARMFTCGains, Controller,
                                KnownParameterFTC, RISEGains, State, load_object,
                                make_controller, parse_gains)
from armftc.model.params import AUVParams
from armftc.model.references import ReferenceSample
from armftc.model.regressor import known_phi
from paper_regressor import paper_Z  # the paper's printed entries, shared with the regressor tests

RTOL = 1e-10

# Gains with every entry different from the defaults and from each other, so that a swapped
# gain, a wrong exponent or a wrong constant changes the numbers.
GAINS = ARMFTCGains(alpha=0.7, beta=0.6, K1=(8.0, 5.0, 3.0, 2.0), K2=(6.0, 4.0, 2.5, 1.5),
                    Fn=(0.1, 0.3, 0.2, 0.4), g1=(55.0, 0.4), g1_exp=-0.07, g2=(4.0, 0.2),
                    g2_exp=1.7, mu=0.02, psi_gain=0.03, sigma=(0.005, 0.01, 0.02, 0.015),
                    phi0=0.3, phi_max=30.0, phi_min=-10.0, eps=0.1, delta=1.5, e_min=2e-3,
                    s_min=1e-9)

# A vehicle whose 4-DOF masses all differ (m4 = 15 + (30, 70, 25), 28 + 47).
PARAMS = AUVParams(mass=15.0, inertia=(12.0, 25.0, 28.0), added_mass=(30, 70, 25, 5, 40, 47),
                   linear_damping=(4, 9, 6, 8, 10, 13), quadratic_damping=(16, 5, 3, 7, 9, 12))


# ----------------------------------------------------------------- independent references
def rot(psi):
    """J(psi) written out: x-y rotation by psi, z and yaw unchanged."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def make_state(eta, eta_dot):
    eta, eta_dot = np.array(eta, float), np.array(eta_dot, float)
    return State(eta, eta_dot, rot(eta[3]).T @ eta_dot)


def make_ref(eta, eta_dot, eta_ddot):
    return ReferenceSample(np.array(eta, float), np.array(eta_dot, float),
                           np.array(eta_ddot, float))


def ref_from_errors(state, e, e_dot, eta_ddot_d):
    """Reference sample whose errors e = eta_d - eta, e_dot = eta_d_dot - eta_dot are given."""
    return make_ref(state.eta + np.asarray(e, float), state.eta_dot + np.asarray(e_dot, float),
                    eta_ddot_d)


def projection(g, phi_hat, ns):
    """delta ||s||^(1+beta) dev / (eps + |dev|) outside [phi_min, phi_max], 0 inside."""
    out = np.zeros(32)
    for i, p in enumerate(phi_hat):
        if p > g.phi_max or p < g.phi_min:
            dev = p - (g.phi_max if p > g.phi_max else g.phi_min)
            out[i] = g.delta * ns ** (1 + g.beta) * dev / (g.eps + abs(dev))
    return out


def armftc_law(g, state, ref, integral, phi_hat):
    """ARM-FTC (eqs. 9, 17, 11-14) evaluated component by component."""
    eta, eta_dot, q = state
    al, be = g.alpha, g.beta
    e = [ref.eta[i] - eta[i] for i in range(4)]
    ed = [ref.eta_dot[i] - eta_dot[i] for i in range(4)]
    # s = e_dot + K1 e + K2 int e + Fn |e|^alpha sign(e)                      (9)
    s = [ed[i] + g.K1[i] * e[i] + g.K2[i] * integral[i]
         + g.Fn[i] * math.copysign(abs(e[i]) ** al, e[i]) for i in range(4)]
    v_r = [eta_dot[i] + s[i] for i in range(4)]
    # d/dt of eta_dot_r: eta_ddot_d + K1 e_dot + K2 e + alpha Fn |e|^(alpha-1) e_dot,
    # with |e| floored at e_min in the negative power.
    a_r = [ref.eta_ddot[i] + g.K1[i] * ed[i] + g.K2[i] * e[i]
           + al * g.Fn[i] * max(abs(e[i]), g.e_min) ** (al - 1) * ed[i] for i in range(4)]
    Z = paper_Z(eta[3], q, v_r, a_r)
    ns = math.sqrt(sum(x * x for x in s))
    nsg = max(ns, g.s_min)
    G1 = g.g1[0] + g.g1[1] * nsg ** g.g1_exp
    G2 = g.g2[0] + g.g2[1] * nsg ** g.g2_exp
    gain = G1 + G2 * nsg ** (be - 1) / (ns ** (1 + be) + g.mu)
    s = np.array(s)
    tau_world = Z @ phi_hat + gain * s                                          # (17)
    leak = sum(g.sigma[i] * abs(s[i]) for i in range(4)) * ns ** be
    phi_dot = Z.T @ s - phi_hat * leak - projection(g, phi_hat, ns)            # (11-14)
    return dict(s=s, v_r=np.array(v_r), a_r=np.array(a_r), Z=Z, ns=ns, gain=gain,
                tau_world=tau_world, tau=rot(eta[3]).T @ tau_world, leak=leak,
                phi_hat_dot=g.psi_gain * phi_dot)


def assert_close(actual, expected, rtol=RTOL, atol=1e-12):
    np.testing.assert_allclose(actual, expected, rtol=rtol, atol=atol)


# Three hand-chosen states: psi = 0.9, -2.2, 2.6 (no multiple of pi/2); errors of every sign
# and size; ||s|| > 1 at A and C, < 1 at B; one |e| below e_min = 2e-3 at C.
STATE_A = make_state([1.2, -0.7, 2.5, 0.9], [0.3, -0.5, 0.12, -0.25])
REF_A = ref_from_errors(STATE_A, [0.8, -0.35, 0.05, -1.4], [-0.6, 0.9, -0.03, 0.2],
                        [0.4, -0.3, 0.02, 0.15])
STATE_B = make_state([-0.4, 2.1, -1.0, -2.2], [-0.2, 0.45, -0.05, 0.3])
REF_B = ref_from_errors(STATE_B, [0.02, -0.011, 0.004, -0.03], [-0.1, 0.12, -0.02, 0.15],
                        [-0.2, 0.1, 0.05, -0.07])
STATE_C = make_state([3.0, 0.5, 0.2, 2.6], [0.7, 0.1, -0.3, -0.6])
REF_C = ref_from_errors(STATE_C, [-0.9, 6e-4, 0.3, 0.45], [0.25, -0.4, 0.6, -0.35],
                        [0.1, 0.6, -0.4, 0.3])


def test_fixed_states_cover_the_intended_regimes():
    """The hand-chosen states exercise ||s|| above and below 1 and |e| < e_min."""
    z = np.zeros(4)
    ns = [armftc_law(GAINS, st, rf, z, np.zeros(32))["ns"]
          for st, rf in ((STATE_A, REF_A), (STATE_B, REF_B), (STATE_C, REF_C))]
    assert ns[0] > 1 and ns[1] < 1 and ns[2] > 1
    assert abs(REF_C.eta[1] - STATE_C.eta[1]) < GAINS.e_min


# ----------------------------------------------------------------- ARM-FTC, adaptive
def test_armftc_three_calls_match_the_law_with_euler_integrals():
    """s, tau (body), tau_world, Z, phi_hat_dot at three calls; the integral and phi_hat are
    advanced by explicit Euler with the previous call's e and phi_hat_dot over the actual
    period (0.05 s, then 0.07 s; the first call has dt = 0)."""
    ctrl = ARMFTC(PARAMS, GAINS)
    times = (0.2, 0.25, 0.32)
    integral, phi_hat = np.zeros(4), np.full(32, GAINS.phi0)
    prev = None
    for t, (st, rf) in zip(times, ((STATE_A, REF_A), (STATE_B, REF_B), (STATE_C, REF_C))):
        if prev is not None:
            t_prev, e_prev, phi_dot_prev = prev
            integral = integral + (t - t_prev) * e_prev
            phi_hat = phi_hat + (t - t_prev) * phi_dot_prev
        exp = armftc_law(GAINS, st, rf, integral, phi_hat)
        tau = ctrl(t, st, rf)
        assert_close(ctrl.integral, integral)
        assert_close(ctrl.phi_hat, phi_hat)
        assert_close(ctrl.s, exp["s"])
        assert_close(ctrl.Z, exp["Z"])
        assert_close(ctrl.tau_world, exp["tau_world"])
        assert_close(tau, exp["tau"])
        assert_close(ctrl.phi_hat_dot, exp["phi_hat_dot"])
        prev = (t, rf.eta - st.eta, exp["phi_hat_dot"])
    # The law's pieces are all visible in these numbers: the integral is nonzero in every
    # axis and phi_hat has moved away from phi0.
    assert np.all(ctrl.integral != 0) and np.all(ctrl.phi_hat != GAINS.phi0)


def test_default_controller_adapts_and_reset_restores_initial_state():
    ctrl = ARMFTC()
    assert ctrl.adaptive and ctrl.gains == ARMFTCGains() and ctrl.params == AUVParams()
    ctrl(0.0, STATE_A, REF_A)
    ctrl(0.1, STATE_B, REF_B)
    assert np.any(ctrl.phi_hat != 0.01)
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.phi_hat, np.full(32, 0.01))
    np.testing.assert_array_equal(ctrl.phi_hat_dot, np.zeros(32))
    np.testing.assert_array_equal(ctrl.integral, np.zeros(4))
    np.testing.assert_array_equal(ctrl.tau_world, np.zeros(4))
    np.testing.assert_array_equal(ctrl.s, np.zeros(4))
    # after reset, time may restart and the first call is again a dt = 0 call
    tau = ctrl(0.0, STATE_B, REF_B)
    exp = armftc_law(ARMFTCGains(), STATE_B, REF_B, np.zeros(4), np.full(32, 0.01))
    assert_close(tau, exp["tau"])
    assert_close(ctrl.phi_hat_dot, exp["phi_hat_dot"])


def test_feedback_gain_g1_g2_exponents_mu_beta():
    """With phi_hat = 0 and e = 0 the command is tau* = k(||s||) s with
    k = G1 + G2 ||s||^(beta-1) / (||s||^(1+beta) + mu),
    G1 = g1[0] + g1[1] ||s||^g1_exp, G2 = g2[0] + g2[1] ||s||^g2_exp; s = e_dot here.
    Checked at ||s|| far below, just below and far above 1, and below s_min (where every
    ||s|| of a G or of the negative power is replaced by s_min, not in the denominator)."""
    g = dataclasses.replace(GAINS, s_min=1e-2)
    direction = np.array([0.5, -0.3, 0.7, -0.4])
    direction /= np.linalg.norm(direction)
    st = make_state([0.3, -1.1, 0.8, 0.7], [0.2, 0.1, -0.1, 0.05])
    for n in (0.25, 0.9, 6.5, 40.0, 3e-3):
        ctrl = KnownParameterFTC(PARAMS, g, phi_fixed=np.zeros(32))
        rf = ref_from_errors(st, np.zeros(4), n * direction, [0.1, 0.2, 0.3, 0.4])
        tau = ctrl(0.0, st, rf)
        ng = max(n, g.s_min)
        G1 = g.g1[0] + g.g1[1] * ng ** g.g1_exp
        G2 = g.g2[0] + g.g2[1] * ng ** g.g2_exp
        k = G1 + G2 * ng ** (g.beta - 1) / (n ** (1 + g.beta) + g.mu)
        assert_close(ctrl.s, n * direction)
        assert_close(ctrl.tau_world, k * n * direction)
        assert_close(tau, rot(0.7).T @ (k * n * direction))


def test_s_zero_gives_pure_feedforward_and_no_adaptation():
    """e = e_dot = 0 at the first call: s = 0 exactly, so ||s||^-0.05 and ||s||^(beta-1) must
    be taken at s_min (finite), the feedback vanishes, tau* = Z phi_hat with
    eta_dot_r = eta_dot, eta_ddot_r = eta_ddot_d, and phi_hat_dot = 0."""
    st = make_state([0.5, 0.2, -0.3, 1.1], [0.4, -0.2, 0.1, 0.3])
    rf = ref_from_errors(st, np.zeros(4), np.zeros(4), [0.5, -0.4, 0.3, -0.2])
    ctrl = ARMFTC(PARAMS, GAINS)
    tau = ctrl(0.0, st, rf)
    Z = paper_Z(1.1, st.nu, st.eta_dot, rf.eta_ddot)
    np.testing.assert_array_equal(ctrl.s, np.zeros(4))
    assert_close(ctrl.Z, Z)
    assert_close(ctrl.tau_world, Z @ np.full(32, GAINS.phi0))
    assert_close(tau, rot(1.1).T @ (Z @ np.full(32, GAINS.phi0)))
    np.testing.assert_array_equal(ctrl.phi_hat_dot, np.zeros(32))


def test_fractional_term_floor_e_min():
    """|e_y| = 6e-4 < e_min = 2e-3 at state C: eta_ddot_r uses alpha Fn e_min^(alpha-1) e_dot
    there (not |e|^(alpha-1), which would be 1.4x larger), while s keeps |e|^alpha."""
    ctrl = ARMFTC(PARAMS, GAINS)
    ctrl(0.0, STATE_C, REF_C)
    exp = armftc_law(GAINS, STATE_C, REF_C, np.zeros(4), np.full(32, GAINS.phi0))
    Z = ctrl.Z
    a_r = np.array([Z[0, 0] + Z[0, 1], Z[1, 13] + Z[1, 14], Z[2, 23], Z[3, 26]])  # c^2 + s^2 = 1
    assert_close(a_r, exp["a_r"])
    e_y, ed_y = REF_C.eta[1] - STATE_C.eta[1], REF_C.eta_dot[1] - STATE_C.eta_dot[1]
    floored = (REF_C.eta_ddot[1] + GAINS.K1[1] * ed_y + GAINS.K2[1] * e_y
               + GAINS.alpha * GAINS.Fn[1] * GAINS.e_min ** (GAINS.alpha - 1) * ed_y)
    assert a_r[1] == pytest.approx(floored, rel=1e-12)
    s_y = ed_y + GAINS.K1[1] * e_y + GAINS.Fn[1] * abs(e_y) ** GAINS.alpha
    assert ctrl.s[1] == pytest.approx(s_y, rel=1e-12)


def _trajectory(t):
    """Smooth analytic vehicle motion eta(t) and tracking error e(t) (no zero crossings of e,
    |e| >> e_min) with the exact int_0^t e."""
    eta = np.array([0.5 * math.sin(0.9 * t) + 0.1 * t, -0.3 * math.cos(1.1 * t),
                    0.2 * math.sin(0.7 * t), 0.6 + 0.4 * math.sin(0.8 * t)])
    eta_dot = np.array([0.45 * math.cos(0.9 * t) + 0.1, 0.33 * math.sin(1.1 * t),
                        0.14 * math.cos(0.7 * t), 0.32 * math.cos(0.8 * t)])
    eta_ddot = np.array([-0.405 * math.sin(0.9 * t), 0.363 * math.cos(1.1 * t),
                         -0.098 * math.sin(0.7 * t), -0.256 * math.sin(0.8 * t)])
    e = np.array([1.0 + 0.3 * math.sin(1.3 * t), -0.8 + 0.2 * math.cos(0.6 * t),
                  0.5 + 0.1 * math.sin(2.0 * t), -0.4 + 0.15 * math.cos(1.7 * t)])
    e_dot = np.array([0.39 * math.cos(1.3 * t), -0.12 * math.sin(0.6 * t),
                      0.2 * math.cos(2.0 * t), -0.255 * math.sin(1.7 * t)])
    e_ddot = np.array([-0.507 * math.sin(1.3 * t), -0.072 * math.cos(0.6 * t),
                       -0.4 * math.sin(2.0 * t), -0.4335 * math.cos(1.7 * t)])
    int_e = np.array([t - 0.3 / 1.3 * (math.cos(1.3 * t) - 1.0),
                      -0.8 * t + 0.2 / 0.6 * math.sin(0.6 * t),
                      0.5 * t - 0.1 / 2.0 * (math.cos(2.0 * t) - 1.0),
                      -0.4 * t + 0.15 / 1.7 * math.sin(1.7 * t)])
    state = make_state(eta, eta_dot)
    ref = make_ref(eta + e, eta_dot + e_dot, eta_ddot + e_ddot)
    return state, ref, int_e


def _rates_from_Z(Z):
    """eta_dot_r and eta_ddot_r recovered from the columns that hold them alone
    (c^2 + s^2 = 1 for x and y)."""
    v = np.array([Z[0, 5] + Z[0, 6], Z[1, 19] + Z[1, 20], Z[2, 24], Z[3, 30]])
    a = np.array([Z[0, 0] + Z[0, 1], Z[1, 13] + Z[1, 14], Z[2, 23], Z[3, 26]])
    return v, a


def test_eta_ddot_r_is_the_time_derivative_of_eta_dot_r():
    """Along an analytic trajectory, the eta_ddot_r in Z equals the central difference of the
    eta_dot_r in Z (= eta_dot + s). Each sample is a fresh controller whose integral state is
    set to the exact int e, so s(t) is exact. h = 1e-4: truncation ~ h^2/6 |d3/dt3| < 1e-8,
    round-off ~ 1e-16 |s| / h ~ 1e-11; measured gap 8.7e-9, tolerance 1e-7."""
    h = 1e-4
    for t in (0.7, 2.3, 4.1):
        v = {}
        for tt in (t - h, t, t + h):
            st, rf, int_e = _trajectory(tt)
            ctrl = KnownParameterFTC(PARAMS, GAINS)
            ctrl.integral = int_e.copy()
            ctrl(tt, st, rf)
            v[tt], a = _rates_from_Z(ctrl.Z)
            assert_close(v[tt], st.eta_dot + ctrl.s)
            if tt == t:
                a_t = a
        fd = (v[t + h] - v[t - h]) / (2 * h)
        np.testing.assert_allclose(a_t, fd, rtol=0, atol=1e-7)


# ----------------------------------------------------------------- projection and leakage
def _phi_with(values):
    phi = np.linspace(-4.0, 9.0, 32)      # all inside [-10, 30]
    for i, x in values.items():
        phi[i] = x
    return phi


@pytest.mark.parametrize("outside", [
    {0: 35.0, 7: 30.05, 13: -12.0, 30: -10.3},      # above and below
    {4: 31.0, 19: 45.0},                            # only above
    {2: -10.02, 25: -17.0},                         # only below
], ids=["both", "upper", "lower"])
def test_projection_pushes_estimates_back_into_the_box(outside):
    """phi_hat_dot = Psi [Z^T s - leak phi_hat - proj], proj = delta ||s||^(1+beta) dev /
    (eps + |dev|) with dev measured from the violated bound; no projection inside."""
    phi = _phi_with(outside)
    ctrl = ARMFTC(PARAMS, GAINS)
    ctrl.phi_hat = phi.copy()
    ctrl(0.0, STATE_A, REF_A)
    exp = armftc_law(GAINS, STATE_A, REF_A, np.zeros(4), phi)
    assert_close(ctrl.phi_hat_dot, exp["phi_hat_dot"])
    # the projection's own share, by difference with the unprojected law
    unprojected = GAINS.psi_gain * (exp["Z"].T @ exp["s"] - phi * exp["leak"])
    share = ctrl.phi_hat_dot - unprojected
    ns = exp["ns"]
    for i in range(32):
        if i in outside:
            bound = GAINS.phi_max if phi[i] > GAINS.phi_max else GAINS.phi_min
            dev = phi[i] - bound
            mag = GAINS.psi_gain * GAINS.delta * ns ** (1 + GAINS.beta) * abs(dev) / (
                GAINS.eps + abs(dev))
            assert share[i] == pytest.approx(-math.copysign(mag, dev), rel=1e-8)
        else:
            assert abs(share[i]) < 1e-12 * max(1.0, abs(unprojected[i]))


def test_no_projection_inside_the_box():
    phi = _phi_with({3: 29.99, 8: -9.99})
    ctrl = ARMFTC(PARAMS, GAINS)
    ctrl.phi_hat = phi.copy()
    ctrl(0.0, STATE_B, REF_B)
    exp = armftc_law(GAINS, STATE_B, REF_B, np.zeros(4), phi)
    assert_close(ctrl.phi_hat_dot, GAINS.psi_gain * (exp["Z"].T @ exp["s"] - phi * exp["leak"]))


@pytest.mark.parametrize("state, ref", [(STATE_A, REF_A), (STATE_B, REF_B)], ids=["s>1", "s<1"])
def test_e_modification_leak_pulls_towards_zero(state, ref):
    """Doubling phi_hat (inside the box) changes phi_hat_dot by -Psi leak phi_hat with
    leak = sigma^T |s| ||s||^beta > 0: the leak pulls every estimate towards 0."""
    P = _phi_with({})
    dots = []
    for scale in (1.0, 2.0):
        ctrl = ARMFTC(PARAMS, GAINS)
        ctrl.phi_hat = scale * P
        ctrl(0.0, state, ref)
        dots.append(ctrl.phi_hat_dot)
        s = ctrl.s
    leak = sum(GAINS.sigma[i] * abs(s[i]) for i in range(4)) * math.sqrt(s @ s) ** GAINS.beta
    diff = dots[1] - dots[0]
    assert_close(diff, -GAINS.psi_gain * leak * P, rtol=1e-8, atol=1e-14)
    nz = P != 0
    assert np.all(np.sign(diff[nz]) == -np.sign(P[nz]))


# ----------------------------------------------------------------- anti-windup freeze
def test_freeze_when_saturated():
    """With freeze_when_saturated, phi_hat_dot = 0 exactly when some |tau_i| > tau_max_i,
    the normal law when every |tau_i| <= tau_max_i (equality included); the command itself is
    unchanged; without the flag the law runs regardless of saturation."""
    base = ARMFTC(PARAMS, GAINS)
    tau = base(0.0, STATE_A, REF_A)
    law = base.phi_hat_dot.copy()
    i = int(np.argmin(tau))               # the most negative axis: |tau_i| = -tau_i
    assert tau[i] < 0 and np.all(law != 0)

    def run(tau_max, freeze=True):
        ctrl = ARMFTC(dataclasses.replace(PARAMS, tau_max=tuple(tau_max)),
                      dataclasses.replace(GAINS, freeze_when_saturated=freeze))
        out = ctrl(0.0, STATE_A, REF_A)
        np.testing.assert_array_equal(out, tau)
        return ctrl

    big = np.abs(tau) * 2 + 1.0
    np.testing.assert_array_equal(run(big).phi_hat_dot, law)
    at_limit = big.copy()
    at_limit[i] = abs(tau[i])              # |tau_i| == tau_max_i is not "exceeds"
    np.testing.assert_array_equal(run(at_limit).phi_hat_dot, law)
    below = big.copy()
    below[i] = abs(tau[i]) * 0.999
    frozen = run(below)
    np.testing.assert_array_equal(frozen.phi_hat_dot, np.zeros(32))
    np.testing.assert_array_equal(run(below, freeze=False).phi_hat_dot, law)
    # frozen: the next call leaves phi_hat where it was
    frozen(0.05, STATE_A, REF_A)
    np.testing.assert_array_equal(frozen.phi_hat, np.full(32, GAINS.phi0))


# ----------------------------------------------------------------- known-parameter variant
def test_known_parameter_ftc_uses_known_phi_and_never_adapts():
    ctrl = KnownParameterFTC(PARAMS, GAINS)
    assert not ctrl.adaptive and ctrl.gains is GAINS and ctrl.name == "known"
    phi_bar = known_phi(PARAMS)
    np.testing.assert_array_equal(ctrl.phi_hat, phi_bar)
    integral = np.zeros(4)
    for t, st, rf in ((0.0, STATE_A, REF_A), (0.1, STATE_B, REF_B), (0.25, STATE_C, REF_C)):
        tau = ctrl(t, st, rf)
        exp = armftc_law(GAINS, st, rf, integral, phi_bar)
        assert_close(tau, exp["tau"])
        np.testing.assert_array_equal(ctrl.phi_hat, phi_bar)
        np.testing.assert_array_equal(ctrl.phi_hat_dot, np.zeros(32))
        integral = integral + (0.1 if t == 0.0 else 0.15) * (rf.eta - st.eta)
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.phi_hat, phi_bar)


def test_phi_fixed_is_honoured():
    ints = KnownParameterFTC(phi_fixed=list(range(32)))     # stored as floats
    assert ints.phi_hat.dtype == np.float64
    np.testing.assert_array_equal(ints.phi_hat, np.arange(32.0))
    P = np.linspace(-3.0, 5.0, 32)
    for ctrl in (KnownParameterFTC(PARAMS, GAINS, phi_fixed=P),
                 ARMFTC(PARAMS, GAINS, adaptive=False, phi_fixed=list(P))):
        np.testing.assert_array_equal(ctrl.phi_hat, P)
        tau = ctrl(0.0, STATE_A, REF_A)
        assert_close(tau, armftc_law(GAINS, STATE_A, REF_A, np.zeros(4), P)["tau"])
        ctrl(0.1, STATE_B, REF_B)
        np.testing.assert_array_equal(ctrl.phi_hat, P)
        ctrl.reset()
        np.testing.assert_array_equal(ctrl.phi_hat, P)
    with pytest.raises(ValueError, match="phi_fixed"):
        KnownParameterFTC(phi_fixed=np.zeros(31))
    with pytest.raises(ValueError, match="gains"):
        ARMFTC(gains=RISEGains())


# ----------------------------------------------------------------- Lemma 1 bound
def _lemma1_by_hand(params, g, s0, t0):
    m = list(params.m4)
    lam_M, lam_m = max(m), min(m)
    gam = (1 + g.beta) / 2
    l1 = 2 * g.g1[0] / lam_M
    l2 = g.g2[0] * (2 / lam_M) ** gam / (1 + g.mu)
    V0, V1 = lam_M * s0 ** 2 / 2, lam_m / 2
    t_a = math.log(V0 / V1) / l1 if V0 > V1 else 0.0
    V = min(V0, V1)
    t_b = math.log(1 + l1 * V ** (1 - gam) / l2) / (l1 * (1 - gam))
    return t0 + t_a + t_b, t_a, V, l1, l2, gam


def _settle_time_by_quadrature(V, l1, l2, gam):
    """int_0^V dV / (l1 V + l2 V^gam), the time V_dot = -l1 V - l2 V^gam needs to reach 0,
    by the midpoint rule on a geometric grid (plus the leading-order tail V_e^(1-gam) /
    (l2 (1-gam)) below V_e = 1e-60 V, whose neglected l1 term is ~1e-24 relative)."""
    edges = V * np.logspace(-60, 0, 60001)
    mid = np.sqrt(edges[1:] * edges[:-1])
    body = np.sum(np.diff(edges) / (l1 * mid + l2 * mid ** gam))
    tail = (edges[0] ** (1 - gam)) / (l2 * (1 - gam))
    return body + tail


@pytest.mark.parametrize("s0, t0", [(8.0, 0.0), (3.0, 2.5), (0.2, 0.0), (0.5, 1.25)])
def test_lemma1_bound(s0, t0):
    """Two-phase bound: V0 = lam_M ||s0||^2 / 2 > V1 = lam_m / 2 (s0 = 8, 3) adds the
    exponential phase ln(V0/V1)/l1; V0 <= V1 (s0 = 0.2, 0.5) only the fixed-time phase."""
    ctrl = ARMFTC(PARAMS, GAINS)
    expected, t_a, V, l1, l2, gam = _lemma1_by_hand(PARAMS, GAINS, s0, t0)
    assert (t_a > 0) == (s0 > 1)
    got = ctrl.lemma1_bound(s0, t0=t0) if t0 else ctrl.lemma1_bound(s0)
    assert got == pytest.approx(expected, rel=1e-12)
    # the closed-form phase-2 time is the comparison ODE's settling time (quadrature error
    # measured 2.2e-7 relative, tolerance 1e-6)
    assert got - t0 - t_a == pytest.approx(_settle_time_by_quadrature(V, l1, l2, gam), rel=1e-6)


# ----------------------------------------------------------------- RISE
def rise_by_hand(g, params, calls, feedforward=False):
    """e2 = e1_dot + a1 e1; mu = (ks+1)(e2 - e2(0)) + int [(ks+1) a2 e2 + b sgn e2] (explicit
    Euler with the previous call's integrand); tau = J^-1 (mu [+ J M J^-1 eta_ddot_d])."""
    out, integral, e2_0, prev = [], np.zeros(4), None, None
    k = g.ks + 1
    for t, st, rf in calls:
        if prev is not None:
            integral = integral + (t - prev[0]) * prev[1]
        e1 = rf.eta - st.eta
        e2 = (rf.eta_dot - st.eta_dot) + g.a1 * e1
        if e2_0 is None:
            e2_0 = e2
        tau_w = k * (e2 - e2_0) + integral
        if feedforward:
            R = rot(st.eta[3])
            tau_w = tau_w + R @ np.diag(params.m4) @ R.T @ rf.eta_ddot
        prev = (t, np.array([k * g.a2 * x + g.b * (x > 0) - g.b * (x < 0) for x in e2]))
        out.append(dict(e2=e2, integral=integral, tau_world=tau_w,
                        tau=rot(st.eta[3]).T @ tau_w))
    return out


RISE_GAINS = RISEGains(a1=3.0, a2=1.5, ks=120.0, b=25.0)
RISE_CALLS = [(0.1, STATE_A, REF_A), (0.12, STATE_B, REF_B), (0.17, STATE_C, REF_C),
              (0.2, STATE_A, REF_B)]


@pytest.mark.parametrize("feedforward", [False, True])
def test_rise_matches_the_law(feedforward):
    ctrl = RISE(PARAMS, RISE_GAINS, feedforward=feedforward)
    for (t, st, rf), exp in zip(RISE_CALLS, rise_by_hand(RISE_GAINS, PARAMS, RISE_CALLS,
                                                         feedforward)):
        tau = ctrl(t, st, rf)
        assert_close(ctrl.s, exp["e2"])
        assert_close(ctrl.integral, exp["integral"])
        assert_close(ctrl.tau_world, exp["tau_world"])
        assert_close(tau, exp["tau"])
    assert np.all(ctrl.integral != 0)


def test_rise_defaults_no_feedforward_and_reset():
    ctrl = RISE()
    assert not ctrl.feedforward and ctrl.gains == RISEGains() and ctrl.params == AUVParams()
    assert ctrl.name == "rise"
    # first call: mu = 0 (e2 - e2(0) = 0, no integral yet) even with eta_ddot_d != 0
    np.testing.assert_array_equal(ctrl(0.0, STATE_A, REF_A), np.zeros(4))
    fresh = RISE(PARAMS, RISE_GAINS, feedforward=True)
    used = RISE(PARAMS, RISE_GAINS, feedforward=True)
    for t, st, rf in RISE_CALLS:
        used(t, st, rf)
    used.reset()
    np.testing.assert_array_equal(used.integral, np.zeros(4))
    np.testing.assert_array_equal(used.tau_world, np.zeros(4))
    np.testing.assert_array_equal(used.s, np.zeros(4))
    # after reset: e2(0) and the integrand restart, time may go back to 0
    for t, st, rf in [(0.0, STATE_B, REF_B), (0.04, STATE_C, REF_C), (0.1, STATE_A, REF_A)]:
        np.testing.assert_array_equal(used(t, st, rf), fresh(t, st, rf))
        np.testing.assert_array_equal(used.integral, fresh.integral)


def test_rise_sign_of_zero_is_zero():
    """sgn(0) = 0: an axis with e2 = 0 exactly adds only (ks+1) a2 * 0 = 0 to the integral."""
    st = make_state([0.3, -0.2, 0.1, 0.4], [0.1, 0.2, -0.1, 0.05])
    rf = ref_from_errors(st, [0.2, 0.0, -0.1, 0.3], [0.1, 0.0, 0.2, -0.5], np.zeros(4))
    calls = [(0.0, st, rf), (0.5, st, rf)]
    ctrl = RISE(PARAMS, RISE_GAINS)
    for (t, s_, r_), exp in zip(calls, rise_by_hand(RISE_GAINS, PARAMS, calls)):
        ctrl(t, s_, r_)
        assert ctrl.s[1] == 0.0
        assert_close(ctrl.integral, exp["integral"])
    assert ctrl.integral[1] == 0.0 and np.all(ctrl.integral[[0, 2, 3]] != 0)


def test_rise_rejects_wrong_gain_type():
    with pytest.raises(ValueError, match="gains"):
        RISE(gains=ARMFTCGains())


# ----------------------------------------------------------------- Controller base
class _Probe(Controller):
    def __call__(self, t, state, reference):
        self.dts.append(self._elapsed(t))
        return np.zeros(4)


def test_controller_base_time_bookkeeping():
    p = _Probe()
    assert p.name == "controller" and ARMFTC.name == "armftc"
    np.testing.assert_array_equal(p.s, np.zeros(4))
    p.dts = []
    for t in (5.0, 5.25, 5.25, 6.0):       # a repeated time is dt = 0, not an error
        p(t, None, None)
    assert p.dts == [0.0, 0.25, 0.0, 0.75]
    with pytest.raises(ValueError, match="backwards"):
        p(5.9, None, None)
    p.s = np.ones(4)
    p.reset()
    np.testing.assert_array_equal(p.s, np.zeros(4))
    p.dts = []
    p(1.0, None, None)
    p(1.5, None, None)
    assert p.dts == [0.0, 0.5]


def test_armftc_and_rise_reject_time_going_backwards():
    for ctrl in (ARMFTC(), RISE()):
        ctrl(1.0, STATE_A, REF_A)
        with pytest.raises(ValueError, match="backwards"):
            ctrl(0.5, STATE_A, REF_A)


# ----------------------------------------------------------------- gain dataclasses
def test_armftc_gain_defaults_are_the_papers():
    """Section 4 of the paper and the module docstring (G1 = 60 + 0.3 ||s||^-0.05,
    G2 = 5 + 0.1 ||s||^1.9, mu = 0.01, delta = 1), the regularisations of docs/model.md
    section 5."""
    g = ARMFTCGains()
    assert (g.alpha, g.beta, g.K1, g.K2, g.Fn) == (0.85, 0.85, (8.0,) * 4, (6.0,) * 4,
                                                  (0.1,) * 4)
    assert (g.g1, g.g1_exp, g.g2, g.g2_exp, g.mu) == ((60.0, 0.3), -0.05, (5.0, 0.1), 1.9, 0.01)
    assert (g.psi_gain, g.sigma, g.phi0) == (0.005, (0.005,) * 4, 0.01)
    assert (g.phi_max, g.phi_min, g.eps, g.delta) == (30.0, -10.0, 0.1, 1.0)
    assert (g.e_min, g.s_min, g.freeze_when_saturated) == (1e-4, 1e-9, False)


def test_rise_gain_defaults():
    """The tuned defaults named in the RISEGains docstring."""
    g = RISEGains()
    assert (g.a1, g.a2, g.ks, g.b) == (4.0, 2.0, 200.0, 30.0)
    small = RISEGains(a1=0.5, a2=0.25, ks=0.5, b=1e-3)     # any finite value > 0
    assert (small.a1, small.a2, small.ks, small.b) == (0.5, 0.25, 0.5, 1e-3)


def test_gain_dataclasses_are_frozen():
    """Gains are validated once, in __post_init__; they must not change afterwards."""
    with pytest.raises(dataclasses.FrozenInstanceError):
        ARMFTCGains().alpha = 0.5
    with pytest.raises(dataclasses.FrozenInstanceError):
        RISEGains().ks = 1.0


def test_armftc_gains_normalised():
    g = ARMFTCGains(K1=3, K2=[1, 2, 3, 4], g1=[50, 0], freeze_when_saturated=1)
    assert g.K1 == (3.0,) * 4 and g.K2 == (1.0, 2.0, 3.0, 4.0)
    assert all(type(x) is float for x in g.K1 + g.K2)
    assert g.g1 == (50.0, 0.0) and type(g.g1) is tuple
    assert g.freeze_when_saturated is True
    # boundary values that are allowed
    assert ARMFTCGains(delta=0.0).delta == 0.0
    assert ARMFTCGains(delta=0.5).delta == 0.5
    assert ARMFTCGains(alpha=0.5, beta=0.999).beta == 0.999
    assert ARMFTCGains(g1=(0.5, 0.0), g2=(0.25, 0.0)).g2 == (0.25, 0.0)  # any constant > 0


@pytest.mark.parametrize("field, value", [
    ("alpha", 0.0), ("alpha", 1.0), ("alpha", 1.5), ("alpha", -0.5), ("alpha", "0.5"),
    ("beta", 0.0), ("beta", 1.0), ("beta", 2.0),
    ("K1", (8, 8, 0, 8)), ("K1", (8, -1, 8, 8)), ("K1", (1, 2)), ("K1", "abc"),
    ("K2", (6, 6, 6, float("nan"))), ("Fn", (0.1, 0.1, float("inf"), 0.1)), ("sigma", 0.0),
    ("mu", 0.0), ("mu", -1.0), ("mu", float("inf")), ("mu", float("nan")), ("mu", "x"),
    ("psi_gain", 0.0), ("eps", -0.1), ("e_min", 0.0), ("s_min", float("inf")),
    ("g1", (60.0,)), ("g1", (60.0, 0.3, 1.0)), ("g1", (0.0, 0.3)), ("g1", (-1.0, 0.3)),
    ("g1", (60.0, -0.1)), ("g1", (60.0, float("inf"))), ("g2", (float("nan"), 0.1)),
    ("g2", (0.0, 0.1)),
    ("delta", -1.0),
])
def test_armftc_gains_out_of_range_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        ARMFTCGains(**{field: value})


def test_projection_box_must_be_ordered():
    with pytest.raises(ValueError, match="phi_min"):
        ARMFTCGains(phi_min=5.0, phi_max=5.0)
    with pytest.raises(ValueError, match="phi_min"):
        ARMFTCGains(phi_min=6.0, phi_max=5.0)
    assert ARMFTCGains(phi_min=4.9, phi_max=5.0).phi_min == 4.9


@pytest.mark.parametrize("field", ["a1", "a2", "ks", "b"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("inf"), float("nan"), "1"])
def test_rise_gains_out_of_range_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        RISEGains(**{field: value})


# ----------------------------------------------------------------- factory and loading
def test_parse_gains():
    assert parse_gains(["psi_gain=0.05", " K1 = 8,8,8,10", "b=-2e1"]) == {
        "psi_gain": 0.05, "K1": (8.0, 8.0, 8.0, 10.0), "b": -20.0}
    assert type(parse_gains(["a1=3"])["a1"]) is float
    assert parse_gains(["g1=1,2"])["g1"] == (1.0, 2.0)
    assert parse_gains([]) == {}


@pytest.mark.parametrize("item", ["psi_gain", "=0.5", " =0.5", "psi_gain=", "psi_gain=  ",
                                  "K1=1,x", "K1=a", "psi_gain=0.1=0.2"])
def test_parse_gains_rejects(item):
    with pytest.raises(ValueError, match="gain"):
        parse_gains([item])


def test_make_controller_builtins_receive_params_gains_and_kwargs():
    assert set(CONTROLLERS) == {"armftc", "known", "rise"}
    a = make_controller("armftc", PARAMS, gains={"psi_gain": 0.05, "K1": (8, 8, 8, 10)})
    assert type(a) is ARMFTC and a.params is PARAMS and a.adaptive
    assert a.gains == ARMFTCGains(psi_gain=0.05, K1=(8, 8, 8, 10))
    k = make_controller("known", PARAMS, gains={"mu": 0.2})
    assert type(k) is KnownParameterFTC and k.gains.mu == 0.2 and k.params is PARAMS
    np.testing.assert_array_equal(k.phi_hat, known_phi(PARAMS))
    r = make_controller("rise", PARAMS, gains={"ks": 150}, feedforward=True)
    assert type(r) is RISE and r.gains == RISEGains(ks=150) and r.feedforward
    assert r.params is PARAMS
    fixed = make_controller("armftc", adaptive=False)
    assert not fixed.adaptive and fixed.params == AUVParams() and fixed.gains == ARMFTCGains()
    assert make_controller("rise").gains == RISEGains()


def test_make_controller_rejects_unknown_and_out_of_range():
    with pytest.raises(ValueError, match="'K9'"):
        make_controller("armftc", gains={"K9": 1.0})
    with pytest.raises(ValueError, match="'a1'"):       # RISE's gains for ARM-FTC
        make_controller("known", gains={"a1": 1.0})
    with pytest.raises(ValueError, match="'psi_gain'"):  # and vice versa
        make_controller("rise", gains={"psi_gain": 1.0})
    with pytest.raises(ValueError, match="alpha"):
        make_controller("armftc", gains={"alpha": 1.5})
    with pytest.raises(ValueError, match="ks"):
        make_controller("rise", gains={"ks": 0.0})
    with pytest.raises(ValueError, match="unknown controller"):
        make_controller("pid")


USER_MODULE = '''\
from __future__ import annotations
import dataclasses

@dataclasses.dataclass
class Settings:                 # needs its module in sys.modules while it is defined
    kp: float = 1.0

class WithParams:
    name = "with-params"
    def __init__(self, params=None, gains=None):
        self.params, self.gains = params, gains
    def reset(self):
        pass
    def __call__(self, t, state, ref):
        return None

class Bare:
    def __init__(self):
        self.built = True
    def reset(self):
        pass
    def __call__(self, t, state, ref):
        return None

class Configurable:              # no params argument, but gains and an option
    def __init__(self, gains=None, scale=1.0):
        self.gains, self.scale = gains, scale
    def reset(self):
        pass
    def __call__(self, t, state, ref):
        return None

class NoSignature(Bare):
    __signature__ = 42          # inspect.signature raises TypeError

class NoReset:
    def __call__(self, t, state, ref):
        return None

class NotCallable:
    def reset(self):
        pass

def make_no_reset():
    return NoReset()

NUMBER = 3
'''


@pytest.fixture
def user_module(tmp_path, request):
    stem = "armftc_usermod_" + request.node.name.replace("[", "_").replace("]", "_")
    path = tmp_path / f"{stem}.py"
    path.write_text(USER_MODULE)
    yield stem, path
    sys.modules.pop(stem, None)


def test_user_controller_from_file(user_module):
    stem, path = user_module
    ctrl = make_controller(f"{path}:WithParams", PARAMS, gains={"kp": 2.0})
    assert type(ctrl).__name__ == "WithParams"
    assert ctrl.params is PARAMS and ctrl.gains == {"kp": 2.0}
    bare = make_controller(f"{path}:Bare", PARAMS)       # takes no params: built as Bare()
    assert bare.built
    assert make_controller(f"{path}:NoSignature", PARAMS).built
    conf = make_controller(f"{path}:Configurable", PARAMS, gains={"kp": 3.0}, scale=2.0)
    assert (conf.gains, conf.scale) == ({"kp": 3.0}, 2.0)
    opt = make_controller(f"{path}:WithParams", PARAMS, gains=None)
    assert opt.params is PARAMS and opt.gains is None
    # the module was registered under its stem (its dataclass could be created)
    assert sys.modules[stem].Settings().kp == 1.0
    assert load_object(f"{path}:NUMBER") == 3


def test_user_controller_rejections(user_module):
    stem, path = user_module
    with pytest.raises(ValueError, match="gains"):
        make_controller(f"{path}:Bare", gains={"kp": 1.0})
    for attr, match in [("NoReset", "did not build"), ("make_no_reset", "did not build"),
                        ("NotCallable", "did not build"), ("NUMBER", "not callable"),
                        ("Missing", "no attribute")]:
        with pytest.raises(ValueError, match=match):
            make_controller(f"{path}:{attr}")
    with pytest.raises(ValueError, match="not found"):
        load_object(f"{path.with_name('absent.py')}:Bare")


def test_load_object_path_with_a_colon(tmp_path):
    """The spec splits at the last ':', so a path may hold one (a POSIX directory name,
    a Windows drive letter)."""
    folder = tmp_path / "run:1"
    folder.mkdir()
    path = folder / "armftc_colon_user.py"
    path.write_text("NUMBER = 3\n")
    try:
        assert load_object(f"{path}:NUMBER") == 3
    finally:
        sys.modules.pop("armftc_colon_user", None)


@pytest.mark.parametrize("spec", ["nocolon", ":Bare", "module:", ":"])
def test_load_object_rejects_malformed_spec(spec):
    with pytest.raises(ValueError, match="expected 'module:Class'"):
        load_object(spec)


def test_load_object_from_module_name_and_cwd(user_module, monkeypatch):
    stem, path = user_module
    cwd = str(path.parent)
    monkeypatch.chdir(path.parent)
    # neither "" nor the cwd on the path: the cwd is put first, like `python -m`
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p not in ("", cwd)])
    assert load_object(f"{stem}:NUMBER") == 3
    assert sys.path[0] == cwd
    sys.modules.pop(stem, None)
    # "" already there (which means the cwd): the path is left alone
    monkeypatch.setattr(sys, "path", [""] + [p for p in sys.path if p not in ("", cwd)])
    before = list(sys.path)
    assert load_object(f"{stem}:Bare")().built
    assert sys.path == before
    sys.modules.pop(stem, None)
    # the cwd already there: left alone too
    monkeypatch.setattr(sys, "path", [cwd] + [p for p in sys.path if p not in ("", cwd)])
    before = list(sys.path)
    assert load_object(f"{stem}:NUMBER") == 3
    assert sys.path == before
    with pytest.raises(ValueError, match="cannot import"):
        load_object("armftc_no_such_module_xyz:Ctrl")
    with pytest.raises(ValueError, match="no attribute"):
        load_object("armftc:NoSuchThing")
    assert load_object("armftc.controllers:RISE") is RISE
