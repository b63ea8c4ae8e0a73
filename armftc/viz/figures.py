"""Paper-style figures (Wu 2022, Figs. 3-6) from SimulationResults, drawn headless (Agg)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["figure_response", "figure_rise", "figure_errors", "LABELS"]

LABELS = {"known": "known parameters", "armftc": "ARM-FTC (adaptive)", "rise": "RISE"}
_AXES = ("x [m]", "y [m]", "z [m]", r"$\psi$ [rad]")
_TAU = ("X [N]", "Y [N]", "Z [N]", "N [N m]")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _tracking_3d(ax, r, title):
    ax.plot(*r.eta_d[:, :3].T, "k--", lw=1.0, label="desired")
    ax.plot(*r.eta[:, :3].T, "C0", lw=1.2, label="actual")
    ax.scatter(*r.eta[0, :3], color="C3", s=15, label="start")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize=7)


def figure_response(r, path: Path, *, number: int) -> Path:
    """Figs. 3 and 4: (a) 3-D tracking, (b) ||s||, (c) control inputs, (d) phi_hat if any."""
    plt = _plt()
    panels = 4 if r.phi_hat is not None else 3
    fig = plt.figure(figsize=(4.2 * panels, 4.0))
    ax = fig.add_subplot(1, panels, 1, projection="3d")
    _tracking_3d(ax, r, f"(a) trajectory tracking, {LABELS.get(r.controller, r.controller)}")
    ax = fig.add_subplot(1, panels, 2)
    ax.semilogy(r.t, np.linalg.norm(r.s, axis=1), "C0", lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("||s||")
    ax.set_title("(b) norm of the sliding surface")
    ax.grid(True, which="both", alpha=0.3)
    ax = fig.add_subplot(1, panels, 3)
    for i in range(4):
        ax.plot(r.t, r.tau_applied[:, i], lw=0.6, label=_TAU[i])
    ax.axhline(r.tau_max[0], color="k", ls=":", lw=0.8)
    ax.axhline(-r.tau_max[0], color="k", ls=":", lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("applied input")
    ax.set_title("(c) control inputs (saturated)")
    ax.legend(fontsize=7, ncol=2)
    if r.phi_hat is not None:
        ax = fig.add_subplot(1, panels, 4)
        ax.plot(r.t, r.phi_hat, lw=0.6)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(r"$\hat\phi$")
        ax.set_title("(d) learned parameters")
    fig.suptitle(f"Fig. {number}: {r.plant} plant, {r.duration:g} s")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def figure_rise(r, path: Path) -> Path:
    """Fig. 5: tracking with the robust asymptotic baseline."""
    plt = _plt()
    fig = plt.figure(figsize=(9, 4))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    _tracking_3d(ax, r, "(a) trajectory tracking, RISE")
    ax = fig.add_subplot(1, 2, 2)
    for i in range(4):
        ax.plot(r.t, r.tau_applied[:, i], lw=0.6, label=_TAU[i])
    ax.set_xlabel("t [s]")
    ax.set_title("(b) control inputs")
    ax.legend(fontsize=7)
    fig.suptitle("Fig. 5: robust asymptotic tracking (RISE)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def figure_errors(results: dict, path: Path) -> Path:
    """Fig. 6: tracking errors of the controllers, one panel per axis."""
    plt = _plt()
    fig, axes = plt.subplots(4, 1, figsize=(8, 8), sharex=True)
    for name, r in results.items():
        for i, ax in enumerate(axes):
            ax.plot(r.t, r.e[:, i], lw=0.8, label=LABELS.get(name, name))
    for i, ax in enumerate(axes):
        ax.set_ylabel(f"e {_AXES[i]}")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("Fig. 6: tracking errors of the three controllers")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
