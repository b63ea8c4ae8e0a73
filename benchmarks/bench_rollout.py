"""The compiled batch against MuJoCo's own ``mujoco.rollout`` of the same model, on the same
threads, in one run (issue 21):

    python benchmarks/bench_rollout.py                 # 64 vehicles x 10 s, 2 threads
    python benchmarks/bench_rollout.py --quick         # 16 vehicles x 2 s

Both step the 6-DOF paper vehicle's physics-only model (what a batch steps:
``Vehicle.physics_only()``), each vehicle its own model with its own mass, at 1 ms. The
batch runs the whole closed loop (the built-in law at 1 kHz, the hydrodynamics: added mass,
drag, restoring forces, the paper's disturbance, the statistics); ``mujoco.rollout`` only
MuJoCo's step of the bare rigid body under gravity (no controller, no water), so the ratio
says what the closed loop costs on top of MuJoCo's step. The rollout is measured twice:
as a user's script gets it (MuJoCo timing each stage with the clock the mujoco package
installs) and with that clock swapped for a zero, as armftc's compiled loops run
(armftc.engine.timers), so that the second ratio compares the same MuJoCo. Also printed:
the rollout of the full model (the visual geoms' kinematics each step).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import mujoco  # noqa: E402
from mujoco import rollout  # noqa: E402

import armftc  # noqa: E402
from armftc.sim.batch import BatchRun, simulate_batch  # noqa: E402
from armftc.vehicles.vehicle import Vehicle  # noqa: E402


def masses(n: int) -> list:
    """n paper vehicles, each its own mass (+-10 %)."""
    rng = np.random.default_rng(0)
    base = armftc.AUVParams()
    return [dataclasses.replace(base, mass=float(base.mass * rng.uniform(0.9, 1.1)))
            for _ in range(n)]


def batch(law: str, params: list, duration: float, threads: int) -> float:
    runs = [BatchRun(armftc.make_controller(law), params=p) for p in params]
    simulate_batch("mujoco", runs[:threads], 0.01, threads=threads)          # compile
    b = simulate_batch("mujoco", runs, duration, threads=threads,
                       run=armftc.RunOptions(decimation=100))
    errors = [e for e in b.errors if e is not None]
    if errors:
        raise SystemExit(f"bench_rollout: a batch run failed: {errors[0]}")
    return b.control_steps / b.wall_s


def bare_rollout(params: list, duration: float, threads: int, physics_only: bool) -> float:
    models = []
    for p in params:
        v = Vehicle.load(params=p)
        if physics_only:
            v = v.physics_only()
        m = v.model
        m.opt.timestep = 1e-3
        d = mujoco.MjData(m)
        mujoco.mj_setConst(m, d)
        models.append(m)
    datas = [mujoco.MjData(models[0]) for _ in range(threads)]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.zeros((len(models), mujoco.mj_stateSize(models[0], spec)))
    for i, m in enumerate(models):
        d = mujoco.MjData(m)
        d.qvel[:] = (0.5, 0.1, 0.0, 0.01, 0.02, 0.1)
        mujoco.mj_getState(m, d, state[i], spec)
    nstep = int(round(duration / 1e-3))
    with rollout.Rollout(nthread=threads) as r:
        r.rollout(models, datas, state, nstep=min(nstep, 10))                 # warm up
        t0 = time.perf_counter()
        r.rollout(models, datas, state, nstep=nstep)
        wall = time.perf_counter() - t0
    return len(models) * nstep / wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--law", default="known", help="the batch's law (armftc, known, rise)")
    ap.add_argument("--repeats", type=int, default=3,
                    help="rounds of the three measurements, taken in turn; the best of each "
                         "is printed (this virtual machine's speed varies from minute to "
                         "minute)")
    a = ap.parse_args(argv)
    n, duration = (16, 2.0) if a.quick else (64, 10.0)
    params = masses(n)
    from armftc.engine import timers
    ro, ro_off, sps = [], [], []
    for _ in range(max(1, a.repeats)):
        ro.append(bare_rollout(params, duration, a.threads, physics_only=True))
        with timers.off():
            ro_off.append(bare_rollout(params, duration, a.threads, physics_only=True))
        sps.append(batch(a.law, params, duration, a.threads))
    ro, ro_off, sps = max(ro), max(ro_off), max(sps)
    ro_full = bare_rollout(params, duration, a.threads, physics_only=False)
    print(f"{n} vehicles x {duration:g} s, {a.threads} threads, mujoco {mujoco.__version__}, "
          f"best of {max(1, a.repeats)}")
    print(f"mujoco.rollout, physics-only model: {ro / 1e6:.3f} M steps/s with the mujoco "
          f"package's timer clock (full model: {ro_full / 1e6:.3f} M/s), {ro_off / 1e6:.3f} "
          f"M/s without it (as armftc's loops run: armftc.engine.timers)")
    print(f"compiled batch, {a.law} at 1 kHz, the whole closed loop: {sps / 1e6:.3f} M "
          f"vehicle-steps/s = {sps / ro:.2f} x the rollout, {sps / ro_off:.2f} x the rollout "
          f"without the clock (goal: 0.7 x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
