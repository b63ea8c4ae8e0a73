"""The vehicle as a MuJoCo body: 6-DOF free body ("mujoco") or 4-DOF slides + yaw hinge
("mujoco-4dof"), with the hydrodynamics of docs/model.md section 8 applied by armftc.

MuJoCo integrates the rigid body (mass, inertia and CG written from
:class:`~armftc.model.params.AUVParams`, weight as gravity at the CG). Everything hydrodynamic,
exact added mass included, comes from :mod:`armftc.model.hydrodynamics` and enters as a joint force
each step:

1. ``mj_step1``: kinematics, joint-space inertia M_q and bias forces qfrc_bias (gravity,
   rigid-body Coriolis) at the current state.
2. Body velocity Jacobian at the origin, T = [R^T jacp; R^T jacr] (``mj_jac``), so that
   nu = T qvel, and the velocity-product term b = [R^T jacp_dot qvel - w x v;
   R^T jacr_dot qvel] (``mj_jacDot``; -w x v from differentiating a body-frame velocity), so
   that nu_dot = T qacc + b. Written once on the Jacobians, the same code serves the free
   joint and the slides + hinge.
3. Coupled solve (M_q + T^T M_A T) qacc = T^T (w_nonacc - M_A b) + qfrc_passive - qfrc_bias,
   then qfrc_applied = T^T (w_nonacc - M_A nu_dot): no acceleration from a previous step, so
   it is stable for any added/rigid mass ratio (:class:`~armftc.model.hydrodynamics.AddedMassCoupling`).
4. ``mj_step2``: MuJoCo's qacc equals the solved one to round-off; it integrates.

Integrator: MuJoCo's semi-implicit Euler (``integrator="Euler"``, forced on the compiled
model). The step1 / step2 split supports only the single-step integrators; RK4 would silently
fall back to Euler there, and implicit / implicitfast would differentiate only the engine's
own velocity forces, not the hydrodynamics applied here, and overwrite qacc with their own
solve. Euler is first order: the agreement with the RK4 numpy plant is O(dt).
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import mujoco
import numpy as np

from armftc.errors import SimulationDivergedError
from previous.hydrodynamics import AddedMassCoupling, Hydrodynamics
from armftc.model.params import DOF4
from previous.plants_base import Plant
from armftc.vehicles.vehicle import DEFAULT_MODELS, Vehicle

__all__ = ["MujocoPlant", "DEFAULT_MODELS"]

_TWO_PI = 2.0 * math.pi


class MujocoPlant(Plant):
    """AUV simulated by MuJoCo with armftc's hydrodynamics (see the module docstring).

    Args:
      params: :class:`~armftc.model.params.AUVParams` (default: the paper's vehicle). Mass,
        inertia and CG are written into the compiled model; gravity is ``params.gravity``.
      dt: physics step in s (becomes the model's timestep).
      disturbance: body-frame tau_u(t, eta, nu4), applied at the origin as tau - tau_u,
        evaluated at the start of each step.
      dof: 6 (free body, name "mujoco") or 4 (slides + yaw hinge, name "mujoco-4dof").
      model_path: MJCF file to load instead of ``models/auv.xml`` / ``models/auv_4dof.xml``;
        it needs a body named "auv" with a free joint (dof=6) or x, y, z slides and a yaw
        hinge through the body origin (dof=4).
      vehicle: a :class:`~armftc.vehicles.vehicle.Vehicle` (model and parameters) instead of
        ``params`` and ``model_path``; the plant simulates a copy of its model, so the same
        vehicle can be handed to the recording's hull shapes and the renderer.

    Read-outs besides the base class's: ``nu6`` (6,) body velocity [u, v, w, p, q, r] at the
    origin (p = q = 0 on the 4-DOF model), ``model`` / ``data`` (for renderers), and
    ``qacc_solved`` (the coupled solve of the last step).

    Raises:
      ValueError: bad ``dof``, missing or malformed model file, a model without the body.
      SimulationDivergedError: MuJoCo raised a warning or the state became non-finite.
    """

    def __init__(self, params=None, *, dt: float = 1e-3, disturbance=None, dof: int = 6,
                 model_path: str | Path | None = None, vehicle: Vehicle | None = None):
        if dof not in DEFAULT_MODELS:
            raise ValueError(f"dof: expected 6 (free body) or 4 (slides + yaw hinge), got {dof!r}")
        if vehicle is None:
            vehicle = Vehicle.load(model_path, params=params, dof=dof)
        elif not isinstance(vehicle, Vehicle):
            raise ValueError(f"vehicle: expected an armftc.Vehicle, got {type(vehicle).__name__}")
        elif model_path is not None or params is not None:
            raise ValueError("give either vehicle, or model_path / params, not both: the "
                             "vehicle already holds its model and parameters")
        super().__init__(vehicle.params, dt=dt, disturbance=disturbance)
        self.dof = dof
        self.name = "mujoco" if dof == 6 else "mujoco-4dof"
        self.vehicle = vehicle
        self.model_file = vehicle.path
        self._body = vehicle.body_id
        want = "slides+yaw" if dof == 4 else "free"
        if vehicle.layout != want:
            what = ("one free joint" if dof == 6 else
                    "x, y, z slide joints followed by a yaw hinge through the body origin")
            raise ValueError(f"model {self.model_file}: body {vehicle.body!r} must have {what} "
                             f"(dof={dof}); found joint types {vehicle.joint_types()}, "
                             f"nv={vehicle.model.nv}")
        model = copy.copy(vehicle.model)              # the plant's own: timestep, integrator
        model.opt.timestep = self.dt
        model.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
        self.model = model
        self.data = mujoco.MjData(model)
        mujoco.mj_setConst(model, self.data)          # derived constants of the new inertia

        p = self.params
        nv = model.nv
        self.hydrodynamics = Hydrodynamics(p)
        self._coupling = AddedMassCoupling(p.added_mass, nv)
        self._jacp = np.zeros((3, nv))
        self._jacr = np.zeros((3, nv))
        self._jacp_dot = np.zeros((3, nv))
        self._jacr_dot = np.zeros((3, nv))
        self._T = np.zeros((6, nv))
        self._b = np.zeros(6)
        self._tmp3 = np.zeros(3)
        self._force = np.zeros(6)
        self._wrench = np.zeros(6)
        self._mass = np.zeros((nv, nv))
        self._qfrc_other = np.zeros(nv)
        self._nu6 = np.zeros(6)
        self._vel_world = np.zeros(3)
        self._yaw = 0.0
        self.reset()

    # ------------------------------------------------------------------ state
    def _nu_shapes(self):
        return ((4,), (6,)) if self.dof == 6 else ((4,),)

    def _reset(self, eta, nu):
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        x, y, z, psi = (float(v) for v in eta)
        if self.dof == 6:
            d.qpos[:] = (x, y, z, math.cos(psi / 2), 0.0, 0.0, math.sin(psi / 2))
        else:
            d.qpos[:] = (x, y, z, psi)
        nu6 = np.zeros(6)
        if nu is not None:
            if nu.shape == (4,):
                nu6[list(DOF4)] = nu
            else:
                nu6[:] = nu
        self._yaw = psi
        self._update_jacobian()
        rows = list(range(6)) if self.dof == 6 else list(DOF4)
        d.qvel[:] = np.linalg.solve(self._T[rows], nu6[rows])
        self._read_state()
        self._coupling.qacc[:] = 0.0

    def _update_jacobian(self) -> None:
        """Kinematics of the current qpos (bodies, cameras and lights, so that a renderer
        can draw ``data`` as it is) and T = [R^T jacp; R^T jacr] at the body origin."""
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_camlight(m, d)
        self._jacobian()

    def _jacobian(self) -> None:
        d, b = self.data, self._body
        mujoco.mj_jac(self.model, d, self._jacp, self._jacr, d.xpos[b], b)
        R = d.xmat[b].reshape(3, 3)
        np.matmul(R.T, self._jacp, out=self._T[:3])
        np.matmul(R.T, self._jacr, out=self._T[3:])

    def _read_state(self) -> None:
        """Body velocity and continuous yaw from the (current) position stage."""
        d = self.data
        np.matmul(self._T, d.qvel, out=self._nu6)
        np.matmul(self._jacp, d.qvel, out=self._vel_world)
        R = d.xmat[self._body]
        raw = math.atan2(R[3], R[0])                 # ZYX yaw, wrapped to (-pi, pi]
        self._yaw += (raw - self._yaw + math.pi) % _TWO_PI - math.pi

    # ------------------------------------------------------------------ stepping
    def _integrate(self, tau):
        m, d, b = self.model, self.data, self._body
        if self.disturbance is None:
            tau_u = np.zeros(4)
        else:
            tau_u = self.disturbance_force(self.t, self.eta, self.nu4)
        self.tau_disturbance = tau_u

        mujoco.mj_step1(m, d)
        self._jacobian()
        mujoco.mj_jacDot(m, d, self._jacp_dot, self._jacr_dot, d.xpos[b], b)
        qvel = d.qvel
        R = d.xmat[b].reshape(3, 3)
        nu = self._nu6
        np.matmul(self._T, qvel, out=nu)
        # b = nu_dot - T qacc
        bb = self._b
        np.matmul(self._jacp_dot, qvel, out=self._tmp3)
        np.matmul(R.T, self._tmp3, out=bb[:3])
        np.matmul(self._jacr_dot, qvel, out=self._tmp3)
        np.matmul(R.T, self._tmp3, out=bb[3:])
        u, v, w, p, q, r = nu.tolist()
        bb[0] -= q * w - r * v                        # - (omega x v)
        bb[1] -= r * u - p * w
        bb[2] -= p * v - q * u

        f = self._force
        f[0] = tau[0] - tau_u[0]
        f[1] = tau[1] - tau_u[1]
        f[2] = tau[2] - tau_u[2]
        f[5] = tau[3] - tau_u[3]
        wrench = self.hydrodynamics.nonacc_wrench(nu, R[2], f, out=self._wrench)

        mujoco.mj_fullM(m, d, self._mass)
        np.subtract(d.qfrc_passive, d.qfrc_bias, out=self._qfrc_other)
        d.qfrc_applied[:] = self._coupling.solve(self._mass, self._T, bb, wrench,
                                                 self._qfrc_other)
        mujoco.mj_step2(m, d)

        if d.warning.number.any():
            names = [mujoco.mjtWarning(i).name for i, n in enumerate(d.warning.number) if n]
            raise SimulationDivergedError(self.t + self.dt, self.state_vector(),
                                          f"MuJoCo warning {', '.join(names)}")
        self._update_jacobian()
        self._read_state()

    # ------------------------------------------------------------------ read-outs
    @property
    def qacc_solved(self) -> np.ndarray:
        """(nv,) generalized acceleration from the coupled solve of the last step."""
        return self._coupling.qacc.copy()

    @property
    def nu6(self) -> np.ndarray:
        """(6,) body velocity [u, v, w, p, q, r] of the origin (body frame)."""
        return self._nu6.copy()

    @property
    def nu(self) -> np.ndarray:
        """Body velocity: (6,) [u, v, w, p, q, r] for dof=6, (4,) [u, v, w, r] for dof=4."""
        return self._nu6.copy() if self.dof == 6 else self._nu6[list(DOF4)]

    @property
    def position(self) -> np.ndarray:
        """(3,) world position of the body origin."""
        return self.data.xpos[self._body].copy()

    @property
    def eta(self) -> np.ndarray:
        """(4,) world [x, y, z, psi] of the origin; psi = ZYX yaw, continuous."""
        x, y, z = self.data.xpos[self._body]
        return np.array([x, y, z, self._yaw])

    @property
    def rpy(self) -> np.ndarray:
        """(3,) ZYX roll, pitch and continuous yaw (rad)."""
        R = self.data.xmat[self._body]
        roll = math.atan2(R[7], R[8])
        pitch = math.asin(max(-1.0, min(1.0, -R[6])))
        return np.array([roll, pitch, self._yaw])

    @property
    def eta_dot(self) -> np.ndarray:
        """(4,) world [x_dot, y_dot, z_dot, psi_dot]; psi_dot is the ZYX Euler rate
        (q sin(roll) + r cos(roll)) / cos(pitch), equal to r only when roll = pitch = 0."""
        R = self.data.xmat[self._body]
        roll = math.atan2(R[7], R[8])
        cp = math.sqrt(R[7] * R[7] + R[8] * R[8])    # cos(pitch) >= 0
        q, r = self._nu6[4], self._nu6[5]
        psi_dot = (q * math.sin(roll) + r * math.cos(roll)) / cp if cp > 1e-12 else math.nan
        vx, vy, vz = self._vel_world
        return np.array([vx, vy, vz, psi_dot])

    @property
    def quat(self) -> np.ndarray:
        """(4,) world orientation [w, x, y, z]."""
        return self.data.xquat[self._body].copy()
