"""A PyTorch policy as a controller of N vehicles at once: an MLP from the Gymnasium task's
observation (armftc.envs.helix.observation, 20 numbers per vehicle) to a correction of the
known-parameter ARM-FTC, evaluated once per control period for the whole batch.

    from examples.torch_policy import TorchPolicy
    policy = TorchPolicy(torch.load("mlp.pt"))          # any torch.nn.Module (20 -> 4)
    batch = simulate_batch("mujoco", [BatchRun(policy, params=p) for p in drawn], 60.0)

The module's output goes through tanh to [-1, 1] and is scaled by ``scale`` times the
vehicle's limits, as the environment's residual action is (``TaskOptions.residual_scale``);
``residual=None`` flies the policy alone (``tau = a tau_max``). Inference runs under
``torch.inference_mode`` on the CPU, float32, one batched call per period.

Without weights, ``TorchPolicy()`` makes an MLP whose last layer is zero: the correction
is zero and the vehicles fly the known variant exactly (a starting point for training, and
what tests/test_vector.py checks).
"""

from __future__ import annotations

import numpy as np
import torch

from armftc.envs.helix import OBS_DIM, observation
from armftc.model.params import AUVParams
from armftc.controllers.vector import VectorController


def mlp(hidden: int = 64) -> torch.nn.Module:
    """20 -> hidden -> hidden -> 4, tanh activations, the last layer zero."""
    net = torch.nn.Sequential(torch.nn.Linear(OBS_DIM, hidden), torch.nn.Tanh(),
                              torch.nn.Linear(hidden, hidden), torch.nn.Tanh(),
                              torch.nn.Linear(hidden, 4))
    torch.nn.init.zeros_(net[-1].weight)
    torch.nn.init.zeros_(net[-1].bias)
    return net


class TorchPolicy(VectorController):
    """A torch module (N, 20) -> (N, 4) as a (residual) vector controller."""

    name = "torch-policy"

    def __init__(self, module: torch.nn.Module | None = None, *, residual: str | None = "known",
                 scale: float = 0.25, params: AUVParams | None = None):
        self.module = (mlp() if module is None else module).eval()
        self.residual = residual
        self.params = AUVParams() if params is None else params
        self.scale = float(scale) if residual else 1.0
        self.tau_max = np.asarray(self.params.tau_max_array, dtype=float)

    def __call__(self, t, states, references):
        obs = torch.from_numpy(observation(states, references))
        with torch.inference_mode():
            a = torch.tanh(self.module(obs)).numpy().astype(np.float64)
        return a * self.scale * self.tau_max
