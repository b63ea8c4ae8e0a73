"""A progress bar of a run on a terminal (an observer of :func:`armftc.simulate`), drawn by
tqdm: simulated seconds done out of the duration, and the real-time factor."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """``mujoco/armftc:  45%|████▌     | 27.0/60.0 s [00:06<00:07, 4.4x real time]``,
    updated at most every ``interval`` wall-clock seconds, closed with the outcome.

    Args:
      stream: where to write (default stderr); nothing is written when it is not a
        terminal unless ``force`` is true.
      interval: wall-clock seconds between updates (> 0).
    """

    def __init__(self, stream=None, *, interval: float = 0.5, force: bool = False):
        if isinstance(interval, bool) or not isinstance(interval, (int, float)) or \
                not interval > 0:
            raise ValueError(f"interval: expected wall-clock seconds > 0, got {interval!r}")
        self.stream = sys.stderr if stream is None else stream
        self.interval = float(interval)
        isatty = getattr(self.stream, "isatty", lambda: False)
        self.enabled = bool(force or isatty())
        self._bar = None

    def on_start(self, plant, controller, result, recording=None) -> None:
        if not self.enabled:
            return
        from tqdm import tqdm

        self._bar = tqdm(total=round(float(result.duration), 6), unit="s", file=self.stream,
                         desc=f"{result.plant}/{result.controller}", mininterval=self.interval,
                         bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s "
                                    "[{elapsed}<{remaining}{postfix}]", dynamic_ncols=True)
        self._wall0 = self._last = time.perf_counter()

    def on_step(self, k: int, plant, result) -> None:
        if self._bar is None:
            return
        now = time.perf_counter()
        if now - self._last < self.interval:
            return
        self._last = now
        self._update(k + 1, result, now)

    def _update(self, n: int, result, now: float) -> None:
        t = n * result.row_dt
        self._bar.set_postfix_str(f"{t / max(now - self._wall0, 1e-9):.1f}x real time",
                                  refresh=False)
        self._bar.update(round(t - self._bar.n, 6))

    def on_end(self, result, error) -> None:
        if self._bar is None:
            return
        self._update(result.n, result, time.perf_counter())
        if error is not None:
            self._bar.set_description_str(f"{self._bar.desc} stopped: {type(error).__name__}")
        self._bar.close()
        self._bar = None
