"""The score of a candidate gain set, from the campaign rows of its training runs.

Lexicographic, folded into one number that CMA-ES can rank (lower is better)::

    objective = (draws not tracked) + q / (q + r_tracked) + w * saturation

- *draws not tracked*: runs whose outcome is not "tracked" (capsized, diverged, degraded
  or an error; :mod:`armftc.sim.outcome`): an integer, so one more tracked draw always
  outweighs any tail statistic;
- ``q``: the ``tail_quantile`` quantile (default the 90th percentile) of the tail RMS error
  ``tail_rms_xyz`` among the tracked draws, folded into [0, 0.5] by the tracking threshold
  ``r_tracked`` (``[outcome] tracked_tail_rms_m``, 0.5 m by default: a tracked draw has
  ``q <= r_tracked``); 1 when no draw is tracked;
- ``saturation``: the mean, over the draws, of the share of control steps with an axis
  saturated (the mean of the four axes), times ``saturation_weight`` (default 0). A weight
  above 0.5 can trade a tracked draw for less saturation.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = ["Score", "score_rows", "describe"]

_SAT = tuple(f"saturation_fraction_{a}" for a in ("X", "Y", "Z", "N"))


@dataclasses.dataclass(frozen=True)
class Score:
    """A candidate's objective and its parts."""

    objective: float
    n: int
    tracked: int
    tail_q: float          # the tail quantile among tracked draws (NaN: none tracked)
    saturation: float      # mean saturation share over the draws
    outcomes: dict         # outcome class -> count

    @property
    def tracked_share(self) -> float:
        return self.tracked / self.n if self.n else 0.0

    def as_row(self) -> dict:
        from armftc.sim.outcome import OUTCOMES
        return {"objective": self.objective, "draws": self.n, "tracked": self.tracked,
                "tracked_share": self.tracked_share, "tail_q": self.tail_q,
                "saturation": self.saturation,
                **{f"n_{k}": int(self.outcomes.get(k, 0)) for k in OUTCOMES}}


def score_rows(rows, *, tail_quantile: float = 0.9, saturation_weight: float = 0.0,
               tracked_tail_rms_m: float = 0.5) -> Score:
    """The :class:`Score` of one candidate's campaign rows (module docstring)."""
    rows = list(rows)
    if not rows:
        raise ValueError("score_rows: expected the rows of at least one run")
    n = len(rows)
    outcomes: dict = {}
    for r in rows:
        outcomes[r["outcome"]] = outcomes.get(r["outcome"], 0) + 1
    tails = [float(r["tail_rms_xyz"]) for r in rows if r["outcome"] == "tracked"]
    k = len(tails)
    tail_q = float(np.quantile(tails, tail_quantile)) if tails else math.nan
    sats = []
    for r in rows:
        v = [float(r[c]) for c in _SAT if c in r and math.isfinite(float(r[c]))]
        sats.append(sum(v) / len(v) if v else 1.0)     # a run that left none: saturated
    saturation = float(sum(sats) / n)
    fold = tail_q / (tail_q + tracked_tail_rms_m) if tails else 1.0
    objective = float((n - k) + fold + saturation_weight * saturation)
    return Score(objective, n, k, tail_q, saturation, outcomes)


def describe(objective, n: int, tracked_tail_rms_m: float) -> str:
    """The objective in words, as the tuning prints it."""
    q = objective.tail_quantile
    text = (f"objective (lower is better) = draws not tracked (of {n}) + q/(q + "
            f"{tracked_tail_rms_m:g} m), q = the {100 * q:g}th percentile of tail RMS "
            f"among the tracked draws (1 if none)")
    if objective.saturation_weight:
        text += f" + {objective.saturation_weight:g} x mean saturation share"
    return text
