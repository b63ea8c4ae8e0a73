"""Controllers whose law is a compiled kernel: they run inside the compiled closed loop
(:mod:`armftc.engine.loop`), in single runs and in batches, at the speed of armftc's own.

A compiled law is a numba ``@njit`` function with this signature::

    law(t, eta, eta_dot, nu, ref_eta, ref_eta_dot, ref_eta_ddot, tau_max, params, state, tau)
        -> int

``eta``, ``eta_dot``, ``nu`` (4,) are what the controller measures (as
:class:`~armftc.controllers.State`), ``ref_*`` (4,) the reference sample at ``t``,
``tau_max`` (4,) the thrust limits, ``params`` (n,) the law's constants, ``state`` (m,)
its internal state (advanced in place: integrals, estimates, the previous call's time),
and ``tau`` (4,) the body-frame command to write. It returns 0, or 1 if ``t`` went
backwards (any other nonzero value stops the run with that status).

Subclass :class:`CompiledController`, set ``law`` and ``telemetry_layout`` (which slices
of ``state`` to record, as ``{"s": (start, stop), ...}``; "s" is the sliding variable of
the reaching-time metric), and give the constructor's ``params`` and ``state_size``; see
``examples/pd_controller.py`` for a complete one. The Python call ``controller(t, state,
reference)`` runs the same kernel, so a compiled controller also works anywhere a plain
one does.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from armftc.controllers.base import Controller, State
from armftc.model.params import AUVParams
from armftc.model.references import ReferenceSample

__all__ = ["CompiledController", "ControllerKernel", "state_view", "law_error"]


class ControllerKernel(NamedTuple):
    """What the compiled loop needs of a compiled controller."""

    law: Callable            # the numba kernel (module docstring)
    params: np.ndarray       # (n,) float64 constants
    state: np.ndarray        # (m,) float64 state, advanced in place
    telemetry: dict          # name -> (start, stop) slice of state to record


def _f(x) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=float)


class CompiledController(Controller):
    """Base class of the compiled controllers (module docstring).

    Args:
      params: the vehicle the controller is designed on (for ``tau_max``); default the
        paper's.
      law_params: (n,) constants handed to the law.
      state_size: length of the law's state.
    """

    #: the numba kernel; set in the subclass as ``law = staticmethod(my_njit_law)``
    law: Callable | None = None
    #: name -> (start, stop) of the state to record; must hold "s" for the reaching time
    telemetry_layout: dict = {"s": (0, 4)}

    def __init__(self, params: AUVParams | None = None, *, law_params, state_size: int):
        if self.law is None:
            raise ValueError(f"{type(self).__name__}: set the class attribute law to a "
                             "numba @njit function")
        self._cs = np.zeros(int(state_size))
        self._p = _f(law_params).ravel()
        super().__init__()
        self.params = AUVParams() if params is None else params
        if not isinstance(self.params, AUVParams):
            raise ValueError(f"params: expected AUVParams, got {type(self.params).__name__}")
        self._tau_max = _f(self.params.tau_max_array)
        for key, (a, b) in self.telemetry_layout.items():
            if not 0 <= a < b <= len(self._cs):
                raise ValueError(f"{type(self).__name__}.telemetry_layout[{key!r}] = {(a, b)} "
                                 f"is outside the state of size {len(self._cs)}")
        self.reset()

    # ------------------------------------------------------------------ state
    def initial_state(self, state: np.ndarray) -> None:
        """Write the state of a fresh run into ``state`` (zeros already); override."""

    def reset(self) -> None:
        self._t_prev = None
        self._cs[:] = 0.0
        self.initial_state(self._cs)

    @property
    def s(self) -> np.ndarray:
        a, b = self.telemetry_layout.get("s", (0, 0))
        return self._cs[a:b] if b > a else np.full(4, np.nan)

    @s.setter
    def s(self, value) -> None:
        a, b = self.telemetry_layout.get("s", (0, 0))
        if b > a:
            self._cs[a:b] = value

    def telemetry(self) -> dict[str, np.ndarray]:
        return {k: self._cs[a:b].copy() for k, (a, b) in self.telemetry_layout.items()}

    def kernel(self) -> ControllerKernel:
        """The law and its arrays, for the compiled loop."""
        return ControllerKernel(self.law, self._p, self._cs, dict(self.telemetry_layout))

    # ------------------------------------------------------------------ the law
    def __call__(self, t: float, state: State, reference: ReferenceSample) -> np.ndarray:
        tau = np.empty(4)
        status = self.law(float(t), _f(state[0]), _f(state[1]), _f(state[2]),
                          _f(reference.eta), _f(reference.eta_dot), _f(reference.eta_ddot),
                          self._tau_max, self._p, self._cs, tau)
        if status:
            raise ValueError(law_error(type(self).__name__, status, t))
        return tau


def state_view(lo: int, hi: int, doc: str) -> property:
    """A property reading and writing ``self._cs[lo:hi]``, a slice of a compiled law's
    state, for the attributes a controller exposes."""
    def get(self):
        return self._cs[lo:hi]

    def set_(self, value):
        self._cs[lo:hi] = value
    return property(get, set_, doc=doc)


def law_error(name: str, status: int, t: float) -> str:
    """The message of a law's nonzero status."""
    if status == 1:
        return (f"{name}: time went backwards (to t = {t}); call reset() between runs")
    return f"{name}: the control law stopped with status {status} at t = {t}"
