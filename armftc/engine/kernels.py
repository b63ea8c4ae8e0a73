"""The compiled laws: the one implementation of every plant step, control law, reference and
disturbance of armftc.

Each function here is a numba kernel on plain float64 arrays. The Python classes
(:class:`~armftc.plants.MujocoPlant`, :class:`~armftc.plants.SimplifiedPlant`,
:class:`~armftc.controllers.ARMFTC`, :class:`~armftc.controllers.RISE`,
:class:`~armftc.references.Helix`, :class:`~armftc.disturbances.PaperDisturbance`) call them
one step at a time; the closed loop of :mod:`armftc.engine.loop` calls the same kernels
without returning to Python, for one vehicle (``simulate``) or for each vehicle of a batch.

The arithmetic follows the expressions of the docstrings of those classes term by term and
in the same order (docs/model.md), so that a change of one is a change of all.

Packed arrays (offsets in :mod:`armftc.engine.layout`):

* hydrodynamic parameters ``hp`` (20,): added mass (6), linear (6) and quadratic (6) drag,
  buoyancy B and the displaced mass B / g;
* MuJoCo plant workspace ``ws``: Jacobians, T, b, the coupled solve's buffers, the body
  velocity ``nu6``, the world velocity and the continuous yaw (:func:`mj_workspace_size`);
* ARM-FTC gains ``g`` and state ``cs``; RISE gains and state (``ARMFTC_*``, ``RISE_*``).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from armftc.engine import _capi

_jit = nb.njit(cache=True, nogil=True, error_model="numpy")
_TWO_PI = 2.0 * math.pi

mj_step1 = _capi.mj_step1
mj_step2 = _capi.mj_step2
mj_fwdActuation = _capi.mj_fwdActuation
mj_jac = _capi.mj_jac
mj_jacDot = _capi.mj_jacDot
mj_fullM = _capi.mj_fullM
mju_cholFactor = _capi.mju_cholFactor
mju_cholSolve = _capi.mju_cholSolve


# ----------------------------------------------------------------------------- references
@_jit
def helix(t, p, eta, eta_dot, eta_ddot):
    """The paper's helix (Helix): p = [radius, omega, climb_rate, yaw_rate]."""
    a, w = p[0], p[1]
    s, c = math.sin(w * t), math.cos(w * t)
    eta[0] = a * s
    eta[1] = a * c
    eta[2] = p[2] * t
    eta[3] = p[3] * t
    eta_dot[0] = a * w * c
    eta_dot[1] = -a * w * s
    eta_dot[2] = p[2]
    eta_dot[3] = p[3]
    eta_ddot[0] = -a * w * w * s
    eta_ddot[1] = -a * w * w * c
    eta_ddot[2] = 0.0
    eta_ddot[3] = 0.0


@_jit
def reference(kind, t, p, eta, eta_dot, eta_ddot):
    """kind 0: helix(p); kind 1: constant pose p[:4]."""
    if kind == 0:
        helix(t, p, eta, eta_dot, eta_ddot)
    else:
        for i in range(4):
            eta[i] = p[i]
            eta_dot[i] = 0.0
            eta_ddot[i] = 0.0


# ----------------------------------------------------------------------------- disturbances
@_jit
def paper_disturbance(t, eta, a, out):
    """tau_u = [a0 cos(100 t y), a1 sin(200 t), a2 sin(40 t x), a3 cos(0.1 psi)]."""
    out[0] = a[0] * math.cos(100.0 * t * eta[1])
    out[1] = a[1] * math.sin(200.0 * t)
    out[2] = a[2] * math.sin(40.0 * t * eta[0])
    out[3] = a[3] * math.cos(0.1 * eta[3])


@_jit
def disturbance(kind, t, eta, a, out):
    """kind 0: none (zeros); kind 1: the paper's, amplitudes a (4,)."""
    if kind == 1:
        paper_disturbance(t, eta, a, out)
    else:
        for i in range(4):
            out[i] = 0.0


# ----------------------------------------------------------------------------- kinematics
@_jit
def world_to_body(psi, v, out):
    """out = J(psi)^-1 v (4,)."""
    c, s = math.cos(psi), math.sin(psi)
    x, y = v[0], v[1]
    out[0] = c * x + s * y
    out[1] = -s * x + c * y
    out[2] = v[2]
    out[3] = v[3]


@_jit
def saturate(tau, tau_max, out):
    for i in range(4):
        v = tau[i]
        lim = tau_max[i]
        out[i] = -lim if v < -lim else (lim if v > lim else v)


# ----------------------------------------------------------------------------- 4-DOF model
@_jit
def model4_acceleration(m4, dlin, dquad, q, tau, tau_u, out):
    """q_dot = M^-1 (tau - tau_u - C(q) q - D q - d(q)) of the paper's 4-DOF model."""
    m11, m22 = m4[0], m4[1]
    u, v, r = q[0], q[1], q[3]
    cq0 = -m22 * r * v
    cq1 = m11 * r * u
    cq3 = (m22 - m11) * u * v
    for i in range(4):
        c = cq0 if i == 0 else (cq1 if i == 1 else (0.0 if i == 2 else cq3))
        d = dlin[i] * q[i] + dquad[i] * q[i] * abs(q[i])
        out[i] = (tau[i] - tau_u[i] - c - d) / m4[i]


@_jit
def _eta_dot4(psi, q, out):
    c, s = math.cos(psi), math.sin(psi)
    out[0] = c * q[0] - s * q[1]
    out[1] = s * q[0] + c * q[1]
    out[2] = q[2]
    out[3] = q[3]


@_jit
def model4_relative(m4, dl, dq, psi, q, vc, vcd, tau, tau_u, out, qr):
    """q_dot of the 4-DOF model in a current (Fossen's relative-velocity form):
    M q_r_dot + C(q_r) q_r + D q_r + d(q_r) = tau - tau_u with q_r = q - q_c, q_c =
    [R(psi)^T V_c; 0] the current in the body frame, and q_dot = q_r_dot + q_c_dot,
    q_c_dot = [r v_cy, -r v_cx, 0, 0] + [R(psi)^T V_c_dot; 0]. ``qr``: (4,) scratch."""
    c, s = math.cos(psi), math.sin(psi)
    vx = c * vc[0] + s * vc[1]
    vy = -s * vc[0] + c * vc[1]
    qr[0] = q[0] - vx
    qr[1] = q[1] - vy
    qr[2] = q[2] - vc[2]
    qr[3] = q[3]
    model4_acceleration(m4, dl, dq, qr, tau, tau_u, out)
    r = q[3]
    out[0] += r * vy + (c * vcd[0] + s * vcd[1])
    out[1] += -r * vx + (-s * vcd[0] + c * vcd[1])
    out[2] += vcd[2]


@_jit
def _current_at(cur, dt, out):
    """The world current dt into the step: V + V_dot dt (cur as in armftc.engine.effects)."""
    for i in range(3):
        out[i] = cur[i] + cur[3 + i] * dt


@_jit
def simplified_step(t, h, eta, q, tau, mp, dist_kind, dist_p, tau_u_out, ws, cur):
    """One RK4 step of the 4-DOF model (SimplifiedPlant) in place on eta, q (4,).

    mp (12,): m4, linear drag, quadratic drag. The disturbance is evaluated at every stage;
    tau_u_out gets its value at the first. ``cur``: the current of the step (world velocity
    (3) at its start and rate (3), armftc.engine.effects), linear over the step, seen at
    every stage (model4_relative). ws: (64,) scratch."""
    m4, dl, dq = mp[0:4], mp[4:8], mp[8:12]
    k1e, k1q, k2e, k2q = ws[0:4], ws[4:8], ws[8:12], ws[12:16]
    k3e, k3q, k4e, k4q = ws[16:20], ws[20:24], ws[24:28], ws[28:32]
    es, qs, tu = ws[32:36], ws[36:40], ws[40:44]
    vc, qr = ws[44:47], ws[48:52]
    vcd = cur[3:6]
    disturbance(dist_kind, t, eta, dist_p, tau_u_out)
    _eta_dot4(eta[3], q, k1e)
    _current_at(cur, 0.0, vc)
    model4_relative(m4, dl, dq, eta[3], q, vc, vcd, tau, tau_u_out, k1q, qr)
    for i in range(4):
        es[i] = eta[i] + h / 2 * k1e[i]
        qs[i] = q[i] + h / 2 * k1q[i]
    disturbance(dist_kind, t + h / 2, es, dist_p, tu)
    _eta_dot4(es[3], qs, k2e)
    _current_at(cur, h / 2, vc)
    model4_relative(m4, dl, dq, es[3], qs, vc, vcd, tau, tu, k2q, qr)
    for i in range(4):
        es[i] = eta[i] + h / 2 * k2e[i]
        qs[i] = q[i] + h / 2 * k2q[i]
    disturbance(dist_kind, t + h / 2, es, dist_p, tu)
    _eta_dot4(es[3], qs, k3e)
    model4_relative(m4, dl, dq, es[3], qs, vc, vcd, tau, tu, k3q, qr)
    for i in range(4):
        es[i] = eta[i] + h * k3e[i]
        qs[i] = q[i] + h * k3q[i]
    disturbance(dist_kind, t + h, es, dist_p, tu)
    _eta_dot4(es[3], qs, k4e)
    _current_at(cur, h, vc)
    model4_relative(m4, dl, dq, es[3], qs, vc, vcd, tau, tu, k4q, qr)
    for i in range(4):
        eta[i] = eta[i] + h / 6 * (k1e[i] + 2 * k2e[i] + 2 * k3e[i] + k4e[i])
        q[i] = q[i] + h / 6 * (k1q[i] + 2 * k2q[i] + 2 * k3q[i] + k4q[i])


@_jit
def simplified_readout(eta, q, eta_dot, nu4):
    """eta_dot = J(psi) q and nu4 = q of the 4-DOF plant."""
    _eta_dot4(eta[3], q, eta_dot)
    for i in range(4):
        nu4[i] = q[i]


# ----------------------------------------------------------------------------- hydrodynamics
@_jit
def added_mass_coriolis(a, nu, out):
    """C_A(nu) nu = [w x (M_A11 v); w x (M_A22 w) + v x (M_A11 v)] (Hydrodynamics)."""
    u, v, w, p, q, r = nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]
    px, py, pz = a[0] * u, a[1] * v, a[2] * w
    hx, hy, hz = a[3] * p, a[4] * q, a[5] * r
    out[0] = q * pz - r * py
    out[1] = r * px - p * pz
    out[2] = p * py - q * px
    out[3] = q * hz - r * hy + v * pz - w * py
    out[4] = r * hx - p * hz + w * px - u * pz
    out[5] = p * hy - q * hx + u * py - v * px


@_jit
def drag(hp, nu, i):
    """(D + d |nu|) nu of axis i: linear plus quadratic diagonal drag."""
    return (abs(nu[i]) * hp[12 + i] + hp[6 + i]) * nu[i]


@_jit
def damping(hp, nu, out):
    for i in range(6):
        out[i] = drag(hp, nu, i)


@_jit
def nonacc_wrench(hp, nu, up, force, out):
    """w_nonacc = force - C_A(nu) nu - D nu - d(nu) + B up (Hydrodynamics.nonacc_wrench)."""
    b = hp[18]
    added_mass_coriolis(hp[0:6], nu, out)
    for i in range(6):
        out[i] = force[i] - (out[i] + drag(hp, nu, i))
    out[0] += b * up[0]
    out[1] += b * up[1]
    out[2] += b * up[2]


@_jit
def coupled_solve(nv, a, mass, T, b, w, qfrc_other, matrix, wtmp, rhs, qacc, nu_dot, qfrc):
    """(M_q + T^T M_A T) qacc = T^T (w - M_A b) + qfrc_other; qfrc = T^T (w - M_A nu_dot)
    with nu_dot = T qacc + b (AddedMassCoupling). Returns the Cholesky rank."""
    for i in range(nv):
        for j in range(nv):
            acc = 0.0
            for k in range(6):
                acc += T[k, i] * (a[k] * T[k, j])
            matrix[i, j] = acc + mass[i, j]
    for k in range(6):
        wtmp[k] = w[k] - a[k] * b[k]
    for i in range(nv):
        acc = 0.0
        for k in range(6):
            acc += T[k, i] * wtmp[k]
        rhs[i] = acc + qfrc_other[i]
    rank = mju_cholFactor(matrix.ctypes.data, nv, 0.0)
    if rank < nv:
        return rank
    mju_cholSolve(qacc.ctypes.data, matrix.ctypes.data, rhs.ctypes.data, nv)
    for k in range(6):
        acc = 0.0
        for i in range(nv):
            acc += T[k, i] * qacc[i]
        nu_dot[k] = acc + b[k]
    for k in range(6):
        wtmp[k] = w[k] - a[k] * nu_dot[k]
    for i in range(nv):
        acc = 0.0
        for k in range(6):
            acc += T[k, i] * wtmp[k]
        qfrc[i] = acc
    return rank


# ----------------------------------------------------------------------------- MuJoCo plant
def mj_workspace(nv: int) -> tuple[np.ndarray, ...]:
    """The MuJoCo plant's workspace for ``nv`` generalized velocities: a tuple of arrays
    (views of one buffer, zeroed) that the kernels take as ``wsv``:

    jacp, jacr, jacp_dot, jacr_dot (3, nv); T (6, nv); mass, matrix (nv, nv); vecs (5, nv)
    = qfrc_other, rhs, qacc, qfrc, tmp; six (6, 6) = b, force, wrench, tmp, nu_dot, nu6;
    small (8,) = world velocity (3), continuous yaw, tmp (3); extra (4, 6) = velocity
    relative to the water nu_r, the current's body-frame rate nu_c_dot, the world force
    and torque at the centre of mass handed to xfrc_applied.
    """
    sizes = ((3, nv), (3, nv), (3, nv), (3, nv), (6, nv), (nv, nv), (nv, nv), (5, nv),
             (6, 6), (8,), (4, 6))
    buf = np.zeros(sum(int(np.prod(sh)) for sh in sizes))
    out, o = [], 0
    for sh in sizes:
        n = int(np.prod(sh))
        out.append(buf[o:o + n].reshape(sh))
        o += n
    return tuple(out)


@_jit
def mj_nu6(wsv):
    """The body velocity [u, v, w, p, q, r] held in the workspace (a view)."""
    return wsv[8][5]


@_jit
def mj_yaw(wsv):
    """The continuous yaw held in the workspace."""
    return wsv[9][3]


@_jit
def _jacobian(ma, da, body, xpos, xmat, nv, jacp, jacr, T):
    """T = [R^T jacp; R^T jacr] at the body origin."""
    mj_jac(ma, da, jacp.ctypes.data, jacr.ctypes.data, xpos[body].ctypes.data, body)
    R = xmat[body]
    for i in range(3):
        for j in range(nv):
            T[i, j] = R[i] * jacp[0, j] + R[3 + i] * jacp[1, j] + R[6 + i] * jacp[2, j]
            T[3 + i, j] = R[i] * jacr[0, j] + R[3 + i] * jacr[1, j] + R[6 + i] * jacr[2, j]


@_jit
def mj_read_state(body, qvel, xmat, nv, wsv):
    """nu6 = T qvel, the world velocity jacp qvel and the continuous yaw (MujocoPlant)."""
    jacp, jacr, jpd, jrd, T, mass, matrix, vecs, six, small, extra = wsv
    nu6 = six[5]
    for k in range(6):
        acc = 0.0
        for j in range(nv):
            acc += T[k, j] * qvel[j]
        nu6[k] = acc
    for k in range(3):
        acc = 0.0
        for j in range(nv):
            acc += jacp[k, j] * qvel[j]
        small[k] = acc
    R = xmat[body]
    raw = math.atan2(R[3], R[0])
    yaw = small[3]
    small[3] = yaw + ((raw - yaw + math.pi) % _TWO_PI - math.pi)


@_jit
def mj_prepare(ma, da, body, qvel, xpos, xmat, nv, wsv):
    """``mj_step1`` at the current state (kinematics, inertia, bias forces: everything before
    the applied force) and the read-outs of it: T, nu6, the world velocity, the continuous
    yaw. The plant keeps this done between steps, so that a step starts from it."""
    jacp, jacr, jpd, jrd, T, mass, matrix, vecs, six, small, extra = wsv
    mj_step1(ma, da)
    _jacobian(ma, da, body, xpos, xmat, nv, jacp, jacr, T)
    mj_read_state(body, qvel, xmat, nv, wsv)


#: env (8,) of mj_plant_step: the current's world velocity (3) and rate (3) over the step,
#: where the wrench goes (0: qfrc_applied, 1: xfrc_applied), whether the model has actuators
ENV_SIZE = 8
ENV_XFRC, ENV_ACTUATED = 6, 7


@_jit
def mj_plant_step(ma, da, body, nv, qvel, qfrc_applied, qfrc_passive, qfrc_bias, xpos, xmat,
                  warning, hp, wsv, tau, tau_u, env, xfrc, xipos, qfrc_actuator):
    """One step of the MuJoCo plant (MujocoPlant, docs/model.md section 8) under the applied
    body command tau (4,) and the disturbance tau_u (4,), from a state that ``mj_prepare``
    has seen (and leaving the next one prepared). Returns 0, or 1 if MuJoCo raised a
    warning, or 2 if the coupled mass matrix is not positive definite.

    ``env`` (ENV_SIZE,): the water's velocity V_c (world, 3) and its rate (3): the drag and
    the added-mass Coriolis term see nu_r = nu - [R^T V_c; 0], and the added-mass reaction
    -M_A nu_r_dot gets M_A nu_c_dot = M_A [-omega x R^T V_c + R^T V_c_dot; 0] (Fossen's
    relative-velocity form for an irrotational current), and the water's acceleration
    pushes the displaced volume, (B / g) R^T V_c_dot (Froude-Krylov); the wrench goes to
    ``xfrc_applied`` of the body (at its centre of mass, world frame) or, with
    env[ENV_XFRC] = 0, to ``qfrc_applied``; with env[ENV_ACTUATED], the actuators' forces
    (``mj_fwdActuation``) join the coupled solve."""
    jacp, jacr, jpd, jrd, T, mass, matrix, vecs, six, small, extra = wsv
    bb, f, wrench, wtmp, nu_dot, nu = six[0], six[1], six[2], six[3], six[4], six[5]
    nu_r, nudc, fw, mw = extra[0], extra[1], extra[2], extra[3]
    mj_jacDot(ma, da, jpd.ctypes.data, jrd.ctypes.data, xpos[body].ctypes.data, body)
    R = xmat[body]
    for k in range(6):
        acc = 0.0
        for j in range(nv):
            acc += T[k, j] * qvel[j]
        nu[k] = acc
    for i in range(3):
        ap = 0.0
        ar = 0.0
        for j in range(nv):
            ap += jpd[i, j] * qvel[j]
            ar += jrd[i, j] * qvel[j]
        small[4 + i] = ap
        vecs[4, i] = ar
    for i in range(3):
        bb[i] = R[i] * small[4] + R[3 + i] * small[5] + R[6 + i] * small[6]
        bb[3 + i] = R[i] * vecs[4, 0] + R[3 + i] * vecs[4, 1] + R[6 + i] * vecs[4, 2]
    u, v, w, p, q, r = nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]
    bb[0] -= q * w - r * v                        # - (omega x v)
    bb[1] -= r * u - p * w
    bb[2] -= p * v - q * u
    # the water: body-frame current v_c = R^T V_c, nu_r = nu - [v_c; 0]
    for i in range(3):
        vc = R[i] * env[0] + R[3 + i] * env[1] + R[6 + i] * env[2]
        nu_r[i] = nu[i] - vc
        nudc[i] = vc                              # v_c for now; its rate below
        nu_r[3 + i] = nu[3 + i]
    vx, vy, vz = nudc[0], nudc[1], nudc[2]
    for i in range(3):
        nudc[i] = R[i] * env[3] + R[3 + i] * env[4] + R[6 + i] * env[5]
        fw[i] = nudc[i]                           # R^T V_c_dot, the water's acceleration
    nudc[0] -= q * vz - r * vy                    # - (omega x v_c)
    nudc[1] -= r * vx - p * vz
    nudc[2] -= p * vy - q * vx
    f[0] = tau[0] - tau_u[0]
    f[1] = tau[1] - tau_u[1]
    f[2] = tau[2] - tau_u[2]
    f[3] = 0.0
    f[4] = 0.0
    f[5] = tau[3] - tau_u[3]
    up = R[6:9]
    nonacc_wrench(hp, nu_r, up, f, wrench)
    for i in range(3):
        # the added mass's reaction to the water's motion, and the pressure gradient that
        # accelerates the water acting on the displaced volume (Froude-Krylov, at the
        # centre of buoyancy: no moment about the origin)
        wrench[i] += hp[i] * nudc[i] + hp[19] * fw[i]
    mj_fullM(ma, da, mass.ctypes.data)
    qfrc_other = vecs[0]
    actuated = env[ENV_ACTUATED] != 0.0
    if actuated:
        mj_fwdActuation(ma, da)
    for j in range(nv):
        qfrc_other[j] = qfrc_passive[j] - qfrc_bias[j]
        if actuated:
            qfrc_other[j] += qfrc_actuator[j]
    rank = coupled_solve(nv, hp[0:6], mass, T, bb, wrench, qfrc_other, matrix, wtmp,
                         vecs[1], vecs[2], nu_dot, vecs[3])
    if rank < nv:
        return 2
    if env[ENV_XFRC] != 0.0:
        # wtmp = w - M_A nu_dot, the body-frame wrench at the origin: as a world force at
        # the centre of mass and the torque about it, m + (x_origin - x_com) x F
        for i in range(3):
            fw[i] = R[3 * i] * wtmp[0] + R[3 * i + 1] * wtmp[1] + R[3 * i + 2] * wtmp[2]
            mw[i] = R[3 * i] * wtmp[3] + R[3 * i + 1] * wtmp[4] + R[3 * i + 2] * wtmp[5]
        dx = xpos[body, 0] - xipos[body, 0]
        dy = xpos[body, 1] - xipos[body, 1]
        dz = xpos[body, 2] - xipos[body, 2]
        xf = xfrc[body]
        xf[0] = fw[0]
        xf[1] = fw[1]
        xf[2] = fw[2]
        xf[3] = mw[0] + (dy * fw[2] - dz * fw[1])
        xf[4] = mw[1] + (dz * fw[0] - dx * fw[2])
        xf[5] = mw[2] + (dx * fw[1] - dy * fw[0])
        for j in range(nv):
            qfrc_applied[j] = 0.0
    else:
        for j in range(nv):
            qfrc_applied[j] = vecs[3, j]
    mj_step2(ma, da)
    for i in range(warning.shape[0]):
        if warning[i] != 0:
            return 1
    mj_prepare(ma, da, body, qvel, xpos, xmat, nv, wsv)
    return 0


@_jit
def roll_of(R):
    """ZYX roll of the row-major rotation matrix R (9,)."""
    return math.atan2(R[7], R[8])


@_jit
def pitch_of(R):
    """ZYX pitch of R (9,), its sine clamped against round-off."""
    return math.asin(max(-1.0, min(1.0, -R[6])))


@_jit
def mj_readout(body, dof6, xpos, xmat, xquat, wsv, nv, eta, eta_dot, nu4, rpy):
    """eta, eta_dot (psi_dot the ZYX Euler rate), nu4 = J(psi)^-1 eta_dot and rpy of the
    MuJoCo plant from its current state (MujocoPlant's read-outs)."""
    jacp, jacr, jpd, jrd, T, mass, matrix, vecs, six, small, extra = wsv
    R = xmat[body]
    yaw = small[3]
    eta[0] = xpos[body, 0]
    eta[1] = xpos[body, 1]
    eta[2] = xpos[body, 2]
    eta[3] = yaw
    roll = roll_of(R)
    cp = math.sqrt(R[7] * R[7] + R[8] * R[8])
    pitch = pitch_of(R)
    q, r = six[5, 4], six[5, 5]
    psi_dot = (q * math.sin(roll) + r * math.cos(roll)) / cp if cp > 1e-12 else math.nan
    eta_dot[0] = small[0]
    eta_dot[1] = small[1]
    eta_dot[2] = small[2]
    eta_dot[3] = psi_dot
    world_to_body(yaw, eta_dot, nu4)
    rpy[0] = roll
    rpy[1] = pitch
    rpy[2] = yaw


# ----------------------------------------------------------------------------- ARM-FTC
# gains g: alpha beta K1(4) K2(4) Fn(4) g1(2) g1_exp g2(2) g2_exp mu psi_gain sigma(4)
#          phi_max phi_min eps delta e_min s_min freeze adaptive   -> 36 values
# state cs: integral(4) phi_hat(32) phi_hat_dot(32) e_prev(4) s(4) tau_world(4) has_prev
#           t_prev has_t (83), then scratch: Z (4 x 32 = 128), work (16)  -> 227 values
ARMFTC_GAINS = 36
ARMFTC_STATE = 227
ARMFTC_Z = 83


@_jit
def regressor(psi, q, v, a, Z):
    """Z (4, 32) of the paper's section 4 (armftc.regressor)."""
    c, s = math.cos(psi), math.sin(psi)
    cc, ss, cs = c * c, s * s, c * s
    u, sw, w, r = q[0], q[1], q[2], q[3]
    a1, a2, a3, a4 = a[0], a[1], a[2], a[3]
    v1, v2, v3, v4 = v[0], v[1], v[2], v[3]
    uu, vv = u * abs(u), sw * abs(sw)
    Z[:, :] = 0.0
    Z[0, 0] = a1 * cc
    Z[0, 1] = a1 * ss
    Z[0, 2] = a2 * cs
    Z[0, 3] = v1 * sw * cs
    Z[0, 4] = v1 * r * cs
    Z[0, 5] = v1 * cc
    Z[0, 6] = v1 * ss
    Z[0, 7] = v2 * r * cc
    Z[0, 8] = v2 * r * ss
    Z[0, 9] = v2 * cs
    Z[0, 10] = uu * c
    Z[0, 11] = vv * s
    Z[1, 12] = a1 * cs
    Z[1, 13] = a2 * cc
    Z[1, 14] = a2 * ss
    Z[1, 15] = v1 * r * cc
    Z[1, 16] = v1 * r * ss
    Z[1, 17] = v1 * cs
    Z[1, 18] = v2 * r * cs
    Z[1, 19] = v2 * cc
    Z[1, 20] = v2 * ss
    Z[1, 21] = uu * s
    Z[1, 22] = vv * c
    Z[2, 23] = a3
    Z[2, 24] = v3
    Z[2, 25] = w * abs(u)
    Z[3, 26] = a4
    Z[3, 27] = v1 * sw * c
    Z[3, 28] = v2 * sw * s
    Z[3, 29] = v4 * u
    Z[3, 30] = v4
    Z[3, 31] = r * abs(r)


@_jit
def elapsed(cs, i, t):
    """Seconds since a law's previous call, its time kept at cs[i] and a "called" flag at
    cs[i + 1] (0 on the first call after a reset); negative if time went backwards, and
    then the clock is left as it was."""
    if cs[i + 1] == 0.0:
        dt = 0.0
    else:
        dt = t - cs[i]
        if dt < 0:
            return dt
    cs[i] = t
    cs[i + 1] = 1.0
    return dt


@_jit
def _sign(x):
    return 1.0 if x > 0 else (-1.0 if x < 0 else (0.0 if x == 0 else x))


@_jit
def armftc_law(t, eta, eta_dot, q, ref_eta, ref_eta_dot, ref_eta_ddot, tau_max, g, cs, tau):
    """ARM-FTC (Wu 2022 eqs. 9-19, controllers.armftc): tau (4,) body frame; state cs.
    Returns 0, or 1 if time went backwards. (A compiled law: controllers.compiled.)"""
    Z = cs[83:211].reshape((4, 32))
    work = cs[211:227]
    alpha, beta = g[0], g[1]
    K1, K2, Fn = g[2:6], g[6:10], g[10:14]
    g1a, g1b, g1e, g2a, g2b, g2e = g[14], g[15], g[16], g[17], g[18], g[19]
    mu, psi_gain, sigma = g[20], g[21], g[22:26]
    phi_max, phi_min, eps, delta, e_min, s_min = g[26], g[27], g[28], g[29], g[30], g[31]
    freeze, adaptive = g[32] != 0.0, g[33] != 0.0
    integral, phi_hat, phi_dot = cs[0:4], cs[4:36], cs[36:68]
    e_prev, s, tau_world = cs[68:72], cs[72:76], cs[76:80]
    dt = elapsed(cs, 81, t)
    if dt < 0:
        return 1
    if cs[80] != 0.0:
        for i in range(4):
            integral[i] += dt * e_prev[i]
        if adaptive:
            for j in range(32):
                phi_hat[j] += dt * phi_dot[j]
    e, e_dot, vr, ar = work[0:4], work[4:8], work[8:12], work[12:16]
    ss = 0.0
    for i in range(4):
        e[i] = ref_eta[i] - eta[i]
        e_dot[i] = ref_eta_dot[i] - eta_dot[i]
        abs_e = abs(e[i])
        sig = abs_e ** alpha * _sign(e[i])
        s[i] = e_dot[i] + K1[i] * e[i] + K2[i] * integral[i] + Fn[i] * sig
        frac = alpha * Fn[i] * max(abs_e, e_min) ** (alpha - 1.0) * e_dot[i]
        vr[i] = eta_dot[i] + s[i]
        ar[i] = ref_eta_ddot[i] + K1[i] * e_dot[i] + K2[i] * e[i] + frac
    for i in range(4):
        ss += s[i] * s[i]
    regressor(eta[3], q, vr, ar, Z)
    ns = math.sqrt(ss)
    ns_g = max(ns, s_min)
    G1 = g1a + g1b * ns_g ** g1e
    G2 = g2a + g2b * ns_g ** g2e
    nl = G2 * ns_g ** (beta - 1.0) / (ns ** (1.0 + beta) + mu)
    for i in range(4):
        acc = 0.0
        for j in range(32):
            acc += Z[i, j] * phi_hat[j]
        tau_world[i] = acc + (G1 + nl) * s[i]
    if adaptive:
        leak = 0.0
        for i in range(4):
            leak += sigma[i] * abs(s[i])
        leak = leak * ns ** beta
        nsb = ns ** (1.0 + beta)
        for j in range(32):
            zs = 0.0
            for i in range(4):
                zs += Z[i, j] * s[i]
            pd = zs - phi_hat[j] * leak
            ph = phi_hat[j]
            if ph > phi_max or ph < phi_min:
                dev = ph - (phi_max if ph > phi_max else phi_min)
                pd = pd - delta * nsb * dev / (eps + abs(dev))
            phi_dot[j] = psi_gain * pd
    world_to_body(eta[3], tau_world, tau)
    if adaptive and freeze:
        for i in range(4):
            if abs(tau[i]) > tau_max[i]:
                phi_dot[:] = 0.0
                break
    for i in range(4):
        e_prev[i] = e[i]
    cs[80] = 1.0
    return 0


# ----------------------------------------------------------------------------- RISE
# gains: a1 a2 ks b feedforward m4(4)                               -> 9 values
# state: integral(4) e2_0(4) integrand_prev(4) s(4) tau_world(4) has_e2_0 has_prev t_prev
#        has_t (24), then scratch: work (12)                         -> 36 values
RISE_GAINS = 9
RISE_STATE = 36


@_jit
def rise_law(t, eta, eta_dot, nu, ref_eta, ref_eta_dot, ref_eta_ddot, tau_max, g, cs, tau):
    """RISE (controllers.rise): tau (4,) body frame; state cs. Returns 0, or 1 if time went
    backwards. (A compiled law: controllers.compiled.)"""
    work = cs[24:36]
    a1, a2, ks, b = g[0], g[1], g[2], g[3]
    integral, e2_0, prev = cs[0:4], cs[4:8], cs[8:12]
    s, tau_world = cs[12:16], cs[16:20]
    dt = elapsed(cs, 22, t)
    if dt < 0:
        return 1
    if cs[21] != 0.0:
        for i in range(4):
            integral[i] += dt * prev[i]
    e2 = work[0:4]
    for i in range(4):
        e1 = ref_eta[i] - eta[i]
        e2[i] = (ref_eta_dot[i] - eta_dot[i]) + a1 * e1
    if cs[20] == 0.0:
        for i in range(4):
            e2_0[i] = e2[i]
        cs[20] = 1.0
    k = ks + 1.0
    for i in range(4):
        tau_world[i] = k * (e2[i] - e2_0[i]) + integral[i]
    if g[4] != 0.0:
        ab, aw = work[4:8], work[8:12]
        world_to_body(eta[3], ref_eta_ddot, ab)
        for i in range(4):
            ab[i] = g[5 + i] * ab[i]
        c, sn = math.cos(eta[3]), math.sin(eta[3])
        aw[0] = c * ab[0] - sn * ab[1]
        aw[1] = sn * ab[0] + c * ab[1]
        aw[2] = ab[2]
        aw[3] = ab[3]
        for i in range(4):
            tau_world[i] = tau_world[i] + aw[i]
    for i in range(4):
        prev[i] = k * a2 * e2[i] + b * _sign(e2[i])
        s[i] = e2[i]
    cs[21] = 1.0
    world_to_body(eta[3], tau_world, tau)
    return 0
