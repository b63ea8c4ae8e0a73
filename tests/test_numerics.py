"""Numbers of the building blocks, pinned against hand values and independent implementations:
kinematics, the 4-DOF model, the simplified plant's RK4 (one step against a textbook RK4
written here, and its order of convergence), references, disturbances, the plant base class
and ``make_plant``.

Parameters ``Q`` have all-different entries (m4 = [4, 7, 12, 18], D = [1.5, 2.5, 3.5, 4.5],
d = [0.25, 0.75, 1.25, 1.75]) so that a swapped index changes the answer."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import armftc
import armftc.plants
from armftc.model import model4
from armftc.model.disturbances import NoDisturbance, PaperDisturbance, make_disturbance
from armftc.errors import SimulationDivergedError
from armftc.model.kinematics import J, J_dot, J_inv, body_to_world, unwrap_angle, world_to_body
from armftc.model.params import AUVParams
from armftc.plants import PLANTS, Plant, SimplifiedPlant, make_plant
from armftc.plants.base import as_vector, check_dt
from armftc.model.references import Constant, Helix, ReferenceSample

# m4 = mass + added mass: [3+1, 3+4, 3+9, I_z + N_rdot = 7+11] = [4, 7, 12, 18]
# roll/pitch entries (99, 98, 97, 96) are not in the 4-DOF model
Q = AUVParams(mass=3.0, inertia=(20.0, 21.0, 7.0), added_mass=(1.0, 4.0, 9.0, 2.0, 3.0, 11.0),
              linear_damping=(1.5, 2.5, 3.5, 99.0, 98.0, 4.5),
              quadratic_damping=(0.25, 0.75, 1.25, 97.0, 96.0, 1.75))
M4, DL, DQ = np.array([4.0, 7.0, 12.0, 18.0]), np.array([1.5, 2.5, 3.5, 4.5]), \
    np.array([0.25, 0.75, 1.25, 1.75])
S3 = math.sqrt(3.0)


def test_test_parameters_are_what_the_comments_say():
    np.testing.assert_array_equal(Q.m4, M4)
    np.testing.assert_array_equal(Q.d4_linear, DL)
    np.testing.assert_array_equal(Q.d4_quadratic, DQ)


def _rot(psi):
    """J(psi) written out here, independently of armftc.model.kinematics."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


# ============================================================================ kinematics
@pytest.mark.parametrize("psi, c, s", [
    (0.0, 1.0, 0.0), (math.pi / 6, S3 / 2, 0.5), (math.pi / 2, 0.0, 1.0),
    (math.pi, -1.0, 0.0), (-2 * math.pi / 3, -0.5, -S3 / 2),
])
def test_J_J_inv_J_dot_hand_values(psi, c, s):
    expected = np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    np.testing.assert_allclose(J(psi), expected, atol=1e-15)
    np.testing.assert_allclose(J_inv(psi), expected.T, atol=1e-15)
    r = -1.7
    expected_dot = r * np.array([[-s, -c, 0, 0], [c, -s, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]])
    np.testing.assert_allclose(J_dot(psi, r), expected_dot, atol=1e-15)
    assert J(psi).shape == J_inv(psi).shape == J_dot(psi, r).shape == (4, 4)


def test_body_world_hand_values():
    # psi = pi/2: body x is world y. q = (1, 2, 3, 4) -> (-2, 1, 3, 4)
    np.testing.assert_allclose(body_to_world(math.pi / 2, (1, 2, 3, 4)), [-2, 1, 3, 4],
                               atol=1e-15)
    np.testing.assert_allclose(world_to_body(math.pi / 2, (-2, 1, 3, 4)), [1, 2, 3, 4],
                               atol=1e-15)
    # psi = pi/6, q = (2, 4, -1, 0.5): (2c - 4s, 2s + 4c) = (sqrt3 - 2, 1 + 2 sqrt3)
    np.testing.assert_allclose(body_to_world(math.pi / 6, (2, 4, -1, 0.5)),
                               [S3 - 2, 1 + 2 * S3, -1, 0.5], atol=1e-15)
    # world_to_body: (c vx + s vy, -s vx + c vy) = (sqrt3 + 2, -1 + 2 sqrt3)
    np.testing.assert_allclose(world_to_body(math.pi / 6, (2, 4, -1, 0.5)),
                               [S3 + 2, -1 + 2 * S3, -1, 0.5], atol=1e-15)


def test_kinematics_agree_with_each_other_batched():
    rng = np.random.default_rng(7)
    psi, q, r = rng.uniform(-9, 9, 5), rng.normal(size=(5, 4)), rng.normal(size=5)
    Jm, Ji, Jd = J(psi), J_inv(psi), J_dot(psi, r)
    assert Jm.shape == Ji.shape == Jd.shape == (5, 4, 4)
    for k in range(5):
        np.testing.assert_allclose(Jm[k], _rot(psi[k]), atol=1e-15)
        np.testing.assert_allclose(Ji[k], _rot(psi[k]).T, atol=1e-15)
        np.testing.assert_allclose(Jd[k], J_dot(psi[k], r[k]), atol=1e-15)
    np.testing.assert_allclose(Jm @ Ji, np.broadcast_to(np.eye(4), (5, 4, 4)), atol=1e-15)
    v = body_to_world(psi, q)
    assert v.shape == (5, 4)
    np.testing.assert_allclose(v, np.einsum("nij,nj->ni", Jm, q), atol=1e-14)
    np.testing.assert_allclose(world_to_body(psi, v), q, atol=1e-14)
    np.testing.assert_allclose(world_to_body(psi, q), np.einsum("nij,nj->ni", Ji, q),
                               atol=1e-14)
    # derivative of J(psi(t)) along psi_dot = r (central difference, error ~ h^2 = 1e-12)
    h = 1e-6
    np.testing.assert_allclose(Jd, (J(psi + h * r) - J(psi - h * r)) / (2 * h), atol=1e-8)


def test_kinematics_broadcasting():
    psi = np.array([0.0, math.pi / 2, math.pi])
    # one vector, many angles
    np.testing.assert_allclose(body_to_world(psi, (1.0, 2.0, 3.0, 4.0)),
                               [[1, 2, 3, 4], [-2, 1, 3, 4], [-1, -2, 3, 4]], atol=1e-15)
    np.testing.assert_allclose(world_to_body(psi, (1.0, 2.0, 3.0, 4.0)),
                               [[1, 2, 3, 4], [2, -1, 3, 4], [-1, -2, 3, 4]], atol=1e-15)
    # one angle, many vectors
    q = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 2.0]])
    np.testing.assert_allclose(body_to_world(math.pi / 2, q),
                               [[0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 1, 2]], atol=1e-15)
    np.testing.assert_allclose(world_to_body(math.pi / 2, q),
                               [[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, 2]], atol=1e-15)
    # J_dot: scalar psi with many rates, many angles with one rate, and a 2-D batch
    assert J_dot(0.3, np.array([1.0, 2.0])).shape == (2, 4, 4)
    np.testing.assert_allclose(J_dot(0.3, np.array([1.0, 2.0]))[1], 2 * J_dot(0.3, 1.0))
    assert J_dot(psi, 2.0).shape == (3, 4, 4)
    np.testing.assert_allclose(J_dot(psi, 2.0)[1], J_dot(math.pi / 2, 2.0), atol=1e-15)
    assert J(np.zeros((2, 3))).shape == (2, 3, 4, 4)
    assert J_inv(np.zeros((2, 3))).shape == (2, 3, 4, 4)
    np.testing.assert_array_equal(J(np.int64(0)), np.eye(4))   # integer angle accepted


@pytest.mark.parametrize("previous, wrapped, expected", [
    (0.0, 0.1, 0.1),
    (0.0, -0.1, -0.1),
    (3.1, -3.1, 2 * math.pi - 3.1),        # across +pi: keep going up
    (-3.1, 3.1, 3.1 - 2 * math.pi),        # across -pi: keep going down
    (20 * math.pi + 0.3, 0.35, 20 * math.pi + 0.35),   # ten turns up
    (-7.0, 3.0, 3.0 - 4 * math.pi),        # nearest of 3 - 2 pi = -3.28 and 3 - 4 pi = -9.57
    (1.0, 1.0 + 6 * math.pi, 1.0),         # wrapped itself off by three turns
])
def test_unwrap_angle_hand_values(previous, wrapped, expected):
    assert unwrap_angle(previous, wrapped) == pytest.approx(expected, abs=1e-12)


def test_unwrap_angle_is_the_nearest_continuous_angle():
    rng = np.random.default_rng(11)
    for previous, wrapped in zip(rng.uniform(-50, 50, 200), rng.uniform(-math.pi, math.pi, 200)):
        out = unwrap_angle(previous, wrapped)
        turns = (out - wrapped) / (2 * math.pi)
        assert turns == pytest.approx(round(turns), abs=1e-9)   # same angle modulo 2 pi
        assert abs(out - previous) <= math.pi + 1e-12            # the nearest one
    # a yaw that turns at 0.9 rad per sample for 100 samples unwraps back to the ramp
    ramp = 0.9 * np.arange(100) - 3.0
    wrapped = np.arctan2(np.sin(ramp), np.cos(ramp))
    out = [wrapped[0]]
    for w in wrapped[1:]:
        out.append(unwrap_angle(out[-1], w))
    np.testing.assert_allclose(out, ramp, atol=1e-9)


# ================================================================================ model4
# q = (u, v, w, r) = (0.5, -2, 1.5, 3): every entry different, one negative
QV = np.array([0.5, -2.0, 1.5, 3.0])
# C q = [-m22 r v, m11 r u, 0, (m22 - m11) u v] = [-7*3*(-2), 4*3*0.5, 0, 3*0.5*(-2)]
CQ = np.array([42.0, 6.0, 0.0, -3.0])
# D q + d q|q|: 1.5*0.5 + 0.25*0.25, 2.5*(-2) + 0.75*(-4), 3.5*1.5 + 1.25*2.25, 4.5*3 + 1.75*9
DAMP = np.array([0.8125, -8.0, 8.0625, 29.25])


def test_coriolis_matrix_entries():
    C = model4.coriolis_matrix(Q, QV)
    expected = np.zeros((4, 4))
    expected[0, 1] = -21.0     # -m22 r = -7 * 3
    expected[1, 0] = 12.0      # m11 r = 4 * 3
    expected[3, 0] = -6.0      # (m22 - m11) v = 3 * (-2)
    np.testing.assert_array_equal(C, expected)
    np.testing.assert_allclose(C @ QV, CQ, rtol=1e-15)


def test_coriolis_and_damping_forces_hand_values():
    np.testing.assert_allclose(model4.coriolis_force(Q, QV), CQ, rtol=1e-15)
    np.testing.assert_allclose(model4.damping_force(Q, QV), DAMP, rtol=1e-15)
    # the same with every sign flipped: C q is even in q, drag is odd
    np.testing.assert_allclose(model4.coriolis_force(Q, -QV), CQ, rtol=1e-15)
    np.testing.assert_allclose(model4.damping_force(Q, -QV), -DAMP, rtol=1e-15)


def test_integer_velocities_give_float_forces():
    # mass 3.25: m11 = 4.25, m22 = 7.25; q = (1, 2, 0, 1) as integers
    p = dataclasses.replace(Q, mass=3.25)
    # [-m22 r v, m11 r u, 0, (m22 - m11) u v] = [-14.5, 4.25, 0, 6]
    np.testing.assert_array_equal(model4.coriolis_force(p, [1, 2, 0, 1]), [-14.5, 4.25, 0, 6])
    np.testing.assert_array_equal(model4.coriolis_matrix(p, [1, 2, 0, 1]) @ [1, 2, 0, 1],
                                  [-14.5, 4.25, 0, 6])


def test_acceleration_hand_values():
    tau, tau_u = np.array([10.0, -20.0, 30.0, 40.0]), np.array([1.0, 2.0, 3.0, 4.0])
    # (tau - tau_u - C q - D q - d) / m4
    expected = np.array([(10 - 1 - 42 - 0.8125) / 4, (-20 - 2 - 6 + 8) / 7,
                         (30 - 3 - 0 - 8.0625) / 12, (40 - 4 + 3 - 29.25) / 18])
    np.testing.assert_allclose(model4.acceleration(Q, QV, tau, tau_u), expected, rtol=1e-15)
    # without a disturbance (default tau_u = 0)
    expected0 = np.array([(10 - 42 - 0.8125) / 4, (-20 - 6 + 8) / 7, (30 - 8.0625) / 12,
                          (40 + 3 - 29.25) / 18])
    np.testing.assert_allclose(model4.acceleration(Q, QV, tau), expected0, rtol=1e-15)
    # at rest the acceleration is the net force over the total mass
    np.testing.assert_allclose(model4.acceleration(Q, np.zeros(4), tau, tau_u),
                               (tau - tau_u) / M4, rtol=1e-15)


def test_kinetic_energy_hand_value():
    # (4*0.25 + 7*4 + 12*2.25 + 18*9) / 2 = (1 + 28 + 27 + 162) / 2 = 109
    assert model4.kinetic_energy(Q, QV) == pytest.approx(109.0, rel=1e-15)
    np.testing.assert_allclose(model4.kinetic_energy(Q, np.stack([QV, 2 * QV, 0 * QV])),
                               [109.0, 436.0, 0.0], rtol=1e-15)


def test_model4_batched_shapes_and_rows():
    qs = np.stack([QV, -0.5 * QV, np.array([1.0, 2.0, 3.0, 4.0])])      # 3 rows, not 4
    C = model4.coriolis_matrix(Q, qs)
    assert C.shape == (3, 4, 4)
    assert model4.coriolis_force(Q, qs).shape == model4.damping_force(Q, qs).shape == (3, 4)
    tau = np.array([1.0, -2.0, 3.0, -4.0])
    acc = model4.acceleration(Q, qs, tau)
    for k in range(3):
        np.testing.assert_array_equal(C[k], model4.coriolis_matrix(Q, qs[k]))
        np.testing.assert_allclose(model4.coriolis_force(Q, qs[k]), C[k] @ qs[k], rtol=1e-14)
        np.testing.assert_array_equal(acc[k], model4.acceleration(Q, qs[k], tau))


def test_transformed_model_hand_values():
    psi = math.pi / 3
    c, s = 0.5, S3 / 2
    M_star, F_star, g_star = model4.transformed_model(Q, psi, QV)
    # M* = J diag(m) J^T: [[m11 c^2 + m22 s^2, (m11 - m22) c s], [., m11 s^2 + m22 c^2]]
    expected_M = np.diag([4 * c * c + 7 * s * s, 4 * s * s + 7 * c * c, 12.0, 18.0])
    expected_M[0, 1] = expected_M[1, 0] = (4 - 7) * c * s
    np.testing.assert_allclose(M_star, expected_M, atol=1e-14)
    # J^-1 J_dot = r [[0, -1], [1, 0]], so C - M J^-1 J_dot + D is, with r = 3, v = -2,
    # [[d1, (m11 - m22) r], [(m11 - m22) r, d2]] = [[1.5, -9], [-9, 2.5]], d3 = 3.5, d4 = 4.5
    # and the yaw row's (m22 - m11) v = -6 under u.
    F_body = np.array([[1.5, -9.0, 0, 0], [-9.0, 2.5, 0, 0], [0, 0, 3.5, 0], [-6.0, 0, 0, 4.5]])
    R = _rot(psi)
    np.testing.assert_allclose(F_star, R @ F_body @ R.T, atol=1e-13)
    # the yaw row rotated: (-6 c, -6 s, 0, 4.5)
    np.testing.assert_allclose(F_star[3], [-3.0, -3 * S3, 0.0, 4.5], atol=1e-13)
    # g* = J d q|q|, d q|q| = (0.0625, -3, 2.8125, 15.75)
    d = np.array([0.0625, -3.0, 2.8125, 15.75])
    np.testing.assert_allclose(g_star, [c * d[0] - s * d[1], s * d[0] + c * d[1], d[2], d[3]],
                               atol=1e-14)


def test_transformed_model_batched():
    psi = np.array([0.3, -2.0, 4.0])
    qs = np.stack([QV, -QV, np.array([0.1, 0.2, -0.3, -0.4])])
    Ms, Fs, gs = model4.transformed_model(Q, psi, qs)
    assert Ms.shape == Fs.shape == (3, 4, 4) and gs.shape == (3, 4)
    for k in range(3):
        m1, f1, g1 = model4.transformed_model(Q, psi[k], qs[k])
        np.testing.assert_allclose(Ms[k], m1, atol=1e-14)
        np.testing.assert_allclose(Fs[k], f1, atol=1e-13)
        np.testing.assert_allclose(gs[k], g1, atol=1e-14)


# ============================================================== simplified plant, RK4
def _deriv(params, tau, dist, t, x):
    """Right-hand side of the 4-DOF model written out here: x = [eta, q]."""
    eta, q = x[:4], x[4:]
    u, v, w, r = q
    m = params.m4
    cq = np.array([-m[1] * r * v, m[0] * r * u, 0.0, (m[1] - m[0]) * u * v])
    drag = params.d4_linear * q + params.d4_quadratic * q * np.abs(q)
    tau_u = np.zeros(4) if dist is None else np.asarray(dist(t, eta, q))
    return np.concatenate([_rot(eta[3]) @ q, (tau - tau_u - cq - drag) / m])


def _textbook_rk4(params, tau, dist, t, x, h):
    k1 = _deriv(params, tau, dist, t, x)
    k2 = _deriv(params, tau, dist, t + h / 2, x + h / 2 * k1)
    k3 = _deriv(params, tau, dist, t + h / 2, x + h / 2 * k2)
    k4 = _deriv(params, tau, dist, t + h, x + h * k3)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def _smooth_disturbance(t, eta, nu):
    """Depends on t, eta and nu, so that every stage's time and state matter."""
    return np.array([0.6 * math.sin(2.0 * t) + 0.2 * eta[0], 0.4 * math.cos(eta[1] + t),
                     0.3 * math.sin(eta[3]) - 0.2 * eta[2], 0.2 * nu[1] + 0.1 * nu[3] * t])


def test_one_rk4_step_equals_a_textbook_rk4_step():
    eta0, q0 = np.array([0.2, -0.1, 0.3, 0.4]), np.array([0.4, 0.3, -0.2, 1.6])
    h, tau = 0.05, np.array([5.0, -3.0, 2.0, 1.0])
    plant = SimplifiedPlant(Q, dt=h, disturbance=_smooth_disturbance)
    plant.reset(eta=eta0, nu=q0)
    x = np.concatenate([eta0, q0])
    for k in range(3):
        plant.step(tau)
        x = _textbook_rk4(Q, tau, _smooth_disturbance, k * h, x, h)
        np.testing.assert_allclose(plant.state_vector(), x, rtol=1e-13, atol=1e-14)
        assert plant.t == (k + 1) * h


T_ORDER = 2.0
Q_EQ = np.array([1.0, 0.8, 0.6, 1.0])          # equilibrium velocity of the constant thrust
Q_START = (0.4, 0.3, 0.2, 1.6)                 # starts away from it


def _final_state(h, disturbance=None, plant_cls=SimplifiedPlant):
    # the thrust that holds Q_EQ: C(q) q + D q + d(q) at Q_EQ (hand-written _deriv == 0)
    tau = -_deriv(Q, np.zeros(4), None, 0.0, np.concatenate([np.zeros(4), Q_EQ]))[4:] * Q.m4
    plant = plant_cls(Q, dt=h, disturbance=disturbance)
    plant.reset(eta=(0.2, -0.1, 0.3, 0.4), nu=Q_START)
    lowest = np.array(Q_START)
    for _ in range(int(round(T_ORDER / h))):
        plant.step(tau)
        lowest = np.minimum(lowest, plant.nu)
    return plant.eta, plant.nu, lowest


def _convergence_ratios(disturbance=None, plant_cls=SimplifiedPlant):
    """Error of the final eta and nu at h = 0.1, 0.05, 0.025 against a run at h = 0.1 / 64
    (whose own error is 64^4 ~ 1.7e7 times smaller), and the ratios err(h) / err(h/2)."""
    ref_eta, ref_nu, lowest = _final_state(0.1 / 64, disturbance, plant_cls)
    errs = []
    for h in (0.1, 0.05, 0.025):
        eta, nu, _ = _final_state(h, disturbance, plant_cls)
        errs.append((np.abs(eta - ref_eta).max(), np.abs(nu - ref_nu).max()))
    errs = np.array(errs)
    return errs[:-1] / errs[1:], errs, lowest, ref_eta


@pytest.mark.parametrize("disturbance", [None, _smooth_disturbance],
                         ids=["constant-thrust", "state-and-time-dependent-disturbance"])
def test_rk4_plant_is_fourth_order(disturbance):
    """Rotation (psi turns by ~2.5 rad), linear and quadratic drag and Coriolis coupling all
    act; u, v, w, r stay > 0 so that the |q| q drag is smooth along the path."""
    ratios, errs, lowest, ref_eta = _convergence_ratios(disturbance)
    assert np.all(lowest > 0.1)                  # measured min 0.2 (w)
    assert ref_eta[3] - 0.4 > 2.0                # the vehicle really turned
    assert errs[0, 0] > 1e-7 and errs[0, 1] > 1e-7   # truncation, not round-off, is measured
    # Measured ratios (eta, nu): 17.1, 16.6 / 14.7, 15.4 without disturbance, 16.2, 16.1 /
    # 16.3, 16.2 with it; a third-order scheme would give 8, a second-order one 4 (measured
    # 4.1 below), a first-order one 2.
    assert np.all((ratios > 12.0) & (ratios < 21.0)), ratios


class _MidpointPlant(SimplifiedPlant):
    """RK2 (midpoint rule): a plant with the second-order error the test must detect."""

    def _deriv(self, t, eta, q, tau):
        from armftc.model import model4
        from armftc.model.kinematics import body_to_world
        tau_u = self.disturbance_force(t, eta, q)
        return body_to_world(eta[3], q), model4.acceleration(self.params, q, tau, tau_u), tau_u

    def _integrate(self, tau):
        h, t = self.dt, self.t
        e, q = self._state[:4].copy(), self._state[4:].copy()
        k1e, k1q, tau_u = self._deriv(t, e, q, tau)
        k2e, k2q, _ = self._deriv(t + h / 2, e + h / 2 * k1e, q + h / 2 * k1q, tau)
        self._state[:4], self._state[4:], self.tau_disturbance = e + h * k2e, q + h * k2q, tau_u


def test_order_check_detects_a_second_order_integrator():
    ratios, *_ = _convergence_ratios(None, _MidpointPlant)
    assert np.all(ratios < 6.0), ratios          # measured ~4: the bound above rejects it


# ========================================================================= references
def test_helix_defaults_are_the_papers():
    h = Helix()
    assert (h.radius, h.omega, h.climb_rate, h.yaw_rate) == (2.0, 0.5, 0.1, 0.5)
    ref = h(3.0)
    np.testing.assert_allclose(ref.eta, [2 * math.sin(1.5), 2 * math.cos(1.5), 0.3, 1.5],
                               rtol=1e-15)


def test_helix_equals_its_formula_and_its_finite_differences():
    R, w, c, yr = 1.5, 0.7, -0.2, 0.3
    helix = Helix(radius=R, omega=w, climb_rate=c, yaw_rate=yr)
    for t in (0.0, 0.9, 7.3):
        ref = helix(t)
        assert isinstance(ref, ReferenceSample)
        np.testing.assert_allclose(
            ref.eta, [R * math.sin(w * t), R * math.cos(w * t), c * t, yr * t], atol=1e-15)
        np.testing.assert_allclose(
            ref.eta_dot, [R * w * math.cos(w * t), -R * w * math.sin(w * t), c, yr], atol=1e-15)
        np.testing.assert_allclose(
            ref.eta_ddot, [-R * w * w * math.sin(w * t), -R * w * w * math.cos(w * t), 0, 0],
            atol=1e-15)
        # central differences, error ~ h^2 |third derivative| < 1e-10 at h = 1e-5
        h = 1e-5
        a, b = helix(t + h), helix(t - h)
        np.testing.assert_allclose((a.eta - b.eta) / (2 * h), ref.eta_dot, atol=1e-8)
        np.testing.assert_allclose((a.eta_dot - b.eta_dot) / (2 * h), ref.eta_ddot, atol=1e-8)


@pytest.mark.parametrize("field", ["radius", "omega", "climb_rate", "yaw_rate"])
def test_helix_rejects_non_finite_parameters(field):
    with pytest.raises(ValueError, match=f"Helix.{field}"):
        Helix(**{field: float("nan")})


def test_constant_reference():
    ref = Constant((1.0, -2.0, 3.0, 7.0))
    a, b = ref(0.0), ref(12.5)
    for sample in (a, b):
        np.testing.assert_array_equal(sample.eta, [1.0, -2.0, 3.0, 7.0])
        np.testing.assert_array_equal(sample.eta_dot, np.zeros(4))
        np.testing.assert_array_equal(sample.eta_ddot, np.zeros(4))
    b.eta_dot[0] = 5.0                              # samples do not share arrays
    assert b.eta_ddot[0] == 0.0 and ref(1.0).eta_dot[0] == 0.0
    np.testing.assert_array_equal(Constant()(3.0).eta, np.zeros(4))


# ======================================================================= disturbances
@pytest.mark.parametrize("t, eta", [(0.37, (0.8, -1.3, 2.0, 2.5)), (2.0, (-1.1, 0.4, 0.0, -9.0))])
def test_paper_disturbance_formula(t, eta):
    # paper section 4: [20 cos(100 t x2), 20 sin(200 t), 10 sin(40 t x1), 20 cos(0.1 x4)],
    # x1 = x, x2 = y, x4 = psi
    x, y, _, psi = eta
    expected = [20 * math.cos(100 * t * y), 20 * math.sin(200 * t), 10 * math.sin(40 * t * x),
                20 * math.cos(0.1 * psi)]
    nu = np.array([9.0, 9.0, 9.0, 9.0])             # no velocity dependence
    np.testing.assert_allclose(PaperDisturbance()(t, np.array(eta), nu), expected, atol=1e-12)
    custom = PaperDisturbance(amplitude=(1.0, 2.0, 3.0, 4.0))
    np.testing.assert_allclose(custom(t, np.array(eta), nu),
                               np.array(expected) * [1 / 20, 2 / 20, 3 / 10, 4 / 20], atol=1e-12)


def test_make_disturbance_names():
    assert make_disturbance("paper") == PaperDisturbance()
    assert PaperDisturbance().amplitude == (20.0, 20.0, 10.0, 20.0)
    none = make_disturbance("none")
    assert isinstance(none, NoDisturbance)
    np.testing.assert_array_equal(none(1.0, np.ones(4), np.ones(4)), np.zeros(4))
    with pytest.raises(ValueError, match=r"unknown disturbance 'gale'.*'none', 'paper'"):
        make_disturbance("gale")


# ======================================================== plant base class, make_plant
LIM = AUVParams(tau_max=(10.0, 20.0, 30.0, 40.0))


def test_saturation_per_axis_strictly_above_the_limit_keeps_sign():
    plant = SimplifiedPlant(LIM)
    plant.reset()
    tau = np.array([10.0, -25.0, 29.0, -40.0000001])
    plant.step(tau)
    np.testing.assert_array_equal(plant.tau_commanded, tau)
    np.testing.assert_array_equal(plant.tau_applied, [10.0, -20.0, 29.0, -40.0])
    np.testing.assert_array_equal(plant.saturated(), [False, True, False, True])
    plant.step((-11.0, 20.0, 1e6, 0.5))
    np.testing.assert_array_equal(plant.tau_applied, [-10.0, 20.0, 30.0, 0.5])
    np.testing.assert_array_equal(plant.saturated(), [True, False, True, False])
    # the applied force, not the command, drives the model: at rest the first step gives
    # q = h tau_applied / m (RK4 of a constant acceleration, plus drag of order h^2)
    fresh = SimplifiedPlant(LIM, dt=1e-4)
    fresh.reset()
    fresh.step((-500.0, 500.0, 0.0, 0.0))
    # (r picks up (m22 - m11) u v h^2 ~ 1e-10 rad/s through the Coriolis term, hence atol)
    np.testing.assert_allclose(fresh.nu / fresh.dt, [-10.0 / LIM.m4[0], 20.0 / LIM.m4[1], 0, 0],
                               rtol=1e-3, atol=1e-6)


def test_disturbance_hook_sees_stage_times_and_states():
    calls = []

    def disturbance(t, eta, nu):
        calls.append((t, eta.copy(), nu.copy()))
        return [1, -2, 3, -4]                       # integers: the plant makes them floats

    h = 0.01
    plant = SimplifiedPlant(Q, dt=h, disturbance=disturbance)
    assert plant.disturbance is disturbance
    eta0, nu0 = np.array([1.0, 2.0, 3.0, 0.5]), np.array([0.1, 0.2, 0.3, 0.4])
    plant.reset(eta=eta0, nu=nu0)
    plant.step(np.zeros(4))
    # four RK4 stages at t, t + h/2, t + h/2, t + h; the first one on the state at t
    assert [c[0] for c in calls] == [0.0, h / 2, h / 2, h]
    np.testing.assert_array_equal(calls[0][1], eta0)
    np.testing.assert_array_equal(calls[0][2], nu0)
    # second stage: the state advanced by h/2 along the first slope
    np.testing.assert_allclose(calls[1][1], eta0 + h / 2 * (_rot(0.5) @ nu0), rtol=1e-14)
    # tau_disturbance is the value at the start of the step, as floats
    np.testing.assert_array_equal(plant.tau_disturbance, [1.0, -2.0, 3.0, -4.0])
    assert plant.tau_disturbance.dtype == np.float64
    force = plant.disturbance_force(0.0, eta0, nu0)
    assert force.dtype == np.float64 and force.tolist() == [1.0, -2.0, 3.0, -4.0]
    # the disturbance enters with the paper's sign: tau_u = tau cancels it exactly
    calls.clear()
    plant.reset(eta=eta0)
    plant.step((1.0, -2.0, 3.0, -4.0))
    np.testing.assert_array_equal(plant.nu, np.zeros(4))


def test_no_disturbance_gives_zeros():
    plant = SimplifiedPlant(Q)
    assert plant.disturbance is None
    np.testing.assert_array_equal(plant.disturbance_force(1.0, np.ones(4), np.ones(4)),
                                  np.zeros(4))
    plant.reset()
    plant.step((1.0, 0.0, 0.0, 0.0))
    np.testing.assert_array_equal(plant.tau_disturbance, np.zeros(4))


def test_time_is_a_step_count():
    plant = SimplifiedPlant(Q, dt=0.1)
    plant.reset()
    for k in range(1, 8):
        plant.step(np.zeros(4))
        assert plant.t == k * 0.1                   # k dt exactly, not a running sum
    plant.reset()
    assert plant.t == 0.0
    plant.step(np.zeros(4))
    assert plant.t == 0.1                           # the count restarts at reset


def test_fresh_plant_is_at_rest_at_the_origin():
    plant = SimplifiedPlant()
    assert plant.params == AUVParams() and plant.dt == 1e-3 and plant.name == "simplified"
    assert plant.t == 0.0
    for v in (plant.tau_commanded, plant.tau_applied, plant.tau_disturbance, plant.eta,
              plant.nu):
        np.testing.assert_array_equal(v, np.zeros(4))
    np.testing.assert_array_equal(plant.state_vector(), np.zeros(8))
    plant.step(np.zeros(4))                         # may be stepped without a reset
    assert plant.t == 1e-3
    np.testing.assert_array_equal(plant.state_vector(), np.zeros(8))


@pytest.mark.parametrize("dt", [0.0, -1e-3, float("nan"), float("inf"), 0.1000001, 0.5, 1,
                                "0.01", None])
def test_check_dt_rejects(dt):
    with pytest.raises(ValueError, match="dt"):
        check_dt(dt)
    with pytest.raises(ValueError, match="dt"):
        SimplifiedPlant(dt=dt)


def test_check_dt_accepts_up_to_a_tenth_of_a_second():
    for dt in (0.1, 1e-3, 1e-6, np.float64(0.05)):
        out = check_dt(dt)
        assert out == dt and type(out) is float
    assert SimplifiedPlant(dt=0.1).dt == 0.1


def test_as_vector():
    out = as_vector("eta", [1, 2, 3], 3)
    assert out.dtype == np.float64 and out.tolist() == [1.0, 2.0, 3.0]
    with pytest.raises(ValueError, match=r"eta: expected shape \(3,\), found \(4,\)"):
        as_vector("eta", [1, 2, 3, 4], 3)
    with pytest.raises(ValueError, match=r"nu: expected shape \(2,\), found \(1, 2\)"):
        as_vector("nu", [[1, 2]], 2)
    for bad in (np.nan, np.inf, -np.inf):
        with pytest.raises(ValueError, match="nu: expected finite values"):
            as_vector("nu", [0.0, bad], 2)


class _Still(Plant):
    """The least a subclass implements: a vehicle that never moves (base-class defaults)."""

    def _reset(self, eta, nu):
        self._state = eta.copy(), (np.zeros(4) if nu is None else nu.copy())

    def _integrate(self, tau_applied):
        self.tau_disturbance = self.disturbance_force(self.t, *self._state)

    eta = property(lambda self: self._state[0].copy())
    nu = property(lambda self: self._state[1].copy())
    eta_dot = property(lambda self: body_to_world(self._state[0][3], self._state[1]))


def test_base_class_defaults():
    plant = _Still()
    assert plant.dt == 1e-3 and plant.params == AUVParams() and plant.disturbance is None
    assert plant.name == "plant"
    plant.reset(eta=(1.0, 2.0, 3.0, math.pi / 2), nu=(0.5, 0.25, 0.0, 0.0))
    # nu4 = J^-1 eta_dot recovers the body velocity; eta_dot = (-0.25, 0.5, 0, 0) at pi/2
    np.testing.assert_allclose(plant.eta_dot, [-0.25, 0.5, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(plant.nu4, [0.5, 0.25, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(plant.quat, [math.sqrt(0.5), 0, 0, math.sqrt(0.5)], rtol=1e-15)
    plant.step([1, 2, 3, 4])                        # an integer command is taken as floats
    assert plant.tau_commanded.dtype == plant.tau_applied.dtype == np.float64
    assert plant.tau_commanded.tolist() == [1.0, 2.0, 3.0, 4.0] and plant.t == 1e-3


def test_plant_rejects_params_of_the_wrong_type():
    with pytest.raises(ValueError, match="params: expected AUVParams, got dict"):
        SimplifiedPlant({"mass": 1.0})


def test_reset_zeroes_time_forces_and_places_the_vehicle():
    plant = SimplifiedPlant(Q, disturbance=lambda t, eta, nu: np.array([1.0, 2.0, 3.0, 4.0]))
    plant.reset(eta=(1.0, 2.0, 3.0, 0.5), nu=(0.1, 0.2, 0.3, 0.4))
    np.testing.assert_array_equal(plant.eta, [1.0, 2.0, 3.0, 0.5])
    np.testing.assert_array_equal(plant.nu, [0.1, 0.2, 0.3, 0.4])
    for _ in range(3):
        plant.step((5.0, 6.0, 7.0, 8.0))
    plant.reset(eta=(-1.0, 0.0, 2.0, 7.0))
    assert plant.t == 0.0
    np.testing.assert_array_equal(plant.eta, [-1.0, 0.0, 2.0, 7.0])
    np.testing.assert_array_equal(plant.nu, np.zeros(4))          # default: at rest
    for v in (plant.tau_commanded, plant.tau_applied, plant.tau_disturbance):
        np.testing.assert_array_equal(v, np.zeros(4))
    # the vector passed in is copied, not aliased
    eta = np.array([0.0, 0.0, 0.0, 0.0])
    nu = np.array([1.0, 0.0, 0.0, 0.0])
    plant.reset(eta=eta, nu=nu)
    eta[0], nu[0] = 99.0, 99.0
    assert plant.eta[0] == 0.0 and plant.nu[0] == 1.0


@pytest.mark.parametrize("nu", [np.zeros(3), np.zeros(6), np.zeros((2, 4))])
def test_reset_rejects_nu_of_the_wrong_shape(nu):
    with pytest.raises(ValueError, match=r"nu: expected shape \(4,\)"):
        SimplifiedPlant(Q).reset(nu=nu)


def test_reset_rejects_non_finite_nu_and_eta():
    with pytest.raises(ValueError, match="nu: expected finite"):
        SimplifiedPlant(Q).reset(nu=(0.0, np.nan, 0.0, 0.0))
    with pytest.raises(ValueError, match=r"eta: expected shape \(4,\)"):
        SimplifiedPlant(Q).reset(eta=(0.0, 0.0, 0.0, 0.0, 0.0))


def test_step_rejects_bad_commands():
    plant = SimplifiedPlant(Q)
    plant.reset()
    with pytest.raises(ValueError, match=r"tau: expected shape \(4,\)"):
        plant.step(np.zeros(5))
    plant.step(np.ones(4))
    with pytest.raises(SimulationDivergedError) as err:
        plant.step((0.0, np.inf, 0.0, 0.0))
    assert err.value.t == 1e-3
    np.testing.assert_array_equal(err.value.state, plant.state_vector())
    assert "non-finite command" in str(err.value)
    assert plant.t == 1e-3                          # nothing advanced


def test_state_vector_and_read_outs_of_the_4dof_plant():
    psi = 7.0                                       # more than a turn: yaw is continuous
    plant = SimplifiedPlant(Q)
    plant.reset(eta=(1.0, -2.0, 3.0, psi), nu=(0.5, -0.25, 0.125, 0.75))
    np.testing.assert_array_equal(plant.state_vector(),
                                  [1.0, -2.0, 3.0, psi, 0.5, -0.25, 0.125, 0.75])
    np.testing.assert_array_equal(plant.position, [1.0, -2.0, 3.0])
    np.testing.assert_array_equal(plant.rpy, [0.0, 0.0, psi])
    np.testing.assert_allclose(plant.quat, [math.cos(psi / 2), 0, 0, math.sin(psi / 2)],
                               rtol=1e-15)
    c, s = math.cos(psi), math.sin(psi)
    np.testing.assert_allclose(plant.eta_dot, [0.5 * c + 0.25 * s, 0.5 * s - 0.25 * c,
                                               0.125, 0.75], rtol=1e-15)
    np.testing.assert_array_equal(plant.nu4, plant.nu)
    # the base class's nu4 (J^-1 eta_dot), which the simplified plant overrides
    np.testing.assert_allclose(Plant.nu4.fget(plant), plant.nu, atol=1e-15)
    # read-outs are copies
    plant.position[0] = plant.eta[0] = plant.nu[0] = plant.nu4[0] = 99.0
    np.testing.assert_array_equal(plant.state_vector()[[0, 4]], [1.0, 0.5])


def test_non_finite_state_raises_with_the_time():
    def blow_up(t, eta, nu):                        # infinite after 1.5 steps
        return np.array([np.inf if t > 1.5e-3 else 0.0, 0.0, 0.0, 0.0])

    plant = SimplifiedPlant(Q, disturbance=blow_up)
    plant.reset()
    plant.step(np.zeros(4))
    with np.errstate(invalid="ignore"), pytest.raises(SimulationDivergedError) as err:
        plant.step(np.zeros(4))
    assert err.value.t == 2e-3                      # the time the state became non-finite
    assert not np.all(np.isfinite(err.value.state))
    assert "non-finite state" in str(err.value)


def test_make_plant_simplified_passes_everything_on():
    d = PaperDisturbance()
    plant = make_plant("simplified", Q, dt=0.02, disturbance=d)
    assert type(plant) is SimplifiedPlant
    assert plant.params is Q and plant.dt == 0.02 and plant.disturbance is d
    default = make_plant("simplified")
    assert default.params == AUVParams() and default.dt == 1e-3 and default.disturbance is None
    with pytest.raises(ValueError, match=r"unexpected options \['model_path'\]"):
        make_plant("simplified", model_path="auv.xml")


def test_make_plant_mujoco_names():
    d = NoDisturbance()
    six = make_plant("mujoco", Q, dt=5e-4, disturbance=d)
    four = make_plant("mujoco-4dof", model_path="auv_4dof.xml")
    assert isinstance(six, armftc.plants.MujocoPlant)
    assert armftc.plants.MujocoPlant is type(four)
    assert (six.name, six.dof, six.nu.shape) == ("mujoco", 6, (6,))
    assert (four.name, four.dof, four.nu.shape) == ("mujoco-4dof", 4, (4,))
    assert six.params is Q and six.dt == 5e-4 and six.disturbance is d
    assert four.dt == 1e-3 and four.params == AUVParams()
    assert four.model_file.name == "auv_4dof.xml"
    with pytest.raises(TypeError):
        make_plant("mujoco", colour="red")          # options go to MujocoPlant, checked there
    assert PLANTS == ("simplified", "mujoco-4dof", "mujoco")


@pytest.mark.parametrize("name", ["Simplified", "mujoco6", "", "numpy"])
def test_make_plant_unknown_name(name):
    with pytest.raises(ValueError, match="unknown plant.*simplified, mujoco-4dof, mujoco"):
        make_plant(name)


def test_plants_module_attributes():
    with pytest.raises(AttributeError, match="MujocoPlan"):
        armftc.plants.MujocoPlan  # noqa: B018
    assert armftc.plants.MujocoPlant.__name__ == "MujocoPlant"


def test_replace_params_reaches_the_plant():
    heavy = dataclasses.replace(Q, mass=30.0)          # m11 = 31
    plant = SimplifiedPlant(heavy, dt=1e-4)
    plant.reset()
    plant.step((31.0, 0.0, 0.0, 0.0))
    assert plant.nu[0] / plant.dt == pytest.approx(1.0, rel=1e-3)   # drag of order h


def test_kinematics_compute_in_double_precision_for_single_precision_input():
    """float32 angles and vectors (from a sensor driver, say) give the same bits as their
    float64 values: the trigonometry and products run in double precision."""
    from armftc.model.kinematics import J, J_dot, body_to_world, world_to_body

    rng = np.random.default_rng(32)
    psi32 = rng.uniform(-4, 4, 7).astype(np.float32)
    r32 = rng.normal(size=7).astype(np.float32)
    v32 = rng.normal(size=(7, 4)).astype(np.float32)
    psi, r, v = psi32.astype(float), r32.astype(float), v32.astype(float)
    np.testing.assert_array_equal(J(psi32), J(psi))
    np.testing.assert_array_equal(J_dot(psi32, r32), J_dot(psi, r))
    np.testing.assert_array_equal(body_to_world(psi32, v32), body_to_world(psi, v))
    np.testing.assert_array_equal(world_to_body(psi32, v32), world_to_body(psi, v))


def test_roll_and_pitch_of_a_rotation_matrix_and_the_pitch_at_gimbal_lock():
    """The kernels' ZYX roll and pitch (the capsize test reads them) of hand-built
    rotations; at pitch +-90 deg round-off can put |R_zx| a bit past 1, where asin alone
    gives NaN: the clamp must hold it to +-pi/2 (a NaN pitch never exceeds the capsize
    angle, so a capsized vehicle would count as upright)."""
    from armftc.engine import kernels as K

    def R_of(roll, pitch, yaw):
        cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch),
                                  math.sin(pitch), math.cos(yaw), math.sin(yaw))
        return np.array([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
                         sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
                         -sp, cp * sr, cp * cr])

    for roll, pitch, yaw in ((0.3, -0.5, 2.0), (-1.2, 0.7, -0.4), (2.5, 0.1, 0.0)):
        R = R_of(roll, pitch, yaw)
        assert K.roll_of(R) == pytest.approx(roll, abs=1e-14)
        assert K.pitch_of(R) == pytest.approx(pitch, abs=1e-14)
    for sign in (1.0, -1.0):
        R = R_of(0.0, sign * math.pi / 2, 0.0)
        R[6] = -sign * (1.0 + 2.0 ** -52)            # round-off past the end of asin's domain
        assert K.pitch_of(R) == sign * math.pi / 2
