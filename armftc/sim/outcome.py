"""The outcome class of a run: tracked, degraded, diverged, capsized or error.

    outcome = classify(result, error)          # error: what simulate raised, or None
    print(outcome.summary())    # "capsized at t = 27.408 s (roll 60.1 deg > 60 deg): ..."

The classes, in order of precedence (the first that applies wins):

  error      the run raised anything other than SimulationDivergedError (a bad controller,
             an observer failing, Ctrl-C): ``t`` is the simulated time it was raised at
  diverged   the run raised :class:`~armftc.SimulationDivergedError` (non-finite state or
             command, or a MuJoCo warning): ``t`` is the error's time. A run that capsized
             first and diverged later is "diverged" (the capsize is named in ``detail``):
             it did not finish, and the failure is what stopped it
  capsized   |roll| or |pitch| exceeded ``capsize_deg`` at some filled row (strictly: a row
             exactly at ``math.radians(capsize_deg)`` is not a capsize; the comparison is in
             radians, as recorded): ``t`` is the first such row's time
  degraded   finished upright, but the tail error is above the tracking thresholds
  tracked    finished upright with the tail error within them

The tail error is ``metrics["rms_error_tail"]`` of :func:`armftc.sim.metrics.compute_metrics`,
the per-axis RMS of the error over the second half of the filled rows: its x, y, z norm is
compared with ``tracked_tail_rms_m``, its psi component with ``tracked_tail_rms_psi_rad``.
Only the ``result.n`` filled rows are read, so a partial result (a failed or still running
run) classifies too. Plants without roll and pitch record zeros there and never capsize.

Default thresholds (docs/results.md, 60 s helix): every run that tracks has a tail error of
at most 0.094 m (adaptive ARM-FTC on the 4-DOF plants; known and RISE 0.00009 to 0.012 m,
known on the 6-DOF plant 0.0027 m), every run that fails has at least 4.75 m (RISE on the
6-DOF plant; ARM-FTC 14 to 22 m by MuJoCo release). 0.5 m lies between them with a margin
of 5x above the worst tracking run and 9x below the best failing one; it is also half the paper's initial offset
(1 m in y) and a quarter of the helix radius (2 m). The yaw limit 0.5 rad (29 deg) plays the
same role for psi: whole-run RMS psi is at most 0.099 rad when tracking, at least 1.6 rad when
not. 60 degrees of roll or pitch: the known-parameter variant survives the 6-DOF helix with up
to 56 degrees of roll; a vehicle past 60 degrees has in every run seen here gone on to roll
over (docs/results.md: "ARM-FTC and RISE capsize", roll reaches pi).
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np

from armftc.errors import SimulationDivergedError

__all__ = ["OUTCOMES", "Outcome", "OutcomeThresholds", "classify", "CAPSIZE_HINT"]

OUTCOMES = ("tracked", "degraded", "diverged", "capsized", "error")

#: The explanation a capsize summary points to.
CAPSIZE_HINT = ("the 4-DOF controller does not act on roll or pitch; see docs/results.md")


@dataclasses.dataclass(frozen=True)
class OutcomeThresholds:
    """Limits of the outcome classes (see the module docstring for the defaults' reasons).

    capsize_deg: |roll| or |pitch| above this (degrees, in (0, 180]) at any time is a capsize.
    tracked_tail_rms_m: norm of the x, y, z tail RMS errors (m) at or below which a run
      tracked.
    tracked_tail_rms_psi_rad: psi tail RMS error (rad) at or below which a run tracked.
    """

    capsize_deg: float = 60.0
    tracked_tail_rms_m: float = 0.5
    tracked_tail_rms_psi_rad: float = 0.5

    def __post_init__(self):
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                    or not math.isfinite(v) or v <= 0:
                raise ValueError(f"outcome thresholds: {f.name} = {v!r}: expected a finite "
                                 "number > 0")
            object.__setattr__(self, f.name, float(v))
        if self.capsize_deg > 180:
            raise ValueError(f"outcome thresholds: capsize_deg = {self.capsize_deg!r}: expected "
                             "degrees in (0, 180]")

    @classmethod
    def from_table(cls, table) -> "OutcomeThresholds":
        """From a mapping (a TOML table): keys are the field names, missing ones keep their
        defaults; ValueError (one line) for unknown keys or bad values."""
        if not isinstance(table, dict):
            raise ValueError(f"outcome thresholds: expected a table of name = value, got "
                             f"{type(table).__name__}")
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = [k for k in table if k not in names]
        if unknown:
            raise ValueError(f"outcome thresholds: unknown key {unknown[0]!r} (expected one of "
                             f"{', '.join(names)})")
        return cls(**table)


@dataclasses.dataclass(frozen=True)
class Outcome:
    """The class of a run. ``kind``: one of :data:`OUTCOMES`; ``t``: simulated seconds of
    the event (first row beyond the roll/pitch limit for "capsized", the failure for
    "diverged" and "error", None otherwise); ``detail``: one line saying why."""

    kind: str
    t: float | None
    detail: str

    def __post_init__(self):
        if self.kind not in OUTCOMES:
            raise ValueError(f"outcome kind {self.kind!r}: expected one of {', '.join(OUTCOMES)}")

    def summary(self) -> str:
        """One line for a person, e.g. "capsized at t = 27.408 s (roll 60.1 deg > 60 deg):
        ...", "tracked: tail RMS error 0.012 m", "diverged at t = 3.000 s: ..."."""
        at = "" if self.t is None else f" at t = {self.t:.3f} s"
        if self.kind == "capsized":
            return f"capsized{at} ({self.detail}): {CAPSIZE_HINT}"
        return f"{self.kind}{at}: {self.detail}"

    def as_dict(self) -> dict:
        """The keys ``helix.py --metrics`` adds: outcome, outcome_t_s, outcome_detail."""
        return {"outcome": self.kind, "outcome_t_s": self.t, "outcome_detail": self.detail}


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _deg(v: float) -> str:
    return f"{v:.3g}" if abs(v) < 10 else f"{v:.1f}"


def _capsize(result, n: int, limit_deg: float) -> tuple[float, str] | None:
    """(time, "roll 61.2 deg > 60 deg") of the first filled row beyond the limit, or None."""
    if n == 0:
        return None
    online = getattr(result, "online", None) or {}
    if online.get("capsize_deg") == limit_deg and online.get("steps") is not None:
        # the run's own record of every control step, whatever rows it kept
        if online["capsize_row"] is None:
            return None
        rp = np.asarray(online["capsize_rp"], dtype=float)
        over = rp > math.radians(limit_deg)
        parts = [f"{name} {_deg(math.degrees(rp[i]))} deg"
                 for i, name in enumerate(("roll", "pitch")) if over[i]]
        return float(online["capsize_t"]), f"{' and '.join(parts)} > {limit_deg:g} deg"
    rp = np.abs(np.asarray(result.rpy[:n, :2], dtype=float))
    with np.errstate(invalid="ignore"):
        over = rp > math.radians(limit_deg)  # in radians, as recorded; NaN compares False
    rows = np.nonzero(over.any(axis=1))[0]
    if len(rows) == 0:
        return None
    k = int(rows[0])
    parts = [f"{name} {_deg(math.degrees(rp[k, i]))} deg"
             for i, name in enumerate(("roll", "pitch")) if over[k, i]]
    return float(result.t[k]), f"{' and '.join(parts)} > {limit_deg:g} deg"


def _failure_time(result, n: int) -> float:
    """Simulated time of a failure at control step n: where the plant stood when it raised
    (the runner's note says the same, ``plant.t``)."""
    online = getattr(result, "online", None) or {}
    if online.get("steps") is not None:   # control steps done, whatever rows were kept
        return float(online["t0"]) + online["steps"] * float(result.control_dt)
    t0 = float(result.t[0]) if n and math.isfinite(result.t[0]) else 0.0
    return t0 + n * float(result.control_dt)


_DIVERGED = re.compile(r"diverged at t = ([-+0-9.eEinfa]+) s \((.*)\); state =", re.S)


def _diverged_parts(message: str) -> tuple[float | None, str]:
    """(time, reason) from SimulationDivergedError's message (or the whole message)."""
    m = _DIVERGED.search(message)
    if m is None:
        return None, _one_line(message)
    try:
        t = float(m.group(1))
    except ValueError:
        t = None
    return t, _one_line(m.group(2))


def _tail_rms(result, n: int) -> np.ndarray:
    """Per-axis RMS of the error over rows n // 2 .. n - 1, as metrics["rms_error_tail"]
    (that metric itself where the run computed it: from every control step)."""
    tail = (getattr(result, "metrics", None) or {}).get("rms_error_tail")
    if tail is not None:
        return np.asarray(tail, dtype=float)
    e = np.asarray(result.e[:n], dtype=float)[n // 2:]
    if len(e) == 0:
        return np.full(4, np.nan)
    return np.sqrt(np.mean(e * e, axis=0))


def classify(result, error: BaseException | None = None,
             thresholds: OutcomeThresholds | None = None) -> Outcome:
    """The :class:`Outcome` of a run from its (possibly partial) :class:`SimulationResult`
    and the exception ``simulate`` raised (None if it returned). Without ``error``, a
    ``result.error`` string (the runner sets it on failure) is read instead."""
    th = OutcomeThresholds() if thresholds is None else thresholds
    if not isinstance(th, OutcomeThresholds):
        raise ValueError(f"thresholds: expected OutcomeThresholds, got {type(th).__name__}")
    n = int(result.n)
    capsize = _capsize(result, n, th.capsize_deg)

    if error is not None or result.error:
        if error is not None:
            diverged = isinstance(error, SimulationDivergedError)
            message = f"{type(error).__name__}: {error}" if not diverged else str(error)
        else:
            message = str(result.error)
            # the runner turns a FloatingPointError into SimulationDivergedError
            diverged = message.startswith(("SimulationDivergedError:", "FloatingPointError:"))
        if diverged:
            t, reason = _diverged_parts(message)
            if error is not None:
                t = float(error.t)
            if t is None:
                t = _failure_time(result, n)
            if capsize is not None:
                reason += f" (after capsizing at t = {capsize[0]:.3f} s, {capsize[1]})"
            return Outcome("diverged", t, reason)
        return Outcome("error", _failure_time(result, n), _one_line(message))

    if capsize is not None:
        return Outcome("capsized", capsize[0], capsize[1])

    tail = _tail_rms(result, n)
    pos, psi = float(np.linalg.norm(tail[:3])), float(abs(tail[3]))
    planned = (getattr(result, "online", None) or {}).get("planned_rows", len(result.t))
    partial = "" if n == planned else f" (partial run: {n} of {planned} rows)"
    if not (math.isfinite(pos) and math.isfinite(psi)):
        return Outcome("degraded", None, f"no finite tail error over {n} rows{partial}")
    text = f"tail RMS error {pos:.3g} m"
    if pos > th.tracked_tail_rms_m:
        return Outcome("degraded", None, f"{text} > {th.tracked_tail_rms_m:g} m{partial}")
    if psi > th.tracked_tail_rms_psi_rad:
        return Outcome("degraded", None, f"{text}, yaw {psi:.3g} rad > "
                                         f"{th.tracked_tail_rms_psi_rad:g} rad{partial}")
    return Outcome("tracked", None, f"{text}, yaw {psi:.3g} rad{partial}")
