"""Hydrodynamic loads of the 6-DOF vehicle (docs/model.md section 8): where the added mass lives.

About the body origin (centre of buoyancy, hydrodynamic reference point), in the body frame
(FLU), with nu = [v, w] = [u, v, w, p, q, r]:

    (M_RB + M_A) nu_dot + C_RB(nu) nu + C_A(nu) nu + D nu + d(nu) + g(eta) + tau_u = tau

The rigid-body terms (M_RB, C_RB and the weight at the centre of gravity) belong to the
physics engine. This module supplies everything else as a body-frame wrench on the origin:

* ``w_nonacc(nu)`` = tau - tau_u - C_A(nu) nu - D nu - d(nu) + B R^T e_z, the part that does
  not depend on the acceleration, with the Kirchhoff added-mass Coriolis term
  C_A(nu) nu = [w x (M_A11 v); w x (M_A22 w) + v x (M_A11 v)] (M_A = diag(added_mass)),
  linear plus quadratic diagonal drag, buoyancy B upward at the origin and the thrust
  [X, Y, Z, 0, 0, N] minus the disturbance, both at the origin;
* the added-mass reaction -M_A nu_dot, which depends on the acceleration being computed.

Exact added mass (no acceleration from the previous step): with T (6 x nv) mapping the
generalized velocity to nu (nu = T qvel) and b the velocity-product term
(nu_dot = T qacc + b), the total wrench w = w_nonacc - M_A (T qacc + b) enters joint space as
T^T w. The engine's equation M_q qacc + qfrc_bias = qfrc_applied then becomes

    (M_q + T^T M_A T) qacc = T^T (w_nonacc - M_A b) - qfrc_bias            (coupled solve)

and the joint force handed back to the engine is qfrc_applied = T^T (w_nonacc - M_A nu_dot),
with nu_dot from that solve, so the engine's own qacc equals the solved one to round-off.
See :class:`AddedMassCoupling` and :mod:`armftc.plants.mujoco` for how T and b are obtained.
"""

from __future__ import annotations

import numpy as np

from armftc.engine import kernels
from armftc.engine import layout as L
from armftc.model.params import AUVParams

__all__ = ["Hydrodynamics", "AddedMassCoupling", "kinetic_energy", "hydro_params"]


def hydro_params(params: AUVParams) -> np.ndarray:
    """The packed hydrodynamic parameters ``hp`` of the kernels (HP_SIZE,): added mass (6),
    linear (6) and quadratic (6) drag, buoyancy B (N), displaced mass B / g (kg), at the
    offsets HP_* of :mod:`armftc.engine.layout`."""
    hp = np.zeros(L.HP_SIZE)
    hp[L.HP_ADDED_MASS:L.HP_ADDED_MASS + 6] = params.added_mass
    hp[L.HP_LINEAR:L.HP_LINEAR + 6] = params.linear_damping
    hp[L.HP_QUADRATIC:L.HP_QUADRATIC + 6] = params.quadratic_damping
    hp[L.HP_B] = params.buoyancy_force
    hp[L.HP_B_OVER_G] = float(params.buoyancy_force) / float(params.gravity)
    return hp


def _vec6(name: str, value) -> np.ndarray:
    arr = np.ascontiguousarray(value, dtype=float)
    if arr.shape != (6,):
        raise ValueError(f"{name}: expected shape (6,), found {arr.shape}")
    return arr


class Hydrodynamics:
    """Acceleration-independent hydrodynamic wrench and the added-mass matrix of ``params``.

    ``added_mass`` (6,) is the diagonal of M_A about the origin in kg and kg m^2;
    ``linear_damping``, ``quadratic_damping`` (6,) and ``buoyancy`` (N) come from
    :class:`~armftc.model.params.AUVParams`. The arithmetic is that of the compiled kernels
    (:func:`armftc.engine.kernels.nonacc_wrench`), which the plants step with.
    """

    def __init__(self, params: AUVParams):
        self.params = params
        self.packed = hydro_params(params)
        self.added_mass = self.packed[L.HP_ADDED_MASS:L.HP_ADDED_MASS + 6].copy()
        self.linear_damping = self.packed[L.HP_LINEAR:L.HP_LINEAR + 6].copy()
        self.quadratic_damping = self.packed[L.HP_QUADRATIC:L.HP_QUADRATIC + 6].copy()
        self.buoyancy = float(self.packed[L.HP_B])

    def added_mass_coriolis(self, nu) -> np.ndarray:
        """C_A(nu) nu = [w x (M_A11 v); w x (M_A22 w) + v x (M_A11 v)], body frame (6,)."""
        out = np.empty(6)
        kernels.added_mass_coriolis(self.added_mass, _vec6("nu", nu), out)
        return out

    def damping(self, nu) -> np.ndarray:
        """D nu + d(nu): linear plus quadratic drag (diagonal), body frame (6,)."""
        out = np.empty(6)
        kernels.damping(self.packed, _vec6("nu", nu), out)
        return out

    def nonacc_wrench(self, nu, up_body, force, out: np.ndarray | None = None) -> np.ndarray:
        """w_nonacc = force - C_A(nu) nu - D nu - d(nu) + B up_body, body frame (6,).

        Args:
          nu: (6,) body velocity [u, v, w, p, q, r] at the origin.
          up_body: (3,) world up (+z) expressed in the body frame, R^T e_z.
          force: (6,) body-frame wrench at the origin from thrust and disturbance,
            [X - X_u, Y - Y_u, Z - Z_u, 0, 0, N - N_u].
          out: optional (6,) buffer.
        """
        if out is None:
            out = np.empty(6)
        up = np.ascontiguousarray(up_body, dtype=float)
        if up.shape != (3,):
            raise ValueError(f"up_body: expected shape (3,), found {up.shape}")
        kernels.nonacc_wrench(self.packed, _vec6("nu", nu), up, _vec6("force", force), out)
        return out


class AddedMassCoupling:
    """The coupled solve of the module docstring for an engine with ``nv`` generalized
    velocities: joint-space added mass T^T M_A T and the force that realises it
    (:func:`armftc.engine.kernels.coupled_solve`, which the plants step with).
    """

    def __init__(self, added_mass, nv: int):
        self.added_mass = np.array(added_mass, dtype=float)
        self.nv = int(nv)
        self.matrix = np.empty((nv, nv))     # M_q + T^T M_A T (its Cholesky factor after solve)
        self._w = np.empty(6)
        self._rhs = np.empty(nv)
        self.qacc = np.zeros(nv)             # solved generalized acceleration
        self.nu_dot = np.zeros(6)            # body acceleration T qacc + b
        self.qfrc = np.zeros(nv)             # T^T (w_nonacc - M_A nu_dot)

    def solve(self, mass_matrix, T, b, w_nonacc, qfrc_other) -> np.ndarray:
        """Solve (M_q + T^T M_A T) qacc = T^T (w_nonacc - M_A b) + qfrc_other.

        Args:
          mass_matrix: (nv, nv) the engine's joint-space inertia M_q (rigid body).
          T: (6, nv) body velocity Jacobian at the origin, nu = T qvel.
          b: (6,) velocity-product term, nu_dot = T qacc + b.
          w_nonacc: (6,) acceleration-independent hydrodynamic wrench (body frame).
          qfrc_other: (nv,) the engine's other smooth forces, qfrc_passive - qfrc_bias
            (gravity and rigid-body Coriolis are inside qfrc_bias).

        Returns ``qfrc`` (nv,): the joint force T^T (w_nonacc - M_A nu_dot) to hand to the
        engine as qfrc_applied; ``qacc`` and ``nu_dot`` are kept as attributes.
        """
        f = lambda x: np.ascontiguousarray(x, dtype=float)  # noqa: E731
        rank = kernels.coupled_solve(self.nv, self.added_mass, f(mass_matrix), f(T), f(b),
                                     f(w_nonacc), f(qfrc_other),
                                     (self.matrix, self._w, self._rhs), self.qacc,
                                     self.nu_dot, self.qfrc)
        if rank < self.nv:
            raise np.linalg.LinAlgError(
                f"joint-space mass matrix with added mass is not positive definite "
                f"(rank {rank} < {self.nv})")
        return self.qfrc


def kinetic_energy(params: AUVParams, nu) -> np.ndarray:
    """nu^T (M_RB + M_A) nu / 2 about the origin (rigid body plus added mass), nu (..., 6)."""
    nu = np.asarray(nu, dtype=float)
    return 0.5 * np.einsum("...i,ij,...j->...", nu, params.mass_matrix, nu)
