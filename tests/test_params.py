import dataclasses

import numpy as np
import pytest

from armftc import AUVParams


def test_defaults_give_the_papers_4dof_matrices():
    p = AUVParams()
    np.testing.assert_array_equal(p.m4, [44, 85, 43, 92])
    np.testing.assert_array_equal(p.d4_linear, [6, 10, 7, 14])
    np.testing.assert_array_equal(p.d4_quadratic, [18, 4, 4, 14])
    assert p.buoyancy_force == pytest.approx(p.weight) == pytest.approx(98.1)


def test_mass_matrix_is_symmetric_positive_definite_and_includes_cg_coupling():
    p = AUVParams()
    M = p.mass_matrix
    np.testing.assert_allclose(M, M.T)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    # A CG below the origin couples surge with pitch: M_RB[0, 4] = m z_g.
    assert p.rigid_mass_matrix[0, 4] == pytest.approx(p.mass * p.cg[2])
    # Parallel axis: I_x about the origin grows by m z_g^2.
    assert p.inertia_origin[0, 0] == pytest.approx(p.inertia[0] + p.mass * p.cg[2] ** 2)


def test_replace_revalidates():
    p = dataclasses.replace(AUVParams(), linear_damping=(0,) * 6)
    assert p.linear_damping == (0.0,) * 6
    with pytest.raises(ValueError, match="mass"):
        dataclasses.replace(p, mass=-1.0)


@pytest.mark.parametrize("field, value, match", [
    ("mass", -10.0, "mass"),
    ("mass", 0.0, "mass"),
    ("tau_max", (300, 300, 0, 300), "tau_max"),
    ("tau_max", (300, 300, 300), "tau_max"),
    ("added_mass", (1, 2, 3), "added_mass"),
    ("linear_damping", (1, 2, 3, 4, 5, -6), "linear_damping"),
    ("inertia", (1.0, 1.0, 10.0), "inertia"),
    ("cg", (0, 0, float("nan")), "cg"),
    ("buoyancy", -1.0, "buoyancy"),
])
def test_bad_parameters_name_the_field(field, value, match):
    with pytest.raises(ValueError, match=match):
        AUVParams(**{field: value})
