"""References, disturbances and the small kinematics every law and plant uses: the
paper's helix and a constant pose, the paper's disturbance, the world-to-body rotation of
the 4-DOF model and the per-axis saturation."""

from __future__ import annotations

import math

from armftc.engine._base import _jit
from armftc.engine.layout import DIST_PAPER, REF_HELIX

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
    """kind REF_HELIX: helix(p); REF_CONSTANT: constant pose p[:4]."""
    if kind == REF_HELIX:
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
    """kind DIST_NONE: none (zeros); DIST_PAPER: the paper's, amplitudes a (4,)."""
    if kind == DIST_PAPER:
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


