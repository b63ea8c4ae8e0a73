"""External disturbances tau_u, applied by the plant on the left-hand side of the model:
M q_dot + ... + tau_u = tau. A disturbance is any callable
``disturbance(t, eta, nu) -> (4,)`` giving body-frame [X, Y, Z, N] (N and N m), where eta is
the world pose [x, y, z, psi] and nu the body velocity [u, v, w, r] of the 4-DOF lens. The
plant evaluates it, so it may depend on the plant's state and works with every plant.
"""

from __future__ import annotations

import dataclasses
from typing import Protocol

import numpy as np

from armftc.engine import kernels

__all__ = ["Disturbance", "PaperDisturbance", "NoDisturbance", "make_disturbance",
           "compiled_disturbance"]


class Disturbance(Protocol):
    def __call__(self, t: float, eta: np.ndarray, nu: np.ndarray) -> np.ndarray: ...


@dataclasses.dataclass(frozen=True)
class PaperDisturbance:
    """tau_u = [20 cos(100 t y), 20 sin(200 t), 10 sin(40 t x), 20 cos(0.1 psi)].

    Paper section 4 prints [20 cos(100 t x2), 20 sin(200 t), 10 sin(40 t x1),
    20 cos(0.1 x4)] with x1 = x, x2 = y, x4 = psi: the state sits inside the trigonometric
    argument, so the disturbance stays bounded (by ``amplitude``). Its frequencies (up to
    200 rad/s and beyond, since t x2 grows) need a plant step of 1 ms or less.
    """

    amplitude: tuple[float, float, float, float] = (20.0, 20.0, 10.0, 20.0)  # N, N, N, N m

    def __call__(self, t, eta, nu):
        out = np.empty(4)
        kernels.paper_disturbance(float(t), np.ascontiguousarray(eta, dtype=float),
                                  np.asarray(self.amplitude, dtype=float), out)
        return out


@dataclasses.dataclass(frozen=True)
class NoDisturbance:
    def __call__(self, t, eta, nu):
        return np.zeros(4)


def compiled_disturbance(disturbance) -> tuple[int, np.ndarray] | None:
    """(kind, parameters) of the compiled kernel that computes ``disturbance``
    (:func:`armftc.engine.kernels.disturbance`), or None for any other callable. None (no
    disturbance) is DIST_NONE."""
    from armftc.engine.layout import DIST_NONE, DIST_PAPER
    if disturbance is None or type(disturbance) is NoDisturbance:
        return DIST_NONE, np.zeros(4)
    if type(disturbance) is PaperDisturbance:
        return DIST_PAPER, np.asarray(disturbance.amplitude, dtype=float)
    return None


_DISTURBANCES = {"paper": PaperDisturbance, "none": NoDisturbance}


def make_disturbance(name: str) -> Disturbance:
    """Disturbance by name: "paper" or "none"."""
    try:
        return _DISTURBANCES[name]()
    except KeyError:
        raise ValueError(
            f"unknown disturbance {name!r}; expected one of {sorted(_DISTURBANCES)}") from None
