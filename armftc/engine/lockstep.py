"""N vehicles in lockstep: the closed loop of :mod:`armftc.engine.loop` cut at the control
law, so that a controller outside the engine (NumPy, PyTorch, a policy) computes the
commands of all N vehicles at once, once per control period. The vehicles ``vs`` are the
rows of the tables of :mod:`armftc.engine.packed`.

Per control period, for the vehicles ``lo .. hi - 1`` whose ``active`` flag is set, each at
its own control step ``ks[i]`` (a vehicle reset in the middle of the others' runs starts
again at 0):

* :func:`observe_many` (or :func:`observe_many_armftc`, :func:`observe_many_rise`, which
  also run the vehicle's own compiled law, for a controller that corrects it) is
  :func:`armftc.engine.loop.observe` of each vehicle, its read-out copied into row i of
  ``obs`` (layout ``O_*``);
* the caller computes the commands ``tau`` (N, 4);
* :func:`advance_many` is :func:`armftc.engine.loop.advance` of each vehicle under
  ``tau[i]``: its row, its plant over one control period, its statistics; its status goes
  to ``status[i]``.

These are the functions ``closed_loop`` calls, in the same order, so that a vehicle flies
here exactly what ``simulate`` flies with the same commands, bit for bit. Each vehicle is a
:data:`armftc.engine.layout.Vehicle` bundle, rebuilt from its row of the tables
(:func:`armftc.engine.packed.vehicle`: no reference counting); a thread takes a slice of
the rows (the kernels release the GIL).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from armftc.engine import kernels as K
from armftc.engine._base import _jit, _jit_norc, _njit_norc
from armftc.engine.layout import BUF_LAW_CODE, BUF_TAU, PLANT_MUJOCO, ST_TIME_BACKWARDS
from armftc.engine.loop import advance, observe, seen, views
from armftc.engine.packed import vehicle

#: columns of a row of ``obs``: what the controller sees (with sensor noise: the noisy
#: pose, pose rate and body velocity; else the true ones), the true pose, pose rate and
#: 4-DOF body velocity, roll-pitch-yaw, the 6-DOF body velocity [u v w p q r] (the 4-DOF
#: plants: p = q = 0), the reference and its two derivatives
(O_SEEN_ETA, O_SEEN_ETA_DOT, O_SEEN_NU, O_ETA, O_ETA_DOT, O_NU4, O_RPY, O_NU6, O_REF,
 O_REF_DOT, O_REF_DDOT, OBS_SIZE) = 0, 4, 8, 12, 16, 20, 24, 27, 33, 37, 41, 45


@_jit_norc
def _write_obs(v, bv, o):
    buf = v.out.buf
    se, sd, sn = seen(bv, v.sig.noise_on)
    for i in range(4):
        o[O_SEEN_ETA + i] = se[i]
        o[O_SEEN_ETA_DOT + i] = sd[i]
        o[O_SEEN_NU + i] = sn[i]
        o[O_ETA + i] = buf[i]
        o[O_ETA_DOT + i] = buf[4 + i]
        o[O_NU4 + i] = buf[8 + i]
        o[O_REF + i] = buf[16 + i]
        o[O_REF_DOT + i] = buf[20 + i]
        o[O_REF_DDOT + i] = buf[24 + i]
    for i in range(3):
        o[O_RPY + i] = buf[12 + i]
    if v.plant.kind == PLANT_MUJOCO:
        nu6 = K.mj_nu6(v.plant.mujoco.ws)
        for i in range(6):
            o[O_NU6 + i] = nu6[i]
        if v.plant.mujoco.nv != 6:
            o[O_NU6 + 3] = 0.0
            o[O_NU6 + 4] = 0.0
    else:
        q = v.plant.simplified.state
        o[O_NU6] = q[4]
        o[O_NU6 + 1] = q[5]
        o[O_NU6 + 2] = q[6]
        o[O_NU6 + 3] = 0.0
        o[O_NU6 + 4] = 0.0
        o[O_NU6 + 5] = q[7]


# Each kernel below rebuilds vehicle i from the packed tables (armftc.engine.packed: arrays
# made from addresses, which needs numba's reference counting, NRT) and hands it to a
# per-vehicle function compiled without it (_jit_norc), into which observe and advance are
# inlined: compiled with NRT, every view they take would call NRT_incref and NRT_decref.
@_jit_norc
def _observe_v(v, k, o):
    bv = views(v.out.buf)
    observe(k, v.span, v.plant, v.sig, bv)
    _write_obs(v, bv, o)


@_jit
def observe_many(vs, lo, hi, ks, active, obs):
    """The read-out of control step ks[i] of vehicles lo .. hi - 1 (the active ones) into
    ``obs`` (N, OBS_SIZE)."""
    for i in range(lo, hi):
        if active[i]:
            _observe_v(vehicle(vs, i), ks[i], obs[i])


@_njit_norc
def _observe_law_v(v, k, o, tau0, law):
    buf = v.out.buf
    bv = views(buf)
    t = observe(k, v.span, v.plant, v.sig, bv)
    _write_obs(v, bv, o)
    eta, eta_dot, nu4 = seen(bv, v.sig.noise_on)
    tau = bv[7]
    bad = law(t, eta, eta_dot, nu4, bv[4], bv[5], bv[6], v.plant.tau_max,
              v.la.params, v.la.state, tau)
    if bad:
        buf[BUF_LAW_CODE] = bad
    for a in range(4):
        tau0[a] = tau[a]
    return bad


@nb.njit(nogil=True, error_model="numpy")
def observe_many_law(vs, lo, hi, ks, active, obs, tau0, code, law):
    """:func:`observe_many`, then each vehicle's compiled ``law`` on what it sees, its
    command in ``tau0[i]`` and its return code in ``code[i]`` (0: ok)."""
    for i in range(lo, hi):
        if active[i]:
            code[i] = _observe_law_v(vehicle(vs, i), ks[i], obs[i], tau0[i], law)


@_jit
def observe_many_armftc(vs, lo, hi, ks, active, obs, tau0, code):
    observe_many_law(vs, lo, hi, ks, active, obs, tau0, code, K.armftc_law)


@_jit
def observe_many_rise(vs, lo, hi, ks, active, obs, tau0, code):
    observe_many_law(vs, lo, hi, ks, active, obs, tau0, code, K.rise_law)


@_jit_norc
def _advance_v(v, k, tau):
    buf = v.out.buf
    for a in range(4):
        buf[BUF_TAU + a] = tau[a]
    t = v.span.t0 + k * v.span.control_dt
    bv = views(buf)
    bv[14][:] = np.nan
    return advance(k, t, v.span, v.plant, v.la, v.sig, v.out, bv)


@_jit
def advance_many(vs, lo, hi, ks, active, tau, status):
    """Control step ks[i] of vehicles lo .. hi - 1 (the active ones) under ``tau[i]``
    (N, 4), after :func:`observe_many`: each one's status (armftc.engine.layout.STATUS) in
    ``status[i]``; ks[i] goes on by one where it is 0."""
    for i in range(lo, hi):
        if active[i]:
            k = ks[i]
            st = _advance_v(vehicle(vs, i), k, tau[i])
            status[i] = st
            if st == 0:
                ks[i] = k + 1


@_jit_norc
def _hold_v(v, k, tau, o):
    buf = v.out.buf
    bv = views(buf)
    bv[14][:] = np.nan
    for a in range(4):
        buf[BUF_TAU + a] = tau[a]
    st = advance(k, v.span.t0 + k * v.span.control_dt, v.span, v.plant, v.la, v.sig,
                 v.out, bv)
    if st == 0:
        observe(k + 1, v.span, v.plant, v.sig, bv)
        _write_obs(v, bv, o)
    return st


@_jit
def hold_many(vs, lo, hi, ks, active, tau, obs, status):
    """One control period of vehicles lo .. hi - 1 (the active ones) under ``tau[i]``, then
    the read-out of the next step into ``obs``: :func:`advance_many` and
    :func:`observe_many` in one pass (a vector environment's step)."""
    for i in range(lo, hi):
        if active[i]:
            k = ks[i]
            st = _hold_v(vehicle(vs, i), k, tau[i], obs[i])
            status[i] = st
            if st == 0:
                ks[i] = k + 1


@_njit_norc
def _hold_law_v(v, k0, corr, n, o, law, kk):
    buf = v.out.buf
    bv = views(buf)
    bv[14][:] = np.nan
    eta, eta_dot, nu4 = seen(bv, v.sig.noise_on)
    tau = bv[7]
    st = 0
    k = k0
    for p in range(n):
        if k >= v.span.n_rows:
            break
        t = v.span.t0 + k * v.span.control_dt
        if p > 0:
            observe(k, v.span, v.plant, v.sig, bv)
        bad = law(t, eta, eta_dot, nu4, bv[4], bv[5], bv[6], v.plant.tau_max,
                  v.la.params, v.la.state, tau)
        if bad:
            buf[BUF_LAW_CODE] = bad
            st = ST_TIME_BACKWARDS
            break
        for a in range(4):
            tau[a] += corr[a]
        st = advance(k, t, v.span, v.plant, v.la, v.sig, v.out, bv)
        if st != 0:
            break
        k += 1
    kk[0] = k
    if st == 0:
        observe(k, v.span, v.plant, v.sig, bv)
        _write_obs(v, bv, o)
    return st


@nb.njit(nogil=True, error_model="numpy")
def hold_many_law(vs, lo, hi, ks, active, corr, n, obs, status, law):
    """``n`` control periods of vehicles lo .. hi - 1 (the active ones) with each one's
    compiled ``law`` plus the correction ``corr[i]`` (held), starting from the read-out
    already in the vehicle's scratch, then the read-out of the next step into ``obs``:
    observe, law, advance in closed_loop's order, so that a zero correction flies what
    simulate flies with the law. Stops a vehicle at its last control step (n_rows)."""
    for i in range(lo, hi):
        if not active[i]:
            continue
        status[i] = _hold_law_v(vehicle(vs, i), ks[i], corr[i], n, obs[i], law,
                                ks[i:i + 1])


@_jit
def hold_many_armftc(vs, lo, hi, ks, active, corr, n, obs, status):
    hold_many_law(vs, lo, hi, ks, active, corr, n, obs, status, K.armftc_law)


@_jit
def hold_many_rise(vs, lo, hi, ks, active, corr, n, obs, status):
    hold_many_law(vs, lo, hi, ks, active, corr, n, obs, status, K.rise_law)


#: the law-holding kernel of each built-in law (a vector environment's residual)
LAW_HOLDERS = {K.armftc_law: hold_many_armftc, K.rise_law: hold_many_rise}
#: the observing kernel of a built-in law a vector controller corrects (``residual``)
LAW_OBSERVERS = {K.armftc_law: observe_many_armftc, K.rise_law: observe_many_rise}
#: the status of a vehicle whose law said time went backwards
LAW_FAILED = ST_TIME_BACKWARDS
