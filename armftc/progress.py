"""A one-line progress report of a run on a terminal (an observer of :func:`armftc.simulate`)."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """Rewrites one line, at most every ``interval`` wall-clock seconds:
    ``t = 12.3 / 60.0 s (20%)  2.1x real time``; ends it with the outcome.

    Args:
      stream: where to write (default stderr); nothing is written when it is not a
        terminal unless ``force`` is true.
      interval: wall-clock seconds between updates (> 0).
    """

    def __init__(self, stream=None, *, interval: float = 0.5, force: bool = False):
        if not isinstance(interval, (int, float)) or not interval > 0:
            raise ValueError(f"interval: expected wall-clock seconds > 0, got {interval!r}")
        self.stream = sys.stderr if stream is None else stream
        self.interval = float(interval)
        isatty = getattr(self.stream, "isatty", lambda: False)
        self.enabled = bool(force or isatty())

    def on_start(self, plant, controller, result) -> None:
        self._wall0 = self._last = time.perf_counter()
        self._duration = float(result.duration)
        self._label = f"{result.plant}/{result.controller}"

    def on_step(self, k: int, plant, result) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self._last < self.interval:
            return
        self._last = now
        self._write(k + 1, result, now, end="")

    def _write(self, n: int, result, now: float, *, end: str, note: str = "") -> None:
        t = n * result.control_dt
        rtf = t / max(now - self._wall0, 1e-9)
        pct = 100.0 * t / self._duration if self._duration else 100.0
        self.stream.write(f"\r{self._label}: t = {t:.1f} / {self._duration:.1f} s "
                          f"({pct:3.0f}%)  {rtf:.1f}x real time{note}{end}")
        self.stream.flush()

    def on_end(self, result, error) -> None:
        if not self.enabled:
            return
        note = "" if error is None else f"  stopped: {type(error).__name__}"
        self._write(result.n, result, time.perf_counter(), end="\n", note=note)
