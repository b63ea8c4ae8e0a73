"""A trained policy as a controller: a Stable-Baselines3 model saved by
``examples/train_ppo.py`` (``policy.zip`` and its task, ``policy.json``), flown like the
built-in laws by ``simulate``, batches, campaigns and ``helix.py --controller policy.zip``.

The policy acts as it was trained: on the helix task's observation
(:func:`armftc.controllers.vector.observation`), once every ``control_dt`` of its task, its
action held in between (a zero-order hold, as the environment holds it); with a residual
task, on top of that law running at every control step. So a policy evaluated here at the
plant's 1 ms control step flies what it flew in the environment. Deterministic actions (the
distribution's mean).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from armftc.controllers.vector import VectorController, observation
from armftc.model.params import AUVParams

__all__ = ["PolicyController", "TASK_SUFFIX"]

#: the file beside ``policy.zip`` that holds its task (TaskOptions' fields, as JSON)
TASK_SUFFIX = ".json"


class PolicyController(VectorController):
    """``PolicyController("policy.zip")``: the saved SB3 model and its task (module
    docstring). ValueError for a missing file or a task it cannot fly."""

    def __init__(self, path, params: AUVParams | None = None):
        p = Path(path)
        task_file = p.with_suffix(TASK_SUFFIX)
        if not p.is_file():
            raise ValueError(f"policy {str(p)!r}: no such file")
        if not task_file.is_file():
            raise ValueError(f"policy {str(p)!r}: its task {task_file.name!r} is missing "
                             "(examples/train_ppo.py writes both)")
        try:
            task = json.loads(task_file.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise ValueError(f"policy task {str(task_file)!r}: malformed JSON: {exc}") from None
        try:
            from stable_baselines3 import PPO
        except ImportError:
            raise ValueError(f"policy {str(p)!r}: flying a trained policy needs "
                             "stable-baselines3: pip install 'armftc[rl]'") from None
        self.model = PPO.load(str(p), device="cpu")
        self.task = task
        self.name = f"policy:{p.stem}"
        self.share_key = str(p.resolve())
        self.residual = task.get("residual")
        if params is None:
            from armftc.vehicles.presets import preset
            params = preset(task.get("vehicle", "paper")).params
        self.params = params
        self.scale = float(task.get("residual_scale", 0.25)) if self.residual else 1.0
        self.period = float(task.get("control_dt", 0.05))
        self.tau_max = np.asarray(self.params.tau_max_array, dtype=float)
        self.reset(None)

    def reset(self, mask) -> None:
        self._t_next = None
        self._u = None

    def __call__(self, t, states, references):
        n = states.eta.shape[0]
        if self._u is None or self._u.shape[0] != n or t >= self._t_next - 1e-9:
            a, _ = self.model.predict(observation(states, references), deterministic=True)
            a = np.clip(np.asarray(a, dtype=np.float64).reshape(n, 4), -1.0, 1.0)
            self._u = a * self.scale * self.tau_max
            self._t_next = t + self.period
        return self._u
