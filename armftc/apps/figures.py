"""Reproduce the paper's Figs. 3-6 as PNG files (headless).

    armftc-figures                     # 60 s, simplified plant, figures/
    armftc-figures --plant mujoco --out figures/mujoco

Runs the known-parameter variant (Fig. 3), ARM-FTC (Fig. 4) and RISE (Fig. 5) on the paper's
helix with its disturbance, then compares their tracking errors (Fig. 6). Prints the metrics
table and writes metrics.json beside the figures.

(``python scenarios/paper_figures.py`` is the same command.)
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from armftc.apps.cli import positive_float, run_main


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0] + "\n\n" + __doc__.split("\n\n")[2],
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--plant", default="simplified",
                        choices=("simplified", "mujoco-4dof", "mujoco"))
    parser.add_argument("--duration", type=positive_float, default=60.0)
    parser.add_argument("--dt", type=positive_float, default=1e-3)
    parser.add_argument("--disturbance", default="paper", choices=("paper", "none"))
    parser.add_argument("--out", type=Path, default=Path("figures"),
                        help="output folder (created if its parent exists; default figures)")
    args = parser.parse_args(argv)

    import armftc
    from armftc.viz import figures
    from armftc.controllers import make_controller
    from armftc.sim.metrics import format_table

    from armftc.apps.warmup import compile_notice
    from armftc.outputs import Outputs, check_output_dir

    check_output_dir(args.out, "--out")
    compile_notice()
    results = {}
    for name in ("known", "armftc", "rise"):
        plant = armftc.make_plant(args.plant, dt=args.dt)
        results[name] = armftc.simulate(
            plant, make_controller(name), armftc.Helix(), args.duration,
            disturbance=armftc.make_disturbance(args.disturbance), eta0=(0.0, 1.0, 0.0, 0.0))
        print(f"{name:>7}: done in {results[name].metrics['wall_time_s']:.1f} s", flush=True)
    args.out.mkdir(exist_ok=True)
    metrics = [r.metrics for r in results.values()]
    # each file to a temporary name, all renamed into place together at the end
    with Outputs() as out:
        figures.figure_response(results["known"], out.add(args.out / "fig3_known.png"),
                                number=3)
        figures.figure_response(results["armftc"], out.add(args.out / "fig4_armftc.png"),
                                number=4)
        figures.figure_rise(results["rise"], out.add(args.out / "fig5_rise.png"))
        figures.figure_errors(results, out.add(args.out / "fig6_errors.png"))
        out.add(args.out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    paths = [p for p in out.written if p.suffix == ".png"]
    print(format_table(metrics))
    for p in paths:
        print(f"wrote {p}")
    return 0


def cli() -> None:
    """Console entry point ``armftc-figures``."""
    sys.exit(run_main(main))


if __name__ == "__main__":
    cli()
