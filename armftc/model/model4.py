"""The paper's simplified 4-DOF AUV model (surge, sway, heave, yaw), docs/model.md section 3.

    M q_dot + C(q) q + D q + d(q) + tau_u = sat(tau)

with q = [u, v, w, r] (body frame). The Coriolis factorisation is the one that matches the
paper's regression matrix,

    C(q) = [[0, -m22 r, 0, 0], [m11 r, 0, 0, 0], [0, 0, 0, 0], [(m22 - m11) v, 0, 0, 0]],

so C(q) q = [-m22 r v, m11 r u, 0, (m22 - m11) u v]: the exact restriction of the 6-DOF
Kirchhoff form to p = q = 0, phi = theta = 0. C is *not* skew-symmetric, yet q . C(q) q = 0.

The transformed model (paper eq. 6) is M* eta_ddot + F*(q) eta_dot + g* + tau_u* = tau* with
M* = J M J^-1, F* = J (C(q) - M J^-1 J_dot + D) J^-1, g* = J d(q), tau* = J tau.
(The paper prints F = M J_dot J^-1 + C + D, which does not follow from its own eq. 5b; the
form here is the one that makes the transformed model equal to the body-frame model.)

All functions accept a leading batch axis on ``q`` / ``psi``.
"""

from __future__ import annotations

import numpy as np

from armftc.model.kinematics import J, J_dot, J_inv
from armftc.model.params import AUVParams

__all__ = [
    "coriolis_matrix",
    "coriolis_force",
    "damping_force",
    "acceleration",
    "kinetic_energy",
    "transformed_model",
]


def coriolis_matrix(params: AUVParams, q) -> np.ndarray:
    """C(q) of shape (..., 4, 4), the paper's (non-skew-symmetric) factorisation."""
    q = np.asarray(q, dtype=float)
    m11, m22 = params.m4[0], params.m4[1]
    out = np.zeros(q.shape[:-1] + (4, 4))
    out[..., 0, 1] = -m22 * q[..., 3]
    out[..., 1, 0] = m11 * q[..., 3]
    out[..., 3, 0] = (m22 - m11) * q[..., 1]
    return out


def coriolis_force(params: AUVParams, q) -> np.ndarray:
    """C(q) q = [-m22 r v, m11 r u, 0, (m22 - m11) u v], shape (..., 4)."""
    q = np.asarray(q, dtype=float)
    m11, m22 = params.m4[0], params.m4[1]
    u, v, r = q[..., 0], q[..., 1], q[..., 3]
    out = np.zeros_like(q)
    out[..., 0] = -m22 * r * v
    out[..., 1] = m11 * r * u
    out[..., 3] = (m22 - m11) * u * v
    return out


def damping_force(params: AUVParams, q) -> np.ndarray:
    """D q + d(q): linear plus quadratic drag, shape (..., 4)."""
    q = np.asarray(q, dtype=float)
    return params.d4_linear * q + params.d4_quadratic * q * np.abs(q)


def acceleration(params: AUVParams, q, tau, tau_u=0.0) -> np.ndarray:
    """q_dot = M^-1 (tau - tau_u - C(q) q - D q - d(q)); tau is the *applied* force."""
    return (np.asarray(tau, dtype=float) - tau_u - coriolis_force(params, q)
            - damping_force(params, q)) / params.m4


def kinetic_energy(params: AUVParams, q) -> np.ndarray:
    """T = q^T M q / 2 (rigid body plus added mass)."""
    q = np.asarray(q, dtype=float)
    return 0.5 * np.sum(params.m4 * q * q, axis=-1)


def transformed_model(params: AUVParams, psi, q):
    """(M*, F*, g*) of the world-frame model, shapes (..., 4, 4), (..., 4, 4), (..., 4)."""
    q = np.asarray(q, dtype=float)
    psi = np.asarray(psi, dtype=float)
    Jm, Ji = J(psi), J_inv(psi)
    M = np.diag(params.m4)
    D = np.diag(params.d4_linear)
    Jd = J_dot(psi, q[..., 3])
    M_star = Jm @ M @ Ji
    F_star = Jm @ (coriolis_matrix(params, q) - M @ Ji @ Jd + D) @ Ji
    d = params.d4_quadratic * q * np.abs(q)
    g_star = np.einsum("...ij,...j->...i", Jm, d)
    return M_star, F_star, g_star
