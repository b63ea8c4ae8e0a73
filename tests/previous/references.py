"""Desired trajectories. A reference is any callable ``reference(t) -> ReferenceSample``.

``ReferenceSample`` holds eta_d, eta_d_dot and eta_d_ddot (world frame, yaw continuous), each
of shape (4,). Controllers receive the sample; they never differentiate numerically.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple, Protocol

import numpy as np

__all__ = ["ReferenceSample", "Reference", "Helix", "Constant"]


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

    def __call__(self, t: float) -> ReferenceSample:
        a, w = self.radius, self.omega
        s, c = np.sin(w * t), np.cos(w * t)
        return ReferenceSample(
            np.array([a * s, a * c, self.climb_rate * t, self.yaw_rate * t]),
            np.array([a * w * c, -a * w * s, self.climb_rate, self.yaw_rate]),
            np.array([-a * w * w * s, -a * w * w * c, 0.0, 0.0]),
        )


@dataclasses.dataclass(frozen=True)
class Constant:
    """Hold a fixed pose (set-point regulation)."""

    eta: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def __call__(self, t: float) -> ReferenceSample:
        z = np.zeros(4)
        return ReferenceSample(np.array(self.eta, dtype=float), z, z.copy())
