"""The compiled parts of the real-vehicle effects: seeded random numbers, the ocean current,
sensor noise and the thrusters' first-order lag (docs/model.md section 12).

Random numbers: xoshiro128** (Blackman and Vigna) on four 32-bit words held in an int64
array, so that every vehicle of a batch carries its own stream, the same in the compiled
loop, in the Python loop and under ``NUMBA_DISABLE_JIT`` (all arithmetic stays below 2^63).

Current ``cur`` (CUR_SIZE,): world velocity now (3), its rate over the coming step (3), the
mean (3), the Gauss-Markov time constant (s, 0: constant) and stationary standard deviation
(m/s), the next sample (3). Sensor noise ``sn`` (SN_SIZE,): standard deviations of x, y, z,
psi, u, v, w, r (8), then constant biases (8).
"""

from __future__ import annotations

import math

import numpy as np

from armftc.engine.allocation import allocate
from armftc.engine import kernels as K
from armftc.engine._base import _inline, _jit

_M32 = 0xFFFFFFFF

# the packed arrays' offsets (their meaning is in armftc.engine.layout)
from armftc.engine.layout import (AUX_SCALE, AUX_SIZE, CUR_MEAN, CUR_NEXT,  # noqa: F401,E402
                                  CUR_SIGMA, CUR_SIZE, CUR_TAU, CUR_V, CUR_VDOT, SN_SIZE,
                                  TP_KD, TP_KP, TP_N, TP_ROWS, TP_SIZE, TP_TAU,
                                  TP_FAULTS, TP_AWARE, TP_MASK, FT_GAIN, FT_OFFSET, FT_T0,
                                  FT_T1, FT_GAIN0, FT_G, FT_B, FT_THRUST, FT_SIZE,
                                  NAV_ACC, NAV_CMD, NAV_DR, NAV_DT, NAV_ENTRIES, NAV_H,
                                  NAV_LATENCY, NAV_ON, NAV_PERIOD, NAV_ROW_ACC, NAV_SIZE)


def seed_state(seed: int) -> np.ndarray:
    """The (4,) int64 state of a generator seeded with ``seed`` (numpy's SeedSequence
    spreads it over the four words; never all zero)."""
    words = np.random.SeedSequence(int(seed)).generate_state(4, dtype=np.uint32)
    out = words.astype(np.int64)
    if not out.any():
        out[0] = 1
    return out


@_jit
def _rotl32(x, k):
    return ((x << k) | (x >> (32 - k))) & _M32


@_jit
def rng_next32(s):
    """The next 32-bit output of xoshiro128** and its state update."""
    s0, s1, s2, s3 = s[0], s[1], s[2], s[3]
    result = (_rotl32((s1 * 5) & _M32, 7) * 9) & _M32
    t = (s1 << 9) & _M32
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = _rotl32(s3, 11)
    s[0], s[1], s[2], s[3] = s0, s1, s2, s3
    return result


@_jit
def rng_uniform(s):
    """Uniform in [0, 1) with 53 random bits."""
    a = rng_next32(s) >> 5
    b = rng_next32(s) >> 6
    return (a * 67108864.0 + b) / 9007199254740992.0


@_jit
def rng_normal(s):
    """A standard normal sample (Box-Muller, one of the pair)."""
    u1 = 1.0 - rng_uniform(s)                    # (0, 1]
    u2 = rng_uniform(s)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


# ----------------------------------------------------------------------------- current
@_jit
def current_begin_step(cur, rng, dt):
    """The current over the coming plant step: keeps V (now) and sets its rate to
    (V_next - V) / dt, drawing V_next of the first-order Gauss-Markov process
    V_dot = -(V - mean) / T + white noise, discretized exactly (stationary standard
    deviation sigma); a constant current (T = 0) has rate 0."""
    tc = cur[CUR_TAU]
    if tc <= 0.0:
        for i in range(3):
            cur[CUR_VDOT + i] = 0.0
            cur[CUR_NEXT + i] = cur[CUR_V + i]
        return
    a = math.exp(-dt / tc)
    sd = cur[CUR_SIGMA] * math.sqrt(1.0 - a * a)
    for i in range(3):
        m = cur[CUR_MEAN + i]
        nxt = m + a * (cur[CUR_V + i] - m) + sd * rng_normal(rng)
        cur[CUR_NEXT + i] = nxt
        cur[CUR_VDOT + i] = (nxt - cur[CUR_V + i]) / dt


@_jit
def current_end_step(cur):
    for i in range(3):
        cur[CUR_V + i] = cur[CUR_NEXT + i]


# ----------------------------------------------------------------------------- sensors
@_jit
def sense(sn, rng, eta, eta_dot, nu4, s_eta, s_eta_dot, s_nu4):
    """What the controller receives: eta + noise + bias (x, y, z, psi), nu4 + noise + bias
    (u, v, w, r), and eta_dot moved by the same body-velocity error rotated to the world
    by the true heading (so that eta_dot and nu4 stay one measurement)."""
    for i in range(4):
        s_eta[i] = eta[i] + sn[i] * rng_normal(rng) + sn[8 + i]
    for i in range(4):
        s_nu4[i] = nu4[i] + sn[4 + i] * rng_normal(rng) + sn[12 + i]
    c, s = math.cos(eta[3]), math.sin(eta[3])
    du, dv = s_nu4[0] - nu4[0], s_nu4[1] - nu4[1]
    s_eta_dot[0] = eta_dot[0] + (c * du - s * dv)
    s_eta_dot[1] = eta_dot[1] + (s * du + c * dv)
    s_eta_dot[2] = eta_dot[2] + (s_nu4[2] - nu4[2])
    s_eta_dot[3] = eta_dot[3] + (s_nu4[3] - nu4[3])


_NAV_ENTRIES = np.array(NAV_ENTRIES, dtype=np.int64)


@_jit
def navigate(nav, hist, k, s_eta, s_eta_dot, s_nu4):
    """What the controller receives at control step k when its channels come at their own
    rates and late (docs/model.md section 12): the measurement of step k (``s_*``, after
    :func:`sense`) joins the history, then each channel holds the measurement taken at the
    last of its update instants (multiples of its period P) that has arrived, j = P floor((k
    - L) / P) for a latency of L steps (the start's measurement, j = 0, until the first
    arrives). With every P = 1 and L = 0 it is the measurement of step k.

    With dead reckoning (nav[NAV_DR]) the position x, y and the depth z are the last fix
    (of step j) moved by the displacement dead-reckoned since step j: D(k) - D(j), where D
    sums, over every control period before k, the velocity the controller received then
    (the body u, v rotated by the received heading, and w) times the period. A fix resets
    the estimate to itself; with P = 1 and L = 0 the estimate is the measurement."""
    if nav[NAV_ON] == 0.0:
        return
    h = int(nav[NAV_H])
    row = hist[k % h]
    for i in range(4):
        row[i] = s_eta[i]
        row[4 + i] = s_eta_dot[i]
        row[8 + i] = s_nu4[i]
    dr = nav[NAV_DR] != 0.0
    if dr:
        for i in range(3):
            row[NAV_ROW_ACC + i] = nav[NAV_ACC + i]
    for c in range(5):
        period = int(nav[NAV_PERIOD + c])
        j = k - int(nav[NAV_LATENCY + c])
        j = (j // period) * period if j >= 0 else 0
        src = hist[j % h]
        for e in range(6):
            m = _NAV_ENTRIES[c, e]
            if m < 0:
                break
            if m < 4:
                s_eta[m] = src[m]
                if dr and m < 3:          # position x, y (channel 0) and depth z (1)
                    s_eta[m] += nav[NAV_ACC + m] - src[NAV_ROW_ACC + m]
            elif m < 8:
                s_eta_dot[m - 4] = src[m]
            else:
                s_nu4[m - 8] = src[m]
    if dr:                                # this period's step, as the controller sees it
        dt = nav[NAV_DT]
        c, s = math.cos(s_eta[3]), math.sin(s_eta[3])
        nav[NAV_ACC] += dt * (c * s_nu4[0] - s * s_nu4[1])
        nav[NAV_ACC + 1] += dt * (s * s_nu4[0] + c * s_nu4[1])
        nav[NAV_ACC + 2] += dt * s_nu4[2]


@_jit
def delay_command(nav, cmdq, k, tau, out):
    """out (4,): the command that reaches the actuators at control step k, the controller's
    command of step k - K for a command latency of K steps (zero before the first arrives);
    ``tau`` (step k's) joins the queue ``cmdq`` (K + 1, 4)."""
    n = cmdq.shape[0]
    K = int(nav[NAV_CMD])
    for i in range(4):
        cmdq[k % n, i] = tau[i]
    if k < K:
        for i in range(4):
            out[i] = 0.0
        return
    src = cmdq[(k - K) % n]
    for i in range(4):
        out[i] = src[i]


# ----------------------------------------------------------------------------- thrusters


@_jit
def thrusters_command(th, tau, rpy, p, q, wd, ctrl):
    """Thruster set-points ``ctrl`` for the body command tau = [X, Y, Z, N]: the allocation
    (armftc.engine.allocation) of [X, Y, Z, N], or, with the roll and pitch hold, of
    [X, Y, Z, K, M, N] with K = -kp roll - kd p and M = -kp pitch - kd q. Returns the scale
    s of the direction-preserving saturation (1: achieved). ``th``: the ThrusterArrays
    bundle (armftc.engine.layout)."""
    tp, Ba, lo, hi, normals, offsets, work = th.tp, th.Ba, th.lo, th.hi, th.normals, \
        th.offsets, th.work
    m = 4
    if tp[TP_ROWS] == 6.0:
        m = 6
        kp, kd = tp[TP_KP], tp[TP_KD]
        wd[0] = tau[0]
        wd[1] = tau[1]
        wd[2] = tau[2]
        wd[3] = -kp * rpy[0] - kd * p
        wd[4] = -kp * rpy[1] - kd * q
        wd[5] = tau[3]
    else:
        for i in range(4):
            wd[i] = tau[i]
    if tp[TP_AWARE] != 0.0 and tp[TP_MASK] != 0.0:
        # the fault-aware allocation: thrust u delivers diag(g) u + b, so allocate the
        # wrench less the offsets' over the columns scaled by the gains (thrusters_faults)
        ft = th.ft
        for k in range(m):
            acc = 0.0
            for i in range(Ba.shape[1]):
                acc += Ba[k, i] * ft[FT_B, i]
            wd[k] -= acc
        return allocate(th.Bw, lo, hi, normals, th.hw, wd[0:m], ctrl, work)
    return allocate(Ba, lo, hi, normals, offsets, wd[0:m], ctrl, work)


@_jit
def thrusters_faults(th, t):
    """Bring the thrusters' faults (armftc.vehicles.faults) to time t. A fault is active
    while t0 <= t < t1; when the active set changes: each thruster's gain and offset in
    force (rows FT_G, FT_B of the table: 1 and 0 when healthy), the MuJoCo model's actuator
    gain and bias (``gp``, ``bp``: MuJoCo's own actuator forces then carry the fault), and,
    for the fault-aware allocation, its matrix Bw = Ba diag(g) and the offsets hw of the
    attainable set of the faulted thrusters over the healthy set's facet normals (module
    armftc.vehicles.faults: its facets are among those hyperplanes)."""
    tp, ft = th.tp, th.ft
    if tp[TP_FAULTS] == 0.0:
        return
    n = ft.shape[1]
    mask = 0.0
    bit = 1.0
    for i in range(n):
        if ft[FT_T0, i] <= t and t < ft[FT_T1, i]:
            mask += bit
        bit += bit
    if mask == tp[TP_MASK]:
        return
    tp[TP_MASK] = mask
    gp, bp = th.gp, th.bp
    for i in range(n):
        on = ft[FT_T0, i] <= t and t < ft[FT_T1, i]
        g = ft[FT_GAIN, i] if on else 1.0
        b = ft[FT_OFFSET, i] if on else 0.0
        ft[FT_G, i] = g
        ft[FT_B, i] = b
        gp[i, 0] = ft[FT_GAIN0, i] * g
        bp[i, 0] = ft[FT_GAIN0, i] * b
    if tp[TP_AWARE] != 0.0:
        Ba, Bw, lo, hi, normals, hw = th.Ba, th.Bw, th.lo, th.hi, th.normals, th.hw
        m = Ba.shape[0]
        for k in range(m):
            for i in range(n):
                Bw[k, i] = Ba[k, i] * ft[FT_G, i]
        for f in range(normals.shape[0]):
            acc = 0.0
            for i in range(n):
                pi = 0.0
                for k in range(m):
                    pi += normals[f, k] * Bw[k, i]
                a = pi * lo[i]
                b = pi * hi[i]
                acc += a if a > b else b
            hw[f] = acc


@_jit
def thrusters_delivered(th, act, out):
    """out (n,): the thrusts the thrusters deliver, gain * act + offset (thrusters_faults),
    for the lagging thrusts ``act``."""
    ft = th.ft
    for i in range(act.shape[0]):
        out[i] = ft[FT_G, i] * act[i] + ft[FT_B, i]


@_jit
def thrusters_wrench(B6, act, out):
    """The body wrench [X, Y, Z, K, M, N] at the origin of thrusts ``act`` (n,)."""
    for k in range(6):
        acc = 0.0
        for i in range(act.shape[0]):
            acc += B6[k, i] * act[i]
        out[k] = acc


@_jit
def thrusters_lag(tp, ctrl, lo, hi, act, dt):
    """One step of the thrusters' first-order lag, as MuJoCo's ``filterexact`` dynamics
    integrates it (engine_forward.c): act += act_dot tau (1 - exp(-dt / tau)) with
    act_dot = (clamp(ctrl) - act) / tau."""
    tc = max(1e-15, tp[TP_TAU])
    e = 1.0 - math.exp(-dt / tc)
    for i in range(act.shape[0]):
        c = min(max(ctrl[i], lo[i]), hi[i])
        act[i] = act[i] + (c - act[i]) / tc * tc * e

__all__ = ["seed_state", "rng_next32", "rng_uniform", "rng_normal", "current_begin_step",
           "current_end_step", "sense", "thrusters_command", "thrusters_wrench",
           "thrusters_lag", "thrusters_faults", "thrusters_delivered", "navigate",
           "delay_command"]


# ----------------------------------------------------------------------------- plant steps


@_inline
def actuate(fx, tau, tau_max, rpy, p, q):
    """The actuator stage of a plant step. Ideal: tau_a = the clip of tau at tau_max, and
    the body force to apply (aux[8:12]) is tau_a. Thrusters: the set-points ``ctrl`` from
    the allocation of tau, the wrench ``ach`` (6,) of the thrusts ``act`` now, tau_a its
    [X, Y, Z, N]; aux[AUX_SCALE] the allocation's scale (thrusters only: the ideal
    actuator's saturation is |tau| > tau_max, which the statistics test themselves). ``fx``:
    the plant's Effects bundle (armftc.engine.layout)."""
    th_on, ctrl, act, ach, tau_a, aux = fx.th_on, fx.ctrl, fx.act, fx.ach, fx.tau_a, fx.aux
    phys = aux[8:12]
    if th_on:
        th = fx.th
        aux[AUX_SCALE] = thrusters_command(th, tau, rpy, p, q, aux[2:8], ctrl)
        if th.tp[TP_FAULTS] != 0.0:
            thrust = th.ft[FT_THRUST]
            thrusters_delivered(th, act, thrust)
            thrusters_wrench(th.B6, thrust, ach)
        else:
            thrusters_wrench(th.B6, act, ach)
        tau_a[0] = ach[0]
        tau_a[1] = ach[1]
        tau_a[2] = ach[2]
        tau_a[3] = ach[5]
    else:
        K.saturate(tau, tau_max, tau_a)
    for i in range(4):
        phys[i] = tau_a[i]


@_inline
def mj_step_full(mj, t, tau, tau_max, tau_u, dt, fx):
    """One step, from time t, of the MuJoCo plant ``mj`` (the Mujoco bundle of
    armftc.engine.layout) with its effects ``fx`` (MujocoPlant.effects): the thruster faults
    at t, the actuator stage (thrust set-points into ``ctrl`` = data.ctrl, whose lag MuJoCo
    integrates), the current over the step, then ``mj_plant_step``. Returns its status."""
    body, xmat, wsv, env = mj[2], mj[9], mj[13], mj[14][0]
    cur, rng, th_on, th, ctrl, act, ach, tau_a, aux = fx
    rpy = aux[12:15]
    if th_on:
        thrusters_faults(th, t)
    if th_on and th.tp[TP_ROWS] == 6.0:              # the roll and pitch hold reads them
        R = xmat[body]
        rpy[0] = K.roll_of(R)
        rpy[1] = K.pitch_of(R)
    nu6 = K.mj_nu6(wsv)
    actuate(fx, tau, tau_max, rpy, nu6[3], nu6[4])
    phys = aux[8:12]
    if th_on:
        for i in range(4):
            phys[i] = 0.0                         # the thrust comes through the actuators
    current_begin_step(cur, rng, dt)
    for i in range(6):
        env[i] = cur[i]
    st = K.mj_plant_step(mj, phys, tau_u)
    current_end_step(cur)
    return st


@_jit
def simplified_step_full(t, h, eta, q, tau, tau_max, mp, dist_kind, dist_p, tau_u_out, ws, fx):
    """One step of the 4-DOF plant with its effects ``fx`` (SimplifiedPlant.effects): the
    actuator stage, the current over the step, the RK4 step under the applied force, and
    the thrusters' lag (as MuJoCo's filterexact)."""
    cur, rng, th_on, th, ctrl, act, ach, tau_a, aux = fx
    rpy = aux[12:15]
    rpy[0] = 0.0
    rpy[1] = 0.0
    rpy[2] = eta[3]
    if th_on:
        thrusters_faults(th, t)
    actuate(fx, tau, tau_max, rpy, 0.0, 0.0)
    current_begin_step(cur, rng, h)
    K.simplified_step(t, h, eta, q, aux[8:12], mp, dist_kind, dist_p, tau_u_out, ws, cur)
    if th_on:
        thrusters_lag(th.tp, ctrl, th.lo, th.hi, act, h)
    current_end_step(cur)
