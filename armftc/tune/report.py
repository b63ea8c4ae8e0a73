"""What a tuning leaves behind: ``best_gains.toml``, the convergence plot, ``summary.md`` and
the recording of the tuned and the start gains on the worst validation vehicle."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

__all__ = ["toml_dumps", "best_gains_text", "plot_convergence", "summary_markdown",
           "worst_vehicle", "record_worst"]

_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(k: str) -> str:
    return k if _BARE.match(k) else '"' + k.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"toml: {v!r} has no TOML form here")
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise ValueError(f"toml: cannot write a {type(v).__name__}")


def toml_dumps(data: dict, _prefix: str = "") -> str:
    """TOML of plain data (numbers, strings, booleans, lists, nested tables), enough for
    specs and gain files; ``tomllib.loads`` reads it back to the same data (None values
    are left out)."""
    lines = [f"{_key(k)} = {_value(v)}" for k, v in data.items()
             if v is not None and not isinstance(v, dict)]
    out = "\n".join(lines) + ("\n" if lines else "")
    for k, v in data.items():
        if isinstance(v, dict):
            name = f"{_prefix}{_key(k)}"
            head = not v or any(not isinstance(x, dict) for x in v.values())
            out += (f"\n[{name}]\n" if head else "") + toml_dumps(v, _prefix=f"{name}.")
    return out


def best_gains_text(controller: str, gains: dict, comment: str) -> str:
    """The ``[gains.<controller>]`` fragment that ``helix.py --gains``, ``compare.py --gains``
    and campaign specs read."""
    head = "".join(f"# {line}\n" for line in comment.splitlines())
    return head + toml_dumps({"gains": {controller: gains}})


def plot_convergence(rows: list[dict], start: dict, path: Path, title: str) -> None:
    """Objective and tracked share of every evaluation, with the best so far."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rows = sorted(rows, key=lambda r: r["evaluation"])
    ev = np.array([r["evaluation"] + 1 for r in rows])
    f = np.array([r["objective"] for r in rows])
    share = np.array([r["tracked_share"] for r in rows])
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    a1.scatter(ev, f, s=8, alpha=0.5, label="candidate")
    a1.plot(ev, np.minimum.accumulate(f), color="C3", label="best so far")
    a1.axhline(start["objective"], color="0.4", ls="--", label="start gains")
    a1.set_ylabel("objective [draws not tracked + tail term]")
    a1.legend(loc="upper right")
    a1.set_title(title)
    best_i = [int(np.argmin(f[:i + 1])) for i in range(len(f))]
    a2.scatter(ev, 100 * share, s=8, alpha=0.5)
    a2.plot(ev, 100 * share[best_i], color="C3", label="of the best so far")
    a2.axhline(100 * start["tracked_share"], color="0.4", ls="--", label="start gains")
    a2.set_xlabel("evaluations [candidates]")
    a2.set_ylabel("tracked training draws [%]")
    a2.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fmt(v, digits=3):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{digits}g}"


def _set_line(label, s):
    return (f"| {label} | {s['tracked']}/{s['n']} | {100 * s['share']:.1f} % "
            f"[{100 * s['lo']:.1f}, {100 * s['hi']:.1f}] | {_fmt(s['tail_q'])} | "
            f"{s['capsized']} | {s['diverged']} | {s['degraded']} | {s['error']} |")


def summary_markdown(ctx: dict) -> str:
    """summary.md of a tuning, from the context :func:`armftc.tune.run.tune` assembles."""
    spec = ctx["spec"]
    L = [f"# Tuning {spec.campaign.name}: {spec.controller}", ""]
    L += [ctx["objective_text"] + ".", ""]
    L += [f"Training: {spec.campaign.n_runs} runs of {spec.campaign.duration:g} s "
          f"(campaign seed {spec.campaign.seed}); search: CMA-ES (pycma {ctx['cma']}), "
          f"{ctx['evaluations']} candidates in {ctx['generations']} generations of "
          f"{spec.population}, seed {spec.seed}; {ctx['stop']}.", ""]
    L += ["Reproduce: `" + ctx["command"] + "`", ""]
    L += ["## Gains", "", "| gain | bounds | scale | start | tuned |", "|---|---|---|---|---|"]
    for dm in spec.dims:
        L.append(f"| {dm.key} | [{dm.low:g}, {dm.high:g}] | {dm.scale} | "
                 f"{ctx['start_values'][dm.key]:.4g} | {ctx['best_values'][dm.key]:.4g} |")
    s, b = ctx["start_row"], ctx["best_row"]
    L += ["", "## Training vehicles", "",
          "| gains | objective | tracked | tail q | saturation |", "|---|---|---|---|---|",
          f"| start | {s['objective']:.4f} | {s['tracked']}/{s['draws']} | "
          f"{_fmt(s['tail_q'])} | {_fmt(s['saturation'])} |",
          f"| tuned | {b['objective']:.4f} | {b['tracked']}/{b['draws']} | "
          f"{_fmt(b['tail_q'])} | {_fmt(b['saturation'])} |", ""]
    val = ctx.get("validation")
    if val:
        L += _validation_sections(spec, ctx, val)
    return "\n".join(L) + "\n"


def _validation_sections(spec, ctx, val) -> list[str]:
    from armftc.tune.validate import horizon_changes, paired, set_summary
    q = spec.objective.tail_quantile
    L = []
    for key, dur in (("T", spec.validation_duration), ("2T", 2 * spec.validation_duration)):
        if key not in val:
            continue
        n = spec.validation.draws
        L += [f"## Validation: {n} unseen vehicles x {dur:g} s (seed "
              f"{spec.validation_seed})", "",
              f"`armftc-robustness {ctx['val_specs'][key]}/<set>.toml --out DIR` reruns each "
              f"row (the specs are in that folder).", "",
              f"| gains | tracked | share [95 % Wilson] | tail q{100 * q:g} [m] | capsized | "
              f"diverged | degraded | error |", "|---|---|---|---|---|---|---|---|"]
        for label, rows in val[key].items():
            L.append(_set_line(label, set_summary(rows, tail_quantile=q)))
        L += ["", "Paired on the same vehicles (tracked by only one of the two; exact "
              "McNemar p):", "", "| tuned vs | both | only tuned | only other | neither | p |",
              "|---|---|---|---|---|---|"]
        for label, rows in val[key].items():
            if label == "tuned":
                continue
            p = paired(val[key]["tuned"], rows)
            L.append(f"| {label} | {p['both']} | {p['only_a']} | {p['only_b']} | "
                     f"{p['neither']} | {p['p']:.3g} |")
        L.append("")
    if "2T" in val:
        L += ["## Does the horizon change the verdict?", "",
              "| gains | outcome changed T -> 2T | tracked at T, not at 2T | gained |",
              "|---|---|---|---|"]
        for label in val["T"]:
            h = horizon_changes(val["T"][label], val["2T"][label])
            L.append(f"| {label} | {h['changed']} | {h['lost']} | {h['gained']} |")
        L += ["", ctx["horizon_verdict"], ""]
    if "map" in val:
        L += _map_section(spec, val["map"])
    if "sensitivity" in val:
        L += _sensitivity_section(spec, ctx, val["sensitivity"])
    return L


def _sensitivity_section(spec, ctx, sens) -> list[str]:
    from armftc.tune.validate import SENSITIVITY_FACTORS, SENSITIVITY_STEPS, set_summary
    q = spec.objective.tail_quantile
    n = spec.validation.sensitivity_draws
    L = [f"## Which gains matter: one at a time around the tuned gains ({n} validation "
         f"vehicles x {spec.validation_duration:g} s)", "",
         f"Tracked share, and the tail q{100 * q:g} [m] among the tracked. A log-scale gain "
         f"is multiplied by {', '.join(f'{f:g}' for f in SENSITIVITY_FACTORS)}; a linear one "
         f"moved by {', '.join(f'{s:+g}' for s in SENSITIVITY_STEPS)} of its range (clipped "
         f"to the bounds). Specs: `{ctx['val_specs']['sensitivity']}/`.", "",
         "| gain | " + " | ".join(f"point {i + 1}" for i in range(5)) + " |",
         "|---" * 6 + "|"]
    from armftc.tune.validate import sensitivity_values
    for dm in spec.dims:
        rows = sens[dm.key]
        col = f"factor_gains.{dm.key}"
        cells = []    # one per point, in order (a point clipped to a bound repeats its cell)
        for v in sensitivity_values(dm, ctx["best_values"][dm.key]):
            s = set_summary([r for r in rows if r[col] == v], tail_quantile=q)
            cells.append(f"{v:.3g}: {100 * s['share']:.0f} % ({_fmt(s['tail_q'], 2)})")
        L.append(f"| {dm.key} | " + " | ".join(cells) + " |")
    L.append("")
    return L


_LETTER = {"tracked": "T", "degraded": "d", "capsized": "C", "diverged": "X", "error": "E"}


def _map_section(spec, maps) -> list[str]:
    keys = list(spec.validation.stability_map)
    if len(keys) != 2:
        return []
    kr, kc = keys
    from armftc.campaign.spec import factor_label
    L = [f"## The nominal vehicle's stability map ({spec.validation_duration:g} s)", "",
         "T tracked, d degraded, C capsized, X diverged, E error.", ""]
    for label, rows in maps.items():
        cols = sorted({r[f"factor_{kc}"] for r in rows})
        L += [f"{label}: rows {factor_label(kr)}, columns {factor_label(kc)}", "",
              "| | " + " | ".join(f"{c:g}" for c in cols) + " |",
              "|---" * (len(cols) + 1) + "|"]
        for rv in sorted({r[f"factor_{kr}"] for r in rows}):
            cells = {r[f"factor_{kc}"]: _LETTER.get(r["outcome"], "?") for r in rows
                     if r[f"factor_{kr}"] == rv}
            L.append(f"| {rv:g} | " + " | ".join(cells[c] for c in cols) + " |")
        L.append("")
    return L


def worst_vehicle(rows: list[dict]) -> dict:
    """The worst run of a set: not tracked, earliest failure first; else the largest tail."""
    def key(r):
        if r["outcome"] != "tracked":
            t = r["outcome_t_s"]
            return (0, t if isinstance(t, float) and math.isfinite(t) else math.inf)
        return (1, -r["tail_rms_xyz"])
    return min(rows, key=key)


def record_worst(sets: dict, index: int, path: Path) -> Path:
    """Fly run ``index`` of each campaign of ``sets`` ({label: CampaignSpec}, the same
    vehicle for each) and write one Rerun recording: the reference, each set's flown path
    and vehicle on the ``sim_time`` timeline, and their roll, pitch and tracking error."""
    import rerun.blueprint as rrb

    from armftc.outputs import close_recording, replacing
    from armftc.viz.recording import open_recording

    labels = list(sets)
    blueprint = rrb.Blueprint(
        rrb.Horizontal(rrb.Spatial3DView(origin="/", name="flown paths"),
                       rrb.Vertical(*[rrb.TimeSeriesView(origin=f"/{q}", name=q)
                                      for q in ("roll_deg", "pitch_deg", "error_m")])),
        collapse_panels=False)
    with replacing(path) as tmp:      # the old file stays whole until the new one is
        rec = open_recording(tmp, application_id="armftc_tune", blueprint=blueprint)
        _record(rec, sets, index, labels)
        close_recording(rec, path)
    return Path(path)


def _record(rec, sets: dict, index: int, labels: list) -> None:
    import rerun as rr

    from armftc.campaign.run import build_run
    from armftc.errors import SimulationDivergedError
    from armftc.sim.runner import KeepResult, simulate
    from armftc.viz.recording import TIMELINE

    colors = [(44, 160, 44), (150, 150, 150), (31, 119, 180), (214, 39, 40)]
    rr.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True, recording=rec)
    for j, label in enumerate(labels):
        spec = sets[label]
        setup = build_run(spec, index)
        keep = KeepResult()
        try:       # a run that diverges is drawn up to its divergence
            simulate(setup.plant, setup.controller, setup.reference, spec.duration,
                     disturbance=setup.disturbance, eta0=setup.eta0, observers=[keep],
                     sensor_noise=setup.noise, run=setup.run_options(spec, decimation=10))
        except SimulationDivergedError:
            pass
        res = keep.result
        if res is None or res.n == 0:
            continue
        if j == 0:
            ts = np.linspace(0.0, spec.duration, int(20 * spec.duration) + 1)
            ref = np.array([setup.reference(t).eta[:3] for t in ts])
            rr.log("world/reference", rr.LineStrips3D([ref], colors=[(80, 200, 255)],
                                                      radii=[0.01]),
                   static=True, recording=rec)
        n = res.n
        xyz, t = res.position[:n], res.t[:n]
        c = colors[j % len(colors)]
        rr.log(f"world/{label}/path", rr.LineStrips3D([xyz], colors=[c], radii=[0.008]),
               static=True, recording=rec)
        idx = [rr.TimeColumn(TIMELINE, duration=t)]
        rr.send_columns(f"world/{label}/vehicle", indexes=idx,
                        columns=rr.Points3D.columns(positions=xyz, radii=[0.05] * n,
                                                    colors=[c] * n), recording=rec)
        for name, series in (("roll_deg", np.degrees(res.rpy[:n, 0])),
                             ("pitch_deg", np.degrees(res.rpy[:n, 1])),
                             ("error_m", np.linalg.norm(res.e[:n, :3], axis=1))):
            rr.log(f"{name}/{label}", rr.SeriesLines(colors=[c], names=[label]),
                   static=True, recording=rec)
            rr.send_columns(f"{name}/{label}", indexes=idx,
                            columns=rr.Scalars.columns(scalars=series), recording=rec)
