"""Closed-loop behaviour of the controllers on the paper's 4-DOF model."""

import numpy as np
import pytest

import armftc
from armftc.controllers import (ARMFTC, ARMFTCGains, KnownParameterFTC, RISE, RISEGains,
                                make_controller)

ETA0 = (0.0, 1.0, 0.0, 0.0)


def _run(controller, duration, disturbance, **kw):
    plant = armftc.make_plant("simplified")
    return armftc.simulate(plant, controller, armftc.Helix(), duration,
                           disturbance=disturbance, eta0=ETA0, **kw)


@pytest.fixture(scope="module")
def adaptive_paper_60s():
    return _run(ARMFTC(), 60.0, armftc.PaperDisturbance())


@pytest.mark.slow
def test_known_parameters_drive_s_below_001_within_10s():
    r = _run(KnownParameterFTC(), 12.0, armftc.NoDisturbance())
    s_norm = np.linalg.norm(r.s, axis=1)
    t_reach = r.t[np.argmax(s_norm < 0.01)]
    assert s_norm[0] > 1.0  # starts far off the surface (1 m error in y)
    assert t_reach < 10.0
    assert np.all(s_norm[r.t >= 10.0] < 0.01)


@pytest.mark.slow
def test_adaptive_keeps_phi_hat_and_error_bounded_with_disturbance(adaptive_paper_60s):
    r = adaptive_paper_60s
    assert r.metrics["completed"]
    assert np.all(np.isfinite(r.phi_hat))
    g = ARMFTCGains()
    # The projection keeps every estimate near [phi_m, phi_M] (it acts once they leave it).
    assert r.phi_hat.max() < g.phi_max + 1.0 and r.phi_hat.min() > g.phi_min - 1.0
    assert np.abs(r.e[r.t > 10, :3]).max() < 0.5        # m
    assert np.abs(r.e[r.t > 10, 3]).max() < 0.5         # rad
    assert r.metrics["saturation_fraction"][1] > 0.0    # it did hit the 300 N limit


@pytest.mark.slow
def test_adaptation_moves_phi_and_follows_the_gradient(adaptive_paper_60s):
    r = adaptive_paper_60s
    assert np.abs(r.phi_hat[-1] - r.phi_hat[0]).max() > 0.1
    # Mass-like columns (1, 2, 14, 15, 24, 27) learn positive values on a trajectory that
    # needs inertial force, as phi_bar has (44, 85, 85, 44, 43, 92).
    assert np.all(r.phi_hat[-1][[0, 1, 13, 14, 23, 26]] > r.phi_hat[0][[0, 1, 13, 14, 23, 26]])


@pytest.mark.slow
def test_identical_results_on_repeated_runs():
    a = _run(ARMFTC(), 3.0, armftc.PaperDisturbance())
    b = _run(ARMFTC(), 3.0, armftc.PaperDisturbance())
    for name in ("eta", "s", "tau_cmd", "phi_hat"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


@pytest.mark.slow
def test_controller_reset_restarts_from_scratch():
    c = ARMFTC()
    a = _run(c, 2.0, armftc.PaperDisturbance())
    b = _run(c, 2.0, armftc.PaperDisturbance())  # simulate() calls reset()
    np.testing.assert_array_equal(a.tau_cmd, b.tau_cmd)


@pytest.mark.slow
def test_rise_tracks_and_start_gains_are_unstable():
    tuned = _run(RISE(), 20.0, armftc.PaperDisturbance())
    assert np.linalg.norm(tuned.metrics["rms_error_tail"]) < 0.05
    # The start gains first proposed for RISE (docs/model.md section 6) violate the Routh
    # condition ks + 1 > M a1 a2 / (a1 + a2) - D, most in sway and yaw: the linearised
    # loop is unstable and the error grows.
    start = _run(RISE(gains=RISEGains(a1=2, a2=2, ks=20, b=30)), 20.0, armftc.NoDisturbance())
    assert np.abs(start.e[-2000:, 3]).max() > 10 * np.abs(tuned.e[-2000:, 3]).max()


def test_command_is_body_frame():
    """At yaw pi/2 a pure world-x correction must become a body -y (sway) command."""
    c = RISE()
    c.reset()
    state = armftc.State(np.array([0, 0, 0, np.pi / 2]), np.zeros(4), np.zeros(4))
    ref = armftc.ReferenceSample(np.array([0, 0, 0, np.pi / 2]), np.array([1.0, 0, 0, 0]),
                                 np.zeros(4))
    c(0.0, state, armftc.ReferenceSample(state.eta, np.zeros(4), np.zeros(4)))
    tau = c(0.001, state, ref)
    assert tau[1] < 0 and abs(tau[0]) < 1e-9 * abs(tau[1])


def test_lemma1_bound_is_finite_and_grows_with_initial_surface():
    c = KnownParameterFTC()
    assert 0 < c.lemma1_bound(0.1) < c.lemma1_bound(10.0) < np.inf


@pytest.mark.parametrize("kwargs, match", [
    (dict(alpha=1.2), "alpha"), (dict(beta=0.0), "beta"), (dict(K1=(8, 8, -1, 8)), "K1"),
    (dict(mu=0.0), "mu"), (dict(psi_gain=-1.0), "psi_gain"), (dict(phi_min=40.0), "phi_min"),
    (dict(K2=(1, 2, 3)), "K2"),
])
def test_out_of_range_gains_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ARMFTCGains(**kwargs)


def test_bad_rise_gains_and_unknown_controller_rejected():
    with pytest.raises(ValueError, match="ks"):
        RISEGains(ks=-1)
    with pytest.raises(ValueError, match="unknown controller 'pid'"):
        make_controller("pid")
    with pytest.raises(ValueError, match="cannot import"):
        make_controller("no_such_module_xyz:Ctrl")


def test_user_controller_from_module(tmp_path, monkeypatch):
    (tmp_path / "userctl.py").write_text(
        "import numpy as np\n"
        "class PD:\n"
        "    name = 'pd'\n"
        "    def __init__(self, params=None):\n"
        "        self.params = params\n"
        "    def reset(self):\n"
        "        pass\n"
        "    def __call__(self, t, state, ref):\n"
        "        e = ref.eta - state.eta\n"
        "        return 400 * e + 200 * (ref.eta_dot - state.eta_dot)\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    ctrl = make_controller("userctl:PD", armftc.AUVParams())
    assert ctrl.params == armftc.AUVParams()
    r = _run(ctrl, 1.0, None)
    assert r.controller == "pd" and np.all(np.isnan(r.s))
    ctrl2 = make_controller(f"{tmp_path / 'userctl.py'}:PD")
    assert type(ctrl2).__name__ == "PD"


def test_control_period_must_be_multiple_of_step():
    with pytest.raises(ValueError, match="integer multiple"):
        _run(ARMFTC(), 1.0, None, run=armftc.RunOptions(control_dt=0.0015))
    r = _run(ARMFTC(), 1.0, None, run=armftc.RunOptions(control_dt=0.005))
    assert len(r.t) == 200 and r.t[1] == pytest.approx(0.005)


@pytest.mark.parametrize("duration", [0.0, -1.0, float("nan")])
def test_bad_duration_rejected(duration):
    with pytest.raises(ValueError, match="duration"):
        _run(ARMFTC(), duration, None)


def test_diverging_controller_stops_with_time_and_keeps_rows():
    class Blowup:
        name = "blowup"
        def reset(self):
            pass
        def __call__(self, t, state, ref):
            return np.full(4, np.nan) if t >= 0.5 else np.zeros(4)

    with pytest.raises(armftc.SimulationDivergedError, match=r"t = 0\.50"):
        _run(Blowup(), 2.0, None)


def test_gains_by_name_reach_the_controller():
    from armftc.controllers import parse_gains
    gains = parse_gains(["psi_gain=0.05", "K1=8,8,8,10"])
    assert gains == {"psi_gain": 0.05, "K1": (8.0, 8.0, 8.0, 10.0)}
    c = make_controller("armftc", gains=gains)
    assert c.gains.psi_gain == 0.05 and c.gains.K1 == (8.0, 8.0, 8.0, 10.0)
    assert c.gains.alpha == ARMFTCGains().alpha  # the rest keeps the paper's values
    assert make_controller("rise", gains={"ks": 150}).gains.ks == 150


@pytest.mark.slow
def test_freezing_adaptation_under_saturation_prevents_windup():
    """Fast adaptation (psi_gain = 0.5) winds up under the 300 N saturation and diverges;
    holding phi_hat while the command saturates (conditional integration) keeps it bounded."""
    fast = dict(psi_gain=0.5)
    wound = _run(ARMFTC(gains=ARMFTCGains(**fast)), 30.0, armftc.PaperDisturbance())
    held = _run(ARMFTC(gains=ARMFTCGains(**fast, freeze_when_saturated=True)), 30.0,
                armftc.PaperDisturbance())
    assert np.abs(wound.e[-5000:, :2]).max() > 1.0
    assert np.abs(held.e[-5000:, :2]).max() < 0.3
