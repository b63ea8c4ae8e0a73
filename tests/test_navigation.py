"""What the controller sees when its navigation comes at its own rates and late, and when
its commands reach the thrusters late (armftc.engine.effects.navigate, delay_command):
held values change only at their update instants and carry the state of ``latency``
earlier, a command latency of K periods shifts the applied force by exactly K periods, and
both loops give the same bits."""

from __future__ import annotations

import numpy as np
import pytest

import armftc
from armftc.controllers.base import Controller
from armftc.model.environment import SensorNoise, navigation
from armftc.model.kinematics import world_to_body
from armftc.sim.factory import PlantOptions, make_vehicle_plant

CDT = 0.01                       # control period (s): 10 plant steps
QUIET = (0.0,) * 8


class Recorder(Controller):
    """The known-parameter law, recording the state it is handed."""

    def __init__(self, params):
        super().__init__()
        self.inner = armftc.make_controller("known", params)
        self.seen = []

    def telemetry(self):
        return {}

    def reset(self):
        self.inner.reset()
        self.seen = []

    def __call__(self, t, state, ref):
        self.seen.append(np.concatenate([state.eta, state.eta_dot, state.nu]))
        return self.inner(t, state, ref)


def _run(name="simplified", noise=None, latency=0, engine="auto", controller="known",
         duration=2.0):
    plant, _ = make_vehicle_plant(name)
    law = Recorder(plant.params) if controller == "recorder" else \
        armftc.make_controller(controller, plant.params)
    r = armftc.simulate(plant, law, armftc.Helix(), duration, sensor_noise=noise,
                        disturbance=armftc.PaperDisturbance(),
                        run=armftc.RunOptions(control_dt=CDT, command_latency=latency,
                                              engine=engine))
    return r, law


MIXED = ({"position": 2.0, "depth": 10.0, "heading": 25.0, "velocity": 5.0, "yaw_rate": 50.0},
         {"position": 0.3, "depth": 0.05, "heading": 0.0, "velocity": 0.12, "yaw_rate": 0.02})
# every channel at half the control rate and on time: no channel is at the control's own
# period, none late (the case that a "timed at all?" test keyed to period 1 must not miss)
UNIFORM = ({c: 50.0 for c in MIXED[0]}, {c: 0.0 for c in MIXED[0]})


@pytest.mark.parametrize("timing", [MIXED, UNIFORM], ids=["mixed", "all-at-half-rate"])
@pytest.mark.parametrize("name", ["simplified", "mujoco"])
def test_each_channel_holds_the_state_of_its_last_arrived_update(name, timing):
    rates, lat = timing
    noise = SensorNoise(sigma=QUIET, rate=rates, latency=lat)
    truth, _ = _run(name, controller="recorder")
    r, law = _run(name, noise, controller="recorder")
    seen = np.array(law.seen)
    k = np.arange(len(seen))
    # the run's own state at every control step, as the law would have seen it at once
    nu4 = world_to_body(r.eta[:, 3], r.eta_dot) if name == "mujoco" else r.nu
    flown = np.concatenate([r.eta, r.eta_dot, nu4], axis=1)
    groups = {"position": [0, 1], "depth": [2], "heading": [3], "velocity": [4, 5, 6, 8, 9, 10],
              "yaw_rate": [7, 11]}
    for c, cols in groups.items():
        P, L = int(round(1 / (rates[c] * CDT))), int(round(lat[c] / CDT))
        j = np.where(k - L >= 0, ((k - L) // P) * P, 0)
        np.testing.assert_allclose(seen[:, cols], flown[j][:, cols], rtol=0, atol=1e-12,
                                   err_msg=c)
        changed = np.flatnonzero(np.any(np.diff(seen[:, cols], axis=0) != 0, axis=1)) + 1
        assert np.all((changed - L) % P == 0), c      # only at update instants
        assert len(changed) > 0.8 * (len(k) - L) / P - 1, c
    np.testing.assert_array_equal(r.extras["seen_eta"], seen[:, :4])
    assert truth.metrics["rms_error"] != r.metrics["rms_error"]


@pytest.mark.parametrize("K", [1, 4])
def test_a_command_latency_shifts_the_applied_force_by_exactly_k_periods(K):
    """The force applied is the command of K periods before (0 until the first arrives),
    and nothing else is late: through sensors of zero noise and no timing of their own, the
    law sees each control step's own state."""
    base, _ = _run()
    tau_max = armftc.AUVParams().tau_max_array
    np.testing.assert_array_equal(base.tau_applied, np.clip(base.tau_cmd, -tau_max, tau_max))
    late, _ = _run(latency=K)                                       # the compiled loop
    recorded, law = _run(noise=SensorNoise(sigma=QUIET), latency=K, controller="recorder")
    for r in (late, recorded):
        np.testing.assert_array_equal(r.tau_applied[:K], 0.0)
        np.testing.assert_array_equal(r.tau_applied[K:],
                                      np.clip(r.tau_cmd[:-K], -tau_max, tau_max))
        assert not np.array_equal(r.eta, base.eta)
    seen = np.array(law.seen)
    flown = np.concatenate([recorded.eta, recorded.eta_dot, recorded.nu], axis=1)
    assert len(seen) == len(flown)                      # one call a row
    np.testing.assert_array_equal(seen, flown)


@pytest.mark.parametrize("name", ["simplified", "mujoco"])
def test_both_loops_agree_with_rates_latencies_noise_and_command_latency(name):
    noise = SensorNoise(seed=4, rate={"position": 1.0, "velocity": 10.0},
                        latency={"position": 0.5, "heading": 0.03})
    a, _ = _run(name, noise, latency=2, controller="armftc")
    b, _ = _run(name, noise, latency=2, controller="armftc", engine="python")
    for f in ("eta", "tau_cmd", "tau_applied", "nu"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    np.testing.assert_array_equal(a.extras["seen_eta"], b.extras["seen_eta"])
    assert a.metrics["rms_error"] == b.metrics["rms_error"]
    assert a.metrics["saturation_fraction"] == b.metrics["saturation_fraction"]


def test_thrusters_receive_the_late_command():
    opts = PlantOptions(vehicle="bluerov2-heavy", actuators="thrusters")
    runs = []
    for K in (0, 3):
        plant, _ = make_vehicle_plant("simplified", options=opts)
        runs.append(armftc.simulate(plant, armftc.make_controller("known", plant.params),
                                    armftc.preset("bluerov2-heavy").helix, 1.0,
                                    run=armftc.RunOptions(control_dt=CDT, command_latency=K)))
    base, late = runs
    # the set-points follow the command they were allocated from: 3 periods late, the same
    # allocation of the same command (the allocation has no memory)
    plant, _ = make_vehicle_plant("simplified", options=opts)
    for k in range(3, 60):
        ctrl, _ = plant.thrusters.allocate(late.tau_cmd[k - 3])
        np.testing.assert_array_equal(late.extras["thrust_setpoint"][k], ctrl)
    np.testing.assert_array_equal(late.extras["thrust_setpoint"][:3], 0.0)


def test_bad_navigation_is_a_value_error():
    with pytest.raises(ValueError, match="unknown channel 'gps'"):
        SensorNoise(rate={"gps": 1.0})
    with pytest.raises(ValueError, match="sensor rate position"):
        SensorNoise(rate={"position": -1.0})
    with pytest.raises(ValueError, match="sensor latency depth"):
        SensorNoise(latency={"depth": -0.1})
    with pytest.raises(ValueError, match="^sensor rate position: its period = 0.333333 s is "
                       "not a whole number of control periods"):
        navigation(SensorNoise(rate={"position": 3.0}), 0.01)
    with pytest.raises(ValueError, match="sensor latency heading"):
        navigation(SensorNoise(latency={"heading": 0.015}), 0.01)
    with pytest.raises(ValueError, match="faster than the control"):
        navigation(SensorNoise(rate={"heading": 200.0}), 0.01)
    with pytest.raises(ValueError, match="sensor rate heading: expected Hz > 0"):
        SensorNoise(rate={"heading": 0.0})                 # a rate of zero never comes
    # each table's errors name it, by dict and by sequence
    with pytest.raises(ValueError, match="^sensor latency: unknown channel 'gps'"):
        SensorNoise(latency={"gps": 0.1})
    with pytest.raises(ValueError, match="^sensor rate: expected one value per channel"):
        SensorNoise(rate=(1.0, 2.0))
    with pytest.raises(ValueError, match="^sensor latency: expected one value per channel"):
        SensorNoise(latency=(0.0,) * 6)
    # "a whole number of periods" is to rounding relative to the count: 5 s + 3e-12 at 1 ms
    # (5000.000000003 periods) is 5000, one period + 1.5e-9 of one is not a whole number
    nav = navigation(SensorNoise(latency={"depth": 5.0 + 3e-12}), 1e-3)
    for got, want in zip(nav, navigation(SensorNoise(latency={"depth": 5.0}), 1e-3)):
        np.testing.assert_array_equal(got, want)
    with pytest.raises(ValueError, match="sensor latency heading"):
        navigation(SensorNoise(latency={"heading": 0.01 * (1 + 1.5e-9)}), 0.01)
    for bad in (-1, 1.5, True):
        with pytest.raises(ValueError, match="command_latency"):
            armftc.RunOptions(command_latency=bad)
    assert navigation(SensorNoise(), 0.01) is None and navigation(None, 0.01) is None


def test_channel_lists_parse_to_their_numbers_and_bad_items_name_the_option():
    from armftc.model.environment import NAV_CHANNELS, parse_channels
    assert parse_channels(" position=1, depth = 20 ,yaw_rate=0.5", "--sensor-rate") == {
        "position": 1.0, "depth": 20.0, "yaw_rate": 0.5}
    assert parse_channels(",".join(f"{c}={i}" for i, c in enumerate(NAV_CHANNELS)), "-x") == {
        c: float(i) for i, c in enumerate(NAV_CHANNELS)}
    for text, match in [("position", "--sensor-rate: expected CHANNEL=VALUE"),
                        ("heave=2", "--sensor-rate: expected CHANNEL=VALUE items with "
                                    "CHANNEL one of position, depth"),
                        ("depth=1=2", "--sensor-rate: depth needs a number, got '1=2'"),
                        ("position=1;depth=2", "position needs a number")]:
        with pytest.raises(ValueError, match=match):
            parse_channels(text, "--sensor-rate")


def test_helix_cli_rejects_bad_timing_with_one_line(tmp_path, capsys):
    from armftc.apps.cli import run_main
    from armftc.apps.helix import main
    out = tmp_path / "run.rrd"
    for argv in (["--sensor-rate", "position=3"], ["--sensor-rate", "gps=1"],
                 ["--sensor-latency", "depth=0.015"], ["--sensor-rate", "heading=x"],
                 ["--dead-reckoning"], ["--testbed", "bluerov2", "--sensor-rate",
                                        "position=3"]):
        rc = run_main(main, argv + ["--control-dt", "0.01", "--no-render", "--duration",
                                    "0.1", "--save", str(out)])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1, (argv, err)
        assert not out.exists()


def test_campaign_sensors_and_command_latency_replay_exactly_on_two_threads(replay_campaign):
    """Sensors (noise, rates, latencies) and a command latency as grid factors: each row is
    its single run's, seeded per vehicle, the same on one thread and two; a vehicle sees the
    same noise at every grid point."""
    from armftc.campaign.run import build_run
    from armftc.campaign.spec import CampaignSpec
    timed = {"noise": "default", "rate": {"position": 1.0, "velocity": 5.0},
             "latency": {"position": 0.5}}
    spec = CampaignSpec(name="t", draws=2, duration=2.0, control_dt=0.02,
                        grid={"plant": ["simplified"], "controller": ["known"],
                              "sensors": ["none", timed], "command_latency": [0, 1]},
                        uncertainty={"mass": {"relative": 0.1}})
    _, _, errors = replay_campaign(spec)
    # points: (none, 0), (none, 1), (timed, 0), (timed, 1); two draws each
    assert len(set(map(str, errors))) == len(errors)
    a, b = build_run(spec, 4), build_run(spec, 6)          # draw 0 at the two timed points
    assert a.noise == b.noise and a.noise.seed != build_run(spec, 5).noise.seed
    with pytest.raises(ValueError, match="grid.sensors"):
        CampaignSpec(name="t", draws=1, duration=1.0, control_dt=0.02,
                     grid={"sensors": [{"rate": {"position": 3.0}}]})
    with pytest.raises(ValueError, match="grid.command_latency"):
        CampaignSpec(name="t", draws=1, duration=1.0, grid={"command_latency": [-1]})


def _held(flown, k, P, L):
    """flown's rows as a channel of period P and latency L steps holds them at steps k."""
    return flown[np.where(k - L >= 0, ((k - L) // P) * P, 0)]


@pytest.mark.parametrize("name", ["simplified", "mujoco"])
def test_dead_reckoning_moves_the_last_fix_by_the_received_velocity(name):
    """Between fixes the position x, y and the depth are the fix moved by the sum, over
    the control periods since the fix was measured, of the body velocity the controller
    received rotated by the heading it received (an independent sum over the held
    channels of the flown states); a channel at every step with no latency is the
    measurement itself, bit for bit; and dead reckoning tracks the truth better than
    holding the fix."""
    rates = {"position": 1.0, "depth": 2.0, "heading": 25.0, "velocity": 5.0}
    lat = {"position": 0.5, "depth": 0.1, "velocity": 0.1, "yaw_rate": 0.02}
    held = SensorNoise(sigma=QUIET, rate=rates, latency=lat)
    dr = SensorNoise(sigma=QUIET, rate=rates, latency=lat, dead_reckoning=True)
    r, law = _run(name, dr, controller="recorder", duration=6.0)
    rh, _ = _run(name, held, controller="recorder", duration=6.0)
    seen = np.array(law.seen)
    k = np.arange(len(seen))
    nu4 = world_to_body(r.eta[:, 3], r.eta_dot) if name == "mujoco" else r.nu
    flown = np.concatenate([r.eta, r.eta_dot, nu4], axis=1)
    step = {c: (int(round(1 / (rates[c] * CDT))) if c in rates else 1,
                int(round(lat.get(c, 0.0) / CDT))) for c in
            ("position", "depth", "heading", "velocity")}
    psi = _held(flown, k, *step["heading"])[:, 3]
    uvw = _held(flown, k, *step["velocity"])[:, 8:11]
    v_world = np.stack([np.cos(psi) * uvw[:, 0] - np.sin(psi) * uvw[:, 1],
                        np.sin(psi) * uvw[:, 0] + np.cos(psi) * uvw[:, 1], uvw[:, 2]], axis=1)
    D = np.concatenate([np.zeros((1, 3)), np.cumsum(CDT * v_world, axis=0)[:-1]])
    for c, cols in (("position", [0, 1]), ("depth", [2])):
        P, L = step[c]
        j = np.where(k - L >= 0, ((k - L) // P) * P, 0)
        expected = flown[j][:, cols] + D[k][:, cols] - D[j][:, cols]
        np.testing.assert_allclose(seen[:, cols], expected, rtol=0, atol=1e-9, err_msg=c)
    np.testing.assert_array_equal(seen[:, 3], psi)          # the heading is held, not reckoned
    err = np.linalg.norm(r.extras["seen_eta"][:, :2] - r.eta[:, :2], axis=1)
    err_held = np.linalg.norm(rh.extras["seen_eta"][:, :2] - rh.eta[:, :2], axis=1)
    assert err.mean() < 0.5 * err_held.mean()
    # position and depth at every step, on time: the estimate is the measurement
    now = SensorNoise(sigma=QUIET, rate={"velocity": 5.0}, latency={"heading": 0.1},
                      dead_reckoning=True)
    r1, law1 = _run(name, now, controller="recorder")
    r0, law0 = _run(name, SensorNoise(sigma=QUIET, rate={"velocity": 5.0},
                                      latency={"heading": 0.1}), controller="recorder")
    np.testing.assert_array_equal(np.array(law1.seen), np.array(law0.seen))
    np.testing.assert_array_equal(r1.eta, r0.eta)


def test_the_compiled_loop_reckons_as_the_python_loop():
    """The same dead-reckoned run on the compiled engine and the Python loop: the same
    bits (one kernel, its state carried per run)."""
    noise = SensorNoise(rate={"position": 1.0, "velocity": 5.0}, latency={"position": 0.3},
                        dead_reckoning=True, seed=4)
    fast, _ = _run("mujoco", noise, engine="auto")
    slow, _ = _run("mujoco", noise, engine="python")
    assert fast.metrics["rms_error"] == slow.metrics["rms_error"]
    np.testing.assert_array_equal(fast.extras["seen_eta"], slow.extras["seen_eta"])
    np.testing.assert_array_equal(fast.eta, slow.eta)
