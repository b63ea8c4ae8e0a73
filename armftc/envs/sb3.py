"""A thin Stable-Baselines3 ``VecEnv`` over :class:`~armftc.envs.helix.HelixTrackingVectorEnv`:
SB3's conventions on the lockstep engine (same-step reset, the last observation of an
episode in ``info["terminal_observation"]``, ``info["TimeLimit.truncated"]``).

    from stable_baselines3 import PPO
    from armftc.envs.sb3 import SB3VecEnv
    env = SB3VecEnv(64, plant="mujoco", residual="known", uncertainty={...})
    model = PPO("MlpPolicy", env).learn(200_000)

It gives the numbers of SB3's own ``DummyVecEnv`` over single environments, bit for bit
(tests/test_envs.py).
"""

from __future__ import annotations

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import VecEnv

from armftc.envs.helix import HelixTrackingVectorEnv

__all__ = ["SB3VecEnv"]


class SB3VecEnv(VecEnv):
    """``num_envs`` vehicles; keyword arguments: :class:`~armftc.envs.helix.TaskOptions`
    fields and ``threads``."""

    def __init__(self, num_envs: int = 8, *, threads: int | None = None, **task):
        self.venv = HelixTrackingVectorEnv(num_envs, autoreset_mode=AutoresetMode.SAME_STEP,
                                           threads=threads, **task)
        super().__init__(num_envs, self.venv.single_observation_space,
                         self.venv.single_action_space)
        self._actions = None

    def reset(self):
        for i, s in enumerate(self._seeds):
            if s is not None:
                self.venv._task.seed(i, s)
        obs, _ = self.venv.reset()
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs, 4)

    def step_wait(self):
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        dones = terminated | truncated
        infos = [{"TimeLimit.truncated": bool(truncated[i] and not terminated[i])}
                 for i in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = info["final_obs"][i]
            if "_error" in info and info["_error"][i]:
                infos[i]["error"] = info["error"][i]
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name, indices=None):
        """A task option (``TaskOptions``) or an attribute of the vector env, per env."""
        src = self.venv.options if hasattr(self.venv.options, attr_name) else self.venv
        value = getattr(src, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None) -> None:
        raise AttributeError(f"SB3VecEnv: the task's options are fixed ({attr_name!r})")

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        raise AttributeError(f"SB3VecEnv: no per-env method {method_name!r}")

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]
