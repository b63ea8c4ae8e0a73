"""Hydrodynamics and the MuJoCo plant step as kernels: added-mass Coriolis, drag and
restoring wrench, the coupled added-mass solve, the plant's workspace and read-outs, and
one step of a MuJoCo body under them (docs/model.md section 8)."""

from __future__ import annotations

import math

import numpy as np

from armftc.engine._base import (_TWO_PI, _inline, _jit, mj_fullM, mj_fwdActuation, mj_jac,
                                 mj_jacDot, mj_step1, mj_step2, mju_cholFactor,
                                 mju_cholSolve)
from armftc.engine.layout import (HP_ADDED_MASS, HP_B, HP_B_OVER_G, HP_LINEAR, HP_QUADRATIC,
                                  MjWorkspace)
from armftc.engine.signals import world_to_body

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
    return (abs(nu[i]) * hp[HP_QUADRATIC + i] + hp[HP_LINEAR + i]) * nu[i]


@_jit
def damping(hp, nu, out):
    for i in range(6):
        out[i] = drag(hp, nu, i)


@_jit
def nonacc_wrench(hp, nu, up, force, out):
    """w_nonacc = force - C_A(nu) nu - D nu - d(nu) + B up (Hydrodynamics.nonacc_wrench)."""
    b = hp[HP_B]
    added_mass_coriolis(hp[HP_ADDED_MASS:HP_ADDED_MASS + 6], nu, out)
    for i in range(6):
        out[i] = force[i] - (out[i] + drag(hp, nu, i))
    out[0] += b * up[0]
    out[1] += b * up[1]
    out[2] += b * up[2]


@_jit
def coupled_solve(nv, a, mass, T, b, w, qfrc_other, scratch, qacc, nu_dot, qfrc):
    """(M_q + T^T M_A T) qacc = T^T (w - M_A b) + qfrc_other; qfrc = T^T (w - M_A nu_dot)
    with nu_dot = T qacc + b (AddedMassCoupling); ``scratch`` = (matrix (nv, nv), wtmp (6,),
    rhs (nv,)). Returns the Cholesky rank."""
    matrix, wtmp, rhs = scratch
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
    """The MuJoCo plant's workspace for ``nv`` generalized velocities: an
    :data:`~armftc.engine.layout.MjWorkspace` of arrays (views of one buffer, zeroed) that
    the kernels take as ``wsv``:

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
    return MjWorkspace(*out)


@_inline
def mj_nu6(wsv):
    """The body velocity [u, v, w, p, q, r] held in the workspace (a view)."""
    return wsv[8][5]


@_inline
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
    _track_yaw(xmat[body], small)


@_jit
def _track_yaw(R, small):
    """The continuous yaw small[3] moved to the heading of R, unwrapped."""
    raw = math.atan2(R[3], R[0])
    yaw = small[3]
    small[3] = yaw + ((raw - yaw + math.pi) % _TWO_PI - math.pi)


# ----------------------------------------------------------------------------- a free body
# One free body (its free joint at the body origin, dofs 0-5, no armature; the plant checks:
# MujocoPlant.free_closed_form) has qvel = [v (world velocity of the origin), omega (body
# frame)], so that T = diag(R^T, I), T_dot qvel = [-(omega x R^T v); 0], and the body-frame
# rigid-body mass matrix M_RB = T^-T M_q T^-1 is constant: the coupled solve
# (M_q + T^T M_A T) qacc = T^T (w - M_A b) + qfrc_other becomes
# (M_RB + M_A) x = w - M_A b + T^-T qfrc_other with x = T qacc, one product with the inverse
# made once per reset. No Jacobian, no Jacobian rate, no mass matrix, no factorization per step.
@_jit
def mj_free_readout(body, qvel, xmat, wsv):
    """nu6 = [R^T v; omega], the world velocity v = qvel[0:3] and the continuous yaw of a
    free body: mj_read_state in closed form."""
    six, small = wsv[8], wsv[9]
    nu6 = six[5]
    R = xmat[body]
    for i in range(3):
        nu6[i] = R[i] * qvel[0] + R[3 + i] * qvel[1] + R[6 + i] * qvel[2]
        nu6[3 + i] = qvel[3 + i]
        small[i] = qvel[i]
    _track_yaw(R, small)


@_jit
def mj_free_factor(ma, da, body, xmat, added_mass, wsv):
    """The Cholesky factor of M_RB + M_A into ``mass`` (wsv[5], its lower triangle) and the
    inverse into ``matrix`` (wsv[6]), M_RB = T^-T M_q T^-1 the body-frame rigid-body mass
    matrix at the body origin from MuJoCo's M_q at the current state (constant for a free
    body; mj_step1 done). Returns the factor's rank (6: positive definite; else the inverse
    is not written)."""
    jacp, jacr, jpd, jrd, T, mass, matrix, vecs, six, small, extra = wsv
    mj_fullM(ma, da, matrix.ctypes.data)
    R = xmat[body]
    Ti = np.zeros((6, 6))                          # T^-1 = diag(R, I)
    for i in range(3):
        for j in range(3):
            Ti[i, j] = R[3 * i + j]
        Ti[3 + i, 3 + i] = 1.0
    for i in range(6):
        for j in range(6):
            acc = 0.0
            for k in range(6):
                for m in range(6):
                    acc += Ti[k, i] * matrix[k, m] * Ti[m, j]
            mass[i, j] = acc
    for i in range(6):
        mass[i, i] += added_mass[i]
    rank = mju_cholFactor(mass.ctypes.data, 6, 0.0)
    if rank == 6:
        e, col = vecs[1], vecs[4]                  # the inverse, a column at a time
        for j in range(6):
            for i in range(6):
                e[i] = 1.0 if i == j else 0.0
            mju_cholSolve(col.ctypes.data, mass.ctypes.data, e.ctypes.data, 6)
            for i in range(6):
                matrix[i, j] = col[i]
    return rank


@_jit
def mj_free_solve(minv, R, nu, a, w, qfrc_other, rhs, qacc, nu_dot, wtmp):
    """The coupled solve of a free body (section above) with ``minv`` = (M_RB + M_A)^-1
    (mj_free_factor), b = [-(omega x nu_v); 0] from nu: nu_dot = x + b, qacc = T^-1 x =
    [R x_v; x_omega], and wtmp = w - M_A nu_dot (the body-frame wrench that reaches the
    body)."""
    u, v, ww, p, q, r = nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]
    b0 = -(q * ww - r * v)
    b1 = -(r * u - p * ww)
    b2 = -(p * v - q * u)
    for i in range(3):
        rhs[i] = (w[i] + (R[i] * qfrc_other[0] + R[3 + i] * qfrc_other[1]
                          + R[6 + i] * qfrc_other[2]))
        rhs[3 + i] = w[3 + i] + qfrc_other[3 + i]
    rhs[0] -= a[0] * b0
    rhs[1] -= a[1] * b1
    rhs[2] -= a[2] * b2
    for i in range(6):                          # x
        acc = 0.0
        for j in range(6):
            acc += minv[i, j] * rhs[j]
        nu_dot[i] = acc
    for i in range(3):
        qacc[i] = R[3 * i] * nu_dot[0] + R[3 * i + 1] * nu_dot[1] + R[3 * i + 2] * nu_dot[2]
        qacc[3 + i] = nu_dot[3 + i]
    nu_dot[0] += b0
    nu_dot[1] += b1
    nu_dot[2] += b2
    for k in range(6):
        wtmp[k] = w[k] - a[k] * nu_dot[k]


@_inline
def mj_prepare(ma, da, body, qvel, xpos, xmat, nv, wsv, free):
    """``mj_step1`` at the current state (kinematics, inertia, bias forces: everything before
    the applied force) and the read-outs of it: T (not on a ``free`` body), nu6, the world
    velocity, the continuous yaw. The plant keeps this done between steps, so that a step
    starts from it."""
    jacp, jacr, jpd, jrd, T, mass, matrix, vecs, six, small, extra = wsv
    mj_step1(ma, da)
    if free:
        mj_free_readout(body, qvel, xmat, wsv)
    else:
        _jacobian(ma, da, body, xpos, xmat, nv, jacp, jacr, T)
        mj_read_state(body, qvel, xmat, nv, wsv)


from armftc.engine.layout import ENV_ACTUATED, ENV_FREE, ENV_SIZE, ENV_XFRC  # noqa: F401,E402


@_inline
def mj_plant_step(mj, tau, tau_u):
    """One step of the MuJoCo plant ``mj`` (the Mujoco bundle of armftc.engine.layout;
    MujocoPlant, docs/model.md section 8) under the applied body command tau (4,) and the
    disturbance tau_u (4,), from a state that ``mj_prepare`` has seen (and leaving the next
    one prepared). Returns 0, or 1 if MuJoCo raised a warning, or 2 if the coupled mass
    matrix is not positive definite.

    ``env`` (ENV_SIZE,): the water's velocity V_c (world, 3) and its rate (3): the drag and
    the added-mass Coriolis term see nu_r = nu - [R^T V_c; 0], and the added-mass reaction
    -M_A nu_r_dot gets M_A nu_c_dot = M_A [-omega x R^T V_c + R^T V_c_dot; 0] (Fossen's
    relative-velocity form for an irrotational current), and the water's acceleration
    pushes the displaced volume, (B / g) R^T V_c_dot (Froude-Krylov); the wrench goes to
    ``xfrc_applied`` of the body (at its centre of mass, world frame) or, with
    env[ENV_XFRC] = 0, to ``qfrc_applied``; with env[ENV_ACTUATED], the actuators' forces
    (``mj_fwdActuation``) join the coupled solve."""
    ma, da, body, nv, qvel, qfrc_applied, qfrc_passive, qfrc_bias, xpos, xmat, _, warning, \
        hp, wsv, mjx = mj
    env, xfrc, xipos, qfrc_actuator = mjx
    jacp, jacr, jpd, jrd, T, mass, matrix, vecs, six, small, extra = wsv
    bb, f, wrench, wtmp, nu_dot, nu = six[0], six[1], six[2], six[3], six[4], six[5]
    nu_r, nudc, fw, mw = extra[0], extra[1], extra[2], extra[3]
    free = env[ENV_FREE] != 0.0
    R = xmat[body]
    if not free:
        # b = T_dot qvel from MuJoCo's Jacobian rate (nu = T qvel is the prepared read-out,
        # mj_read_state, on either path)
        mj_jacDot(ma, da, jpd.ctypes.data, jrd.ctypes.data, xpos[body].ctypes.data, body)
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
        bb[0] -= q * w - r * v                    # - (omega x v)
        bb[1] -= r * u - p * w
        bb[2] -= p * v - q * u
    p, q, r = nu[3], nu[4], nu[5]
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
        wrench[i] += hp[HP_ADDED_MASS + i] * nudc[i] + hp[HP_B_OVER_G] * fw[i]
    qfrc_other = vecs[0]
    actuated = env[ENV_ACTUATED] != 0.0
    if actuated:
        mj_fwdActuation(ma, da)
    for j in range(nv):
        qfrc_other[j] = qfrc_passive[j] - qfrc_bias[j]
        if actuated:
            qfrc_other[j] += qfrc_actuator[j]
    if free:
        mj_free_solve(matrix, R, nu, hp[HP_ADDED_MASS:HP_ADDED_MASS + 6], wrench,
                      qfrc_other, vecs[1], vecs[2], nu_dot, wtmp)
        if env[ENV_XFRC] == 0.0:
            for i in range(3):                   # qfrc = T^T wtmp = [R wtmp_v; wtmp_omega]
                vecs[3, i] = R[3 * i] * wtmp[0] + R[3 * i + 1] * wtmp[1] + \
                    R[3 * i + 2] * wtmp[2]
                vecs[3, 3 + i] = wtmp[3 + i]
    else:
        mj_fullM(ma, da, mass.ctypes.data)
        rank = coupled_solve(nv, hp[HP_ADDED_MASS:HP_ADDED_MASS + 6], mass, T, bb, wrench,
                             qfrc_other, (matrix, wtmp, vecs[1]), vecs[2], nu_dot, vecs[3])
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
    mj_prepare(ma, da, body, qvel, xpos, xmat, nv, wsv, free)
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


