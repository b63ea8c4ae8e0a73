"""Speed of the lockstep engine and the vector environment (issue 21), side by side in one
run on this machine:

    python benchmarks/bench_vector.py                 # the full sizes (a few minutes)
    python benchmarks/bench_vector.py --quick         # smaller N and shorter runs

1. the lockstep engine, 6-DOF plant, N vehicles, a NumPy PD vector controller
   (examples/vector_pd.py) at 1 kHz: vehicle-steps per second, against the per-vehicle
   Python fallback for the same law (a scalar controller through simulate_batch's threads);
2. the Gymnasium vector environment, N = 256 at 20 Hz (each env step 50 physics steps of
   1 ms), random actions: env-steps and physics steps per second, and the share of the
   time outside the compiled physics;
3. the single environment's step: its wall time over the physics it runs.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import armftc  # noqa: E402
from armftc.sim.batch import BatchRun, simulate_batch  # noqa: E402
from examples.vector_pd import VectorPD  # noqa: E402


class ScalarPD(armftc.Controller):
    """The same PD as one vehicle's Python controller (the per-vehicle fallback)."""

    name = "scalar-pd"

    def __init__(self):
        super().__init__()
        self.v = VectorPD()

    def __call__(self, t, state, reference):
        from armftc.controllers.vector import VectorState
        st = VectorState(state.eta[None], state.eta_dot[None], state.nu[None],
                         np.zeros((1, 3)), np.zeros((1, 6)))
        from armftc.model.references import ReferenceSample
        ref = ReferenceSample(*(np.asarray(a)[None] for a in reference))
        return self.v(t, st, ref)[0]


def lockstep(n, duration, threads):
    pd = VectorPD()
    runs = [BatchRun(pd) for _ in range(n)]
    simulate_batch("mujoco", runs[:2], 0.01, threads=threads)          # compile
    b = simulate_batch("mujoco", runs, duration, threads=threads,
                       run=armftc.RunOptions(decimation=100))
    # the engine's periods (observe, the controller's call, advance: fly's loop, whose
    # wall every result's metrics hold) against simulate_batch's wall, which also builds
    # the N plants and the engine
    periods = b.results[0].metrics["wall_time_s"]
    return b.control_steps / periods, b.control_steps / b.wall_s, periods, b.wall_s


def fallback(n, duration, threads):
    runs = [BatchRun(ScalarPD()) for _ in range(n)]
    b = simulate_batch("mujoco", runs, duration, threads=threads,
                       run=armftc.RunOptions(decimation=100))
    return b.control_steps / b.wall_s


def _time_physics(engine) -> list:
    """Wrap the engine's kernel calls with a clock: [seconds inside the compiled physics]."""
    physics = [0.0]
    orig = engine._each

    def timed(fn, *a):
        c = time.perf_counter()
        orig(fn, *a)
        physics[0] += time.perf_counter() - c
    engine._each = timed
    return physics


def vector_env(n, steps, threads):
    from armftc.envs.helix import HelixTrackingVectorEnv
    env = HelixTrackingVectorEnv(n, plant="mujoco", control_dt=0.05, episode_s=1e4,
                                 threads=threads)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    acts = [rng.uniform(-1, 1, (n, 4)).astype(np.float32) for _ in range(steps)]
    env.step(acts[0])
    physics = _time_physics(env._task.engine)
    t0 = time.perf_counter()
    for a in acts:
        env.step(a)
    wall = time.perf_counter() - t0
    return n * steps / wall, n * steps * 50 / wall, 1.0 - physics[0] / wall


def single_env(steps):
    from armftc.envs.helix import HelixTrackingEnv
    env = HelixTrackingEnv(plant="mujoco", control_dt=0.05, episode_s=1e4)
    env.reset(seed=0)
    env.step(np.zeros(4))
    physics = _time_physics(env._task.engine)
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(np.zeros(4))
    wall = time.perf_counter() - t0
    return wall / steps * 1e6, physics[0] / steps * 1e6


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--threads", type=int, default=None)
    a = ap.parse_args(argv)
    n, dur = (256, 0.5) if a.quick else (1024, 2.0)
    sps, sps_total, wall, total = lockstep(n, dur, a.threads)
    print(f"lockstep, 6-DOF, N={n}, NumPy PD at 1 kHz: {sps / 1e6:.3f} M vehicle-steps/s "
          f"over the engine's periods ({wall:.2f} s); {sps_total / 1e6:.3f} M/s with "
          f"building the {n} plants and the engine ({total:.2f} s)")
    fb = fallback(min(n, 16), 0.5 if a.quick else 1.0, a.threads)
    print(f"per-vehicle Python fallback, same law: {fb / 1e6:.4f} M vehicle-steps/s "
          f"(lockstep {sps / fb:.0f} times faster)")
    eps, pps, outside = vector_env(256 if not a.quick else 64, 20 if a.quick else 60,
                                   a.threads)
    print(f"VectorEnv N={256 if not a.quick else 64}, 20 Hz, random actions: {eps:.0f} "
          f"env-steps/s = {pps / 1e6:.3f} M physics steps/s; {100 * outside:.1f} % of the "
          f"time outside the compiled physics")
    us, phys = single_env(100 if a.quick else 400)
    print(f"single Env.step at 20 Hz: {us:.0f} us, of which {phys:.0f} us physics "
          f"(50 steps); overhead {us - phys:.0f} us")


if __name__ == "__main__":
    main()
