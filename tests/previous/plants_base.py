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

from previous.disturbances import Disturbance
from armftc.errors import SimulationDivergedError
from previous.kinematics import world_to_body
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

    def saturated(self) -> np.ndarray:
        """Boolean (4,): which axes were saturated in the last step."""
        return np.abs(self.tau_commanded) > self._tau_max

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
