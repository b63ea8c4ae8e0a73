"""What every plant shares: the actuator (saturation), the disturbance hook, read-outs.

A plant is stepped with a *body-frame* command tau = [X, Y, Z, N] (N, N, N, N m). The plant
saturates it element-wise at ``params.tau_max`` (the actuator), so the applied force is known
and logged, evaluates the disturbance on its own state, and integrates one step ``dt``.

Read-outs (world frame unless the name says body):
  t          simulated time, s
  eta        (4,) [x, y, z, psi] of the body origin, psi = continuous (unwrapped) yaw
  eta_dot    (4,) its time derivative
  nu         body velocity: (4,) [u, v, w, r] on 4-DOF plants, (6,) [u, v, w, p, q, r] on 6-DOF
  nu4        (4,) [u, v, w, r] as the 4-DOF controller sees it: J(psi)^-1 eta_dot
  position   (3,) world position of the body origin
  rpy        (3,) roll, pitch, continuous yaw (rad)
  quat       (4,) world orientation quaternion [w, x, y, z]
  tau_commanded, tau_applied, tau_disturbance   (4,) body-frame, last step
"""

from __future__ import annotations

import abc

import numpy as np

from armftc.model.disturbances import Disturbance
from armftc.errors import SimulationDivergedError
from armftc.model.kinematics import world_to_body
from armftc.model.params import AUVParams

__all__ = ["Plant", "as_vector"]


def as_vector(name: str, value, length: int) -> np.ndarray:
    """``value`` as a finite float64 array of shape (length,), else ValueError."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != (length,):
        raise ValueError(f"{name}: expected shape ({length},), found {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite values, found {arr}")
    return arr


def check_dt(dt) -> float:
    if not isinstance(dt, (int, float)) or not np.isfinite(dt) or dt <= 0:
        raise ValueError(f"dt: expected a finite step > 0 s, got {dt!r}")
    if dt > 0.1:
        raise ValueError(f"dt: {dt} s is too coarse for this model; use <= 0.1 s (1e-3 default)")
    return float(dt)


class Plant(abc.ABC):
    """Base class of the plants. Subclasses implement ``_reset`` and ``_integrate``."""

    #: Short name used by ``make_plant`` and in metrics.
    name: str = "plant"

    def __init__(self, params: AUVParams | None = None, *, dt: float = 1e-3,
                 disturbance: Disturbance | None = None):
        self.params = AUVParams() if params is None else params
        if not isinstance(self.params, AUVParams):
            raise ValueError(f"params: expected AUVParams, got {type(self.params).__name__}")
        self.dt = check_dt(dt)
        self.disturbance = disturbance
        self._tau_max = self.params.tau_max_array
        self.tau_commanded = np.zeros(4)
        self.tau_applied = np.zeros(4)
        self.tau_disturbance = np.zeros(4)
        self.t = 0.0
        self._n_steps = 0

    # --------------------------------------------------------------------- interface
    def reset(self, eta=(0.0, 0.0, 0.0, 0.0), nu=None) -> None:
        """Place the vehicle at world pose ``eta`` = [x, y, z, psi] with body velocity ``nu``
        (4 or, on 6-DOF plants, 6 values; default rest) and set t = 0."""
        eta = as_vector("eta", eta, 4)
        if nu is not None:
            nu = np.asarray(nu, dtype=float)
            if nu.shape not in self._nu_shapes():
                raise ValueError(f"nu: expected shape {' or '.join(map(str, self._nu_shapes()))}"
                                 f", found {nu.shape}")
            nu = as_vector("nu", nu, nu.shape[0])
        self.t = 0.0
        self._n_steps = 0
        self.tau_commanded = np.zeros(4)
        self.tau_applied = np.zeros(4)
        self.tau_disturbance = np.zeros(4)
        self._reset(eta, nu)

    def step(self, tau) -> None:
        """Advance one step ``dt`` under the body-frame command ``tau`` (4,), held constant
        over the step (zero-order hold) after saturation at ``params.tau_max``."""
        tau = np.asarray(tau, dtype=float)
        if tau.shape != (4,):
            raise ValueError(f"tau: expected shape (4,) body-frame [X, Y, Z, N], found {tau.shape}")
        if not np.all(np.isfinite(tau)):
            raise SimulationDivergedError(self.t, self.state_vector(),
                                          f"non-finite command tau = {tau}")
        self.tau_commanded = tau.copy()
        self.tau_applied = np.clip(tau, -self._tau_max, self._tau_max)
        self._integrate(self.tau_applied)
        self._n_steps += 1
        self.t = self._n_steps * self.dt  # a step count, so t does not drift with rounding
        state = self.state_vector()
        if not np.all(np.isfinite(state)):
            raise SimulationDivergedError(self.t, state)

    @property
    def steps_taken(self) -> int:
        """Plant steps since the last reset (the clock is ``steps_taken * dt``)."""
        return self._n_steps

    def kernel_advanced(self, steps: int, forces=None) -> None:
        """The compiled loop advanced this plant's arrays to ``steps`` steps since the reset;
        ``forces``: its last [tau_commanded, tau_applied, tau_disturbance] (12,), or None
        when it took no control step."""
        self._n_steps = steps
        self.t = steps * self.dt
        if forces is not None:
            self.tau_commanded = np.array(forces[0:4])
            self.tau_applied = np.array(forces[4:8])
            self.tau_disturbance = np.array(forces[8:12])

    def saturated(self) -> np.ndarray:
        """Boolean (4,): which axes were saturated in the last step (thrusters: every
        commanded axis when the allocation had to scale the command down)."""
        if getattr(self, "thrusters", None) is not None:
            return (self.allocation_scale < 1.0) & (self.tau_commanded != 0.0)
        return np.abs(self.tau_commanded) > self._tau_max

    # ------------------------------------------------------------ actuators and current
    def _init_effects(self, actuators, current, *, ctrl=None, act=None) -> None:
        """The kernels' Effects bundle ``fx`` (armftc.engine.layout) of this plant's thrusters
        (or the ideal actuator) and current; ``ctrl`` and ``act``: where the set-points and
        thrusts live (MjData's for the MuJoCo plant, own arrays otherwise)."""
        from armftc.vehicles.actuators import Thrusters
        from armftc.engine import effects as E
        from armftc.engine.layout import Effects, ThrusterArrays
        from armftc.model.environment import Current

        if actuators is not None and not isinstance(actuators, Thrusters):
            raise ValueError(f"actuators: expected None (ideal) or armftc.vehicles.actuators.Thrusters, "
                             f"got {type(actuators).__name__}")
        if current is not None and not isinstance(current, Current):
            raise ValueError(f"current: expected None or armftc.model.environment.Current, got "
                             f"{type(current).__name__}")
        self.thrusters, self.current = actuators, current
        self.faults, self.fault_aware = (), False
        if actuators is not None:
            th = actuators.kernel_args()
            n = actuators.n
        else:
            n = 1
            th = ThrusterArrays(np.zeros(E.TP_SIZE), np.zeros((6, 1)), np.zeros((4, 1)),
                                np.zeros(1), np.zeros(1), np.zeros((1, 4)), np.zeros(1),
                                np.zeros(1), np.zeros((E.FT_SIZE, 1)), np.zeros((4, 1)),
                                np.zeros(1), np.zeros((1, 10)), np.zeros((1, 10)))
        ctrl = np.zeros(n) if ctrl is None else ctrl
        act = np.zeros(n) if act is None else act
        cur, rng = (Current() if current is None else current).packed()
        self._fx = Effects(np.empty_like(cur), np.empty_like(rng), actuators is not None, th,
                           ctrl, act, np.zeros(6), np.zeros(4), np.zeros(E.AUX_SIZE))
        self._reset_effects()

    def _reset_effects(self) -> None:
        """The effects' state at t = 0: the current's initial value and generator, thrusts,
        set-points and forces 0, no command scaled down yet (scale 1)."""
        from armftc.engine import effects as E
        from armftc.model.environment import Current
        cur, rng = (Current() if self.current is None else self.current).packed()
        fx = self._fx
        fx.cur[:] = cur
        fx.rng[:] = rng
        for a in (fx.ctrl, fx.act, fx.ach, fx.tau_a, fx.aux):
            a[...] = 0.0
        fx.aux[E.AUX_SCALE] = 1.0
        if fx.th.tp[E.TP_FAULTS] != 0.0:          # healthy until the first fault begins
            th = fx.th
            th.tp[E.TP_MASK] = 0.0
            th.ft[E.FT_G] = 1.0
            th.ft[E.FT_B] = 0.0
            th.ft[E.FT_THRUST] = 0.0
            th.Bw[...] = th.Ba
            th.hw[...] = th.offsets
            th.gp[:, 0] = th.ft[E.FT_GAIN0]
            th.bp[:, 0] = 0.0

    def _actuator_params(self):
        """The model arrays that carry a thruster's fault: (actuator_gainprm, actuator_biasprm,
        actuator_biastype, the healthy biastype and biasprm) of the plant's own MuJoCo model,
        or None (the 4-DOF model: the kernel applies the fault to the thrust itself, and
        writes its gains into scratch arrays of the same shape)."""
        return None

    def set_faults(self, faults=(), *, aware: bool = False) -> None:
        """Give this plant's thrusters the faults ``faults`` (armftc.vehicles.faults:
        ThrusterFault or their text forms, ``()``: healthy) and an allocation that knows
        them (``aware``) or not, then reset the thrusters and the current (as before a run).
        Raises ValueError on the ideal actuator, for unknown thrusters, bad values, or an
        aware allocation left without the thrusters to span its axes."""
        import mujoco

        from armftc.engine import effects as E
        from armftc.vehicles.faults import as_faults, check_aware, fault_table

        faults = as_faults(faults)
        if self.thrusters is None:
            if faults or aware:
                raise ValueError("thruster faults need thrusters (actuators 'thrusters')")
            return
        if aware not in (True, False):
            raise ValueError(f"aware: expected True or False, got {aware!r}")
        fault_table(faults, self.thrusters)       # names, values, one fault a thruster
        if aware:
            check_aware(faults, self.thrusters)
        self._reset_effects()                     # the model's actuators healthy again
        base = self.thrusters.kernel_args()
        params = self._actuator_params()
        gp, bp = base.gp, base.bp
        if params is not None:
            gainprm, biasprm, biastype, healthy_type, healthy_prm = params
            biastype[:] = healthy_type
            biasprm[:] = healthy_prm
            if faults:
                gp, bp = gainprm, biasprm
                for f in faults:
                    i = self.thrusters.names.index(f.thruster)
                    if f.offset != 0.0:               # MuJoCo adds biasprm[0] from now on
                        biastype[i] = mujoco.mjtBias.mjBIAS_AFFINE
                        biasprm[i, :] = 0.0
        ft = fault_table(faults, self.thrusters, gp[:, 0].copy())
        tp = base.tp.copy()
        tp[E.TP_FAULTS] = 1.0 if faults else 0.0
        tp[E.TP_AWARE] = 1.0 if aware else 0.0
        self.faults, self.fault_aware = faults, bool(aware)
        self._fx = self._fx._replace(th=base._replace(tp=tp, ft=ft, Bw=base.Ba.copy(),
                                                      hw=base.offsets.copy(), gp=gp, bp=bp))
        self._reset_effects()

    @property
    def thrust(self) -> np.ndarray | None:
        """(n,) the thrusters' forces now (N), or None with the ideal actuator: their
        lagging thrusts, or with faults what the thrusters deliver of them now."""
        if self.thrusters is None:
            return None
        from armftc.engine import effects as E
        th = self._fx.th
        if th.tp[E.TP_FAULTS] == 0.0:
            return self._fx.act.copy()
        E.thrusters_faults(th, self.t)
        out = np.empty(self.thrusters.n)
        E.thrusters_delivered(th, self._fx.act, out)
        return out

    @property
    def thrust_setpoint(self) -> np.ndarray | None:
        """(n,) the allocation's set-points of the last step (N), or None."""
        return None if self.thrusters is None else self._fx.ctrl.copy()

    @property
    def wrench_achieved(self) -> np.ndarray:
        """(6,) body wrench [X, Y, Z, K, M, N] that the thrusters produced in the last step
        (the ideal actuator: the clipped command, K = M = 0)."""
        if self.thrusters is None:
            w = np.zeros(6)
            w[[0, 1, 2, 5]] = self.tau_applied
            return w
        return self._fx.ach.copy()

    @property
    def allocation_scale(self) -> float:
        """The last step's allocation scale: 1 when the command was achievable."""
        return float(self._fx.aux[0]) if self.thrusters is not None else 1.0

    @property
    def current_velocity(self) -> np.ndarray:
        """(3,) the water's world velocity now (m/s)."""
        return self._fx.cur[0:3].copy()

    def disturbance_force(self, t: float, eta: np.ndarray, nu4: np.ndarray) -> np.ndarray:
        if self.disturbance is None:
            return np.zeros(4)
        return np.asarray(self.disturbance(t, eta, nu4), dtype=float)

    def state_vector(self) -> np.ndarray:
        """[eta, nu] for error messages and determinism checks."""
        return np.concatenate([self.eta, self.nu])

    # ----------------------------------------------------------- for subclasses
    def _nu_shapes(self) -> tuple[tuple[int, ...], ...]:
        return ((4,),)

    @abc.abstractmethod
    def _reset(self, eta: np.ndarray, nu: np.ndarray | None) -> None: ...

    @abc.abstractmethod
    def _integrate(self, tau_applied: np.ndarray) -> None:
        """Advance the state from ``self.t`` by ``self.dt`` (the base class advances t) and
        set ``self.tau_disturbance``."""

    @property
    @abc.abstractmethod
    def eta(self) -> np.ndarray: ...

    @property
    @abc.abstractmethod
    def eta_dot(self) -> np.ndarray: ...

    @property
    @abc.abstractmethod
    def nu(self) -> np.ndarray: ...

    @property
    def nu4(self) -> np.ndarray:
        """(4,) [u, v, w, r] as the 4-DOF controller sees it: J(psi)^-1 eta_dot."""
        return world_to_body(self.eta[3], self.eta_dot)

    @property
    def position(self) -> np.ndarray:
        return self.eta[:3].copy()

    @property
    def rpy(self) -> np.ndarray:
        return np.array([0.0, 0.0, self.eta[3]])

    @property
    def quat(self) -> np.ndarray:
        half = 0.5 * self.eta[3]
        return np.array([np.cos(half), 0.0, 0.0, np.sin(half)])
