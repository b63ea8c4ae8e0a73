"""The closed loop of one vehicle as one compiled kernel (``closed_loop``), over a span of
control steps, with the kernels of :mod:`armftc.engine.kernels`.

Per control step k (t_k = t0 + k control_dt), as :func:`armftc.simulate` does in Python:
read the plant's state, sample the reference, call the control law, keep row k if
k % decimation == 0, step the plant ``substeps`` times under the saturated command (the
disturbance evaluated at the start of each plant step, or at every RK4 stage on the 4-DOF
model), keep the applied force and the disturbance, and update the online statistics (at
the full rate, whatever the decimation).

Row columns (:func:`columns`): t, eta(4), eta_dot(4), eta_d(4), eta_d_dot(4), e(4), tau_cmd(4),
tau_applied(4), tau_disturbance(4), position(3), quat(4), rpy(3), nu(nnu), then the
controller's telemetry, the slices of its state its ``telemetry_layout`` names (ARM-FTC:
s(4), phi_hat(32), integral(4); RISE: s(4), integral(4)).

Online statistics ``acc`` (``ACC_*``): per-axis sums of e^2 over the run and over its
second half, max |e|, saturated steps, sum of tau_applied^2, max |roll| and |pitch|, the last
row with ||s|| above the reaching threshold, whether every ||s|| was finite, and the first
row whose |roll| or |pitch| exceeds the capsize limit (with both angles there).

Status codes (``armftc.engine.layout.STATUS``): 0 ran the span, 1 MuJoCo warning, 2 coupled mass matrix not
positive definite, 3 non-finite state after a plant step, 4 non-finite command, 5 time went
backwards in the controller.
"""

from __future__ import annotations

import math

import numpy as np

from armftc.engine import effects as E
from armftc.engine import kernels as K
from armftc.engine._base import _jit, _njit_norc
from armftc.engine.packed import vehicle

import numba as nb

from armftc.engine.layout import (  # noqa: F401  (the ACC_*, X_* names: loop.* for callers)
    ACC_CAPSIZE_ROW, ACC_CAPSIZE_RP, ACC_EFFORT, ACC_LAST_ABOVE, ACC_MAX_E, ACC_MAX_RP,
    ACC_S_FINITE, ACC_SAT, ACC_SIZE, ACC_SUM_E2, ACC_TAIL_E2, BUF_LAW_CODE, BUF_SIZE, BUF_TAU,
    C_NU, DIST_NONE, PLANT_MUJOCO, R_E, R_ETA, R_ETA_D, R_ETA_D_DOT, R_ETA_DOT, R_POS, R_QUAT,
    R_RPY, R_T, R_TAU, R_TAU_A, R_TAU_D, ROW_FIXED, ST_NONFINITE_COMMAND, ST_NONFINITE_STATE,
    ST_OK, ST_TIME_BACKWARDS, X_CURRENT, X_SCALE, X_SEEN, X_SETPOINT, X_SIZE, X_THRUST,
    X_WRENCH, FT_THRUST, NAV_CMD, NAV_DR, NAV_DT, NAV_ROW, NAV_SIZE, TP_FAULTS, Mujoco,
    Simplified)

#: the per-step pieces of the closed loop, inlined into it (numba's IR inliner) so that the
#: loop compiles to one function, as fast as it was before it was cut for the lockstep engine
_inline = nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")

#: prefix of the telemetry columns' names
TEL = "telemetry/"


#: prefix of the extra columns' names (thrusters, current, what the controller saw)
EXT = "extra/"
_EXTRA_KEYS = ("thrust", "thrust_setpoint", "wrench", "allocation_scale", "current",
               "seen_eta")


def columns(nnu: int, telemetry: dict, extras: dict | None = None) -> dict[str, slice]:
    """Column slices of a row for a plant with ``nnu`` body velocities and a controller
    whose telemetry layout is ``telemetry`` (name -> (start, stop) of its state), then the
    ``extras`` (name -> width, :func:`extra_widths`)."""
    out, c = {}, 0
    for name, width in ROW_FIXED + (("nu", nnu),) + tuple((TEL + k, b - a) for k, (a, b)
                                                       in telemetry.items()) + tuple(
            (EXT + k, w) for k, w in (extras or {}).items()):
        out[name] = slice(c, c + width)
        c += width
    return out


def extra_offsets(cols: dict) -> np.ndarray:
    """``c_ext`` of closed_loop: where each extra series starts (-1: absent)."""
    out = np.full(X_SIZE, -1, dtype=np.int64)
    for i, key in enumerate(_EXTRA_KEYS):
        if EXT + key in cols:
            out[i] = cols[EXT + key].start
    return out


def telemetry_index(telemetry: dict) -> np.ndarray:
    """The state indices the loop copies into a row's telemetry columns, in order."""
    idx = [i for a, b in telemetry.values() for i in range(a, b)]
    return np.array(idx, dtype=np.int64)


def new_acc() -> np.ndarray:
    acc = np.zeros(ACC_SIZE)
    acc[ACC_LAST_ABOVE] = -1.0
    acc[ACC_S_FINITE] = 1.0
    acc[ACC_CAPSIZE_ROW] = -1.0
    return acc


@_jit
def _finite(x):
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


@_jit
def accumulate(acc, k, tail0, eta_d, eta, tau, tau_max, s, rpy, limits, th_on, scale):
    """Online statistics of control step k (module docstring), before the plant moves;
    ``limits`` = (reach threshold, capsize angle in rad). Saturated: |tau_i| > tau_max_i
    with the ideal actuator; with thrusters (``th_on``), every commanded axis when the
    allocation scaled the command down (``scale`` < 1)."""
    reach_threshold, capsize_rad = limits
    ss = 0.0
    for i in range(4):
        e = eta_d[i] - eta[i]
        acc[ACC_SUM_E2 + i] += e * e
        if k >= tail0:
            acc[ACC_TAIL_E2 + i] += e * e
        if abs(e) > acc[ACC_MAX_E + i]:
            acc[ACC_MAX_E + i] = abs(e)
        if (scale < 1.0 and tau[i] != 0.0) if th_on else abs(tau[i]) > tau_max[i]:
            acc[ACC_SAT + i] += 1.0
        ss += s[i] * s[i]
    s_norm = math.sqrt(ss)
    if not math.isfinite(s_norm):
        acc[ACC_S_FINITE] = 0.0
    elif s_norm > reach_threshold:
        acc[ACC_LAST_ABOVE] = k
    ar, ap = abs(rpy[0]), abs(rpy[1])
    if ar > acc[ACC_MAX_RP]:
        acc[ACC_MAX_RP] = ar
    if ap > acc[ACC_MAX_RP + 1]:
        acc[ACC_MAX_RP + 1] = ap
    if acc[ACC_CAPSIZE_ROW] < 0 and (ar > capsize_rad or ap > capsize_rad):
        acc[ACC_CAPSIZE_ROW] = k
        acc[ACC_CAPSIZE_RP] = ar
        acc[ACC_CAPSIZE_RP + 1] = ap


@_jit
def accumulate_effort(acc, tau_applied):
    """Sum of tau_applied^2 of one control step (times control_dt: the control effort)."""
    for i in range(4):
        acc[ACC_EFFORT + i] += tau_applied[i] * tau_applied[i]


@_jit
def _put(row, c, src, n):
    """row[c:c + n] = src[:n] when the column exists (c >= 0)."""
    if c >= 0:
        for i in range(n):
            row[c + i] = src[i]


@_inline
def views(buf):
    """The closed loop's named pieces of its scratch ``buf``, made once per run: eta,
    eta_dot, nu4, rpy (the read-out), the reference and its derivatives, the command, the
    applied force and the disturbance (from BUF_TAU), a sub-step's read-out, NaN s, and
    what the law sees under sensor noise."""
    return (buf[0:4], buf[4:8], buf[8:12], buf[12:16], buf[16:20], buf[20:24], buf[24:28],
            buf[BUF_TAU:BUF_TAU + 4], buf[BUF_TAU + 4:BUF_TAU + 8],
            buf[BUF_TAU + 8:BUF_TAU + 12], buf[40:44], buf[44:48], buf[48:52], buf[52:56],
            buf[56:60], buf[64:68], buf[68:72], buf[72:76], buf[76:80])


@_inline
def observe(k, span, plant, sig, bv):
    """The read-out of control step k into ``buf``, before the law: the pose, its rate, the
    body velocity and roll-pitch-yaw (buf[0:16]), the reference and its two derivatives
    (buf[16:28]) and, with sensor noise, what the law sees (buf[64:76]). Returns t_k."""
    t = span.t0 + k * span.control_dt
    plant_kind, simp, mj, fx, tau_max = plant
    sstate = simp.state
    body, nv, xpos, xmat, xquat, ws = mj.body, mj.nv, mj.xpos, mj.xmat, mj.xquat, mj.ws
    ref_kind, ref_p, dist_kind, dist_p, noise_on, sn, sn_rng, nav, hist, cmdq = sig
    eta, eta_dot, nu4, rpy, r_eta, r_dot, r_ddot = bv[0], bv[1], bv[2], bv[3], bv[4], bv[5], \
        bv[6]
    if plant_kind == PLANT_MUJOCO:
        K.mj_readout(body, nv == 6, xpos, xmat, xquat, ws, nv, eta, eta_dot, nu4, rpy)
    else:
        for i in range(4):
            eta[i] = sstate[i]
        K.simplified_readout(sstate[0:4], sstate[4:8], eta_dot, nu4)
        rpy[0] = 0.0
        rpy[1] = 0.0
        rpy[2] = eta[3]
    K.reference(ref_kind, t, ref_p, r_eta, r_dot, r_ddot)
    if noise_on:
        E.sense(sn, sn_rng, eta, eta_dot, nu4, bv[15], bv[16], bv[17])
        E.navigate(nav, hist, k, bv[15], bv[16], bv[17])
    return t


@_inline
def seen(bv, noise_on):
    """(eta, eta_dot, nu4) the law sees after :func:`observe` (``bv``: :func:`views`): the
    true ones, or the noisy ones with sensor noise."""
    if noise_on:
        return bv[15], bv[16], bv[17]
    return bv[0], bv[1], bv[2]


@_inline
def advance(k, t, span, plant, la, sig, out, bv):
    """Control step k after :func:`observe` and the command (buf[BUF_TAU:BUF_TAU + 4]):
    row k (when kept), the plant over one control period, the statistics. Returns a status
    (armftc.engine.layout.STATUS)."""
    n_rows, decimation, substeps, dt, steps = span.n_rows, span.decimation, span.substeps, \
        span.dt, span.steps
    plant_kind, simp, mj, fx, tau_max = plant
    sstate, mp, sws = simp
    ma, da, body, nv, qvel, qfrc_applied, qfrc_passive, qfrc_bias, xpos, xmat, xquat, \
        warning, hp, ws, mjx = mj
    lp, cs, tel_idx, s_lo = la
    ref_kind, ref_p, dist_kind, dist_p, noise_on, sn, sn_rng, nav, hist, cmdq = sig
    c_ext, reach_threshold, capsize_rad, rows, row0, acc, buf = out
    eta, eta_dot, rpy, r_eta, r_dot = bv[0], bv[1], bv[3], bv[4], bv[5]
    tau, tau_a, tau_u = bv[7], bv[8], bv[9]
    s_eta, s_eta_dot, s_nu4, s_rpy, no_s, m_eta = bv[10], bv[11], bv[12], bv[13], bv[14], \
        bv[15]
    nnu = 6 if (plant_kind == PLANT_MUJOCO and nv == 6) else 4
    tail0 = n_rows // 2
    limits = (reach_threshold, capsize_rad)
    tel_s = C_NU + nnu
    th_on = fx.th_on
    act, ctrl, ach, fx_tau_a, aux, cur = fx.act, fx.ctrl, fx.ach, fx.tau_a, fx.aux, fx.cur
    keep = k % decimation == 0
    j = k // decimation
    if keep:
        row = rows[j - row0]
        row[R_T] = t
        for i in range(4):
            row[R_ETA + i] = eta[i]
            row[R_ETA_DOT + i] = eta_dot[i]
            row[R_ETA_D + i] = r_eta[i]
            row[R_ETA_D_DOT + i] = r_dot[i]
            row[R_E + i] = r_eta[i] - eta[i]
            row[R_TAU + i] = tau[i]
        if plant_kind == PLANT_MUJOCO:
            for i in range(3):
                row[R_POS + i] = xpos[body, i]
            for i in range(4):
                row[R_QUAT + i] = xquat[body, i]
            nu6 = K.mj_nu6(ws)
            if nnu == 6:
                for i in range(6):
                    row[C_NU + i] = nu6[i]
            else:
                row[C_NU] = nu6[0]
                row[C_NU + 1] = nu6[1]
                row[C_NU + 2] = nu6[2]
                row[C_NU + 3] = nu6[5]
        else:
            for i in range(3):
                row[R_POS + i] = eta[i]
            row[R_QUAT] = math.cos(0.5 * eta[3])
            row[R_QUAT + 1] = 0.0
            row[R_QUAT + 2] = 0.0
            row[R_QUAT + 3] = math.sin(0.5 * eta[3])
            for i in range(4):
                row[C_NU + i] = sstate[4 + i]
        for i in range(3):
            row[R_RPY + i] = rpy[i]
        for i in range(tel_idx.shape[0]):
            row[tel_s + i] = cs[tel_idx[i]]
        if th_on and fx.th.tp[TP_FAULTS] != 0.0:           # the thrust delivered at t_k
            E.thrusters_faults(fx.th, steps[0] * dt)
            thrust = fx.th.ft[FT_THRUST]
            E.thrusters_delivered(fx.th, act, thrust)
            _put(row, c_ext[X_THRUST], thrust, act.shape[0])
        else:
            _put(row, c_ext[X_THRUST], act, act.shape[0])  # the thrust at t_k
        _put(row, c_ext[X_CURRENT], cur, 3)
        _put(row, c_ext[X_SEEN], m_eta, 4)
    # the plant over one control period
    if not _finite(tau):
        return ST_NONFINITE_COMMAND
    cmd = tau                                 # what reaches the actuators
    if nav[NAV_CMD] > 0.0:
        cmd = bv[18]
        E.delay_command(nav, cmdq, k, tau, cmd)
    for sub in range(substeps):
        tp = steps[0] * dt
        if plant_kind == PLANT_MUJOCO:
            # the disturbance sees the pose at the start of each plant step: the
            # control step's read-out for the first one, a new read-out after that
            if sub > 0 and dist_kind != DIST_NONE:
                K.mj_readout(body, nnu == 6, xpos, xmat, xquat, ws, nv, s_eta, s_eta_dot,
                             s_nu4, s_rpy)
            K.disturbance(dist_kind, tp, eta if sub == 0 else s_eta, dist_p, tau_u)
            st = E.mj_step_full(mj, tp, cmd, tau_max, tau_u, dt, fx)
            steps[0] += 1
            if st != 0:
                for i in range(4):
                    tau_a[i] = fx_tau_a[i]
                return st
            if not (_finite(xpos[body]) and _finite(K.mj_nu6(ws))
                    and math.isfinite(K.mj_yaw(ws))):
                for i in range(4):
                    tau_a[i] = fx_tau_a[i]
                return ST_NONFINITE_STATE
        else:
            E.simplified_step_full(tp, dt, sstate[0:4], sstate[4:8], cmd, tau_max, mp,
                                   dist_kind, dist_p, tau_u, sws, fx)
            steps[0] += 1
            if not _finite(sstate):
                for i in range(4):
                    tau_a[i] = fx_tau_a[i]
                return ST_NONFINITE_STATE
    for i in range(4):
        tau_a[i] = fx_tau_a[i]
    # row k is complete: its statistics count
    sv = cs[s_lo:s_lo + 4] if s_lo >= 0 else no_s
    accumulate(acc, k, tail0, r_eta, eta, cmd, tau_max, sv, rpy, limits, th_on, aux[0])
    accumulate_effort(acc, tau_a)
    if keep:
        row = rows[j - row0]
        for i in range(4):
            row[R_TAU_A + i] = tau_a[i]
            row[R_TAU_D + i] = tau_u[i]
        _put(row, c_ext[X_SETPOINT], ctrl, ctrl.shape[0])
        _put(row, c_ext[X_WRENCH], ach, 6)
        _put(row, c_ext[X_SCALE], aux, 1)
    return ST_OK


@_njit_norc
def closed_loop(span, plant, law, la, sig, out):
    """Run control steps span.k0 .. span.k1 - 1 of one vehicle (module docstring) with the
    compiled control ``law``: :func:`observe`, the law, :func:`advance`, step by step; the
    arguments are the bundles of :mod:`armftc.engine.layout` (Span, PlantArgs, LawArgs,
    Signals, Outputs). Returns (status, k): k is the first control step not finished (k1
    when the span ran), status as in armftc.engine.layout.STATUS."""
    tau_max = plant.tau_max
    lp, cs = la.params, la.state
    buf = out.buf
    bv = views(buf)
    bv[14][:] = np.nan
    eta, eta_dot, nu4 = seen(bv, sig.noise_on)
    r_eta, r_dot, r_ddot, tau = bv[4], bv[5], bv[6], bv[7]
    for k in range(span.k0, span.k1):
        t = observe(k, span, plant, sig, bv)
        bad = law(t, eta, eta_dot, nu4, r_eta, r_dot, r_ddot, tau_max, lp, cs, tau)
        if bad:
            buf[BUF_LAW_CODE] = bad
            return ST_TIME_BACKWARDS, k
        st = advance(k, t, span, plant, la, sig, out, bv)
        if st != ST_OK:
            return st, k
    return ST_OK, span.k1


# The loop as simulate runs it: the vehicle's bundle rebuilt from row 0 of the packed
# tables ``vs`` (armftc.engine.packed), whose arrays carry no reference count. Handed over
# as numba arrays, each of the bundle's 63 arrays is reference-counted on the way into
# every kernel that takes it, an atomic operation; the placeholder arrays every plant
# shares (the 4-DOF plant's on a MuJoCo plant, no navigation, ...) are counted by every
# thread of a batch at once, so that their counters' cache lines bounce between the
# cores: a quarter of a batch's time went there, and two threads ran 1.1 times one.

#: closed_loop with numba's reference counting, for a user's compiled law: numba compiles
#: a law handed to a kernel under that kernel's options, and a law that allocates (an
#: ``np.empty`` scratch) does not compile without NRT. armftc's own laws allocate nothing
#: and run in the NRT-free closed_loop.
closed_loop_user = nb.njit(nogil=True, error_model="numpy")(closed_loop.py_func)


@nb.njit(nogil=True, error_model="numpy")
def closed_loop_packed(vs, law):
    """:func:`closed_loop` (``closed_loop_user``) of the vehicle in row 0 of ``vs`` with a
    user's compiled ``law``."""
    v = vehicle(vs, 0)
    return closed_loop_user(v.span, v.plant, law, v.la, v.sig, v.out)


# The loop of each of armftc's own laws, fixed: module-level kernels that numba caches on
# disk. A law passed as an argument (a user's compiled controller) makes the loop's
# signature hold a function type, which numba's cache cannot key on: that loop compiles in
# every process.
@_jit
def closed_loop_armftc(vs):
    v = vehicle(vs, 0)
    return closed_loop(v.span, v.plant, K.armftc_law, v.la, v.sig, v.out)


@_jit
def closed_loop_rise(vs):
    v = vehicle(vs, 0)
    return closed_loop(v.span, v.plant, K.rise_law, v.la, v.sig, v.out)


#: the cached loop of each built-in law
BUILTIN_LOOPS = {K.armftc_law: closed_loop_armftc, K.rise_law: closed_loop_rise}


# ----------------------------------------------------------------------------- placeholders
_NONE1 = np.zeros(1)
_NONE2 = np.zeros((1, 1))
_NONE_I = np.zeros(2, dtype=np.int32)[::2]   # strided, like MjData.warning.number
_NONE_WS = K.mj_workspace(1)
_NONE_MJX = (np.zeros(K.ENV_SIZE), np.zeros((1, 6)), np.zeros((1, 3)), np.zeros(1))
#: what a plant that is not the 4-DOF model passes for its arrays
NO_SIMPLIFIED = Simplified(_NONE1, _NONE1, _NONE1)
#: what a plant that is not a MuJoCo one passes for MuJoCo's model, data and views
NO_MUJOCO = Mujoco(0, 0, 0, 4, _NONE1, _NONE1, _NONE1, _NONE1, _NONE2, _NONE2, _NONE2,
                   _NONE_I, _NONE1, _NONE_WS, _NONE_MJX)
#: the noise arguments of a run without sensor noise
NO_NOISE = (False, np.zeros(E.SN_SIZE), np.zeros(4, dtype=np.int64))


def navigation_arrays(periods=(1,) * 5, latencies=(0,) * 5, command_latency: int = 0, *,
                      dead_reckoning: bool = False, control_dt: float = 0.0):
    """(nav, hist, cmdq) of :func:`armftc.engine.effects.navigate` and ``delay_command``:
    each channel's update period and latency in control steps, the command latency K, and
    whether position and depth are dead-reckoned between fixes (at ``control_dt`` s)."""
    nav = np.zeros(NAV_SIZE)
    nav[0:5] = periods
    nav[5:10] = latencies
    h = max(int(p) + int(lat) for p, lat in zip(periods, latencies))
    nav[10] = h
    nav[11] = 1.0 if any(int(p) != 1 or int(lat) != 0 for p, lat in zip(periods, latencies)) \
        else 0.0
    nav[NAV_CMD] = int(command_latency)
    if dead_reckoning:
        if not control_dt > 0.0:
            raise ValueError(f"dead reckoning needs the control period > 0, got {control_dt!r}")
        nav[NAV_DR] = 1.0
        nav[NAV_DT] = float(control_dt)
    return nav, np.zeros((h, NAV_ROW)), np.zeros((int(command_latency) + 1, 4))


#: the navigation arguments of a run whose controller sees every step at once
NO_NAV = navigation_arrays()
