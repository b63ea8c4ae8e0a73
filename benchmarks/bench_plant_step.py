"""Time one physics step of each plant called from Python (``plant.step(tau)``: the
compiled step kernel plus the base class's checks and the Python call), in microseconds.
The compiled closed loop's cost, against MuJoCo's own floor, is ``bench_engine.py``.

    python benchmarks/bench_plant_step.py [--steps 20000] [--repeat 3]

A plain script, not a test: timings belong in benchmarks. Reports the best of ``--repeat``
runs (the least disturbed by other load).
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

import armftc


def _best(fn, steps: int, repeat: int) -> float:
    """Best mean time per call of ``fn`` in microseconds."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(steps):
            fn()
        best = min(best, (time.perf_counter() - t0) / steps)
    return best * 1e6


def _commands(steps: int) -> np.ndarray:
    rng = np.random.default_rng(0)
    return rng.uniform(-150, 150, size=(max(steps // 100, 1), 4))


def bench_plant(name: str, steps: int, repeat: int, disturbance) -> float:
    plant = armftc.make_plant(name, disturbance=disturbance)
    plant.reset(eta=(0.0, 1.0, 0.0, 0.0))
    cmds = _commands(steps)
    k = [0]

    def one():
        plant.step(cmds[(k[0] // 100) % len(cmds)])
        k[0] += 1
    return _best(one, steps, repeat)


def main() -> None:
    parser = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    parser.add_argument("--steps", type=int, default=20000, help="steps per timing run")
    parser.add_argument("--repeat", type=int, default=3, help="timing runs; the best is kept")
    args = parser.parse_args()
    if args.steps < 1 or args.repeat < 1:
        parser.error("--steps and --repeat must be >= 1")

    print(f"armftc plant step timings (mujoco {mujoco.__version__}, dt = 1 ms, "
          f"best of {args.repeat} x {args.steps} steps)\n")
    print(f"{'plant':<14}{'disturbance':<14}{'us/step':>10}")
    for name in armftc.PLANTS:
        for label, dist in (("none", None), ("paper", armftc.PaperDisturbance())):
            us = bench_plant(name, args.steps, args.repeat, dist)
            print(f"{name:<14}{label:<14}{us:>10.1f}")


if __name__ == "__main__":
    main()
