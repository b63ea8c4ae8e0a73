"""The outcome class of a run (armftc.sim.outcome): hand-built results whose class is known from
their construction, a forced divergence and forced capsizes on the real plants, and the
line ``helix.py`` prints."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import armftc
from armftc.sim.metrics import compute_metrics
from armftc.sim.outcome import (CAPSIZE_HINT, OUTCOMES, Outcome, OutcomeThresholds, classify)
from armftc.sim.runner import SimulationResult

ROOT = Path(__file__).resolve().parents[1]
HELIX = ROOT / "scenarios" / "helix.py"
LIMIT = math.radians(60.0)   # the default capsize limit, as the recorded rpy holds it


def _blank(n_rows: int, *, n: int, control_dt: float = 0.01, error=None) -> SimulationResult:
    """NaN everywhere as ``SimulationResult.allocate`` leaves it; rows 0..n-1 filled with
    t = k control_dt, zero error and zero attitude (the tests overwrite what they need)."""
    nan = lambda *shape: np.full((n_rows, *shape), np.nan)  # noqa: E731
    r = SimulationResult(
        plant="mujoco", controller="armftc", dt=0.001, control_dt=control_dt,
        duration=n_rows * control_dt, t=np.full(n_rows, np.nan), eta=nan(4), eta_dot=nan(4),
        eta_d=nan(4), eta_d_dot=nan(4), e=nan(4), tau_cmd=nan(4), tau_applied=nan(4),
        tau_disturbance=nan(4), nu=nan(6), position=nan(3), quat=nan(4), rpy=nan(3),
        tau_max=np.full(4, 300.0), n=n, error=error)
    r.t[:n] = np.arange(n) * control_dt
    r.e[:n] = 0.0
    r.rpy[:n] = 0.0
    r.tau_cmd[:n] = r.tau_applied[:n] = 0.0
    return r


# ----------------------------------------------------------------------------- tracked / degraded
def test_tracked_reads_the_tail_only():
    # 100 rows: a 3 m error in the first half, 0.3 m in x and 0.4 m in z over the tail
    # (rows 50..99): tail norm exactly 0.5 m, at the threshold, which still tracks.
    r = _blank(100, n=100)
    r.e[:50, :3] = 3.0
    r.e[50:, 0], r.e[50:, 2] = 0.3, 0.4
    out = classify(r)
    assert (out.kind, out.t) == ("tracked", None)
    assert out.summary() == "tracked: tail RMS error 0.5 m, yaw 0 rad"
    # the same quantity as metrics["rms_error_tail"]
    tail = compute_metrics(r, wall_time=1.0)["rms_error_tail"]
    assert np.linalg.norm(tail[:3]) == pytest.approx(0.5, abs=1e-15)


def test_degraded_just_above_the_position_threshold():
    r = _blank(100, n=100)
    r.e[50:, 0] = 0.5 + 1e-12    # (next float above 0.5 squares back to 0.25: too close)
    out = classify(r)
    assert (out.kind, out.t) == ("degraded", None)
    assert out.summary() == "degraded: tail RMS error 0.5 m > 0.5 m"
    r.e[50:, 0] = 0.83
    assert classify(r).summary() == "degraded: tail RMS error 0.83 m > 0.5 m"
    # a looser threshold makes the same run track
    assert classify(r, thresholds=OutcomeThresholds(tracked_tail_rms_m=1.0)).kind == "tracked"


def test_degraded_on_yaw():
    r = _blank(100, n=100)
    r.e[50:, 3] = -0.6          # 0.6 rad > 0.5 rad, position perfect
    out = classify(r)
    assert out.kind == "degraded" and "yaw 0.6 rad > 0.5 rad" in out.detail
    r.e[50:, 3] = 0.5           # exactly at the yaw threshold: tracked
    assert classify(r).kind == "tracked"


def test_partial_result_reads_only_the_filled_rows():
    # 200 rows allocated, 100 filled: garbage beyond row n (a 90 degree roll, a 10 m
    # error) must not count, and the tail is rows 50..99 of the filled part.
    r = _blank(200, n=100)
    r.rpy[100:, 0] = math.pi / 2
    r.e[100:, :] = 10.0
    r.e[50:100, 1] = 0.1
    out = classify(r)
    assert out.kind == "tracked"
    assert out.detail.startswith("tail RMS error 0.1 m") and "100 of 200 rows" in out.detail
    empty = _blank(10, n=0)
    assert classify(empty).kind == "degraded"   # nothing filled: no tail error to judge


# ----------------------------------------------------------------------------- capsized
def test_exactly_at_the_limit_is_not_a_capsize_just_above_is():
    r = _blank(100, n=100)
    r.rpy[30, 0] = LIMIT
    r.rpy[31, 0] = -LIMIT
    assert classify(r).kind == "tracked"
    r.rpy[40, 0] = np.nextafter(LIMIT, 4.0)
    out = classify(r)
    assert out.kind == "capsized"
    assert out.t == pytest.approx(0.40)
    assert out.detail == "roll 60.0 deg > 60 deg"


def test_first_crossing_time_with_negative_roll():
    # roll ramps to -70 deg, comes back below, then exceeds again: the first row counts.
    r = _blank(300, n=300)
    roll = np.zeros(300)
    roll[100:150] = -np.radians(np.linspace(0.0, 70.0, 50))   # first beyond 60: row 143
    roll[200:] = np.radians(120.0)
    r.rpy[:, 0] = roll
    first = int(np.nonzero(np.abs(roll) > LIMIT)[0][0])
    assert first == 143          # 70 k / 49 > 60  <=>  k > 42
    out = classify(r)
    assert out.kind == "capsized" and out.t == pytest.approx(first * 0.01)
    assert out.detail == f"roll {math.degrees(abs(roll[first])):.1f} deg > 60 deg"
    assert out.summary() == (f"capsized at t = {first * 0.01:.3f} s "
                             f"(roll {math.degrees(abs(roll[first])):.1f} deg > 60 deg): "
                             f"{CAPSIZE_HINT}")
    assert "docs/results.md" in out.summary()


def test_pitch_capsizes_too_and_both_axes_are_named():
    r = _blank(100, n=100)
    r.rpy[20, 1] = -np.radians(61.2)
    out = classify(r)
    assert (out.kind, out.t, out.detail) == ("capsized", pytest.approx(0.2),
                                              "pitch 61.2 deg > 60 deg")
    r.rpy[10] = [np.radians(75.0), np.radians(65.0), 0.0]
    out = classify(r)
    assert out.t == pytest.approx(0.1)
    assert out.detail == "roll 75.0 deg and pitch 65.0 deg > 60 deg"


def test_capsize_threshold_is_configurable():
    r = _blank(100, n=100)
    r.rpy[50, 0] = np.radians(45.0)
    assert classify(r).kind == "tracked"
    out = classify(r, thresholds=OutcomeThresholds(capsize_deg=30))
    assert out.kind == "capsized" and out.detail == "roll 45.0 deg > 30 deg"


def test_capsize_beats_a_large_tail_error():
    r = _blank(100, n=100)
    r.e[:, :3] = 20.0
    r.rpy[70, 0] = np.pi
    assert classify(r).kind == "capsized"


# ----------------------------------------------------------------------------- precedence
_DIVERGED_MSG = ("SimulationDivergedError: simulation diverged at t = 1.2340 s "
                 "(MuJoCo warning mjWARN_BADQACC); state = [1.\n 2.]")


def test_diverged_beats_capsized_and_names_it():
    r = _blank(200, n=150)
    r.rpy[80, 0] = np.radians(90.0)
    exc = armftc.SimulationDivergedError(1.5, np.zeros(3), "non-finite state")
    out = classify(r, exc)
    assert (out.kind, out.t) == ("diverged", 1.5)
    assert out.detail == ("non-finite state (after capsizing at t = 0.800 s, "
                          "roll 90.0 deg > 60 deg)")
    assert out.summary().startswith("diverged at t = 1.500 s: non-finite state")
    assert "\n" not in out.summary()


def test_error_beats_diverged_and_capsized():
    r = _blank(200, n=150)
    r.rpy[80, 0] = np.radians(90.0)
    out = classify(r, ValueError("controller 'x' returned shape (3,)"))
    assert out.kind == "error"
    assert out.t == pytest.approx(1.5)      # control step n = 150, where the plant stood
    assert out.detail == "ValueError: controller 'x' returned shape (3,)"
    assert classify(r, KeyboardInterrupt()).kind == "error"


def test_error_string_of_the_result_is_read_without_the_exception():
    r = _blank(200, n=150, error=_DIVERGED_MSG)
    out = classify(r)
    assert (out.kind, out.t, out.detail) == ("diverged", 1.234, "MuJoCo warning mjWARN_BADQACC")
    # the runner turns a FloatingPointError into SimulationDivergedError
    r.error = "FloatingPointError: overflow encountered in multiply"
    assert classify(r).kind == "diverged"
    r.error = "RuntimeError: observer failed"
    out = classify(r)
    assert (out.kind, out.detail) == ("error", "RuntimeError: observer failed")


def test_outcome_record():
    out = Outcome("capsized", 2.5, "roll 61 deg > 60 deg")
    assert out.as_dict() == {"outcome": "capsized", "outcome_t_s": 2.5,
                             "outcome_detail": "roll 61 deg > 60 deg"}
    assert set(OUTCOMES) == {"tracked", "degraded", "diverged", "capsized", "error"}
    with pytest.raises(ValueError, match="outcome kind 'sunk'"):
        Outcome("sunk", None, "")


# ----------------------------------------------------------------------------- thresholds
def test_default_thresholds():
    th = OutcomeThresholds()
    assert (th.capsize_deg, th.tracked_tail_rms_m, th.tracked_tail_rms_psi_rad) == \
        (60.0, 0.5, 0.5)


@pytest.mark.parametrize("table", [
    {"capsize_deg": 0}, {"capsize_deg": -10}, {"capsize_deg": float("nan")},
    {"capsize_deg": 181}, {"capsize_deg": True}, {"capsize_deg": "60"},
    {"tracked_tail_rms_m": 0.0}, {"tracked_tail_rms_m": float("inf")},
    {"tracked_tail_rms_psi_rad": -0.1}, {"tracked_tail_rms_psi_rad": None},
])
def test_bad_threshold_values_raise_one_line(table):
    with pytest.raises(ValueError) as info:
        OutcomeThresholds.from_table(table)
    msg = str(info.value)
    assert "\n" not in msg and next(iter(table)) in msg
    with pytest.raises(ValueError):
        OutcomeThresholds(**table)


def test_from_table():
    th = OutcomeThresholds.from_table({"capsize_deg": 45, "tracked_tail_rms_m": 0.2})
    assert th == OutcomeThresholds(capsize_deg=45.0, tracked_tail_rms_m=0.2)
    assert isinstance(th.capsize_deg, float)
    assert OutcomeThresholds.from_table({}) == OutcomeThresholds()
    with pytest.raises(ValueError, match="unknown key 'capsize'.*capsize_deg"):
        OutcomeThresholds.from_table({"capsize": 45})
    with pytest.raises(ValueError, match="expected a table"):
        OutcomeThresholds.from_table([("capsize_deg", 45)])
    with pytest.raises(ValueError, match="thresholds: expected OutcomeThresholds"):
        classify(_blank(10, n=10), thresholds={"capsize_deg": 45})


# ----------------------------------------------------------------------------- real runs
class _Keep:
    """Observer that keeps the result and error handed to on_end."""

    def on_start(self, plant, controller, result, recording):
        pass

    def on_step(self, k, plant, result):
        pass

    def on_end(self, result, error):
        self.result, self.error = result, error


class _NaNAfter:
    name = "nan_after"

    def __init__(self, t_nan):
        self.t_nan = t_nan

    def reset(self):
        pass

    def __call__(self, t, state, ref):
        return np.full(4, np.nan) if t >= self.t_nan - 1e-9 else np.zeros(4)


class _Push:
    """A constant body-frame command: [0, 300, 300, 0] drives sway and heave together, and
    the Munk moment (Y_vdot - Z_wdot) v w rolls the 6-DOF vehicle over within a second."""

    name = "push"

    def __init__(self, tau=(0.0, 300.0, 300.0, 0.0)):
        self.tau = np.array(tau, dtype=float)

    def reset(self):
        pass

    def __call__(self, t, state, ref):
        return self.tau


def test_forced_divergence_on_the_simplified_plant():
    keep = _Keep()
    with pytest.raises(armftc.SimulationDivergedError) as info:
        armftc.simulate(armftc.make_plant("simplified", dt=1e-3), _NaNAfter(0.05),
                        armftc.Helix(), 1.0, observers=[keep])
    assert keep.error is info.value
    # the NaN command of step 50 (t = 0.05 s) is refused before the step: 50 rows filled
    assert keep.result.n == 50
    out = classify(keep.result, info.value)
    assert out.kind == "diverged"
    assert out.t == pytest.approx(0.05, abs=1e-12) and out.t == info.value.t
    assert out.detail.startswith("non-finite command tau")
    assert classify(keep.result).kind == "diverged"   # from result.error alone


def test_forced_roll_capsize_on_the_6dof_plant():
    r = armftc.simulate(armftc.make_plant("mujoco", dt=1e-3), _Push(), armftc.Constant(), 1.5,
                        run=armftc.RunOptions(control_dt=0.01))
    roll = r.rpy[:r.n, 0]
    first = int(np.nonzero(np.abs(roll) > LIMIT)[0][0])
    assert np.all(np.abs(r.rpy[:first, :2]) <= LIMIT)
    out = classify(r)
    assert out.kind == "capsized"
    assert out.t == r.t[first]
    assert 0.3 < out.t < 1.4                     # measured: 0.82 s
    assert out.detail == f"roll {math.degrees(abs(roll[first])):.1f} deg > 60 deg"


def test_forced_pitch_capsize_on_the_6dof_plant():
    # surge and heave together: the Munk moment (Z_wdot - X_udot) u w pitches the vehicle.
    r = armftc.simulate(armftc.make_plant("mujoco", dt=1e-3), _Push((300.0, 0.0, 300.0, 0.0)),
                        armftc.Constant(), 4.5, run=armftc.RunOptions(control_dt=0.01))
    pitch = r.rpy[:r.n, 1]
    first = int(np.nonzero(np.abs(r.rpy[:r.n, :2]) > LIMIT)[0][0])
    out = classify(r)
    assert out.kind == "capsized" and out.t == r.t[first]
    assert out.detail == f"pitch {math.degrees(abs(pitch[first])):.1f} deg > 60 deg"


def test_known_controller_tracks_on_the_simplified_plant():
    r = armftc.simulate(armftc.make_plant("simplified", dt=1e-3),
                        armftc.make_controller("known", armftc.AUVParams()), armftc.Helix(),
                        2.0)
    out = classify(r)
    assert out.kind == "tracked", out.summary()


def test_logger_writes_the_outcome_into_the_recording(tmp_path, strict_rerun):
    from armftc.viz.recording import METRICS, RerunLogger, open_recording, read_recording

    path = tmp_path / "run.rrd"
    rec = open_recording(path)
    logger = RerunLogger()
    with pytest.raises(armftc.SimulationDivergedError):
        armftc.simulate(armftc.make_plant("simplified", dt=1e-3), _NaNAfter(0.05),
                        armftc.Helix(), 1.0, observers=[logger], recording=rec)
    rec.disconnect()
    assert logger.outcome.kind == "diverged"
    col = read_recording(path)[METRICS]["chunks"][0].to_record_batch().column(
        "TextDocument:text").to_pylist()[0]
    doc = col[0] if isinstance(col, list) else col
    assert doc.splitlines()[2] == f"**Outcome:** {logger.outcome.summary()}"
    assert "diverged at t = 0.050 s: non-finite command" in doc


# ----------------------------------------------------------------------------- helix.py
def _helix(cwd, *args):
    return subprocess.run([sys.executable, str(HELIX), *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)


@pytest.mark.slow
def test_default_helix_run_says_capsized(tmp_path):
    """ARM-FTC on the 6-DOF plant, as ``python scenarios/helix.py`` runs it, cut at 28 s:
    it capsizes at about 27.4 s (measured 27.408 s, roll -60.06 deg)."""
    r = _helix(tmp_path, "--plant", "mujoco", "--duration", "28", "--no-render", "--quiet",
               "--metrics", "m.json", "--save", "run.rrd")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    table_end = next(i for i, line in enumerate(lines) if line.startswith("mujoco "))
    outcome_line = lines[table_end + 1]          # right after the metrics table
    assert outcome_line.startswith("outcome: capsized at t = ")
    assert "(roll " in outcome_line and "> 60 deg): " + CAPSIZE_HINT in outcome_line
    m = json.loads((tmp_path / "m.json").read_text())
    assert m["outcome"] == "capsized"
    assert 20.0 < m["outcome_t_s"] < 28.0
    assert m["outcome_detail"].startswith("roll ") and m["outcome_detail"].endswith("> 60 deg")
    assert outcome_line == f"outcome: capsized at t = {m['outcome_t_s']:.3f} s " \
                           f"({m['outcome_detail']}): {CAPSIZE_HINT}"
    assert m["max_abs_roll_pitch_rad"][0] > LIMIT     # the metric agrees
    assert "rms_error_tail" in m                       # the metrics are still all there


@pytest.mark.slow
def test_diverged_helix_run_says_diverged(tmp_path):
    (tmp_path / "nanc.py").write_text(
        "import numpy as np\n"
        "class NaNAfter:\n"
        "    name = 'nan_after'\n"
        "    def reset(self): pass\n"
        "    def __call__(self, t, state, ref):\n"
        "        return np.full(4, np.nan) if t >= 0.1 - 1e-9 else np.zeros(4)\n")
    r = _helix(tmp_path, "--plant", "simplified", "--controller", "./nanc.py:NaNAfter",
               "--duration", "0.5", "--no-render", "--quiet", "--save", "run.rrd")
    assert r.returncode == 1
    assert "outcome: diverged at t = 0.100 s: non-finite command tau" in r.stdout
