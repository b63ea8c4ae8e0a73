"""MuJoCo's profiling timers, off while the engine's compiled loops run.

MuJoCo times every stage of every step (``MjData.timer``) through the process-wide callback
``mjcb_time``, which the ``mujoco`` Python package sets to a clock of its own at import
(``clock_gettime``, called at the start and the end of every stage it times). On the 2-core reference machine (a virtual
one) that is about 0.9 us of the 2.4 us MuJoCo takes for a step of the vehicle, and with
two threads more (``mujoco.rollout`` of the vehicle on two threads: 0.66 M steps/s with
the clock, 1.02 M/s without). Nothing in armftc reads the timers, so while a
compiled loop runs (a span of ``simulate``, a batch's vehicle, a lockstep period) the
callback is a compiled function returning 0: the physics is the same, bit for bit (the
timers are only written, never read, by MuJoCo), and ``MjData.timer`` counts every
stage but times none (its durations stay 0).

Only MuJoCo's default is replaced: a callback the user set (``mujoco.set_mjcb_time``) is
left alone, and the default comes back when the last loop running in the process returns.
``keep(True)`` keeps the timers on everywhere (to profile MuJoCo inside armftc's runs).
"""

from __future__ import annotations

import contextlib
import threading

import mujoco
import numba as nb

__all__ = ["off", "keep"]


@nb.cfunc("float64()", cache=True)
def _zero():
    return 0.0


_lock = threading.Lock()
_depth = 0          # compiled loops running now, in every thread
_installed = False  # whether mjcb_time is _zero because of them
_keep = False


def keep(on: bool) -> None:
    """Keep MuJoCo's timers running inside armftc's compiled loops (``True``) or not (the
    default, ``False``)."""
    global _keep
    _keep = bool(on)


@contextlib.contextmanager
def off():
    """MuJoCo's timers off for the ``with`` block (nested and in several threads at once:
    on again when the last block ends), unless :func:`keep` or a user's callback says
    otherwise."""
    global _depth, _installed
    with _lock:
        if _depth == 0 and not _keep and mujoco.get_mjcb_time() is None:
            mujoco.set_mjcb_time(_zero.ctypes)
            _installed = True
        _depth += 1
    try:
        yield
    finally:
        with _lock:
            _depth -= 1
            if _depth == 0 and _installed:
                if mujoco.get_mjcb_time() is _zero.ctypes:
                    mujoco.set_mjcb_time(None)
                _installed = False
