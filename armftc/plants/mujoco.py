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
from armftc.engine import effects, kernels
from armftc.engine.layout import ENV_FREE, HP_ADDED_MASS, SMALL_YAW, VEC_QACC
from armftc.model.hydrodynamics import Hydrodynamics
from armftc.model.params import DOF4, AUVParams
from armftc.plants.base import Plant
from armftc.vehicles.vehicle import DEFAULT_MODELS, Vehicle, write_params

__all__ = ["MujocoPlant", "DEFAULT_MODELS", "WRENCH_PATHS"]

#: Where the hydrodynamic wrench goes: MuJoCo's ``xfrc_applied`` of the body (the default,
#: so that MuJoCo's own tools see it) or the equivalent joint force ``qfrc_applied``.
WRENCH_PATHS = ("xfrc", "qfrc")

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
      thrusters: an :class:`~armftc.vehicles.actuators.Thrusters` of the model's actuators: the
        command is allocated to them each step and their lagging thrust moves the vehicle
        (None: the ideal per-axis clip at ``params.tau_max``, docs/model.md section 12).
      current: an :class:`~armftc.model.environment.Current` of the water (None: still water).
      wrench: where the hydrodynamic wrench goes: "xfrc" (``data.xfrc_applied`` of the
        body, at its centre of mass; the default) or "qfrc" (``data.qfrc_applied``).

    Read-outs besides the base class's: ``nu6`` (6,) body velocity [u, v, w, p, q, r] at the
    origin (p = q = 0 on the 4-DOF model), ``model`` / ``data`` (for renderers), and
    ``qacc_solved`` (the coupled solve of the last step).

    ``free_closed_form``: whether a step solves the added-mass coupling in closed form (a
    free body, its free joint the model's only joint, at the body origin, without armature:
    T = diag(R^T, I) and the body-frame mass matrix is constant, factored at each reset;
    armftc.engine.mujoco_step) rather than through MuJoCo's Jacobians, their rate and the
    joint-space mass matrix each step. The two agree to round-off; set it False and reset
    to step through the Jacobians.

    Raises:
      ValueError: bad ``dof``, missing or malformed model file, a model without the body.
      SimulationDivergedError: MuJoCo raised a warning or the state became non-finite.
    """

    def __init__(self, params=None, *, dt: float = 1e-3, disturbance=None, dof: int = 6,
                 model_path: str | Path | None = None, vehicle: Vehicle | None = None,
                 thrusters=None, current=None, wrench: str = "xfrc"):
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
        if wrench not in WRENCH_PATHS:
            raise ValueError(f"wrench: expected one of {', '.join(WRENCH_PATHS)}, got {wrench!r}")
        self.wrench_path = wrench
        model = copy.copy(vehicle.model)              # the plant's own: timestep, integrator
        model.opt.timestep = self.dt
        model.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
        self.model = model
        self.data = mujoco.MjData(model)
        mujoco.mj_setConst(model, self.data)          # derived constants of the new inertia

        nv = model.nv
        self.nv = nv
        self.hydrodynamics = Hydrodynamics(self.params)
        self._hp = self.hydrodynamics.packed
        self._wsv = kernels.mj_workspace(nv)
        d = self.data
        # live views of the data that the kernels read and write (MjData never reallocates)
        self._views = (d.qvel, d.qfrc_applied, d.qfrc_passive, d.qfrc_bias, d.xpos, d.xmat,
                       d.warning.number)
        self._env = np.zeros(kernels.ENV_SIZE)
        self._env[kernels.ENV_XFRC] = 1.0 if wrench == "xfrc" else 0.0
        self._env[kernels.ENV_ACTUATED] = 1.0 if model.nu > 0 else 0.0
        self._mjx = (self._env, d.xfrc_applied, d.xipos, d.qfrc_actuator)
        self.free_closed_form = self._is_free_body()
        if thrusters is not None and (thrusters.n != model.nu):
            raise ValueError(f"thrusters: {thrusters.n} thrusters for a model with {model.nu} "
                             f"actuators")
        self._init_effects(thrusters, current,
                           ctrl=d.ctrl if thrusters is not None else None,
                           act=d.act if thrusters is not None else None)
        self._buf = np.zeros(16)                  # eta, eta_dot, nu4, rpy of the read-out
        self._bias0 = (model.actuator_biastype.copy(), model.actuator_biasprm.copy())
        self.reset()

    def _is_free_body(self) -> bool:
        """Whether the body steps in closed form (armftc.engine.mujoco_step, "a free body"):
        the model's only joint is the body's free joint, at its origin, on dofs 0-5, without
        armature (which would make the body-frame mass matrix depend on the attitude)."""
        m, b = self.model, self._body
        if self.dof != 6 or m.nv != 6 or m.njnt != 1 or m.body_jntnum[b] != 1:
            return False
        j = int(m.body_jntadr[b])
        return bool(m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE and m.jnt_dofadr[j] == 0
                    and m.body_parentid[b] == 0 and not np.any(m.jnt_pos[j])
                    and not np.any(m.dof_armature))

    def set_params(self, params) -> None:
        """Simulate another vehicle on the same model: write the rigid body of ``params``
        into this plant's model (as :meth:`Vehicle.load` does), its hydrodynamics and
        thrust limits, then reset. A batch reuses one plant per thread this way."""
        if not isinstance(params, AUVParams):
            raise ValueError(f"params: expected AUVParams, got {type(params).__name__}")
        write_params(self.model, self._body, params)
        mujoco.mj_setConst(self.model, self.data)
        self.params = params
        self._tau_max = params.tau_max_array
        self.hydrodynamics = Hydrodynamics(params)
        self._hp = self.hydrodynamics.packed
        self.reset()

    def _actuator_params(self):
        m = self.model
        return (m.actuator_gainprm, m.actuator_biasprm, m.actuator_biastype) + self._bias0

    def _bundle(self):
        """The kernels' Mujoco bundle (armftc.engine.layout) of this plant."""
        from armftc.engine import layout as Y
        qvel, qfrc_applied, qfrc_passive, qfrc_bias, xpos, xmat, warning = self._views
        return Y.Mujoco(self.model._address, self.data._address, self._body, self.nv, qvel,
                        qfrc_applied, qfrc_passive, qfrc_bias, xpos, xmat, self.data.xquat,
                        warning, self._hp, self._wsv, self._mjx)

    def kernel_args(self) -> tuple:
        """The compiled loop's plant arguments (:mod:`armftc.engine.loop`): MuJoCo's model and
        data by address, live views of the data, this plant's arrays and its per-axis
        limits."""
        from armftc.engine import layout as Y
        from armftc.engine import loop as L
        return Y.PlantArgs(Y.PLANT_MUJOCO, L.NO_SIMPLIFIED, self._bundle(), self._fx,
                           self._tau_max)

    # ------------------------------------------------------------------ state
    def _nu_shapes(self):
        return ((4,), (6,)) if self.dof == 6 else ((4,),)

    def _reset(self, eta, nu):
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self._reset_effects()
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
        for a in self._wsv:
            a[...] = 0.0
        self._set_yaw(psi)
        self.prepare()                            # T of the new pose
        if self._env[ENV_FREE]:
            R = d.xmat[self._body].reshape(3, 3)      # qvel = T^-1 nu = [R nu_v; nu_omega]
            d.qvel[:] = np.concatenate([R @ nu6[:3], nu6[3:]])
        else:
            rows = list(range(6)) if self.dof == 6 else list(DOF4)
            d.qvel[:] = np.linalg.solve(self._T[rows], nu6[rows])
        self._set_yaw(psi)
        self.prepare()                            # and the read-outs of the new velocity

    @property
    def _T(self) -> np.ndarray:
        return self._wsv.T

    def _set_yaw(self, psi: float) -> None:
        self._wsv.small[SMALL_YAW] = psi          # the workspace's continuous yaw

    def prepare(self) -> None:
        """``mj_step1`` at the current state and the read-outs of it (T, the body velocity,
        the continuous yaw): done after every reset and step, so that ``data`` holds the
        kinematics of the state it shows (bodies and cameras, for a renderer). Call it after
        writing ``data.qpos`` or ``data.qvel``, or the model's inertia, by hand.

        On a free body (``free_closed_form``) it also factors the constant body-frame mass
        matrix M_RB + M_A that the steps solve with; should that not be positive definite,
        the plant steps through the Jacobians, whose solve reports it."""
        qvel, _, _, _, xpos, xmat, _ = self._views
        ma, da = self.model._address, self.data._address
        env = self._env
        env[ENV_FREE] = 0.0
        if self.free_closed_form:
            kernels.mj_prepare(ma, da, self._body, qvel, xpos, xmat, self.nv, self._wsv, True)
            rank = kernels.mj_free_factor(ma, da, self._body, xmat,
                                          self._hp[HP_ADDED_MASS:HP_ADDED_MASS + 6],
                                          self._wsv)
            if rank == 6:
                env[ENV_FREE] = 1.0
                return
        kernels.mj_prepare(ma, da, self._body, qvel, xpos, xmat, self.nv, self._wsv, False)

    # ------------------------------------------------------------------ stepping
    def _integrate(self, tau):
        if self.disturbance is None:
            tau_u = np.zeros(4)
        else:
            tau_u = self.disturbance_force(self.t, self.eta, self.nu4)
        self.tau_disturbance = tau_u
        status = effects.mj_step_full(self._bundle(), self.t,
                                      np.ascontiguousarray(self.tau_commanded, dtype=float),
                                      self._tau_max, np.ascontiguousarray(tau_u, dtype=float),
                                      self.dt, self._fx)
        self.tau_applied = self._fx.tau_a.copy()
        if status:
            self.raise_status(status, self.t + self.dt)

    def raise_status(self, status: int, t: float) -> None:
        """The error of a kernel status (:data:`armftc.engine.layout.STATUS`) at time t."""
        from armftc.engine.layout import ST_MUJOCO_WARNING, ST_NOT_POSITIVE_DEFINITE
        d = self.data
        if status == ST_MUJOCO_WARNING:
            names = [mujoco.mjtWarning(i).name for i, n in enumerate(d.warning.number) if n]
            raise SimulationDivergedError(t, self.state_vector(),
                                          f"MuJoCo warning {', '.join(names)}")
        if status == ST_NOT_POSITIVE_DEFINITE:
            raise np.linalg.LinAlgError(
                "joint-space mass matrix with added mass is not positive definite")
        raise SimulationDivergedError(t, self.state_vector())

    def _readout(self) -> np.ndarray:
        b = self._buf
        _, _, _, _, xpos, xmat, _ = self._views
        kernels.mj_readout(self._body, self.dof == 6, xpos, xmat, self.data.xquat, self._wsv,
                           self.nv, b[0:4], b[4:8], b[8:12], b[12:16])
        return b

    # ------------------------------------------------------------------ read-outs
    @property
    def qacc_solved(self) -> np.ndarray:
        """(nv,) generalized acceleration from the coupled solve of the last step."""
        return self._wsv.vecs[VEC_QACC].copy()

    @property
    def nu6(self) -> np.ndarray:
        """(6,) body velocity [u, v, w, p, q, r] of the origin (body frame)."""
        return kernels.mj_nu6(self._wsv).copy()

    @property
    def nu(self) -> np.ndarray:
        """Body velocity: (6,) [u, v, w, p, q, r] for dof=6, (4,) [u, v, w, r] for dof=4."""
        nu6 = kernels.mj_nu6(self._wsv)
        return nu6.copy() if self.dof == 6 else nu6[list(DOF4)]

    @property
    def position(self) -> np.ndarray:
        """(3,) world position of the body origin."""
        return self.data.xpos[self._body].copy()

    @property
    def eta(self) -> np.ndarray:
        """(4,) world [x, y, z, psi] of the origin; psi = ZYX yaw, continuous."""
        return self._readout()[0:4].copy()

    @property
    def rpy(self) -> np.ndarray:
        """(3,) ZYX roll, pitch and continuous yaw (rad)."""
        return self._readout()[12:16][:3].copy()

    @property
    def eta_dot(self) -> np.ndarray:
        """(4,) world [x_dot, y_dot, z_dot, psi_dot]; psi_dot is the ZYX Euler rate
        (q sin(roll) + r cos(roll)) / cos(pitch), equal to r only when roll = pitch = 0."""
        return self._readout()[4:8].copy()

    @property
    def nu4(self) -> np.ndarray:
        """(4,) [u, v, w, r] as the 4-DOF controller sees it: J(psi)^-1 eta_dot."""
        return self._readout()[8:12].copy()

    @property
    def quat(self) -> np.ndarray:
        """(4,) world orientation [w, x, y, z]."""
        return self.data.xquat[self._body].copy()
