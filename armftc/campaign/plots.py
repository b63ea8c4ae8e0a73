"""Pictures of a campaign (PNG, matplotlib without a display): the tail-error distribution per
plant and controller, the outcome shares against the uncertainty level, and the stability
map, the tracked share over two swept factors, one panel per controller and plant."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from armftc.campaign.spec import factor_label
from armftc.sim.outcome import OUTCOMES

__all__ = ["plot_tail_errors", "plot_outcome_vs_level", "plot_stability_map", "swept_factors",
           "tracked_share", "plot_all"]

_COLORS = {"tracked": "#2ca02c", "degraded": "#ff7f0e", "diverged": "#7f7f7f",
           "capsized": "#d62728", "error": "#9467bd"}


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _col(table, name):
    return table.column(name).to_pylist()


def _label(v) -> str:
    if isinstance(v, str):
        try:
            v = json.loads(v)
        except ValueError:
            return v
    return f"{v:g}" if isinstance(v, float) else str(v)


def swept_factors(table) -> list[str]:
    """Numeric factor columns with more than one value (candidates for a map's axes)."""
    out = []
    for c in table.column_names:
        if not c.startswith("factor_") or c in ("factor_plant", "factor_controller"):
            continue
        vals = set(_col(table, c))
        if len(vals) > 1 and all(isinstance(v, (int, float)) for v in vals):
            out.append(c)
    return out


def _groups(table):
    plants, ctrls = _col(table, "factor_plant"), _col(table, "factor_controller")
    keys = list(dict.fromkeys(zip(plants, ctrls)))
    return keys, plants, ctrls


def plot_tail_errors(table, path: str | Path) -> Path:
    """Tail RMS position error (log scale) per plant and controller: every run a dot,
    coloured by outcome, with the median marked."""
    plt = _plt()
    keys, plants, ctrls = _groups(table)
    tail, outcome = _col(table, "tail_rms_xyz"), _col(table, "outcome")
    fig, ax = plt.subplots(figsize=(max(6.0, 1.1 * len(keys)), 4.2))
    rng = np.random.default_rng(0)   # jitter only, fixed: the same picture every time
    for i, key in enumerate(keys):
        idx = [j for j in range(len(tail)) if (plants[j], ctrls[j]) == key]
        y = np.array([tail[j] for j in idx], dtype=float)
        ok = np.isfinite(y) & (y > 0)
        x = i + rng.uniform(-0.25, 0.25, len(idx))
        ax.scatter(x[ok], y[ok], s=10, c=[_COLORS[outcome[j]] for j, g in zip(idx, ok) if g],
                   alpha=0.8, linewidths=0)
        if ok.any():
            ax.hlines(np.median(y[ok]), i - 0.35, i + 0.35, colors="k", lw=1.5)
    ax.set_yscale("log")
    ax.set_xticks(range(len(keys)), [f"{p}\n{c}" for p, c in keys], fontsize=8)
    ax.set_ylabel("tail RMS position error [m]")
    for kind in OUTCOMES:
        ax.scatter([], [], s=15, c=_COLORS[kind], label=kind)
    ax.legend(fontsize=7, ncol=len(OUTCOMES), loc="upper center", bbox_to_anchor=(0.5, -0.2),
              frameon=False)
    ax.grid(True, axis="y", alpha=0.3)
    ax.set_title("tail RMS error per run (black: median)")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def plot_outcome_vs_level(table, path: str | Path) -> Path:
    """Share of each outcome against ``factor_uncertainty_level``, one panel per plant and
    controller (stacked areas)."""
    plt = _plt()
    keys, plants, ctrls = _groups(table)
    level, outcome = _col(table, "factor_uncertainty_level"), _col(table, "outcome")
    levels = sorted(set(level))
    rows_, cols_ = list(dict.fromkeys(k[0] for k in keys)), list(dict.fromkeys(k[1] for k in keys))
    fig, axes = plt.subplots(len(rows_), len(cols_), figsize=(2.8 * len(cols_) + 1.2,
                                                             2.4 * len(rows_)),
                             sharex=True, sharey=True, squeeze=False)
    for key in keys:
        ax = axes[rows_.index(key[0])][cols_.index(key[1])]
        shares = []
        for lv in levels:
            idx = [j for j in range(len(level)) if (plants[j], ctrls[j]) == key and level[j] == lv]
            shares.append([sum(outcome[j] == k for j in idx) / max(len(idx), 1) for k in OUTCOMES])
        ax.stackplot(levels, np.array(shares).T, colors=[_COLORS[k] for k in OUTCOMES],
                     labels=OUTCOMES)
        ax.set_title(f"{key[0]} / {key[1]}", fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("uncertainty level")
    for row in axes:
        row[0].set_ylabel("share of runs")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, loc="center right")
    fig.tight_layout(rect=(0, 0, 0.86, 1))
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def tracked_share(table, x: str, y: str, plant: str, controller: str):
    """(x values, y values, share[len(y), len(x)]): the share of "tracked" runs of one plant
    and controller in each cell of factors ``x`` and ``y`` (NaN where there is no run)."""
    xs, ys, outcome = _col(table, x), _col(table, y), _col(table, "outcome")
    plants, ctrls = _col(table, "factor_plant"), _col(table, "factor_controller")
    xv, yv = sorted(set(xs)), sorted(set(ys))
    hits = np.zeros((len(yv), len(xv)))
    runs = np.zeros((len(yv), len(xv)))
    for j in range(len(xs)):
        if (plants[j], ctrls[j]) == (plant, controller):
            b, a = yv.index(ys[j]), xv.index(xs[j])
            runs[b, a] += 1
            hits[b, a] += outcome[j] == "tracked"
    with np.errstate(invalid="ignore", divide="ignore"):
        share = np.where(runs > 0, hits / np.maximum(runs, 1), np.nan)
    return xv, yv, share


def plot_stability_map(table, path: str | Path, x: str, y: str) -> Path:
    """Heat map of the tracked share over factors ``x`` and ``y`` (column names), one panel
    per plant and controller; each cell says its share in %."""
    plt = _plt()
    keys, _, _ = _groups(table)
    fig, axes = plt.subplots(1, len(keys), figsize=(3.4 * len(keys) + 0.8, 3.4), squeeze=False)
    im = None
    for ax, key in zip(axes[0], keys):
        xv, yv, share = tracked_share(table, x, y, *key)
        for b in range(len(yv)):
            for a in range(len(xv)):
                if share[b, a] == share[b, a]:
                    ax.text(a, b, f"{100 * share[b, a]:.0f}", ha="center", va="center",
                            fontsize=7, color="k")
        im = ax.imshow(share, origin="lower", cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
        ax.set_xticks(range(len(xv)), [_label(v) for v in xv], fontsize=7)
        ax.set_yticks(range(len(yv)), [_label(v) for v in yv], fontsize=7)
        ax.set_xlabel(factor_label(x))
        ax.set_title(f"{key[0]} / {key[1]}", fontsize=9)
    axes[0][0].set_ylabel(factor_label(y))
    fig.colorbar(im, ax=axes[0].tolist(), label="tracked share", shrink=0.9)
    path = Path(path)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def plot_all(table, folder: str | Path) -> list[Path]:
    """Every picture that fits ``table``'s factors, into ``folder`` (created), each through a
    temporary file renamed into place when all are drawn."""
    from armftc.outputs import Outputs

    folder = Path(folder)
    folder.mkdir(exist_ok=True)
    with Outputs() as out:
        plot_tail_errors(table, out.add(folder / "tail_errors.png"))
        swept = swept_factors(table)
        if "factor_uncertainty_level" in swept:
            plot_outcome_vs_level(table, out.add(folder / "outcome_vs_level.png"))
        maps = [c for c in swept if c != "factor_uncertainty_level"]
        if len(maps) >= 2:
            plot_stability_map(table, out.add(folder / "stability_map.png"), maps[0], maps[1])
    return out.written
