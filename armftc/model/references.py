"""Desired trajectories. A reference is any callable ``reference(t) -> ReferenceSample``.

``ReferenceSample`` holds eta_d, eta_d_dot and eta_d_ddot (world frame, yaw continuous), each
of shape (4,). Controllers receive the sample; they never differentiate numerically.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple, Protocol

import numpy as np

from armftc.engine import kernels

__all__ = ["ReferenceSample", "Reference", "Helix", "Constant", "compiled_reference"]


class ReferenceSample(NamedTuple):
    eta: np.ndarray        # (4,) desired [x, y, z, psi], m and rad
    eta_dot: np.ndarray    # (4,) its first derivative
    eta_ddot: np.ndarray   # (4,) its second derivative


class Reference(Protocol):
    def __call__(self, t: float) -> ReferenceSample: ...


@dataclasses.dataclass(frozen=True)
class Helix:
    """The paper's helix eta_d(t) = [R sin wt, R cos wt, c t, yaw_rate t] (docs/model.md
    section 7).

    As printed, the yaw grows as +0.5 t while the path's tangent heading is -0.5 t: the
    vehicle turns against its path and needs sway thrust. Keep the paper's defaults to
    reproduce its figures.
    """

    radius: float = 2.0        # m
    omega: float = 0.5         # rad/s, angular rate along the circle
    climb_rate: float = 0.1    # m/s, dz/dt
    yaw_rate: float = 0.5      # rad/s, dpsi/dt

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not np.isfinite(v):
                raise ValueError(f"Helix.{f.name}: expected a finite number, got {v!r}")

    @property
    def packed(self) -> np.ndarray:
        """[radius, omega, climb_rate, yaw_rate], the kernel's parameters."""
        return np.array([self.radius, self.omega, self.climb_rate, self.yaw_rate], dtype=float)

    def __call__(self, t: float) -> ReferenceSample:
        out = np.empty((3, 4))
        kernels.reference(0, float(t), self.packed, out[0], out[1], out[2])
        return ReferenceSample(out[0], out[1], out[2])


@dataclasses.dataclass(frozen=True)
class Constant:
    """Hold a fixed pose (set-point regulation)."""

    eta: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def __call__(self, t: float) -> ReferenceSample:
        z = np.zeros(4)
        return ReferenceSample(np.array(self.eta, dtype=float), z, z.copy())


def compiled_reference(reference) -> tuple[int, np.ndarray] | None:
    """(kind, parameters) of the compiled kernel that computes ``reference``
    (:func:`armftc.engine.kernels.reference`), or None for any other callable."""
    from armftc.engine.layout import REF_CONSTANT, REF_HELIX
    if type(reference) is Helix:
        return REF_HELIX, reference.packed
    if type(reference) is Constant:
        return REF_CONSTANT, np.array(reference.eta, dtype=float)
    return None
