"""The paper's simplified 4-DOF model as kernels: its acceleration (and in a current, on
the velocity relative to the water), the RK4 step of the simplified plant and its
read-out (docs/model.md sections 3 and 7)."""

from __future__ import annotations

import math

from armftc.engine._base import _jit
from armftc.engine.signals import disturbance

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


