"""Thruster faults (armftc.vehicles.faults): what a faulted thruster delivers, read from
MuJoCo's own actuator forces and from the 4-DOF model's thrust; the fault-aware allocation
against brute force; a fault that never begins changes nothing; both loops agree."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import armftc
from armftc.engine import effects as E
from armftc.sim.factory import PlantOptions, make_vehicle_plant
from armftc.vehicles.faults import ThrusterFault, parse_fault

BLUE = "bluerov2-heavy"
TAU = np.array([30.0, 10.0, -15.0, 4.0])       # every thruster pushes


def _plant(name="mujoco", faults=(), aware=False):
    return make_vehicle_plant(name, options=PlantOptions(vehicle=BLUE, actuators="thrusters",
                                                         faults=faults,
                                                         fault_aware=aware))[0]


def _forces(plant, steps):
    """Per step: the thrust state before it and MuJoCo's actuator forces during it."""
    acts, forces = [], []
    for _ in range(steps):
        acts.append(plant.data.act.copy())
        plant.step(TAU)
        forces.append(plant.data.actuator_force.copy())
    return np.array(acts), np.array(forces)


@pytest.mark.parametrize("name", ["mujoco", "mujoco-4dof"])
def test_a_failed_thruster_delivers_nothing_from_its_onset_in_mujocos_forces(name):
    healthy = _plant(name)
    faulted = _plant(name, ["t2=failure@0.2"])
    _, f0 = _forces(healthy, 400)
    _, f1 = _forces(faulted, 400)
    onset = 200                                  # the step from t = 0.2 s
    np.testing.assert_array_equal(f1[:onset], f0[:onset])   # the same bits until then
    assert np.all(f1[onset:, 1] == 0.0)
    assert np.all(np.abs(f0[onset:, 1]) > 1.0)
    assert np.all(np.abs(f1[onset:, [0, 2, 3]]) > 1.0)      # the others still push


@pytest.mark.parametrize("name", ["mujoco", "simplified"])
def test_a_fault_from_the_start_acts_from_the_first_step_on_every_thruster(name):
    """Each thruster in turn failed from t = 0 delivers nothing from the first step on, the
    others their lagging thrusts, and again after reset() (the kernels keep the active
    faults as a bit mask, thruster i's bit 2^i: a mask reset to any value but 0 would let
    one thruster's fault from the start go unapplied)."""
    n = _plant(name).thrusters.n
    for i in range(n):
        plant = _plant(name, [f"t{i + 1}=failure@0"])
        for _ in range(2):
            for _ in range(5):
                plant.step(TAU)
                thrust = plant.thrust
                assert thrust[i] == 0.0, (i, thrust)
                assert np.all(np.abs(np.delete(thrust, i)) > 0.0), (i, thrust)
            plant.reset()


@pytest.mark.parametrize("text, law", [
    ("t3=loss:0.4@0.1-0.3", lambda a: 0.4 * a),
    ("t3=stuck:12.5@0.1-0.3", lambda a: np.full_like(a, 12.5)),
    ("t3=bias:-3@0.1-0.3", lambda a: a + -3.0),
    ("t3=bias:1@0.1-0.3", lambda a: a + 1.0),          # a unit bias is a bias too
])
def test_each_fault_kind_is_what_mujoco_applies_and_ends_on_time(text, law):
    plant = _plant("mujoco", [text])
    acts, forces = _forces(plant, 400)
    on = slice(100, 300)
    np.testing.assert_array_equal(forces[on, 2], law(acts[on, 2]))
    np.testing.assert_array_equal(forces[:100, 2], acts[:100, 2])    # healthy before
    np.testing.assert_array_equal(forces[300:, 2], acts[300:, 2])    # and after its end
    # the other thrusters are healthy throughout
    np.testing.assert_array_equal(forces[:, [0, 1, 3, 4, 5, 6, 7]],
                                  acts[:, [0, 1, 3, 4, 5, 6, 7]])


def test_a_thruster_stuck_at_either_limit_is_held_there_and_beyond_it_refused():
    """The stuck thrust may be anywhere in the thruster's range, its ends included: stuck
    at lo or at hi it flies and MuJoCo applies exactly that; a hair beyond either end is
    refused (a range check made strict at one end would refuse a limit)."""
    th = _plant("mujoco").thrusters
    lo, hi = float(th.lo[2]), float(th.hi[2])
    for v in (lo, hi):
        acts, forces = _forces(_plant("mujoco", [f"t3=stuck:{v!r}@0.1-0.3"]), 400)
        np.testing.assert_array_equal(forces[100:300, 2], np.full(200, v))
        np.testing.assert_array_equal(forces[:100, 2], acts[:100, 2])
    for v in (float(np.nextafter(lo, -np.inf)), float(np.nextafter(hi, np.inf))):
        with pytest.raises(ValueError, match="within the thruster's limits"):
            _plant("mujoco", [f"t3=stuck:{v!r}@0.1-0.3"])


def test_the_4dof_model_feels_the_delivered_thrust():
    """On the simplified plant the fault is the kernel's: the wrench that moves the vehicle
    is B (g act + b), and the thrust it reports is g act + b."""
    plant = _plant("simplified", ["t1=failure@0.05", "t6=bias:4@0.0"])
    for _ in range(100):
        act, t = plant._fx.act.copy(), plant.t
        plant.step(TAU)
        delivered = act.copy()
        if t >= 0.05:
            delivered[0] = 0.0
        delivered[5] += 4.0
        np.testing.assert_allclose(plant.wrench_achieved, plant.thrusters.wrench(delivered),
                                   rtol=0, atol=1e-12)
    assert plant.thrust[0] == 0.0
    np.testing.assert_array_equal(plant.thrust[5], plant._fx.act[5] + 4.0)


# ----------------------------------------------------------------------------- allocation
class _MinNorm:
    """The minimum-norm thrust for B u = c within the box, by brute force over which
    thrusters sit at a bound (the pattern enumeration of tests/test_allocation.py)."""

    def __init__(self, B, lo, hi):
        n = B.shape[1]
        self.B, self.lo, self.hi = B, lo, hi
        pat = np.array(list(itertools.product(range(3), repeat=n)))
        self.fix = np.where(pat == 0, lo, np.where(pat == 2, hi, 0.0))
        self.P = np.linalg.pinv(B[None, :, :] * (pat == 1)[:, None, :], rcond=1e-10)

    def __call__(self, c):
        u = self.fix + np.einsum("pnm,pm->pn", self.P, c - self.fix @ self.B.T)
        tol = 1e-9 * (1.0 + np.max(np.abs(c)))
        ok = (np.max(np.abs(u @ self.B.T - c), axis=1) <= tol) \
            & np.all(u >= self.lo - 1e-9, axis=1) & np.all(u <= self.hi + 1e-9, axis=1)
        assert np.any(ok)
        cand = u[ok]
        return cand[np.argmin(np.sum(cand * cand, axis=1))]


def _command(plant, tau, t=1.0):
    th = plant._fx.th
    E.thrusters_faults(th, t)
    ctrl, wd = np.zeros(plant.thrusters.n), np.zeros(6)
    s = E.thrusters_command(th, np.asarray(tau, dtype=float), np.zeros(3), 0.0, 0.0, wd, ctrl)
    return ctrl, s


@pytest.mark.parametrize("dead", [0, 2])
def test_the_aware_allocation_is_the_healthy_thrusters_minimum_norm(dead):
    """Every wrench the healthy thrusters can make is made exactly, with their minimum-norm
    thrust, and the failed thruster gets no command; beyond them, the largest achievable
    scale along the command (linprog over the healthy thrusters)."""
    linprog = pytest.importorskip("scipy.optimize").linprog
    name = f"t{dead + 1}"
    plant = _plant("simplified", [f"{name}=failure@0.5"], aware=True)
    th = plant.thrusters
    alive = [i for i in range(th.n) if i != dead]
    B = th.allocation.B[:, alive]
    lo, hi = th.lo[alive], th.hi[alive]
    brute = _MinNorm(B, lo, hi)
    rng = np.random.default_rng(3)
    for _ in range(40):
        c = B @ rng.uniform(lo, hi)
        ctrl, s = _command(plant, c)
        assert ctrl[dead] == 0.0 and s == 1.0
        np.testing.assert_allclose(B @ ctrl[alive], c, atol=1e-9 * (1 + np.abs(c).max()))
        np.testing.assert_allclose(ctrl[alive], brute(c), atol=1e-7)
    for _ in range(20):
        w = rng.normal(size=4) * 300.0
        ctrl, s = _command(plant, w)
        res = linprog(np.r_[np.zeros(len(alive)), -1.0], A_eq=np.column_stack([B, -w]),
                      b_eq=np.zeros(4), bounds=list(zip(lo, hi)) + [(0, None)])
        assert ctrl[dead] == 0.0
        assert s == pytest.approx(res.x[-1], rel=1e-7)
        np.testing.assert_allclose(B @ ctrl[alive], s * w, atol=1e-8 * np.abs(w).max())


def test_the_unaware_allocation_keeps_commanding_the_failed_thruster():
    """Unaware, the allocation is the healthy vehicle's whatever the faults (a stuck or
    biased thrust is not compensated either: an allocation that subtracted the offsets
    while unaware passed every other test)."""
    aware = _plant("simplified", ["t1=failure@0.5"], aware=True)
    unaware = _plant("simplified", ["t1=failure@0.5", "t3=bias:4@0", "t5=stuck:10@0"])
    healthy = _plant("simplified")
    tau = np.array([20.0, 5.0, 0.0, 2.0])
    u_h, _ = _command(healthy, tau)
    u_u, _ = _command(unaware, tau)
    u_a, _ = _command(aware, tau)
    np.testing.assert_array_equal(u_u, u_h)
    assert abs(u_h[0]) > 1.0 and u_a[0] == 0.0
    before, _ = _command(aware, tau, t=0.1)       # healthy again before the onset
    np.testing.assert_array_equal(before, u_h)


def test_stuck_and_biased_thrusters_are_compensated_by_the_aware_allocation():
    """u delivers diag(g) u + b: the aware allocation reaches w with the offsets counted."""
    plant = _plant("simplified", ["t2=stuck:15@0", "t5=bias:-6@0"], aware=True)
    th = plant.thrusters
    tau = np.array([10.0, -5.0, 8.0, 1.0])
    ctrl, s = _command(plant, tau)
    delivered = ctrl.copy()
    delivered[1] = 15.0
    delivered[4] += -6.0
    assert s == 1.0 and ctrl[1] == 0.0
    np.testing.assert_allclose(th.allocation.B @ delivered, tau, atol=1e-9)


# ----------------------------------------------------------------------------- runs
@pytest.mark.parametrize("name", ["mujoco", "simplified"])
@pytest.mark.parametrize("aware", [False, True])
def test_a_fault_after_the_end_changes_nothing_and_both_loops_agree(name, aware):
    def run(faults, engine="auto"):
        plant = _plant(name, faults, aware)
        return armftc.simulate(plant, armftc.make_controller("armftc", plant.params),
                               armftc.Helix(), 1.0,
                               run=armftc.RunOptions(decimation=7, engine=engine))
    base = run(())
    late = run(["t1=failure@1.5", "t7=stuck:20@1.2"])
    for f in ("eta", "tau_cmd", "tau_applied", "nu"):
        np.testing.assert_array_equal(getattr(late, f), getattr(base, f))
    for k in base.extras:
        np.testing.assert_array_equal(late.extras[k], base.extras[k], err_msg=k)
    faults = ["t1=failure@0.3", "t6=stuck:10@0.2-0.7", "t3=loss:0.4@0.1"]
    a, b = run(faults), run(faults, "python")
    for f in ("eta", "tau_cmd", "tau_applied", "nu"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    for k in a.extras:
        np.testing.assert_array_equal(a.extras[k], b.extras[k], err_msg=k)
    thrust = a.extras["thrust"]
    assert np.all(thrust[a.t >= 0.3, 0] == 0.0) and np.any(thrust[a.t < 0.3, 0] != 0.0)
    assert np.all(thrust[(a.t >= 0.2) & (a.t < 0.7), 5] == 10.0)
    assert not np.array_equal(a.eta, base.eta)


def test_set_faults_again_restores_the_healthy_model():
    """Faults replaced, before or after they have acted (in MuJoCo's own actuator gain and
    bias), leave no trace: set_faults(()) gives the healthy model and forces, another
    fault flies as on a plant made with it alone."""
    for old in (["t4=bias:5@0"], ["t3=loss:0.4@0"], ["t4=bias:5@0", "t3=loss:0.4@0.01"]):
        for acted in (0, 20):
            for new in ((), ("t5=failure@0.02",)):
                plant = _plant("mujoco", old)
                _forces(plant, acted)
                plant.set_faults(new)
                if acted:
                    plant.reset()                 # to the fresh plant's state
                fresh = _plant("mujoco", new)
                for a in ("actuator_biastype", "actuator_gainprm", "actuator_biasprm"):
                    np.testing.assert_array_equal(getattr(plant.model, a),
                                                  getattr(fresh.model, a), err_msg=a)
                _, f1 = _forces(plant, 50)
                _, f0 = _forces(fresh, 50)
                np.testing.assert_array_equal(f1, f0, err_msg=f"{old} {acted} {new}")


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("text, match", [
    ("t1=failure", "expected NAME=KIND"),
    ("t1=melt@3", "unknown kind 'melt'"),
    ("t1=loss:1.5@3", r"in \[0, 1\]"),
    ("t1=loss@3", "needs a value"),
    ("t1=failure:2@3", "takes no value"),
    ("t1=bias:2@5-4", "must come after"),
])
def test_bad_fault_texts_are_value_errors(text, match):
    with pytest.raises(ValueError, match=match):
        parse_fault(text)


def test_bad_faults_on_a_plant_are_value_errors():
    with pytest.raises(ValueError, match="no thruster 't9'"):
        _plant("mujoco", ["t9=failure@1"])
    with pytest.raises(ValueError, match="two faults"):
        _plant("mujoco", ["t1=failure@1", "t1=bias:2@3"])
    with pytest.raises(ValueError, match="within the thruster's limits"):
        _plant("mujoco", ["t1=stuck:60@1"])
    with pytest.raises(ValueError, match="need actuators 'thrusters'"):
        PlantOptions(vehicle=BLUE, faults=("t1=failure@1",))
    with pytest.raises(ValueError, match="span only"):   # three horizontal thrusters gone
        _plant("simplified", ["t1=failure@1", "t2=failure@1", "t3=loss:0@2"], aware=True)
    assert str(parse_fault("t3=loss:0.5@10-30")) == "t3=loss:0.5@10-30"
    assert [parse_fault(t).describe() for t in ("t5=failure@20", "t3=loss:0.5@10-30",
                                                "t1=stuck:12@0", "t2=bias:-3@1")] == [
        "t5 failed from 20 s", "t3 at 50 % effectiveness from 10 s to 30 s",
        "t1 stuck at 12 N from 0 s", "t2 biased by -3 N from 1 s"]
    assert parse_fault("t1=stuck:-2e1@1e-3") == ThrusterFault("t1", "stuck", -20.0, 1e-3)


def test_a_fault_holds_numbers_and_its_text_form_reads_back():
    """Values and times given as text or integers are held as floats (a fault from a
    TOML or JSON table equals the one parsed from its text form); the edges of the checks
    are where the docstring puts them: a loss of 1 (full effectiveness) is a fault, an end
    at the start is not, a start before 0 is not; the text form reads back as the fault,
    with an open end or a closed one."""
    f = ThrusterFault("t3", "loss", "0.5", "10", 30)
    assert f == ThrusterFault("t3", "loss", 0.5, 10.0, 30.0) == parse_fault(str(f))
    assert (type(f.value), type(f.start), type(f.end)) == (float, float, float)
    assert str(f) == "t3=loss:0.5@10-30" and f.describe() == \
        "t3 at 50 % effectiveness from 10 s to 30 s"
    for g in (ThrusterFault("t5", "failure", start=20), ThrusterFault("t1", "bias", -2.5),
              ThrusterFault("t2", "stuck", 12, 1.5, 2)):
        assert parse_fault(str(g)) == g
    assert str(ThrusterFault("t5", "failure", start=20)) == "t5=failure@20"
    assert ThrusterFault("t1", "loss", 1.0).gain == 1.0
    for bad, match in [(dict(value=1.0 + 1e-12), r"in \[0, 1\]"),
                       (dict(value=0.5, start=2.0, end=2.0), "must come after"),
                       (dict(value=0.5, start=-1.0), "start must be a time >= 0"),
                       (dict(value=0.5, start=float("inf")), "start must be a time >= 0")]:
        with pytest.raises(ValueError, match=match):
            ThrusterFault("t1", "loss", **bad)
    for name in (5, ""):
        with pytest.raises(ValueError, match="expected a thruster name"):
            ThrusterFault(name, "failure")


def test_the_aware_allocation_names_the_thrusters_it_lost_and_what_is_left():
    """Every thruster failed: the error names them all and says that they span 0 of the
    axes the allocation serves (the 4 the controller commands)."""
    from armftc.vehicles.faults import check_aware
    th = _plant("mujoco").thrusters
    faults = [f"{n}=failure@1" for n in th.names]
    with pytest.raises(ValueError, match=f"without {', '.join(th.names)} the thrusters span "
                                         f"only 0 of the {th.allocation.B.shape[0]} "
                                         "allocated axes"):
        check_aware(faults, th)


def test_faults_on_the_ideal_actuator_are_refused_by_the_plant_and_aware_is_reported():
    plant = armftc.make_plant("mujoco")               # the ideal actuator: no thrusters
    assert plant.fault_aware is False and plant.faults == ()
    assert _plant("simplified").fault_aware is False
    for kw in (dict(faults=["t1=failure@1"]), dict(aware=True)):
        with pytest.raises(ValueError, match="need thrusters"):
            plant.set_faults(**kw)
    plant = _plant("mujoco", ["t2=loss:0.5@0"], aware=True)
    assert plant.fault_aware is True and plant.faults == (parse_fault("t2=loss:0.5@0"),)
    plant.set_faults(())
    assert plant.fault_aware is False and plant.faults == ()
    plant.set_faults(["t2=loss:0.5@0"])               # unaware unless asked
    assert plant.fault_aware is False


def test_a_fault_table_column_is_healthy_but_where_a_fault_is_given():
    """The kernels' table (armftc.engine.layout FT_*) says by itself what each thruster is:
    one without a fault has gain 1 and offset 0 over a window that never opens
    (t0 = t1 = inf), a gain in force of 1 and its model's gain gain0 (1 unless given), the
    rest 0; a faulted one carries its fault's gain, offset and window. One fault, as text
    or as a ThrusterFault, is the tuple of that fault, on the table and on the options."""
    from armftc.engine import layout as Y
    from armftc.vehicles.faults import as_faults, fault_table
    th = _plant("simplified").thrusters
    text = "t3=stuck:12.5@0.1-0.3"
    f = parse_fault(text)
    assert as_faults(text) == as_faults(f) == as_faults([text]) == (f,)
    i = th.names.index("t3")
    others = [k for k in range(th.n) if k != i]
    for gain0 in (None, np.arange(2, th.n + 2)):
        ft = fault_table(text, th, gain0)
        assert ft.shape == (Y.FT_SIZE, th.n)
        want = np.zeros((Y.FT_SIZE, th.n))
        want[[Y.FT_GAIN, Y.FT_G]] = 1.0
        want[[Y.FT_T0, Y.FT_T1]] = np.inf
        want[Y.FT_GAIN0] = 1.0 if gain0 is None else gain0
        np.testing.assert_array_equal(ft[:, others], want[:, others])
        np.testing.assert_array_equal(ft[[Y.FT_GAIN, Y.FT_OFFSET, Y.FT_T0, Y.FT_T1], i],
                                      [0.0, 12.5, 0.1, 0.3])
    opts = dict(vehicle=BLUE, actuators="thrusters")
    by_text, by_fault = PlantOptions(faults=text, **opts), PlantOptions(faults=[f], **opts)
    assert by_text.faults == (f,) and by_text == by_fault and hash(by_text) == hash(by_fault)
    plant = _plant("mujoco")
    plant.set_faults(text)
    assert plant.faults == (f,)


def test_a_fault_scales_the_models_own_actuator_gain():
    """Thrusters whose MJCF gain is 2 (force = 2 activation): a loss of 0.5 on t3 leaves it
    a gain of 1, the others keep 2, in MuJoCo's own actuator forces."""
    plant = _plant("mujoco")
    plant.model.actuator_gainprm[:, 0] = 2.0
    plant.set_faults(["t3=loss:0.5@0"])
    acts, forces = _forces(plant, 20)
    np.testing.assert_array_equal(forces[1:, 2], acts[1:, 2])
    others = [i for i in range(forces.shape[1]) if i != 2]
    np.testing.assert_array_equal(forces[1:, others], 2.0 * acts[1:, others])
    assert np.all(acts[1:] != 0.0)


def test_helix_cli_rejects_a_bad_fault_with_one_line(tmp_path, capsys):
    from armftc.apps.cli import run_main
    from armftc.apps.helix import main
    out = tmp_path / "run.rrd"
    for fault in ("t9=failure@1", "t1=loss:2@1", "t1=failure"):
        rc = run_main(main, ["--vehicle", BLUE, "--actuators", "thrusters", "--no-render",
                             "--duration", "0.1", "--thruster-fault", fault,
                             "--save", str(out)])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and "thruster fault" in err[0], (fault, err)
        assert not out.exists()


def test_campaign_faults_are_each_runs_and_the_same_on_one_or_two_threads(replay_campaign):
    """Faults and the aware allocation as grid factors: each campaign row is its single
    run's, bit for bit, on one thread and on two; the faults change the flight, and so
    does the allocation's knowing them."""
    from armftc.campaign.spec import CampaignSpec
    spec = CampaignSpec(name="t", draws=2, duration=1.0,
                        grid={"vehicle": [BLUE], "actuators": ["thrusters"],
                              "plant": ["mujoco"], "controller": ["armftc"],
                              "disturbance": ["none"],
                              "thruster_faults": [[], ["t1=failure@0.3", "t6=bias:5@0.5"]],
                              "fault_aware": [False, True]},
                        uncertainty={"mass": {"relative": 0.1}})
    one, setups, errors = replay_campaign(spec)
    for row, s in zip(one, setups):
        assert s.plant.faults == tuple(parse_fault(f) for f in
                                       spec.point_factors(row["point"])["thruster_faults"])
    # points: (no faults, unaware), (none, aware), (faults, unaware), (faults, aware)
    assert errors[0] == errors[2]          # an aware allocation without faults: the same
    assert errors[4] != errors[0] and errors[6] != errors[4]


def test_bad_fault_factors_are_one_line_errors():
    from armftc.campaign.spec import CampaignSpec
    for grid, match in (({"thruster_faults": [["t1=melt@1"]]}, "unknown kind"),
                        ({"thruster_faults": ["t1=failure@1"]}, "expected lists of faults"),
                        ({"fault_aware": ["yes"]}, "expected true or false")):
        with pytest.raises(ValueError, match=match):
            CampaignSpec(name="t", draws=1, duration=1.0,
                         grid={"vehicle": [BLUE], "actuators": ["thrusters"], **grid})


# ----------------------------------------------------------------------------- random faults
RANDOM = {"thrusters": ["t1", "t2", "t3", "t4"], "start": [0.2, 0.8], "probability": 0.6}


def _random_spec(**fault):
    from armftc.campaign.spec import CampaignSpec
    return CampaignSpec(name="t", draws=6, duration=1.0, seed=11,
                        grid={"vehicle": [BLUE], "actuators": ["thrusters"],
                              "plant": ["simplified"], "controller": ["known"],
                              "disturbance": ["none"], "fault_aware": [False, True]},
                        uncertainty={"mass": {"relative": 0.1},
                                     "thruster_fault": {**RANDOM, **fault}})


def test_random_faults_are_drawn_per_vehicle_replay_exactly_and_on_two_threads():
    """A drawn fault: which thruster, when, whether at all, per vehicle from its own stream
    (the parameters' draws do not move); each campaign row replays as its single run, the
    same on one thread and two; the drawn thruster delivers nothing from its drawn onset."""
    import json

    from armftc.campaign.run import build_run, run_chunk
    from armftc.campaign.spec import CampaignSpec
    spec = _random_spec()
    runs = list(range(spec.n_runs))
    one, two = run_chunk(spec, runs, threads=1), run_chunk(spec, runs, threads=2)
    assert [r["metrics_json"] for r in one] == [r["metrics_json"] for r in two]
    plain = CampaignSpec(name="t", draws=6, duration=1.0, seed=11,
                         grid=spec.grid, uncertainty={"mass": {"relative": 0.1}})
    picked, none = set(), 0
    for i, row in enumerate(one):
        s = build_run(spec, i)
        assert s.drawn.params == build_run(plain, i, plant=False).drawn.params
        k, t0 = row["drawn_fault_thruster"], row["drawn_fault_start"]
        if k < 0:
            none += 1
            assert s.drawn.fault is None and np.isnan(t0) and s.plant.faults == ()
        else:
            assert 0.2 <= t0 <= 0.8 and s.drawn.fault.start == t0
            assert s.plant.faults == (s.drawn.fault,)
            assert s.drawn.fault.thruster == RANDOM["thrusters"][int(k)]
            picked.add(int(k))
        r = armftc.simulate(s.plant, s.controller, s.reference, spec.duration,
                            disturbance=s.disturbance, eta0=s.eta0)
        assert json.loads(row["metrics_json"])["rms_error"] == r.metrics["rms_error"]
        if k >= 0:
            dead = int(k)
            assert np.all(r.extras["thrust"][r.t >= t0, dead] == 0.0)
            if s.plant.fault_aware:
                assert np.all(r.extras["thrust_setpoint"][r.t >= t0 + 1e-3, dead] == 0.0)
        # the same vehicle (draw) meets the same fault with either allocation
        other = build_run(spec, (i + spec.draws) % spec.n_runs, plant=False)
        assert other.drawn.fault == s.drawn.fault
    assert 0 < none < len(one) and len(picked) > 1


def test_drawn_fault_false_flies_the_same_vehicle_healthy():
    """grid drawn_fault = [false, true]: at the false point a vehicle keeps its drawn
    parameters and loses its fault (no plant fault, fault columns -1 and NaN), at the true
    point it has it; the healthy run is the run of a spec without the fault, bit for bit."""
    from armftc.campaign.run import build_run, run_one
    from armftc.campaign.spec import CampaignSpec
    base = _random_spec(probability=1.0)
    spec = base.replace(grid={**base.grid, "fault_aware": [False],
                              "drawn_fault": [False, True]})
    plain = CampaignSpec(name="t", draws=6, duration=1.0, seed=11,
                         grid={**base.grid, "fault_aware": [False]},
                         uncertainty={"mass": {"relative": 0.1}})
    for d in range(spec.draws):
        off, on = build_run(spec, d), build_run(spec, spec.draws + d)
        assert off.drawn.params == on.drawn.params
        assert off.drawn.fault is None and off.plant.faults == ()
        assert on.drawn.fault is not None and on.plant.faults == (on.drawn.fault,)
        assert off.drawn.values["fault_thruster"] == -1.0
        assert on.drawn.values["fault_thruster"] >= 0
    row = run_one(spec, 2)
    ref = run_one(plain, 2)
    assert row["metrics_json"] == ref["metrics_json"]
    assert row["drawn_fault_thruster"] == -1.0 and np.isnan(row["drawn_fault_start"])


@pytest.mark.parametrize("fault, match", [
    ({"thrusters": ["t9"]}, "no thruster 't9'"),
    ({"kind": "melt"}, "unknown kind"),
    ({"start": [5.0, 1.0]}, "start"),
    ({"probability": 1.5}, "probability"),
    ({"colour": "red"}, "unknown key 'colour'"),
])
def test_bad_random_faults_are_one_line_errors(fault, match):
    with pytest.raises(ValueError, match=match):
        _random_spec(**fault)
