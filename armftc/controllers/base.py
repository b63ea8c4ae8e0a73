"""The controller interface.

A controller is an object with ``reset()`` and ``__call__(t, state, reference) -> tau`` where

* ``t`` is the time in s (strictly increasing between resets),
* ``state`` a :class:`State` (what the 4-DOF controller measures: eta, eta_dot, nu4),
* ``reference`` a :class:`~armftc.model.references.ReferenceSample` at ``t``,
* ``tau`` the **body-frame** command [X, Y, Z, N] of shape (4,). The plant saturates it.

Internal states are plain attributes so they can be tested, and ``telemetry()`` hands the
ones worth recording to the runner as a dict of arrays (the runner stores each key as a time
series, the Rerun logger records it under ``controller/<key>``, and the reaching-time metric
reads ``s``, the sliding variable or the filtered error that plays its role). Subclass
:class:`Controller` or write any object with ``reset()`` and ``__call__``; ``telemetry()``
is optional.
"""

from __future__ import annotations

import abc
from typing import NamedTuple

import numpy as np

from armftc.model.references import ReferenceSample

__all__ = ["State", "Controller"]


class State(NamedTuple):
    """What the controller measures, through the 4-DOF lens (docs/model.md section 8)."""

    eta: np.ndarray      # (4,) world [x, y, z, psi], psi continuous
    eta_dot: np.ndarray  # (4,) world-frame rates
    nu: np.ndarray       # (4,) body [u, v, w, r] = J(psi)^-1 eta_dot


class Controller(abc.ABC):
    """Base class: keeps the time of the previous call so that integral states can be
    advanced with the actual control period (explicit Euler, like a digital controller)."""

    name = "controller"

    def __init__(self) -> None:
        self.s = np.zeros(4)
        self._t_prev: float | None = None

    def reset(self) -> None:
        self.s = np.zeros(4)
        self._t_prev = None

    def _elapsed(self, t: float) -> float:
        """Seconds since the previous call (0 on the first call after ``reset``)."""
        if self._t_prev is None:
            dt = 0.0
        else:
            dt = t - self._t_prev
            if dt < 0:
                raise ValueError(f"{type(self).__name__}: time went backwards "
                                 f"({self._t_prev} -> {t}); call reset() between runs")
        self._t_prev = t
        return dt

    def telemetry(self) -> dict[str, np.ndarray]:
        """Signals to record after each call: here ``s``; subclasses add their own keys.
        The keys and shapes must not change between ``reset()`` and the end of a run."""
        return {"s": self.s}

    @abc.abstractmethod
    def __call__(self, t: float, state: State, reference: ReferenceSample) -> np.ndarray: ...
