"""Train a residual policy with Stable-Baselines3 PPO on the uncertain 6-DOF vehicle, and
save it so that it flies as a controller (``helix.py --controller policy.zip``, campaigns,
the stability map):

    python examples/train_ppo.py --out policy --steps 300000      # policy.zip, policy.json
    python scenarios/helix.py --controller policy.zip --no-render

The task (docs/rl.md): the paper's vehicle on the 6-DOF plant with +-20 % mass, inertia,
added mass and damping drawn per episode, the helix for ``--episode`` seconds, the policy at
20 Hz correcting a built-in law that runs at 1 kHz (``--residual``, default the
known-parameter variant: the 4-DOF design that does best on this plant, so the policy only
has to learn what that design does not model, roll and pitch). Deterministic for a seed on
one thread (``--threads 1``); on more threads the physics is the same and so are the
results, but PyTorch's own threads may reorder sums.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

UNCERTAINTY = {q: {"relative": 0.2} for q in ("mass", "inertia", "added_mass",
                                                 "linear_damping", "quadratic_damping")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="policy", help="writes OUT.zip and OUT.json")
    ap.add_argument("--steps", type=int, default=300_000, help="environment steps in all")
    ap.add_argument("--envs", type=int, default=64)
    ap.add_argument("--plant", default="mujoco")
    ap.add_argument("--residual", default="known", help="armftc, known, rise or none")
    ap.add_argument("--episode", type=float, default=30.0, help="episode seconds")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=None)
    a = ap.parse_args(argv)
    if a.steps < 1 or a.envs < 1:
        print("train_ppo.py: --steps and --envs must be >= 1", file=sys.stderr)
        return 2
    import torch
    from stable_baselines3 import PPO

    from armftc.envs.helix import TaskOptions
    from armftc.envs.sb3 import SB3VecEnv

    try:
        task = TaskOptions(plant=a.plant, residual=None if a.residual == "none" else a.residual,
                           uncertainty=UNCERTAINTY, episode_s=a.episode)
    except ValueError as exc:
        print(f"train_ppo.py: {exc}", file=sys.stderr)
        return 2
    fields = {f.name: getattr(task, f.name) for f in dataclasses.fields(task)
              if f.name != "sensor_noise"}
    torch.manual_seed(a.seed)
    env = SB3VecEnv(a.envs, threads=a.threads, **fields)
    env.seed(a.seed)
    model = PPO("MlpPolicy", env, n_steps=128, batch_size=2048, n_epochs=5,
                learning_rate=3e-4, gamma=0.99, gae_lambda=0.95, ent_coef=0.0,
                policy_kwargs={"net_arch": [64, 64], "log_std_init": -1.0}, seed=a.seed,
                device="cpu", verbose=0)
    t0 = time.perf_counter()
    model.learn(total_timesteps=a.steps, progress_bar=False)
    wall = time.perf_counter() - t0
    out = Path(a.out)
    model.save(str(out.with_suffix(".zip")))
    out.with_suffix(".json").write_text(json.dumps(fields, indent=1, default=list))
    print(f"trained {a.steps} environment steps ({a.steps * task.periods} engine control "
          f"steps) in {wall:.0f} s; saved {out.with_suffix('.zip')} and "
          f"{out.with_suffix('.json')}")
    env.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
