"""A campaign in one Rerun recording: the flown path of every run (or of a subset, such as
the worst ten) over the reference, coloured by outcome, on the ``sim_time`` timeline, so that
one sees where and when vehicles leave the path or roll over.

Entities: ``world/reference`` (static line strip of each grid point's reference),
``runs/<plant>/<controller>/run<i>/path`` (static, the whole flown path) and
``runs/<plant>/<controller>/run<i>/vehicle`` (a point moving along it, one row every
:data:`armftc.campaign.run.PATH_PERIOD` s). Replay a single run with frames through
``armftc-robustness replay``.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from armftc.campaign.run import PATH_PERIOD

__all__ = ["OUTCOME_COLORS", "select_runs", "write_campaign_recording", "run_entity"]

#: RGB of each outcome class.
OUTCOME_COLORS = {"tracked": (44, 160, 44), "degraded": (255, 127, 14),
                  "diverged": (127, 127, 127), "capsized": (214, 39, 40),
                  "error": (148, 103, 189)}


def _part(name: str) -> str:
    """An entity path part for a factor value (a user controller "dir/my.py:Cls" -> "my.py_Cls")."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", str(name).rsplit("/", 1)[-1]) or "_"


def run_entity(row: dict) -> str:
    """Entity path of a run's path and vehicle: ``runs/<plant>/<controller>/run<i>``."""
    return f"runs/{_part(row['factor_plant'])}/{_part(row['factor_controller'])}/run{row['run']}"


def select_runs(table, *, worst: int | None = None) -> list[int]:
    """Row positions to draw: all, or the ``worst`` by tail RMS error (a run that did not
    finish counts as the worst)."""
    n = table.num_rows
    if worst is None:
        return list(range(n))
    if isinstance(worst, bool) or not isinstance(worst, int) or worst < 1:
        raise ValueError(f"worst: expected an integer >= 1, got {worst!r}")
    tail = table.column("tail_rms_xyz").to_pylist()
    done = table.column("completed").to_pylist()
    key = [(-math.inf if not d or not (t == t) else -t) for t, d in zip(tail, done)]
    return sorted(sorted(range(n), key=lambda i: key[i])[:worst])


def write_campaign_recording(out: str | Path, path: str | Path | None = None, *,
                             worst: int | None = None) -> Path:
    """Write the campaign recording of the campaign folder ``out`` (default file:
    ``<out>/campaign.rrd``) and return its path."""
    import rerun as rr
    import rerun.blueprint as rrb

    from armftc.campaign.execute import load_results, read_manifest
    from armftc.campaign.spec import CampaignSpec
    from armftc.viz.recording import TIMELINE, open_recording

    out = Path(out)
    spec = CampaignSpec.from_dict(read_manifest(out)["spec"])
    table = load_results(out)
    rows = table.to_pylist()
    chosen = select_runs(table, worst=worst)
    path = out / "campaign.rrd" if path is None else Path(path)
    blueprint = rrb.Blueprint(rrb.Spatial3DView(origin="/", name="all runs"),
                              rrb.TimePanel(state="expanded"), collapse_panels=False)
    rec = open_recording(path, application_id="armftc_campaign", blueprint=blueprint)
    try:
        rr.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True, recording=rec)
        seen = set()
        for i in chosen:
            point = rows[i]["point"]
            if point in seen:
                continue
            seen.add(point)
            ref = spec.reference(spec.point_factors(point))
            ts = np.linspace(0.0, spec.duration, max(2, int(20 * spec.duration) + 1))
            pts = np.array([np.asarray(ref(t).eta[:3], dtype=float) for t in ts])
            rr.log(f"world/reference/point{point}", rr.LineStrips3D(
                [pts], colors=[(80, 200, 255)], radii=[0.01]), static=True, recording=rec)
        for i in chosen:
            r = rows[i]
            xyz = np.asarray(r["path_xyz"] or [], dtype=float).reshape(-1, 3)
            if len(xyz) == 0:
                continue
            color = OUTCOME_COLORS.get(r["outcome"], (255, 255, 255))
            base = run_entity(r)
            rr.log(f"{base}/path", rr.LineStrips3D([xyz], colors=[color], radii=[0.006]),
                   static=True, recording=rec)
            t = np.arange(len(xyz)) * PATH_PERIOD
            rr.send_columns(f"{base}/vehicle", indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                            columns=rr.Points3D.columns(positions=xyz, colors=[color] * len(xyz),
                                                        radii=[0.04] * len(xyz)),
                            recording=rec)
    finally:
        rec.flush()
        rec.disconnect()
    return path
