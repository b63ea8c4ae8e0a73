"""Scalar summaries of a run. The keys are the ones ``scenarios/helix.py --metrics`` writes."""

from __future__ import annotations

import numpy as np

__all__ = ["compute_metrics", "online_metrics", "reaching_time", "format_table",
           "format_markdown", "AXES"]

AXES = ("x", "y", "z", "psi")


def reaching_time(t: np.ndarray, s_norm: np.ndarray, threshold: float) -> float | None:
    """First time after which ||s|| stays at or below ``threshold`` until the end of the run
    (None if it never settles, or if the controller has no sliding variable)."""
    if len(t) == 0 or not np.all(np.isfinite(s_norm)):
        return None
    above = np.nonzero(s_norm > threshold)[0]
    if len(above) == 0:
        return float(t[0])
    last = above[-1]
    if last == len(t) - 1:
        return None
    return float(t[last + 1])


def _rms(x: np.ndarray) -> list[float]:
    if len(x) == 0:
        return [float("nan")] * x.shape[1]
    return [float(v) for v in np.sqrt(np.mean(x * x, axis=0))]


def compute_metrics(result, *, wall_time: float, reach_threshold: float = 0.05) -> dict:
    """Metrics of the filled part of ``result``.

    rms_error, rms_error_tail (second half of the run), max_abs_error: per axis
    [x, y, z, psi] in m and rad. saturation_fraction: share of control periods in which each
    axis was clipped. control_effort: time integral of tau_applied^2 per axis, N^2 s.
    wall_time_s: wall-clock seconds of the closed loop itself (plant, controller, runner),
    without the observers (logging, rendering), which ``result.timings`` lists apart.
    realtime_factor: simulated seconds per second of wall_time_s.
    """
    n = result.n
    t, e = result.t[:n], result.e[:n]
    sim_time = n * result.control_dt
    s_norm = np.linalg.norm(result.s[:n], axis=1)
    tau_c, tau_a = result.tau_cmd[:n], result.tau_applied[:n]
    sat = np.abs(tau_c) > result.tau_max
    rp = np.abs(result.rpy[:n, :2])
    return {
        "plant": result.plant,
        "controller": result.controller,
        "duration_s": float(sim_time),
        "dt_s": float(result.dt),
        "control_dt_s": float(result.control_dt),
        "rms_error": _rms(e),
        "rms_error_tail": _rms(e[n // 2:]),
        "max_abs_error": [float(v) for v in np.max(np.abs(e), axis=0)] if n else [None] * 4,
        "reaching_time_s": reaching_time(t, s_norm, reach_threshold),
        "reach_threshold": float(reach_threshold),
        "saturation_fraction": [float(v) for v in sat.mean(axis=0)] if n else [None] * 4,
        "control_effort": [float(v) for v in np.sum(tau_a * tau_a, axis=0) * result.control_dt],
        "max_abs_roll_pitch_rad": [float(v) for v in rp.max(axis=0)] if n else [None] * 2,
        "wall_time_s": float(wall_time),
        "realtime_factor": float(sim_time / wall_time) if wall_time > 0 else None,
        "completed": result.error is None and n == len(result.t),
    }


def online_metrics(result, acc: np.ndarray, n_steps: int, n_rows: int, *, t0: float,
                   wall_time: float, reach_threshold: float = 0.05) -> dict:
    """The metrics of :func:`compute_metrics` from the compiled loop's online statistics
    ``acc`` (:mod:`armftc.engine.loop`) of ``n_steps`` completed control steps out of
    ``n_rows`` planned: every step counts, whatever ``result.decimation`` kept.

    The same definitions, summed in step order; one difference for a run that stopped
    early: its tail is the part of the planned run's second half that it reached (steps
    n_rows // 2 .. n_steps - 1), not the second half of what it reached.
    """
    from armftc.engine import loop as L

    n, dt = int(n_steps), float(result.control_dt)
    tail_n = max(0, n - n_rows // 2)
    nan4 = [float("nan")] * 4

    def rms(sl, count):
        return [float(v) for v in np.sqrt(acc[sl] / count)] if count else nan4

    last = acc[L.ACC_LAST_ABOVE]
    if n == 0 or acc[L.ACC_S_FINITE] == 0.0:
        reach = None
    elif last < 0:
        reach = float(t0)
    elif last == n - 1:
        reach = None
    else:
        reach = float(t0 + (int(last) + 1) * dt)
    return {
        "plant": result.plant,
        "controller": result.controller,
        "duration_s": float(n * dt),
        "dt_s": float(result.dt),
        "control_dt_s": dt,
        "rms_error": rms(slice(L.ACC_SUM_E2, L.ACC_SUM_E2 + 4), n),
        "rms_error_tail": rms(slice(L.ACC_TAIL_E2, L.ACC_TAIL_E2 + 4), tail_n),
        "max_abs_error": [float(v) for v in acc[L.ACC_MAX_E:L.ACC_MAX_E + 4]] if n
        else [None] * 4,
        "reaching_time_s": reach,
        "reach_threshold": float(reach_threshold),
        "saturation_fraction": [float(v) for v in acc[L.ACC_SAT:L.ACC_SAT + 4] / n] if n
        else [None] * 4,
        "control_effort": [float(v) for v in acc[L.ACC_EFFORT:L.ACC_EFFORT + 4] * dt],
        "max_abs_roll_pitch_rad": [float(v) for v in acc[L.ACC_MAX_RP:L.ACC_MAX_RP + 2]] if n
        else [None] * 2,
        "wall_time_s": float(wall_time),
        "realtime_factor": float(n * dt / wall_time) if wall_time > 0 else None,
        "completed": result.error is None and n == n_rows,
    }


def _fmt(v, spec=".4f"):
    return "-" if v is None else format(v, spec)


def format_table(rows: list[dict]) -> str:
    """A plain-text table, one row per run (metrics dicts)."""
    head = (f"{'plant':<12} {'controller':<10} {'RMS e x,y,z [m]':<22} {'RMS psi':>8} "
            f"{'tail RMS |e|':>12} {'reach [s]':>9} {'sat %':>16} {'RTF':>6}")
    lines = [head, "-" * len(head)]
    for m in rows:
        rms = m["rms_error"]
        tail = float(np.linalg.norm(m["rms_error_tail"][:3]))
        sat = ",".join(f"{100 * v:.0f}" for v in m["saturation_fraction"])
        lines.append(
            f"{m['plant']:<12} {m['controller']:<10} "
            f"{', '.join(f'{v:.4f}' for v in rms[:3]):<22} {rms[3]:>8.4f} {tail:>12.5f} "
            f"{_fmt(m['reaching_time_s'], '.3f'):>9} {sat:>16} "
            f"{_fmt(m['realtime_factor'], '.1f'):>6}")
    return "\n".join(lines)


def format_markdown(rows: list[dict]) -> str:
    """The table of :func:`format_table` in Markdown, as the docs print it: RMS errors over
    the whole run, the tail (x, y, z norm of the RMS over the second half), the reaching
    time ("never" when ||s|| never stays below the threshold), the saturated share per axis,
    the largest roll and pitch, and the outcome where the rows carry one."""
    import math
    lines = ["| plant | controller | RMS e x, y, z [m] | RMS psi [rad] | tail [m] | reach [s] "
             "| sat % | max roll, pitch [deg] | outcome |",
             "|---|---|---|---|---|---|---|---|---|"]
    for m in rows:
        rms = m["rms_error"]
        tail = float(np.linalg.norm(m["rms_error_tail"][:3]))
        reach = m["reaching_time_s"]
        sat = ", ".join(f"{100 * v:.0f}" for v in m["saturation_fraction"])
        rp = m.get("max_abs_roll_pitch_rad", [0.0, 0.0])
        lines.append(
            f"| {m['plant']} | {m['controller']} | {', '.join(f'{v:.3g}' for v in rms[:3])} "
            f"| {rms[3]:.3g} | {tail:.3g} | {'never' if reach is None else f'{reach:.2f}'} "
            f"| {sat} | {math.degrees(rp[0]):.1f}, {math.degrees(rp[1]):.1f} "
            f"| {m.get('outcome', '-')} |")
    return "\n".join(lines)

