"""The MuJoCo plants against an independent 6-DOF reference model (tests/reference6dof.py).

The reference writes Fossen's equations out in numpy (its own M_RB about the origin with the
CG offset, Kirchhoff Coriolis of the rigid body and of the added mass, linear plus quadratic
drag on six axes, weight at the CG, buoyancy at the origin) and integrates them with RK4 at a
step fine enough that its own error is ~1e-9. The plants integrate with MuJoCo's
semi-implicit Euler, so their gap to the reference must be first order in dt: halving dt
halves it, and the Richardson extrapolation 2 x(dt/2) - x(dt) removes it, leaving an O(dt^2)
residual that is hundreds of times smaller. A modelling difference (a wrong sign, a dropped
term, a swapped axis) does not shrink with dt and shows as a floor under the extrapolation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference6dof import (
    DOF4,
    Reference6DOF,
    euler_yaw_rate,
    quat_from_yaw,
    quat_to_matrix,
    quat_to_rpy,
    rotation_angle,
)

from armftc.model.hydrodynamics import AddedMassCoupling, Hydrodynamics, kinetic_energy
from armftc.model.params import AUVParams
from armftc.plants.mujoco import MujocoPlant

# Default vehicle (neutral, CG 6.1 cm straight below the origin) and one where all six entries
# of every 6-vector differ, the CG has a lateral component and the vehicle is 6 N light, so a
# swapped index, a dropped rotational term or buoyancy at the wrong point shows.
DEFAULT = AUVParams()
DISTINCT = AUVParams(
    mass=11.0, inertia=(9.0, 27.0, 31.0),
    added_mass=(31.0, 72.0, 45.0, 7.0, 53.0, 66.0),
    linear_damping=(5.0, 9.0, 13.0, 11.0, 17.0, 3.0),
    quadratic_damping=(19.0, 6.0, 2.0, 8.0, 15.0, 12.0),
    cg=(0.02, -0.01, -0.061), buoyancy=11.0 * 9.81 + 6.0)
CASES = {"default": DEFAULT, "distinct": DISTINCT}

T_END = 2.0          # s of simulated time
DT = 4e-3            # coarsest plant step; the plants also run at DT/2 and DT/4
H_REF = 4e-3         # reference RK4 step (its error: see test_reference_is_converged)
ETA0 = (0.5, -0.3, 0.2, 2.6)           # yaw starts near pi, so the yaw crosses the branch cut
NU0 = np.array([0.8, -0.5, 0.3, 1.5, -1.0, 1.2])   # tumbling start: large p, q, r

THRUST_1 = np.array([60.0, -40.0, 30.0, 25.0])       # N, N, N, N m until t = 1 s
THRUST_2 = np.array([-30.0, 50.0, -20.0, -40.0])     # afterwards


def thrust(t):
    """Piecewise-constant body thrust [X, Y, Z, N]; the switch at t = 1 s lies on every
    step grid used here, so plant and reference hold the same value over every step."""
    return THRUST_1 if t + 1e-9 < 1.0 else THRUST_2


def disturbance(t, position, yaw, nu4):
    """Smooth body-frame disturbance, depending on time, position, yaw and the 4-DOF
    velocity nu4 = J(psi)^-1 eta_dot that the plant hands over."""
    return np.array([5.0 * math.sin(3.0 * t) + 4.0 * nu4[0],
                     -3.0 * math.cos(2.0 * t) + 2.0 * position[0],
                     2.0 * math.sin(t) - 3.0 * nu4[2],
                     1.5 * math.cos(yaw) + 2.0 * nu4[3]])


def plant_disturbance(t, eta, nu4):
    return disturbance(t, eta[:3], eta[3], nu4)


# ----------------------------------------------------------------------- trajectories
# Computed lazily once per test session through a module-scoped fixture, never in a
# module-level cache: a mutation-testing worker forked from a process that already ran the
# suite must recompute them with the mutant active.
class Trajectories:
    def __init__(self):
        self._cache = {}

    def _get(self, key, compute):
        if key not in self._cache:
            self._cache[key] = compute()
        return self._cache[key]

    def reference(self, case: str, dof: int, h: float = H_REF):
        """(times, states) of the reference sampled every DT: 6-DOF [pos, quat, nu] or
        4-DOF [x, y, z, psi, u, v, w, r]."""
        def compute():
            ref = Reference6DOF(CASES[case], thrust, disturbance)
            every = int(round(DT / h))
            if dof == 6:
                x0 = np.concatenate([ETA0[:3], quat_from_yaw(ETA0[3]), NU0])
                return ref.simulate(x0, T_END, h, every)
            return ref.simulate4(np.concatenate([ETA0, NU0[list(DOF4)]]), T_END, h, every)
        return self._get(("ref", case, dof, h), compute)

    def plant(self, case: str, dof: int, dt: float):
        """Plant trajectory sampled every DT in the reference's layout (6-DOF: [position,
        quat, nu6]; 4-DOF: [eta, nu4], eta[3] the continuous yaw)."""
        return self._get(("plant", case, dof, dt), lambda: _run_plant(CASES[case], dof, dt))


def _run_plant(params, dof, dt):
    plant = MujocoPlant(params, dt=dt, dof=dof, disturbance=plant_disturbance)
    plant.reset(eta=ETA0, nu=NU0 if dof == 6 else NU0[list(DOF4)])
    every = int(round(DT / dt))

    def sample():
        if dof == 6:
            return np.concatenate([plant.position, plant.quat, plant.nu6])
        return np.concatenate([plant.eta, plant.nu])

    rows = [sample()]
    for k in range(int(round(T_END / dt))):
        plant.step(thrust(k * dt))
        if (k + 1) % every == 0:
            rows.append(sample())
    return np.array(rows)


@pytest.fixture(scope="module")
def runs():
    return Trajectories()


def gaps6(a, b):
    """Largest gaps over the run: position [m], attitude (rotation angle) [rad], nu."""
    return np.array([np.abs(a[:, :3] - b[:, :3]).max(),
                     max(rotation_angle(x, y) for x, y in zip(a[:, 3:7], b[:, 3:7])),
                     np.abs(a[:, 7:] - b[:, 7:]).max()])


def gaps4(a, b):
    """Largest gaps: position [m], yaw [rad], nu4 [m/s, rad/s]."""
    return np.array([np.abs(a[:, :3] - b[:, :3]).max(), np.abs(a[:, 3] - b[:, 3]).max(),
                     np.abs(a[:, 4:] - b[:, 4:]).max()])


def richardson(coarse, fine, dof):
    """2 x(dt/2) - x(dt); the quaternion renormalised."""
    out = 2.0 * fine - coarse
    if dof == 6:
        out[:, 3:7] /= np.linalg.norm(out[:, 3:7], axis=1)[:, None]
    return out


# ----------------------------------------------------------------------- the reference itself
def test_reference_is_converged(runs):
    """Halving the reference's RK4 step (4 ms -> 2 ms) moves its trajectory by at most
    1.3e-9 (measured 6-DOF: 5.2e-10 m, 5.3e-10 rad, 1.3e-9 in nu; 4-DOF: 6.2e-10), against
    plant gaps of ~1e-3 and Richardson residuals of 2e-7 .. 4e-6 that the tests below
    resolve. Tolerance 1e-8."""
    for dof, gaps in ((6, gaps6), (4, gaps4)):
        _, coarse = runs.reference("distinct", dof)
        _, fine = runs.reference("distinct", dof, H_REF / 2)
        assert gaps(coarse, fine).max() < 1e-8


def test_reference_rigid_body_is_newton_euler_about_the_cg():
    """Without water (no added mass, no drag), the reference's M_RB and C_RB about the origin
    (Kirchhoff form) must reproduce Newton-Euler written about the CG: with v_g = v + w x r_g,
    m (d/dt v_g + w x v_g) = F and I_g w_dot + w x I_g w = M_O - r_g x F, F and M_O the total
    force and moment about the origin (thrust, weight at the CG, buoyancy at the origin).
    An independent derivation of the rigid-body terms that the plant comparison relies on."""
    dry = AUVParams(mass=11.0, inertia=(9.0, 27.0, 31.0), added_mass=(0.0,) * 6,
                    linear_damping=(0.0,) * 6, quadratic_damping=(0.0,) * 6,
                    cg=(0.02, -0.01, -0.061), buoyancy=110.0)
    ref = Reference6DOF(dry)
    rng = np.random.default_rng(1)
    m, rg, ig = dry.mass, np.array(dry.cg), np.diag(dry.inertia)
    for _ in range(5):
        nu = rng.uniform(-2.0, 2.0, 6)
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        up = quat_to_matrix(quat)[2]
        tau = np.zeros(6)
        tau[list(DOF4)] = rng.uniform(-50.0, 50.0, 4)
        acc = ref.nu_dot(nu, up, tau)
        v, w, v_dot, w_dot = nu[:3], nu[3:], acc[:3], acc[3:]
        weight = -dry.weight * up
        force = tau[:3] + weight + 110.0 * up
        moment_o = tau[3:] + np.cross(rg, weight)
        v_g = v + np.cross(w, rg)
        np.testing.assert_allclose(m * (v_dot + np.cross(w_dot, rg) + np.cross(w, v_g)), force,
                                   rtol=0, atol=1e-10)
        np.testing.assert_allclose(ig @ w_dot + np.cross(w, ig @ w),
                                   moment_o - np.cross(rg, force), rtol=0, atol=1e-10)


def test_reference_conserves_energy_without_drag():
    """No drag, no thrust: kinetic energy 1/2 nu^T (M_RB + M_A) nu plus the potential
    W z_cg - B z_origin is conserved (Kirchhoff's C(nu) does no work; g is conservative).
    The vehicle is 6 N light and rises, so 6.2 J of potential energy turn into kinetic
    energy (of 154 J) in 2 s of tumbling; the total drifts by 1.0e-9 J (RK4 at 4 ms).
    Tolerance 1e-9 of the kinetic energy (0.15 uJ)."""
    p = AUVParams(mass=11.0, inertia=(9.0, 27.0, 31.0),
                  added_mass=(31.0, 72.0, 45.0, 7.0, 53.0, 66.0),
                  linear_damping=(0.0,) * 6, quadratic_damping=(0.0,) * 6,
                  cg=(0.02, -0.01, -0.061), buoyancy=11.0 * 9.81 + 6.0)
    ref = Reference6DOF(p)
    x0 = np.concatenate([ETA0[:3], quat_from_yaw(ETA0[3]), NU0])
    _, xs = ref.simulate(x0, T_END, H_REF, every=10)
    rg = np.array(p.cg)
    energy = np.array([
        0.5 * x[7:] @ ref.M @ x[7:]
        + p.weight * (x[2] + (quat_to_matrix(x[3:7]) @ rg)[2]) - p.buoyancy * x[2]
        for x in xs])
    kinetic = np.array([0.5 * x[7:] @ ref.M @ x[7:] for x in xs])
    assert np.ptp(kinetic) > 1.0                            # energy really changes form
    assert np.ptp(energy) < 1e-9 * kinetic[0]


# ----------------------------------------------------------------------- plants vs reference
def _convergence(runs, case, dof):
    gaps = gaps6 if dof == 6 else gaps4
    _, ref = runs.reference(case, dof)
    x = [runs.plant(case, dof, DT / 2**i) for i in range(3)]        # dt, dt/2, dt/4
    for xi in x:
        assert xi.shape == ref.shape
        np.testing.assert_allclose(xi[0], ref[0], rtol=0, atol=1e-12)  # the same start
    e = np.array([gaps(xi, ref) for xi in x])                          # (3 dt, 3 quantities)
    rich = np.array([gaps(richardson(x[i], x[i + 1], dof), ref) for i in range(2)])
    return e, rich, ref


@pytest.mark.parametrize("case", CASES)
def test_mujoco_6dof_converges_first_order_to_reference(runs, case):
    """Tumbling start (p, q, r = 1.5, -1, 1.2 rad/s), piecewise thrust, smooth disturbance,
    2 s; roll and pitch reach 91 and 43 degrees (default), 53 and 35 (distinct).
    Measured gaps (position m, attitude rad, nu) at dt = 4, 2, 1 ms, default:
    3.6e-3, 5.8e-3, 7.3e-3 -> 1.8e-3, 2.9e-3, 3.6e-3 -> 9.0e-4, 1.5e-3, 1.8e-3 (ratio 0.50);
    distinct: 3.9e-3, 5.9e-3, 8.6e-3 and again ratio 0.50. Richardson 2 x(dt/2) - x(dt):
    1.5e-5, 9.6e-6, 1.3e-5 from (4, 2) ms and 3.6e-6, 2.4e-6, 3.4e-6 from (2, 1) ms (default;
    distinct 1.1e-5 .. 1.6e-5 and 2.8e-6 .. 3.9e-6): 250 to 600 times below the dt/4 gap and
    itself second order (ratio 0.25). Measured ratios 0.498 .. 0.500 and 0.249 .. 0.250.
    Tolerances: ratios 0.5 +- 0.02, Richardson residual below 1 % of the dt/4 gap (measured
    0.17 % to 0.41 %), and its own ratio 0.25 +- 0.03 (a modelling error would leave a floor
    that does not shrink)."""
    e, rich, ref = _convergence(runs, case, 6)
    rpy = np.array([quat_to_rpy(q) for q in ref[:, 3:7]])
    assert np.abs(rpy[:, 0]).max() > math.radians(30) and np.abs(rpy[:, 1]).max() > math.radians(20)
    assert e[0].max() < 1e-2                                # 1 cm, 10 mrad, 1 cm/s at 4 ms
    assert e[2].min() > 5e-4                                # a visible O(dt) gap to resolve
    np.testing.assert_allclose(e[1] / e[0], 0.5, atol=0.02)
    np.testing.assert_allclose(e[2] / e[1], 0.5, atol=0.02)
    assert np.all(rich[1] < 0.01 * e[2])
    np.testing.assert_allclose(rich[1] / rich[0], 0.25, atol=0.03)


@pytest.mark.parametrize("case", CASES)
def test_mujoco_4dof_converges_first_order_to_reference(runs, case):
    """The slides + yaw hinge plant against the surge, sway, heave and yaw rows of the same
    equations at p = q = 0 and zero roll and pitch (the hinges absorb the roll and pitch
    rows). With the distinct parameters the lateral CG couples surge and sway to yaw through
    M_RB[0:2, 5] and the rigid-body Coriolis. Measured gaps (position m, yaw rad, nu4) at
    4 ms: default 2.9e-3, 1.2e-3, 1.8e-3; distinct 2.5e-3, 4.4e-4, 2.4e-3; ratio 0.500 per
    halving. Richardson residuals from (2, 1) ms: default 5.9e-7, 1.7e-7, 6.3e-7; distinct
    6.3e-7, 2.6e-7, 8.8e-7 (0.06 % to 0.24 % of the 1 ms gap), ratio 0.250. Same
    tolerances as the 6-DOF test."""
    e, rich, ref = _convergence(runs, case, 4)
    assert np.ptp(ref[:, 3]) > 1.0                          # it really turns
    assert e[0].max() < 1e-2
    assert e[2].min() > 1e-4
    np.testing.assert_allclose(e[1] / e[0], 0.5, atol=0.02)
    np.testing.assert_allclose(e[2] / e[1], 0.5, atol=0.02)
    assert np.all(rich[1] < 0.01 * e[2])
    np.testing.assert_allclose(rich[1] / rich[0], 0.25, atol=0.03)


# ----------------------------------------------------------------------- read-outs
READOUTS = ("position", "quat", "nu", "nu6", "nu4", "eta", "eta_dot", "rpy", "tau_applied",
            "tau_disturbance")


def _record_readouts(params, dof, dt, seconds):
    plant = MujocoPlant(params, dt=dt, dof=dof, disturbance=plant_disturbance)
    plant.step(THRUST_1)                                    # a used plant: reset must clear it
    plant.reset(eta=ETA0, nu=NU0 if dof == 6 else NU0[list(DOF4)])
    assert plant.t == 0.0
    np.testing.assert_array_equal(plant.qacc_solved, 0.0)   # no solve since the reset
    rec = {key: [getattr(plant, key)] for key in READOUTS}
    for k in range(int(round(seconds / dt))):
        plant.step(thrust(k * dt))
        for key in READOUTS:
            rec[key].append(getattr(plant, key))
    return {key: np.array(v) for key, v in rec.items()}


def _world_to_body_yaw(psi, v):
    """[c x + s y, -s x + c y, z, psi_dot] by hand (the 4-DOF lens nu4 = J(psi)^-1 eta_dot)."""
    c, s = np.cos(psi), np.sin(psi)
    return np.stack([c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1], v[:, 2], v[:, 3]],
                    axis=1)


def test_mujoco_6dof_readouts_against_reference_and_finite_differences(runs):
    """1.5 s of the distinct-parameter tumbling run at dt = 1 ms, read-outs at every step.

    * rpy: ZYX roll and pitch of the plant's own quaternion (to round-off), yaw = eta[3],
      continuous across the branch cut at pi (it starts at 2.6 and passes 4.8).
    * against the reference every 4 ms: position, the quaternion, nu6, rpy (reference yaw
      unwrapped), eta_dot[:3] = R(quat) v and eta_dot[3] = (q sin(roll) + r cos(roll)) /
      cos(pitch) of the reference state; all within the plant's O(dt) gap at 1 ms (measured
      at most 2.1e-3, in nu6; tolerance 5e-3).
    * finite differences of the plant's own trajectory: semi-implicit Euler moves the
      position by exactly dt times the new velocity, so (x(k+1) - x(k)) / dt equals
      eta_dot[:3] after the step to round-off (measured 1e-13; tolerance 1e-9); the central
      difference of the continuous yaw matches eta_dot[3] to 6e-4 rad/s (tolerance 5e-3),
      whereas r alone misses it by 0.34 rad/s at the 31 degrees of roll and 35 of pitch
      reached here, p in place of q by 0.51, sin and cos swapped by 2.2, the 1 / cos(pitch)
      dropped by 0.32, the sign of q sin(roll) flipped by 0.29: 57 to 440 times the
      tolerance.
    * thrust and disturbance as applied: held from the start of each step."""
    dt = 1e-3
    rec = _record_readouts(DISTINCT, 6, dt, 1.5)
    quat, nu6, rpy, eta, eta_dot = rec["quat"], rec["nu6"], rec["rpy"], rec["eta"], rec["eta_dot"]
    assert np.abs(rpy[:, 0]).max() > math.radians(25) and np.abs(rpy[:, 1]).max() > math.radians(25)
    assert eta[0, 3] < math.pi < eta[:, 3].max()

    # self-consistency of the read-outs
    np.testing.assert_allclose(np.linalg.norm(quat, axis=1), 1.0, atol=1e-12)
    own = np.array([quat_to_rpy(q) for q in quat])
    np.testing.assert_allclose(rpy[:, :2], own[:, :2], rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.angle(np.exp(1j * (rpy[:, 2] - own[:, 2]))), 0.0, atol=1e-9)
    np.testing.assert_array_equal(rpy[:, 2], eta[:, 3])
    assert np.abs(np.diff(eta[:, 3])).max() < 5.0 * dt      # continuous: no 2 pi jumps
    np.testing.assert_array_equal(eta[:, :3], rec["position"])
    np.testing.assert_array_equal(rec["nu"], nu6)
    velocity = np.einsum("nij,nj->ni", np.array([quat_to_matrix(q) for q in quat]), nu6[:, :3])
    np.testing.assert_allclose(eta_dot[:, :3], velocity, rtol=0, atol=1e-12)
    rate = np.array([euler_yaw_rate(a, w) for a, w in zip(own, nu6[:, 3:])])
    np.testing.assert_allclose(eta_dot[:, 3], rate, rtol=0, atol=1e-9)
    np.testing.assert_allclose(rec["nu4"], _world_to_body_yaw(eta[:, 3], eta_dot), atol=1e-12)
    # thrust and disturbance are held from the start of each step (the reference's zero-order
    # hold of the thrust; the disturbance at the step start is the plant's documented choice)
    times = dt * np.arange(len(eta) - 1)
    np.testing.assert_array_equal(rec["tau_applied"][1:], [thrust(t) for t in times])
    np.testing.assert_array_equal(
        rec["tau_disturbance"][1:],
        [plant_disturbance(t, e, n) for t, e, n in zip(times, eta[:-1], rec["nu4"][:-1])])

    # finite differences
    pos = rec["position"]
    np.testing.assert_allclose((pos[1:] - pos[:-1]) / dt, eta_dot[1:, :3], rtol=0, atol=1e-9)
    yaw_fd = (eta[2:, 3] - eta[:-2, 3]) / (2 * dt)
    assert np.abs(yaw_fd - eta_dot[1:-1, 3]).max() < 5e-3
    assert np.abs(yaw_fd - nu6[1:-1, 5]).max() > 0.1        # the test can tell r from psi_dot

    # against the reference, every 4 ms
    _, ref = runs.reference("distinct", 6)
    every = int(round(DT / dt))
    n = len(eta[::every])
    ref = ref[:n]
    ref_rpy = np.array([quat_to_rpy(q) for q in ref[:, 3:7]])
    ref_rpy[:, 2] = np.unwrap(ref_rpy[:, 2])
    ref_R = np.array([quat_to_matrix(q) for q in ref[:, 3:7]])
    ref_eta_dot = np.column_stack([
        np.einsum("nij,nj->ni", ref_R, ref[:, 7:10]),
        [euler_yaw_rate(a, w) for a, w in zip(ref_rpy, ref[:, 10:])]])
    tol = 5e-3
    np.testing.assert_allclose(eta[::every], np.column_stack([ref[:, :3], ref_rpy[:, 2]]),
                               rtol=0, atol=tol)
    np.testing.assert_allclose(rpy[::every], ref_rpy, rtol=0, atol=tol)
    assert max(rotation_angle(a, b) for a, b in zip(quat[::every], ref[:, 3:7])) < tol
    np.testing.assert_allclose(nu6[::every], ref[:, 7:], rtol=0, atol=tol)
    np.testing.assert_allclose(eta_dot[::every], ref_eta_dot, rtol=0, atol=tol)


def test_mujoco_4dof_readouts_against_reference_and_finite_differences(runs):
    """The same on the 4-DOF plant (distinct parameters, 1.5 s at 1 ms): roll = pitch = 0,
    quat = [cos(psi/2), 0, 0, sin(psi/2)], eta_dot = [R_z(psi) [u, v], w, r] and, by the
    Euler step, the forward difference of position and yaw equals eta_dot after the step
    (measured 1.5e-12; tolerance 1e-9); the plant's eta and nu against the reference within
    its O(dt) gap (measured 5.9e-4 at 1 ms, tolerance 5e-3)."""
    dt = 1e-3
    rec = _record_readouts(DISTINCT, 4, dt, 1.5)
    eta, eta_dot, nu = rec["eta"], rec["eta_dot"], rec["nu"]
    psi = eta[:, 3]
    assert eta[0, 3] < math.pi < psi.max()
    np.testing.assert_array_equal(rec["rpy"][:, :2], 0.0)
    np.testing.assert_array_equal(rec["rpy"][:, 2], psi)
    np.testing.assert_allclose(
        rec["quat"], np.column_stack([np.cos(psi / 2), 0 * psi, 0 * psi, np.sin(psi / 2)]),
        rtol=0, atol=1e-12)
    np.testing.assert_array_equal(rec["nu6"][:, [3, 4]], 0.0)
    np.testing.assert_array_equal(rec["nu6"][:, list(DOF4)], nu)
    c, s = np.cos(psi), np.sin(psi)
    expected = np.column_stack([c * nu[:, 0] - s * nu[:, 1], s * nu[:, 0] + c * nu[:, 1],
                                nu[:, 2], nu[:, 3]])
    np.testing.assert_allclose(eta_dot, expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rec["nu4"], nu, rtol=0, atol=1e-12)
    np.testing.assert_allclose((eta[1:] - eta[:-1]) / dt, eta_dot[1:], rtol=0, atol=1e-9)

    _, ref = runs.reference("distinct", 4)
    every = int(round(DT / dt))
    ref = ref[:len(eta[::every])]
    np.testing.assert_allclose(eta[::every], ref[:, :4], rtol=0, atol=5e-3)
    np.testing.assert_allclose(nu[::every], ref[:, 4:], rtol=0, atol=5e-3)


# ----------------------------------------------------------------------- hydrodynamics terms
def _random_states(n, seed):
    """Velocities with all six components nonzero and of both signs, unit quaternions."""
    rng = np.random.default_rng(seed)
    nus = rng.uniform(0.2, 1.5, (n, 6)) * rng.choice([-1.0, 1.0], (n, 6))
    quats = rng.normal(size=(n, 4))
    quats /= np.linalg.norm(quats, axis=1)[:, None]
    return nus, quats, rng


@pytest.mark.parametrize("case", CASES)
def test_added_mass_coriolis_and_damping_match_reference(case):
    """Hydrodynamics.added_mass_coriolis = Kirchhoff's [w x M_A11 v; w x M_A22 w + v x M_A11 v]
    and damping = D nu + D_q nu |nu| of the reference, at random states where every term is
    nonzero, for array and list input; the values of the six axes all differ (distinct
    case), so a swapped index, sign or cross-product order shows (relative 1e-12)."""
    params = CASES[case]
    ref, hydro = Reference6DOF(params), Hydrodynamics(params)
    # the documented attributes: params, diag(M_A), drag coefficients, B
    assert hydro.params is params
    np.testing.assert_array_equal(hydro.added_mass, ref.added)
    np.testing.assert_array_equal(hydro.linear_damping, ref.d_lin)
    np.testing.assert_array_equal(hydro.quadratic_damping, ref.d_quad)
    assert hydro.buoyancy == ref.buoyancy
    nus, _, _ = _random_states(8, 11)
    for nu in nus:
        expected = ref.coriolis_added(nu)
        assert np.abs(expected).min() > 1e-3               # no component vanishes
        np.testing.assert_allclose(hydro.added_mass_coriolis(nu), expected, rtol=1e-12,
                                   atol=1e-12)
        np.testing.assert_allclose(hydro.added_mass_coriolis(list(nu)), expected, rtol=1e-12,
                                   atol=1e-12)
        np.testing.assert_allclose(hydro.damping(nu), ref.damping(nu), rtol=1e-12, atol=0)
        np.testing.assert_allclose(hydro.damping(list(nu)), ref.damping(nu), rtol=1e-12, atol=0)
    # by hand at one state: quadratic drag opposes the motion on every axis
    nu = np.array([1.0, -2.0, 0.5, -1.5, 2.5, -0.5])
    d, dq = np.array(params.linear_damping), np.array(params.quadratic_damping)
    np.testing.assert_allclose(hydro.damping(nu), d * nu + dq * np.sign(nu) * nu ** 2, rtol=1e-12)


def _buoyancy(ref, up):
    """[B up; 0]: the buoyancy acts at the origin, so it has no moment there."""
    return np.concatenate([ref.buoyancy * np.asarray(up), np.zeros(3)])


@pytest.mark.parametrize("case", CASES)
def test_nonacc_wrench_matches_reference(case):
    """nonacc_wrench(nu, up, force) = force - C_A nu - D nu - d(nu) + B up: everything of the
    reference's right-hand side except the rigid body (C_RB and the weight, which MuJoCo
    handles), with up = R^T e_z of a random attitude, force = thrust minus disturbance;
    into a caller's buffer and into a fresh array, twice (no state kept between calls)."""
    params = CASES[case]
    ref, hydro = Reference6DOF(params, disturbance=disturbance), Hydrodynamics(params)
    nus, quats, rng = _random_states(6, 12)
    buf = np.empty(6)
    for nu, quat in zip(nus, quats):
        up = quat_to_matrix(quat)[2]
        tau = ref.forcing(rng.uniform(0, 2), rng.uniform(-80, 80, 4), rng.normal(size=3),
                          rng.uniform(-3, 3), rng.normal(size=4))
        assert tau[3] == tau[4] == 0.0 and np.all(tau[list(DOF4)] != 0)
        expected = tau - ref.coriolis_added(nu) - ref.damping(nu) + _buoyancy(ref, up)
        for _ in range(2):
            out = hydro.nonacc_wrench(nu, up, tau, out=buf)
            assert out is buf
            np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-10)
            np.testing.assert_allclose(hydro.nonacc_wrench(nu, up, tau), expected, rtol=1e-12,
                                       atol=1e-10)
    # buoyancy alone, level and at rest: B e_z, B from params (6 N above the weight: distinct)
    np.testing.assert_allclose(hydro.nonacc_wrench(np.zeros(6), [0.0, 0.0, 1.0], np.zeros(6)),
                               [0, 0, ref.buoyancy, 0, 0, 0], rtol=1e-15, atol=0)


@pytest.mark.parametrize("case", CASES)
def test_coupled_solve_with_identity_jacobian_is_the_equation_of_motion(case):
    """AddedMassCoupling.solve with T = I and b = 0 (the free body expressed in nu itself),
    M_q = the reference's M_RB about the origin, w_nonacc from the reference and the
    engine's other forces qfrc_other = -C_RB nu + the weight wrench: qacc must be the
    reference's nu_dot = (M_RB + M_A)^-1 (tau - C_RB nu - C_A nu - D nu - d(nu) - g); the
    returned joint force w_nonacc - M_A nu_dot makes the engine's rigid-body equation
    M_RB qacc = qfrc + qfrc_other hold (relative 1e-10)."""
    params = CASES[case]
    ref = Reference6DOF(params)
    coupling = AddedMassCoupling(params.added_mass, 6)
    nus, quats, rng = _random_states(5, 13)
    for nu, quat in zip(nus, quats):
        up = quat_to_matrix(quat)[2]
        tau = ref.forcing(0.0, rng.uniform(-80, 80, 4), None, None, None)
        w_nonacc = tau - ref.coriolis_added(nu) - ref.damping(nu) + _buoyancy(ref, up)
        weight = -ref.weight * up
        qfrc_other = -ref.coriolis_rb(nu) + np.concatenate([weight, np.cross(ref.rg, weight)])
        expected = ref.nu_dot(nu, up, tau)
        qfrc = coupling.solve(ref.M_RB.copy(), np.eye(6), np.zeros(6), w_nonacc, qfrc_other)
        np.testing.assert_allclose(coupling.qacc, expected, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(coupling.nu_dot, expected, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(qfrc, w_nonacc - ref.added * expected, rtol=1e-10,
                                   atol=1e-10)
        np.testing.assert_allclose(ref.M_RB @ coupling.qacc, qfrc + qfrc_other, rtol=1e-10,
                                   atol=1e-10)


@pytest.mark.parametrize("nv", [6, 4])
def test_coupled_solve_general_jacobian_and_velocity_term(nv):
    """(M_q + T^T M_A T) qacc = T^T (w - M_A b) + qfrc_other, nu_dot = T qacc + b and
    qfrc = T^T (w - M_A nu_dot) against numpy's solve, with a non-square, non-symmetric T,
    a nonzero b, distinct added masses and a mass matrix whose Cholesky pivots are below 1
    (so a clamped pivot would show); the same object solves a second, different system."""
    rng = np.random.default_rng(14 + nv)
    added = np.array([0.31, 0.72, 0.45, 0.07, 0.53, 0.66])
    coupling = AddedMassCoupling(added, nv)
    for _ in range(2):
        T = rng.normal(size=(6, nv))
        b, w = rng.normal(size=6), rng.normal(size=6)
        other = rng.normal(size=nv)
        A = rng.normal(size=(nv, nv))
        mass = 0.05 * (A @ A.T) + 0.02 * np.eye(nv)       # SPD, eigenvalues well below 1
        mass_given = mass.copy()
        total = mass + T.T @ np.diag(added) @ T
        assert np.linalg.cholesky(total).diagonal().min() < 1.0
        qacc = np.linalg.solve(total, T.T @ (w - added * b) + other)
        nu_dot = T @ qacc + b
        qfrc = coupling.solve(mass_given, T, b, w, other)
        np.testing.assert_array_equal(mass_given, mass)        # the caller's matrix untouched
        np.testing.assert_allclose(coupling.qacc, qacc, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(coupling.nu_dot, nu_dot, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(qfrc, T.T @ (w - added * nu_dot), rtol=1e-10, atol=1e-12)


def test_coupled_solve_rejects_an_indefinite_matrix():
    coupling = AddedMassCoupling(np.ones(6), 6)
    with pytest.raises(np.linalg.LinAlgError, match="positive definite"):
        coupling.solve(-10.0 * np.eye(6), np.eye(6), np.zeros(6), np.zeros(6), np.zeros(6))


@pytest.mark.parametrize("case", CASES)
def test_kinetic_energy_is_quadratic_form_of_reference_mass(case):
    """kinetic_energy(params, nu) = nu^T (M_RB + M_A) nu / 2 with the reference's own M_RB
    about the origin (CG offset) and M_A, for one state and for batches (relative 1e-12);
    and by hand for a pure surge: (m + X_udot) u^2 / 2."""
    params = CASES[case]
    ref = Reference6DOF(params)
    nus, _, _ = _random_states(6, 15)
    expected = np.array([0.5 * nu @ ref.M @ nu for nu in nus])
    assert kinetic_energy(params, nus[0]) == pytest.approx(expected[0], rel=1e-12)
    np.testing.assert_allclose(kinetic_energy(params, nus), expected, rtol=1e-12)
    np.testing.assert_allclose(kinetic_energy(params, nus.reshape(2, 3, 6)),
                               expected.reshape(2, 3), rtol=1e-12)
    assert kinetic_energy(params, [2.0, 0, 0, 0, 0, 0]) == pytest.approx(
        0.5 * (params.mass + params.added_mass[0]) * 4.0, rel=1e-12)


@pytest.mark.parametrize("dof", [6, 4])
def test_mujoco_without_disturbance_matches_reference(dof):
    """disturbance=None: the plant applies the thrust alone (tau_disturbance stays zero) and
    follows the reference without disturbance, 0.5 s of the tumbling start at dt = 2 ms.
    Measured largest gaps (the O(dt) integrator gap): 6-DOF 5.3e-4 m, 1.4e-3 rad, 1.3e-3 in
    nu; 4-DOF 2.8e-4 m, 1.1e-4 rad, 1.9e-4. Tolerance 3e-3."""
    dt = 2e-3
    plant = MujocoPlant(DISTINCT, dt=dt, dof=dof)
    nu0 = NU0 if dof == 6 else NU0[list(DOF4)]
    plant.reset(eta=ETA0, nu=nu0)
    ref = Reference6DOF(DISTINCT, thrust)
    rows = []
    for k in range(250):
        plant.step(thrust(k * dt))
        np.testing.assert_array_equal(plant.tau_disturbance, np.zeros(4))
        rows.append(np.concatenate([plant.position, plant.quat, plant.nu6]) if dof == 6
                    else np.concatenate([plant.eta, plant.nu]))
    if dof == 6:
        x0 = np.concatenate([ETA0[:3], quat_from_yaw(ETA0[3]), NU0])
        _, xs = ref.simulate(x0, 0.5, dt)
        gap = gaps6(np.array(rows), xs[1:])
    else:
        _, xs = ref.simulate4(np.concatenate([ETA0, nu0]), 0.5, dt)
        gap = gaps4(np.array(rows), xs[1:])
    assert gap.max() < 3e-3
