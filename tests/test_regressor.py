"""The 4 x 32 regression matrix reproduces the nominal transformed model
(docs/model.md section 4)."""

import dataclasses

import numpy as np
import pytest

import armftc
from armftc.model.model4 import transformed_model
from armftc.model.regressor import heave_cross_fit, known_phi, regressor


def _random_states(n, seed):
    rng = np.random.default_rng(seed)
    return (rng.uniform(-10, 10, n), rng.normal(size=(n, 4)) * 2, rng.normal(size=(n, 4)) * 2,
            rng.normal(size=(n, 4)) * 2)


@pytest.mark.parametrize("params", [
    armftc.AUVParams(),
    armftc.AUVParams(mass=23.0, added_mass=(5, 120, 40, 1, 2, 7),
                     linear_damping=(1, 2, 3, 4, 5, 6), quadratic_damping=(9, 8, 7, 6, 5, 4)),
], ids=["paper", "other"])
def test_rows_1_2_4_exact_and_row_3_residual_bounded(params):
    psi, q, v, a = _random_states(500, 7)
    phi = known_phi(params)
    Z = regressor(psi, q, v, a)
    M, F, g = transformed_model(params, psi, q)
    nominal = np.einsum("nij,nj->ni", M, a) + np.einsum("nij,nj->ni", F, v) + g
    residual = Z @ phi - nominal
    np.testing.assert_allclose(residual[:, [0, 1, 3]], 0.0, atol=1e-9)
    # Row 3 regresses Z_ww w|w| on w|u|: the residual is exactly that mismatch.
    u, w = q[:, 0], q[:, 2]
    k_ww = params.quadratic_damping[2]
    np.testing.assert_allclose(residual[:, 2], phi[25] * w * np.abs(u) - k_ww * w * np.abs(w),
                               atol=1e-9)
    assert np.all(np.abs(residual[:, 2]) <= np.abs(w) * (phi[25] * np.abs(u) + k_ww * np.abs(w))
                  + 1e-12)


def test_known_phi_is_derived_from_parameters():
    p = armftc.AUVParams()
    phi = known_phi(p)
    # Spot-check the derivation of docs/model.md section 4 (1-based 1, 5, 19, 28).
    assert (phi[0], phi[4], phi[18], phi[27]) == (44, 82, -82, 41)
    heavier = known_phi(dataclasses.replace(p, mass=20.0))
    assert heavier[0] == 54 and heavier[26] == phi[26] and heavier[4] == phi[4]


def test_heave_cross_fit_is_least_squares():
    p = armftc.AUVParams()
    u = np.linspace(-1, 1, 101)
    w = np.full_like(u, 0.1)
    k = heave_cross_fit(p, u, w)
    basis, target = w * np.abs(u), 4 * w * np.abs(w)
    # Normal equation: residual orthogonal to the basis.
    assert basis @ (target - k * basis) == pytest.approx(0.0, abs=1e-12)


def test_batched_equals_single():
    psi, q, v, a = _random_states(5, 11)
    Z = regressor(psi, q, v, a)
    for i in range(5):
        np.testing.assert_array_equal(Z[i], regressor(psi[i], q[i], v[i], a[i]))
