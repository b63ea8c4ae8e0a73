"""Robustness campaigns: the grid and its draws, nominal parameters for the controller and
drawn ones for the plant, identical rows on any number of workers and on Ray, outcomes of
failed runs, resume after Ctrl-C, bad specs refused before any run."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import armftc
from armftc.campaign.execute import load_results, run_campaign
from armftc.campaign.run import WALL_KEYS, build_run, row_columns, run_one
from armftc.campaign.spec import CampaignSpec, load_spec
from armftc.campaign.summary import summarize, wilson_interval

pytestmark = pytest.mark.slow   # process pools, subprocesses, Ray: not in the mutation selection

ROOT = Path(__file__).resolve().parent.parent
ROBUSTNESS = ROOT / "scenarios" / "robustness.py"

SMALL = {
    "name": "small", "seed": 7, "draws": 3, "duration": 0.3,
    "grid": {"plant": ["simplified", "mujoco"], "controller": ["known", "rise"]},
    "uncertainty": {"mass": {"relative": 0.2}, "added_mass": {"relative": 0.2},
                    "initial_pose": {"absolute": [0.1, 0.1, 0.1, 0.05]}},
}


def _canonical(rows) -> list[str]:
    """Rows without the wall-clock columns, as text (NaN equals NaN)."""
    return [json.dumps({k: v for k, v in r.items() if k not in WALL_KEYS}) for r in rows]


# ----------------------------------------------------------------------------- the spec
def test_runs_enumerate_the_grid_times_the_draws():
    spec = CampaignSpec.from_dict(SMALL)
    assert spec.n_points == 4 and spec.n_runs == 12
    runs = list(spec.runs())
    assert [r.index for r in runs] == list(range(12))
    assert [(r.point, r.draw) for r in runs[:4]] == [(0, 0), (0, 1), (0, 2), (1, 0)]
    # row-major over the grid in the order written: the last factor varies fastest
    assert [spec.point_factors(p) for p in range(4)] == [
        {"plant": "simplified", "controller": "known"}, {"plant": "simplified", "controller": "rise"},
        {"plant": "mujoco", "controller": "known"}, {"plant": "mujoco", "controller": "rise"}]
    assert CampaignSpec.from_dict(spec.to_dict()) == spec


def test_every_grid_point_meets_the_same_vehicles():
    """Common random numbers: draw d is the same vehicle at every grid point; other draws
    differ; and the run is rebuilt the same from its index alone."""
    spec = CampaignSpec.from_dict(SMALL)
    a, b, c = (build_run(spec, i) for i in (1, 7, 2))   # draw 1, 1, 2
    assert a.drawn.values == b.drawn.values != c.drawn.values
    assert build_run(spec, 1).drawn.values == a.drawn.values


def test_the_controller_gets_the_nominal_vehicle_and_the_plant_the_drawn_one():
    spec = CampaignSpec.from_dict({**SMALL, "grid": {"plant": ["simplified", "mujoco"],
                                                     "controller": ["known"]}})
    for index in (0, 3):
        s = build_run(spec, index)
        nominal, drawn = s.nominal, s.drawn.params
        assert nominal == armftc.AUVParams() and drawn != nominal
        assert s.controller.params == nominal
        np.testing.assert_array_equal(s.controller.phi_hat, armftc.known_phi(nominal))
        assert np.abs(armftc.known_phi(drawn) - s.controller.phi_hat).max() > 1.0
        assert s.plant.params == drawn
        assert s.vehicle.params == drawn        # what the recording and the frames draw
        if s.plant.name != "simplified":         # the 6-DOF plant simulates the drawn mass
            assert s.plant.model.body("auv").mass[0] == drawn.mass != nominal.mass
        np.testing.assert_allclose(s.eta0, np.array(spec.eta0) + s.drawn.eta0_offset)


def test_grid_factors_set_the_nominal_vehicle_and_the_reference():
    spec = CampaignSpec.from_dict({
        "draws": 1, "duration": 0.1,
        "grid": {"plant": ["simplified"], "controller": ["known"], "bg": [0.2],
                 "params.added_mass[1]": [50.0], "helix.radius": [3.0]}})
    s = build_run(spec, 0)
    assert s.nominal.cg[2] == -0.2 and s.nominal.added_mass[1] == 50.0
    assert s.nominal.added_mass[0] == armftc.AUVParams().added_mass[0]
    assert s.reference.radius == 3.0 and s.plant.params == s.nominal   # no uncertainty


# ----------------------------------------------------------------------------- execution
def test_rows_do_not_depend_on_workers_or_chunks(tmp_path):
    spec = CampaignSpec.from_dict(SMALL)
    serial = run_campaign(spec, tmp_path / "w0", workers=0)
    pooled = run_campaign(spec, tmp_path / "w2", workers=2, chunk_runs=2)
    memory = run_campaign(spec, None, workers=1, chunk_runs=5)
    a = load_results(tmp_path / "w0").to_pylist()
    assert serial.ran == pooled.ran == 12 and len(a) == 12
    assert _canonical(a) == _canonical(load_results(tmp_path / "w2").to_pylist())
    assert _canonical(a) == _canonical(memory.rows)
    assert list(a[0]) == row_columns(spec)
    # and they are what run_one gives for each index on its own
    assert _canonical([run_one(spec, 5)]) == _canonical([a[5]])
    assert {r["outcome"] for r in a} <= {"tracked", "degraded"}


def test_rows_are_the_same_on_a_local_ray_instance(tmp_path):
    if os.environ.get("ARMFTC_REQUIRE_RAY") == "1":
        import ray  # noqa: F401 - CI installs it: this test must run there
    else:
        pytest.importorskip("ray")
    spec = CampaignSpec.from_dict({**SMALL, "draws": 2})
    local = run_campaign(spec, None, workers=0)
    ray_out = tmp_path / "ray"
    run_campaign(spec, ray_out, backend="ray", chunk_runs=3)
    assert _canonical(load_results(ray_out).to_pylist()) == _canonical(local.rows)


_FAILING = '''
import os
import numpy as np

class Roll:        # full sway and heave force: the vehicle rolls over
    name = "roll"
    def reset(self): pass
    def __call__(self, t, state, ref): return np.array([0.0, 300.0, 300.0, 0.0])

class Nan:         # diverges after 0.1 s
    name = "nan"
    def reset(self): pass
    def __call__(self, t, state, ref):
        return np.full(4, np.nan) if t >= 0.1 else np.zeros(4)

class Boom:        # raises
    name = "boom"
    def reset(self): pass
    def __call__(self, t, state, ref): raise RuntimeError("controller bug")

class DieOnce:     # kills its worker process the first time only
    name = "die_once"
    def reset(self): pass
    def __call__(self, t, state, ref):
        marker = os.environ["ARMFTC_TEST_MARKER"]
        if not os.path.exists(marker):
            open(marker, "w").close()
            os._exit(3)
        return np.zeros(4)
'''


@pytest.fixture
def failing_controllers(tmp_path, monkeypatch):
    path = tmp_path / "failing.py"
    path.write_text(_FAILING)
    return path


def test_failed_runs_are_rows_with_their_outcome(tmp_path, failing_controllers):
    f = failing_controllers
    spec = CampaignSpec.from_dict({
        "draws": 1, "duration": 1.5, "grid": {
            "plant": ["mujoco"], "controller": [f"{f}:Roll", f"{f}:Nan", f"{f}:Boom", "known"]}})
    rows = run_campaign(spec, tmp_path / "out", workers=2, chunk_runs=1).table().to_pylist()
    kinds = [r["outcome"] for r in rows]
    assert kinds == ["capsized", "diverged", "error", "tracked"]
    roll, nan, boom, _ = rows
    assert 0.0 < roll["outcome_t_s"] < 1.5 and "roll" in roll["outcome_detail"]
    assert nan["outcome_t_s"] == pytest.approx(0.1, abs=2e-3)
    assert "controller bug" in boom["error"] and not boom["completed"]


def test_a_dead_worker_loses_only_its_chunk_which_is_retried(tmp_path, failing_controllers,
                                                              monkeypatch):
    monkeypatch.setenv("ARMFTC_TEST_MARKER", str(tmp_path / "died"))
    f = failing_controllers
    spec = CampaignSpec.from_dict({"draws": 2, "duration": 0.2, "grid": {
        "plant": ["simplified"], "controller": ["known", f"{f}:DieOnce"]}})
    res = run_campaign(spec, tmp_path / "out", workers=2, chunk_runs=1)
    rows = res.table().to_pylist()
    assert (tmp_path / "died").exists() and res.retried >= 1
    assert [r["run"] for r in rows] == [0, 1, 2, 3]
    assert all(r["completed"] for r in rows)


def test_ctrl_c_keeps_finished_runs_and_the_same_command_resumes(tmp_path):
    spec_path = tmp_path / "c.toml"
    spec_path.write_text('name = "c"\nseed = 2\ndraws = 16\nduration = 2.0\n'
                         '[grid]\nplant = ["mujoco"]\ncontroller = ["known"]\n'
                         '[uncertainty]\nmass = {relative = 0.1}\n')
    out = tmp_path / "out"
    cmd = [sys.executable, str(ROBUSTNESS), str(spec_path), "--out", str(out), "--workers",
           "2", "--chunk-runs", "1", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and len(list((out / "results").glob("part-*.parquet"))) < 2:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "resumes" in err and "Traceback" not in err
    kept = load_results(out).to_pylist()
    assert 2 <= len(kept) < 16
    assert not list((out / "results").glob("*.tmp"))
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert f"{len(kept)} already done" in r.stdout
    rows = load_results(out).to_pylist()
    assert [x["run"] for x in rows] == list(range(16))          # nothing lost, nothing twice
    kept_again = [x for x in rows if x["run"] in {k["run"] for k in kept}]
    assert _canonical(kept_again) == _canonical(kept)            # finished rows untouched
    fresh = run_campaign(load_spec(spec_path), None, workers=0)
    assert _canonical(rows) == _canonical(fresh.rows)


def _children(pid: int) -> list[int]:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_the_workers_leave_when_the_campaign_is_killed(tmp_path):
    """SIGKILL on the campaign (nothing can be cleaned up): its pool workers notice that
    their parent is gone and exit, instead of simulating minutes of runs for nobody."""
    spec_path = tmp_path / "k.toml"
    spec_path.write_text('name = "k"\nseed = 2\ndraws = 4\nduration = 600.0\n'
                         '[grid]\nplant = ["mujoco"]\ncontroller = ["known"]\n')
    cmd = [sys.executable, str(ROBUSTNESS), str(spec_path), "--out", str(tmp_path / "out"),
           "--workers", "2", "--chunk-runs", "1", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline, workers = time.time() + 120, []
    while time.time() < deadline and len(workers) < 2:
        workers = [c for c in _children(proc.pid)
                   if b"spawn_main" in Path(f"/proc/{c}/cmdline").read_bytes()]
        time.sleep(0.2)
    assert len(workers) == 2
    time.sleep(2.0)                                   # they are simulating now
    proc.kill()
    proc.wait(timeout=30)
    deadline = time.time() + 30
    while time.time() < deadline and any(Path(f"/proc/{w}").exists() for w in workers):
        time.sleep(0.2)
    alive = [w for w in workers if Path(f"/proc/{w}").exists()
             and Path(f"/proc/{w}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"]
    assert not alive


def test_replay_rebuilds_the_run_exactly(tmp_path):
    spec = CampaignSpec.from_dict({**SMALL, "draws": 2})
    out = tmp_path / "out"
    run_campaign(spec, out, workers=0)
    r = subprocess.run([sys.executable, str(ROBUSTNESS), "replay", str(out), "--run", "6"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "metrics identical to the campaign's row" in r.stdout
    from armftc.viz.recording import read_recording
    rec = read_recording(out / "run6.rrd")
    assert rec["error/x"]["times"][-1] == pytest.approx(0.29, abs=1e-9)


# ----------------------------------------------------------------------------- bad specs
BAD_SPECS = [
    ('draws = 0\n', "draws"),
    ('colour = "red"\n', "unknown key 'colour'"),
    ('[grid]\nspeed = [1, 2]\n', "grid.speed: unknown factor"),
    ('[grid]\n"params.mass_flow" = [1.0]\n', "AUVParams has no field 'mass_flow'"),
    ('[grid]\ncontroller = ["pid"]\n', "unknown controller 'pid'"),
    ('[grid]\nplant = ["submarine"]\n', "unknown plant 'submarine'"),
    ('[grid]\n"params.mass" = [-1.0]\n', "mass"),
    ('[uncertainty]\nmass = {relative = 1.5}\n', "mass"),
    ('[uncertainty]\nwarp = {relative = 0.1}\n', "warp"),
    ('[outcome]\ncapsize_deg = 0\n', "capsize_deg"),
    ('name = "x"\n[grid\n', "malformed TOML"),
]


@pytest.mark.parametrize("text, needle", BAD_SPECS, ids=[n for _, n in BAD_SPECS])
def test_a_bad_spec_exits_2_with_one_line_before_any_run(tmp_path, text, needle):
    spec = tmp_path / "bad.toml"
    spec.write_text('duration = 0.1\n' + text)
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, str(ROBUSTNESS), str(spec), "--out", str(out),
                        "--quiet"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in r.stderr
    assert not out.exists()


def test_an_output_that_cannot_be_written_exits_2(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('duration = 0.1\n')
    (tmp_path / "file").write_text("x")
    for out in (tmp_path / "missing" / "out", tmp_path / "file"):
        r = subprocess.run([sys.executable, str(ROBUSTNESS), str(spec), "--out", str(out),
                            "--quiet"], capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr


def test_another_spec_in_the_same_folder_is_refused(tmp_path):
    run_campaign(CampaignSpec.from_dict({**SMALL, "draws": 1}), tmp_path / "o", workers=0)
    with pytest.raises(ValueError, match="another spec"):
        run_campaign(CampaignSpec.from_dict({**SMALL, "draws": 2}), tmp_path / "o")


# ----------------------------------------------------------------------------- summary
@pytest.mark.parametrize("k, n, lo, hi", [(0, 10, 0.0, 0.2775), (5, 10, 0.2366, 0.7634),
                                          (10, 10, 0.7225, 1.0), (1, 100, 0.0018, 0.0545)])
def test_wilson_interval_known_values(k, n, lo, hi):
    a, b = wilson_interval(k, n)
    assert a == pytest.approx(lo, abs=1e-4) and b == pytest.approx(hi, abs=1e-4)


def test_wilson_interval_is_exactly_closed_at_the_ends():
    """None tracked: the interval starts at 0 exactly (so 0 % lies in it: the tuning's
    horizon check read 0/200 -> 0/200 as leaving its interval when it began at 1e-17)."""
    for n in (1, 7, 50, 200, 1000):
        assert wilson_interval(0, n)[0] == 0.0 and wilson_interval(n, n)[1] == 1.0


def test_summary_counts_outcomes_per_plant_and_controller(tmp_path, failing_controllers):
    f = failing_controllers
    spec = CampaignSpec.from_dict({"draws": 2, "duration": 0.3, "grid": {
        "plant": ["simplified"], "controller": ["known", f"{f}:Boom"]},
        "uncertainty": {"mass": {"relative": 0.1}}})
    table = run_campaign(spec, tmp_path / "o", workers=0).table()
    groups = summarize(table)
    assert [(g["plant"], g["controller"], g["runs"]) for g in groups] == [
        ("simplified", "known", 2), ("simplified", f"{f}:Boom", 2)]
    assert groups[1]["error"][0] == 1.0 and groups[0]["error"][0] == 0.0
    assert groups[1]["error"][1:] == pytest.approx(wilson_interval(2, 2))
    tails = [r["tail_rms_xyz"] for r in table.to_pylist()[:2]]
    assert groups[0]["tail_rms_median"] == pytest.approx(np.median(tails))
    assert math.isnan(groups[1]["tail_rms_median"])


# ----------------------------------------------------------------------------- pictures, recording
def _mixed_campaign(tmp_path, failing_controllers):
    f = failing_controllers
    spec = CampaignSpec.from_dict({"draws": 1, "duration": 1.0, "grid": {
        "plant": ["mujoco"], "controller": ["known", f"{f}:Roll"], "bg": [0.061, 0.3],
        "helix.radius": [2.0, 3.0]}})
    return run_campaign(spec, tmp_path / "o", workers=0).table()


def test_stability_map_shares_and_pictures(tmp_path, failing_controllers):
    from armftc.campaign.plots import plot_all, swept_factors, tracked_share

    table = _mixed_campaign(tmp_path, failing_controllers)
    assert swept_factors(table) == ["factor_bg", "factor_helix.radius"]
    rows = table.to_pylist()
    for ctrl in {r["factor_controller"] for r in rows}:
        xv, yv, share = tracked_share(table, "factor_bg", "factor_helix.radius", "mujoco", ctrl)
        assert xv == [0.061, 0.3] and yv == [2.0, 3.0]
        for r in rows:
            if r["factor_controller"] == ctrl:
                cell = share[yv.index(r["factor_helix.radius"]), xv.index(r["factor_bg"])]
                assert cell == (1.0 if r["outcome"] == "tracked" else 0.0)
    assert {r["outcome"] for r in rows if r["factor_controller"] != "known"} == {"capsized"}
    paths = plot_all(table, tmp_path / "plots")
    assert [p.name for p in paths] == ["tail_errors.png", "stability_map.png"]
    from PIL import Image
    for p in paths:
        img = np.asarray(Image.open(p).convert("RGB"))
        assert img.shape[0] > 200 and img.std() > 10


def test_campaign_recording_draws_each_run_in_its_outcome_colour(tmp_path, failing_controllers):
    from armftc.campaign.recording import OUTCOME_COLORS, run_entity, write_campaign_recording
    from armftc.campaign.run import PATH_PERIOD
    from armftc.viz.recording import read_recording

    table = _mixed_campaign(tmp_path, failing_controllers)
    rows = table.to_pylist()
    data = read_recording(write_campaign_recording(tmp_path / "o"))
    for r in rows:
        base = run_entity(r)
        assert base.startswith("runs/mujoco/") and base.count("/") == 3
        n = len(r["path_xyz"]) // 3
        assert n == round(1.0 / PATH_PERIOD)
        np.testing.assert_allclose(data[f"{base}/vehicle"]["times"], np.arange(n) * PATH_PERIOD,
                                   atol=1e-9)
        strip = data[f"{base}/path"]["chunks"][0].to_record_batch()
        color = strip.column("LineStrips3D:colors").to_pylist()[0][0]
        rgb = tuple((color >> s) & 0xFF for s in (24, 16, 8))
        assert rgb == OUTCOME_COLORS[r["outcome"]]
    worst = read_recording(write_campaign_recording(tmp_path / "o", tmp_path / "w.rrd", worst=2))
    drawn = sorted(k for k in worst if k.endswith("/path"))
    expect = sorted(rows, key=lambda r: -r["tail_rms_xyz"])[:2]
    assert drawn == sorted(f"{run_entity(r)}/path" for r in expect)


def test_the_shipped_specs_and_the_default_campaign_are_valid():
    from armftc.apps.robustness import DEFAULT_SPEC

    from armftc.tune.spec import load_tune_spec
    specs = sorted((ROOT / "scenarios" / "campaigns").glob("*.toml"))
    assert {p.stem for p in specs} >= {"paper_uncertain", "stability_map", "tune_armftc"}
    import importlib.util
    for p in specs:
        if ".zip" in p.read_text() and importlib.util.find_spec("stable_baselines3") is None:
            with pytest.raises(ValueError, match=r"needs stable-baselines3: pip install"):
                load_spec(p)                 # a trained policy: the [rl] extra, said so
            continue
        if p.stem.startswith("tune_"):      # a campaign plus a [tune] table (armftc-tune)
            spec = load_tune_spec(p).campaign
            with pytest.raises(ValueError, match="unknown key 'tune'"):
                load_spec(p)
        else:
            spec = load_spec(p)
        assert spec.n_runs >= 1 and spec.name == p.stem
    default = CampaignSpec.from_dict(DEFAULT_SPEC)
    assert default.n_runs == 60 and set(default.grid["controller"]) == {"known", "armftc", "rise"}


def test_a_spec_citing_a_tunings_best_gains_flies_exactly_those_gains():
    """A campaign that says which tuning its [gains.X] table came from (a comment
    ``# results/<dir>/best_gains.toml`` above the table) holds those gains to the last digit:
    a table pasted from an older search, or one gain left out, is caught here."""
    import re
    import tomllib

    from armftc.controllers import read_gains_file
    cited = 0
    for p in sorted((ROOT / "scenarios" / "campaigns").glob("*.toml")):
        text = p.read_text()
        tables = tomllib.loads(text).get("gains", {})
        for rel, name in re.findall(r"^# (results/\S+/best_gains\.toml).*\n\[gains\.(\w+)\]",
                                    text, flags=re.M):
            kept = read_gains_file(ROOT / rel)
            assert tables[name] == kept[name], f"{p.name}: [gains.{name}] is not {rel}'s"
            cited += 1
    assert cited >= 6          # tuned_60.toml's three, testbed_bluerov2.toml's three


def test_plot_axes_name_factors_in_words_and_units():
    """A stability map's axes read as a reader would write them, not as column names."""
    from armftc.campaign.spec import factor_label
    assert factor_label("factor_params.added_mass[1]") == "Y_vdot [kg]"
    assert factor_label("params.added_mass[5]") == "N_rdot [kg m^2]"
    assert factor_label("factor_bg") == "BG [m]"
    assert factor_label("params.mass") == "m [kg]"
    assert factor_label("params.linear_damping[3]") == "K_p [N m s/rad]"
    assert factor_label("helix.radius") == "helix radius [m]"
