"""Invariants and independent facts (issue 18, first part).

Each test checks the plants against something that does not come from a second code path
that could share a bug: a symmetry of the physics (a uniform, constant current is a change
of inertial frame), the limits written in the compiled MJCF, the statistics of the
Gauss-Markov process, the sign of a restoring moment, the force MuJoCo itself applies.

The plants are driven directly (``plant.step`` with a given body command, no controller),
so that no control law is under test. For each test the docstring records the bug planted
in a scratch copy of the package (``PYTHONPATH=<copy> NUMBA_CACHE_DIR=<fresh>``), and what
the test measured with it; every test passes without it.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from armftc.engine import effects as E
from armftc.model.environment import Current
from armftc.sim.factory import PlantOptions, make_vehicle_plant
from armftc.vehicles.vehicle import Vehicle
from armftc.vehicles.presets import preset

BLUE = "bluerov2-heavy"

#: the water's world velocity of the Galilean tests (m/s)
VC = np.array([0.3, -0.2, 0.1])


# ----------------------------------------------------------------------------- helpers
def _plant(name, vehicle=BLUE, *, actuators="ideal", hold=None, current=None, dt=1e-3,
           params=None):
    opts = PlantOptions(vehicle=vehicle, actuators=actuators, hold=hold,
                        current=None if current is None else tuple(float(v) for v in current))
    plant, _ = make_vehicle_plant(name, params, dt=dt, options=opts)
    return plant


def _yaw_matrix(psi):
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rotation(plant):
    """World-from-body rotation of the vehicle now: MuJoCo's own ``xmat`` on the MuJoCo
    plants, the yaw's rotation on the 4-DOF model."""
    if plant.name == "simplified":
        return _yaw_matrix(plant.eta[3])
    return plant.data.xmat[plant._body].reshape(3, 3).copy()


def _open_loop_wrench(t, scale):
    """A body command [X, Y, Z, N] that varies in time only (no feedback): it translates the
    vehicle on every axis and yaws it through several radians in 4 s."""
    return scale * np.array([25.0 * math.sin(0.9 * t) + 10.0, 20.0 * math.cos(1.3 * t),
                             15.0 * math.sin(0.7 * t + 0.3), 6.0 * math.sin(1.1 * t) + 2.0])


def _fly(name, vehicle, actuators, hold, vc, dt, duration=4.0):
    """Fly the open-loop command from pose (1, -0.5, 0.2, 0.4 rad) with the velocity
    relative to the water nu_r0 (on the 6-DOF plant with roll and pitch rates, so that it
    rolls and pitches), in water moving at ``vc`` (None: still). Returns, every 0.1 s,
    the position relative to the water, position - V_c t, the attitude (quaternion), the
    body velocity relative to the water nu - [R^T V_c; 0] and the thrusts; and the largest
    |roll|, |pitch| and yaw change of the run."""
    plant = _plant(name, vehicle, actuators=actuators, hold=hold, current=vc, dt=dt)
    v = np.zeros(3) if vc is None else np.asarray(vc, dtype=float)
    psi0 = 0.4
    six = name == "mujoco"
    nu_r0 = (np.array([0.2, -0.1, 0.05, 0.3, -0.2, 0.25]) if six
             else np.array([0.2, -0.1, 0.05, 0.25]))
    nu0 = nu_r0.copy()
    nu0[:3] += _yaw_matrix(psi0).T @ v
    plant.reset(eta=(1.0, -0.5, 0.2, psi0), nu=nu0)
    scale = 3.0 if vehicle == "paper" else 1.0
    n = int(round(duration / dt))
    every = int(round(0.1 / dt))
    out = {"pos": [], "quat": [], "nu_r": [], "thrust": []}
    rp = np.zeros(2)
    for k in range(n):
        plant.step(_open_loop_wrench(k * dt, scale))
        rp = np.maximum(rp, np.abs(plant.rpy[:2]))
        if (k + 1) % every == 0:
            R = _rotation(plant)
            nu_r = plant.nu.copy()
            nu_r[:3] -= R.T @ v
            out["pos"].append(plant.position - v * plant.t)
            out["quat"].append(plant.quat)
            out["nu_r"].append(nu_r)
            out["thrust"].append(np.zeros(1) if plant.thrust is None else plant.thrust)
    out = {k: np.array(a) for k, a in out.items()}
    out["roll_pitch"] = rp
    out["yaw_turned"] = abs(plant.eta[3] - psi0)
    return out


def _gap(a, b):
    """The largest difference of position (m), attitude (quaternion), relative velocity
    (m/s, rad/s) and thrust (N) between two runs."""
    return {k: float(np.abs(a[k] - b[k]).max()) for k in ("pos", "quat", "nu_r", "thrust")}


def _site_matrix(model, body):
    """(6, nu) body wrench [X, Y, Z, K, M, N] at the body origin per unit control of each
    actuator, from the compiled model's site frames, gear and gain at its reference pose:
    the force gain * R_site gear[:3] at the site position r, the moment r x F plus
    gain * R_site gear[3:] (written out here, not the package's actuator_matrix)."""
    d = mujoco.MjData(model)
    mujoco.mj_forward(model, d)
    Rb = d.xmat[body].reshape(3, 3)
    out = np.zeros((6, model.nu))
    for i in range(model.nu):
        assert model.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_SITE
        assert model.actuator_gaintype[i] == mujoco.mjtGain.mjGAIN_FIXED
        assert model.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_NONE
        s = model.actuator_trnid[i, 0]
        Rs = Rb.T @ d.site_xmat[s].reshape(3, 3)
        gain = model.actuator_gainprm[i, 0]
        f = gain * Rs @ model.actuator_gear[i, :3]
        r = Rb.T @ (d.site_xpos[s] - d.xpos[body])
        out[:3, i] = f
        out[3:, i] = np.cross(r, f) + gain * Rs @ model.actuator_gear[i, 3:]
    return out


def _force_limits(model):
    """(lo, hi) of each actuator's force (N) from the compiled model: gain * ctrlrange
    (activation follows the clamped control), clipped by forcerange where limited."""
    assert np.all(model.actuator_ctrllimited == 1)
    gain = model.actuator_gainprm[:, 0]
    lo = gain * model.actuator_ctrlrange[:, 0]
    hi = gain * model.actuator_ctrlrange[:, 1]
    lim = model.actuator_forcelimited == 1
    lo[lim] = np.maximum(lo[lim], model.actuator_forcerange[lim, 0])
    hi[lim] = np.minimum(hi[lim], model.actuator_forcerange[lim, 1])
    return lo, hi


# ----------------------------------------------------------------------------- Galilean
#: (plant, vehicle, actuators, hold) of the Galilean tests
MUJOCO_CASES = [("mujoco", "paper", "ideal", None), ("mujoco", BLUE, "ideal", None),
                ("mujoco", BLUE, "thrusters", None), ("mujoco", BLUE, "thrusters", (20.0, 5.0)),
                ("mujoco-4dof", "paper", "ideal", None), ("mujoco-4dof", BLUE, "ideal", None),
                ("mujoco-4dof", BLUE, "thrusters", None)]
SIMPLIFIED_CASES = [("simplified", "paper", "ideal", None),
                    ("simplified", BLUE, "ideal", None),
                    ("simplified", BLUE, "thrusters", None)]


def _case_id(c):
    return "-".join([c[0], c[1], c[2]] + (["hold"] if c[3] else []))


def _check_motion(name, still):
    """The run really turns: yaw through more than a radian, and on the 6-DOF plant roll
    and pitch too (else the rotating-frame terms would not be exercised)."""
    assert still["yaw_turned"] > 1.0
    if name == "mujoco":
        assert still["roll_pitch"].min() > 0.02, still["roll_pitch"]


@pytest.mark.parametrize("case", MUJOCO_CASES, ids=_case_id)
def test_constant_current_is_a_change_of_frame_on_mujoco(case):
    """A uniform, constant current V_c = (0.3, -0.2, 0.1) m/s is a Galilean change of
    frame: under the same open-loop body command (time-varying, yawing the vehicle through
    radians, and on the 6-DOF plant rolling and pitching it), the run in the current from
    the velocity relative to the water nu_r0 flies, relative to the water, the still-water
    run from nu_r0: position(t) - V_c t, attitude and nu - [R^T V_c; 0] equal, and so are
    the thrusts (set from the attitude and rates with the roll and pitch hold). Drag and
    restoring forces see only attitude and relative velocity; the added mass reacts to
    d/dt (R^T V_c) = -omega x R^T V_c, which is what keeps the vehicle in step with the
    water while it turns.

    On the MuJoCo plants this holds to round-off: MuJoCo's semi-implicit Euler steps the
    world-frame linear velocity (free joint; slides on the 4-DOF model), so subtracting
    V_c is an affine change of variables that the discrete map commutes with, and the
    accelerations are the same function of attitude and relative velocity. Measured over
    4 s at dt = 2 ms (the runs yaw through 2.2 to 7.4 rad; roll and pitch reach 0.5 to
    1.3 rad on the 6-DOF plant, 0.03 to 0.04 rad with the hold): at most 1.7e-14 m in
    relative position, 1.9e-15 in the quaternion, 7.6e-15 m/s in relative velocity,
    1.8e-14 N in thrust, and the same 1e-14 level at dt = 4 and 1 ms (no dependence on dt:
    not a truncation error). Bars: 1e-11 (1e-9 N for thrusts).

    Planted bug: the sign of the current's body-frame rate flipped in
    ``kernels.mj_plant_step`` (``nudc[i] += omega x v_c`` instead of ``-=``, all three
    components): every case fails; after 4 s the relative position differs by 0.38 m
    (paper, 6-DOF), 0.31 / 0.26 / 0.22 m (BlueROV2 6-DOF ideal / thrusters / with the
    hold), 0.48 m (paper, 4-DOF) and 0.21 m (BlueROV2 4-DOF), the quaternion by up to 0.19,
    the relative velocity by 0.14 to 0.53 m/s. Flipping the x component alone fails every
    case (0.09 to 0.37 m); the z component alone (p v_cy - q v_cx) fails the four 6-DOF
    cases (0.005 to 0.17 m) and cannot show on the 4-DOF model, where p = q = 0.
    """
    name, vehicle, actuators, hold = case
    dt = 2e-3
    moving = _fly(name, vehicle, actuators, hold, VC, dt)
    still = _fly(name, vehicle, actuators, hold, None, dt)
    _check_motion(name, still)
    gap = _gap(moving, still)
    assert gap["pos"] < 1e-11, gap
    assert gap["quat"] < 1e-11, gap
    assert gap["nu_r"] < 1e-11, gap
    assert gap["thrust"] < 1e-9, gap


@pytest.mark.parametrize("case", SIMPLIFIED_CASES, ids=_case_id)
def test_constant_current_is_a_change_of_frame_on_the_4dof_model(case):
    """The Galilean test above on the 4-DOF model (RK4 on [eta, q], q the absolute body
    velocity). Here the equality is not exact in discrete time: the change of variables
    q_r = q - R(psi)^T V_c is nonlinear in psi, and RK4 commutes only with affine changes of
    variables, so the two runs differ at RK4's own order, dt^4 (not first order, and far
    below any physical effect). Measured over 4 s, relative position at dt = 4 / 2 / 1 ms:
    8.7e-11 / 5.4e-12 / 3.4e-13 m (BlueROV2, thrusters; 9.0e-11 / 5.6e-12 / 3.5e-13 m
    ideal), 3.4e-12 / 2.3e-13 / 2.8e-14 m (paper); relative velocity 3.0e-10 / 1.9e-11 /
    1.2e-12 m/s (BlueROV2), 2.5e-12 / 1.5e-13 / 8.8e-15 m/s (paper): the gap falls by
    14.6 to 16.3 from 4 to 2 ms (16 for fourth order). Bars: below 1e-11 at 1 ms in
    position, yaw, relative velocity and thrust, and a fall by more than 10 from 4 to 2 ms
    in position and relative velocity (a first-order difference would fall by 2, a
    modelling error not at all).

    Planted bug: the sign of the current's body-frame rate flipped in
    ``kernels.model4_relative`` (``out[0] += -r v_cy``, ``out[1] += r v_cx``): every case
    fails; after 4 s the relative position differs by 0.57 m (paper) and 0.78 / 0.79 m
    (BlueROV2 ideal / thrusters), the relative velocity by 0.45 to 0.61 m/s, the same at
    every dt (0.566 / 0.567 / 0.568 m at 4 / 2 / 1 ms on the paper's vehicle).
    """
    name, vehicle, actuators, hold = case
    gaps = {}
    for dt in (4e-3, 2e-3, 1e-3):
        moving = _fly(name, vehicle, actuators, hold, VC, dt)
        still = _fly(name, vehicle, actuators, hold, None, dt)
        _check_motion(name, still)
        gaps[dt] = _gap(moving, still)
    fine = gaps[1e-3]
    assert max(fine.values()) < 1e-11, gaps
    for k in ("pos", "nu_r"):
        assert gaps[4e-3][k] > 10 * gaps[2e-3][k], gaps


# ----------------------------------------------------------------------------- thrusters
def _vertex_patterns(B4, lo, hi, seed=3, pairs=2):
    """Thrust patterns at vertices of the attainable set {B4 u : lo <= u <= hi}: for a
    generic direction n, u_i = hi_i where b_i . n > 0 and lo_i where < 0 maximizes n . B4 u
    uniquely, so a command 5 B4 u lies outside the set on the ray through that vertex and
    the direction-preserving allocation can reach it only with every thruster at that
    limit. n and -n give the opposite pattern: each thruster at its forward limit in one
    and at its reverse limit in the other."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(pairs):
        n = rng.normal(size=B4.shape[0])
        for nn in (n, -n):
            p = B4.T @ nn
            assert np.all(np.abs(p) > 1e-3)              # generic: a unique vertex
            out.append(np.where(p > 0, hi, lo))
    return out


@pytest.mark.parametrize("name", ["simplified", "mujoco-4dof", "mujoco"])
def test_saturated_thrusters_settle_at_the_mjcf_limits(name):
    """Commands five times beyond vertices of the attainable set drive all eight thrusters
    to a limit at once, each to its forward limit in one run and its reverse limit in
    another (two pairs of opposite vertices; allocation scale 0.2). After 3 s (30 time
    constants) every thrust equals its limit as the compiled MJCF gives it (gain *
    ctrlrange, forcerange where limited: 51.5 N forward, 40.2 N reverse), to 1e-8 N (the
    allocation aims a relative 1e-12 inside the set: measured 9.7e-11 N short), and no
    thrust ever leaves the limits; on the MuJoCo plants MuJoCo's own actuator_force says
    the same, and the wrench the plant logs, and the joint force MuJoCo applies
    (qfrc_actuator = T^T w), are those of the limits through the site geometry (to 1e-7).
    The limits and the geometry are read from the compiled models (the 6-DOF MJCF whose
    thrusters every plant allocates to, and the plant's own), not from the package's
    constants.

    Planted bug: the 4-DOF plant's lag (``effects.thrusters_lag``) clamping each set-point
    to [-hi, -lo] instead of [lo, hi]: on "simplified" every thruster in forward
    saturation settles at 40.2 N instead of 51.5 N (11.3 N short); the MuJoCo plants, whose
    lag is MuJoCo's, are unaffected. The clamp is reached only by set-points above 40.2 N,
    and the suite's other check of this lag compares it with MuJoCo's on unsaturated
    set-points.
    """
    plant = _plant(name, actuators="thrusters")
    six = Vehicle.preset(BLUE, dof=6)
    lo, hi = _force_limits(six.model)
    assert np.all(lo < 0) and np.all(hi > 0)
    B6 = _site_matrix(six.model, six.body_id)
    if name != "simplified":
        # the plant's own compiled model has the same thrusters and limits
        plo, phi = _force_limits(plant.model)
        np.testing.assert_array_equal(plo, lo)
        np.testing.assert_array_equal(phi, hi)
        np.testing.assert_array_equal(plant.model.actuator_gear, six.model.actuator_gear)
    B4 = B6[[0, 1, 2, 5]]
    patterns = _vertex_patterns(B4, lo, hi)
    seen = np.stack(patterns)
    assert np.all((seen == hi).any(axis=0)) and np.all((seen == lo).any(axis=0))
    for u in patterns:
        plant.reset()
        tau = 5.0 * B4 @ u
        low, high = np.full(8, np.inf), np.full(8, -np.inf)
        for _ in range(3000):
            if name != "simplified":
                T = _body_jacobian(plant)
            plant.step(tau)
            th = plant.thrust
            low, high = np.minimum(low, th), np.maximum(high, th)
        assert np.all(low >= lo - 1e-9) and np.all(high <= hi + 1e-9), (low, high)
        assert plant.allocation_scale < 0.21
        np.testing.assert_allclose(plant.thrust, u, rtol=0, atol=1e-8)
        np.testing.assert_allclose(plant.wrench_achieved, B6 @ u, rtol=0, atol=1e-7)
        if name != "simplified":
            np.testing.assert_allclose(plant.data.actuator_force, u, rtol=0, atol=1e-8)
            assert np.all(plant.data.ctrl >= lo) and np.all(plant.data.ctrl <= hi)
            # the force MuJoCo applied in the last step, as a body wrench at the origin
            rows = list(range(6)) if name == "mujoco" else [0, 1, 2, 5]
            w = np.linalg.solve(T[rows].T, plant.data.qfrc_actuator)
            np.testing.assert_allclose(w, (B6 @ u)[rows], rtol=0, atol=1e-7)


def _body_jacobian(plant):
    """T with nu = T qvel at the body origin, from MuJoCo's mj_jac at the state now."""
    m, d, b = plant.model, plant.data, plant._body
    jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jac(m, d, jacp, jacr, d.xpos[b], b)
    R = d.xmat[b].reshape(3, 3)
    return np.vstack([R.T @ jacp, R.T @ jacr])


@pytest.mark.parametrize("name", ["simplified", "mujoco-4dof", "mujoco"])
def test_logged_wrench_is_the_wrench_applied(name):
    """The wrench the plant logs (``wrench_achieved``, whose [X, Y, Z, N] is
    ``tau_applied``) against independent facts. On the MuJoCo plants, every step of a
    moving, turning (and on the 6-DOF plant tilted, roll and pitch hold on) run in a
    current: the joint force MuJoCo's actuators applied in that step, qfrc_actuator, is
    T^T w for the logged w (T from mj_jac at the step's state; to 1e-9), and MuJoCo's
    actuator_force is the plant's thrust at the step's start. On every plant: a constant
    achievable command (allocation scale 1) is delivered exactly once the lag has settled
    (3 s: [X, Y, Z, N] equal to the command to 1e-9), and the logged wrench is the site
    geometry's matrix times the thrusts.

    Measured without a bug: T^-T qfrc_actuator and the logged wrench agree to 2.8e-14 over
    the 1000 steps (tilt up to 0.057 rad on the 6-DOF plant), the delivered command to
    2.8e-12.

    Planted bug: the logged wrench computed from the set-points instead of the lagging
    thrusts (``thrusters_wrench(B6, ctrl, ach)`` in ``effects.actuate``): the MuJoCo plants
    fail at the first step, where the logged wrench is (15, 30, 6.6, ...) N and the thrusts
    are still zero (the simplified plant, with nothing of MuJoCo's to compare, and the
    steady state, where set-points and thrusts agree, cannot see it).
    Planted bug: N taken from the roll row (``tau_a[3] = ach[3]`` in ``effects.actuate``):
    on the simplified plant the delivered N is -1.9 N m for a command of 5 N m (and its
    Galilean run no longer turns a radian); on the MuJoCo plants tau_applied is no longer
    the [X, Y, Z, N] of the wrench.
    """
    six = Vehicle.preset(BLUE, dof=6)
    B6 = _site_matrix(six.model, six.body_id)
    hold = (20.0, 5.0) if name == "mujoco" else None
    plant = _plant(name, actuators="thrusters", hold=hold, current=VC)
    rows = list(range(6)) if name == "mujoco" else [0, 1, 2, 5]
    if name == "mujoco":
        plant.reset(eta=(0.0, 0.0, 0.0, 0.3), nu=np.array([0.2, 0.1, 0.0, 0.5, -0.4, 0.3]))
    else:
        plant.reset(eta=(0.0, 0.0, 0.0, 0.3), nu=np.array([0.2, 0.1, 0.0, 0.3]))
    dt = plant.dt
    if name != "simplified":
        worst, tilt = 0.0, 0.0
        for k in range(1000):
            T = _body_jacobian(plant)
            before = plant.thrust
            plant.step(_open_loop_wrench(k * dt, 1.5))
            w = np.linalg.solve(T[rows].T, plant.data.qfrc_actuator)
            worst = max(worst, float(np.abs(w - plant.wrench_achieved[rows]).max()))
            tilt = max(tilt, float(np.abs(plant.rpy[:2]).max()))
            np.testing.assert_array_equal(plant.data.actuator_force, before)
            np.testing.assert_allclose(plant.wrench_achieved, B6 @ before, rtol=0, atol=1e-9)
            np.testing.assert_array_equal(plant.tau_applied,
                                          plant.wrench_achieved[[0, 1, 2, 5]])
        assert worst < 1e-9, worst
        assert tilt > 0.02 or name == "mujoco-4dof"
    tau = np.array([30.0, -20.0, 25.0, 5.0])
    for _ in range(3000):
        before = plant.thrust
        plant.step(tau)
    # [X, Y, Z, N] are allocated (with the hold, K and M of its PD besides)
    assert plant.allocation_scale == 1.0
    np.testing.assert_allclose(plant.wrench_achieved[[0, 1, 2, 5]], tau, rtol=0, atol=1e-9)
    # the wrench of the step is that of the thrusts at its start
    np.testing.assert_allclose(plant.wrench_achieved, B6 @ before, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(plant.tau_applied, plant.wrench_achieved[[0, 1, 2, 5]])


# ----------------------------------------------------------------------------- the hold
def _neutral():
    """The BlueROV2 neutrally buoyant with its CG at the CB: no restoring moment of its own,
    so that whatever levels it is the hold."""
    return dataclasses.replace(preset(BLUE).params, buoyancy=None, cg=(0.0, 0.0, 0.0))


@pytest.mark.parametrize("axis", [0, 1], ids=["roll", "pitch"])
@pytest.mark.parametrize("sign", [1.0, -1.0], ids=["pos", "neg"])
def test_hold_turns_a_tilt_into_a_pure_restoring_moment(axis, sign):
    """The vehicle tilted by 0.3 rad about its own x (roll) or y (pitch) axis, written as a
    quaternion (not through the package's roll and pitch), at rest, zero command: the
    set-points of the roll and pitch hold produce, through the site geometry, a pure moment
    about that axis, -kp * angle (6 N m against the tilt), every other component below
    1e-9; a rate alone (p or q = 0.4 rad/s, level) gives -kd * rate. Flying on with zero
    command, the neutral vehicle (no hydrostatic moment) levels: the angle keeps its sign
    for 0.5 s and falls below 25 % of the tilt by then and below 1 % by 2 s (measured 4.3 %
    and -0.16 % in roll, 9.9 % and 0.03 % in pitch), nothing else moves (the other tilt
    and the position below 1e-9); without the hold it stays tilted.

    Planted bugs in ``effects.thrusters_command``: K with the wrong sign
    (``wd[3] = kp roll - kd p``): the roll cases fail, the allocated K is +6 N m for a
    +0.3 rad roll; M computed from the roll (``wd[4] = -kp roll - kd q``): every case
    fails, the roll tilt getting a pitch moment of -6 N m besides its roll moment, the
    pitch tilt no moment at all.
    """
    kp, kd = 20.0, 5.0
    six = Vehicle.preset(BLUE, dof=6)
    B6 = _site_matrix(six.model, six.body_id)
    ang = sign * 0.3

    def tilted(hold):
        plant = _plant("mujoco", actuators="thrusters", hold=hold, params=_neutral())
        plant.reset()
        q = np.zeros(4)
        q[0], q[1 + axis] = math.cos(ang / 2), math.sin(ang / 2)
        plant.data.qpos[3:7] = q
        plant.prepare()
        return plant

    plant = tilted((kp, kd))
    plant.step(np.zeros(4))
    w = B6 @ plant.thrust_setpoint
    want = np.zeros(6)
    want[3 + axis] = -kp * ang
    np.testing.assert_allclose(w, want, rtol=0, atol=1e-9)
    angles = [ang]
    pos = np.zeros(3)
    for k in range(2000):
        plant.step(np.zeros(4))
        R = plant.data.xmat[plant._body].reshape(3, 3)
        # the tilt angle about the body axis from the rotation matrix itself
        a = (math.atan2(R[2, 1], R[2, 2]) if axis == 0 else math.atan2(-R[2, 0], R[2, 2]))
        other = R[2, 0] if axis == 0 else R[2, 1]          # tilt about the other axis
        assert abs(other) < 1e-9 and abs(R[1, 0] if axis == 0 else R[0, 1]) < 1e-9
        angles.append(a)
        pos = np.maximum(pos, np.abs(plant.position))
    angles = np.array(angles)
    assert np.all(angles[:500] * sign > 0)
    assert abs(angles[500]) < 0.25 * abs(ang)
    assert abs(angles[2000]) < 0.01 * abs(ang)
    assert pos.max() < 1e-9, pos
    # the derivative term: a rate alone
    plant = _plant("mujoco", actuators="thrusters", hold=(kp, kd), params=_neutral())
    nu = np.zeros(6)
    nu[3 + axis] = sign * 0.4
    plant.reset(nu=nu)
    plant.step(np.zeros(4))
    want = np.zeros(6)
    want[3 + axis] = -kd * sign * 0.4
    np.testing.assert_allclose(B6 @ plant.thrust_setpoint, want, rtol=0, atol=1e-9)
    # and without the hold nothing levels it
    plant = tilted(None)
    for _ in range(500):
        plant.step(np.zeros(4))
    R = plant.data.xmat[plant._body].reshape(3, 3)
    a = math.atan2(R[2, 1], R[2, 2]) if axis == 0 else math.atan2(-R[2, 0], R[2, 2])
    assert abs(a - ang) < 1e-9


# ----------------------------------------------------------------------------- Gauss-Markov
def test_gauss_markov_current_has_its_analytic_statistics():
    """The varying current's kernel (``effects.current_begin_step`` / ``current_end_step``)
    over 100 000 steps of dt = 1 s with T = 2 s, sigma = 0.05 m/s: the first-order
    Gauss-Markov process sampled exactly is AR(1), V_k+1 - mean = a (V_k - mean) + noise,
    a = exp(-dt / T), so its stationary variance is sigma^2 and its autocorrelation at lag
    j is a^j, whatever dt / T. Measured: variance / sigma^2 = 0.987, 1.004, 1.001 (mean
    0.997), lag-1 correlation 0.603, 0.606, 0.608 (mean 0.6055; a = 0.6065), lag 3 0.2216
    (a^3 = 0.2231), mean offsets below 5.6e-4 m/s, cross-axis correlations below 0.005;
    the rate the plants integrate over each step is (V_k+1 - V_k) / dt. Bars: 3 % in the
    pooled variance (about 8 standard errors of the estimate) and 5 % per axis, 0.01 in
    the pooled correlation (7 standard errors) and 0.02 per axis, 0.003 m/s in the mean,
    0.02 across axes; the seed is fixed, so the test is deterministic. The existing
    test_bluerov2 test only bounds the standard deviation within (0.6, 1.4) sigma.

    Planted bugs in ``effects.current_begin_step``: the noise scaled by sqrt(1 - a)
    instead of sqrt(1 - a^2): variance / sigma^2 = 0.62 (1 / (1 + a)); the decay
    exp(-dt / (2 T)): lag-1 correlation 0.778.
    """
    tc, sigma, dt = 2.0, 0.05, 1.0
    mean = np.array([0.2, -0.1, 0.0])
    cur, rng = Current(tuple(mean), time_constant=tc, sigma=sigma, seed=11).packed()
    n = 100_000
    v = np.empty((n + 1, 3))
    rate = np.empty((n, 3))
    v[0] = cur[E.CUR_V:E.CUR_V + 3]
    for k in range(n):
        E.current_begin_step(cur, rng, dt)
        rate[k] = cur[E.CUR_VDOT:E.CUR_VDOT + 3]
        E.current_end_step(cur)
        v[k + 1] = cur[E.CUR_V:E.CUR_V + 3]
    np.testing.assert_allclose(rate, np.diff(v, axis=0) / dt, rtol=1e-12, atol=1e-15)
    x = v[100:] - mean                                # past the start at the mean
    a = math.exp(-dt / tc)
    var = np.mean(x ** 2, axis=0)
    assert abs(var.mean() / sigma ** 2 - 1.0) < 0.03, var / sigma ** 2
    assert np.all(np.abs(var / sigma ** 2 - 1.0) < 0.05), var / sigma ** 2
    for lag in (1, 3):
        rho = np.mean(x[lag:] * x[:-lag], axis=0) / var
        assert abs(rho.mean() - a ** lag) < 0.01, (lag, rho, a ** lag)
        assert np.all(np.abs(rho - a ** lag) < 0.02), (lag, rho, a ** lag)
    assert np.all(np.abs(x.mean(axis=0)) < 0.003), x.mean(axis=0)
    cross = np.corrcoef(x.T)
    assert np.abs(cross[np.triu_indices(3, 1)]).max() < 0.02


# ----------------------------------------------------------------------------- varying water
def _carried(name, vehicle, params=None, dt=1e-3, duration=4.0):
    """A vehicle at rest relative to a varying current (Gauss-Markov, T = 1 s, sigma = 0.15
    m/s about (0.2, -0.1, 0.05) m/s), zero command, heading 0.4 rad: the largest velocity
    relative to the water, the yaw change, and the position's largest departure from the
    water's path as the plant's integrator steps it (RK4 on the 4-DOF model: the current is
    linear over each step, so the trapezoid; MuJoCo's semi-implicit Euler: the velocity at
    the end of each step)."""
    opts = PlantOptions(vehicle=vehicle, current=(0.2, -0.1, 0.05), current_tau=1.0,
                        current_sigma=0.15, seed=7)
    plant, _ = make_vehicle_plant(name, params, dt=dt, options=opts)
    psi0 = 0.4
    v0 = plant.current_velocity
    nu0 = np.zeros(6 if name == "mujoco" else 4)
    nu0[:3] = _yaw_matrix(psi0).T @ v0
    plant.reset(eta=(1.0, -0.5, 0.2, psi0), nu=nu0)
    x0, v_prev, path = plant.position.copy(), plant.current_velocity, np.zeros(3)
    rel, off, moved = 0.0, 0.0, 0.0
    for k in range(int(round(duration / dt))):
        plant.step(np.zeros(4))
        v = plant.current_velocity
        path += (0.5 * (v_prev + v) if name == "simplified" else v) * dt
        v_prev = v
        nu_r = plant.nu.copy()
        nu_r[:3] -= _rotation(plant).T @ v
        rel = max(rel, float(np.abs(nu_r).max()))
        off = max(off, float(np.abs(plant.position - x0 - path).max()))
        moved = max(moved, float(np.abs(path).max()))
    return {"nu_r": rel, "path": off, "yaw": abs(plant.eta[3] - psi0), "moved": moved,
            "swing": float(np.ptp(plant.current_velocity - v0))}


#: (plant, vehicle, CG at the CB) of the carried-body test: neutrally buoyant vehicles
#: (the 4-DOF model is neutral by construction; the BlueROV2 is 0.99 N heavy in water on
#: the MuJoCo plants), on the 6-DOF plant with the CG moved to the CB, since a CG below the
#: CB swings like a pendulum when the water accelerates (as it should)
CARRIED_CASES = [("simplified", "paper", False), ("simplified", BLUE, False),
                 ("mujoco-4dof", "paper", False), ("mujoco", "paper", True)]


@pytest.mark.parametrize("case", CARRIED_CASES, ids=lambda c: f"{c[0]}-{c[1]}")
def test_accelerating_water_carries_a_body_at_rest_in_it(case):
    """A neutrally buoyant body at rest relative to uniform water moves with the water
    however the water accelerates: the pressure gradient that accelerates the water pushes
    the displaced volume (Froude-Krylov, (B / g) R^T V_c_dot; B / g = m when neutral), the
    added mass sees no relative acceleration, drag and Coriolis terms vanish at zero
    relative velocity. So the relative velocity stays 0 and the position follows the
    water's path, to round-off, on every plant: the 4-DOF model's relative-velocity form
    (M q_r_dot + C(q_r) q_r + D(q_r) q_r = tau, q_dot = q_r_dot + q_c_dot) and the MuJoCo
    plants (the rigid body MuJoCo's, in absolute terms, plus M_A nu_c_dot and the
    Froude-Krylov force).

    Measured over 4 s at dt = 1 ms, the water swinging by 0.42 m/s and carrying the vehicle
    0.89 m: relative velocity at most 4.4e-16 m/s on the 4-DOF model and 1.1e-15 m/s on
    the MuJoCo plants, position off the water's path by at most 3.6e-15 and 8.2e-15 m, no
    yaw. Bars: 1e-12.

    Planted bugs: in ``kernels.model4_relative`` the sign of R^T V_c_dot's x component
    flipped (``r vy - (c vcd[0] + s vcd[1])``), its y row reading vcd[1] for vcd[0], and the
    heave row's rate subtracted (``out[2] -= vcd[2]``): each survived the whole suite
    before this test (kernel mutants, sites 164 and 179 and one more of that function).
    Without the Froude-Krylov force, as the MuJoCo plants were before this test: the body
    lags the water by up to 0.061 m/s (mujoco-4dof, paper) and 2.3 cm of path.
    """
    name, vehicle, centred = case
    params = None
    if centred:
        params = dataclasses.replace(preset(vehicle).params, cg=(0.0, 0.0, 0.0))
    got = _carried(name, vehicle, params)
    assert got["moved"] > 0.3 and got["swing"] > 0.05, got   # the water really moves
    assert got["nu_r"] < 1e-12, got
    assert got["path"] < 1e-12, got
    assert got["yaw"] < 1e-12, got
