"""The engine's cost per step with the testbed loop's effects on, against off (issue 22):
the BlueROV2 Heavy on its thrusters, the known-parameter law in the compiled loop, 1 kHz
plant steps, on the 6-DOF body and the 4-DOF model:

    python benchmarks/bench_testbed.py            # 60 s runs, best of 5 (about a minute)
    python benchmarks/bench_testbed.py --quick

* off: thrusters, no faults, the controller sees every step at once;
* faults: t1 failing at 1 s with the fault-aware allocation (its offsets recomputed once),
  t6 at 50 % from 2 s;
* timing: the navigation at realistic rates and latencies (position 1 Hz 0.5 s late,
  velocity 5 Hz, depth and heading 10 Hz) and a command latency of 1 period, at 50 Hz
  control;
* both, and "off" at 50 Hz control (the baseline of the timed runs).

The runs alternate (off, faults, timing, ...) so that drift of the machine's speed falls on
all of them alike; each figure is the best of the repeats, in microseconds a plant step.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import armftc  # noqa: E402
from armftc.model.environment import SensorNoise  # noqa: E402
from armftc.sim.factory import PlantOptions, make_vehicle_plant  # noqa: E402

BLUE = "bluerov2-heavy"
FAULTS = ("t1=failure@1", "t6=loss:0.5@2")
TIMING = SensorNoise(sigma=(0.0,) * 8,
                     rate={"position": 1.0, "depth": 10.0, "heading": 10.0, "velocity": 5.0},
                     latency={"position": 0.5})


def _case(name: str, plant_name: str):
    faults = name in ("faults", "both")
    timed = name in ("timing", "both", "off50")
    opts = PlantOptions(vehicle=BLUE, actuators="thrusters", faults=FAULTS if faults else (),
                        fault_aware=faults)
    noise = TIMING if name in ("timing", "both") else None
    run = armftc.RunOptions(control_dt=0.02 if timed else None, decimation=100,
                            command_latency=1 if name in ("timing", "both") else 0)
    return plant_name, opts, noise, run


def _time(plant_name, opts, noise, run, duration) -> float:
    plant, _ = make_vehicle_plant(plant_name, options=opts)
    law = armftc.make_controller("known", plant.params)
    t0 = time.perf_counter()
    armftc.simulate(plant, law, armftc.preset(BLUE).helix, duration, sensor_noise=noise,
                    run=run)
    return (time.perf_counter() - t0) / round(duration / plant.dt) * 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="10 s runs, best of 3")
    args = ap.parse_args(argv)
    duration, repeats = (10.0, 3) if args.quick else (60.0, 5)
    names = ("off", "faults", "off50", "timing", "both")
    for plant_name in ("mujoco", "simplified"):
        for name in names:                                  # compile every path first
            _time(*_case(name, plant_name), 0.1)
        best = {n: float("inf") for n in names}
        for _ in range(repeats):
            for name in names:
                best[name] = min(best[name], _time(*_case(name, plant_name), duration))
        print(f"{plant_name}: us per plant step, best of {repeats} x {duration:g} s")
        print(f"  off (1 kHz control)   {best['off']:7.2f}")
        print(f"  faults                {best['faults']:7.2f}  "
              f"({100 * (best['faults'] / best['off'] - 1):+.1f} %)")
        print(f"  off (50 Hz control)   {best['off50']:7.2f}")
        print(f"  timing                {best['timing']:7.2f}  "
              f"({100 * (best['timing'] / best['off50'] - 1):+.1f} %)")
        print(f"  faults and timing     {best['both']:7.2f}  "
              f"({100 * (best['both'] / best['off50'] - 1):+.1f} %)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
