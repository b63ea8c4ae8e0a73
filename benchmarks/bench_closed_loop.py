"""Real-time factor of the closed loop and the cost of one controller call.

    python benchmarks/bench_closed_loop.py [--duration 10]

A plain script, not a test. For each plant x controller: wall time of ``simulate`` (no
observers) and simulated seconds per wall second; then microseconds per controller call.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import armftc
from armftc.controllers import make_controller


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=10.0)
    args = parser.parse_args()
    print(f"{'plant':<12} {'controller':<8} {'wall [s]':>9} {'RTF':>6}")
    for plant_name in ("simplified", "mujoco-4dof", "mujoco"):
        for name in ("known", "armftc", "rise"):
            plant = armftc.make_plant(plant_name)
            r = armftc.simulate(plant, make_controller(name), armftc.Helix(), args.duration,
                                disturbance=armftc.PaperDisturbance(), eta0=(0, 1, 0, 0))
            m = r.metrics
            print(f"{plant_name:<12} {name:<8} {m['wall_time_s']:>9.2f} "
                  f"{m['realtime_factor']:>6.1f}")
    ref = armftc.Helix()
    state = armftc.State(np.array([0.1, 0.9, 0.0, 0.05]), np.array([0.9, 0.1, 0.1, 0.4]),
                         np.array([0.9, 0.05, 0.1, 0.4]))
    print(f"\n{'controller':<8} {'us/call':>8}")
    for name in ("known", "armftc", "rise"):
        c = make_controller(name)
        c.reset()
        n = 20000
        t0 = time.perf_counter()
        for k in range(n):
            t = k * 1e-3
            c(t, state, ref(t))
        print(f"{name:<8} {(time.perf_counter() - t0) / n * 1e6:>8.1f}")


if __name__ == "__main__":
    main()
