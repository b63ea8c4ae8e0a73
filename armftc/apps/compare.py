"""How do the controllers hold up when the plant is richer than their design model?

    armftc-compare                       # 3 controllers x 3 plants, 60 s
    armftc-compare --plants simplified mujoco --controllers armftc rise
    armftc-compare --json grid.json --jobs 2

Runs the paper's helix (with its disturbance unless --disturbance none) for each
(plant, controller) pair, in parallel processes, and prints one metrics row per run. The
simulations are deterministic: the same arguments give the same numbers (wall times aside).

(``python scenarios/compare.py`` is the same command.)
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from armftc.cli import positive_float, positive_int, run_main

PLANTS = ("simplified", "mujoco-4dof", "mujoco")
CONTROLLERS = ("known", "armftc", "rise")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--plants", nargs="+", default=list(PLANTS), choices=PLANTS)
    parser.add_argument("--controllers", nargs="+", default=list(CONTROLLERS),
                        help="names or module:Class (default: known armftc rise)")
    parser.add_argument("--duration", type=positive_float, default=60.0)
    parser.add_argument("--dt", type=positive_float, default=1e-3)
    parser.add_argument("--disturbance", default="paper", choices=("paper", "none"))
    parser.add_argument("--jobs", type=positive_int, default=min(4, os.cpu_count() or 1))
    parser.add_argument("--json", type=Path, default=None, help="write all metrics here")
    args = parser.parse_args(argv)

    from armftc.campaign.execute import run_campaign
    from armftc.campaign.spec import CampaignSpec
    from armftc.metrics import format_table

    if args.json is not None and not args.json.resolve().parent.is_dir():
        raise ValueError(f"--json: directory {str(args.json.parent)!r} does not exist")
    # the nominal case of a campaign: one draw, no uncertainty (armftc.campaign)
    spec = CampaignSpec(name="compare", draws=1, duration=args.duration, dt=args.dt,
                        grid={"plant": args.plants, "controller": args.controllers,
                              "disturbance": [args.disturbance]})
    result = run_campaign(spec, None, workers=args.jobs, chunk_runs=1)
    rows = []
    for r in result.rows:
        m = json.loads(r["metrics_json"])
        m.update({k: r[k] for k in ("wall_time_s", "realtime_factor")})
        rows.append(m)
    print(f"helix, {args.duration:g} s, disturbance {args.disturbance}, dt {args.dt:g} s")
    print(format_table(rows))
    if any(r["plant"] == "mujoco" for r in rows):
        print("\nlargest |roll|, |pitch| on the 6-DOF plant [rad]:")
        for r in rows:
            if r["plant"] == "mujoco":
                roll, pitch = r["max_abs_roll_pitch_rad"]
                print(f"  {r['controller']:<10} {roll:.4f}  {pitch:.4f}")
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
        print(f"metrics written to {args.json}")
    return 0


def cli() -> None:
    """Console entry point ``armftc-compare``."""
    sys.exit(run_main(main))


if __name__ == "__main__":
    cli()
