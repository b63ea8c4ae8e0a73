"""The paper's controller on the two 4-DOF plants: the numpy model (RK4) and the MuJoCo
slides + hinge (semi-implicit Euler with the exact added-mass solve) are the same continuous
system, so their closed-loop trajectories differ by the integrators' O(dt) error only."""

import numpy as np
import pytest

import armftc
from armftc.controllers import KnownParameterFTC


def _gap(dt):
    runs = [armftc.simulate(armftc.make_plant(name, dt=dt), KnownParameterFTC(), armftc.Helix(),
                            10.0, eta0=(0.0, 1.0, 0.0, 0.0), run=armftc.RunOptions(control_dt=1e-3))
            for name in ("simplified", "mujoco-4dof")]
    return np.abs(runs[0].eta - runs[1].eta).max()


@pytest.mark.slow
def test_closed_loop_helix_agrees_to_first_order_in_dt():
    coarse, fine = _gap(1e-3), _gap(5e-4)
    # Measured: 4.5e-4 m at 1 ms (against a 1 m initial error and a 2 m helix); the
    # tolerance leaves 2x margin. Halving dt must halve the gap (first-order Euler).
    assert coarse < 1e-3
    assert fine / coarse == pytest.approx(0.5, abs=0.1)
