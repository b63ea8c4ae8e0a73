"""Gymnasium environments on armftc's plants (optional: ``pip install armftc[rl]``).

    import gymnasium as gym
    import armftc.envs                      # registers the environments
    env = gym.make("armftc/HelixTracking-v0", plant="mujoco", residual="known")
    envs = gym.make_vec("armftc/HelixTracking-v0", num_envs=256,
                        vectorization_mode="vector_entry_point")

The task, its observation, action and reward: :mod:`armftc.envs.helix` and docs/rl.md.
"""

from __future__ import annotations

try:
    import gymnasium as _gym
except ImportError as exc:  # pragma: no cover - the optional extra is missing
    raise ImportError("armftc.envs needs gymnasium: pip install 'armftc[rl]'") from exc

ENV_ID = "armftc/HelixTracking-v0"

if ENV_ID not in _gym.registry:
    _gym.register(id=ENV_ID, entry_point="armftc.envs.helix:HelixTrackingEnv",
                  vector_entry_point="armftc.envs.helix:HelixTrackingVectorEnv",
                  disable_env_checker=False)

__all__ = ["ENV_ID"]
