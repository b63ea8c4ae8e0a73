"""Physics of the paper's 4-DOF model and its RK4 plant."""

import dataclasses

import numpy as np
import pytest

import armftc
from armftc.model import model4
from armftc.model.kinematics import J, J_dot, J_inv
from armftc.plants import SimplifiedPlant

P = armftc.AUVParams()


def test_kinematics_inverse_and_derivative():
    rng = np.random.default_rng(1)
    psi, r = rng.uniform(-7, 7, 50), rng.normal(size=50)
    np.testing.assert_allclose(J(psi) @ J_inv(psi), np.broadcast_to(np.eye(4), (50, 4, 4)),
                               atol=1e-15)
    h = 1e-6  # central difference of J(psi(t)) with psi_dot = r
    num = (J(psi + h * r) - J(psi - h * r)) / (2 * h)
    np.testing.assert_allclose(J_dot(psi, r), num, atol=1e-8)


def test_coriolis_does_no_work_but_is_not_skew_symmetric():
    q = np.random.default_rng(2).normal(size=(200, 4)) * 3
    C = model4.coriolis_matrix(P, q)
    work = np.einsum("ni,nij,nj->n", q, C, q)
    np.testing.assert_allclose(work, 0.0, atol=1e-10)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", C, q), model4.coriolis_force(P, q))
    assert np.abs(C + np.swapaxes(C, 1, 2)).max() > 1.0  # the paper's point: P1 fails


def test_transformed_model_equals_body_model():
    """M* eta_ddot + F* eta_dot + g* = J (M q_dot + C q + D q + d) for consistent states."""
    rng = np.random.default_rng(3)
    psi, q, q_dot = rng.uniform(-4, 4, 30), rng.normal(size=(30, 4)), rng.normal(size=(30, 4))
    Jm = J(psi)
    eta_dot = np.einsum("nij,nj->ni", Jm, q)
    eta_ddot = np.einsum("nij,nj->ni", Jm, q_dot) + np.einsum("nij,nj->ni", J_dot(psi, q[:, 3]), q)
    Ms, Fs, gs = model4.transformed_model(P, psi, q)
    lhs = np.einsum("nij,nj->ni", Ms, eta_ddot) + np.einsum("nij,nj->ni", Fs, eta_dot) + gs
    body = P.m4 * q_dot + model4.coriolis_force(P, q) + model4.damping_force(P, q)
    np.testing.assert_allclose(lhs, np.einsum("nij,nj->ni", Jm, body), atol=1e-10)


def _coast(params, q0, seconds, dt=1e-3):
    plant = SimplifiedPlant(params, dt=dt)
    plant.reset(eta=(0, 0, 0, 0.3), nu=q0)
    energy = [model4.kinetic_energy(params, plant.nu)]
    for _ in range(int(round(seconds / dt))):
        plant.step(np.zeros(4))
        energy.append(model4.kinetic_energy(params, plant.nu))
    return np.array(energy)


def test_energy_conserved_without_damping():
    free = dataclasses.replace(P, linear_damping=(0,) * 6, quadratic_damping=(0,) * 6)
    energy = _coast(free, (1.0, -0.5, 0.3, 0.8), 10.0)
    assert np.abs(energy / energy[0] - 1).max() < 1e-8


def test_energy_strictly_dissipated_with_damping():
    energy = _coast(P, (1.0, -0.5, 0.3, 0.8), 5.0)
    assert np.all(np.diff(energy) < 0)


@pytest.mark.slow
@pytest.mark.parametrize("axis", range(4))
def test_terminal_velocity_is_root_of_drag_law(axis):
    force = 50.0
    tau = np.zeros(4)
    tau[axis] = force
    plant = SimplifiedPlant(P)
    plant.reset()
    for _ in range(30_000):  # 30 s: many time constants M / (D + 2 k v)
        plant.step(tau)
    lin, quad = P.d4_linear[axis], P.d4_quadratic[axis]
    v_expected = (-lin + np.sqrt(lin ** 2 + 4 * quad * force)) / (2 * quad)
    assert plant.nu[axis] == pytest.approx(v_expected, rel=1e-3)
    others = np.delete(plant.nu, axis)
    np.testing.assert_allclose(others, 0.0, atol=1e-12)


def test_initial_acceleration_is_force_over_total_mass():
    tau = np.array([30.0, -20.0, 10.0, 5.0])
    plant = SimplifiedPlant(P, dt=1e-4)
    plant.reset()
    plant.step(tau)
    np.testing.assert_allclose(plant.nu / plant.dt, tau / P.m4, rtol=1e-3)


def test_plant_saturates_command_and_reports_applied_force():
    plant = SimplifiedPlant(P)
    plant.reset()
    plant.step((1000.0, -1000.0, 5.0, 0.0))
    np.testing.assert_array_equal(plant.tau_applied, [300, -300, 5, 0])
    np.testing.assert_array_equal(plant.saturated(), [True, True, False, False])


def test_disturbance_enters_with_the_papers_sign():
    """+tau_u on the left-hand side: a constant disturbance equal to the command cancels it."""
    plant = SimplifiedPlant(P, disturbance=lambda t, eta, nu: np.array([10.0, 0, 0, 0]))
    plant.reset()
    for _ in range(100):
        plant.step((10.0, 0, 0, 0))
    np.testing.assert_allclose(plant.nu, 0.0, atol=1e-15)


def test_time_is_a_step_count_without_drift():
    plant = SimplifiedPlant(P)
    plant.reset()
    for _ in range(1000):
        plant.step(np.zeros(4))
    assert plant.t == 1.0


@pytest.mark.parametrize("kwargs, match", [
    (dict(eta=(0, 0, 0)), r"eta: expected shape \(4,\)"),
    (dict(eta=(0, 0, 0, 0), nu=(0, 0, 0, 0, 0, 0)), r"nu: expected shape"),
    (dict(eta=(0, 0, float("inf"), 0)), "finite"),
])
def test_bad_reset_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SimplifiedPlant(P).reset(**kwargs)


def test_bad_step_and_dt_rejected():
    plant = SimplifiedPlant(P)
    plant.reset()
    with pytest.raises(ValueError, match=r"tau: expected shape \(4,\)"):
        plant.step((1.0, 2.0, 3.0))
    for dt in (0.0, -1e-3, float("nan")):
        with pytest.raises(ValueError, match="dt"):
            SimplifiedPlant(P, dt=dt)


def test_non_finite_command_raises_divergence_with_time():
    plant = SimplifiedPlant(P)
    plant.reset()
    plant.step(np.zeros(4))
    with pytest.raises(armftc.SimulationDivergedError, match=r"t = 0\.0010"):
        plant.step((np.nan, 0, 0, 0))
