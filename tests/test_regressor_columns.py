"""The 4 x 32 regressor column by column against the paper's printed entries, and known_phi
parameter by parameter against the transformed model.

1. The paper (Wu 2022, section 4, eq. 43) prints every entry of Z. Its text for the nonzero
   entries is kept nearly verbatim in tests/paper_regressor.py and evaluated by a tiny
   interpreter there; every other entry must be 0. This pins even the columns whose phi_bar entry is 0 (z1,4 and
   z4,30), which no Z phi_bar identity can constrain.
2. The transformed model M* eta_ddot_r + F*(q) eta_dot_r + g* (armftc.model.model4, tested
   elsewhere against the body-frame model) is linear in m11, m22, m33, m44, d1..d4 and k1, k2,
   k4; raising one of them by 1 must change Z known_phi by that parameter's share of the model.

Tolerances: both sides are the same products of the same inputs in a different order, so they
agree to a few ulp of the largest term; 1e-12 (inputs of order 1-10) leaves a wide margin.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from armftc.model.model4 import transformed_model
from armftc.model.params import AUVParams
from armftc.model.regressor import N_PARAMS, heave_cross_fit, known_phi, regressor
from paper_regressor import PAPER, evaluate


def _random_states(n, seed):
    """psi over several turns, and q, eta_dot_r, eta_ddot_r of both signs."""
    rng = np.random.default_rng(seed)
    return (rng.uniform(-7.0, 7.0, n), rng.normal(size=(n, 4)) * 2.0,
            rng.normal(size=(n, 4)) * 2.0, rng.normal(size=(n, 4)) * 2.0)


def test_paper_table_is_complete():
    """The text holds 12 + 11 + 3 + 6 nonzero entries, each column used by one row only, and
    the row blocks are 1-12, 13-23, 24-26, 27-32."""
    assert len(PAPER) == 32 == N_PARAMS
    assert sorted(c for _, c in PAPER) == list(range(1, 33))
    blocks = {1: range(1, 13), 2: range(13, 24), 3: range(24, 27), 4: range(27, 33)}
    assert all(c in blocks[r] for r, c in PAPER)


def test_every_entry_matches_the_papers_text():
    psi, q, v, a = _random_states(400, 3)
    Z = regressor(psi, q, v, a)
    assert Z.shape == (400, 4, 32)
    for row in range(1, 5):
        for col in range(1, 33):
            got = Z[:, row - 1, col - 1]
            if (row, col) in PAPER:
                want = evaluate(PAPER[(row, col)], psi, q, v, a)
                assert np.all(want != 0)        # random states: no accidental zeros
                np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12,
                                           err_msg=f"z{row},{col}")
            else:
                np.testing.assert_array_equal(got, 0.0, err_msg=f"z{row},{col}")


def test_single_state_matches_the_papers_text():
    psi, q, v, a = 0.7, np.array([0.8, -1.3, 0.4, -0.6]), np.array([1.1, -0.2, 0.9, -1.7]), \
        np.array([-0.5, 2.1, -0.3, 0.8])
    Z = regressor(psi, q, v, a)
    assert Z.shape == (4, 32)
    want = np.zeros((4, 32))
    for (row, col), factors in PAPER.items():
        want[row - 1, col - 1] = evaluate(factors, np.float64(psi), q, v, a)
    np.testing.assert_allclose(Z, want, rtol=1e-12, atol=1e-15)


# ----------------------------------------------------------------- shapes and buffers
def test_out_buffer_is_zeroed_and_returned():
    psi, q, v, a = _random_states(6, 5)
    clean = regressor(psi, q, v, a)
    buf = np.full((6, 4, 32), 7.5)
    got = regressor(psi, q, v, a, out=buf)
    assert got is buf
    np.testing.assert_array_equal(buf, clean)
    one = np.full((4, 32), -3.0)
    assert regressor(psi[2], q[2], v[2], a[2], out=one) is one
    np.testing.assert_array_equal(one, clean[2])


def test_batch_shape_comes_from_any_input():
    """The batch shape is the broadcast of psi's shape and the others' leading axes; each
    input alone may carry it (the others single), and a 2-D broadcast also works."""
    psi, q, v, a = _random_states(5, 9)
    single = (psi[0], q[0], v[0], a[0])
    for k in range(4):
        args = list(single)
        args[k] = (psi, q, v, a)[k]
        Z = regressor(*args)
        assert Z.shape == (5, 4, 32)
        for i in range(5):
            one = list(single)
            one[k] = (psi, q, v, a)[k][i]
            np.testing.assert_array_equal(Z[i], regressor(*one))
    psi2 = psi[:3].reshape(3, 1)
    Z = regressor(psi2, q, v[None, :, :], a)
    assert Z.shape == (3, 5, 4, 32)
    for i in range(3):
        for j in range(5):
            np.testing.assert_array_equal(Z[i, j], regressor(psi2[i, 0], q[j], v[j], a[j]))


def test_scalar_psi_broadcasts_over_a_batch():
    _, q, v, a = _random_states(7, 13)
    Z = regressor(1.3, q, v, a)
    assert Z.shape == (7, 4, 32)
    for i in range(7):
        np.testing.assert_array_equal(Z[i], regressor(1.3, q[i], v[i], a[i]))
    # lists are accepted as well
    np.testing.assert_array_equal(regressor(1.3, list(q[0]), list(v[0]), list(a[0])), Z[0])


def test_computed_in_double_precision_whatever_the_input_dtype():
    """float32 inputs are converted to float64 before any arithmetic: the result equals the
    one from the same values passed as float64, bit for bit (computing cos, products in
    float32 would differ by ~1e-8)."""
    psi, q, v, a = (x.astype(np.float32) for x in _random_states(8, 31))
    Z = regressor(psi, q, v, a)
    assert Z.dtype == np.float64
    np.testing.assert_array_equal(Z, regressor(*(x.astype(np.float64) for x in (psi, q, v, a))))
    rng = np.random.default_rng(8)
    u, w = rng.normal(size=30).astype(np.float32), rng.normal(size=30).astype(np.float32)
    assert heave_cross_fit(BASE, u, w) == heave_cross_fit(BASE, u.astype(np.float64),
                                                          w.astype(np.float64))


# ----------------------------------------------------------------- known_phi by parameter
BASE = AUVParams(mass=13.0, inertia=(9.0, 27.0, 31.0), added_mass=(21, 64, 38, 5, 50, 47),
                 linear_damping=(3.5, 8, 5.5, 9, 11, 12.5),
                 quadratic_damping=(15, 6, 3, 8, 9, 11))


def _bump(p, field, index):
    values = list(getattr(p, field))
    values[index] += 1.0
    return dataclasses.replace(p, **{field: tuple(values)})


# parameter -> (AUVParams field, index) that raises it alone by 1
UNIT = {
    "m11": ("added_mass", 0), "m22": ("added_mass", 1), "m33": ("added_mass", 2),
    "m44": ("added_mass", 5), "m44 (I_z)": ("inertia", 2),
    "d1": ("linear_damping", 0), "d2": ("linear_damping", 1), "d3": ("linear_damping", 2),
    "d4": ("linear_damping", 5),
    "k1": ("quadratic_damping", 0), "k2": ("quadratic_damping", 1),
    "k4": ("quadratic_damping", 5),
}


def _model(p, psi, q, v, a):
    M, F, g = transformed_model(p, psi, q)
    return np.einsum("nij,nj->ni", M, a) + np.einsum("nij,nj->ni", F, v) + g


@pytest.mark.parametrize("name", list(UNIT))
def test_each_parameter_share_is_reproduced(name):
    """Z (phi(p + unit) - phi(p)) = model(p + unit) - model(p) on rows 1, 2, 4 (and row 3,
    which is exact for every parameter but k3 once heave_cross is held fixed)."""
    field, index = UNIT[name]
    bumped = _bump(BASE, field, index)
    # the bump moves exactly the one 4-DOF parameter by 1
    diffs = np.concatenate([bumped.m4 - BASE.m4, bumped.d4_linear - BASE.d4_linear,
                            bumped.d4_quadratic - BASE.d4_quadratic])
    assert sorted(diffs) == [0.0] * 11 + [1.0]
    psi, q, v, a = _random_states(300, 21)
    Z = regressor(psi, q, v, a)
    share_phi = known_phi(bumped, heave_cross=2.5) - known_phi(BASE, heave_cross=2.5)
    share_model = _model(bumped, psi, q, v, a) - _model(BASE, psi, q, v, a)
    assert np.abs(share_model).max() > 0.1
    np.testing.assert_allclose(Z @ share_phi, share_model, rtol=0, atol=1e-9)


@pytest.mark.parametrize("params", [BASE, AUVParams()], ids=["other", "paper"])
def test_whole_identity_and_row_3_residual(params):
    """Z phi_bar = model on rows 1, 2, 4 (this also pins phi's zero entries 4 and 30, whose
    columns are nonzero); row 3 differs by exactly heave_cross w|u| - k3 w|w|."""
    psi, q, v, a = _random_states(300, 17)
    phi = known_phi(params, heave_cross=1.75)
    assert phi[3] == 0.0 and phi[29] == 0.0
    res = regressor(psi, q, v, a) @ phi - _model(params, psi, q, v, a)
    np.testing.assert_allclose(res[:, [0, 1, 3]], 0.0, atol=1e-9)
    u, w = q[:, 0], q[:, 2]
    np.testing.assert_allclose(res[:, 2], 1.75 * w * np.abs(u)
                               - params.quadratic_damping[2] * w * np.abs(w), atol=1e-9)


def test_known_phi_default_params():
    np.testing.assert_array_equal(known_phi(), known_phi(AUVParams()))
    assert not np.array_equal(known_phi(BASE), known_phi())


def test_heave_cross_keyword():
    default = known_phi(BASE)
    chosen = known_phi(BASE, heave_cross=7.25)
    assert chosen[25] == 7.25
    np.testing.assert_array_equal(np.delete(chosen, 25), np.delete(default, 25))
    assert known_phi(BASE, heave_cross=0.0)[25] == 0.0


def _helix_u_w(n=1000, radius=2.0, omega=0.5, climb=0.1, yaw_rate=0.5):
    """Body surge u and heave w along one period 2 pi / omega of the paper's helix
    eta_d = [R sin wt, R cos wt, c t, yaw_rate t], n samples (endpoint excluded):
    u = cos(psi) x_dot + sin(psi) y_dot, w = z_dot."""
    t = np.arange(n) * (2.0 * math.pi / omega) / n
    x_dot, y_dot = radius * omega * np.cos(omega * t), -radius * omega * np.sin(omega * t)
    psi = yaw_rate * t
    return np.cos(psi) * x_dot + np.sin(psi) * y_dot, np.full(n, climb)


def test_default_heave_cross_is_the_least_squares_fit_along_the_helix():
    """phi[25] (z3,26 = w|u|) defaults to the least-squares k in k w|u| ~ k3 w|w| over the
    helix (1000 samples of one period). Computed here with lstsq; and, as a physics check, it
    is near the continuous-time value 0.1 k3 <|u|> / <u^2> = 0.4 k3 / (pi R omega) for
    u = R omega cos t (measured relative gap 1.3e-5 from the sampling, tolerance 1e-4)."""
    u, w = _helix_u_w()
    k3 = BASE.quadratic_damping[2]
    basis, target = w * np.abs(u), k3 * w * np.abs(w)
    k_ls = np.linalg.lstsq(basis[:, None], target, rcond=None)[0][0]
    assert known_phi(BASE)[25] == pytest.approx(k_ls, rel=1e-12)
    assert k_ls == pytest.approx(0.4 * k3 / (math.pi * 2.0 * 0.5), rel=1e-4)
    # the fit scales with k3 and only k3
    twice = dataclasses.replace(BASE, quadratic_damping=(15, 6, 6, 8, 9, 11))
    assert known_phi(twice)[25] == pytest.approx(2 * k_ls, rel=1e-12)


def test_heave_cross_fit_is_least_squares():
    rng = np.random.default_rng(4)
    u, w = rng.normal(size=50), rng.normal(size=50) * 0.3
    basis, target = w * np.abs(u), BASE.quadratic_damping[2] * w * np.abs(w)
    k_ls = np.linalg.lstsq(basis[:, None], target, rcond=None)[0][0]
    assert heave_cross_fit(BASE, u, w) == pytest.approx(k_ls, rel=1e-12)
    assert heave_cross_fit(BASE, list(u), list(w)) == pytest.approx(k_ls, rel=1e-12)
    with pytest.raises(ValueError, match="w\\|u\\| = 0"):
        heave_cross_fit(BASE, np.zeros(5), np.ones(5))
    with pytest.raises(ValueError, match="w\\|u\\| = 0"):
        heave_cross_fit(BASE, np.ones(5), np.zeros(5))
