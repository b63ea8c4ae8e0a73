"""The engine's speed, in one run: per-step cost against MuJoCo's floor and against the
Python loop (the same kernels stepped from Python), the single-run real-time factors of
every plant and controller, and the batch throughput against N and the number of threads.

    python benchmarks/bench_engine.py                 # everything (about 4 minutes)
    python benchmarks/bench_engine.py --quick         # shorter runs, N up to 1024
    python benchmarks/bench_engine.py --memory 1000   # peak RSS of a batch of 1000 x 60 s

A plain script, not a test.
"""

from __future__ import annotations

import argparse
import os
import resource
import time

import mujoco
import numpy as np

import armftc
from armftc.sim.batch import BatchRun, simulate_batch
from armftc.controllers import make_controller
from armftc.engine import kernels as K

PLANTS = ("simplified", "mujoco-4dof", "mujoco")
CONTROLLERS = ("known", "armftc", "rise")


def _us(seconds: float, steps: int) -> float:
    return seconds / steps * 1e6


def floor_us(steps: int = 20000) -> tuple[float, float]:
    """Bare mj_step1 + mj_step2 of models/auv.xml: from Python, and from a compiled loop."""
    import numba

    m = armftc.Vehicle.load().model
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    d = mujoco.MjData(m)
    t0 = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step1(m, d)
        mujoco.mj_step2(m, d)
    py = _us(time.perf_counter() - t0, steps)

    @numba.njit
    def bare(ma, da, n):
        for _ in range(n):
            K.mj_step1(ma, da)
            K.mj_step2(ma, da)
    mujoco.mj_resetData(m, d)
    bare(m._address, d._address, 10)
    t0 = time.perf_counter()
    bare(m._address, d._address, steps)
    return py, _us(time.perf_counter() - t0, steps)


def single(plant: str, controller: str, duration: float, engine: str = "auto") -> float:
    """Microseconds per control step of simulate (the closed loop, no observers)."""
    p = armftc.make_plant(plant)
    args = dict(disturbance=armftc.PaperDisturbance(), eta0=(0, 1, 0, 0),
                run=armftc.RunOptions(engine=engine))
    armftc.simulate(p, make_controller(controller), armftc.Helix(), 0.01, **args)  # compile
    t0 = time.perf_counter()
    r = armftc.simulate(p, make_controller(controller), armftc.Helix(), duration, **args)
    return _us(time.perf_counter() - t0, r.online["steps"])


def batch(n: int, threads: int, duration: float, plant: str = "mujoco") -> float:
    """Vehicle-steps per second of simulate_batch: ARM-FTC, each vehicle its own mass."""
    base = armftc.AUVParams()
    import dataclasses
    runs = [BatchRun(make_controller("armftc"), disturbance=armftc.PaperDisturbance(),
                     params=dataclasses.replace(base, mass=base.mass * (1 + 0.1 * i / n)),
                     eta0=(0, 1, 0, 0)) for i in range(n)]
    b = simulate_batch(plant, runs, duration, threads=threads,
                       run=armftc.RunOptions(decimation=100))
    return b.steps_per_second


def memory(n: int, duration: float, threads: int) -> None:
    import dataclasses
    base = armftc.AUVParams()
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    runs = [BatchRun(make_controller("armftc"), disturbance=armftc.PaperDisturbance(),
                     params=dataclasses.replace(base, mass=base.mass * (1 + 0.1 * i / n)),
                     eta0=(0, 1, 0, 0)) for i in range(n)]
    b = simulate_batch("mujoco", runs, duration, threads=threads,
                       run=armftc.RunOptions(decimation=100))
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    rows = sum(r.n for r in b.results)
    print(f"batch of {n} x {duration:g} s (ARM-FTC, 6-DOF, rows every 0.1 s): "
          f"{b.wall_s:.1f} s wall, {b.steps_per_second / 1e6:.3f} M vehicle-steps/s, "
          f"{rows} rows kept, peak RSS {rss:.0f} MB (before the batch: {rss0:.0f} MB), "
          f"{len(b.failed())} vehicles failed"
          + "".join(f"\n  vehicle {i}: {str(b.errors[i]).splitlines()[0][:120]}" for i in b.failed()))


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--quick", action="store_true", help="shorter runs, N up to 1024")
    ap.add_argument("--memory", type=int, default=None, metavar="N",
                    help="only: peak RSS of a batch of N vehicles x 60 s")
    ap.add_argument("--threads", type=int, default=None,
                    help="most threads to try (default: every core)")
    args = ap.parse_args()
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    max_threads = args.threads or cores
    if args.memory:
        memory(args.memory, 60.0, max_threads)
        return
    dur = 5.0 if args.quick else 20.0
    print(f"machine: {cores} cores; numpy {np.__version__}, mujoco {mujoco.__version__}")
    py, nb = floor_us()
    print(f"\nfloor: bare mj_step1 + mj_step2 of models/auv.xml: {py:.2f} us from Python, "
          f"{nb:.2f} us from a compiled loop")

    print(f"\nsingle run, {dur:g} s helix with the paper's disturbance: us per 1 ms control "
          "step (all included) and real-time factor")
    print(f"{'plant':<12} {'controller':<8} {'python':>8} {'compiled':>9} "
          f"{'RTF':>6} {'speed-up':>9} {'x floor':>8}")
    for plant in PLANTS:
        for ctrl in CONTROLLERS:
            slow = single(plant, ctrl, min(dur, 5.0), engine="python")
            fast = single(plant, ctrl, dur)
            fl = f"{fast / nb:8.1f}" if plant != "simplified" else f"{'-':>8}"
            print(f"{plant:<12} {ctrl:<8} {slow:8.1f} {fast:9.2f} "
                  f"{1e3 / fast:6.0f} {slow / fast:8.0f}x {fl}")

    print("\nbatch: ARM-FTC on the 6-DOF plant, each vehicle its own mass, rows every 0.1 s; "
          "M vehicle-steps per second")
    sizes = (1, 16, 256, 1024) if args.quick else (1, 16, 256, 1024, 4096)
    threads = sorted({1, *(t for t in (2, 4, 8, 16) if t <= max_threads), max_threads})
    print(f"{'N':>6} " + " ".join(f"{f'{t} thr':>8}" for t in threads))
    for n in sizes:
        # about 4 M vehicle-steps per point (2 M quick), at least 1 s per vehicle
        duration = max(1.0, min(60.0, (2e6 if args.quick else 4e6) / n / 1e3))
        vals = [batch(n, t, duration) / 1e6 for t in threads]
        print(f"{n:>6} " + " ".join(f"{v:8.3f}" for v in vals) + f"   ({duration:g} s each)")


if __name__ == "__main__":
    main()
