"""Metrics of a run (armftc.sim.metrics) on hand-built results whose answers are known in closed
form: RMS of sinusoids over whole periods, step errors, counted saturations, analytic sums.

Every expected number below is derived in the comments from the synthetic input, never from
running ``compute_metrics``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from armftc.sim.metrics import AXES, compute_metrics, format_table, reaching_time
from armftc.sim.runner import SimulationResult

KEYS = {"plant", "controller", "duration_s", "dt_s", "control_dt_s", "rms_error",
        "rms_error_tail", "max_abs_error", "reaching_time_s", "reach_threshold",
        "saturation_fraction", "control_effort", "max_abs_roll_pitch_rad", "wall_time_s",
        "realtime_factor", "completed"}


def _blank(n_rows: int, *, n: int, control_dt: float = 0.01, dt: float = 0.002,
           tau_max=(300.0, 200.0, 100.0, 50.0), error=None) -> SimulationResult:
    """A SimulationResult as ``SimulationResult.allocate`` leaves it: NaN everywhere,
    ``n`` rows declared filled (the caller fills them)."""
    nan = lambda *shape: np.full((n_rows, *shape), np.nan)  # noqa: E731
    return SimulationResult(
        plant="mujoco-4dof", controller="armftc", dt=dt, control_dt=control_dt,
        duration=n_rows * control_dt, t=np.full(n_rows, np.nan), eta=nan(4), eta_dot=nan(4),
        eta_d=nan(4), eta_d_dot=nan(4), e=nan(4), tau_cmd=nan(4),
        tau_applied=nan(4), tau_disturbance=nan(4), nu=nan(4), position=nan(3), quat=nan(4),
        rpy=nan(3), tau_max=np.array(tau_max, dtype=float), n=n, error=error,
            telemetry={"s": nan(4)})


# A partly filled run: 1200 rows allocated, the first N = 1000 filled (the rest stay NaN,
# as after a failure), control period 0.01 s, so 10 s were simulated.
N, ROWS, CDT = 1000, 1200, 0.01
H = N // 2          # the tail window starts at row n // 2 = 500
A0 = 0.3            # amplitude of the x error in the second half
SPIKE = -0.9        # one x error sample in the first half
B1 = 0.5            # amplitude of the y error over the whole run
TAU_MAX = (300.0, 200.0, 100.0, 50.0)
CLIPPED = (37, 11, 0, 250)   # steps strictly above tau_max, per axis
AT_LIMIT = (5, 3, 7, 0)      # steps exactly at +-tau_max (not clipped)
C_APPLIED = 12.0             # constant applied Y force
RAMP = 0.05                  # applied Z force = RAMP * k
E_APPLIED = 40.0             # amplitude of the applied X force


def _partial_run(error=None) -> SimulationResult:
    r = _blank(ROWS, n=N, control_dt=CDT, tau_max=TAU_MAX, error=error)
    k = np.arange(N)
    r.t[:N] = k * CDT
    # e_x: zero in the first half except one spike, then A0 sin over 7 whole periods of the
    # 500-sample tail (the sampled mean of sin^2 over whole periods is exactly 1/2).
    ex = np.zeros(N)
    ex[100] = SPIKE
    ex[H:] = A0 * np.sin(2 * np.pi * 7 * (k[H:] - H) / H)
    # e_y: B1 cos over 4 whole periods of the run (2 in each half).
    ey = B1 * np.cos(2 * np.pi * 4 * k / N)
    # e_z: a step, 0 then 0.1; e_psi: -0.05 then +0.4.
    ez = np.where(k < H, 0.0, 0.1)
    epsi = np.where(k < H, -0.05, 0.4)
    r.e[:N] = np.column_stack([ex, ey, ez, epsi])
    # ||s|| = 5 x (a 3-4-5 triangle in the first two components): above the 0.05 threshold
    # at rows 0..299 and at row 400, exactly at it at row 401 (counts as below), then below.
    x = np.full(N, 0.004)           # ||s|| = 0.02
    x[:300] = 0.02                  # ||s|| = 0.1
    x[400] = 0.012                  # ||s|| = 0.06 > 0.05: the last row above
    x[401] = 0.01                   # ||s|| = 0.05 exactly
    r.s[:N] = np.column_stack([3 * x, -4 * x, 0 * x, 0 * x])
    # tau_cmd: per axis, CLIPPED[i] rows strictly above tau_max (alternating signs), then
    # AT_LIMIT[i] rows at exactly +-tau_max, the rest at half the limit.
    tau_c = np.tile(0.5 * np.array(TAU_MAX), (N, 1))
    for i in range(4):
        c, a = CLIPPED[i], AT_LIMIT[i]
        sign = np.where(np.arange(c) % 2 == 0, 1.0, -1.0)
        tau_c[:c, i] = sign * TAU_MAX[i] * 1.000001
        tau_c[c:c + a, i] = np.where(np.arange(a) % 2 == 0, TAU_MAX[i], -TAU_MAX[i])
    r.tau_cmd[:N] = tau_c
    # tau_applied: X = E sin over 10 whole periods, Y constant, Z a ramp, N zero.
    r.tau_applied[:N] = np.column_stack([
        E_APPLIED * np.sin(2 * np.pi * 10 * k / N), np.full(N, -C_APPLIED), RAMP * k,
        np.zeros(N)])
    # roll: small, one sample at -0.7; pitch: one sample at 0.33; yaw: large (not reported).
    roll = 0.1 * np.sin(2 * np.pi * k / N)
    roll[640] = -0.7
    pitch = np.full(N, -0.02)
    pitch[17] = 0.33
    r.rpy[:N] = np.column_stack([roll, pitch, 20.0 + k])
    return r


@pytest.fixture(scope="module")
def partial():
    return compute_metrics(_partial_run(), wall_time=2.5)


def test_keys_and_pass_through_fields(partial):
    m = partial
    assert set(m) == KEYS
    assert AXES == ("x", "y", "z", "psi")
    assert (m["plant"], m["controller"]) == ("mujoco-4dof", "armftc")
    assert m["dt_s"] == 0.002 and m["control_dt_s"] == CDT
    assert m["reach_threshold"] == 0.05          # the default threshold
    assert m["wall_time_s"] == 2.5


def test_duration_and_realtime_factor_count_filled_rows_only(partial):
    # n rows of control_dt: 1000 x 0.01 = 10 s (not the 12 s allocated); 10 s / 2.5 s = 4.
    assert partial["duration_s"] == pytest.approx(10.0, rel=1e-12)
    assert partial["realtime_factor"] == pytest.approx(4.0, rel=1e-12)
    assert partial["completed"] is False         # 1000 of 1200 rows


def test_rms_whole_run_of_sinusoids_steps_and_a_spike(partial):
    # x: mean square = (SPIKE^2 + 250 A0^2) / 1000 (sin^2 averages 1/2 over whole periods)
    # y: B1 / sqrt 2;  z: sqrt(0.1^2 / 2);  psi: sqrt((0.05^2 + 0.4^2) / 2)
    expected = [math.sqrt((SPIKE ** 2 + 250 * A0 ** 2) / N), B1 / math.sqrt(2),
                0.1 / math.sqrt(2), math.sqrt((0.05 ** 2 + 0.4 ** 2) / 2)]
    # rounding of 1000-term sums only
    np.testing.assert_allclose(partial["rms_error"], expected, rtol=1e-12)


def test_rms_tail_is_the_second_half(partial):
    # rows 500..999: x A0 sin over whole periods, y B1 cos over 2 whole periods, z 0.1, psi 0.4
    expected = [A0 / math.sqrt(2), B1 / math.sqrt(2), 0.1, 0.4]
    np.testing.assert_allclose(partial["rms_error_tail"], expected, rtol=1e-12)


def test_max_abs_error(partial):
    # x: the spike |-0.9| beats A0 = 0.3; y: B1 at k = 0; z 0.1; psi 0.4
    np.testing.assert_allclose(partial["max_abs_error"], [0.9, B1, 0.1, 0.4], rtol=1e-15)


def test_reaching_time_uses_the_default_threshold(partial):
    # last row with ||s|| > 0.05 is 400 (row 401 sits exactly at 0.05): t[401] = 4.01 s
    assert partial["reaching_time_s"] == pytest.approx(4.01, rel=1e-12)


def test_reaching_time_threshold_is_passed_on():
    m = compute_metrics(_partial_run(), wall_time=1.0, reach_threshold=0.08)
    # with 0.08 the row at 0.06 is below: the last row above is 299, so t[300] = 3.00 s
    assert m["reaching_time_s"] == pytest.approx(3.0, rel=1e-12)
    assert m["reach_threshold"] == 0.08
    m = compute_metrics(_partial_run(), wall_time=1.0, reach_threshold=0.01)
    assert m["reaching_time_s"] is None          # 0.02 > 0.01 up to the last row


def test_saturation_fraction_counts_strictly_above_the_limit(partial):
    expected = [c / N for c in CLIPPED]          # rows exactly at the limit are not clipped
    np.testing.assert_allclose(partial["saturation_fraction"], expected, rtol=1e-15)


def test_control_effort_is_the_integral_of_applied_thrust_squared(partial):
    # X: E^2 sin^2 over whole periods -> E^2 N / 2 dt; Y: C^2 N dt;
    # Z: RAMP^2 sum k^2 = RAMP^2 (N-1) N (2N-1) / 6, times dt; N: 0.
    expected = [E_APPLIED ** 2 * N / 2 * CDT, C_APPLIED ** 2 * N * CDT,
                RAMP ** 2 * (N - 1) * N * (2 * N - 1) / 6 * CDT, 0.0]
    np.testing.assert_allclose(partial["control_effort"], expected, rtol=1e-12)


def test_max_abs_roll_and_pitch_only(partial):
    assert partial["max_abs_roll_pitch_rad"] == pytest.approx([0.7, 0.33], rel=1e-15)


def test_completed_flag():
    full = _partial_run()
    full.t = full.t[:N]          # a time axis of n rows: every row filled
    assert compute_metrics(full, wall_time=1.0)["completed"] is True
    full.error = "RuntimeError: boom"
    assert compute_metrics(full, wall_time=1.0)["completed"] is False
    assert compute_metrics(_partial_run(), wall_time=1.0)["completed"] is False


def test_zero_wall_time_gives_no_realtime_factor():
    m = compute_metrics(_partial_run(), wall_time=0)
    assert m["realtime_factor"] is None and m["wall_time_s"] == 0.0
    m = compute_metrics(_partial_run(), wall_time=1e-9)   # any positive time gives a number
    assert m["realtime_factor"] == pytest.approx(10.0 / 1e-9, rel=1e-12)


def test_one_row_run():
    # n = 1: the tail window n // 2 = 0 is the whole run; RMS = |e|, reach = t[0] if below
    r = _blank(3, n=1, control_dt=0.5)
    r.t[0], r.e[0] = 7.0, (-0.1, 0.2, -0.3, 0.4)
    r.s[0] = (0.01, 0, 0, 0)
    r.tau_cmd[0], r.tau_applied[0] = (400.0, -200.0, 100.0, 49.0), (300.0, -200.0, 100.0, 49.0)
    r.rpy[0] = (-0.25, 0.125, 3.0)
    m = compute_metrics(r, wall_time=0.25)
    np.testing.assert_allclose(m["rms_error"], [0.1, 0.2, 0.3, 0.4], rtol=1e-15)
    np.testing.assert_allclose(m["rms_error_tail"], [0.1, 0.2, 0.3, 0.4], rtol=1e-15)
    np.testing.assert_allclose(m["max_abs_error"], [0.1, 0.2, 0.3, 0.4], rtol=1e-15)
    assert m["reaching_time_s"] == 7.0
    assert m["saturation_fraction"] == [1.0, 0.0, 0.0, 0.0]
    # 300^2 0.5, 200^2 0.5, 100^2 0.5, 49^2 0.5
    assert m["control_effort"] == pytest.approx([45000.0, 20000.0, 5000.0, 1200.5])
    assert m["max_abs_roll_pitch_rad"] == [0.25, 0.125]
    assert m["duration_s"] == 0.5 and m["realtime_factor"] == pytest.approx(2.0)


def test_empty_run():
    # a run that failed before its first row: nothing to average, nothing clipped
    m = compute_metrics(_blank(4, n=0), wall_time=1.0)
    assert len(m["rms_error"]) == 4 and all(math.isnan(v) for v in m["rms_error"])
    assert len(m["rms_error_tail"]) == 4 and all(math.isnan(v) for v in m["rms_error_tail"])
    assert m["max_abs_error"] == [None] * 4
    assert m["saturation_fraction"] == [None] * 4
    assert m["max_abs_roll_pitch_rad"] == [None] * 2
    assert m["control_effort"] == [0.0] * 4
    assert m["reaching_time_s"] is None
    assert m["duration_s"] == 0.0 and m["realtime_factor"] == 0.0
    assert m["completed"] is False


# ----------------------------------------------------------------------- reaching_time
T8 = np.array([2.0, 2.5, 3.1, 3.2, 4.0, 4.7, 5.0, 6.5])   # non-uniform, starts at 2 s


@pytest.mark.parametrize("s_norm, expected", [
    # above at rows 0, 2, 4; row 5 exactly at the threshold counts as below -> t[5]
    ([0.2, 0.04, 0.06, 0.03, 0.07, 0.05, 0.02, 0.01], 4.7),
    # the last row above is the one before the end -> t[-1]
    ([0.2, 0.04, 0.06, 0.03, 0.07, 0.04, 0.06, 0.01], 6.5),
    # never settles: above at the last row
    ([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.051], None),
    ([0.2, 0.04, 0.06, 0.03, 0.07, 0.05, 0.02, 0.5], None),
    # settled from the start -> t[0] (which is not 0 here)
    ([0.05, 0.01, 0.0, 0.03, 0.05, 0.05, 0.02, 0.01], 2.0),
    # a single excursion in the middle
    ([0.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0], 4.0),
])
def test_reaching_time_is_first_time_after_which_s_stays_at_or_below(s_norm, expected):
    assert reaching_time(T8, np.array(s_norm), 0.05) == expected


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_reaching_time_of_non_finite_s_is_none(bad):
    s = np.zeros(8)
    s[3] = bad
    assert reaching_time(T8, s, 0.05) is None


def test_reaching_time_edge_lengths():
    assert reaching_time(np.array([]), np.array([]), 0.05) is None
    assert reaching_time(np.array([1.5]), np.array([0.01]), 0.05) == 1.5
    assert reaching_time(np.array([1.5]), np.array([0.06]), 0.05) is None
    assert reaching_time(np.array([1.5, 2.5]), np.array([0.06, 0.0]), 0.05) == 2.5


# ------------------------------------------------------------------------ format_table
def _row(**over):
    m = {"plant": "mujoco-4dof", "controller": "rise",
         "rms_error": [0.0123, 0.4567, 1.2345, 0.0789],
         "rms_error_tail": [0.03, 0.04, 0.12, 5.0],   # |(0.03, 0.04, 0.12)| = 0.13 exactly
         "reaching_time_s": 5.4321, "saturation_fraction": [0.0, 0.061, 0.25, 1.0],
         "realtime_factor": 12.34}
    m.update(over)
    return m


def _parse(line):
    tok = line.split()
    assert len(tok) == 10, line
    return {"plant": tok[0], "controller": tok[1],
            "rms": [float(v.rstrip(",")) for v in tok[2:5]], "psi": float(tok[5]),
            "tail": float(tok[6]), "reach": tok[7], "sat": tok[8], "rtf": tok[9]}


def test_format_table_rows_show_the_numbers_given():
    text = format_table([_row(), _row(plant="simplified", controller="known",
                                      reaching_time_s=None, realtime_factor=None,
                                      rms_error=[1.5, 0.25, 0.0, 2.0])])
    lines = text.split("\n")
    assert len(lines) == 4                       # header, rule, one line per row
    # the header names the columns in the order of the row's fields
    assert lines[0].split() == ["plant", "controller", "RMS", "e", "x,y,z", "[m]", "RMS", "psi",
                                "tail", "RMS", "|e|", "reach", "[s]", "sat", "%", "RTF"]
    assert set(lines[1]) == {"-"} and len(lines[1]) == len(lines[0])
    a, b = _parse(lines[2]), _parse(lines[3])
    assert (a["plant"], a["controller"]) == ("mujoco-4dof", "rise")
    assert a["rms"] == [0.0123, 0.4567, 1.2345] and a["psi"] == 0.0789
    assert a["tail"] == 0.13                     # norm of x, y, z tail RMS only
    assert a["reach"] == "5.432"
    assert a["sat"] == "0,6,25,100"              # percent, rounded
    assert a["rtf"] == "12.3"
    assert (b["plant"], b["controller"]) == ("simplified", "known")
    assert b["rms"] == [1.5, 0.25, 0.0] and b["psi"] == 2.0
    assert b["reach"] == "-" and b["rtf"] == "-"


def test_format_table_of_no_rows_is_the_header():
    lines = format_table([]).split("\n")
    assert len(lines) == 2 and set(lines[1]) == {"-"}


def test_format_table_of_computed_metrics():
    m = compute_metrics(_partial_run(), wall_time=2.5)
    row = _parse(format_table([m]).split("\n")[2])
    # tail = |(A0/sqrt2, B1/sqrt2, 0.1)|, printed with 5 decimals
    tail = math.sqrt(A0 ** 2 / 2 + B1 ** 2 / 2 + 0.01)
    assert row["tail"] == pytest.approx(tail, abs=5e-6)
    assert row["reach"] == "4.010" and row["rtf"] == "4.0"
    assert row["sat"] == ",".join(f"{100 * c / N:.0f}" for c in CLIPPED)


def test_markdown_table_prints_what_the_metrics_say():
    """One row per run: RMS x, y, z and psi, the tail's x, y, z norm (3-4-0 -> 5), the
    reaching time or "never", the saturated share in %, the largest roll and pitch in
    degrees, the outcome."""
    import math

    from armftc.sim.metrics import format_markdown
    row = {"plant": "mujoco", "controller": "rise", "rms_error": [0.0123, 2.5, 0.001, 1.25],
           "rms_error_tail": [3.0, 4.0, 0.0, 9.0], "reaching_time_s": None,
           "saturation_fraction": [0.0, 0.25, 0.5, 1.0],
           "max_abs_roll_pitch_rad": [math.pi, math.radians(30.0)], "outcome": "capsized"}
    lines = format_markdown([row, dict(row, reaching_time_s=5.4921)]).splitlines()
    assert len(lines) == 4 and lines[0].count("|") == lines[2].count("|") == 10
    cells = [c.strip() for c in lines[2].strip("|").split("|")]
    assert cells == ["mujoco", "rise", "0.0123, 2.5, 0.001", "1.25", "5", "never",
                     "0, 25, 50, 100", "180.0, 30.0", "capsized"]
    assert [c.strip() for c in lines[3].strip("|").split("|")][5] == "5.49"
