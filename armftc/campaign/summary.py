"""The summary of a campaign: per group of runs (plant, controller and every other factor
that takes more than one value), the share of each outcome with a 95 % Wilson interval, and
the median and 95th percentile of the tail RMS error and of the largest roll and pitch."""

from __future__ import annotations

import math

import numpy as np

from armftc.sim.outcome import OUTCOMES

__all__ = ["wilson_interval", "summarize", "summary_markdown", "group_factors"]

_Z95 = 1.959963984540054   # standard normal quantile of 0.975


def wilson_interval(k: int, n: int, z: float = _Z95) -> tuple[float, float]:
    """The Wilson score interval of a proportion k / n (default: 95 %); (0, 1) for n = 0."""
    if n == 0:
        return 0.0, 1.0
    if not 0 <= k <= n:
        raise ValueError(f"wilson_interval: expected 0 <= k <= n, got k = {k}, n = {n}")
    p = k / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    # exactly 0 and 1 at the ends (centre - half rounds to a few 1e-17 there)
    return (0.0 if k == 0 else max(0.0, centre - half),
            1.0 if k == n else min(1.0, centre + half))


def group_factors(table) -> list[str]:
    """Factor columns that group the summary: plant, controller and every other factor
    with more than one value in ``table``."""
    names = [c for c in table.column_names if c.startswith("factor_")]
    keep = [c for c in names if c in ("factor_plant", "factor_controller")
            or len(set(table.column(c).to_pylist())) > 1]
    return keep


def _pct(values, q):
    v = np.asarray([x for x in values if x == x], dtype=float)   # finite or inf, not NaN
    return float(np.percentile(v, q)) if len(v) else math.nan


def summarize(table) -> list[dict]:
    """One dict per group (see the module docstring), in order of first appearance."""
    keys = group_factors(table)
    cols = {c: table.column(c).to_pylist() for c in keys + [
        "outcome", "tail_rms_xyz", "max_abs_roll_pitch_rad_roll",
        "max_abs_roll_pitch_rad_pitch"]}
    groups: dict[tuple, list[int]] = {}
    for i in range(table.num_rows):
        groups.setdefault(tuple(cols[k][i] for k in keys), []).append(i)
    out = []
    for g, rows in groups.items():
        n = len(rows)
        s = {k[len("factor_"):]: v for k, v in zip(keys, g)}
        s["runs"] = n
        for kind in OUTCOMES:
            k = sum(cols["outcome"][i] == kind for i in rows)
            lo, hi = wilson_interval(k, n)
            s[kind] = (k / n, lo, hi)
        for name, col in (("tail_rms", "tail_rms_xyz"), ("roll", "max_abs_roll_pitch_rad_roll"),
                          ("pitch", "max_abs_roll_pitch_rad_pitch")):
            vals = [cols[col][i] for i in rows]
            s[f"{name}_median"] = _pct(vals, 50)
            s[f"{name}_p95"] = _pct(vals, 95)
        out.append(s)
    return out


def _share(v) -> str:
    p, lo, hi = v
    return f"{100 * p:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}]"


def summary_markdown(rows: list[dict], *, title: str | None = None) -> str:
    """The summary as a Markdown table (shares in %, 95 % Wilson interval in brackets;
    tail RMS error in m, roll and pitch in degrees)."""
    if not rows:
        return ""
    keys = [k for k in rows[0] if k not in ("runs", *OUTCOMES) and not k.endswith(
        ("_median", "_p95"))]
    head = keys + ["runs", *OUTCOMES, "tail RMS median / p95 [m]",
                   "max roll median / p95 [deg]", "max pitch median / p95 [deg]"]
    lines = ([f"### {title}", ""] if title else []) + [
        "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [str(r[k]) for k in keys] + [str(r["runs"])]
        cells += [_share(r[k]) for k in OUTCOMES]
        cells.append(f"{r['tail_rms_median']:.3g} / {r['tail_rms_p95']:.3g}")
        cells.append(f"{math.degrees(r['roll_median']):.1f} / {math.degrees(r['roll_p95']):.1f}")
        cells.append(f"{math.degrees(r['pitch_median']):.1f} / "
                     f"{math.degrees(r['pitch_p95']):.1f}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
