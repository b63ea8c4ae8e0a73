"""How do the controllers hold up when the plant is richer than their design model?

    armftc-compare                       # 3 controllers x 3 plants, 60 s
    armftc-compare --plants simplified mujoco --controllers armftc rise
    armftc-compare --json grid.json --jobs 2
    armftc-compare --gains tuned/best_gains.toml     # a tuned controller against the others
    armftc-compare --pivot a.json b.json   # one Markdown table of the tail error of --json runs
    armftc-compare --vehicles bluerov2-heavy --actuators ideal thrusters \
                   --currents 0,0,0 0.2,0,0 --roll-pitch-hold

Runs each vehicle's helix (armftc.vehicles.presets; the paper's with its disturbance unless
--disturbance none) for each (vehicle, actuators, current, plant, controller), in parallel
processes, and prints one metrics row per run, with the largest roll and pitch on the 6-DOF
plant. The simulations are deterministic: the same arguments give the same numbers (wall
times aside).

(``python scenarios/compare.py`` is the same command.)
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

from armftc.apps.cli import positive_float, positive_int, run_main
from armftc.vehicles.presets import PRESETS, preset
from armftc.controllers import CONTROLLERS
from armftc.plants import PLANTS
from armftc.vehicles import ACTUATORS



def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0] + "\n\n" + __doc__.split("\n\n")[2],
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--plants", nargs="+", default=list(PLANTS), choices=PLANTS)
    parser.add_argument("--controllers", nargs="+", default=list(CONTROLLERS),
                        help="names or module:Class (default: known armftc rise)")
    parser.add_argument("--duration", type=positive_float, default=60.0)
    parser.add_argument("--dt", type=positive_float, default=1e-3)
    parser.add_argument("--disturbance", default=None, choices=("paper", "none"),
                        help="default: the paper's on the paper's vehicle, none on others")
    parser.add_argument("--vehicles", nargs="+", default=["paper"], choices=PRESETS)
    parser.add_argument("--actuators", nargs="+", default=["ideal"], choices=ACTUATORS)
    parser.add_argument("--currents", nargs="+", default=None, metavar="VX,VY,VZ",
                        help="ocean currents to compare, world frame, m/s (default: still)")
    parser.add_argument("--roll-pitch-hold", action="store_true",
                        help="with thrusters: hold roll and pitch level (PD, "
                             "the vehicle preset's gains)")
    parser.add_argument("--gains", type=Path, default=None, metavar="FILE",
                        help="gains of the controllers that have a [gains.<controller>] "
                             "table in this TOML file (armftc-tune's best_gains.toml); the "
                             "others keep their defaults")
    parser.add_argument("--jobs", type=positive_int, default=min(4, os.cpu_count() or 1))
    parser.add_argument("--json", type=Path, default=None, help="write all metrics here")
    parser.add_argument("--markdown", action="store_true",
                        help="print the tables in Markdown, as docs/results.md holds them")
    parser.add_argument("--pivot", nargs="+", type=Path, default=None, metavar="JSON",
                        help="run nothing: print one Markdown table of the tail error (and "
                             "the outcome) per plant and controller, one column per "
                             "(actuators, hold, current) of these --json files")
    args = parser.parse_args(argv)
    if args.pivot is not None:
        print(pivot_markdown(args.pivot))
        return 0

    from armftc.campaign.execute import run_campaign
    from armftc.campaign.spec import CampaignSpec
    from armftc.controllers import make_controller, read_gains_file
    from armftc.apps.warmup import compile_notice
    from armftc.model.environment import parse_current
    from armftc.sim.metrics import format_markdown, format_table
    from armftc.outputs import check_output_file, write_text

    if args.json is not None:
        check_output_file(args.json, "--json")
    for name in args.controllers:
        try:
            make_controller(name)
        except ValueError as exc:
            raise ValueError(f"--controllers: {exc}") from None
    gains = {} if args.gains is None else read_gains_file(args.gains)
    unused = sorted(set(gains) - set(args.controllers))
    if unused:
        raise ValueError(f"--gains {args.gains}: a [gains.{unused[0]}] table for a controller "
                         f"not compared (--controllers {' '.join(args.controllers)})")
    if args.roll_pitch_hold and args.actuators != ["thrusters"]:
        raise ValueError("--roll-pitch-hold acts through the thrusters: use --actuators "
                         "thrusters")
    currents = [[0.0, 0.0, 0.0]] if args.currents is None else \
        [list(parse_current(c, "--currents")) for c in args.currents]
    disturbances = {v: args.disturbance or preset(v).disturbance for v in args.vehicles}
    compile_notice()
    rows = []
    for vehicle in args.vehicles:
        # the nominal case of a campaign: one draw, no uncertainty (armftc.campaign)
        spec = CampaignSpec(name="compare", draws=1, duration=args.duration, dt=args.dt,
                            grid={"vehicle": [vehicle], "actuators": args.actuators,
                                  "roll_pitch_hold": [bool(args.roll_pitch_hold)],
                                  "current": currents, "plant": args.plants,
                                  "controller": args.controllers,
                                  "disturbance": [disturbances[vehicle]]},
                            gains=gains)
        result = run_campaign(spec, None, workers=args.jobs, chunk_runs=1)
        for r in result.rows:
            m = json.loads(r["metrics_json"])
            m.update({k: r[k] for k in ("wall_time_s", "realtime_factor")})
            m.update(vehicle=vehicle, actuators=r["factor_actuators"],
                     current=r["factor_current"], outcome=r["outcome"],
                     roll_pitch_hold=bool(args.roll_pitch_hold))
            rows.append(m)
    groups = {}
    for m in rows:
        groups.setdefault((m["vehicle"], m["actuators"], str(m["current"])), []).append(m)
    for (vehicle, actuators, current), group in groups.items():
        hold = ", roll/pitch hold" if args.roll_pitch_hold else ""
        if gains:
            hold += f", gains of {', '.join(sorted(gains))} from {args.gains}"
        title = (f"{vehicle}: helix, {args.duration:g} s, disturbance {disturbances[vehicle]}, "
                 f"{actuators} actuators{hold}, current {current} m/s, dt {args.dt:g} s")
        if args.markdown:
            print(f"\n{title}\n\n{format_markdown(group)}")
            continue
        print(f"\n{title}")
        print(format_table(group))
        print("largest |roll|, |pitch| [deg] and outcome:")
        for m in group:
            roll, pitch = m["max_abs_roll_pitch_rad"]
            print(f"  {m['plant']:<12} {m['controller']:<10} {math.degrees(roll):6.2f} "
                  f"{math.degrees(pitch):6.2f}  {m['outcome']}")
    if args.json is not None:
        write_text(args.json, json.dumps(rows, indent=2) + "\n")
        print(f"metrics written to {args.json}")
    return 0


def pivot_markdown(paths) -> str:
    """The tail RMS position error [m] (norm of x, y, z) of every row of compare.py --json
    files, one row per (plant, controller), one column per (vehicle, actuators, hold,
    current), the outcome beside it where it is not "tracked"."""
    import numpy as np
    rows = []
    for p in paths:
        try:
            rows += json.loads(Path(p).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise ValueError(f"--pivot {p}: not a compare.py --json file ({exc})") from None
    if not rows or not all("rms_error_tail" in m and "plant" in m for m in rows):
        raise ValueError("--pivot: expected compare.py --json files")

    def column(m):
        cur = json.loads(m["current"]) if isinstance(m["current"], str) else m["current"]
        speed = float(np.linalg.norm(cur))
        label = m["actuators"] + (" + hold" if m.get("roll_pitch_hold") else "")
        label += f", {speed:g} m/s current" if speed else ""
        return (f"{m['vehicle']}: " if len({r['vehicle'] for r in rows}) > 1 else "") + label

    cols, keys, cells = [], [], {}
    for m in rows:
        c, k = column(m), (m["plant"], m["controller"])
        cols += [c] if c not in cols else []
        keys += [k] if k not in keys else []
        tail = float(np.linalg.norm(m["rms_error_tail"][:3]))
        out = m.get("outcome", "tracked")
        cells[k, c] = f"{tail:.2g}" + ("" if out == "tracked" else f" ({out})")
    lines = ["| plant | controller | " + " | ".join(cols) + " |",
             "|---" * (len(cols) + 2) + "|"]
    for k in keys:
        lines.append(f"| {k[0]} | {k[1]} | " + " | ".join(cells.get((k, c), "-")
                                                       for c in cols) + " |")
    return "\n".join(lines)


def cli() -> None:
    """Console entry point ``armftc-compare``."""
    sys.exit(run_main(main))


if __name__ == "__main__":
    cli()
