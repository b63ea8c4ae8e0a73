"""The lockstep engine and vector controllers (armftc.sim.vector, armftc.engine.lockstep).

The engine's promise is that each of N vehicles flies exactly what ``simulate`` flies under
the same commands. Two independent checks hold it to that: a NumPy PD over N vehicles
against the compiled PD (examples/pd_controller.py) flown alone by ``simulate``'s compiled
loop, and the built-in laws driven through the engine's law path (a zero correction)
against ``simulate`` with the same law, with thrusters, a current and sensor noise.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

import armftc
from armftc.controllers import make_controller
from armftc.controllers.vector import SingleVehicle
from armftc.errors import SimulationDivergedError
from armftc.sim.batch import BatchRun, simulate_batch
from armftc.sim.factory import PlantOptions, make_vehicle_plant
from armftc.sim.vector import Lockstep, VectorController, fly

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from examples.pd_controller import PD  # noqa: E402
from examples.vector_pd import VectorPD  # noqa: E402

FIELDS = ("t", "eta", "eta_dot", "eta_d", "eta_d_dot", "e", "tau_cmd", "tau_applied",
          "tau_disturbance", "nu", "position", "quat", "rpy")
WALL = ("wall_time_s", "wall_time_total_s", "realtime_factor")


def _same_rows(a, b):
    """Every recorded column of two results equal, bit for bit."""
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)


def _same(a, b):
    assert a.n == b.n
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(a, f)[:a.n], getattr(b, f)[:b.n], err_msg=f)
    assert a.telemetry.keys() == b.telemetry.keys()
    for k in a.telemetry:
        np.testing.assert_array_equal(a.telemetry[k][:a.n], b.telemetry[k][:b.n], err_msg=k)
    assert a.extras.keys() == b.extras.keys()
    for k in a.extras:
        np.testing.assert_array_equal(a.extras[k][:a.n], b.extras[k][:b.n], err_msg=k)
    ma = {k: v for k, v in a.metrics.items() if k not in WALL}
    mb = {k: v for k, v in b.metrics.items() if k not in WALL}
    assert ma.keys() == mb.keys()
    for k in ma:
        if isinstance(ma[k], str) or ma[k] is None:
            assert k == "controller" or ma[k] == mb[k], k
        else:
            np.testing.assert_array_equal(np.asarray(ma[k], dtype=float),
                                          np.asarray(mb[k], dtype=float), err_msg=k)


def _vehicles(n):
    """n different vehicles and starts: masses and drag scaled, the start moved."""
    base = armftc.AUVParams()
    out = []
    for i in range(n):
        f = 1.0 + 0.15 * (i - 1)
        p = dataclasses.replace(base, mass=base.mass * f,
                                linear_damping=tuple(v * (2.0 - f) for v in
                                                     base.linear_damping))
        out.append((p, (0.1 * i, 1.0 - 0.2 * i, 0.05 * i, 0.1 * i)))
    return out


#: a start that moves every velocity column (the 6-DOF plant's roll and pitch rates too)
NU0 = {"mujoco": (0.3, -0.2, 0.1, 0.2, -0.3, 0.2)}
NU0_4DOF = (0.3, -0.2, 0.1, 0.2)
NOISE_SIGMA = (0.02,) * 4 + (0.01,) * 4


def _started_plants(plant, n, nu0=None):
    """Plants of the first n of :func:`_vehicles`, each reset to its start."""
    out = []
    for p, eta0 in _vehicles(n):
        out.append(armftc.make_plant(plant, p))
        out[-1].reset(eta=eta0, nu=nu0)
    return out


@pytest.mark.parametrize("plant", ["simplified", "mujoco-4dof", "mujoco"])
@pytest.mark.parametrize("threads", [1, 2])
def test_numpy_pd_in_lockstep_flies_the_compiled_pd_bit_for_bit(plant, threads):
    """Three vehicles of different masses, drag and starts under the paper's disturbance:
    each one's rows, telemetry and metrics equal those of the compiled PD flown alone by
    simulate's compiled loop. A wrong column of the read-out, a command handed to the wrong
    vehicle, a clock off by one period or a statistic fed the wrong s fails it."""
    runs = [BatchRun(None, params=p, eta0=eta0, disturbance=armftc.PaperDisturbance())
            for p, eta0 in _vehicles(3)]
    pd = VectorPD()
    for r in runs:
        r.controller = pd
    batch = simulate_batch(plant, runs, 0.6, threads=threads,
                           run=armftc.RunOptions(decimation=3))
    assert batch.errors == [None] * 3
    for r, got in zip(runs, batch.results):
        alone = armftc.make_plant(plant, r.params)
        want = armftc.simulate(alone, PD(), armftc.Helix(), 0.6,
                               disturbance=armftc.PaperDisturbance(), eta0=r.eta0,
                               run=armftc.RunOptions(decimation=3))
        _same(got, want)
        assert got.controller == "vector-pd"
    # the vehicles differ, so a command or a read-out handed to the wrong one would show
    assert not np.array_equal(batch.results[0].eta, batch.results[1].eta)


@pytest.mark.parametrize("law", ["armftc", "known", "rise"])
def test_the_law_path_with_no_correction_is_simulate_with_the_law(law):
    """The BlueROV2 Heavy on its thrusters, in a Gauss-Markov current, with sensor noise:
    the engine running each vehicle's compiled law (the residual path, correction zero)
    equals simulate with that law, rows, telemetry (the law's), extras and metrics."""
    from armftc.model.environment import SensorNoise
    opts = PlantOptions(vehicle="bluerov2-heavy", actuators="thrusters",
                        current=(0.2, -0.1, 0.0), current_tau=5.0, current_sigma=0.05,
                        seed=3)
    noise = [SensorNoise(sigma=NOISE_SIGMA, seed=s) for s in (7, 8)]
    ref = armftc.vehicles.presets.preset("bluerov2-heavy").helix
    plants, laws = [], []
    for _ in range(2):
        p, _v = make_vehicle_plant("mujoco", options=opts)
        p.reset(eta=ref(0.0).eta)
        plants.append(p)
        laws.append(make_controller(law, p.params))
    engine = Lockstep(plants, [ref, ref], 0.5, laws=laws, sensor_noise=noise, threads=2)
    got = fly(engine)
    for i in range(2):
        alone, _v = make_vehicle_plant("mujoco", options=opts)
        want = armftc.simulate(alone, make_controller(law, alone.params), ref, 0.5,
                               sensor_noise=noise[i])
        _same(got[i], want)
        assert "seen_eta" in got[i].extras and "thrust" in got[i].extras


class _NanAfter(VectorController):
    """A PD whose command of vehicle ``bad`` turns NaN at t >= t_nan."""

    name = "nan-after"

    def __init__(self, bad, t_nan):
        self.pd, self.bad, self.t_nan = VectorPD(), bad, t_nan

    def __call__(self, t, states, references):
        tau = self.pd(t, states, references)
        if t >= self.t_nan:
            tau[self.bad] = np.nan
        return tau


def test_a_vehicle_that_diverges_stops_alone_and_the_others_go_on():
    """Vehicle 1's command turns NaN at t = 0.2 s: it stops there with the error simulate
    raises for a non-finite command, its rows up to that step kept; vehicles 0 and 2 fly
    the whole run, equal to their runs alone."""
    runs = [BatchRun(None, params=p, eta0=eta0) for p, eta0 in _vehicles(3)]
    c = _NanAfter(1, 0.2)
    for r in runs:
        r.controller = c
    batch = simulate_batch("mujoco", runs, 0.5, threads=2)
    assert batch.failed() == [1]
    err = batch.errors[1]
    assert isinstance(err, SimulationDivergedError) and "non-finite command" in str(err)
    assert batch.results[1].n == 200 and batch.results[1].online["steps"] == 200
    assert batch.results[1].error.startswith("SimulationDivergedError")
    for i in (0, 2):
        alone = armftc.make_plant("mujoco", runs[i].params)
        want = armftc.simulate(alone, PD(), armftc.Helix(), 0.5,
                               eta0=runs[i].eta0)
        got = batch.results[i]
        _same_rows(got, want)
    # and the stopped vehicle's rows are those of the same run before it failed
    alone = armftc.make_plant("mujoco", runs[1].params)
    want = armftc.simulate(alone, PD(), armftc.Helix(), 0.5, eta0=runs[1].eta0)
    np.testing.assert_array_equal(batch.results[1].eta[:200], want.eta[:200])


def test_a_vector_controller_alone_is_the_same_vehicle_as_in_the_batch():
    """simulate with a vector controller (one vehicle through the Python loop) equals that
    vehicle's run in the lockstep engine, and the engine's attitude and 6-DOF velocity
    columns are the plant's own read-outs."""
    seen = {}

    class Probe(VectorPD):
        def __call__(self, t, states, references):
            if t == 0.0:         # the batch's probe only: the one flown alone is another
                seen["rpy"], seen["nu6"] = states.rpy.copy(), states.nu6.copy()
            return super().__call__(t, states, references)

    p, eta0 = _vehicles(2)[1]
    nu0 = (0.3, -0.2, 0.1, 0.05, -0.04, 0.2)
    batch = simulate_batch("mujoco", [BatchRun(Probe(), params=p, eta0=eta0, nu0=nu0)], 0.3)
    plant = armftc.make_plant("mujoco", p)
    alone = armftc.simulate(plant, VectorPD(), armftc.Helix(), 0.3, eta0=eta0, nu0=nu0)
    _same(batch.results[0], alone)
    plant.reset(eta=eta0, nu=nu0)
    np.testing.assert_allclose(seen["nu6"][0], nu0, atol=1e-12)
    np.testing.assert_array_equal(seen["rpy"][0], plant.rpy)


@pytest.mark.parametrize("plant", ["simplified", "mujoco-4dof", "mujoco"])
def test_the_read_out_holds_the_true_state_of_each_step_beside_what_is_seen(plant):
    """With sensor noise on, each control step's row of the engine's read-out holds that
    vehicle's true pose, pose rate, 4-DOF velocity J(psi)^-1 eta_dot, roll-pitch-yaw and
    6-DOF body velocity (p = q = 0 on the 4-DOF plants): the result's rows at that step. The seen
    columns are the noisy ones and differ. A true column copied from the wrong slot (the
    attitude written over the velocity, a velocity read backwards) fails it; the vehicle is
    started rolling and pitching so that every column moves."""
    from armftc.engine import lockstep as LS
    from armftc.model.environment import SensorNoise

    plants = _started_plants(plant, 2, NU0.get(plant, NU0_4DOF))
    noise = [SensorNoise(sigma=NOISE_SIGMA, seed=s) for s in (7, 8)]
    engine = Lockstep(plants, [armftc.Helix()] * 2, 0.2, sensor_noise=noise)
    rows = []

    class Probe(VectorPD):
        def __call__(self, t, states, references):
            rows.append((engine.obs.copy(), states.eta.copy()))
            return super().__call__(t, states, references)

    results = fly(engine, Probe())
    assert len(rows) == results[0].n == 200
    for i, r in enumerate(results):
        nu6 = r.nu if r.nu.shape[1] == 6 else np.insert(r.nu, [3, 3], 0.0, axis=1)
        for k, (o, seen) in enumerate(rows):
            got = o[i]
            np.testing.assert_array_equal(got[LS.O_ETA:LS.O_ETA + 4], r.eta[k])
            np.testing.assert_array_equal(got[LS.O_ETA_DOT:LS.O_ETA_DOT + 4], r.eta_dot[k])
            # the 4-DOF velocity is J(psi)^-1 eta_dot (the body velocity where roll and
            # pitch are zero), here from the result's rows: round-off apart
            (xd, yd, zd, rd), psi = r.eta_dot[k], r.eta[k, 3]
            nu4 = (np.cos(psi) * xd + np.sin(psi) * yd, np.cos(psi) * yd - np.sin(psi) * xd,
                   zd, rd)
            np.testing.assert_allclose(got[LS.O_NU4:LS.O_NU4 + 4], nu4, rtol=0, atol=1e-12)
            np.testing.assert_array_equal(got[LS.O_RPY:LS.O_RPY + 3], r.rpy[k])
            np.testing.assert_allclose(got[LS.O_NU6:LS.O_NU6 + 6], nu6[k], rtol=0, atol=1e-12)
            np.testing.assert_array_equal(got[LS.O_SEEN_ETA:LS.O_SEEN_ETA + 4], seen[i])
            assert np.all(seen[i] != r.eta[k])
        if plant == "mujoco":     # roll, pitch and their rates moved
            assert np.all(np.abs(r.rpy[-1, :2]) > 0.01) and np.all(r.nu[-1, 3:5] != 0)


def test_a_batch_mixes_vector_and_per_vehicle_controllers():
    """Runs 0 and 2 share a vector PD, run 3 has its own, run 1 is ARM-FTC: each result is
    that run alone, in the order of the runs."""
    pd, other = VectorPD(), VectorPD(kp=60.0)
    vehicles = _vehicles(4)
    ctl = [pd, make_controller("armftc"), pd, other]
    runs = [BatchRun(c, params=p, eta0=e) for c, (p, e) in zip(ctl, vehicles)]
    batch = simulate_batch("mujoco", runs, 0.3, threads=2)
    assert batch.errors == [None] * 4
    solo = [PD(), make_controller("armftc"), PD(), PD(kp=60.0)]
    for r, c, got in zip(runs, solo, batch.results):
        want = armftc.simulate(armftc.make_plant("mujoco", r.params), c, armftc.Helix(), 0.3,
                               eta0=r.eta0)
        _same_rows(got, want)
    assert batch.control_steps == 4 * 300


def test_bad_vector_input_is_a_value_error():

    class Wrong(VectorController):
        def __call__(self, t, states, references):
            return np.zeros((len(states.eta), 3))

    with pytest.raises(ValueError, match=r"returned shape \(2, 3\); expected \(2, 4\)"):
        w = Wrong()
        simulate_batch("simplified", [BatchRun(w), BatchRun(w)], 0.1)
    p = armftc.make_plant("simplified")
    with pytest.raises(ValueError, match="window"):
        Lockstep([p], [armftc.Helix()], 1.0, run=armftc.RunOptions(window=10))
    with pytest.raises(ValueError, match="references: expected 1"):
        Lockstep([p], [armftc.Helix()] * 2, 1.0)
    engine = Lockstep([p], [armftc.Helix()], 1.0)
    with pytest.raises(ValueError, match="call observe"):
        engine.advance(np.zeros((1, 4)))
    engine.observe()
    with pytest.raises(ValueError, match=r"tau: expected shape \(1, 4\)"):
        engine.advance(np.zeros(4))
    # a hold of no period, or of part of one, is refused before any kernel runs (the
    # law-holding kernel would report the vehicle stopped with a status it never had)
    q = armftc.make_plant("simplified")
    with_law = Lockstep([q], [armftc.Helix()], 1.0, laws=[make_controller("known", q.params)])
    try:
        with_law.start()
        for n in (0, -1, 1.5, True):
            with pytest.raises(ValueError, match="n: expected a whole number of control "
                                                 "periods >= 1"):
                with_law.hold(np.zeros((1, 4)), n)
        assert with_law.active.all() and with_law.ks[0] == 0
        with_law.hold(np.zeros((1, 4)), 2)
        assert with_law.active.all() and with_law.ks[0] == 2
    finally:
        with_law.close()


def test_a_campaign_of_a_vector_controller_gives_the_rows_of_the_compiled_one():
    """A campaign of examples/vector_pd.py (its runs flown together in the lockstep engine)
    gives the same metrics, run by run, as the same campaign of the compiled PD: the
    campaign builds one controller per run, and the batch must still give each drawn
    vehicle its own parameters and its own result."""
    import json

    from armftc.campaign.run import run_chunk
    from armftc.campaign.spec import CampaignSpec

    def spec(controller):
        return CampaignSpec.from_dict({
            "draws": 4, "duration": 0.4, "seed": 5,
            "grid": {"plant": ["mujoco"], "controller": [controller]},
            "uncertainty": {"mass": {"relative": 0.2},
                            "linear_damping": {"relative": 0.2}}})

    vec = run_chunk(spec(f"{ROOT / 'examples' / 'vector_pd.py'}:VectorPD"), range(4),
                    threads=2)
    pd = run_chunk(spec(f"{ROOT / 'examples' / 'pd_controller.py'}:PD"), range(4))
    for a, b in zip(vec, pd):
        ma, mb = json.loads(a["metrics_json"]), json.loads(b["metrics_json"])
        ma.pop("controller"), mb.pop("controller")
        assert ma == mb and a["outcome"] == b["outcome"]
    assert len({r["metrics_json"] for r in vec}) == 4          # four different vehicles


class _Nudge(VectorController):
    """Corrects the known variant by a damping term on the roll and pitch it sees (the
    kind of thing a residual policy learns), from the true attitude columns."""

    name = "nudge"
    residual = "known"

    def __call__(self, t, states, references):
        out = np.zeros((states.eta.shape[0], 4))
        out[:, 0] = -20.0 * states.nu6[:, 4]       # surge against the pitch rate
        out[:, 1] = 20.0 * states.nu6[:, 3]        # sway against the roll rate
        out[:, 3] = -5.0 * states.rpy[:, 0]
        return out


def test_a_residual_controller_in_lockstep_and_alone_agree_and_correct_the_law():
    """A residual vector controller on the known variant: its batch (the engine's law
    path) equals each vehicle alone (the Python loop, the law called from Python), rows,
    the law's telemetry and metrics; and the correction changed the flight."""
    vehicles = _vehicles(2)
    c = _Nudge()
    runs = [BatchRun(c, params=p, eta0=e) for p, e in vehicles]
    batch = simulate_batch("mujoco", runs, 0.4, threads=2)
    assert batch.errors == [None, None]
    for r, got in zip(runs, batch.results):
        alone = armftc.simulate(armftc.make_plant("mujoco", r.params), _Nudge(),
                                armftc.Helix(), 0.4, eta0=r.eta0)
        _same(got, alone)
        assert set(got.telemetry) == {"s", "phi_hat", "integral"}
        plain = armftc.simulate(armftc.make_plant("mujoco", r.params),
                                make_controller("known"), armftc.Helix(), 0.4, eta0=r.eta0)
        assert not np.array_equal(plain.tau_cmd, got.tau_cmd)


def test_a_torch_policy_with_a_zero_last_layer_flies_the_known_variant():
    """examples/torch_policy.py: the MLP's zero last layer gives a zero correction, so a
    batch of it flies the known variant exactly; with weights it does not."""
    torch = pytest.importorskip("torch")
    pytest.importorskip("gymnasium")
    from examples.torch_policy import TorchPolicy, mlp
    vehicles = _vehicles(2)
    pol = TorchPolicy()
    batch = simulate_batch("mujoco", [BatchRun(pol, params=p, eta0=e) for p, e in vehicles],
                           0.3)
    for (p, e), got in zip(vehicles, batch.results):
        want = armftc.simulate(armftc.make_plant("mujoco", p), make_controller("known"),
                               armftc.Helix(), 0.3, eta0=e)
        _same_rows(got, want)
    torch.manual_seed(0)
    net = mlp()
    torch.nn.init.normal_(net[-1].weight, std=0.5)
    moved = simulate_batch("mujoco", [BatchRun(TorchPolicy(net), params=vehicles[0][0],
                                               eta0=vehicles[0][1])], 0.3)
    assert not np.array_equal(moved.results[0].tau_cmd, batch.results[0].tau_cmd)


def test_the_residual_laws_are_the_built_in_controllers():
    from armftc.controllers import CONTROLLERS
    from armftc.controllers.vector import RESIDUAL_LAWS
    assert RESIDUAL_LAWS == CONTROLLERS


@pytest.mark.parametrize("options", [PlantOptions(), PlantOptions(
    vehicle="bluerov2-heavy", actuators="thrusters", hold=(8.0, 2.0), current=(0.2, 0.0, 0.0))])
def test_a_packed_vehicle_is_its_bundle_leaf_by_leaf(options):
    """The kernels rebuild each vehicle from its row of the tables (armftc.engine.packed);
    the rebuilt bundle must be the bundle: every array the same memory (address, shape,
    strides, dtype: MuJoCo's strided warning counters too), every number the same value and
    type. A leaf out of order, a wrong slot or a stride dropped shows here by its path."""
    import numba as nb

    from armftc.engine import packed

    @nb.njit
    def probe(tabs, i):
        return packed.vehicle(tabs, i)

    plants = [make_vehicle_plant("mujoco", options=options)[0] for _ in range(2)]
    for p in plants:
        p.reset(eta=armftc.Helix()(0.0).eta)
    engine = Lockstep(plants, [armftc.Helix()] * 2, 0.1, laws=[make_controller("rise"),
                                                                make_controller("rise")])
    try:
        for i in range(2):
            want = packed.leaves(engine._bundles[i])
            got = packed.leaves(probe(engine._vs, i))
            assert len(got) == len(want) == packed.N_ARRAYS + packed.N_INTS + packed.N_FLOATS
            for j, (g, w) in enumerate(zip(got, want)):
                if isinstance(w, np.ndarray):
                    assert (g.__array_interface__["data"][0], g.shape, g.strides, g.dtype) == (
                        w.__array_interface__["data"][0], w.shape, w.strides, w.dtype), j
                else:
                    assert type(g) is type(w) and g == w, (j, g, w)
    finally:
        engine.close()


def test_a_bundle_of_another_make_is_refused():
    from armftc.engine import packed
    plant = make_vehicle_plant("mujoco")[0]
    engine = Lockstep([plant], [armftc.Helix()], 0.1)
    try:
        b = engine._bundles[0]
        tabs = packed.tables(1)
        bad = b._replace(out=b.out._replace(buf=np.zeros(96, dtype=np.float32)))
        with pytest.raises(ValueError, match="array 62 is float32 1-D, expected float64"):
            packed.pack(bad, tabs, 0)
        bad = b._replace(out=b.out._replace(acc=np.zeros(54)[::2]))
        with pytest.raises(ValueError, match="array 61 is not contiguous"):
            packed.pack(bad, tabs, 0)
        bad = b._replace(out=b.out._replace(row0=0.5))
        with pytest.raises(ValueError, match="vehicle bundle: 63 arrays, 15 integers and 6 "
                                             "floats, expected 63, 16 and 5"):
            packed.pack(bad, tabs, 0)
    finally:
        engine.close()


def test_rewriting_a_packed_vehicles_ends_is_packing_it_anew():
    """simulate packs its vehicle once and, for each later span of control steps, rewrites
    only the Span and the Outputs (packed.pack_ends): the tables must then be what packing
    the whole new bundle writes, every slot (a Span or Outputs leaf written to the wrong
    slot, or one left stale, differs here), and a wrong array is still refused."""
    from armftc.engine import packed
    plant = make_vehicle_plant("mujoco")[0]
    engine = Lockstep([plant], [armftc.Helix()], 0.1)
    try:
        b = engine._bundles[0]
        span = b.span._replace(k0=7, k1=19, n_rows=40, decimation=3, t0=0.25, control_dt=0.002,
                               substeps=2, dt=0.001, steps=np.zeros(1, dtype=np.int64))
        out = b.out._replace(c_ext=b.out.c_ext.copy(), reach_threshold=0.375,
                             capsize_rad=1.25, rows=np.zeros((14, b.out.rows.shape[1])),
                             row0=5, acc=b.out.acc.copy(), buf=b.out.buf.copy())
        moved = b._replace(span=span, out=out)
        rewritten, anew = packed.tables(1), packed.tables(1)
        packed.pack(b, rewritten, 0)
        packed.pack_ends(span, out, rewritten, 0)
        packed.pack(moved, anew, 0)
        for got, want in zip(rewritten, anew):
            np.testing.assert_array_equal(got, want)
        assert not all(np.array_equal(x, y) for x, y in zip(anew, _packed(b)))
        with pytest.raises(ValueError, match="array 62 is float32 1-D, expected float64"):
            packed.pack_ends(span, out._replace(buf=np.zeros(96, dtype=np.float32)),
                             rewritten, 0)
    finally:
        engine.close()


def _packed(bundle):
    from armftc.engine import packed
    tabs = packed.tables(1)
    packed.pack(bundle, tabs, 0)
    return tabs


def test_the_observation_is_its_documented_layout():
    """The task's observation (docs/rl.md, OBS_NAMES) of three vehicles, each column built
    here from its definition: the position error and the reference's velocity and
    acceleration rotated into the yaw frame by R(psi)^T, the yaw error wrapped into
    [-pi, pi), the body velocity [u v w] and r from what is seen, p, q, roll and pitch
    from the true attitude and 6-DOF velocity. A column from the wrong input, a rotation
    the wrong way, a missing wrap or a float64 result fails it."""
    from armftc.controllers.vector import OBS_NAMES, VectorState, observation
    from armftc.model.references import ReferenceSample

    rng = np.random.default_rng(3)
    n = 3
    eta = rng.normal(size=(n, 4))
    eta[:, 3] = (0.3, 2.0, -2.9)
    st = VectorState(eta, rng.normal(size=(n, 4)), rng.normal(size=(n, 4)),
                     rng.normal(size=(n, 3)), rng.normal(size=(n, 6)))
    ref_eta = rng.normal(size=(n, 4))
    ref_eta[:, 3] = eta[:, 3] + (0.5, 3.5, -4.0)    # yaw errors inside and beyond +-pi
    refs = ReferenceSample(ref_eta, rng.normal(size=(n, 4)), rng.normal(size=(n, 4)))
    got = observation(st, refs)
    assert got.dtype == np.float32 and got.shape == (n, len(OBS_NAMES))
    col = {name: got[:, j] for j, name in enumerate(OBS_NAMES)}
    for i in range(n):
        c, s = np.cos(eta[i, 3]), np.sin(eta[i, 3])
        RT = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])   # world -> yaw frame
        want = {}
        want["e_x"], want["e_y"], want["e_z"] = RT @ (ref_eta[i, :3] - eta[i, :3])
        want["e_yaw"] = (0.5, 3.5 - 2 * np.pi, -4.0 + 2 * np.pi)[i]
        want["u"], want["v"], want["w"] = st.nu[i, :3]
        want["p"], want["q"] = st.nu6[i, 3:5]
        want["r"] = st.nu[i, 3]
        want["roll"], want["pitch"] = st.rpy[i, :2]
        want["ref_vx"], want["ref_vy"], want["ref_vz"] = RT @ refs.eta_dot[i, :3]
        want["ref_yaw_rate"] = refs.eta_dot[i, 3]
        want["ref_ax"], want["ref_ay"], want["ref_az"] = RT @ refs.eta_ddot[i, :3]
        want["ref_yaw_acc"] = refs.eta_ddot[i, 3]
        assert want.keys() == set(OBS_NAMES)
        for name, w in want.items():
            np.testing.assert_allclose(col[name][i], w, rtol=2e-7, atol=1e-6, err_msg=name)


class _Probe(VectorController):
    """Records what it is handed (the clock, every state and reference array, the reset
    masks) and flies a command that depends on all of it; its telemetry exists only after
    its first call (as a controller's that keeps its last output)."""

    name = "probe"
    telemetry_widths = {"last": 2}

    def __init__(self):
        self.calls, self.masks, self._last = [], [], None

    def reset(self, mask):
        self.masks.append(mask.copy())

    def __call__(self, t, states, references):
        self.calls.append((t, *(np.array(a) for a in states),
                           *(np.array(a) for a in references)))
        e = references.eta - states.eta
        out = 20.0 * e + 5.0 * (references.eta_dot - states.eta_dot) - 3.0 * states.nu
        out[:, 0] -= 10.0 * states.nu6[:, 4] + 2.0 * states.rpy[:, 1]
        out[:, 1] += 10.0 * states.nu6[:, 3] + 2.0 * states.rpy[:, 0]
        out[:, 2] += 0.5 * np.sin(t) + references.eta_ddot[:, 2]
        self._last = out[:, :2].copy()
        return out

    def telemetry(self):
        return {"last": self._last}


@pytest.mark.parametrize("plant", ["simplified", "mujoco-4dof", "mujoco"])
def test_a_vector_controller_is_handed_the_same_arrays_alone_as_in_lockstep(plant):
    """One vehicle with sensor noise, flown by a probe through the lockstep engine and
    alone through the Python loop (the vector controller as a single run's controller):
    at every control step it is handed the same clock and the same (1, ...) float64
    arrays (the 6-DOF velocity to round-off: the plant's read-out against the kernel's),
    p = q = 0 on the 4-DOF plants, reset masks of one True; the same rows, the probe's
    telemetry, and its name in the result. A state field left out or built from the
    wrong component (the 4-DOF plants' [u v w 0 0 r]), the clock not passed on or the
    telemetry asked of a controller before its first call fails it."""
    from armftc.model.environment import SensorNoise

    p, eta0 = _vehicles(2)[1]
    noise = SensorNoise(sigma=NOISE_SIGMA, seed=4)
    nu0 = NU0.get(plant, NU0_4DOF)
    batch_probe, alone_probe = _Probe(), _Probe()
    batch = simulate_batch(plant, [BatchRun(batch_probe, params=p, eta0=eta0, nu0=nu0,
                                            sensor_noise=noise)], 0.2)
    assert batch.errors == [None]
    alone = armftc.simulate(armftc.make_plant(plant, p), alone_probe, armftc.Helix(), 0.2,
                            eta0=eta0, nu0=nu0, sensor_noise=noise)
    _same(batch.results[0], alone)
    assert alone.controller == batch.results[0].controller == "probe"
    assert np.any(alone.telemetry["last"] != 0.0)
    a, b = batch_probe.calls, alone_probe.calls
    assert len(a) == len(b) == 200
    for k, (x, y) in enumerate(zip(a, b)):
        assert x[0] == y[0] == pytest.approx(1e-3 * k, abs=1e-12)
        for j, (u, v) in enumerate(zip(x[1:], y[1:]), start=1):
            assert u.dtype == v.dtype == np.float64 and u.shape == v.shape and u.shape[0] == 1
            if j == 5:                                            # nu6
                np.testing.assert_allclose(u, v, rtol=0, atol=1e-12, err_msg=f"{k}")
                if plant != "mujoco":
                    assert np.all(v[0, 3:5] == 0.0) and np.all(v[0, [0, 1, 2, 5]] != 0.0)
            else:
                np.testing.assert_array_equal(u, v, err_msg=f"step {k}, field {j}")
    for m in batch_probe.masks + alone_probe.masks:
        assert m.dtype == np.bool_ and m.shape == (1,) and m.all()
    assert alone_probe.masks
    fresh = SingleVehicle(_Probe(), armftc.make_plant(plant, p))    # not called, not reset
    assert {k: list(v) for k, v in fresh.telemetry().items()} == {"last": [0.0, 0.0]}
    # a reference of the user's in integers: the controller is still handed float64
    from armftc.model.references import ReferenceSample
    ints = _Probe()
    armftc.simulate(armftc.make_plant(plant, p), ints,
                    lambda t: ReferenceSample(np.array([1, 2, -3, 0]), np.zeros(4, int),
                                              np.zeros(4, int)), 0.005)
    assert all(a.dtype == np.float64 for call in ints.calls for a in call[6:])


class _ZeroResidual(VectorController):
    name = "zero"
    residual = "known"

    def __init__(self, params=None):
        self.params = params

    def __call__(self, t, states, references):
        return np.zeros((states.eta.shape[0], 4))


def test_a_residual_law_is_designed_on_the_controllers_params():
    """A residual controller whose params are not the paper's: a zero correction flies
    the known variant designed on those params, alone and in a batch, not the paper's."""
    from armftc.controllers import KnownParameterFTC
    p, eta0 = _vehicles(3)[2]
    plant = armftc.make_plant("mujoco", p)
    want = armftc.simulate(plant, KnownParameterFTC(p), armftc.Helix(), 0.3, eta0=eta0)
    paper = armftc.simulate(plant, KnownParameterFTC(), armftc.Helix(), 0.3, eta0=eta0)
    assert not np.array_equal(want.tau_cmd, paper.tau_cmd)
    alone = armftc.simulate(plant, _ZeroResidual(p), armftc.Helix(), 0.3, eta0=eta0)
    got = simulate_batch("mujoco", [BatchRun(_ZeroResidual(p), params=p, eta0=eta0)],
                         0.3).results[0]
    for r in (alone, got):
        for f in ("eta", "tau_cmd", "nu"):
            np.testing.assert_array_equal(getattr(r, f), getattr(want, f), err_msg=f)


@pytest.mark.parametrize("plant", ["simplified", "mujoco"])
def test_observe_then_advance_flies_what_hold_flies(plant):
    """The engine's two documented paths, observe() then advance(tau) per period and the
    fused hold(u) that fly() uses, give the same rows under the same vector PD: a command
    written to the wrong slots of the advance path fails it."""
    def engine():
        return Lockstep(_started_plants(plant, 2), [armftc.Helix()] * 2, 0.2)

    want = fly(engine(), VectorPD())
    eng, pd = engine(), VectorPD()
    pd.reset(np.ones(2, dtype=bool))
    while not eng.done:
        states, refs = eng.observe()
        eng.advance(pd(eng.t, states, refs))
    got = eng.results()
    for a, b in zip(got, want):
        _same_rows(a, b)
    assert not np.array_equal(got[0].eta, got[1].eta)


@pytest.mark.parametrize("law", ["armftc", "rise"])
def test_observe_with_laws_hands_each_laws_command_that_advance_then_flies(law):
    """The engine's documented residual path by hand: with laws, observe() puts each
    vehicle's law command in ``tau0``, and advance(tau0) flies it; the rows equal fly()'s
    with the same laws and no correction (the fused hold). Two vehicles of different
    masses and starts, each law designed on its own: a law handed the wrong reference or
    its derivatives, or a command copied out short, fails it."""
    def engine():
        plants = _started_plants("mujoco", 2)
        return Lockstep(plants, [armftc.Helix()] * 2, 0.2,
                        laws=[make_controller(law, p.params) for p in plants])

    want = fly(engine())
    eng = engine()
    eng.start()
    while not eng.done:
        eng.observe()
        eng.advance(eng.tau0.copy())
    got = eng.results()
    for a, b in zip(got, want):
        _same_rows(a, b)
    # the laws act, and differently on the two vehicles
    assert np.any(got[0].tau_cmd != 0.0)
    assert not np.array_equal(got[0].tau_cmd, got[1].tau_cmd)
