"""The Gymnasium environments (armftc.envs): the vector environment against Gymnasium's own
SyncVectorEnv of the single environment (two implementations of the autoreset modes, the
seeding and the episode draws), the residual path against simulate, the checker."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import armftc  # noqa: E402
import armftc.envs  # noqa: E402,F401
from armftc.controllers import make_controller  # noqa: E402
from armftc.envs.helix import HelixTrackingEnv, HelixTrackingVectorEnv  # noqa: E402
from armftc.model.environment import SensorNoise  # noqa: E402
from gymnasium.vector import AutoresetMode, SyncVectorEnv  # noqa: E402

#: short episodes (so that they truncate), a tight capsize limit (so that random actions
#: capsize some), drawn vehicles and starts, sensor noise: every path of the episode logic
TASK = dict(plant="mujoco", episode_s=0.6, control_dt=0.05, capsize_deg=0.3,
            uncertainty={"mass": {"relative": 0.2}, "added_mass": {"relative": 0.2},
                         "initial_pose": {"absolute": [0.2, 0.2, 0.1, 0.1]}},
            sensor_noise=SensorNoise(sigma=(0.01,) * 4 + (0.005,) * 4))


def _rollout(env, actions, seed):
    out = [env.reset(seed=seed)]
    for a in actions:
        out.append(env.step(a))
    return out


def _same_infos(a, b):
    assert set(a) == set(b), (sorted(a), sorted(b))
    for k in a:
        if isinstance(a[k], dict):
            _same_infos(a[k], b[k])
        elif k == "final_obs":
            for x, y in zip(a[k], b[k]):
                assert (x is None) == (y is None)
                if x is not None:
                    np.testing.assert_array_equal(x, y)
        else:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_the_vector_env_is_gymnasiums_sync_vector_env_of_the_single_env(mode):
    """Four envs, 30 steps of seeded random actions (episodes of 12 steps, capsizes on the
    way): observations, rewards, terminations, truncations and infos equal those of
    gymnasium's SyncVectorEnv over four single environments, bit for bit."""
    n = 4
    vec = HelixTrackingVectorEnv(n, autoreset_mode=mode, threads=2, **TASK)
    sync = SyncVectorEnv([lambda: HelixTrackingEnv(**TASK) for _ in range(n)],
                         autoreset_mode=mode)
    rng = np.random.default_rng(0)
    actions = [rng.uniform(-1, 1, (n, 4)).astype(np.float32) for _ in range(30)]
    got, want = _rollout(vec, actions, 11), _rollout(sync, actions, 11)
    np.testing.assert_array_equal(got[0][0], want[0][0])
    ended = 0
    for g, w in zip(got[1:], want[1:]):
        for x, y in zip(g[:4], w[:4]):
            np.testing.assert_array_equal(x, y)
        _same_infos(g[4], w[4])
        ended += int(g[2].sum() + g[3].sum())
    terms = sum(int(g[2].sum()) for g in got[1:])
    truncs = sum(int(g[3].sum()) for g in got[1:])
    assert terms > 0 and truncs > 0, (terms, truncs)   # both ends were exercised
    # the episodes differ: the vehicles are drawn per env and per episode
    assert not np.array_equal(got[0][0][0], got[0][0][1])


def test_disabled_autoreset_with_a_reset_mask():
    n = 3
    vec = HelixTrackingVectorEnv(n, autoreset_mode=AutoresetMode.DISABLED, **TASK)
    sync = SyncVectorEnv([lambda: HelixTrackingEnv(**TASK) for _ in range(n)],
                         autoreset_mode=AutoresetMode.DISABLED)
    rng = np.random.default_rng(1)
    for env in (vec, sync):
        env.reset(seed=5)
    for step in range(25):
        a = rng.uniform(-1, 1, (n, 4)).astype(np.float32)
        g, w = vec.step(a), sync.step(a)
        for x, y in zip(g[:4], w[:4]):
            np.testing.assert_array_equal(x, y)
        ended = g[2] | g[3]
        if ended.any():
            og, _ = vec.reset(options={"reset_mask": ended})
            ow, _ = sync.reset(options={"reset_mask": ended.copy()})
            np.testing.assert_array_equal(og, ow)
    with pytest.raises(ValueError, match="reset_mask"):
        vec.reset(options={"reset_mask": np.zeros(n, dtype=bool)})


def test_a_zero_correction_on_the_known_variant_flies_simulate():
    """residual="known" with zero actions: the engine's state at every environment step
    is simulate's row at the same time with the known variant at 1 kHz, bit for bit."""
    env = HelixTrackingVectorEnv(1, plant="mujoco", residual="known", episode_s=0.5)
    env.reset(seed=0)
    want = armftc.simulate(armftc.make_plant("mujoco"), make_controller("known"),
                           armftc.Helix(), 0.5)
    from armftc.engine import lockstep as LS
    for j in range(1, 10):
        env.step(np.zeros((1, 4), dtype=np.float32))
        np.testing.assert_array_equal(env._task.engine.obs[0, LS.O_ETA:LS.O_ETA + 4],
                                      want.eta[50 * j])


def test_the_single_env_passes_gymnasiums_checker_and_make():
    from gymnasium.utils.env_checker import check_env
    env = gym.make("armftc/HelixTracking-v0", plant="simplified", episode_s=1.0)
    check_env(env.unwrapped, skip_render_check=True)
    vec = gym.make_vec("armftc/HelixTracking-v0", num_envs=2,
                       vectorization_mode="vector_entry_point", plant="simplified",
                       episode_s=1.0)
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (2, 20) and obs.dtype == np.float32


@pytest.mark.parametrize("kw, match", [
    (dict(plant="boat"), "unknown plant"),
    (dict(residual="pid"), "residual"),
    (dict(control_dt=0.0123), "integer multiple"),
    (dict(episode_s=-1.0), "episode_s"),
    (dict(uncertainty={"mass": {"relative": 2.0}}), "mass"),
])
def test_bad_task_options_are_value_errors(kw, match):
    with pytest.raises(ValueError, match=match):
        HelixTrackingEnv(**kw)


def test_the_sb3_adapter_is_sb3s_dummy_vec_env_of_the_single_env():
    """SB3VecEnv against SB3's DummyVecEnv over single environments, the same seeds and
    actions: observations, rewards, dones, truncation flags and terminal observations."""
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import DummyVecEnv

    from armftc.envs.sb3 import SB3VecEnv
    n = 3
    a = SB3VecEnv(n, **TASK)
    b = DummyVecEnv([lambda: HelixTrackingEnv(**TASK) for _ in range(n)])
    a.seed(21)
    b.seed(21)
    np.testing.assert_array_equal(a.reset(), b.reset())
    rng = np.random.default_rng(2)
    dones = 0
    for _ in range(30):
        act = rng.uniform(-1, 1, (n, 4)).astype(np.float32)
        ga, gb = a.step(act), b.step(act)
        for x, y in zip(ga[:3], gb[:3]):
            np.testing.assert_array_equal(x, y)
        for ia, ib in zip(ga[3], gb[3]):
            assert ia["TimeLimit.truncated"] == ib["TimeLimit.truncated"]
            assert ("terminal_observation" in ia) == ("terminal_observation" in ib)
            if "terminal_observation" in ia:
                np.testing.assert_array_equal(ia["terminal_observation"],
                                              ib["terminal_observation"])
        dones += int(ga[2].sum())
    assert dones > 0


def test_a_saved_policy_flies_as_a_controller_what_it_flew_in_the_environment(tmp_path):
    """A PPO model (untrained, random weights: what matters is the plumbing) saved with its
    task: loaded by make_controller("policy.zip") and flown by simulate_batch at the plant's
    1 ms control step with its 20 Hz hold, the vehicle passes through the same states, bit
    for bit, as in the environment under the same deterministic actions; the residual law
    runs under it in both."""
    pytest.importorskip("stable_baselines3")
    import dataclasses
    import json

    import torch
    from stable_baselines3 import PPO

    from armftc.engine import lockstep as LS
    from armftc.envs.helix import TaskOptions
    from armftc.envs.sb3 import SB3VecEnv
    from armftc.sim.batch import BatchRun, simulate_batch

    task = TaskOptions(plant="mujoco", residual="known", episode_s=1.0)
    fields = {f.name: getattr(task, f.name) for f in dataclasses.fields(task)
              if f.name != "sensor_noise"}
    torch.manual_seed(3)
    env = SB3VecEnv(1, **fields)
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=64, seed=3, device="cpu",
                policy_kwargs={"net_arch": [16]})
    torch.nn.init.normal_(model.policy.action_net.weight, std=1.0)   # a visible correction
    model.save(str(tmp_path / "pi.zip"))
    (tmp_path / "pi.json").write_text(json.dumps(fields, default=list))

    venv = env.venv
    obs, _ = venv.reset(seed=0)
    states = []
    for _ in range(20):
        a, _ = model.predict(obs, deterministic=True)
        obs, *_ = venv.step(a)
        states.append(venv._task.engine.obs[0, LS.O_ETA:LS.O_ETA + 4].copy())

    policy = make_controller(str(tmp_path / "pi.zip"))
    assert policy.residual == "known" and policy.period == 0.05
    got = simulate_batch("mujoco", [BatchRun(policy)], 1.0).results[0]
    for j, eta in enumerate(states[:-1], start=1):     # the last one is past the rows
        np.testing.assert_array_equal(got.eta[50 * j], eta, err_msg=f"env step {j}")
    plain = armftc.simulate(armftc.make_plant("mujoco"), make_controller("known"),
                            armftc.Helix(), 1.0)
    assert not np.array_equal(plain.eta, got.eta)
    with pytest.raises(ValueError, match="no such file"):
        make_controller(str(tmp_path / "missing.zip"))
    (tmp_path / "alone.zip").write_bytes((tmp_path / "pi.zip").read_bytes())
    with pytest.raises(ValueError, match="alone.json' is missing"):
        make_controller(str(tmp_path / "alone.zip"))


def test_the_same_seed_gives_the_same_episodes_and_another_seed_others():
    def roll(seed):
        env = HelixTrackingVectorEnv(2, **TASK)
        out = [env.reset(seed=seed)[0]]
        for _ in range(15):               # past one episode's end: the redraw is seeded too
            out.append(env.step(np.full((2, 4), 0.5, dtype=np.float32))[0])
        return np.array(out)
    a, b, c = roll(4), roll(4), roll(5)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_a_wrong_action_shape_is_a_value_error():
    env = HelixTrackingVectorEnv(2, plant="simplified", episode_s=1.0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions: expected shape \(2, 4\)"):
        env.step(np.zeros((2, 3)))
    one = HelixTrackingEnv(plant="simplified", episode_s=1.0)
    one.reset(seed=0)
    with pytest.raises(ValueError, match=r"action: expected shape \(4,\)"):
        one.step(np.zeros(3))


def test_a_policy_commands_its_tasks_scale_of_its_vehicles_limits_held_for_its_period(
        tmp_path):
    """A saved policy called directly on two vehicles' states: its command is the SB3
    model's deterministic action on the task's observation, times the task's residual
    scale (1 without a residual) times its vehicle's tau_max, held until one task period
    has passed; a task file without the optional keys gets TaskOptions' defaults (the
    paper's vehicle, scale 0.25, 20 Hz). Two loads of one file share a batch; another
    file does not. A vehicle handed to make_controller is the one it commands."""
    pytest.importorskip("stable_baselines3")
    import dataclasses
    import json

    import torch
    from stable_baselines3 import PPO

    from armftc.controllers.vector import VectorState, observation
    from armftc.envs.helix import TaskOptions
    from armftc.envs.sb3 import SB3VecEnv
    from armftc.model.references import ReferenceSample
    from armftc.vehicles.presets import preset

    torch.manual_seed(5)
    model = PPO("MlpPolicy", SB3VecEnv(1, plant="simplified", episode_s=1.0), n_steps=64,
                batch_size=64, seed=5, device="cpu", policy_kwargs={"net_arch": [8]})
    torch.nn.init.normal_(model.policy.action_net.weight, std=1.0)    # some actions clip
    model.save(str(tmp_path / "pi.zip"))
    rng = np.random.default_rng(0)

    def sample():
        return (VectorState(*(rng.normal(size=(2, w)) for w in (4, 4, 4, 3, 6))),
                ReferenceSample(*(rng.normal(size=(2, 4)) for _ in range(3))))

    defaults = TaskOptions()
    cases = [({"residual": None, "control_dt": 0.04, "vehicle": "bluerov2-heavy",
               "residual_scale": 0.4}, 1.0, 0.04, "bluerov2-heavy"),
             ({"residual": "known", "control_dt": 0.04, "residual_scale": 0.4}, 0.4, 0.04,
              "paper"),
             ({"residual": "known"}, defaults.residual_scale, defaults.control_dt,
              defaults.vehicle)]
    for i, (task, scale, period, vehicle) in enumerate(cases):
        path = tmp_path / f"p{i}.zip"
        path.write_bytes((tmp_path / "pi.zip").read_bytes())
        path.with_suffix(".json").write_text(json.dumps(task))
        policy = make_controller(str(path))
        assert policy.name == f"policy:p{i}"
        tau_max = np.asarray(preset(vehicle).params.tau_max_array, dtype=float)
        clipped = inside = False
        for t0 in (0.0, 0.2):
            st, refs = sample()
            a, _ = model.predict(observation(st, refs), deterministic=True)
            a = a.astype(np.float64)
            clipped |= bool(np.any(np.abs(a) == 1.0))
            inside |= bool(np.any(np.abs(a) < 1.0))
            u = policy(t0, st, refs)
            np.testing.assert_array_equal(u, a * scale * tau_max)
            held = policy(t0 + period - 2e-9, *sample())
            np.testing.assert_array_equal(held, u)
            st2, refs2 = sample()
            a2, _ = model.predict(observation(st2, refs2), deterministic=True)
            np.testing.assert_array_equal(policy(t0 + period, st2, refs2),
                                          a2.astype(np.float64) * scale * tau_max)
            policy.reset(np.ones(2, dtype=bool))
        assert clipped and inside
    keys = {make_controller(str(tmp_path / f"p{i}.zip")).share_key for i in (0, 0, 1)}
    assert len(keys) == 2
    # the vehicle make_controller is handed is the one it commands, not the task's
    mine = dataclasses.replace(preset("paper").params, tau_max=(50.0, 60.0, 70.0, 8.0))
    policy = make_controller(str(tmp_path / "p0.zip"), mine)
    assert policy.params is mine
    st, refs = sample()
    a, _ = model.predict(observation(st, refs), deterministic=True)
    np.testing.assert_array_equal(policy(0.0, st, refs),
                                  a.astype(np.float64) * mine.tau_max_array)
