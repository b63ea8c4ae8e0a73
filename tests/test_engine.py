"""The compiled engine (armftc.engine, armftc.sim.batch): the compiled loop against the Python
loop, against the golden trajectories of the numpy implementation it replaced
(tests/golden), batches against single runs, and the memory-bounding options against full
runs."""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numba
import numpy as np
import pytest

import armftc
from armftc.sim.batch import BatchRun, simulate_batch
from armftc.sim.factory import PlantOptions
from armftc.controllers import make_controller
from armftc.controllers.compiled import CompiledController
from armftc.errors import SimulationDivergedError
from armftc.sim.metrics import compute_metrics
from armftc.engine.signals import world_to_body as _world_to_body

ROOT = Path(__file__).resolve().parents[1]
PLANTS = ("simplified", "mujoco-4dof", "mujoco")
CONTROLLERS = ("known", "armftc", "rise")
FIELDS = ("t", "eta", "eta_dot", "eta_d", "eta_d_dot", "e", "tau_cmd", "tau_applied",
          "tau_disturbance", "nu", "position", "quat", "rpy")
WALL = ("wall_time_s", "wall_time_total_s", "realtime_factor")


def _run(plant, controller, duration, **kw):
    p = plant if not isinstance(plant, str) else armftc.make_plant(plant)
    c = make_controller(controller) if isinstance(controller, str) else controller
    kw.setdefault("disturbance", armftc.PaperDisturbance())
    kw.setdefault("eta0", (0.0, 1.0, 0.0, 0.0))
    return armftc.simulate(p, c, armftc.Helix(), duration, **kw)


def _same_rows(a, b, rows_b=slice(None)):
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(a, f)[:a.n - a.offset],
                                      getattr(b, f)[rows_b][:a.n - a.offset], err_msg=f)
    assert a.telemetry.keys() == b.telemetry.keys()
    for k in a.telemetry:
        np.testing.assert_array_equal(a.telemetry[k][:a.n - a.offset],
                                      b.telemetry[k][rows_b][:a.n - a.offset], err_msg=k)


def _metrics(r):
    return {k: v for k, v in r.metrics.items() if k not in WALL}


# ============================================================== compiled vs Python loop
@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_compiled_loop_equals_the_python_loop_bit_for_bit(plant, controller):
    """The compiled loop and the Python loop call the same kernels in the same order: any
    difference (a read-out taken after instead of before a step, a disturbance evaluated at
    the wrong time, a row written from the wrong buffer) shows as a differing bit."""
    pf, ps = armftc.make_plant(plant), armftc.make_plant(plant)
    fast = _run(pf, controller, 1.5)
    slow = _run(ps, controller, 1.5, run=armftc.RunOptions(engine="python"))
    assert fast.n == slow.n == 1500
    _same_rows(fast, slow)
    assert _metrics(fast) == _metrics(slow)
    assert fast.online == slow.online
    # and the plant is left where the Python loop leaves it, with the last step's forces
    assert pf.t == ps.t == pytest.approx(1.5)
    np.testing.assert_array_equal(pf.state_vector(), ps.state_vector())
    for attr in ("tau_commanded", "tau_applied", "tau_disturbance"):
        np.testing.assert_array_equal(getattr(pf, attr), getattr(ps, attr), err_msg=attr)
    np.testing.assert_array_equal(pf.tau_applied, fast.tau_applied[-1])


@pytest.mark.parametrize("plant", ["simplified", "mujoco"])
def test_compiled_set_point_regulation_without_disturbance_equals_the_python_loop(plant):
    """The other reference and disturbance kinds of the kernels: a constant pose and no
    disturbance (the helix tests above only reach the helix and the paper's)."""
    ref = armftc.Constant((0.5, -0.3, 0.2, 0.4))
    runs = []
    for engine in ("auto", "python"):
        p = armftc.make_plant(plant)
        runs.append(armftc.simulate(p, make_controller("armftc"), ref, 1.0,
                                    disturbance=armftc.NoDisturbance(), eta0=(0, 0, 0, 0),
                                    run=armftc.RunOptions(engine=engine)))
    _same_rows(*runs)
    np.testing.assert_array_equal(runs[0].eta_d, np.tile([0.5, -0.3, 0.2, 0.4], (1000, 1)))
    np.testing.assert_array_equal(runs[0].eta_d_dot, 0.0)
    np.testing.assert_array_equal(runs[0].tau_disturbance, 0.0)
    assert np.all(np.abs(runs[0].e[-1]) < np.abs(runs[0].e[0]) + 1e-12)   # it regulates


def test_python_loop_runs_a_user_disturbance_and_reference_like_the_built_ins():
    """A Python callable that computes the paper's disturbance (or the helix) sends the run
    through the Python loop and its stage-by-stage RK4: it must give the compiled answers."""
    paper, helix = armftc.PaperDisturbance(), armftc.Helix()
    for plant in ("simplified", "mujoco"):
        fast = _run(plant, "armftc", 1.0)
        p = armftc.make_plant(plant)
        slow = armftc.simulate(p, make_controller("armftc"), lambda t: helix(t), 1.0,
                               disturbance=lambda t, eta, nu: paper(t, eta, nu),
                               eta0=(0.0, 1.0, 0.0, 0.0))
        _same_rows(fast, slow)


# ============================================================== the golden trajectories
#: The 60 s helix of every plant and controller as the numpy implementation that the engine
#: replaced flew it, every 0.1 s, with its metrics and outcomes (tests/golden/make_golden.py,
#: which records the commit and the MuJoCo and numpy it ran on).
GOLDEN = ROOT / "tests" / "golden" / "helix.npz"
_GOLDEN_FIELDS = ("eta", "eta_dot", "nu", "quat", "tau_cmd", "tau_applied")


def _golden(plant, controller):
    """(rows, meta) of the golden run: field -> (rows, width) every meta["every"] steps."""
    import json
    with np.load(GOLDEN) as z:
        meta = json.loads(str(z["meta"]))
        rows = {f: z[f"{plant}/{controller}/{f}"] for f in _GOLDEN_FIELDS + ("t",)}
    return rows, meta


def _golden_diff(new, gold, every, n):
    """Largest difference between the run and the golden rows over its first n steps."""
    m = len(range(0, n, every))
    return max(float(np.max(np.abs(getattr(new, f)[:n:every] - gold[f][:m])))
               for f in _GOLDEN_FIELDS)


def _max_diff(a, b, n):
    return max(float(np.max(np.abs(getattr(a, f)[:n] - getattr(b, f)[:n])))
               for f in ("eta", "eta_dot", "nu", "quat", "tau_cmd", "tau_applied"))


#: Below this, a difference between the two implementations is round-off whatever the loop
#: does with it: about 2000 ulps of the largest signal compared (the 300 N command, whose ulp
#: is 5.7e-14 N), the order of 60000 steps of differing sums that a contracting loop (the
#: known-parameter law) damps as fast as they come, so that the 1-ulp probe of _roundoff_bar
#: sees less than the steps leave (mujoco-4dof known, mujoco 4.0.1: 1.7e-11 apart against
#: 7.8e-13 from one ulp of the initial pose). A bug moves a trajectory by 1e-6 or more.
ROUNDOFF_FLOOR = 1e-10


def _roundoff_bar(plant, controller, duration, new):
    """How far apart two correct implementations of the same loop may be: 10 times how far
    this loop carries a change of the last bit of the initial pose (y = 1 + 2^-52, or
    x = 1e-16), measured here, in this build, and never less than ROUNDOFF_FLOOR.

    The engine and the implementation it replaced compute the same sums in different orders
    (numpy's BLAS and SIMD powers against the kernels' loops; MuJoCo's Python bindings against
    its C API), so they differ by a few units of round-off at every step, and the closed loop
    carries each such difference as it carries a difference in the initial state. How much
    it amplifies them depends on the trajectory and on MuJoCo's own operation order, which
    changes between releases: mujoco-4dof ARM-FTC is 1.40e-9 from the replaced code over 60 s
    with mujoco 4.1.0, where one ulp of y moves it 1.01e-9 (3e-12 to 3e-11 elsewhere, and
    with 4.0.1). A fixed bar (1e-9 before) failed on the new MuJoCo for no bug."""
    eta0 = np.array([0.0, 1.0, 0.0, 0.0])
    n = int(round(duration * 1000))
    sens = 0.0
    for i, bumped in ((1, np.nextafter(1.0, 2.0)), (0, 1e-16)):
        e = eta0.copy()
        e[i] = bumped
        sens = max(sens, _max_diff(new, _run(plant, controller, duration, eta0=e), n))
    return max(10.0 * sens, ROUNDOFF_FLOOR)


@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_engine_reproduces_the_golden_trajectories(plant, controller):
    """5 s of every plant and controller against the golden rows of the implementation the
    engine replaced, within the loop's own round-off sensitivity (_roundoff_bar): the two
    compute the same sums in other orders, in another MuJoCo and numpy build when the golden
    file was made elsewhere, and the loop carries those differences as it carries a change
    of the last bit of the initial pose. A bug moves a trajectory by 1e-6 or more."""
    gold, meta = _golden(plant, controller)
    new = _run(plant, controller, 5.0)
    np.testing.assert_array_equal(new.t[:5000:meta["every"]], gold["t"][:50])
    assert _golden_diff(new, gold, meta["every"], 5000) <= \
        _roundoff_bar(plant, controller, 5.0, new)
    old = meta[f"{plant}/{controller}/metrics5"]
    for k in ("rms_error", "max_abs_error", "control_effort"):
        np.testing.assert_allclose(new.metrics[k], old[k], rtol=1e-9, atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("plant,controller", [
    ("simplified", "known"), ("simplified", "armftc"), ("simplified", "rise"),
    ("mujoco-4dof", "known"), ("mujoco-4dof", "armftc"), ("mujoco-4dof", "rise"),
    ("mujoco", "known")])
def test_engine_reproduces_the_golden_trajectories_over_60_s(plant, controller):
    """The whole 60 s helix of every run that does not capsize, within the loop's round-off
    sensitivity (_roundoff_bar): the engine and the implementation it replaced were at most
    3.4e-11 apart with mujoco 4.0.1, and 1.4e-9 (mujoco-4dof ARM-FTC, against 1.0e-9 from
    one ulp of the initial y) with 4.1.0; the same tracking metrics to 1e-9."""
    gold, meta = _golden(plant, controller)
    new = _run(plant, controller, 60.0)
    assert meta[f"{plant}/{controller}/outcome"]["kind"] != "capsized"
    assert _golden_diff(new, gold, meta["every"], 60000) <= \
        _roundoff_bar(plant, controller, 60.0, new)
    np.testing.assert_allclose(new.metrics["rms_error"],
                               meta[f"{plant}/{controller}/metrics60"]["rms_error"], rtol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["armftc", "rise"])
def test_capsizing_runs_agree_until_the_capsize_and_capsize_at_the_same_time(controller):
    """ARM-FTC and RISE on the 6-DOF plant roll over; after that the motion is chaotic and
    round-off differences grow to metres (the replaced implementation itself moved its RMS
    x error from 4.01 to 3.46 m for a change of 2e-16 in the initial y, or to 3.48 m with
    OpenBLAS's Haswell kernels: docs/results.md). What must hold: the trajectories agree
    with the golden rows within the loop's round-off sensitivity over the first 15 s, and
    the capsize comes at the same control step."""
    from armftc.sim.outcome import classify
    gold, meta = _golden("mujoco", controller)
    new = _run("mujoco", controller, 60.0)
    assert _golden_diff(new, gold, meta["every"], 15000) <= \
        _roundoff_bar("mujoco", controller, 15.0, new)
    a, b = classify(new), meta[f"mujoco/{controller}/outcome"]
    assert a.kind == b["kind"] == "capsized"
    assert a.t == pytest.approx(b["t"], abs=1e-12)


# ============================================================== the 9-row table
#: compare.py's table (60 s helix, paper disturbance, eta0 = (0, 1, 0, 0)) as measured on
#: this engine: RMS e x, y, z, psi; tail RMS |e| (x, y, z); saturation fractions
TABLE = {
    ("simplified", "known"): ([0.0176, 0.0948, 0.0008, 0.0095], 0.00009, [0, 0, 0, 0]),
    ("simplified", "armftc"): ([0.1630, 0.2193, 0.0040, 0.0987], 0.09421, [0, 0.06, 0, 0]),
    ("simplified", "rise"): ([0.0231, 0.0938, 0.0017, 0.0211], 0.01159, [0, 0, 0, 0]),
    ("mujoco-4dof", "known"): ([0.0175, 0.0948, 0.0008, 0.0095], 0.00009, [0, 0, 0, 0]),
    ("mujoco-4dof", "armftc"): ([0.1623, 0.2185, 0.0043, 0.0983], 0.09381, [0, 0.06, 0, 0]),
    ("mujoco-4dof", "rise"): ([0.0231, 0.0937, 0.0017, 0.0208], 0.01158, [0, 0, 0, 0]),
    ("mujoco", "known"): ([0.0176, 0.0948, 0.0018, 0.0096], 0.00274, [0, 0, 0, 0]),
}


@pytest.mark.parametrize("plant,controller", sorted(TABLE))
def test_the_nine_row_table_holds(plant, controller):
    """docs/results.md's comparison table, rounded as printed (the two capsizing rows are held by
    the test above: their RMS after the roll-over is round-off-sensitive)."""
    rms, tail, sat = TABLE[plant, controller]
    m = _run(plant, controller, 60.0).metrics
    np.testing.assert_allclose(m["rms_error"], rms, atol=5e-5)
    assert float(np.linalg.norm(m["rms_error_tail"][:3])) == pytest.approx(tail, abs=5e-6)
    np.testing.assert_allclose(m["saturation_fraction"], sat, atol=0.005)


# ============================================================== decimation, window, metrics
def test_metrics_and_rows_do_not_depend_on_decimation_or_window():
    """Row j of a decimated run is control step j d of the full run, bit for bit; the
    metrics, summed over every step, are the same numbers; a window holds the latest rows
    of the full run."""
    full = _run("mujoco", "armftc", 3.0)
    for d in (7, 100):
        r = _run("mujoco", "armftc", 3.0, run=armftc.RunOptions(decimation=d))
        assert r.n == math.ceil(3000 / d) and r.decimation == d
        _same_rows(r, full, slice(None, None, d))
        assert _metrics(r) == _metrics(full)
    w = _run("mujoco", "armftc", 3.0, run=armftc.RunOptions(window=250))
    assert w.n == 3000 and w.offset > 0 and w.n - w.offset >= 250
    assert len(w.t) < 3000                                   # the arrays are bounded
    _same_rows(w, full, slice(w.offset, None))
    assert _metrics(w) == _metrics(full)
    wd = _run("mujoco", "armftc", 3.0, run=armftc.RunOptions(decimation=10, window=40))
    _same_rows(wd, full, slice(10 * wd.offset, None, 10))


@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("threshold", [0.05, 1e9, 0.0], ids=["settles", "never-above",
                                                           "always-above"])
def test_online_metrics_equal_the_array_definition(controller, threshold):
    """The loop sums the metrics as it goes; compute_metrics computes them from the full
    arrays (numpy's pairwise sums): two implementations of the same definitions, also at
    the reaching time's edge cases (below the threshold from the start: t0; above it at
    the end: None)."""
    r = _run("mujoco", controller, 4.0, run=armftc.RunOptions(reach_threshold=threshold))
    ref = compute_metrics(r, wall_time=r.metrics["wall_time_s"], reach_threshold=threshold)
    assert r.metrics["reaching_time_s"] == {1e9: 0.0, 0.0: None}.get(
        threshold, r.metrics["reaching_time_s"])
    for k, v in ref.items():
        if k in WALL:
            continue
        if isinstance(v, list):
            np.testing.assert_allclose(r.metrics[k], v, rtol=1e-12, atol=1e-15, err_msg=k)
        else:
            assert r.metrics[k] == v, k


def test_a_decimated_run_classifies_like_the_full_run():
    """The capsize and the failure time come from the online record of every step, not
    from the kept rows (a row every 0.1 s would see the capsize up to 0.1 s late)."""
    from armftc.sim.outcome import classify
    full = _run("mujoco", "armftc", 30.0)
    dec = _run("mujoco", "armftc", 30.0, run=armftc.RunOptions(decimation=100))
    a, b = classify(full), classify(dec)
    assert a == b and a.kind == "capsized" and a.t == pytest.approx(27.408, abs=1e-9)


# ============================================================== compiled user controllers
@numba.njit
def _nan_after(t, eta, eta_dot, nu, ref_eta, ref_dot, ref_ddot, tau_max, params, state, tau):
    """Proportional control that returns NaN after params[0] seconds (a diverging law)."""
    for i in range(4):
        state[i] = ref_eta[i] - eta[i]
        tau[i] = 50.0 * state[i] if t < params[0] else math.nan
    return 0


class _Diverging(CompiledController):
    name = "diverging"
    law = staticmethod(_nan_after)

    def __init__(self, t_nan=0.05):
        super().__init__(law_params=[t_nan], state_size=4)


@numba.njit
def _shape_probe(t, eta, eta_dot, nu, ref_eta, ref_dot, ref_ddot, tau_max, params, state, tau):
    """A PD law that stops the run with status 7 unless every vector it is handed has the
    documented shape (4,) (armftc.controllers.compiled: a law may loop over them)."""
    if (eta.shape[0] != 4 or eta_dot.shape[0] != 4 or nu.shape[0] != 4
            or ref_eta.shape[0] != 4 or ref_dot.shape[0] != 4 or ref_ddot.shape[0] != 4
            or tau_max.shape[0] != 4 or tau.shape[0] != 4):
        return 7
    for i in range(eta.shape[0]):
        state[i] = (ref_dot[i] - eta_dot[i]) + 2.0 * (ref_eta[i] - eta[i])
        tau[i] = 20.0 * state[i]
    return 0


class _ShapeProbe(CompiledController):
    name = "shape-probe"
    law = staticmethod(_shape_probe)

    def __init__(self):
        super().__init__(law_params=[0.0], state_size=4)


@pytest.mark.parametrize("noise", [False, True], ids=["true-state", "sensor-noise"])
@pytest.mark.parametrize("plant", ["simplified", "mujoco"])
def test_a_compiled_law_is_handed_four_vectors(plant, noise):
    """The compiled loop hands a law views of its scratch: each must be exactly the four
    values the interface documents (a view cut longer would show a law that loops over
    its arguments the next quantities in the scratch), with and without sensor noise
    (which hands the law other views)."""
    kw = {"sensor_noise": armftc.SensorNoise(seed=3)} if noise else {}
    r = _run(plant, _ShapeProbe(), 0.2, **kw)
    assert r.n == 200 and np.all(np.isfinite(r.tau_cmd))


@numba.njit
def _allocating_pd(t, eta, eta_dot, nu, ref_eta, ref_dot, ref_ddot, tau_max, params, state,
                   tau):
    """A PD law with a scratch array of its own (np.empty): it needs numba's NRT."""
    w = np.empty(4)
    for i in range(4):
        w[i] = 30.0 * (ref_eta[i] - eta[i]) + 10.0 * (ref_dot[i] - eta_dot[i])
        state[i] = w[i]
    _world_to_body(eta[3], w, tau)
    return 0


class _AllocatingPD(CompiledController):
    name = "allocating-pd"
    law = staticmethod(_allocating_pd)

    def __init__(self):
        super().__init__(law_params=[0.0], state_size=4)


def test_a_users_law_that_allocates_runs_in_the_compiled_loop():
    """A user's law may allocate (numba compiles it under the loop's options: it runs in
    closed_loop_user, with NRT, not in the NRT-free loop of armftc's laws, where it would
    not compile), defined here so that no disk cache hides a compile; and it flies what the
    per-step Python loop flies with it."""
    a = _run("mujoco", _AllocatingPD(), 0.2)
    b = _run("mujoco", _AllocatingPD(), 0.2, run=armftc.RunOptions(engine="python"))
    assert a.n == 200 and np.all(np.isfinite(a.tau_cmd))
    _same_rows(a, b)


def _pd():
    sys.path.insert(0, str(ROOT))
    from examples.pd_controller import PD
    return PD


def test_a_users_compiled_controller_runs_in_the_compiled_loop():
    """examples/pd_controller.py: the compiled loop and the Python loop agree bit for bit,
    and the compiled run really is the compiled loop (it keeps the telemetry layout)."""
    PD = _pd()
    fast = _run("mujoco", PD(), 2.0)
    slow = _run("mujoco", PD(), 2.0, run=armftc.RunOptions(engine="python"))
    _same_rows(fast, slow)
    assert set(fast.telemetry) == {"s"}
    from armftc.sim.adapter import Fused
    assert Fused.build(armftc.make_plant("mujoco"), PD(), armftc.Helix()) is not None
    assert fast.metrics["rms_error"][1] < 1.0                 # it tracks
    # its sliding variable lives at state[0:4] (CompiledController's default layout): the
    # loop's online reaching time reads it there, as the array definition does
    # (a threshold |s| crosses on the way: halfway between its first and its last value)
    s_norm = np.linalg.norm(fast.s[:fast.n], axis=1)
    threshold = 0.5 * float(s_norm[0] + s_norm[-1])
    reach = _run("mujoco", PD(), 2.0, run=armftc.RunOptions(reach_threshold=threshold))
    ref = compute_metrics(reach, wall_time=0.0, reach_threshold=threshold)
    assert 0.0 < ref["reaching_time_s"] < 2.0
    assert reach.metrics["reaching_time_s"] == ref["reaching_time_s"]


@pytest.mark.parametrize("engine", ["auto", "python"])
def test_a_diverging_rk4_plant_stops_with_the_time_and_state(engine):
    """Drag 1e4 times the vehicle's with a 50 ms step: RK4 is unstable (d dt / m >> 2.8) and
    the state overflows; both loops stop at the same step with SimulationDivergedError."""
    p = armftc.AUVParams()
    stiff = dataclasses.replace(p, linear_damping=tuple(v * 1e4 for v in p.linear_damping))
    plant = armftc.make_plant("simplified", stiff, dt=0.05)
    with pytest.raises(SimulationDivergedError, match="non-finite state") as info:
        armftc.simulate(plant, make_controller("known"), armftc.Helix(), 5.0,
                        eta0=(0, 1, 0, 0), run=armftc.RunOptions(engine=engine))
    assert info.value.t == pytest.approx(0.15)


def test_compiled_divergence_stops_with_the_time_and_state():
    p = armftc.make_plant("mujoco")
    with pytest.raises(SimulationDivergedError, match="non-finite command") as info:
        _run(p, _Diverging(0.05), 1.0)
    assert info.value.t == pytest.approx(0.05, abs=1.5e-3)


@numba.njit
def _status_after(t, eta, eta_dot, nu, ref_eta, ref_dot, ref_ddot, tau_max, params, state,
                  tau):
    """Zero thrust, then status 7 from params[0] seconds on (a law that refuses)."""
    for i in range(4):
        tau[i] = 0.0
    return 7 if t >= params[0] else 0


class _Refusing(CompiledController):
    name = "refusing"
    law = staticmethod(_status_after)

    def __init__(self):
        super().__init__(law_params=[0.05], state_size=4)


@pytest.mark.parametrize("engine", ["auto", "python"])
def test_a_law_status_stops_the_run_with_its_number(engine):
    """A nonzero status from a compiled law ends the run with a ValueError naming it, in the
    compiled loop as in the Python one, and the rows before it are kept."""
    keep = armftc.sim.runner.KeepResult()
    with pytest.raises(ValueError, match="status 7"):
        _run("mujoco", _Refusing(), 1.0, run=armftc.RunOptions(engine=engine), observers=[keep])
    assert keep.result.n == 50 and keep.result.t[49] == pytest.approx(0.049)


def test_compiled_controller_rejects_a_bad_telemetry_layout():
    class Bad(CompiledController):
        law = staticmethod(_nan_after)
        telemetry_layout = {"s": (0, 9)}
    with pytest.raises(ValueError, match="outside the state"):
        Bad(law_params=[1.0], state_size=4)


# ============================================================== batches
def _vehicle(i):
    """Vehicle i: every parameter the plant reads moved by a different amount."""
    p = armftc.AUVParams()
    s = 1.0 + 0.05 * i
    return dataclasses.replace(
        p, mass=p.mass * s, inertia=tuple(v * (2.0 - s) for v in p.inertia),
        added_mass=tuple(v * s for v in p.added_mass),
        linear_damping=tuple(v / s for v in p.linear_damping),
        buoyancy=p.buoyancy_force * (1.0 + 0.01 * i))


def _batch_runs(n, plant_params=_vehicle):
    ctrls = ("armftc", "rise", "known")
    return [BatchRun(make_controller(ctrls[i % 3]), disturbance=armftc.PaperDisturbance(
                amplitude=(20.0 * (1 + 0.1 * i), 20.0, 10.0, 20.0)),
                params=plant_params(i), eta0=(0.0, 1.0 + 0.1 * i, 0.0, 0.0))
            for i in range(n)]


@pytest.mark.parametrize("plant", PLANTS)
def test_batch_vehicles_equal_single_runs_of_their_own_vehicle(plant):
    """Each vehicle of a 2-thread batch (its own mass, inertia, added mass, drag, buoyancy,
    controller, disturbance and start) is bit for bit the single run on a plant built for
    it: the per-vehicle parameters reach the right simulation, and a thread's plant carries
    nothing over from the vehicle before."""
    runs = _batch_runs(5)
    batch = simulate_batch(plant, runs, 1.0, threads=2)
    assert batch.failed() == []
    for i, r in enumerate(runs):
        params = r.params
        if plant == "simplified":
            p = armftc.make_plant("simplified", params)
        else:
            p = armftc.make_plant(plant, vehicle=armftc.Vehicle.load(
                params=params, dof=4 if plant == "mujoco-4dof" else 6))
        ctrl = make_controller(("armftc", "rise", "known")[i % 3])
        single = armftc.simulate(p, ctrl, armftc.Helix(), 1.0, disturbance=r.disturbance,
                                 eta0=r.eta0)
        _same_rows(batch.results[i], single)
        assert _metrics(batch.results[i]) == _metrics(single)
    # and the vehicles really differ from one another
    finals = [tuple(b.eta[-1]) for b in batch.results]
    assert len(set(finals)) == len(finals)


def test_batch_answers_do_not_depend_on_threads():
    runs = _batch_runs(6)
    one = simulate_batch("mujoco", runs, 0.5, threads=1)
    two = simulate_batch("mujoco", _batch_runs(6), 0.5, threads=2)
    for a, b in zip(one.results, two.results):
        _same_rows(a, b)
    assert one.control_steps == two.control_steps == 6 * 500


def test_a_diverging_vehicle_is_reported_and_the_others_run_on():
    """Vehicle 1 (compiled, NaN command) and vehicle 3 (a Python controller raising) fail;
    0, 2 and 4 finish with the answers of their single runs."""
    class Raises(armftc.Controller):
        def __call__(self, t, state, ref):
            if t > 0.02:
                raise RuntimeError("boom")
            return np.zeros(4)

    runs = _batch_runs(5)
    runs[1] = dataclasses.replace(runs[1], controller=_Diverging(0.1))
    runs[3] = dataclasses.replace(runs[3], controller=Raises())
    batch = simulate_batch("mujoco", runs, 0.5, threads=2)
    assert batch.failed() == [1, 3]
    assert isinstance(batch.errors[1], SimulationDivergedError)
    assert isinstance(batch.errors[3], RuntimeError)
    assert batch.results[1].n == pytest.approx(100, abs=1) and not batch.results[1].metrics[
        "completed"]
    for i in (0, 2, 4):
        r = batch.results[i]
        assert r.n == 500 and r.metrics["completed"]
    ref = simulate_batch("mujoco", [_batch_runs(5)[2]], 0.5)
    _same_rows(batch.results[2], ref.results[0])


def test_batch_runs_a_python_controller_through_the_fallback():
    """A controller that is not compiled runs through the Python loop: same answers as
    simulate with it."""
    class Proportional(armftc.Controller):
        def __call__(self, t, state, ref):
            return 40.0 * (ref.eta - state.eta)

    runs = [BatchRun(Proportional(), params=_vehicle(i)) for i in range(2)]
    batch = simulate_batch("mujoco", runs, 0.3, threads=2)
    for i in range(2):
        p = armftc.make_plant("mujoco", vehicle=armftc.Vehicle.load(params=_vehicle(i)))
        single = armftc.simulate(p, Proportional(), armftc.Helix(), 0.3)
        _same_rows(batch.results[i], single)


@pytest.mark.parametrize("call,match", [
    (lambda: simulate_batch("nope", _batch_runs(1), 1.0), "unknown plant"),
    (lambda: simulate_batch("mujoco", [], 1.0), "at least one"),
    (lambda: simulate_batch("mujoco", ["x"], 1.0), "BatchRun"),
    (lambda: simulate_batch("mujoco", _batch_runs(1), 1.0, threads=0), "threads"),
    (lambda: simulate_batch("mujoco", _batch_runs(1), -1.0), "duration"),
    (lambda: simulate_batch("mujoco", _batch_runs(1), 1.0,
                            run=armftc.RunOptions(control_dt=0.0015)),
     "integer multiple"),
    (lambda: simulate_batch("simplified", _batch_runs(1), 1.0,
                            options=PlantOptions(model="auv.xml")), "model"),
    (lambda: _run("mujoco", "armftc", 1.0, run=armftc.RunOptions(engine="gpu")), "engine"),
    (lambda: _run("mujoco", "armftc", 1.0, run=armftc.RunOptions(decimation=0)), "decimation"),
    (lambda: _run("mujoco", "armftc", 1.0, run=armftc.RunOptions(window=0)), "window"),
    (lambda: _run("mujoco", "armftc", 1.0, run=armftc.RunOptions(capsize_deg=0)), "capsize_deg"),
    (lambda: armftc.RunOptions(control_dt=-0.01), "control_dt"),
    (lambda: armftc.RunOptions(control_dt=float("nan")), "control_dt"),
    (lambda: armftc.RunOptions(reach_threshold=-0.1), "reach_threshold"),
    (lambda: _run("mujoco", "armftc", 1.0, run={"decimation": 10}), "RunOptions"),
    (lambda: simulate_batch("mujoco", _batch_runs(1), 1.0, run=10), "RunOptions"),
])
def test_bad_engine_and_batch_arguments_are_value_errors(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_set_params_equals_a_fresh_plant():
    """MujocoPlant.set_params rewrites the rigid body as Vehicle.load does: the next run is
    the run of a plant built for that vehicle."""
    plant = armftc.make_plant("mujoco")
    _run(plant, "armftc", 0.3)
    plant.set_params(_vehicle(3))
    a = _run(plant, "armftc", 0.5)
    b = _run(armftc.make_plant("mujoco", vehicle=armftc.Vehicle.load(params=_vehicle(3))),
             "armftc", 0.5)
    _same_rows(a, b)
    with pytest.raises(ValueError, match="AUVParams"):
        plant.set_params("heavy")


def _timed(plant) -> tuple[int, float]:
    """MuJoCo's timers of ``plant`` over its last run: the stages timed and their seconds."""
    import mujoco
    timers = [plant.data.timer[i] for i in range(mujoco.mjtTimer.mjNTIMER)]
    return sum(int(t.number) for t in timers), sum(float(t.duration) for t in timers)


def test_mujocos_timers_are_off_inside_the_compiled_loop_and_only_there():
    """While the compiled loop runs, MuJoCo's profiling clock (mjcb_time, the mujoco
    package's own at import) is a compiled zero (armftc.engine.timers): every stage is
    still counted, none timed, and the package's clock is back afterwards. timers.keep(True)
    keeps them timing; a callback the user set is neither replaced nor removed. A loop that
    left the zero installed, or replaced the user's clock, fails here; so does one that
    never turned the timers off."""
    import ctypes

    import mujoco

    from armftc.engine import timers
    plant = armftc.make_plant("mujoco")

    def run():
        plant.reset(eta=armftc.Helix()(0.0).eta)
        for i in range(mujoco.mjtTimer.mjNTIMER):
            plant.data.timer[i].number = 0
            plant.data.timer[i].duration = 0.0
        armftc.simulate(plant, make_controller("armftc"), armftc.Helix(), 0.05, reset=False)
        return _timed(plant)

    assert mujoco.get_mjcb_time() is None
    counted, seconds = run()
    assert counted > 0 and seconds == 0.0
    assert mujoco.get_mjcb_time() is None
    timers.keep(True)
    try:
        counted, seconds = run()
    finally:
        timers.keep(False)
    assert counted > 0 and seconds > 0.0
    ticks = [0]

    def clock():
        ticks[0] += 1
        return float(ticks[0])

    users = ctypes.CFUNCTYPE(ctypes.c_double)(clock)
    mujoco.set_mjcb_time(users)
    try:
        counted, seconds = run()
        assert mujoco.get_mjcb_time() is users
    finally:
        mujoco.set_mjcb_time(None)
    assert counted > 0 and seconds > 0.0 and ticks[0] >= 2 * 50


def test_mujocos_timers_are_off_inside_the_lockstep_engine():
    """The lockstep engine's kernels (a vector controller's periods, an environment's
    steps) run with MuJoCo's timers off too, and leave the package's clock in place."""
    import mujoco

    from armftc.sim.vector import Lockstep
    plant = armftc.make_plant("mujoco")
    plant.reset(eta=armftc.Helix()(0.0).eta)
    engine = Lockstep([plant], [armftc.Helix()], 0.02)
    try:
        for i in range(mujoco.mjtTimer.mjNTIMER):
            plant.data.timer[i].number = 0
            plant.data.timer[i].duration = 0.0
        while not engine.done:
            engine.observe()
            engine.advance(np.zeros((1, 4)))
    finally:
        engine.close()
    counted, seconds = _timed(plant)
    assert counted > 0 and seconds == 0.0
    assert mujoco.get_mjcb_time() is None
