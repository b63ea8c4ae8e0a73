"""The paper's 4 x 32 regression matrix Z and the parameters phi_bar it reflects
(docs/model.md section 4).

    Z(eta, q, eta_dot_r, eta_ddot_r) phi_bar  ~=  M* eta_ddot_r + F*(q) eta_dot_r + g*(eta, q)

where eta_dot_r = eta_dot + s and eta_ddot_r = eta_ddot + s_dot stand for the paper's
[eta_dot_i + s_i] and [eta_ddot_i + s_dot_i]. The columns are exactly those listed in the
paper's section 4 (z_{1,1} ... z_{4,32}); with the Coriolis factorisation of
:mod:`armftc.model.model4` the identity is exact for rows 1, 2 and 4. Row 3 is approximate: the
paper regresses the heave drag Z_ww w|w| on z_{3,26} = w|u| (as printed).

Column map (1-based, c = cos psi, s = sin psi, a = eta_ddot_r, v = eta_dot_r, q = [u,v,w,r]):

  row 1:  1 a1 c^2   2 a1 s^2   3 a2 cs   4 v1 v cs   5 v1 r cs   6 v1 c^2   7 v1 s^2
          8 v2 r c^2   9 v2 r s^2   10 v2 cs   11 u|u| c   12 v|v| s
  row 2:  13 a1 cs   14 a2 c^2   15 a2 s^2   16 v1 r c^2   17 v1 r s^2   18 v1 cs
          19 v2 r cs   20 v2 c^2   21 v2 s^2   22 u|u| s   23 v|v| c
  row 3:  24 a3   25 v3   26 w|u|
  row 4:  27 a4   28 v1 v c   29 v2 v s   30 v4 u   31 v4   32 r|r|
"""

from __future__ import annotations

import functools

import numpy as np

from armftc.model.params import AUVParams

__all__ = ["N_PARAMS", "regressor", "known_phi", "heave_cross_fit"]

#: Number of columns of Z (length of phi).
N_PARAMS = 32


def regressor(psi, q, eta_dot_r, eta_ddot_r, out: np.ndarray | None = None) -> np.ndarray:
    """Z of shape (..., 4, 32), evaluated by the control law's own kernel
    (:func:`armftc.engine.kernels.regressor`) at each point of the broadcast inputs.

    Args:
      psi: yaw (...,), rad.
      q: body velocity [u, v, w, r], (..., 4).
      eta_dot_r: reference velocity eta_dot + s, (..., 4), world frame.
      eta_ddot_r: reference acceleration eta_ddot + s_dot, (..., 4), world frame.
      out: optional preallocated (..., 4, 32) array to write into.
    """
    from armftc.engine.kernels import regressor as kernel

    psi = np.asarray(psi, dtype=float)
    q, v, a = (np.asarray(x, dtype=float) for x in (q, eta_dot_r, eta_ddot_r))
    for name, x in (("q", q), ("eta_dot_r", v), ("eta_ddot_r", a)):
        if x.ndim == 0 or x.shape[-1] != 4:
            raise ValueError(f"{name}: expected shape (..., 4), got {x.shape}")
    shape = np.broadcast_shapes(psi.shape, q.shape[:-1], v.shape[:-1], a.shape[:-1])
    P = np.broadcast_to(psi, shape).reshape(-1)
    Q, V, A = (np.ascontiguousarray(np.broadcast_to(x, shape + (4,)).reshape(-1, 4))
               for x in (q, v, a))
    Z = np.empty((P.size, 4, N_PARAMS))
    for i in range(P.size):
        kernel(float(P[i]), Q[i], V[i], A[i], Z[i])
    Z = Z.reshape(shape + (4, N_PARAMS))
    if out is None:
        return Z
    out[...] = Z
    return out


def heave_cross_fit(params: AUVParams, u, w) -> float:
    """Least-squares coefficient k of k w|u| ~= Z_ww w|w| over samples (u, w).

    The paper's column z_{3,26} = w|u| cannot represent the heave drag Z_ww w|w| exactly;
    the best constant depends on where the vehicle operates.
    """
    u, w = np.asarray(u, dtype=float), np.asarray(w, dtype=float)
    basis = w * np.abs(u)
    target = params.quadratic_damping[2] * w * np.abs(w)
    denom = float(basis @ basis)
    if denom == 0.0:
        raise ValueError("heave_cross_fit: samples have w|u| = 0 everywhere; cannot fit")
    return float(basis @ target) / denom


@functools.lru_cache(maxsize=4)
def _helix_body_velocity(n: int = 1000):
    """Body-frame u, w along one period of the paper's helix reference (project default
    operating region for the row-3 fit). Computed once per ``n`` (read-only arrays): every
    :func:`known_phi` of a campaign's vehicles fits against the same samples, and sampling
    the reference point by point cost 9 ms a vehicle."""
    from armftc.model.references import Helix

    ref = Helix()
    period = 2 * np.pi / ref.omega
    u, w = np.empty(n), np.empty(n)
    for i, t in enumerate(np.linspace(0.0, period, n, endpoint=False)):
        smp = ref(t)
        c, s = np.cos(smp.eta[3]), np.sin(smp.eta[3])
        u[i] = c * smp.eta_dot[0] + s * smp.eta_dot[1]
        w[i] = smp.eta_dot[2]
    u.flags.writeable = False
    w.flags.writeable = False
    return u, w


def known_phi(params: AUVParams | None = None, *, heave_cross: float | None = None
              ) -> np.ndarray:
    """phi_bar: the 32 parameters that make Z phi_bar equal the nominal transformed model.

    Derived term by term from ``params`` (m_ii = diag of the 4-DOF M, d_i linear and
    k_i quadratic damping):

      M* = J M J^T gives the a-columns (m11 c^2 + m22 s^2, (m11 - m22) cs, ...);
      F* = J (C - M J^T J_dot + D) J^T has the 2x2 block R [[d1, (m11-m22) r],
      [(m11-m22) r, d2]] R^T and the yaw row [(m22 - m11) v c, (m22 - m11) v s, 0, d4];
      g* = J d(q).

    ``heave_cross`` is the coefficient of z_{3,26} = w|u|; by default the least-squares fit
    of Z_ww w|w| along the paper's helix reference (:func:`heave_cross_fit`).
    """
    p = AUVParams() if params is None else params
    m11, m22, m33, m44 = p.m4
    d1, d2, d3, d4 = p.d4_linear
    k1, k2, _, k4 = p.d4_quadratic
    dm = m11 - m22
    if heave_cross is None:
        heave_cross = heave_cross_fit(p, *_helix_body_velocity())
    phi = np.array([
        # row 1
        m11, m22, dm, 0.0, -2.0 * dm, d1, d2, dm, -dm, d1 - d2, k1, -k2,
        # row 2
        dm, m22, m11, dm, -dm, d1 - d2, 2.0 * dm, d2, d1, k1, k2,
        # row 3
        m33, d3, heave_cross,
        # row 4
        m44, -dm, -dm, 0.0, d4, k4,
    ])
    assert phi.shape == (N_PARAMS,)
    return phi
