"""Physics of the MuJoCo plants (docs/model.md section 8): exact added mass, drag, restoring,
energy, continuous yaw, and agreement of "mujoco-4dof" with the numpy SimplifiedPlant."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import armftc
from armftc.model import model4
from armftc.errors import SimulationDivergedError
from armftc.model.hydrodynamics import Hydrodynamics, kinetic_energy
from armftc.model.kinematics import J_dot, J_inv
from armftc.model.params import DOF4, AUVParams
from armftc.plants.mujoco import MujocoPlant
from armftc.plants.simplified import SimplifiedPlant

P = AUVParams()
NO_DAMPING = dict(linear_damping=(0.0,) * 6, quadratic_damping=(0.0,) * 6)
AXES = ("surge", "sway", "heave", "yaw")


def _run(plant, tau, seconds):
    tau = np.asarray(tau, dtype=float)
    for _ in range(int(round(seconds / plant.dt))):
        plant.step(tau)


# --------------------------------------------------------------------- construction
def test_make_plant_names_and_shapes():
    six, four = armftc.make_plant("mujoco"), armftc.make_plant("mujoco-4dof")
    assert isinstance(six, MujocoPlant) and isinstance(four, MujocoPlant)
    assert (six.name, four.name) == ("mujoco", "mujoco-4dof")
    assert six.nu.shape == (6,) and four.nu.shape == (4,)
    assert six.nu6.shape == four.nu6.shape == (6,)
    assert six.model.nv == 6 and four.model.nv == 4
    with pytest.raises(ValueError, match="dof"):
        MujocoPlant(dof=5)
    with pytest.raises(ValueError, match="nu"):
        four.reset(nu=np.zeros(6))             # roll and pitch rates do not exist on 4-DOF


def test_params_replace_changes_the_compiled_model():
    p = dataclasses.replace(P, mass=12.0, inertia=(11.0, 31.0, 32.0), cg=(0.0, 0.0, 0.0))
    for dof in (6, 4):
        plant = MujocoPlant(p, dof=dof, dt=5e-4)
        b = plant.model.body("auv")
        assert b.mass[0] == 12.0
        np.testing.assert_allclose(b.inertia, (11.0, 31.0, 32.0))
        np.testing.assert_allclose(b.ipos, 0.0)
        assert plant.model.opt.timestep == 5e-4
        # and the simulated body follows: surge acceleration F / (12 + 34)
        plant.step(np.array([46.0, 0, 0, 0]))
        assert plant.nu[0] / plant.dt == pytest.approx(1.0, rel=1e-9)


def test_reset_places_the_body_and_sets_body_velocity():
    plant = MujocoPlant()
    nu = np.array([0.3, -0.2, 0.1, 0.05, -0.04, 0.5])
    plant.reset(eta=(1.0, 2.0, -0.5, 7.0), nu=nu)      # yaw beyond 2 pi stays as given
    np.testing.assert_allclose(plant.eta, [1.0, 2.0, -0.5, 7.0], atol=1e-12)
    np.testing.assert_allclose(plant.rpy[:2], 0.0, atol=1e-12)
    np.testing.assert_allclose(plant.nu, nu, atol=1e-12)
    # eta_dot = J(psi) nu4 at zero roll and pitch, and the base class's nu4 inverts it
    c, s = math.cos(7.0), math.sin(7.0)
    np.testing.assert_allclose(plant.eta_dot, [c * 0.3 + s * 0.2, s * 0.3 - c * 0.2, 0.1, 0.5],
                               atol=1e-12)
    np.testing.assert_allclose(plant.nu4, nu[list(DOF4)], atol=1e-12)
    plant.reset(nu=[0.3, -0.2, 0.1, 0.5])
    np.testing.assert_allclose(plant.nu, [0.3, -0.2, 0.1, 0, 0, 0.5], atol=1e-12)


# --------------------------------------------------------------------- exact added mass
@pytest.mark.parametrize("dof", [6, 4])
@pytest.mark.parametrize("axis", range(4))
def test_initial_acceleration_is_force_over_rigid_plus_added_mass(dof, axis):
    p = dataclasses.replace(P, cg=(0.0, 0.0, 0.0))         # no CG coupling between axes
    plant = MujocoPlant(p, dof=dof)
    tau = np.zeros(4)
    tau[axis] = 100.0
    plant.step(tau)
    expected = 100.0 / p.m4[axis]                            # 100 / [44, 85, 43, 92]
    measured = plant.nu4[axis] / plant.dt                    # from rest: nu = dt * nu_dot
    assert measured == pytest.approx(expected, rel=5e-3)
    assert measured == pytest.approx(expected, rel=1e-9)     # exact, in fact
    others = np.delete(plant.nu6, DOF4[axis])
    np.testing.assert_allclose(others, 0.0, atol=1e-12)
    # MuJoCo's own qacc after mj_step2 is the coupled solve, to round-off
    np.testing.assert_allclose(plant.data.qacc, plant.qacc_solved, rtol=0, atol=1e-12)


def test_initial_acceleration_with_cg_offset_is_full_mass_matrix_solve():
    """With the CG 6.1 cm below the origin, surge and sway couple to pitch and roll:
    nu_dot = (M_RB + M_A)^-1 [F, 0] with M_RB about the origin (Fossen eq. 3.44)."""
    plant = MujocoPlant(P)
    for axis in range(4):
        plant.reset()
        tau = np.zeros(4)
        tau[axis] = 100.0
        plant.step(tau)
        f = np.zeros(6)
        f[DOF4[axis]] = 100.0
        expected = np.linalg.solve(P.mass_matrix, f)
        # atol: nu6 is read at the end of the step, in the frame turned by dt^2 q_dot
        np.testing.assert_allclose(plant.nu6 / plant.dt, expected, rtol=1e-9, atol=1e-6)


def test_qacc_equals_solve_during_general_motion():
    plant = MujocoPlant(disturbance=armftc.PaperDisturbance())
    plant.reset(eta=(0, 1, 0, 0), nu=[0.4, -0.3, 0.2, 0.3, -0.2, 0.6])
    rng = np.random.default_rng(5)
    for _ in range(200):
        plant.step(rng.uniform(-200, 200, 4))
        np.testing.assert_allclose(plant.data.qacc, plant.qacc_solved, rtol=1e-12, atol=1e-11)


@pytest.mark.parametrize("dof", [6, 4])
def test_added_mass_ten_times_rigid_mass_is_stable_and_exact(dof):
    p = dataclasses.replace(P, mass=10.0, inertia=(10.0, 30.0, 30.0), cg=(0.0, 0.0, 0.0),
                            added_mass=(100.0, 100.0, 100.0, 100.0, 300.0, 300.0))
    plant = MujocoPlant(p, dof=dof)
    plant.step(np.array([110.0, 0.0, 0.0, 0.0]))
    assert plant.nu[0] / plant.dt == pytest.approx(1.0, rel=1e-9)     # F / (m + m_a)
    plant.reset()
    plant.step(np.array([0.0, 0.0, 0.0, 330.0]))                       # clipped to 300
    assert plant.nu[-1] / plant.dt == pytest.approx(300.0 / 330.0, rel=1e-9)
    rng = np.random.default_rng(7)
    plant.reset()
    for _ in range(50):
        tau = rng.uniform(-300, 300, 4)
        for _ in range(100):
            plant.step(tau)
    assert not plant.data.warning.number.any()
    assert np.abs(plant.nu).max() < 5.0                  # heavy water: slow, bounded


# --------------------------------------------------------------------- drag and restoring
@pytest.mark.slow
@pytest.mark.parametrize("dof", [6, 4])
@pytest.mark.parametrize("axis", range(4))
def test_terminal_velocity_is_root_of_drag_law(dof, axis):
    force = 60.0
    lin, quad = P.d4_linear[axis], P.d4_quadratic[axis]
    v_inf = (-lin + math.sqrt(lin * lin + 4 * quad * force)) / (2 * quad)
    time_constant = P.m4[axis] / (lin + 2 * quad * v_inf)
    plant = MujocoPlant(P, dof=dof, dt=2e-3)
    tau = np.zeros(4)
    tau[axis] = force
    _run(plant, tau, 12 * time_constant)
    assert plant.nu4[axis] == pytest.approx(v_inf, rel=5e-3)
    assert lin * plant.nu4[axis] + quad * plant.nu4[axis] ** 2 == pytest.approx(force, rel=5e-3)


def test_buoyancy_and_disturbance_signs():
    heavy = dataclasses.replace(P, cg=(0.0, 0.0, 0.0), buoyancy=P.weight - 43.0)
    plant = MujocoPlant(heavy)
    plant.step(np.zeros(4))
    assert plant.nu[2] / plant.dt == pytest.approx(-1.0, rel=1e-9)       # (B - W)/(m + m_a)
    push = lambda t, eta, nu: np.array([44.0, 0.0, 0.0, -92.0])         # noqa: E731
    plant = MujocoPlant(dataclasses.replace(P, cg=(0.0, 0.0, 0.0)), disturbance=push)
    plant.step(np.zeros(4))
    np.testing.assert_allclose(plant.tau_disturbance, [44.0, 0, 0, -92.0])
    assert plant.nu[0] / plant.dt == pytest.approx(-1.0, rel=1e-9)       # tau - tau_u
    assert plant.nu[5] / plant.dt == pytest.approx(1.0, rel=1e-9)


@pytest.mark.parametrize("axis", [0, 1], ids=["roll", "pitch"])
def test_small_roll_pitch_period(axis):
    """T = 2 pi sqrt((I_origin + added)/(W BG)), I_origin = I_cg + m BG^2 (about the body
    origin, where the buoyancy acts), BG = 0.061 m; damping off."""
    p = dataclasses.replace(P, **NO_DAMPING)
    bg = -p.cg[2]
    inertia = p.inertia_origin[axis, axis] + p.added_mass[3 + axis]
    period = 2 * math.pi * math.sqrt(inertia / (p.weight * bg))      # 11.50 s, 24.64 s
    plant = MujocoPlant(p, dt=2e-3)
    nu = np.zeros(6)
    nu[3 + axis] = 0.02
    plant.reset(nu=nu)
    n = int(1.1 * period / plant.dt)
    angle = np.empty(n)
    for k in range(n):
        plant.step(np.zeros(4))
        angle[k] = plant.rpy[axis]
    t = (np.arange(n) + 1) * plant.dt
    i = np.nonzero(np.sign(angle[:-1]) * np.sign(angle[1:]) < 0)[0]
    crossings = t[i] - angle[i] * plant.dt / (angle[i + 1] - angle[i])
    assert len(crossings) >= 2
    assert 2 * (crossings[1] - crossings[0]) == pytest.approx(period, rel=0.02)
    assert crossings[0] == pytest.approx(period / 2, rel=0.02)


# --------------------------------------------------------------------- energy
TUMBLE = np.array([0.3, -0.2, 0.1, 0.4, -0.3, 0.5])


def test_kinetic_energy_with_added_mass_is_conserved_without_damping():
    p = dataclasses.replace(P, cg=(0.0, 0.0, 0.0), **NO_DAMPING)
    plant = MujocoPlant(p)
    plant.reset(nu=TUMBLE)
    nus = [plant.nu6]
    for _ in range(10_000):
        plant.step(np.zeros(4))
        nus.append(plant.nu6)
    nus = np.array(nus)
    energy = kinetic_energy(p, nus)
    assert np.ptp(energy) / energy[0] < 1e-3
    assert abs(plant.rpy[0]) > 0.5 or abs(plant.rpy[1]) > 0.5        # it really tumbled
    # the rigid body's own energy is not conserved: the water exchanges energy with it
    rigid = 0.5 * np.einsum("ni,ij,nj->n", nus, p.rigid_mass_matrix, nus)
    assert np.ptp(rigid) / rigid[0] > 1e-2


def test_kinetic_energy_only_decreases_with_damping():
    p = dataclasses.replace(P, cg=(0.0, 0.0, 0.0))
    plant = MujocoPlant(p)
    plant.reset(nu=TUMBLE)
    energy = [kinetic_energy(p, plant.nu6)]
    for _ in range(10_000):
        plant.step(np.zeros(4))
        energy.append(kinetic_energy(p, plant.nu6))
    energy = np.array(energy)
    assert np.all(np.diff(energy) <= 1e-12 * energy[0])
    assert energy[-1] < 0.1 * energy[0]


def test_added_mass_coriolis_does_no_work():
    h = Hydrodynamics(P)
    rng = np.random.default_rng(3)
    for nu in rng.normal(size=(20, 6)):
        assert nu @ h.added_mass_coriolis(nu) == pytest.approx(0.0, abs=1e-12)
        # restricted to p = q = 0 it is the 4-DOF model's added-mass part (docs/model.md section 3)
        nu4 = nu[list(DOF4)]
        full = h.added_mass_coriolis(np.array([nu4[0], nu4[1], nu4[2], 0, 0, nu4[3]]))
        rigid = np.array([-P.mass * nu4[3] * nu4[1], P.mass * nu4[3] * nu4[0], 0, 0])
        np.testing.assert_allclose(full[list(DOF4)] + rigid, model4.coriolis_force(P, nu4),
                                   atol=1e-12)


# --------------------------------------------------------------------- yaw, errors, determinism
@pytest.mark.parametrize("dof", [6, 4])
def test_yaw_is_continuous_across_many_turns(dof):
    plant = MujocoPlant(P, dof=dof, dt=2e-3)
    plant.reset(eta=(0, 0, 0, 3.0))
    yaw = [plant.eta[3]]
    for _ in range(3000):                                   # 6 s at up to 4.2 rad/s
        plant.step(np.array([0.0, 0.0, 0.0, 300.0]))
        yaw.append(plant.eta[3])
    yaw = np.array(yaw)
    assert yaw[-1] > 3.0 + 4 * math.pi
    steps = np.diff(yaw)
    assert np.all(steps >= 0) and steps.max() < 5.0 * plant.dt      # no 2 pi jumps
    assert plant.rpy[2] == yaw[-1]
    assert plant.eta_dot[3] == pytest.approx(plant.nu6[5], rel=1e-6)    # level: psi_dot = r


def test_mujoco_warning_raises_simulation_diverged(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)                     # MuJoCo logs warnings to ./MUJOCO_LOG.TXT
    plant = MujocoPlant()
    plant.reset(nu=[1e11, 0, 0, 0])                 # beyond MuJoCo's velocity limit
    with pytest.raises(SimulationDivergedError, match="BADQVEL"):
        plant.step(np.zeros(4))


def test_same_inputs_identical_trajectory():
    def trajectory():
        plant = MujocoPlant(disturbance=armftc.PaperDisturbance())
        plant.reset(eta=(0, 1, 0, 0))
        rng = np.random.default_rng(11)
        out = []
        for _ in range(300):
            plant.step(rng.uniform(-300, 300, 4))
            out.append(plant.state_vector())
        return np.array(out)
    np.testing.assert_array_equal(trajectory(), trajectory())


# --------------------------------------------------------------------- 4-DOF MuJoCo vs numpy
def _smooth_disturbance(t, eta, nu):
    """Slow and state-dependent: exercises the disturbance path without aliasing."""
    return np.array([5.0 * math.cos(0.5 * t), 3.0 * math.sin(eta[0]), 2.0 * math.cos(eta[1]),
                     2.0 * math.sin(eta[3]) + nu[3]])


def _open_loop_gap(dt):
    rng = np.random.default_rng(2022)
    commands = rng.uniform(-150, 150, size=(100, 4))          # held 0.1 s each: 10 s
    a = MujocoPlant(P, dt=dt, dof=4, disturbance=_smooth_disturbance)
    b = SimplifiedPlant(P, dt=dt, disturbance=_smooth_disturbance)
    for plant in (a, b):
        plant.reset(eta=(0.0, 1.0, 0.0, 0.0))
    gap_eta = gap_nu = 0.0
    for tau in commands:
        for _ in range(int(round(0.1 / dt))):
            a.step(tau)
            b.step(tau)
        gap_eta = max(gap_eta, np.abs(a.eta - b.eta).max())
        gap_nu = max(gap_nu, np.abs(a.nu - b.nu).max())
    return gap_eta, gap_nu, np.abs(b.eta).max()


@pytest.mark.slow
def test_mujoco_4dof_reproduces_simplified_plant_open_loop():
    """Same continuous model, different integrators: MuJoCo's semi-implicit Euler (first
    order) vs RK4, so the gap is O(dt): measured 2.5 mm and 0.8 mm/s over 10 s of +-150 N
    random thrust with a smooth state-dependent disturbance (travel ~6 m) at 1 ms, 1.25 mm
    and 0.4 mm/s at 0.5 ms. Tolerance 5 mm / 2 mm/s (under 0.1 % of the travel), and halving
    dt must halve the gap (ratio 0.5 +- 0.1), which only a consistent O(dt) discretisation
    error does: a modelling difference would not shrink."""
    e1, n1, travel = _open_loop_gap(1e-3)
    e2, n2, _ = _open_loop_gap(5e-4)
    assert travel > 3.0
    assert e1 < 5e-3 and n1 < 2e-3
    assert 0.4 < e2 / e1 < 0.6 and 0.4 < n2 / n1 < 0.6


class PDFeedforward:
    """Computed torque on the nominal 4-DOF model: world-frame PD plus feedforward."""

    name = "pd-feedforward"

    def __init__(self, params, kp=4.0, kd=4.0):
        self.params, self.kp, self.kd = params, kp, kd

    def reset(self):
        pass

    def __call__(self, t, state, ref):
        a = ref.eta_ddot + self.kd * (ref.eta_dot - state.eta_dot) + self.kp * (ref.eta - state.eta)
        q = state.nu
        q_dot = J_inv(state.eta[3]) @ (a - J_dot(state.eta[3], q[3]) @ q)
        return (self.params.m4 * q_dot + model4.coriolis_force(self.params, q)
                + model4.damping_force(self.params, q))


@pytest.mark.slow
def test_mujoco_4dof_reproduces_simplified_plant_on_closed_loop_helix():
    """Paper helix with the paper disturbance, 20 s, PD + feedforward at the plant rate.
    The feedback keeps the O(dt) integrator gap bounded: measured 3.5 mm at 1 ms; tolerance
    1 cm, against a tracking error that starts at 1 m."""
    runs = []
    for plant in (MujocoPlant(P, dof=4), SimplifiedPlant(P)):
        runs.append(armftc.simulate(plant, PDFeedforward(P), armftc.Helix(), 20.0,
                                    disturbance=armftc.PaperDisturbance(), eta0=(0, 1, 0, 0)))
    mj, np_ = runs
    assert np.abs(mj.eta - np_.eta).max() < 1e-2
    assert np.abs(mj.tau_applied - np_.tau_applied).max() < 0.05 * P.tau_max[0]
    # and both track: the final error is small
    assert np.abs(np_.e[-1]).max() < 0.05 and np.abs(mj.e[-1]).max() < 0.05


# --------------------------------------------------------------------- the free body's closed form
def _twin_plants(**kw):
    """The same free body twice: stepped in closed form, and through MuJoCo's Jacobians,
    their rate, the mass matrix and the q-space solve (free_closed_form off)."""
    fast, slow = MujocoPlant(**kw), MujocoPlant(**kw)
    assert fast.free_closed_form
    slow.free_closed_form = False
    return fast, slow


@pytest.mark.parametrize("case", ["paper", "qfrc path, current", "thrusters, current"])
def test_the_free_bodys_closed_form_steps_as_the_jacobians_do(case):
    """T = diag(R^T, I), T_dot qvel = [-(omega x v); 0] and the constant body-frame mass
    matrix (mujoco_step's free-body section) against the general path on the same states:
    tumbling (roll and pitch rates), under a current that accelerates, thrusters and both
    wrench paths. Any wrong sign or block of the closed form moves qacc by far more than the
    round-off between the two solves."""
    from armftc.vehicles.actuators import Thrusters
    from armftc.vehicles.vehicle import Vehicle
    from armftc.model.environment import Current
    kw = dict(disturbance=armftc.PaperDisturbance())
    if case == "qfrc path, current":
        kw.update(wrench="qfrc", current=Current((0.3, -0.2, 0.1), time_constant=2.0,
                                                   sigma=0.2, seed=3))
    elif case == "thrusters, current":
        v = Vehicle.preset("bluerov2-heavy")
        kw = dict(vehicle=v, thrusters=Thrusters.from_vehicle(v),
                  current=Current((0.2, -0.1, 0.0), time_constant=1.0, sigma=0.1, seed=1))
    fast, slow = _twin_plants(**kw)
    nu0 = np.array([0.4, -0.3, 0.2, 0.5, -0.4, 0.6])
    for p in (fast, slow):
        p.reset(eta=(0.0, 1.0, -0.5, 0.7), nu=nu0)
    np.testing.assert_allclose(fast.data.qvel, slow.data.qvel, rtol=0, atol=1e-15)
    rng = np.random.default_rng(7)
    moved = 0.0
    for _ in range(400):
        tau = rng.uniform(-150, 150, 4)
        fast.step(tau)
        slow.step(tau)
        np.testing.assert_allclose(fast.qacc_solved, slow.qacc_solved, rtol=1e-11, atol=1e-11)
        np.testing.assert_allclose(fast.data.qacc, fast.qacc_solved, rtol=1e-11, atol=1e-11)
        np.testing.assert_allclose(fast.nu6, slow.nu6, rtol=0, atol=1e-12)
        np.testing.assert_allclose(fast.eta_dot, slow.eta_dot, rtol=0, atol=1e-12)
        np.testing.assert_allclose(fast.eta, slow.eta, rtol=0, atol=1e-12)
        np.testing.assert_allclose(fast.data.xfrc_applied, slow.data.xfrc_applied,
                                   rtol=1e-11, atol=1e-10)
        np.testing.assert_allclose(fast.data.qfrc_applied, slow.data.qfrc_applied,
                                   rtol=1e-11, atol=1e-10)
        moved = max(moved, abs(fast.rpy[0]), abs(fast.rpy[1]))
    assert moved > 0.1                        # it did roll or pitch: the rotation blocks count
    if case == "qfrc path, current":
        assert np.abs(fast.data.qfrc_applied).max() > 1.0
    else:
        assert np.abs(fast.data.xfrc_applied).max() > 1.0


def test_the_free_bodys_factor_is_the_body_frame_mass_matrix():
    """The matrix the closed form solves with is M_RB + M_A about the origin, in the body
    frame (Fossen eq. 3.44, AUVParams.mass_matrix): its factor and the inverse the steps
    multiply by, whatever the yaw the plant was reset at, and they follow set_params."""
    plant = MujocoPlant()
    for psi, params in ((0.0, P), (2.5, dataclasses.replace(P, mass=P.mass * 1.2,
                                                               cg=(0.01, -0.02, 0.08)))):
        if params is not P:
            plant.set_params(params)
        plant.reset(eta=(1.0, 2.0, 3.0, psi))
        L = np.tril(plant._wsv.mass)
        np.testing.assert_allclose(L @ L.T, params.mass_matrix, rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(plant._wsv.matrix @ params.mass_matrix, np.eye(6),
                                   rtol=0, atol=1e-13)


def test_which_bodies_step_in_closed_form():
    """Only a free body whose dofs are the free joint's, without armature (with it, M_RB
    would turn with the body); the 4-DOF model steps through the Jacobians."""
    from armftc.vehicles.vehicle import Vehicle
    assert MujocoPlant().free_closed_form
    assert not MujocoPlant(dof=4).free_closed_form
    v = Vehicle.load()
    v.model.dof_armature[:3] = 0.5
    assert not MujocoPlant(vehicle=v).free_closed_form
