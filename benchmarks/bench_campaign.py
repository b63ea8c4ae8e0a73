"""Cost of the campaign machinery around the simulations, and campaign throughput.

    python benchmarks/bench_campaign.py [--runs 8] [--duration 10] [--workers N]

Runs the same small campaign (6-DOF plant, ARM-FTC, +-20 % mass and added mass) twice:
in this process (workers 0), where the overhead per run is the campaign's wall time less
the closed loops' own time (``metrics["wall_time_s"]``: plant, controller, runner), i.e.
building the drawn vehicle, classifying, flattening the row and writing the Parquet part;
and on a pool of ``--workers`` processes, for the throughput in simulated seconds per wall
second. Timing lives here, never in tests.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

from armftc.campaign.execute import run_campaign
from armftc.campaign.spec import CampaignSpec


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args(argv)
    spec = CampaignSpec.from_dict({
        "name": "bench", "seed": 0, "draws": args.runs, "duration": args.duration,
        "grid": {"plant": ["mujoco"], "controller": ["armftc"]},
        "uncertainty": {"mass": {"relative": 0.2}, "added_mass": {"relative": 0.2}}})
    with tempfile.TemporaryDirectory() as tmp:
        # warm up: imports and the model's first compile are paid once per process
        run_campaign(spec.replace(draws=1, duration=0.01), None, workers=0)
        t0 = time.perf_counter()
        res = run_campaign(spec, Path(tmp) / "serial", workers=0)
        wall = time.perf_counter() - t0
        loops = sum(r["wall_time_s"] for r in res.table().to_pylist())
        t0 = time.perf_counter()
        par = run_campaign(spec, Path(tmp) / "pool", workers=args.workers)
        wall_pool = time.perf_counter() - t0
    over = wall - loops
    print(f"{args.runs} runs of {args.duration:g} s (mujoco, armftc)")
    print(f"in process: wall {wall:.2f} s, closed loops {loops:.2f} s, campaign overhead "
          f"{1000 * over / args.runs:.1f} ms per run = {100 * over / loops:.2f} % of the "
          f"simulation time; {res.sim_s / wall:.1f} simulated s per wall s")
    print(f"{args.workers} workers: wall {wall_pool:.2f} s (process start-up included), "
          f"{par.sim_s / wall_pool:.1f} simulated s per wall s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
