#!/usr/bin/env python3
"""Regenerate the pictures of README.md, docs/results.md and docs/bluerov2.md (headless):

    python docs/make_images.py            # writes docs/images/*.png

* chase_frames.png: four chase-camera frames of ARM-FTC's known-parameter variant on the
  6-DOF MuJoCo plant along the paper's helix (rendered by armftc.viz.rendering.FrameRenderer,
  the same code that draws the recording's video stream, here in this process);
* fig6_errors.png: the paper's Fig. 6 (tracking errors of the three controllers) on the
  simplified model, from armftc.viz.figures;
* plants_roll.png: tracking error and roll of the three controllers on the 6-DOF plant;
* bluerov2_frames.png: four chase-camera frames of ARM-FTC flying the BlueROV2 Heavy on its
  thrusters, roll and pitch held, in a 0.2 m/s current.
"""

from __future__ import annotations

from pathlib import Path

from armftc.viz.gl import configure_gl

configure_gl()

import numpy as np  # noqa: E402

import armftc  # noqa: E402
from armftc import figures  # noqa: E402
from armftc.controllers import make_controller  # noqa: E402
from armftc.viz.rendering import FrameRenderer  # noqa: E402

OUT = Path(__file__).resolve().parent / "images"


def run(plant, controller, duration=60.0):
    return armftc.simulate(armftc.make_plant(plant), make_controller(controller), armftc.Helix(),
                           duration, disturbance=armftc.PaperDisturbance(),
                           eta0=(0.0, 1.0, 0.0, 0.0))


def main() -> None:
    from PIL import Image
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    OUT.mkdir(parents=True, exist_ok=True)
    six = {name: run("mujoco", name) for name in ("known", "armftc", "rise")}

    Image.fromarray(frame_grid(FrameRenderer(width=480, height=360, workers=0), six["known"],
                               (2.0, 12.0, 25.0, 40.0))).save(OUT / "chase_frames.png")

    simple = {name: run("simplified", name) for name in ("known", "armftc", "rise")}
    figures.figure_errors(simple, OUT / "fig6_errors.png")

    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for name, res in six.items():
        label = figures.LABELS[name]
        axes[0].semilogy(res.t, np.linalg.norm(res.e[:, :3], axis=1) + 1e-6, lw=0.8, label=label)
        axes[1].plot(res.t, np.degrees(res.rpy[:, 0]), lw=0.8, label=label)
    axes[0].set_ylabel("|position error| [m]")
    axes[1].set_ylabel("roll [deg]")
    axes[1].set_xlabel("t [s]")
    axes[0].legend(fontsize=8)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle("6-DOF MuJoCo plant: the 4-DOF-designed controllers meet roll")
    fig.tight_layout()
    fig.savefig(OUT / "plants_roll.png", dpi=110)
    plt.close(fig)
    bluerov2_frames(OUT / "bluerov2_frames.png")
    for name in ("chase_frames.png", "fig6_errors.png", "plants_roll.png", "bluerov2_frames.png"):
        print(f"wrote {OUT / name}")


def bluerov2_frames(path: Path) -> None:
    from PIL import Image

    from armftc.sim.factory import PlantOptions, make_vehicle_plant
    from armftc.vehicles.presets import preset

    opts = PlantOptions(vehicle="bluerov2-heavy", actuators="thrusters", hold=preset("bluerov2-heavy").hold,
                        current=(0.2, 0.0, 0.0))
    plant, vehicle = make_vehicle_plant("mujoco", options=opts)
    r = armftc.simulate(plant, make_controller("armftc", plant.params),
                        preset("bluerov2-heavy").helix, 30.0, eta0=(0.0, 1.0, 0.0, 0.0))
    renderer = FrameRenderer(vehicle=vehicle, width=480, height=360, workers=0)
    Image.fromarray(frame_grid(renderer, r, (0.5, 3.0, 12.0, 25.0))).save(path)


def frame_grid(renderer, result, times) -> np.ndarray:
    """Four chase-camera frames of ``result`` at ``times`` (s) as a 2 x 2 grid; closes the
    renderer."""
    tiles = []
    for t in times:
        k = int(round(t / result.control_dt))
        tiles.append(renderer.render(result.position[k], result.quat[k]).copy())
    renderer.close()
    return np.concatenate([np.concatenate(tiles[:2], axis=1),
                           np.concatenate(tiles[2:], axis=1)])


if __name__ == "__main__":
    main()
