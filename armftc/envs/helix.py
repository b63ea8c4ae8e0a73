"""The helix-tracking task as Gymnasium environments, on armftc's plants.

``HelixTrackingVectorEnv`` is a ``gymnasium.vector.VectorEnv`` over the lockstep engine
(:class:`armftc.sim.vector.Lockstep`): N vehicles advanced together in compiled code on all
cores. ``HelixTrackingEnv`` is the same task for one vehicle, a ``gymnasium.Env`` (the same
engine with N = 1), so that ``SyncVectorEnv`` of it and the vector environment give the same
numbers, bit for bit (tested).

Task (docs/rl.md). The vehicle follows the preset's helix from a start offset by the
``[uncertainty]`` table's ``initial_pose`` (if any), on the plant, vehicle, actuators and water
chosen; every episode draws a new vehicle from the table, seeded.

* Action (4,) in [-1, 1]: the body-frame command [X, Y, Z, N] over the vehicle's limits,
  ``tau = a tau_max``, held for one control period ``control_dt`` (``dt`` physics steps in
  between). With ``residual`` = "armftc", "known" or "rise", that controller runs at
  ``law_dt`` (default the plant step) and the action corrects it:
  ``tau = tau_law + residual_scale a tau_max``, the correction held for ``control_dt``.
* Observation (20,) float32 (``OBS_NAMES``): the position error eta_d - eta rotated into
  the yaw frame (m, 3) and the yaw error wrapped to [-pi, pi) (rad), the body velocity
  [u, v, w, p, q, r] (m/s, rad/s), roll and pitch (rad), the reference's velocity and its
  acceleration in the yaw frame (m/s, m/s^2, 3 each) and the yaw rate's (rad/s, rad/s^2).
  With sensor noise the pose, its rate and [u, v, w, r] are the noisy ones the sensors give;
  p, q, roll and pitch are the true ones (an attitude sensor).
* Reward per step: ``-(|e_xyz| + w_yaw |e_yaw|) - w_effort mean(a^2)``, and
  ``-capsize_penalty`` on the step that ends in a capsize or a divergence.
* Termination: |roll| or |pitch| above ``capsize_deg``, or the plant diverged (its error in
  ``info["error"]`` of the vector env, as a string); truncation at ``episode_s``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

import gymnasium as gym
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from armftc.controllers.vector import OBS_DIM, OBS_NAMES, observation
from armftc.engine import lockstep as LS

__all__ = ["HelixTrackingVectorEnv", "HelixTrackingEnv", "OBS_NAMES", "TaskOptions",
           "observation"]
RESIDUALS = ("armftc", "known", "rise")
PLANTS = ("simplified", "mujoco-4dof", "mujoco")


def _positive(name, v):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
        raise ValueError(f"{name}: expected a finite number > 0, got {v!r}")
    return float(v)


@dataclasses.dataclass(frozen=True)
class TaskOptions:
    """The task of both environments (module docstring); checked when made."""

    plant: str = "mujoco"
    vehicle: str = "paper"
    actuators: str = "ideal"
    hold: tuple | None = None
    current: tuple | None = None
    current_tau: float | None = None
    current_sigma: float = 0.0
    sensor_noise: object = None          # an armftc.model.environment.SensorNoise
    uncertainty: dict | None = None      # a campaign's [uncertainty] table
    control_dt: float = 0.05
    dt: float = 0.001
    law_dt: float | None = None
    episode_s: float = 30.0
    residual: str | None = None
    residual_scale: float = 0.25
    capsize_deg: float = 60.0
    w_yaw: float = 0.5
    w_effort: float = 0.01
    capsize_penalty: float = 100.0

    def __post_init__(self):
        from armftc.model.environment import SensorNoise
        from armftc.sim.runner import control_steps
        if self.plant not in PLANTS:
            raise ValueError(f"unknown plant {self.plant!r}; expected one of {', '.join(PLANTS)}")
        if self.residual is not None and self.residual not in RESIDUALS:
            raise ValueError(f"residual: expected None or one of {', '.join(RESIDUALS)}, got "
                             f"{self.residual!r}")
        for name in ("control_dt", "dt", "episode_s", "residual_scale", "capsize_deg"):
            _positive(name, getattr(self, name))
        for name in ("w_yaw", "w_effort", "capsize_penalty"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v < 0:
                raise ValueError(f"{name}: expected a finite number >= 0, got {v!r}")
        if self.sensor_noise is not None and not isinstance(self.sensor_noise, SensorNoise):
            raise ValueError("sensor_noise: expected None or armftc.model.environment."
                             f"SensorNoise, got {type(self.sensor_noise).__name__}")
        law_dt = self.dt if self.law_dt is None else _positive("law_dt", self.law_dt)
        control_steps(law_dt if self.residual else self.control_dt, self.dt)
        if self.residual:
            control_steps(self.control_dt, law_dt)
        if self.episode_s < self.control_dt:
            raise ValueError(f"episode_s = {self.episode_s} s is shorter than one control "
                             f"period ({self.control_dt} s)")
        self.plant_options()                   # the vehicle, actuators and water are valid
        self.draws()

    def plant_options(self):
        from armftc.sim.factory import PlantOptions
        return PlantOptions(vehicle=self.vehicle, actuators=self.actuators, hold=self.hold,
                            current=self.current, current_tau=self.current_tau,
                            current_sigma=self.current_sigma)

    def draws(self):
        from armftc.campaign.uncertainty import Uncertainty
        return Uncertainty.from_table(self.uncertainty or {})

    @property
    def engine_dt(self) -> float:
        """The engine's control period: the law's with a residual, else control_dt."""
        if self.residual:
            return self.dt if self.law_dt is None else float(self.law_dt)
        return float(self.control_dt)

    @property
    def periods(self) -> int:
        """Engine control periods per environment step."""
        return int(round(self.control_dt / self.engine_dt))

    @property
    def steps(self) -> int:
        """Environment steps per episode."""
        return int(round(self.episode_s / self.control_dt))


class _Task:
    """What both environments share: the vehicles' episodes on one lockstep engine."""

    def __init__(self, n: int, options: TaskOptions, threads):
        from armftc.sim.factory import plant_builder
        from armftc.sim.runner import RunOptions
        from armftc.sim.vector import Lockstep
        from armftc.vehicles.presets import preset

        self.n, self.opt = n, options
        pre = preset(options.vehicle)
        self.nominal, self.reference = pre.params, pre.helix
        self.uncertainty = options.draws()
        self.build = plant_builder(options.plant, self.nominal, dt=options.dt,
                                   options=options.plant_options(), physics_only=True)[0]
        self.rngs = [seeding.np_random(i)[0] for i in range(n)]   # until reset(seed=...)
        self.episode_rows = options.steps * options.periods
        self.run = RunOptions(control_dt=options.engine_dt, decimation=self.episode_rows,
                              capsize_deg=options.capsize_deg)
        plants = [self._episode_plant(i)[0] for i in range(n)]
        laws = None if options.residual is None else [self._law(p) for p in plants]
        self.engine = Lockstep(plants, [self.reference] * n, self.episode_rows *
                               options.engine_dt, run=self.run, laws=laws,
                               sensor_noise=[self._noise(i) for i in range(n)], threads=threads,
                               name="policy")
        self.tau_max = np.array([p.params.tau_max_array for p in plants])
        self.steps = np.zeros(n, dtype=np.int64)
        self.capsize_rad = math.radians(options.capsize_deg)
        self._noise_seeds = [0] * n

    def _law(self, plant):
        from armftc.controllers import make_controller
        return make_controller(self.opt.residual, self.nominal)

    def _noise(self, i):
        sn = self.opt.sensor_noise
        return None if sn is None else sn.with_seed(self._seeds[i][1])

    def _episode_plant(self, i):
        """A new episode's plant for env i: a vehicle drawn from its generator, reset on
        the helix's start (offset by the drawn initial pose)."""
        rng = self.rngs[i]
        draw = self.uncertainty.draw(self.nominal, rng)
        current_seed, noise_seed = (int(v) for v in rng.integers(2 ** 31, size=2))
        if not hasattr(self, "_seeds"):
            self._seeds = [(0, 0)] * self.n
        self._seeds[i] = (current_seed, noise_seed)
        p = self.build(draw.params)
        if p.current is not None:
            p.current = dataclasses.replace(p.current, seed=current_seed)
        p.reset(eta=np.asarray(self.reference(0.0).eta) + draw.eta0_offset)
        return p, draw

    def seed(self, i, seed):
        self.rngs[i] = seeding.np_random(seed)[0]

    def reset(self, mask):
        """New episodes for the envs in ``mask``; returns their observations (all rows)."""
        for i in np.flatnonzero(mask):
            p, _ = self._episode_plant(int(i))
            law = None if self.opt.residual is None else self._law(p)
            self.engine.replace(int(i), p, self.reference, law=law,
                                sensor_noise=self._noise(int(i)))
            self.tau_max[i] = p.params.tau_max_array
            self.steps[i] = 0
        self.engine.start(mask)
        return self.observation()

    def observation(self):
        return observation(*self.engine.views())

    def step(self, actions, go):
        """One environment step of the envs in ``go``: (obs, reward, terminated, truncated,
        errors) for all rows (rows outside ``go`` are not meaningful)."""
        opt = self.opt
        a = np.clip(np.asarray(actions, dtype=np.float64), -1.0, 1.0)
        scale = opt.residual_scale if opt.residual else 1.0
        u = np.where(go[:, None], a * scale * self.tau_max, 0.0)
        eng = self.engine
        active_before = eng.active.copy()
        eng.active[:] = go & active_before
        eng.hold(u, opt.periods)
        failed = go & ~eng.active
        eng.active[:] = (active_before & ~go) | (go & eng.active)
        self.steps[go] += 1
        obs = self.observation()
        o = eng.obs
        rp = np.abs(o[:, LS.O_RPY:LS.O_RPY + 2]).max(axis=1)
        capsized = go & (rp > self.capsize_rad)
        terminated = capsized | failed
        truncated = go & ~terminated & (self.steps >= opt.steps)
        e_xyz = np.sqrt((obs[:, 0:3].astype(np.float64) ** 2).sum(axis=1))
        reward = -(e_xyz + opt.w_yaw * np.abs(obs[:, 3].astype(np.float64))) \
            - opt.w_effort * (a ** 2).mean(axis=1)
        reward = np.where(terminated, reward - opt.capsize_penalty, reward)
        reward = np.where(failed, -opt.capsize_penalty, reward)
        obs[failed] = 0.0
        errors = [None if not failed[i] else str(eng.errors[i]) for i in range(self.n)]
        return obs, np.where(go, reward, 0.0), terminated, truncated, errors


def _spaces():
    obs = spaces.Box(-np.inf, np.inf, shape=(OBS_DIM,), dtype=np.float32)
    act = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
    return obs, act


class HelixTrackingVectorEnv(VectorEnv):
    """N helix-tracking vehicles in lockstep (module docstring).

    ``gymnasium.make_vec("armftc/HelixTracking-v0", num_envs=N,
    vectorization_mode="vector_entry_point", **task)`` builds it; keyword arguments are the
    fields of :class:`TaskOptions`, plus ``autoreset_mode`` and ``threads``.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 8, *, autoreset_mode=AutoresetMode.NEXT_STEP,
                 threads: int | None = None, **task):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) \
                or num_envs < 1:
            raise ValueError(f"num_envs: expected an integer >= 1, got {num_envs!r}")
        self.num_envs = int(num_envs)
        self.render_mode = None
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        self.metadata = dict(self.metadata, autoreset_mode=self.autoreset_mode)
        self.options = TaskOptions(**task)
        self._task = _Task(self.num_envs, self.options, threads)
        self.single_observation_space, self.single_action_space = _spaces()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)
        self._done = np.zeros(self.num_envs, dtype=np.bool_)
        self._obs = np.zeros((self.num_envs, OBS_DIM), dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        n = self.num_envs
        mask = np.ones(n, dtype=np.bool_)
        if options is not None and "reset_mask" in options:
            mask = options["reset_mask"]
            if not isinstance(mask, np.ndarray) or mask.shape != (n,) or mask.dtype != np.bool_ \
                    or not mask.any():
                raise ValueError(f"options['reset_mask']: expected a bool array of shape ({n},)"
                                 " with at least one True")
        if seed is not None:
            seeds = [seed + i for i in range(n)] if isinstance(seed, (int, np.integer)) \
                else list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed: expected an int or {n} seeds, got {len(seeds)}")
            for i in np.flatnonzero(mask):
                self._task.seed(int(i), seeds[i])
        obs = self._task.reset(mask)
        self._obs[mask] = obs[mask]
        self._autoreset[mask] = False
        self._done[mask] = False
        return self._obs.copy(), {}

    def step(self, actions):
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs, 4):
            raise ValueError(f"actions: expected shape ({self.num_envs}, 4), got {actions.shape}")
        n = self.num_envs
        mode = self.autoreset_mode
        reward = np.zeros(n)
        terminated = np.zeros(n, dtype=np.bool_)
        truncated = np.zeros(n, dtype=np.bool_)
        if mode == AutoresetMode.DISABLED and self._done.any():
            raise ValueError("step: some envs ended; reset them with "
                             "reset(options={'reset_mask': ...}) first (autoreset disabled)")
        resetting = self._autoreset.copy() if mode == AutoresetMode.NEXT_STEP else \
            np.zeros(n, dtype=np.bool_)
        go = ~resetting
        infos: dict = {}
        if go.any():
            obs, r, term, trunc, errors = self._task.step(actions, go)
            self._obs[go] = obs[go]
            reward[go], terminated[go], truncated[go] = r[go], term[go], trunc[go]
            bad = np.array([e is not None for e in errors])
            if bad.any():
                infos["error"] = np.array([e or "" for e in errors], dtype=object)
                infos["_error"] = bad
        if resetting.any():
            obs = self._task.reset(resetting)
            self._obs[resetting] = obs[resetting]
        ended = terminated | truncated
        if mode == AutoresetMode.SAME_STEP and ended.any():
            final = np.full(n, None, dtype=object)
            for i in np.flatnonzero(ended):
                final[i] = self._obs[i].copy()
            final_info = {k: v for k, v in infos.items()}
            infos = dict(infos)
            infos["final_obs"], infos["_final_obs"] = final, ended.copy()
            infos["final_info"], infos["_final_info"] = final_info, ended.copy()
            obs = self._task.reset(ended)
            self._obs[ended] = obs[ended]
        self._autoreset = ended if mode == AutoresetMode.NEXT_STEP else \
            np.zeros(n, dtype=np.bool_)
        self._done = ended if mode == AutoresetMode.DISABLED else np.zeros(n, dtype=np.bool_)
        return self._obs.copy(), reward, terminated, truncated, infos

    def close_extras(self, **kwargs):
        self._task.engine.close()


class HelixTrackingEnv(gym.Env):
    """The task for one vehicle (module docstring): ``gymnasium.make("armftc/
    HelixTracking-v0", **task)``."""

    metadata = {"render_modes": []}

    def __init__(self, threads: int | None = 1, **task):
        self.options = TaskOptions(**task)
        self.render_mode = None
        self._task = _Task(1, self.options, threads)
        self.observation_space, self.action_space = _spaces()
        self._ended = True

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            self._task.seed(0, seed)
        obs = self._task.reset(np.ones(1, dtype=np.bool_))
        self._ended = False
        return obs[0], {}

    def step(self, action):
        if self._ended:
            raise ValueError("step: the episode ended; call reset() first")
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (4,):
            raise ValueError(f"action: expected shape (4,) [X, Y, Z, N] in [-1, 1], got "
                             f"{a.shape}")
        a = a.reshape(1, 4)
        obs, r, term, trunc, errors = self._task.step(a, np.ones(1, dtype=np.bool_))
        self._ended = bool(term[0] or trunc[0])
        info = {} if errors[0] is None else {"error": errors[0]}
        return obs[0], float(r[0]), bool(term[0]), bool(trunc[0]), info

    def close(self):
        self._task.engine.close()
