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

import numpy as np

from armftc.model.references import ReferenceSample

__all__ = ["VectorController", "VectorState", "SingleVehicle", "is_vector_controller",
           "residual_laws"]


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
            return {k: np.zeros(int(w)) for k, w in
                    getattr(self.vector, "telemetry_widths", {}).items()}
        return {k: np.asarray(v, dtype=float)[0] for k, v in self.vector.telemetry().items()}


def residual_laws(controller, n: int) -> list | None:
    """The n compiled laws a residual vector controller corrects (``controller.residual``),
    designed on its ``params`` (None: the paper's vehicle), as a batch and a run alone
    both build them; None for a controller that is not residual."""
    name = getattr(controller, "residual", None)
    if name is None:
        return None
    from armftc.controllers import CONTROLLERS, make_controller
    if name not in CONTROLLERS:
        raise ValueError(f"{type(controller).__name__}.residual: expected None or one of "
                         f"{', '.join(CONTROLLERS)}, got {name!r}")
    params = getattr(controller, "params", None)
    return [make_controller(name, params) for _ in range(n)]
