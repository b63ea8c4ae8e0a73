"""Holes in the suite that ``mutmut run`` found (issue 18): behaviour no other fast test
checked. Each test asserts what the code is documented to do (an analytic value, an
invariant, the error a bad input gets and its message), not the current output.

Mutants argued equivalent instead are in docs/mutation-equivalents.md.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from armftc.vehicles.actuators import Thrusters
from armftc.model.environment import (DEFAULT_SENSOR_SIGMA, parse_current, parse_sensor_noise)
from armftc.model.hydrodynamics import Hydrodynamics
from armftc.model.params import AUVParams
from armftc.plants.base import Plant
from armftc.sim.factory import PlantOptions, make_vehicle_plant
from armftc.vehicles.vehicle import Vehicle
from armftc.vehicles.presets import preset

BLUE = "bluerov2-heavy"


@pytest.fixture(scope="module")
def thrusters():
    return Thrusters.from_vehicle(Vehicle.preset(BLUE))


# ----------------------------------------------------------------------------- environment
def test_parse_current_names_the_default_option_and_ignores_blanks():
    """The error names the flag the user typed (``--current`` unless told otherwise);
    spaces anywhere and empty items (a trailing comma) are ignored; the 5 m/s bound is
    inclusive."""
    with pytest.raises(ValueError, match=r"^--current: expected three"):
        parse_current("1,2")
    with pytest.raises(ValueError, match=r"^--drift: expected three"):
        parse_current("1,2", option="--drift")
    assert parse_current("0.1,0,0,") == (0.1, 0.0, 0.0)
    assert parse_current("0.1,,0,0") == (0.1, 0.0, 0.0)
    assert parse_current("- 0.1, , 0 , 0") == (-0.1, 0.0, 0.0)
    assert parse_current("3,4,0") == (3.0, 4.0, 0.0)          # |v| = 5 m/s exactly


def test_parse_sensor_noise_splits_at_the_first_equals_and_accepts_zero_sigma():
    """"x=1=2": the name is x and its value "1=2" is no number (not a name "x=1"); a zero
    standard deviation switches one channel's noise off."""
    with pytest.raises(ValueError, match=r"^--sensor-noise: x needs a number, got '1=2'"):
        parse_sensor_noise("x=1=2")
    n = parse_sensor_noise("x=0,r=0")
    assert n.sigma == (0.0,) + DEFAULT_SENSOR_SIGMA[1:7] + (0.0,)


# ----------------------------------------------------------------------------- actuators
def test_thrusters_wrench_is_B_times_the_thrusts(thrusters):
    """``wrench(thrust)`` is the body wrench B thrust, for every thruster alone and mixed."""
    for i in range(thrusters.n):
        f = np.zeros(thrusters.n)
        f[i] = 10.0
        np.testing.assert_allclose(thrusters.wrench(f), 10.0 * thrusters.B[:, i], atol=1e-12)
    f = np.arange(1, thrusters.n + 1) * np.array([1, -1] * (thrusters.n // 2))
    w = thrusters.wrench([int(v) for v in f])                  # any numbers, ints too
    assert w.shape == (6,) and w.dtype == np.float64
    np.testing.assert_allclose(w, thrusters.B @ f, atol=1e-12)


@pytest.mark.parametrize("hold", [None, (20.0, 5.0)])
def test_capacity_is_the_largest_command_along_each_axis(thrusters, hold):
    """capacity()[i] is the largest |tau_i| the allocation achieves with the other axes at
    0, on a layout whose X capacity differs from its Y capacity (the BlueROV2's B with its
    X row doubled), with and without the roll and pitch hold."""
    import dataclasses
    B = thrusters.B.copy()
    B[0] *= 2.0
    th = dataclasses.replace(thrusters, B=B, hold=hold)
    cap = th.capacity()
    assert cap.shape == (4,) and cap[0] > 1.5 * cap[1]
    for i in range(4):
        for sign in (1.0, -1.0):
            tau = np.zeros(4)
            tau[i] = sign * cap[i] * (1 - 1e-6)
            assert th.allocate(tau)[1] == 1.0, (i, sign)
            tau[i] = sign * cap[i] * (1 + 1e-3)
            assert th.allocate(tau)[1] < 1.0, (i, sign)


# ----------------------------------------------------------------------------- plants
def test_saturated_with_thrusters_is_every_commanded_axis_when_scaled():
    """With thrusters an axis is saturated when the allocation had to scale the command
    (scale < 1) and the axis was commanded (nonzero, 1 N included); an achievable command
    saturates nothing, even where the per-axis clip would have."""
    plant, _ = make_vehicle_plant("simplified", options=PlantOptions(
        vehicle=BLUE, actuators="thrusters"))
    cap = plant.thrusters.capacity()
    plant.step([0.9 * cap[0], 1.0, 0.0, 0.9 * cap[3]])       # each axis within, not together
    assert plant.allocation_scale < 1.0
    assert plant.saturated().tolist() == [True, True, False, True]
    plant.step([0.5 * cap[0], 1.0, 0.0, 0.0])                 # achievable
    assert plant.allocation_scale == 1.0
    assert plant.saturated().tolist() == [False, False, False, False]


def test_a_runs_saturation_counts_the_commanded_axes_of_every_scaled_step():
    """The run's saturation_fraction with thrusters (the loop's online statistics): a
    command held beyond what the thrusters give together is scaled at every step, so each
    commanded axis, 1 N included, is saturated at the same share of the steps and the axis
    commanded exactly 0 at none (a kernel that counted the axes with tau != 1 instead of
    tau != 0 survived every other test)."""
    import armftc

    class Hold(armftc.Controller):
        def __init__(self, tau):
            self.tau = np.asarray(tau, dtype=float)

        def __call__(self, t, state, ref):
            return self.tau

    plant, _ = make_vehicle_plant("simplified", options=PlantOptions(
        vehicle=BLUE, actuators="thrusters"))
    cap = plant.thrusters.capacity()
    r = armftc.simulate(plant, Hold([0.9 * cap[0], 1.0, 0.0, 0.9 * cap[3]]),
                        armftc.Constant((0.0, 0.0, 0.0, 0.0)), 0.1)
    sat = np.asarray(r.metrics["saturation_fraction"])
    assert plant.allocation_scale < 1.0
    assert sat[0] >= 0.9 and sat[1] == sat[0] and sat[3] == sat[0]
    assert sat[2] == 0.0


def test_the_4dof_plants_hold_asks_and_gets_no_roll_or_pitch_moment():
    """The 4-DOF plant never rolls or pitches (roll = pitch = p = q = 0), so the roll and
    pitch hold asks its thrusters for K = M = 0 and they deliver none: the set-points' and
    the lagging thrusts' wrench have no roll or pitch moment at any step, achievable or
    scaled down, while X, Y, Z and N follow the command. (A plant step handing the hold a
    nonzero roll, pitch or rate survived every other test.)"""
    plant, _ = make_vehicle_plant("simplified", options=PlantOptions(
        vehicle=BLUE, actuators="thrusters", hold=(20.0, 5.0)))
    th = plant.thrusters
    cap = th.capacity()
    scales = []
    for k in range(400):
        f = 0.3 if k < 200 else 1.5                          # achievable, then scaled
        tau = f * cap * np.array([0.6, -0.4, 0.5, 0.3])
        plant.step(tau)
        scales.append(plant.allocation_scale)
        asked = th.B @ plant.thrust_setpoint
        np.testing.assert_allclose(asked[[3, 4]], 0.0, atol=1e-9)
        np.testing.assert_allclose(plant.wrench_achieved[[3, 4]], 0.0, atol=1e-9)
        if scales[-1] == 1.0:
            np.testing.assert_allclose(asked[[0, 1, 2, 5]], tau, rtol=1e-9, atol=1e-9)
    assert scales[0] == 1.0 and max(scales[200:]) < 1.0


@pytest.mark.parametrize("plant_name", ["simplified", "mujoco"])
def test_allocation_scale_is_one_before_the_first_step(plant_name):
    """Nothing was scaled down before a step: the scale reads 1 on a new plant and after
    reset(), also when the last step before the reset had to scale its command."""
    plant, _ = make_vehicle_plant(plant_name, options=PlantOptions(
        vehicle=BLUE, actuators="thrusters"))
    assert plant.allocation_scale == 1.0
    cap = plant.thrusters.capacity()
    plant.step([2.0 * cap[0], 0.0, 0.0, 0.0])
    assert plant.allocation_scale < 1.0
    plant.reset()
    assert plant.allocation_scale == 1.0
    assert not plant.saturated().any()


class _Drifter(Plant):
    """A user's plant: a point moving at its commanded velocity, without armftc's effects
    (no ``_init_effects``, so no ``thrusters`` attribute)."""

    name = "drifter"

    def _reset(self, eta, nu):
        self._eta = eta.copy()

    def _integrate(self, tau):
        self._eta = self._eta + self.dt * tau
        self.tau_disturbance = np.zeros(4)

    @property
    def eta(self):
        return self._eta.copy()

    @property
    def eta_dot(self):
        return np.zeros(4)

    @property
    def nu(self):
        return np.zeros(4)


def test_saturated_of_a_plant_without_thrusters_is_the_per_axis_clip():
    """A plant of the user's own (no thrusters attribute) gets the ideal actuator: the
    command clipped at +-tau_max per axis, both signs, and saturated() says where."""
    plant = _Drifter(AUVParams())
    plant.reset()
    tmax = np.asarray(AUVParams().tau_max, dtype=float)
    plant.step([2.0 * tmax[0], 0.5 * tmax[1], -3.0 * tmax[2], 0.0])
    assert plant.saturated().tolist() == [True, False, True, False]
    applied = [tmax[0], 0.5 * tmax[1], -tmax[2], 0.0]         # clipped at +-tau_max
    np.testing.assert_array_equal(plant.tau_applied, applied)
    np.testing.assert_allclose(plant.eta, plant.dt * np.array(applied), rtol=1e-15)


def test_raise_status_raises_the_error_of_each_kernel_status():
    """Status 1: a MuJoCo warning; 2: the mass matrix with added mass not positive
    definite (LinAlgError with that message); anything else: divergence."""
    from armftc.errors import SimulationDivergedError
    plant, _ = make_vehicle_plant("mujoco")
    with pytest.raises(np.linalg.LinAlgError,
                       match="^joint-space mass matrix with added mass is not positive "
                             "definite$"):
        plant.raise_status(2, 0.5)
    for status in (3, 4):
        with pytest.raises(SimulationDivergedError) as info:
            plant.raise_status(status, 0.25)
        assert not isinstance(info.value, np.linalg.LinAlgError)
        assert info.value.t == 0.25


# ----------------------------------------------------------------------------- hydrodynamics
def test_hydrodynamics_shape_errors_name_the_argument():
    h = Hydrodynamics(AUVParams())
    for call, name in ((lambda: h.damping(np.zeros(5)), "nu"),
                       (lambda: h.added_mass_coriolis(np.zeros(5)), "nu"),
                       (lambda: h.nonacc_wrench(np.zeros(5), [0, 0, 1], np.zeros(6)), "nu"),
                       (lambda: h.nonacc_wrench(np.zeros(6), [0, 0, 1], np.zeros(5)), "force")):
        with pytest.raises(ValueError, match=rf"^{name}: expected shape \(6,\), found \(5,\)"):
            call()


# ----------------------------------------------------------------------------- controllers
def test_state_view_reads_and_writes_its_slice_of_the_state():
    """``state_view(lo, hi, doc)`` is a property over ``self._cs[lo:hi]``: reading gives a
    view of that slice, writing fills it, and the property carries ``doc``."""
    from armftc.controllers.compiled import state_view

    class Law:
        phi = state_view(2, 5, "the adaptive estimates")

        def __init__(self):
            self._cs = np.arange(8.0)

    law = Law()
    np.testing.assert_array_equal(law.phi, [2.0, 3.0, 4.0])
    law.phi = [7.0, 8.0, 9.0]
    np.testing.assert_array_equal(law._cs, [0, 1, 7, 8, 9, 5, 6, 7])
    law.phi[0] = -1.0                        # a view: writes reach the state
    assert law._cs[2] == -1.0
    assert Law.phi.__doc__ == "the adaptive estimates"


# ----------------------------------------------------------------------------- scenario
def test_make_vehicle_plant_defaults_to_the_presets_parameters():
    """Without ``params`` the plant and the vehicle get the preset's (the BlueROV2's, not
    the paper's default)."""
    for name in ("simplified", "mujoco"):
        plant, vehicle = make_vehicle_plant(name, vehicle=BLUE)
        assert plant.params == preset(BLUE).params != AUVParams()
        assert vehicle.params == preset(BLUE).params


@pytest.mark.parametrize("plant_name", ["mujoco", "simplified"])
def test_make_vehicle_plant_uses_the_given_model_and_its_thrusters(tmp_path, plant_name):
    """``model``: the vehicle is that MJCF, and the plant's thrusters are its own (here the
    BlueROV2's with the thrust limits halved), not the preset's: the 6-DOF plant's, and the
    simplified plant's, which allocates through the 6-DOF model's thrusters."""
    from pathlib import Path
    import armftc.vehicles.vehicle
    src = Path(armftc.vehicles.vehicle.model_path("bluerov2_heavy.xml")).parent
    for f in src.glob("*.xml"):
        text = f.read_text()
        if f.name == "bluerov2_actuators.xml":
            assert 'ctrlrange="-40.2 51.5"' in text
            text = text.replace('ctrlrange="-40.2 51.5"', 'ctrlrange="-20.1 25.75"')
        (tmp_path / f.name).write_text(text)
    model = tmp_path / "bluerov2_heavy.xml"
    opts = PlantOptions(vehicle=BLUE, model=model, actuators="thrusters")
    plant, vehicle = make_vehicle_plant(plant_name, options=opts)
    assert Path(vehicle.path) == model
    if plant_name == "mujoco":
        assert Path(plant.model_file) == model
    np.testing.assert_array_equal(plant.thrusters.hi, 25.75)
    np.testing.assert_array_equal(plant.thrusters.lo, -20.1)
    # the batch engine's factory builds the same plant
    from armftc.sim.batch import _plant_factory
    other = _plant_factory(plant_name, preset(BLUE).params, 1e-3, opts)(
        preset(BLUE).params)
    np.testing.assert_array_equal(other.thrusters.hi, 25.75)
    np.testing.assert_array_equal(other.thrusters.lo, -20.1)


# ----------------------------------------------------------------------------- metrics
def _acc(**values):
    from armftc.engine import loop as L
    acc = np.zeros(L.ACC_SIZE)
    acc[L.ACC_LAST_ABOVE] = -1.0
    acc[L.ACC_S_FINITE] = 1.0
    for name, v in values.items():
        at = getattr(L, "ACC_" + name.upper())
        acc[at:at + np.size(v)] = v
    return acc


def _result(error=None):
    from types import SimpleNamespace
    return SimpleNamespace(plant="p", controller="c", dt=0.125, control_dt=0.5, error=error)


def test_online_metrics_are_the_definitions_of_the_sums():
    """A run stopped after 4 of 6 planned steps (dt 0.5 s, from t0 = 10 s): the RMS over
    the 4 steps, the tail over the steps of the planned second half it reached (step 3
    only), the saturation share of the 4 steps, the effort sum times dt, the reaching
    time one step after the last step above the threshold (step 1), from t0."""
    from armftc.sim.metrics import online_metrics
    acc = _acc(sum_e2=[4.0, 16.0, 36.0, 64.0], tail_e2=[9.0, 1.0, 0.25, 4.0],
               max_e=[1.5, 2.5, 3.5, 4.5], sat=[1.0, 2.0, 0.0, 4.0],
               effort=[2.0, 4.0, 6.0, 8.0], max_rp=[0.1, 0.2], last_above=1.0)
    m = online_metrics(_result(), acc, 4, 6, t0=10.0, wall_time=0.5, reach_threshold=0.25)
    assert m["plant"] == "p" and m["controller"] == "c"
    assert m["duration_s"] == 2.0 and m["dt_s"] == 0.125 and m["control_dt_s"] == 0.5
    assert m["rms_error"] == [1.0, 2.0, 3.0, 4.0]
    assert m["rms_error_tail"] == [3.0, 1.0, 0.5, 2.0]
    assert m["max_abs_error"] == [1.5, 2.5, 3.5, 4.5]
    assert m["saturation_fraction"] == [0.25, 0.5, 0.0, 1.0]
    assert m["control_effort"] == [1.0, 2.0, 3.0, 4.0]
    assert m["max_abs_roll_pitch_rad"] == [0.1, 0.2]
    assert m["reaching_time_s"] == 11.0 and m["reach_threshold"] == 0.25
    assert m["wall_time_s"] == 0.5 and m["realtime_factor"] == 4.0
    assert m["completed"] is False
    # the whole planned run: its tail is steps 3..5 of 6
    acc6 = _acc(sum_e2=[6.0] * 4, tail_e2=[12.0] * 4, last_above=-1.0)
    m6 = online_metrics(_result(), acc6, 6, 6, t0=10.0, wall_time=0.0)
    assert m6["rms_error"] == [1.0] * 4 and m6["rms_error_tail"] == [2.0] * 4
    assert m6["completed"] is True and m6["realtime_factor"] is None
    assert m6["reach_threshold"] == 0.05                      # the default, as compute_metrics
    assert m6["reaching_time_s"] == 10.0                      # never above: from the start
    assert online_metrics(_result(error="x"), acc6, 6, 6, t0=0.0,
                          wall_time=1.0)["completed"] is False


def test_online_metrics_edge_cases():
    """Above the threshold at the last step, or a non-finite s: no reaching time; a run
    stopped before the planned second half: no tail (NaN); no step at all: NaN RMS and
    None for the per-step maxima and shares."""
    from armftc.sim.metrics import online_metrics
    m = online_metrics(_result(), _acc(last_above=3.0), 4, 6, t0=0.0, wall_time=1.0)
    assert m["reaching_time_s"] is None
    m = online_metrics(_result(), _acc(last_above=2.0, s_finite=0.0), 4, 6, t0=0.0,
                       wall_time=1.0)
    assert m["reaching_time_s"] is None
    # 7 planned steps: the second half starts at step 7 // 2 = 3, so 4 steps reach 1 of it
    m = online_metrics(_result(), _acc(tail_e2=[9.0] * 4), 4, 7, t0=0.0, wall_time=1.0)
    assert m["rms_error_tail"] == [3.0] * 4
    m = online_metrics(_result(), _acc(sum_e2=[1.0] * 4), 2, 6, t0=0.0, wall_time=1.0)
    assert m["rms_error"] == [np.sqrt(0.5)] * 4
    assert all(np.isnan(v) for v in m["rms_error_tail"]) and len(m["rms_error_tail"]) == 4
    m = online_metrics(_result(), _acc(last_above=0.0), 4, 6, t0=2.0, wall_time=1.0)
    assert m["reaching_time_s"] == 2.5                        # above at step 0 only
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")                         # no 0 / 0 on an empty run
        m = online_metrics(_result(), _acc(), 0, 6, t0=0.0, wall_time=1.0)
    assert all(np.isnan(v) for v in m["rms_error"]) and len(m["rms_error"]) == 4
    assert m["max_abs_error"] == [None] * 4 and m["saturation_fraction"] == [None] * 4
    assert m["max_abs_roll_pitch_rad"] == [None] * 2 and m["reaching_time_s"] is None
    assert m["duration_s"] == 0.0 and m["control_effort"] == [0.0] * 4


def test_mujoco_divergence_is_reported_at_the_end_of_the_failing_step():
    """A step that diverges (here a NaN disturbance from t = 0.05 s, MuJoCo's bad-qacc
    warning) raises with the time the step was advancing to, t + dt, and the plant's
    clock still at the step's start."""
    import armftc
    from armftc.errors import SimulationDivergedError
    plant = armftc.make_plant("mujoco", dt=0.01)
    plant.disturbance = lambda t, eta, nu: np.full(4, np.nan) if t >= 0.0499 else np.zeros(4)
    plant.reset()
    with pytest.raises(SimulationDivergedError, match="MuJoCo warning") as info:
        for _ in range(20):
            plant.step(np.zeros(4))
    assert plant.t == pytest.approx(0.05)
    assert info.value.t == pytest.approx(0.06)


def test_compiled_controller_hands_the_kernel_float64_constants():
    """``ControllerKernel.params`` is documented as float64 constants: integer law
    parameters are converted."""
    import numba
    from armftc.controllers.compiled import CompiledController

    @numba.njit
    def law(t, eta, eta_dot, nu, ref_eta, ref_dot, ref_ddot, tau_max, params, state, tau):
        for i in range(4):
            tau[i] = params[i]
        return 0

    class Const(CompiledController):
        name = "const"

    Const.law = staticmethod(law)
    c = Const(law_params=[1, 2, 3, 4], state_size=4)
    k = c.kernel()
    assert k.params.dtype == np.float64 and k.params.tolist() == [1.0, 2.0, 3.0, 4.0]


def test_compiled_controller_rejects_an_empty_telemetry_slice():
    """Every telemetry entry must be a nonempty slice inside the state."""
    import numba
    from armftc.controllers.compiled import CompiledController

    @numba.njit
    def law(t, eta, eta_dot, nu, ref_eta, ref_dot, ref_ddot, tau_max, params, state, tau):
        return 0

    for layout in ({"s": (2, 2)}, {"s": (0, 4), "x": (3, 9)}, {"s": (0, 4), "x": (5, 3)}):
        class Bad(CompiledController):
            name = "bad"
            telemetry_layout = layout
        Bad.law = staticmethod(law)
        with pytest.raises(ValueError, match=r"^Bad.telemetry_layout\["):
            Bad(law_params=[0.0], state_size=8)


@pytest.mark.parametrize("wrench", ["xfrc", "qfrc"])
def test_mujoco_plant_reports_and_uses_its_wrench_path(wrench):
    """``wrench_path`` is the option given, and the hydrodynamic wrench is where it says:
    in the body's xfrc_applied (qfrc_applied left 0) or in qfrc_applied (xfrc left 0)."""
    import armftc
    plant = armftc.make_plant("mujoco", wrench=wrench)
    assert plant.wrench_path == wrench
    plant.reset(nu=[0.5, 0.2, 0.1, 0.3])
    plant.step([10.0, 0.0, 0.0, 1.0])
    xfrc = plant.data.xfrc_applied[plant.vehicle.body_id]
    qfrc = plant.data.qfrc_applied
    used, unused = (xfrc, qfrc) if wrench == "xfrc" else (qfrc, xfrc)
    assert np.any(used != 0.0) and np.all(unused == 0.0)


def test_a_single_actuators_force_joins_the_coupled_solve(tmp_path):
    """A model with one actuator (here the BlueROV2 with only t1, made a constant 5 N push
    by an affine bias) on the ideal actuator: MuJoCo applies that force, and the coupled
    solve includes it, so MuJoCo's qacc still equals the solved one."""
    from pathlib import Path
    import armftc.vehicles.vehicle
    from armftc.plants.mujoco import MujocoPlant
    src = Path(armftc.vehicles.vehicle.model_path("bluerov2_heavy.xml")).parent
    for f in src.glob("*.xml"):
        text = f.read_text()
        if f.name == "bluerov2_actuators.xml":
            blocks = re.findall(r'    <general name="t\d".*?/>\n', text, re.S)
            assert len(blocks) == 8
            for b in blocks[1:]:
                text = text.replace(b, "")
            text = text.replace('biastype="none"', 'biastype="affine" biasprm="5 0 0"')
        text = text.replace(' act="0 0 0 0 0 0 0 0"', ' act="0"')
        (tmp_path / f.name).write_text(text)
    v = Vehicle.load(tmp_path / "bluerov2_heavy.xml", params=preset(BLUE).params)
    assert v.model.nu == 1
    plant = MujocoPlant(vehicle=v)
    plant.step(np.zeros(4))
    assert np.linalg.norm(plant.data.qfrc_actuator) > 4.0
    np.testing.assert_allclose(plant.data.qacc, plant.qacc_solved, rtol=1e-9, atol=1e-12)


def test_sensor_noise_keeps_the_checked_tuples_and_names_the_field():
    from armftc.model.environment import SensorNoise
    n = SensorNoise(sigma=np.full(8, 0.5), bias=[1] * 8)
    assert n.sigma == (0.5,) * 8 and type(n.sigma) is tuple
    assert n.bias == (1.0,) * 8 and type(n.bias) is tuple and type(n.bias[0]) is float
    assert n == SensorNoise(sigma=(0.5,) * 8, bias=(1.0,) * 8)
    with pytest.raises(ValueError, match=r"^sensor noise sigma: expected 8 values"):
        SensorNoise(sigma=[1] * 7)
    with pytest.raises(ValueError, match=r"^sensor noise bias: expected 8 values"):
        SensorNoise(bias=[1] * 7)


def _models_copy(tmp_path, edit):
    from pathlib import Path
    import armftc.vehicles.vehicle
    src = Path(armftc.vehicles.vehicle.model_path("bluerov2_heavy.xml")).parent
    for f in src.glob("*.xml"):
        (tmp_path / f.name).write_text(edit(f.name, f.read_text()))
    return tmp_path / "bluerov2_heavy.xml"


def test_thrusters_with_different_lags_are_rejected(tmp_path):
    """armftc models one lag for all thrusters: 0.1 s and 0.5 s in one model is an error."""
    def edit(name, text):
        if name == "bluerov2_actuators.xml":
            return text.replace('dynprm="0.1"', 'dynprm="0.5"', 1)
        return text
    v = Vehicle.load(_models_copy(tmp_path, edit), params=preset(BLUE).params)
    with pytest.raises(ValueError, match="different time constants"):
        Thrusters.from_vehicle(v)


@pytest.mark.parametrize("tc", ["0", "1.5e-15", "0.02"])
def test_the_4dof_plants_lag_is_mujocos_filterexact_at_any_time_constant(tmp_path, tc):
    """MuJoCo's filterexact lag takes the time constant at least mjMINVAL (1e-15 s), so a
    model with no lag (0) or a near-zero one has its thrust at the clamped set-point within
    the step; the 4-DOF plant's own lag must give MuJoCo's thrusts bit for bit at any time
    constant, as it does at the BlueROV2's 0.1 s."""
    from armftc.plants.mujoco import MujocoPlant
    from armftc.plants.simplified import SimplifiedPlant

    def edit(name, text):
        return text.replace('dynprm="0.1"', f'dynprm="{tc}"') \
            if name == "bluerov2_actuators.xml" else text
    v = Vehicle.load(_models_copy(tmp_path, edit), params=preset(BLUE).params)
    th = Thrusters.from_vehicle(v)
    assert th.time_constant == float(tc)
    mj = MujocoPlant(vehicle=v, thrusters=th)
    sp = SimplifiedPlant(v.params, thrusters=th)
    mj.reset()
    sp.reset()
    rng = np.random.default_rng(3)
    cap = th.capacity()
    for k in range(60):
        tau = rng.uniform(-1.3, 1.3, 4) * cap
        mj.step(tau)
        sp.step(tau)
        np.testing.assert_array_equal(mj.thrust, sp.thrust)
        if float(tc) < 1e-3:                # no lag to speak of: the set-point itself
            np.testing.assert_allclose(sp.thrust, sp.thrust_setpoint, rtol=1e-12,
                                       atol=1e-12)


def test_a_python_disturbance_with_thrusters_alone_is_refused():
    """The Python-disturbance path of the RK4 plant has neither thrusters nor a current:
    either one alone is refused (not silently run on the ideal actuator)."""
    from armftc.model.environment import Current
    from armftc.plants.simplified import SimplifiedPlant
    th = Thrusters.from_vehicle(Vehicle.preset(BLUE))
    for kw in (dict(thrusters=th), dict(current=Current((0.1, 0.0, 0.0)))):
        plant = SimplifiedPlant(preset(BLUE).params, disturbance=lambda t, e, q: np.zeros(4),
                                **kw)
        plant.reset()
        with pytest.raises(ValueError, match="a Python disturbance runs on the ideal actuator"):
            plant.step([1.0, 0.0, 0.0, 0.0])


def test_set_params_writes_only_the_vehicles_body():
    import dataclasses
    plant, _ = make_vehicle_plant("mujoco", vehicle=BLUE)
    before = plant.model.body_mass.copy()
    b = plant.vehicle.body_id
    plant.set_params(dataclasses.replace(preset(BLUE).params, mass=14.0))
    assert plant.model.body_mass[b] == 14.0
    others = np.arange(plant.model.nbody) != b
    np.testing.assert_array_equal(plant.model.body_mass[others], before[others])


@pytest.mark.parametrize("plant_name", ["simplified", "mujoco"])
def test_reset_clears_the_thrusters_set_points_and_thrusts(plant_name):
    """After a run, reset() puts the thrusters back at rest: no set-point, no thrust, no
    wrench."""
    plant, _ = make_vehicle_plant(plant_name, options=PlantOptions(
        vehicle=BLUE, actuators="thrusters"))
    for _ in range(5):
        plant.step([200.0, 50.0, -30.0, 10.0])
    assert np.any(plant.thrust_setpoint != 0.0) and np.any(plant.thrust != 0.0)
    plant.reset()
    np.testing.assert_array_equal(plant.thrust_setpoint, 0.0)
    np.testing.assert_array_equal(plant.thrust, 0.0)
    np.testing.assert_array_equal(plant.wrench_achieved, 0.0)


def test_current_keeps_the_checked_velocity_and_accepts_short_time_constants():
    from armftc.model.environment import Current
    from armftc.plants.simplified import SimplifiedPlant
    c = Current(velocity=[1, 0, 0], time_constant=0.5, sigma=0.1)
    assert c.velocity == (1.0, 0.0, 0.0) and type(c.velocity) is tuple
    assert c == Current((1.0, 0.0, 0.0), time_constant=0.5, sigma=0.1) and hash(c) == hash(
        Current((1.0, 0.0, 0.0), time_constant=0.5, sigma=0.1))
    with pytest.raises(ValueError, match=r"^current velocity: expected 3 values"):
        Current(velocity=(1.0, 2.0))
    # a plant feels its current from construction on, before any reset
    plant = SimplifiedPlant(AUVParams(), current=Current((0.2, -0.1, 0.0)))
    np.testing.assert_array_equal(plant.current_velocity, [0.2, -0.1, 0.0])


@pytest.mark.parametrize("law", ["armftc", "rise"])
def test_the_laws_integrals_are_the_sums_of_their_integrands(law):
    """Each law's integral state is the rectangle-rule sum of its integrand over the earlier
    control steps (ARM-FTC: the error e; RISE: (ks + 1) a2 e2 + b sign(e2), e2 its s),
    rebuilt here from the logged rows. The run holds x exactly on its set-point, so that the
    law's scratch next to its clock flag is exactly 0 from the second call on: a clock that
    read its flag from there (one index off) would see every call as the first and never
    integrate."""
    import armftc
    from armftc.controllers import RISEGains, make_controller

    dt = 0.01
    plant = armftc.make_plant("simplified", dt=dt)
    ref = armftc.Constant((0.0, 0.5, 0.2, 0.0))
    r = armftc.simulate(plant, make_controller(law), ref, 1.0, eta0=(0.0, 0.0, 0.0, 0.0))
    e = r.e
    assert np.all(e[:, 0] == 0.0) and np.all(np.abs(e[-1, 1:3]) > 0.0)
    if law == "armftc":
        integrand = e
    else:
        g = RISEGains()
        s = r.telemetry["s"]
        integrand = (g.ks + 1.0) * g.a2 * s + g.b * np.sign(s)
    expect = np.zeros_like(integrand)
    for k in range(1, len(expect)):
        expect[k] = expect[k - 1] + dt * integrand[k - 1]
    np.testing.assert_allclose(r.telemetry["integral"], expect, rtol=1e-12, atol=1e-15)
    assert np.all(np.abs(expect[-1, 1:3]) > 1e-3)


# ----------------------------------------------------------------------------- the moved tree
def test_regressor_refuses_a_scalar_or_a_short_vector_naming_the_argument():
    """Each of q, eta_dot_r, eta_ddot_r must end in an axis of 4: a scalar or a 3-vector is
    a ValueError that names the argument (not an IndexError from inside)."""
    from armftc.model.regressor import regressor
    good = np.zeros(4)
    for i, name in enumerate(("q", "eta_dot_r", "eta_ddot_r")):
        for bad in (0.0, np.zeros(3)):
            args = [good, good, good]
            args[i] = bad
            with pytest.raises(ValueError, match=rf"^{name}: expected shape \(\.\.\., 4\)"):
                regressor(0.0, *args)


def test_plant_builder_defaults_dof_and_the_vehicle_of_each_call():
    """plant_builder without options builds the paper's vehicle at dt = 1 ms; the 4-DOF
    MuJoCo plant loads the 4-DOF model; build(p) is the vehicle p (a plant of its own per
    call, or one per thread with per_thread)."""
    import dataclasses
    import threading
    from armftc.sim.factory import plant_builder
    build, vehicle = plant_builder("mujoco")
    plant = build(vehicle.params)
    assert plant.dt == 1e-3 and vehicle.params == preset("paper").params
    assert build(vehicle.params) is not plant                 # one plant per call
    heavy = dataclasses.replace(vehicle.params, mass=vehicle.params.mass * 1.3)
    other = build(heavy)
    assert other.params == heavy
    assert other.model.body_mass[vehicle.body_id] == pytest.approx(heavy.mass)
    b4, v4 = plant_builder("mujoco-4dof")
    assert b4(v4.params).model.nv == 4 and v4.model.nv == 4
    per, pv = plant_builder("mujoco", per_thread=True)
    a = per(pv.params)
    b = per(heavy)
    assert a is b and b.params == heavy                      # the thread's one plant
    seen = []
    t = threading.Thread(target=lambda: seen.append(per(pv.params)))
    t.start()
    t.join()
    assert seen[0] is not a and seen[0].params == pv.params


def test_write_params_moves_a_cg_site_that_is_the_models_first_site():
    import mujoco
    from armftc.vehicles.vehicle import write_params
    model = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body name="hull"><freejoint/><site name="cg"/>'
        '<site name="other" pos="0.3 0 0"/><geom type="sphere" size="0.1" mass="2"/>'
        '</body></worldbody></mujoco>')
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "cg") == 0
    params = AUVParams(cg=(0.01, -0.02, -0.05))
    write_params(model, 1, params)
    np.testing.assert_array_equal(model.site_pos[0], params.cg)
    np.testing.assert_array_equal(model.site_pos[1], (0.3, 0.0, 0.0))


def test_markdown_table_is_the_docs_header_with_defaults_for_missing_cells():
    """format_markdown writes the header docs/results.md holds (its tables are this
    command's output) and, for a row without roll/pitch or outcome, "0.0, 0.0" and "-"."""
    from pathlib import Path
    from armftc.sim.metrics import format_markdown
    row = {"plant": "simplified", "controller": "known", "rms_error": [0.1, 0.2, 0.3, 0.4],
           "rms_error_tail": [0.3, 0.4, 0.0, 0.1], "reaching_time_s": None,
           "saturation_fraction": [0.0, 0.5, 0.0, 0.25]}
    lines = format_markdown([row]).splitlines()
    docs = (Path(__file__).resolve().parents[1] / "docs" / "results.md").read_text()
    header = [ln for ln in docs.splitlines() if ln.startswith("| plant | controller | RMS e")]
    assert header and all(h == lines[0] for h in header)
    assert lines[1] == "|---" * 9 + "|"
    assert lines[2] == ("| simplified | known | 0.1, 0.2, 0.3 | 0.4 | 0.5 | never "
                        "| 0, 50, 0, 25 | 0.0, 0.0 | - |")


def test_the_bluerov2_preset_is_the_published_vehicle():
    """The BlueROV2 Heavy's parameters against von Benzon et al. (2022) Table A1 as
    models/README.md transcribes it, its weight and buoyancy (0.98 N heavy at g = 9.81),
    and its tau_max against what the MJCF's eight thrusters deliver along each axis."""
    from armftc.vehicles.presets import _bluerov2_heavy
    p = _bluerov2_heavy()
    assert p.mass == 13.5 and p.inertia == (0.26, 0.23, 0.37)
    assert p.added_mass == (6.36, 7.12, 18.68, 0.189, 0.135, 0.222)
    assert p.linear_damping == (13.7, 0.0, 33.0, 0.0, 0.8, 0.0)
    assert p.quadratic_damping == (141.0, 217.0, 190.0, 1.19, 0.47, 1.5)
    assert p.cg == (0.0, 0.0, -0.01) and p.gravity == 9.81
    assert p.buoyancy == pytest.approx(1000.0 * 9.81 * 0.0134, rel=1e-15)
    assert p.mass * p.gravity - p.buoyancy == pytest.approx(0.98, abs=0.005)
    th = Thrusters.from_vehicle(Vehicle.preset(BLUE))
    np.testing.assert_allclose(p.tau_max, th.capacity(), rtol=1e-9)


def test_dead_reckoning_without_a_control_period_is_refused():
    # kernel mutant loop.py:navigation_arrays control_dt's default 0.0 -> 1.0: dead reckoning
    # would then integrate at 1 s steps whatever the control rate; the caller must say it
    from armftc.engine.layout import NAV_DR, NAV_DT
    from armftc.engine.loop import navigation_arrays
    with pytest.raises(ValueError, match="control period"):
        navigation_arrays(dead_reckoning=True)
    with pytest.raises(ValueError, match="control period"):
        navigation_arrays(dead_reckoning=True, control_dt=-0.01)
    nav, _, _ = navigation_arrays(dead_reckoning=True, control_dt=0.02)
    assert nav[NAV_DR] == 1.0 and nav[NAV_DT] == 0.02
    assert navigation_arrays()[0][NAV_DR] == 0.0
