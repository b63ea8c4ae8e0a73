"""Exceptions of armftc."""

from __future__ import annotations

import numpy as np

__all__ = ["SimulationDivergedError"]


class SimulationDivergedError(RuntimeError):
    """The state became non-finite or left the plant's validity range.

    Raised by a plant (or the runner) with the simulated time and the last state, after
    whatever was being recorded has been flushed.
    """

    def __init__(self, t: float, state: np.ndarray, reason: str = "non-finite state"):
        self.t = float(t)
        self.state = np.array(state, dtype=float, copy=True)
        with np.printoptions(precision=4, suppress=True):
            super().__init__(f"simulation diverged at t = {self.t:.4f} s ({reason}); "
                             f"state = {self.state}")
