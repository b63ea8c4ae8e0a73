"""Time one physics step of each plant, in microseconds, and split the MuJoCo plants' step
into MuJoCo's own pipeline (mj_step1 + mj_step2) and armftc's Python around it (Jacobians,
hydrodynamic wrench, coupled added-mass solve, read-outs, the base class's checks).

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
from armftc.plants.mujoco import MujocoPlant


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


def bench_split(plant: MujocoPlant, steps: int, repeat: int) -> dict[str, float]:
    """Pieces of the MuJoCo plant's step, each timed alone on the plant's own model."""
    m, d = plant.model, plant.data
    plant.reset(eta=(0.0, 1.0, 0.0, 0.0), nu=[0.3, 0.1, 0.0, 0.2])
    tau = np.array([50.0, 20.0, -10.0, 5.0])
    plant.step(tau)                                   # fill the buffers
    h, c = plant.hydrodynamics, plant._coupling      # noqa: SLF001 - benchmark internals
    d_copy = mujoco.MjData(m)
    d_copy.qpos[:], d_copy.qvel[:] = d.qpos, d.qvel

    def raw():
        mujoco.mj_step1(m, d_copy)
        mujoco.mj_step2(m, d_copy)
    up = d.xmat[plant._body].reshape(3, 3)[2]       # noqa: SLF001
    force = np.array([50.0, 20.0, -10.0, 0.0, 0.0, 5.0])
    wrench = np.zeros(6)
    mass = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, mass)
    T, b, other = plant._T.copy(), plant._b.copy(), np.zeros(m.nv)   # noqa: SLF001

    out = {
        "mj_step1 + mj_step2": _best(raw, steps, repeat),
        "mj_step (plain MuJoCo)": _best(lambda: mujoco.mj_step(m, d_copy), steps, repeat),
        "hydro: wrench w_nonacc": _best(lambda: h.nonacc_wrench(plant._nu6, up, force, wrench),
                                        steps, repeat),
        "hydro: coupled solve": _best(lambda: c.solve(mass, T, b, wrench, other), steps, repeat),
        "jacobians (mj_jac, mj_jacDot, R^T)": _best(
            lambda: (plant._jacobian(),                              # noqa: SLF001
                     mujoco.mj_jacDot(m, d, plant._jacp_dot, plant._jacr_dot,
                                      d.xpos[plant._body], plant._body)), steps, repeat),
    }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000, help="steps per timing run")
    parser.add_argument("--repeat", type=int, default=3, help="timing runs; the best is kept")
    args = parser.parse_args()
    if args.steps < 1 or args.repeat < 1:
        parser.error("--steps and --repeat must be >= 1")

    print(f"armftc plant step timings (mujoco {mujoco.__version__}, dt = 1 ms, "
          f"best of {args.repeat} x {args.steps} steps)\n")
    print(f"{'plant':<14}{'disturbance':<14}{'us/step':>10}")
    totals = {}
    for name in armftc.PLANTS:
        for label, dist in (("none", None), ("paper", armftc.PaperDisturbance())):
            us = bench_plant(name, args.steps, args.repeat, dist)
            totals[(name, label)] = us
            print(f"{name:<14}{label:<14}{us:>10.1f}")

    for dof, name in ((6, "mujoco"), (4, "mujoco-4dof")):
        split = bench_split(MujocoPlant(dof=dof), args.steps, args.repeat)
        total = totals[(name, "none")]
        engine = split["mj_step1 + mj_step2"]
        print(f"\nsplit of one {name} step (no disturbance), us")
        print(f"  {'total plant.step':<38}{total:>8.1f}")
        for key, us in split.items():
            print(f"  {key:<38}{us:>8.1f}")
        print(f"  {'python around MuJoCo (total - step1/2)':<38}{total - engine:>8.1f}")


if __name__ == "__main__":
    main()
