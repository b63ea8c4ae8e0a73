"""Controllers of N vehicles at once (``VectorController``): the interface, and how one of
them flies a single run. The engine that flies N of them together is
:mod:`armftc.sim.vector` (docs/rl.md).

A :class:`VectorController` computes the commands of N vehicles in one call, with arrays of
shape (N, ...): NumPy, PyTorch, a learned policy. ``states`` is a :class:`VectorState`: what
the controllers see (with sensor noise, the noisy pose, rate and body velocity), plus the
true roll-pitch-yaw and 6-DOF body velocity; ``references`` a
:class:`~armftc.model.references.ReferenceSample` of (N, 4) arrays.
"""

from __future__ import annotations

from typing import NamedTuple

import math

import numpy as np

from armftc.controllers.armftc import ARMFTC, KnownParameterFTC
from armftc.controllers.rise import RISE
from armftc.model.references import ReferenceSample

#: the built-in laws a residual controller can correct (armftc.controllers.CONTROLLERS)
RESIDUAL_LAWS = {"armftc": ARMFTC, "known": KnownParameterFTC, "rise": RISE}

__all__ = ["VectorController", "VectorState", "SingleVehicle", "is_vector_controller",
           "residual_laws", "observation", "OBS_NAMES"]

#: the helix task's observation of one vehicle (armftc.envs, docs/rl.md), in order
OBS_NAMES = ("e_x", "e_y", "e_z", "e_yaw", "u", "v", "w", "p", "q", "r", "roll", "pitch",
             "ref_vx", "ref_vy", "ref_vz", "ref_yaw_rate", "ref_ax", "ref_ay", "ref_az",
             "ref_yaw_acc")
OBS_DIM = len(OBS_NAMES)


class VectorState(NamedTuple):
    """What N controllers measure (each (N, ...)): the 4-DOF lens of :class:`State` (with
    sensor noise, what the sensors say), then the true attitude and 6-DOF velocity."""

    eta: np.ndarray      # (N, 4) world [x, y, z, psi]
    eta_dot: np.ndarray  # (N, 4) world-frame rates
    nu: np.ndarray       # (N, 4) body [u, v, w, r]
    rpy: np.ndarray      # (N, 3) roll, pitch, continuous yaw (true)
    nu6: np.ndarray      # (N, 6) body [u, v, w, p, q, r] (true; 4-DOF plants p = q = 0)


class VectorController:
    """Base class of a controller of N vehicles at once (module docstring).

    Override ``__call__(t, states, references) -> tau`` (N, 4) body-frame [X, Y, Z, N],
    and ``reset(mask)`` where the controller has state (``mask`` (N,) bool: the vehicles
    that start a new run). Optional: ``telemetry()`` -> {name: (N, width) array}, recorded
    in each vehicle's result after each call ("s" feeds the reaching-time metric), with
    the same keys and widths through a run; ``telemetry_widths`` {name: width} declares
    them before the first call.
    """

    name = "vector"
    #: {name: width} of what telemetry() returns per vehicle ({}: none)
    telemetry_widths: dict = {}
    #: None, or a built-in controller ("armftc", "known", "rise") whose command this one
    #: corrects: each vehicle then runs that law (compiled, designed on ``params``) and
    #: flies law + the returned correction; the results record the law's telemetry
    residual: str | None = None
    #: the vehicle a residual's law is designed on (None: the paper's)
    params = None
    #: what else tells two of these apart (a policy's file): a campaign flies the runs of
    #: controllers of one class, gains, params and share_key as one batch of one object
    share_key = None

    def reset(self, mask: np.ndarray) -> None:
        """Forget the state of the vehicles where ``mask`` (N,) is true."""

    def __call__(self, t: float, states: VectorState,
                 references: ReferenceSample) -> np.ndarray:
        raise NotImplementedError

    def telemetry(self) -> dict:
        return {}


def is_vector_controller(controller) -> bool:
    return isinstance(controller, VectorController)


class SingleVehicle:
    """A vector controller as the controller of one run (``simulate``, ``helix.py``): it is
    called with (1, ...) arrays through the Python loop, the attitude and 6-DOF velocity
    read from ``plant``."""

    def __init__(self, controller: VectorController, plant):
        self.vector, self.plant = controller, plant
        self._called = False
        self.name = getattr(controller, "name", type(controller).__name__)
        self.law = residual_laws(controller, 1)
        self.law = None if self.law is None else self.law[0]

    def reset(self) -> None:
        self._called = False
        self.vector.reset(np.ones(1, dtype=np.bool_))
        if self.law is not None:
            self.law.reset()

    def __call__(self, t, state, reference):
        p = self.plant
        nu = np.asarray(p.nu, dtype=float)
        nu6 = nu if nu.shape == (6,) else np.array([nu[0], nu[1], nu[2], 0.0, 0.0, nu[3]])
        states = VectorState(np.asarray(state.eta, dtype=float)[None],
                             np.asarray(state.eta_dot, dtype=float)[None],
                             np.asarray(state.nu, dtype=float)[None],
                             np.asarray(p.rpy, dtype=float)[None], nu6[None])
        refs = ReferenceSample(*(np.asarray(a, dtype=float)[None] for a in reference))
        tau = np.asarray(self.vector(t, states, refs), dtype=float)
        self._called = True
        if tau.shape != (1, 4):
            raise ValueError(f"controller {self.name!r} returned shape {tau.shape}; expected "
                             "(1, 4) body-frame [X, Y, Z, N] for one vehicle")
        if self.law is not None:
            return self.law(t, state, reference) + tau[0]
        return tau[0]

    def telemetry(self) -> dict:
        if self.law is not None:
            return self.law.telemetry()
        if not self._called:         # the shapes, asked for before the first call
            return {k: np.zeros(int(w)) for k, w in self.vector.telemetry_widths.items()}
        return {k: np.asarray(v, dtype=float)[0] for k, v in self.vector.telemetry().items()}


def residual_laws(controller, n: int) -> list | None:
    """The n compiled laws a residual vector controller corrects (``controller.residual``),
    designed on its ``params`` (None: the paper's vehicle), as a batch and a run alone
    both build them; None for a controller that is not residual."""
    name = getattr(controller, "residual", None)
    if name is None:
        return None
    if name not in RESIDUAL_LAWS:
        raise ValueError(f"{type(controller).__name__}.residual: expected None or one of "
                         f"{', '.join(RESIDUAL_LAWS)}, got {name!r}")
    params = getattr(controller, "params", None)
    return [RESIDUAL_LAWS[name](params) for _ in range(n)]


def observation(states, references) -> np.ndarray:
    """The task's observation (N, 20) float32 (``OBS_NAMES``, module docstring) of what N
    vehicles measure (:class:`armftc.sim.vector.VectorState`) and their references: what
    the environments give a policy, and what a policy flown as a vector controller sees."""
    eta, nu = np.asarray(states.eta, dtype=float), np.asarray(states.nu, dtype=float)
    nu6, rpy = np.asarray(states.nu6, dtype=float), np.asarray(states.rpy, dtype=float)
    n = eta.shape[0]
    out = np.empty((n, OBS_DIM), dtype=np.float64)
    psi = eta[:, 3]
    c, s = np.cos(psi), np.sin(psi)

    def yaw_frame(v, col):
        out[:, col] = c * v[:, 0] + s * v[:, 1]
        out[:, col + 1] = -s * v[:, 0] + c * v[:, 1]
        out[:, col + 2] = v[:, 2]

    e = np.asarray(references.eta, dtype=float) - eta
    yaw_frame(e, 0)
    out[:, 3] = (e[:, 3] + math.pi) % (2 * math.pi) - math.pi
    out[:, 4:7] = nu[:, 0:3]
    out[:, 7:9] = nu6[:, 3:5]
    out[:, 9] = nu[:, 3]
    out[:, 10:12] = rpy[:, 0:2]
    rd, rdd = np.asarray(references.eta_dot, dtype=float), \
        np.asarray(references.eta_ddot, dtype=float)
    yaw_frame(rd, 12)
    out[:, 15] = rd[:, 3]
    yaw_frame(rdd, 16)
    out[:, 19] = rdd[:, 3]
    return out.astype(np.float32)
