"""The BlueROV2 Heavy preset, its thrusters, the ocean current and sensor noise (issue 11).

Each test asserts physics or a property that a plausible bug breaks: the cited numbers in the
compiled model, the actuator matrix against the site geometry, the thrust lag's time
constant, drift with the water, the relative kinetic energy, the two implementations of the
thrusters agreeing, the compiled and Python loops agreeing, zero effects giving today's bits,
seeds reproducing noise.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

import armftc
from armftc.vehicles.actuators import Thrusters, actuator_matrix
from armftc.model.environment import (DEFAULT_SENSOR_SIGMA, Current, SensorNoise, parse_current,
                                parse_sensor_noise)
from armftc.model.params import AUVParams
from armftc.plants.mujoco import MujocoPlant
from armftc.plants.simplified import SimplifiedPlant
from armftc.sim.factory import PlantOptions, make_vehicle_plant
from armftc.vehicles.vehicle import Vehicle
from armftc.vehicles.presets import preset

BLUE = "bluerov2-heavy"
REF = preset(BLUE).helix


@pytest.fixture(scope="module")
def vehicle():
    return Vehicle.preset(BLUE)


@pytest.fixture(scope="module")
def thrusters(vehicle):
    return Thrusters.from_vehicle(vehicle)


# ----------------------------------------------------------------------------- the preset
def test_preset_carries_the_cited_numbers(vehicle):
    """von Benzon et al. (2022) Table A1 in AUVParams and in the compiled model."""
    p = preset(BLUE).params
    assert p.mass == 13.5 and p.inertia == (0.26, 0.23, 0.37)
    assert p.added_mass == (6.36, 7.12, 18.68, 0.189, 0.135, 0.222)
    assert p.linear_damping == (13.7, 0.0, 33.0, 0.0, 0.8, 0.0)
    assert p.quadratic_damping == (141.0, 217.0, 190.0, 1.19, 0.47, 1.5)
    assert p.cg == (0.0, 0.0, -0.01)                       # CB 0.01 m above the CG
    assert p.buoyancy == pytest.approx(1000.0 * 9.81 * 0.0134, rel=1e-15)
    m, b = vehicle.model, vehicle.body_id
    assert m.body_mass[b] == 13.5
    np.testing.assert_array_equal(m.body_inertia[b], [0.26, 0.23, 0.37])
    np.testing.assert_array_equal(m.body_ipos[b], [0.0, 0.0, -0.01])
    # and the MJCF's own inertial says the same (Vehicle.load overwrites it from params)
    raw = mujoco.MjModel.from_xml_path(str(vehicle.path))
    assert raw.body_mass[b] == 13.5
    np.testing.assert_allclose(raw.body_ipos[b], [0.0, 0.0, -0.01])
    # eight T200 thrusters: 51.5 N forward, 40.2 N reverse, 0.1 s lag
    assert m.nu == 8
    np.testing.assert_array_equal(m.actuator_ctrlrange, [[-40.2, 51.5]] * 8)
    np.testing.assert_array_equal(m.actuator_dynprm[:, 0], [0.1] * 8)
    assert all(t == mujoco.mjtDyn.mjDYN_FILTEREXACT for t in m.actuator_dyntype)
    # the paper's preset is the default vehicle
    assert preset("paper").params == AUVParams()
    with pytest.raises(ValueError, match="unknown vehicle"):
        preset("nautilus")


def test_known_parameters_follow_the_preset():
    """phi_bar of the known controller is derived from the preset's 4-DOF model."""
    from armftc.model.regressor import known_phi
    p = preset(BLUE).params
    phi = known_phi(p)
    assert phi[0] == pytest.approx(13.5 + 6.36) and phi[1] == pytest.approx(13.5 + 7.12)
    assert phi[26] == pytest.approx(0.37 + 0.222)          # I_z - N_rdot


def test_actuator_matrix_is_the_site_geometry(vehicle, thrusters):
    """B from MuJoCo's actuator moment matrix equals [d; r x d] of each site (about the
    body origin), for positions and directions read from the sites themselves."""
    B = actuator_matrix(vehicle)
    for i in range(8):
        r, d = thrusters.site_pos[i], thrusters.site_dir[i]
        np.testing.assert_allclose(B[:, i], np.concatenate([d, np.cross(r, d)]), atol=1e-12)
    # the cited layout: 45 degree horizontal four, vertical four
    np.testing.assert_allclose(np.abs(B[0, :4]), [math.sqrt(0.5)] * 4, atol=1e-12)
    np.testing.assert_allclose(np.abs(B[2, 4:]), [1.0] * 4, atol=1e-12)
    np.testing.assert_allclose(np.abs(thrusters.site_pos[0]), [0.156, 0.111, 0.095],
                               atol=1e-12)
    # the 4-DOF model's moment matrix gives the same X, Y, Z, N rows
    B4 = actuator_matrix(Vehicle.preset(BLUE, dof=4))
    np.testing.assert_allclose(B4[[0, 1, 2, 5]], B[[0, 1, 2, 5]], atol=1e-12)
    np.testing.assert_array_equal(B4[[3, 4]], 0.0)


def test_ideal_limits_are_the_thrusters_capacity(thrusters):
    """tau_max of the preset (the ideal actuator's clip) is what the thrusters deliver along
    each axis alone, both ways."""
    np.testing.assert_allclose(thrusters.capacity(), preset(BLUE).params.tau_max,
                               rtol=1e-9)


# ----------------------------------------------------------------------------- thrusters
def test_allocation_through_the_plant_reproduces_and_respects_limits(vehicle, thrusters):
    """Achievable commands come out exactly; any command, however large, keeps every
    set-point inside the thruster limits and is scaled along its own direction."""
    rng = np.random.default_rng(7)
    B4 = thrusters.B[[0, 1, 2, 5]]
    for _ in range(200):
        u = rng.uniform(thrusters.lo, thrusters.hi)
        tau = B4 @ u
        ctrl, s = thrusters.allocate(tau)
        assert s == 1.0
        np.testing.assert_allclose(B4 @ ctrl, tau, rtol=1e-9, atol=1e-9)
        assert np.all(ctrl >= thrusters.lo - 1e-12) and np.all(ctrl <= thrusters.hi + 1e-12)
        big = tau * rng.uniform(3, 50)
        ctrl, s = thrusters.allocate(big)
        assert 0 < s < 1
        np.testing.assert_allclose(B4 @ ctrl, s * big, rtol=1e-8, atol=1e-8)
        assert np.all(ctrl >= thrusters.lo - 1e-12) and np.all(ctrl <= thrusters.hi + 1e-12)


def test_thrusters_never_exceed_limits_in_a_saturating_run(vehicle, thrusters):
    """A run that saturates most of the time: set-points and thrusts stay inside
    [-40.2, 51.5] N, and the logged wrench is B times the logged thrusts."""
    plant = MujocoPlant(vehicle=vehicle, thrusters=thrusters)
    r = armftc.simulate(plant, armftc.make_controller("rise", vehicle.params), REF, 3.0)
    x = r.extras
    assert np.mean(x["allocation_scale"][:r.n, 0] < 1) > 0.2          # it does saturate
    for key in ("thrust", "thrust_setpoint"):
        v = x[key][:r.n]
        assert v.min() >= -40.2 - 1e-9 and v.max() <= 51.5 + 1e-9
    # the wrench of step k is B act_k, and act_k is the thrust recorded at row k
    np.testing.assert_allclose(x["wrench"][:r.n], x["thrust"][:r.n] @ thrusters.B.T,
                               atol=1e-9)
    np.testing.assert_array_equal(r.tau_applied[:r.n], x["wrench"][:r.n][:, [0, 1, 2, 5]])


def test_thrust_lag_has_its_time_constant(vehicle, thrusters):
    """Step response of every thruster from rest: T(t) = u (1 - exp(-t / 0.1 s)), and the
    4-DOF plant's own lag gives MuJoCo's thrusts bit for bit."""
    tau = np.array([40.0, -20.0, 30.0, 5.0])
    mj = MujocoPlant(vehicle=vehicle, thrusters=thrusters)
    sp = SimplifiedPlant(vehicle.params, thrusters=thrusters)
    mj.reset()
    sp.reset()
    target, s = thrusters.allocate(tau)
    assert s == 1.0
    for k in range(1, 301):
        mj.step(tau)
        sp.step(tau)
        np.testing.assert_array_equal(mj.thrust, sp.thrust)
        if k in (100, 300):          # t = tau and 3 tau
            np.testing.assert_allclose(mj.thrust, target * (1 - math.exp(-k * 1e-3 / 0.1)),
                                       rtol=1e-12, atol=1e-12)
    assert abs(mj.thrust[0] / target[0] - (1 - math.exp(-3))) < 1e-12


def test_mujoco_qacc_equals_the_coupled_solve_with_thrusters(vehicle, thrusters):
    """The actuators' forces enter the coupled added-mass solve (mj_fwdActuation before it):
    MuJoCo's own qacc equals the solved one."""
    plant = MujocoPlant(vehicle=vehicle, thrusters=thrusters, current=Current((0.2, -0.1, 0)))
    plant.reset(nu=np.array([0.3, 0.1, -0.05, 0.2, -0.1, 0.3]))
    for _ in range(50):
        plant.step([60.0, -30.0, 40.0, 8.0])
        np.testing.assert_allclose(plant.data.qacc, plant.qacc_solved, rtol=1e-9, atol=1e-9)
    assert np.abs(plant.data.qfrc_actuator).max() > 1.0


def test_roll_pitch_hold_levels_the_vehicle(vehicle):
    """Without the hold the thrusters' moments (surge force 9.5 cm below the CB) tip the
    BlueROV2 over on its helix; with it roll and pitch stay within a few degrees."""
    rp = {}
    for hold in (None, (20.0, 5.0)):
        th = Thrusters.from_vehicle(vehicle, hold=hold)
        plant = MujocoPlant(vehicle=vehicle, thrusters=th)
        r = armftc.simulate(plant, armftc.make_controller("armftc", vehicle.params), REF, 8.0)
        rp[hold is None] = np.degrees(r.metrics["max_abs_roll_pitch_rad"])
    assert max(rp[True]) > 45.0
    assert max(rp[False]) < 5.0


# ----------------------------------------------------------------------------- the current
def _neutral():
    """The BlueROV2 neutrally buoyant with its CG at the CB: no hydrostatic energy, so the
    kinetic energy relative to the water is all the mechanical energy there is."""
    return dataclasses.replace(preset(BLUE).params, buoyancy=None, cg=(0.0, 0.0, 0.0))


@pytest.mark.parametrize("kind", ["simplified", "mujoco"])
def test_vehicle_drifts_with_the_current(kind):
    """At rest, no thrust, in a current: the vehicle ends moving with the water, and its
    kinetic energy relative to the water only decreases (drag on)."""
    vc = np.array([0.2, -0.1, 0.05])
    p = _neutral()
    if kind == "simplified":
        plant = SimplifiedPlant(p, current=Current(tuple(vc)))
    else:
        plant = MujocoPlant(vehicle=Vehicle.preset(BLUE, params=p),
                            current=Current(tuple(vc)))
    plant.reset()
    M = p.mass_matrix if kind == "mujoco" else np.diag(p.m4)
    energies = []
    for k in range(20000):
        plant.step(np.zeros(4))
        if k % 50 == 0:
            if kind == "mujoco":
                R = plant.data.xmat[plant._body].reshape(3, 3)
                nu_r = plant.nu6 - np.concatenate([R.T @ vc, np.zeros(3)])
            else:
                c, s = math.cos(plant.eta[3]), math.sin(plant.eta[3])
                nu_r = plant.nu4 - np.array([c * vc[0] + s * vc[1], -s * vc[0] + c * vc[1],
                                             vc[2], 0.0])
            energies.append(0.5 * nu_r @ M @ nu_r)
    e = np.array(energies)
    assert e[0] > 100 * e[-1]
    assert np.all(np.diff(e) <= 1e-12 * e[0])
    # sway has no linear drag: the last of the relative speed decays as 1/t
    np.testing.assert_allclose(plant.eta_dot[:3], vc, atol=6e-3)


def test_gauss_markov_current_statistics_and_seed():
    """The varying current stays about its mean with its stationary deviation, and its
    realization is the seed's."""
    cur = Current((0.2, 0.0, 0.0), time_constant=5.0, sigma=0.05, seed=3)
    plant = SimplifiedPlant(_neutral(), current=cur)
    plant.reset()
    v = []
    for k in range(60000):
        plant.step(np.zeros(4))
        if k % 100 == 0:
            v.append(plant.current_velocity)
    v = np.array(v)
    assert abs(v[:, 0].mean() - 0.2) < 0.03
    assert 0.03 < v[:, 1].std() < 0.07
    again = SimplifiedPlant(_neutral(), current=cur)
    again.reset()
    other = SimplifiedPlant(_neutral(), current=dataclasses.replace(cur, seed=4))
    other.reset()
    for _ in range(1000):
        again.step(np.zeros(4))
        other.step(np.zeros(4))
    plant.reset()
    for _ in range(1000):
        plant.step(np.zeros(4))
    np.testing.assert_array_equal(plant.current_velocity, again.current_velocity)
    assert not np.array_equal(plant.current_velocity, other.current_velocity)


# ----------------------------------------------------------------------------- today's bits
@pytest.mark.parametrize("plant_name", ["simplified", "mujoco"])
def test_zero_effects_give_todays_results(plant_name):
    """A still current and zero noise take the new paths and give the old bits."""
    def run(**kw):
        noise = kw.pop("noise", None)
        plant = armftc.make_plant(plant_name, **kw)
        return armftc.simulate(plant, armftc.make_controller("armftc"), armftc.Helix(), 2.0,
                               disturbance=armftc.PaperDisturbance(), sensor_noise=noise)
    base = run()
    same = run(current=Current((0.0, 0.0, 0.0)),
               noise=SensorNoise(sigma=(0.0,) * 8, bias=(0.0,) * 8))
    np.testing.assert_array_equal(base.eta, same.eta)
    np.testing.assert_array_equal(base.tau_cmd, same.tau_cmd)


def test_xfrc_path_equals_qfrc_path():
    """The wrench in data.xfrc_applied (at the CG, world frame) moves the vehicle as the
    joint force qfrc_applied did, to round-off, on the 6-DOF and 4-DOF models."""
    for dof in (6, 4):
        out = {}
        for path in ("xfrc", "qfrc"):
            plant = MujocoPlant(dof=dof, wrench=path)
            r = armftc.simulate(plant, armftc.make_controller("known"), armftc.Helix(), 5.0,
                                disturbance=armftc.PaperDisturbance())
            out[path] = (r.eta, plant.data.xfrc_applied.copy(), plant.data.qfrc_applied.copy())
        np.testing.assert_allclose(out["xfrc"][0], out["qfrc"][0], atol=1e-10)
        assert np.abs(out["xfrc"][1]).max() > 0 and np.abs(out["xfrc"][2]).max() == 0
        assert np.abs(out["qfrc"][1]).max() == 0
    # MuJoCo's own tools see the wrench: mj_rnePostConstraint's external force on the body
    for path in ("xfrc", "qfrc"):
        plant = MujocoPlant(wrench=path)
        plant.reset(nu=np.array([0.5, 0.2, 0.1, 0.1, 0.0, 0.2]))
        plant.step([50.0, 20.0, 0.0, 5.0])
        d, b = plant.data, plant._body
        mujoco.mj_rnePostConstraint(plant.model, d)
        if path == "xfrc":
            np.testing.assert_allclose(d.cfrc_ext[b, 3:], d.xfrc_applied[b, :3], atol=1e-12)
            assert np.linalg.norm(d.cfrc_ext[b, 3:]) > 10.0
        else:
            assert np.abs(d.cfrc_ext[b]).max() == 0.0
    with pytest.raises(ValueError, match="wrench"):
        MujocoPlant(wrench="joint")


# ----------------------------------------------------------------------------- sensor noise
def test_noise_is_reproducible_by_seed_and_has_its_statistics():
    plant_opts = PlantOptions(vehicle=BLUE)

    def run(noise, engine="auto"):
        plant, _ = make_vehicle_plant("simplified", options=plant_opts)
        return armftc.simulate(plant, armftc.make_controller("armftc", plant.params), REF,
                               5.0, sensor_noise=noise, run=armftc.RunOptions(engine=engine))
    a = run(SensorNoise(seed=1))
    b = run(SensorNoise(seed=1))
    c = run(SensorNoise(seed=2))
    np.testing.assert_array_equal(a.extras["seen_eta"], b.extras["seen_eta"])
    np.testing.assert_array_equal(a.eta, b.eta)
    assert not np.array_equal(a.extras["seen_eta"], c.extras["seen_eta"])
    err = a.extras["seen_eta"][:a.n] - a.eta[:a.n]
    np.testing.assert_allclose(err.std(axis=0), DEFAULT_SENSOR_SIGMA[:4], rtol=0.05)
    assert np.all(np.abs(err.mean(axis=0)) < 4 * np.array(DEFAULT_SENSOR_SIGMA[:4]) / 70)
    biased = run(SensorNoise(sigma=(0.0,) * 8, bias=(0.1, 0, 0, 0, 0, 0, 0, 0)))
    np.testing.assert_allclose(biased.extras["seen_eta"][:, 0] - biased.eta[:, 0], 0.1,
                               atol=1e-12)
    # the controller acts on what it saw: it holds the seen x on the path, the true x
    # 0.1 m short of it (e = x_d - x > 0)
    assert 0.05 < np.mean(biased.e[-500:, 0]) < 0.13


@pytest.mark.parametrize("plant_name", ["simplified", "mujoco-4dof", "mujoco"])
def test_compiled_and_python_loops_agree_with_every_effect(plant_name):
    """Thrusters (with the hold on the 6-DOF plant), a varying current and sensor noise:
    the compiled loop and the Python loop give the same bits."""
    opts = PlantOptions(vehicle=BLUE, actuators="thrusters",
                        hold=(20.0, 5.0) if plant_name == "mujoco" else None,
                        current=(0.2, 0.05, 0.0), current_tau=10.0, current_sigma=0.02,
                        seed=5)
    out = []
    for engine in ("auto", "python"):
        plant, _ = make_vehicle_plant(plant_name, options=opts)
        out.append(armftc.simulate(plant, armftc.make_controller("armftc", plant.params), REF,
                                   1.0, sensor_noise=SensorNoise(seed=9),
                                   run=armftc.RunOptions(decimation=7, engine=engine)))
    a, b = out
    for f in ("eta", "tau_cmd", "tau_applied", "nu"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert a.extras.keys() == b.extras.keys()
    for k in a.extras:
        np.testing.assert_array_equal(a.extras[k], b.extras[k], err_msg=k)
    assert a.metrics["saturation_fraction"] == b.metrics["saturation_fraction"]


# ----------------------------------------------------------------------------- bad input
def test_bad_inputs_are_value_errors():
    with pytest.raises(ValueError, match="no actuators"):
        Thrusters.from_vehicle(Vehicle.load())
    with pytest.raises(ValueError, match="hold"):
        PlantOptions(vehicle=BLUE, hold=(1.0, 1.0))
    with pytest.raises(ValueError, match="6-DOF"):
        Thrusters.from_vehicle(Vehicle.preset(BLUE, dof=4), hold=(1.0, 1.0))
    with pytest.raises(ValueError, match="unknown vehicle"):
        PlantOptions(vehicle="alvin")
    for text in ("0.2,0", "a,b,c", "9,0,0", "nan,0,0"):
        with pytest.raises(ValueError, match="--current"):
            parse_current(text)
    for text in ("q=1", "x=-1", "x", "-2"):
        with pytest.raises(ValueError, match="--sensor-noise"):
            parse_sensor_noise(text)
    assert parse_sensor_noise("0.5").sigma == tuple(0.5 * s for s in DEFAULT_SENSOR_SIGMA)
    with pytest.raises(ValueError, match="time_constant"):
        Current((0.1, 0, 0), sigma=0.1)
    with pytest.raises(ValueError, match="sensor_noise"):
        armftc.simulate(armftc.make_plant("simplified"), armftc.make_controller("armftc"),
                        armftc.Helix(), 0.1, sensor_noise=0.1)


def test_helix_cli_rejects_bad_effects(tmp_path):
    from armftc.apps.helix import main
    from armftc.apps.cli import run_main
    out = tmp_path / "x.rrd"
    for argv in (["--vehicle", "alvin"], ["--current", "1,2"],
                 ["--actuators", "thrusters"],                       # the paper's has none
                 ["--roll-pitch-hold"],                              # needs thrusters
                 ["--vehicle", BLUE, "--current-variation", "0,1"]):
        try:
            rc = run_main(main, argv + ["--no-render", "--duration", "0.1", "--save", str(out)])
        except SystemExit as exc:            # argparse's own errors
            rc = exc.code
        assert rc == 2, argv
        assert not out.exists()


def test_campaign_run_equals_the_single_run():
    """A campaign chunk (a batch per plant and options) gives each run's single-run bits,
    with the vehicle, actuators and current as grid factors."""
    from armftc.campaign.run import build_run, run_chunk
    from armftc.campaign.spec import CampaignSpec
    spec = CampaignSpec(name="t", draws=2, duration=1.0,
                        grid={"vehicle": [BLUE], "actuators": ["thrusters"],
                              "current": [[0.2, 0.0, 0.0]], "plant": ["mujoco"],
                              "controller": ["armftc"], "disturbance": ["none"]},
                        uncertainty={"mass": {"relative": 0.1}})
    rows = run_chunk(spec, [0, 1], threads=2)
    import json
    for i, row in enumerate(rows):
        s = build_run(spec, i)
        assert s.plant.thrusters is not None and s.plant.current is not None
        r = armftc.simulate(s.plant, s.controller, s.reference, spec.duration,
                            disturbance=s.disturbance, eta0=s.eta0)
        m = json.loads(row["metrics_json"])
        assert m["rms_error"] == r.metrics["rms_error"]


# ----------------------------------------------------------------------------- the kernels
def _xoshiro128ss_reference(state, n):
    """xoshiro128** written out again from Blackman and Vigna's C code, on Python ints."""
    s = [int(v) for v in state]
    rotl = lambda x, k: ((x << k) | (x >> (32 - k))) & 0xFFFFFFFF  # noqa: E731
    out = []
    for _ in range(n):
        out.append((rotl((s[1] * 5) & 0xFFFFFFFF, 7) * 9) & 0xFFFFFFFF)
        t = (s[1] << 9) & 0xFFFFFFFF
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = rotl(s[3], 11)
    return out


def test_random_numbers_are_xoshiro128ss_and_normal():
    from armftc.engine import effects as E
    st = E.seed_state(42)
    ref = _xoshiro128ss_reference(st, 1000)
    got = [E.rng_next32(st) for _ in range(1000)]
    assert got == ref
    # the normal draw is Box-Muller on two 53-bit uniforms, (a >> 5, b >> 6) of four outputs
    st = E.seed_state(5)
    raw = _xoshiro128ss_reference(st, 400)
    for k in range(100):
        a, b, c, d = raw[4 * k:4 * k + 4]
        u1 = 1.0 - ((a >> 5) * 67108864.0 + (b >> 6)) / 2.0 ** 53
        u2 = ((c >> 5) * 67108864.0 + (d >> 6)) / 2.0 ** 53
        want = math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)
        assert E.rng_normal(st) == want
    st = E.seed_state(7)
    u = np.array([E.rng_uniform(st) for _ in range(40000)])
    assert u.min() >= 0.0 and u.max() < 1.0
    assert abs(u.mean() - 0.5) < 0.005 and abs(u.var() - 1 / 12) < 0.002
    z = np.array([E.rng_normal(st) for _ in range(40000)])
    assert abs(z.mean()) < 0.02 and abs(z.std() - 1.0) < 0.015
    assert abs(np.mean(z ** 3)) < 0.05 and abs(np.mean(z ** 4) - 3.0) < 0.1   # Gaussian


def test_sense_adds_each_channels_noise_and_bias_consistently():
    """Every channel gets its own standard deviation and bias; eta_dot moves by the body
    velocity error rotated by the heading, so eta_dot and nu4 stay one measurement."""
    from armftc.engine import effects as E
    sigma = np.array([0.1, 0.2, 0.3, 0.4, 0.05, 0.06, 0.07, 0.08])
    bias = np.array([1.0, -2.0, 3.0, -0.5, 0.25, -0.125, 0.5, -0.75])
    sn = np.concatenate([sigma, bias])
    rng = E.seed_state(3)
    eta = np.array([1.0, 2.0, -3.0, 0.7])
    eta_dot = np.array([0.3, -0.2, 0.1, 0.05])
    c, s = math.cos(0.7), math.sin(0.7)
    nu4 = np.array([c * 0.3 + s * -0.2, -s * 0.3 + c * -0.2, 0.1, 0.05])
    se, sed, sn4 = np.zeros((3, 20000, 4))
    for k in range(20000):
        E.sense(sn, rng, eta, eta_dot, nu4, se[k], sed[k], sn4[k])
    de, dn, ded = se - eta, sn4 - nu4, sed - eta_dot
    np.testing.assert_allclose(de.mean(0), bias[:4], atol=0.02)
    np.testing.assert_allclose(dn.mean(0), bias[4:], atol=0.005)
    np.testing.assert_allclose(de.std(0), sigma[:4], rtol=0.03)
    np.testing.assert_allclose(dn.std(0), sigma[4:], rtol=0.03)
    J = np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    np.testing.assert_allclose(ded, dn @ J.T, atol=1e-12)
    assert abs(np.corrcoef(de[:, 0], dn[:, 0])[0, 1]) < 0.03          # independent draws


def test_roll_pitch_hold_allocates_the_pd_moments(vehicle):
    """With the hold the thrusters produce the command's X, Y, Z, N and the PD's roll and
    pitch moments K = -kp roll - kd p, M = -kp pitch - kd q, exactly when achievable."""
    th = Thrusters.from_vehicle(vehicle, hold=(20.0, 5.0))
    rng = np.random.default_rng(11)
    for _ in range(50):
        tau = rng.uniform(-30, 30, 4) * np.array([1, 1, 1, 0.2])
        rpy = np.array([rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), 1.0])
        p, q = rng.uniform(-0.5, 0.5, 2)
        ctrl, s = th.allocate(tau, rpy, (p, q))
        assert s == 1.0
        want = [tau[0], tau[1], tau[2], -20.0 * rpy[0] - 5.0 * p, -20.0 * rpy[1] - 5.0 * q,
                tau[3]]
        np.testing.assert_allclose(th.B @ ctrl, want, atol=1e-9)


def test_sense_draws_in_channel_order():
    """The noise of channel i is sigma_i times the generator's i-th normal draw of the step
    (x, y, z, psi, then u, v, w, r): the same seed gives the same bits in any version."""
    from armftc.engine import effects as E
    sn = np.concatenate([np.arange(1, 9) * 0.01, np.arange(1, 9) * 0.1])
    st, ref = E.seed_state(8), E.seed_state(8)
    eta, eta_dot, nu4 = np.array([1.0, 2, 3, 0.4]), np.zeros(4), np.array([0.1, 0.2, 0.3, 0.4])
    out = np.zeros((3, 4))
    for _ in range(10):
        E.sense(sn, st, eta, eta_dot, nu4, out[0], out[1], out[2])
        z = [E.rng_normal(ref) for _ in range(8)]
        assert list(out[0]) == [eta[i] + sn[i] * z[i] + sn[8 + i] for i in range(4)]
        assert list(out[2]) == [nu4[i] + sn[4 + i] * z[4 + i] + sn[12 + i] for i in range(4)]


# ----------------------------------------------------------------------------- options
def test_parsers_and_options_build_what_they_say():
    from armftc.engine import effects as E
    n = parse_sensor_noise("x=0.05, bias_psi=0.1,r=0.003,bias_x=-0.2")
    want = list(DEFAULT_SENSOR_SIGMA)
    want[0], want[7] = 0.05, 0.003
    assert n.sigma == tuple(want)
    assert n.bias == (-0.2, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0)
    for text in (None, "", "default"):
        assert parse_sensor_noise(text) == SensorNoise()
    assert parse_sensor_noise("0").sigma == (0.0,) * 8
    for text in ("bias_q=1", "x=1=2", "x=abc", "bias_x=nan"):
        with pytest.raises(ValueError, match="--sensor-noise"):
            parse_sensor_noise(text)
    assert parse_current(" 0.2, 0 ,-0.1") == (0.2, 0.0, -0.1)
    assert parse_current("4.9,0,0") == (4.9, 0.0, 0.0)
    for text in ("5.1,0,0", "3,4,0.1", "1,2,3,4"):
        with pytest.raises(ValueError, match="--current"):
            parse_current(text)
    for bad in (dict(time_constant=0.0), dict(time_constant=-1.0), dict(time_constant=math.inf),
                dict(time_constant=1.0, sigma=-0.1), dict(time_constant=1.0, sigma=math.nan),
                dict(velocity=(1.0, 2.0))):
        with pytest.raises(ValueError, match="current"):
            Current(**bad)
    cur, rng = Current((0.1, -0.2, 0.3), time_constant=7.0, sigma=0.05, seed=4).packed()
    for at in (E.CUR_V, E.CUR_MEAN, E.CUR_NEXT):
        np.testing.assert_array_equal(cur[at:at + 3], [0.1, -0.2, 0.3])
    np.testing.assert_array_equal(cur[E.CUR_VDOT:E.CUR_VDOT + 3], 0.0)
    assert cur[E.CUR_TAU] == 7.0 and cur[E.CUR_SIGMA] == 0.05
    np.testing.assert_array_equal(rng, E.seed_state(4))
    assert Current((0.1, 0, 0)).packed()[0][E.CUR_TAU] == 0.0
    for bad in (dict(sigma=(0.1,) * 7), dict(sigma=(-0.1,) + (0.0,) * 7),
                dict(bias=(0.0,) * 9)):
        with pytest.raises(ValueError, match="sensor noise"):
            SensorNoise(**bad)
    sn, rng = SensorNoise(bias=(1.0,) * 8, seed=2).with_seed(6).packed()
    np.testing.assert_array_equal(sn, list(DEFAULT_SENSOR_SIGMA) + [1.0] * 8)
    np.testing.assert_array_equal(rng, E.seed_state(6))
    assert PlantOptions(current_tau=5.0).current == (0.0, 0.0, 0.0)
    assert PlantOptions().current is None and PlantOptions().current_model() is None
    c = PlantOptions(current=(0.1, 0, 0), current_tau=3.0, current_sigma=0.02,
                     seed=9).current_model()
    assert c == Current((0.1, 0.0, 0.0), time_constant=3.0, sigma=0.02, seed=9)


@pytest.mark.parametrize("plant_name", ["simplified", "mujoco-4dof", "mujoco"])
def test_make_vehicle_plant_passes_everything_on(plant_name):
    params = dataclasses.replace(preset(BLUE).params, mass=14.0)
    dist = armftc.PaperDisturbance()
    opts = PlantOptions(vehicle=BLUE, actuators="thrusters", current=(0.1, 0.0, 0.0))
    plant, vehicle = make_vehicle_plant(plant_name, params, dt=2e-3, options=opts,
                                        disturbance=dist)
    assert plant.name == plant_name and plant.dt == 2e-3 and plant.disturbance is dist
    assert plant.params == params and vehicle.params == params
    assert plant.current == opts.current_model() and plant.thrusters.n == 8
    assert vehicle.path.name == ("bluerov2_heavy_4dof.xml" if plant_name == "mujoco-4dof"
                                 else "bluerov2_heavy.xml")
    if plant_name != "simplified":
        assert plant.model.body("auv").mass[0] == 14.0
    default, _ = make_vehicle_plant(plant_name, vehicle="paper")
    assert default.params == AUVParams() and default.thrusters is None
    assert default.current is None and default.dt == 1e-3
    with pytest.raises(ValueError, match="unknown plant"):
        make_vehicle_plant("mujoco-3dof")


def test_hold_options_are_checked_and_keep_the_capacity(vehicle):
    """The hold's gains must be finite and >= 0 (0 is no hold on that term); its 6-row
    allocation keeps the [X, Y, Z, N] capacity of the 4-row one."""
    th = Thrusters.from_vehicle(vehicle, hold=(0.0, 0.0))
    assert th.hold == (0.0, 0.0) and th.rows == (0, 1, 2, 3, 4, 5)
    np.testing.assert_allclose(th.capacity(), preset(BLUE).params.tau_max, rtol=1e-9)
    np.testing.assert_array_equal(th.packed[:5], [8, 0.1, 6, 0.0, 0.0])
    four = Thrusters.from_vehicle(vehicle)
    assert four.rows == (0, 1, 2, 5)
    np.testing.assert_array_equal(four.packed[:3], [8, 0.1, 4])
    assert four.names == tuple(f"t{i}" for i in range(1, 9)) and four.time_constant == 0.1
    for bad in ((-1.0, 1.0), (1.0, -1.0), (math.nan, 1.0), (1.0, math.inf)):
        with pytest.raises(ValueError, match="hold"):
            Thrusters.from_vehicle(vehicle, hold=bad)
