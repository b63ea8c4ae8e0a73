"""The scripts as a user runs them: good runs write what they promise, bad input exits 2."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # subprocesses, recordings, frames: not in the mutation selection

ROOT = Path(__file__).resolve().parent.parent
HELIX = ROOT / "scenarios" / "helix.py"
KEYS = {"plant", "controller", "duration_s", "dt_s", "rms_error", "rms_error_tail",
        "max_abs_error", "reaching_time_s", "saturation_fraction", "wall_time_s",
        "realtime_factor"}


def _default_sigint():
    """In the child: SIGINT as a terminal delivers it. A background job of a non-interactive
    shell starts with SIGINT ignored, and Python then installs no KeyboardInterrupt handler,
    so a test run from one would see no Ctrl-C at all."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _helix(tmp_path, *args):
    return subprocess.run([sys.executable, str(HELIX), *args], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300,
                          preexec_fn=_default_sigint)


def test_short_run_writes_metrics_and_recording(tmp_path):
    r = _helix(tmp_path, "--plant", "simplified", "--controller", "known", "--duration", "0.5",
               "--no-render", "--quiet", "--metrics", "m.json", "--save", "run.rrd")
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "m.json").read_text())
    assert KEYS <= m.keys()
    assert m["plant"] == "simplified" and m["controller"] == "known"
    assert m["duration_s"] == pytest.approx(0.5) and len(m["rms_error"]) == 4
    assert (tmp_path / "run.rrd").stat().st_size > 0
    assert "rerun run.rrd" in r.stdout


def test_user_controller_from_the_command_line(tmp_path):
    (tmp_path / "mine.py").write_text(
        "import numpy as np\n"
        "class Hold:\n"
        "    name = 'hold'\n"
        "    def reset(self): pass\n"
        "    def __call__(self, t, state, ref):\n"
        "        return 300 * (ref.eta - state.eta) + 100 * (ref.eta_dot - state.eta_dot)\n")
    r = _helix(tmp_path, "--plant", "simplified", "--controller", "mine:Hold", "--duration",
               "0.2", "--no-render", "--quiet", "--metrics", "m.json", "--save", "x.rrd")
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "m.json").read_text())["controller"] == "hold"


@pytest.mark.parametrize("args, needle", [
    (["--duration", "-1"], "--duration"),
    (["--dt", "0"], "--dt"),
    (["--controller", "nope"], "unknown controller 'nope'"),
    (["--controller", "no_such_mod:X"], "cannot import"),
    (["--plant", "submarine"], "--plant"),
    (["--control-dt", "0.0015"], "integer multiple"),
    (["--disturbance", "storm"], "--disturbance"),
    (["--save", "missing_dir/x.rrd"], "does not exist"),
    (["--model", "missing.xml", "--plant", "mujoco"], "model file not found"),
    (["--video", "out.avi"], ".mp4"),
    (["--gain", "alpha=1.5"], "alpha"),
    (["--gain", "K1=8,8,-1,8"], "K1"),
    (["--gain", "foo=1"], "unknown gain 'foo'"),
    (["--gain", "K1"], "NAME=VALUE"),
    (["--controller", "rise", "--gain", "psi_gain=1"], "unknown gain 'psi_gain'"),
])
def test_bad_input_exits_2_with_one_line_and_leaves_recording_alone(tmp_path, args, needle):
    sentinel = tmp_path / "helix.rrd"
    sentinel.write_bytes(b"previous recording")
    r = _helix(tmp_path, "--no-render", "--quiet", "--duration", "0.1", *args)
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert needle in lines[-1]
    assert "Traceback" not in r.stderr
    assert sentinel.read_bytes() == b"previous recording"


def test_malformed_model_exits_2(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body name='auv'>")
    r = _helix(tmp_path, "--plant", "mujoco", "--model", str(bad), "--no-render", "--quiet",
               "--duration", "0.1")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "bad.xml" in r.stderr


def test_model_option_reaches_the_plant_the_hull_and_the_frames(tmp_path):
    """--model once: the plant simulates it, the recording draws its hull (with the extra
    sphere) and the frames show its red hull."""
    from test_rendering import BACKEND, red_fraction, red_hull_model

    from armftc.viz.recording import read_recording, read_video_stream
    from armftc.viz.video import decode_samples

    red = red_hull_model(tmp_path / "red.xml")
    args = ["--model", "red.xml", "--duration", "0.5", "--fps", "10", "--width", "160",
            "--height", "120", "--quiet", "--save", "red.rrd"]
    r = _helix(tmp_path, *args, *(["--render"] if BACKEND else []))
    assert r.returncode == 0, r.stderr
    assert f"model {red.resolve()}" in r.stdout
    content = read_recording(tmp_path / "red.rrd")
    assert "world/vehicle/hull/sonar_dome" in content
    hull = content["world/vehicle/hull/hull"]["chunks"][0].to_record_batch()
    colors = [c for c in hull.schema.names if c.endswith(":colors")]
    assert hull.column(colors[0]).to_pylist()[0] == [0xFF0000FF]  # RGBA, red
    if BACKEND:
        times, samples = read_video_stream(tmp_path / "red.rrd")
        frames = decode_samples(samples)
        assert len(frames) == 5 and all(red_fraction(f) > 0.003 for f in frames)


def test_ctrl_c_leaves_a_readable_recording(tmp_path):
    """Ctrl-C on a simulated-time trigger, not a wall-clock sleep: the user controller sends
    SIGINT to its own process when the simulated t first reaches t_stop (os.kill handles a
    signal sent to the calling process before it returns, so KeyboardInterrupt is raised in
    that very call, before the row at t_stop is recorded). The partial recording goes beside
    the target (int.partial.rrd); an existing int.rrd stays as it was, byte for byte."""
    from armftc.viz.recording import read_recording

    t_stop, dt = 0.5, 1e-3
    (tmp_path / "stopper.py").write_text(
        "import os, signal\n"
        "class Stop:\n"
        "    name = 'stop'\n"
        "    def __init__(self):\n"
        "        self.sent = False\n"
        "    def reset(self): pass\n"
        "    def __call__(self, t, state, ref):\n"
        f"        if not self.sent and t >= {t_stop} - 1e-9:\n"
        "            self.sent = True\n"
        "            os.kill(os.getpid(), signal.SIGINT)\n"
        "        return 300 * (ref.eta - state.eta) + 100 * (ref.eta_dot - state.eta_dot)\n")
    (tmp_path / "int.rrd").write_bytes(b"an earlier recording")
    r = _helix(tmp_path, "--plant", "simplified", "--controller", "./stopper.py:Stop",
               "--duration", "3", "--dt", str(dt), "--no-render", "--quiet",
               "--decimation", "1", "--save", "int.rrd")
    assert r.returncode == 130, r.stderr
    assert f"interrupted at simulated t = {t_stop:.3f} s" in r.stderr
    assert "int.partial.rrd" in r.stderr and "Traceback" not in r.stderr
    assert (tmp_path / "int.rrd").read_bytes() == b"an earlier recording"
    left = sorted(p.name for p in tmp_path.iterdir() if p.name != "__pycache__")
    assert left == ["int.partial.rrd", "int.rrd", "stopper.py"]   # no temporary file left
    content = read_recording(tmp_path / "int.partial.rrd")
    times = content["error/x"]["times"]
    # rows 0 .. t_stop - dt, one per control step: up to the interruption, no further
    assert len(times) == round(t_stop / dt)
    assert times[0] == 0.0 and times[-1] == pytest.approx(t_stop - dt, abs=1e-9)
    assert "metrics" in content


def _broken_gl_env():
    import os
    return {**os.environ, "MUJOCO_GL": "egl", "__EGL_VENDOR_LIBRARY_FILENAMES": "/nonexistent"}


def test_without_gl_the_run_goes_on_without_frames(tmp_path):
    r = subprocess.run([sys.executable, str(HELIX), "--plant", "simplified", "--duration", "0.2",
                        "--quiet", "--save", "x.rrd"], cwd=tmp_path, capture_output=True,
                       text=True, timeout=300, env=_broken_gl_env())
    assert r.returncode == 0, r.stderr
    warnings = [ln for ln in r.stderr.splitlines() if "continuing without frames" in ln]
    assert len(warnings) == 1 and "Traceback" not in r.stderr
    assert "frames rendered: 0" in r.stdout


def test_without_gl_explicit_render_request_fails_with_one_line(tmp_path):
    r = subprocess.run([sys.executable, str(HELIX), "--plant", "simplified", "--duration", "0.2",
                        "--quiet", "--render", "--save", "x.rrd"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=300, env=_broken_gl_env())
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "no OpenGL backend works" in r.stderr
    assert not (tmp_path / "x.rrd").exists()


def test_readme_quick_start_from_a_fresh_clone(tmp_path):
    """The README's main command, as written, in a clone of the committed tree (defaults:
    60 s of ARM-FTC on the 6-DOF plant with rendering). Slow (about two minutes)."""
    import os
    import shutil

    readme = (ROOT / "README.md").read_text()
    quick = readme.split("## Quick start", 1)[1].split("```bash", 1)[1].split("```", 1)[0]
    commands = [ln.strip() for ln in quick.strip().splitlines() if ln.strip()]
    assert len(commands) == 2 and commands[1] == "python -m pytest -q"
    assert commands[0].startswith("pip install") and commands[0].endswith(
        "&& python scenarios/helix.py")
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True, timeout=120)
    env = {**os.environ, "PYTHONPATH": str(clone)}  # the clone's package, not the installed one
    r = subprocess.run([sys.executable, "scenarios/helix.py"], cwd=clone, env=env,
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "mujoco" in r.stdout and "armftc" in r.stdout and "rerun helix.rrd" in r.stdout
    from armftc.viz.recording import read_recording
    content = read_recording(clone / "helix.rrd")
    assert content["error/x"]["times"][-1] == pytest.approx(60.0, abs=0.02)
    assert len(content["camera/chase"]["times"]) == 1800
    assert "VideoStream:sample" in content["camera/chase"]["chunks"][-1].to_record_batch() \
        .schema.names or any("VideoStream:sample" in c.to_record_batch().schema.names
                             for c in content["camera/chase"]["chunks"])


def test_same_inputs_same_outputs_across_processes(tmp_path):
    """Two processes, same seed: identical metrics (wall times aside); another seed differs."""
    def metrics(seed, name):
        r = _helix(tmp_path, "--plant", "mujoco", "--duration", "1", "--no-render", "--quiet",
                   "--initial-noise", "0.2", "--seed", str(seed), "--metrics", name,
                   "--save", f"{name}.rrd")
        assert r.returncode == 0, r.stderr
        m = json.loads((tmp_path / name).read_text())
        return {k: v for k, v in m.items() if "wall" not in k and k != "realtime_factor"}

    a, b, c = metrics(3, "a.json"), metrics(3, "b.json"), metrics(4, "c.json")
    assert a == b
    assert a["max_abs_error"] != c["max_abs_error"]


def test_console_scripts_are_the_scenarios():
    """The installed entry points are the functions the scenario scripts call."""
    from importlib.metadata import entry_points

    from armftc.apps import compare, figures, helix, robustness, tune
    from armftc.engine import warmup
    eps = {ep.name: ep for ep in entry_points(group="console_scripts")
           if ep.name.startswith("armftc-")}
    assert {n: eps[n].load() for n in eps} == {"armftc-helix": helix.cli,
                                               "armftc-compare": compare.cli,
                                               "armftc-figures": figures.cli,
                                               "armftc-robustness": robustness.cli,
                                               "armftc-tune": tune.cli,
                                               "armftc-warmup": warmup.cli}
    for script, module in (("helix.py", "helix"), ("compare.py", "compare"),
                           ("paper_figures.py", "figures"), ("robustness.py", "robustness"),
                           ("tune.py", "tune")):
        text = (ROOT / "scenarios" / script).read_text()
        assert f"from armftc.apps.{module} import cli" in text


def test_wheel_ships_the_models_and_the_entry_points(tmp_path):
    """A wheel built from the tree holds models/ as armftc.models and the three commands."""
    import zipfile

    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                        "-q", "-w", str(tmp_path), str(ROOT)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    (wheel,) = tmp_path.glob("armftc-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    for model in sorted(p.name for p in (ROOT / "models").glob("*.xml")):
        assert f"armftc/models/{model}" in names
    assert not any(n.startswith("models/") for n in names)
    ep = next(n for n in names if n.endswith("entry_points.txt"))
    text = zipfile.ZipFile(wheel).read(ep).decode()
    for cmd in ("armftc-helix = armftc.apps.helix:cli", "armftc-compare = armftc.apps.compare:cli",
                "armftc-figures = armftc.apps.figures:cli",
                "armftc-robustness = armftc.apps.robustness:cli"):
        assert cmd in text
    # every module of the source tree is in it (a sub-package missing from pyproject's
    # package list would install a package that fails on import)
    for src in sorted((ROOT / "armftc").rglob("*.py")):
        assert src.relative_to(ROOT).as_posix() in names, src
