"""4-DOF kinematics eta_dot = J(psi) q (paper eq. 1 restricted to surge, sway, heave, yaw).

eta = [x, y, z, psi] in the world frame (z up), q = [u, v, w, r] in the body frame (FLU).
Every function accepts a leading batch axis: ``psi`` of shape (...,) gives (..., 4, 4).
"""

from __future__ import annotations

import numpy as np

__all__ = ["J", "J_inv", "J_dot", "body_to_world", "world_to_body", "unwrap_angle"]


def J(psi) -> np.ndarray:
    """Rotation J(psi) = [[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]."""
    psi = np.asarray(psi, dtype=float)
    c, s = np.cos(psi), np.sin(psi)
    out = np.zeros(psi.shape + (4, 4))
    out[..., 0, 0] = c
    out[..., 0, 1] = -s
    out[..., 1, 0] = s
    out[..., 1, 1] = c
    out[..., 2, 2] = 1.0
    out[..., 3, 3] = 1.0
    return out


def J_inv(psi) -> np.ndarray:
    """J(psi)^-1 = J(psi)^T (J is orthogonal)."""
    return np.swapaxes(J(psi), -1, -2)


def J_dot(psi, r) -> np.ndarray:
    """dJ/dt = r dJ/dpsi, with r = psi_dot the yaw rate."""
    psi = np.asarray(psi, dtype=float)
    r = np.asarray(r, dtype=float)
    c, s = np.cos(psi), np.sin(psi)
    out = np.zeros(np.broadcast_shapes(psi.shape, r.shape) + (4, 4))
    out[..., 0, 0] = -s * r
    out[..., 0, 1] = -c * r
    out[..., 1, 0] = c * r
    out[..., 1, 1] = -s * r
    return out


def body_to_world(psi, q) -> np.ndarray:
    """eta_dot = J(psi) q for q of shape (..., 4); cheaper than forming J."""
    psi = np.asarray(psi, dtype=float)
    q = np.asarray(q, dtype=float)
    c, s = np.cos(psi), np.sin(psi)
    out = np.empty(np.broadcast_shapes(np.shape(psi) + (4,), q.shape))
    out[..., 0] = c * q[..., 0] - s * q[..., 1]
    out[..., 1] = s * q[..., 0] + c * q[..., 1]
    out[..., 2] = q[..., 2]
    out[..., 3] = q[..., 3]
    return out


def world_to_body(psi, v) -> np.ndarray:
    """q = J(psi)^-1 v for v of shape (..., 4) (velocities, forces or accelerations)."""
    psi = np.asarray(psi, dtype=float)
    v = np.asarray(v, dtype=float)
    c, s = np.cos(psi), np.sin(psi)
    out = np.empty(np.broadcast_shapes(np.shape(psi) + (4,), v.shape))
    out[..., 0] = c * v[..., 0] + s * v[..., 1]
    out[..., 1] = -s * v[..., 0] + c * v[..., 1]
    out[..., 2] = v[..., 2]
    out[..., 3] = v[..., 3]
    return out


def unwrap_angle(previous: float, wrapped: float) -> float:
    """Continuous angle nearest to ``previous`` that equals ``wrapped`` modulo 2 pi."""
    return previous + (wrapped - previous + np.pi) % (2.0 * np.pi) - np.pi
