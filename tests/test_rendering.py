"""Headless chase-camera frames on the CPU (Mesa EGL/OSMesa): visible vehicle, exact count,
one H.264 stream whatever the number of workers, and the vehicle of the given model."""

from __future__ import annotations

import ctypes.util
import json
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from armftc.viz.gl import configure_gl
from armftc.viz.rendering import frame_count, frame_times

BACKEND = configure_gl()  # before anything imports mujoco in this module's tests

import armftc  # noqa: E402
from armftc.viz.recording import CAMERA, open_recording, read_video_stream  # noqa: E402
from armftc.viz.rendering import FrameRenderer  # noqa: E402
from armftc.vehicles.vehicle import Vehicle  # noqa: E402
from armftc.viz.video import Encoding, decode_samples, is_keyframe  # noqa: E402

# CI installs Mesa and sets ARMFTC_REQUIRE_GL=1, so that a broken GL fails instead of skipping.
if BACKEND is None and os.environ.get("ARMFTC_REQUIRE_GL") == "1":
    raise RuntimeError("ARMFTC_REQUIRE_GL=1 but no OpenGL backend (EGL/OSMesa) works")
needs_gl = pytest.mark.skipif(BACKEND is None, reason="no OpenGL backend (EGL/OSMesa) works")
W, H = 160, 120
ROOT = Path(__file__).resolve().parent.parent


pytestmark = [pytest.mark.usefixtures("strict_rerun"),
              pytest.mark.slow]  # recordings and frames: not in the mutation selection


class PD:
    name = "pd"

    def reset(self):
        pass

    def __call__(self, t, state, ref):
        e, ed = ref.eta - state.eta, ref.eta_dot - state.eta_dot
        f = 200.0 * e + 100.0 * ed
        c, s = math.cos(state.eta[3]), math.sin(state.eta[3])
        return np.array([c * f[0] + s * f[1], -s * f[0] + c * f[1], f[2], f[3]])


class Bomb:
    def __init__(self, k):
        self.k = k

    def on_start(self, *a):
        pass

    def on_step(self, k, plant, result):
        if k == self.k:
            raise RuntimeError("stop")

    def on_end(self, *a):
        pass


def _simulate(duration, observers, control_dt=0.01, recording=None):
    return armftc.simulate(armftc.SimplifiedPlant(dt=1e-3), PD(), armftc.Helix(), duration,
                           observers=observers, recording=recording,
                           run=armftc.RunOptions(control_dt=control_dt))


def red_hull_model(path: Path) -> Path:
    """models/auv.xml with a bright red hull and an extra sphere ("sonar_dome") on top, as
    one self-contained MJCF file."""
    import mujoco

    spec = mujoco.MjSpec.from_file(str(armftc.vehicles.assets.model_path("auv.xml")))
    spec.geom("hull").rgba = [1.0, 0.0, 0.0, 1.0]
    body = spec.body("auv")
    dome = body.add_geom(name="sonar_dome", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                         size=[0.09, 0, 0], pos=[0.2, 0, 0.12], rgba=[1.0, 0.0, 0.0, 1.0])
    dome.contype = dome.conaffinity = 0
    dome.group, dome.mass = 2, 0.0
    path.write_text(spec.to_xml())
    return path


def red_fraction(img: np.ndarray) -> float:
    i = img.astype(int)
    return float(np.mean((i[..., 0] > 120) & (i[..., 1] < 60) & (i[..., 2] < 60)))


@pytest.mark.parametrize("rate, duration, n", [(30, 1.0, 30), (30, 1.01, 31), (30, 0.999, 30),
                                               (10, 0.25, 3), (20, 0.05, 1), (7, 3.0, 21)])
def test_frame_count_is_ceil_rate_times_duration(rate, duration, n):
    assert frame_count(rate, duration) == n
    t = frame_times(rate, duration)
    assert len(t) == n and t[0] == 0.0 and t[-1] < duration


@needs_gl
def test_vehicle_is_visible_and_moves():
    fr = FrameRenderer(width=W, height=H, workers=0)
    try:
        a = fr.render([0.0, 2.0, 0.0], [1.0, 0.0, 0.0, 0.0]).copy()
        yaw = math.pi / 2  # same place, turned: the camera tracks the COM, the view is fixed
        b = fr.render([0.0, 2.0, 0.0], [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]).copy()
    finally:
        fr.close()
    assert a.std() > 10.0, "frame is nearly uniform"
    diff = np.abs(a.astype(int) - b.astype(int)).sum(axis=2) > 30
    assert 0.005 < diff.mean() < 0.5, "the vehicle should cover part of the frame"
    ys, xs = np.nonzero(diff)
    # what changed is the vehicle, near the middle of the picture, not the background
    assert abs(xs.mean() - W / 2) < W / 4 and abs(ys.mean() - H / 2) < H / 4
    centre = a[H // 3:2 * H // 3, W // 3:2 * W // 3].reshape(-1, 3).mean(0)
    border = np.concatenate([a[:, :W // 8], a[:, -W // 8:]], axis=1).reshape(-1, 3).mean(0)
    assert np.abs(centre - border).max() > 10.0


@needs_gl
@pytest.mark.parametrize("workers", [0, 2])
def test_video_stream_on_sim_time_with_exact_count(tmp_path, workers):
    path = tmp_path / "run.rrd"
    rec = open_recording(path)
    fr = FrameRenderer(rate=20, width=W, height=H, workers=workers,
                       encoding=Encoding(segment_seconds=0.2))
    _simulate(0.5, [fr], recording=rec)
    rec.disconnect()
    times, samples = read_video_stream(path)
    assert fr.frames_rendered == frame_count(20, 0.5) == 10
    np.testing.assert_allclose(times, np.arange(10) / 20, atol=1e-9)
    assert samples == fr.samples
    # a keyframe starts every segment (0.2 s = 4 frames), and only there
    assert [is_keyframe(s) for s in samples] == [j % 4 == 0 for j in range(10)]
    frames = decode_samples(samples)
    assert len(frames) == 10 and frames[0].shape == (H, W, 3)
    assert all(f.std() > 10.0 for f in frames)
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).mean() > 1.0
    # what was encoded is what the renderer draws at those states (lossy, so about)
    r = _simulate(0.5, [])
    k = int(round(0.45 / r.control_dt))
    with FrameRenderer(width=W, height=H, workers=0) as single:
        direct = single.render(r.position[k], r.quat[k]).astype(float)
    mse = np.mean((frames[9].astype(float) - direct) ** 2)
    assert 10 * np.log10(255 ** 2 / mse) > 30.0
    import shutil
    if shutil.which("rerun"):  # Rerun's own reader accepts the file
        p = subprocess.run(["rerun", "rrd", "verify", str(path)], capture_output=True,
                           text=True, timeout=60)
        assert p.returncode == 0, p.stderr


@needs_gl
def test_workers_do_not_change_the_stream():
    """Segments are encoded on their own: the bytes do not depend on the number of workers
    or on which worker rendered which segment."""
    streams = []
    for workers in (0, 1, 3):
        fr = FrameRenderer(rate=30, width=64, height=48, workers=workers,
                           encoding=Encoding(segment_seconds=0.1))
        _simulate(0.4, [fr])
        streams.append(fr.samples)
    assert len(streams[0]) == 12
    assert streams[0] == streams[1] == streams[2]


@needs_gl
def test_frame_count_with_a_rate_not_dividing_the_control_period(tmp_path):
    fr = FrameRenderer(rate=30, width=32, height=24, workers=0)
    _simulate(0.35, [fr], control_dt=0.02)  # frames every 33.3 ms, rows every 20 ms
    assert fr.frames_rendered == frame_count(30, 0.35) == 11


@needs_gl
def test_interrupted_run_frames_stop_at_failure(tmp_path):
    path = tmp_path / "run.rrd"
    rec = open_recording(path)
    fr = FrameRenderer(rate=20, width=W, height=H, workers=1)
    with pytest.raises(RuntimeError):
        _simulate(1.0, [fr, Bomb(24)], recording=rec)  # rows every 10 ms; row 24: t = 0.24 s
    times, samples = read_video_stream(path)  # no disconnect: as after a crash
    assert len(samples) == 5  # frames at 0, 0.05, ..., 0.20 (t <= 0.24 + 0.01)
    assert times[-1] == pytest.approx(0.20)
    assert len(decode_samples(samples)) == 5
    rec.disconnect()


@needs_gl
def test_video_file_is_the_recorded_stream(tmp_path):
    import av

    video = tmp_path / "run.mp4"
    path = tmp_path / "run.rrd"
    rec = open_recording(path)
    fr = FrameRenderer(rate=20, width=W, height=H, video_path=video, workers=1)
    _simulate(0.5, [fr], recording=rec)
    rec.disconnect()
    with av.open(str(video)) as f:
        stream = f.streams.video[0]
        packets = [bytes(p) for p in f.demux(stream) if p.size]
        assert stream.average_rate == 20 and (stream.width, stream.height) == (W, H)
        assert float(stream.duration * stream.time_base) == pytest.approx(0.5)
    _, samples = read_video_stream(path)
    assert len(packets) == len(samples) == 10
    # the same pictures: the MP4 holds the recording's samples (remuxed, not re-encoded)
    mp4_frames = [fr_.to_ndarray(format="rgb24") for fr_ in av.open(str(video)).decode(video=0)]
    for a, b in zip(mp4_frames, decode_samples(samples)):
        np.testing.assert_array_equal(a, b)


@needs_gl
def test_a_different_hull_is_what_the_frames_show(tmp_path):
    red = Vehicle.load(red_hull_model(tmp_path / "red.xml"))
    pose = ([0.0, 2.0, 0.0], [1.0, 0.0, 0.0, 0.0])
    with FrameRenderer(width=W, height=H, workers=0) as default:
        a = default.render(*pose).copy()
    fr = FrameRenderer(vehicle=red, rate=10, width=W, height=H, workers=1)
    with fr:
        b = fr.render(*pose).copy()
    _simulate(0.3, [fr])
    assert red_fraction(a) < 0.0005 < 0.003 < red_fraction(b)
    frames = decode_samples(fr.samples)
    assert len(frames) == 3 and all(red_fraction(f) > 0.003 for f in frames)


@needs_gl
def test_a_4dof_vehicle_renders_from_the_pose(tmp_path):
    """slides + yaw hinge: placed from position and the yaw of the quaternion."""
    four, six = Vehicle.load(dof=4), Vehicle.load(dof=6)
    yaw = 0.7
    q = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
    imgs = []
    for v in (four, six):
        with FrameRenderer(vehicle=v, width=W, height=H, workers=0) as fr:
            imgs.append(fr.render([0.5, 1.0, -0.2], q).astype(float))
    assert np.abs(imgs[0] - imgs[1]).mean() < 1.0


def test_bad_arguments_raise_value_error(tmp_path):
    for kw in ({"rate": 0}, {"rate": float("nan")}, {"width": 0}, {"height": 1.5},
               {"width": 641}, {"quality": "best"}, {"workers": -1},
               {"encoding": Encoding(crf=60)}, {"encoding": Encoding(preset="warp")},
               {"encoding": {"crf": 20}}, {"video_path": tmp_path / "a.avi"},
               {"video_path": tmp_path / "no" / "a.mp4"}, {"vehicle": "auv.xml"}):
        with pytest.raises(ValueError):
            FrameRenderer(**kw)
    for s in (0, -1.0, float("nan"), True):
        with pytest.raises(ValueError, match="segment_seconds"):
            Encoding(segment_seconds=s)
    if BACKEND is not None:
        with pytest.raises(ValueError, match="camera"):
            FrameRenderer(camera="nope", width=8, height=8)
    with pytest.raises(ValueError, match="GL backend"):
        configure_gl("vulkan")


def _child(code: str, **env) -> dict:
    """Run ``code`` in a fresh interpreter (the GL backend is per process); it prints JSON."""
    e = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    e.update(env)
    e["PYTHONPATH"] = str(ROOT) + os.pathsep + e.get("PYTHONPATH", "")
    p = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=e, cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]
    return {**json.loads(p.stdout.strip().splitlines()[-1]), "stderr": p.stderr}


_RUN = """
    import json, numpy as np, armftc
    from armftc.viz.gl import configure_gl
    backend = configure_gl()
    from armftc.viz.rendering import FrameRenderer, RenderingUnavailableError
    fr = FrameRenderer(rate=10, width=32, height=24, workers=1)
    ref = armftc.Helix()
    ctl = type("Zero", (), {"reset": lambda s: None,
                            "__call__": lambda s, t, st, r: np.zeros(4)})()
    armftc.simulate(armftc.SimplifiedPlant(), ctl, ref, 0.2, observers=[fr],
                    run=armftc.RunOptions(control_dt=0.01))
    try:
        FrameRenderer(width=8, height=8, required=True); required = "ok"
    except RenderingUnavailableError as e:
        required = "raised"
    print(json.dumps({"backend": backend, "frames": fr.frames_rendered, "required": required}))
"""

_BROKEN_EGL = {"__EGL_VENDOR_LIBRARY_FILENAMES": "/nonexistent"}


# The fallback needs the OSMesa library itself (Debian: libosmesa6). Where it is missing the
# test cannot show anything and is skipped, unless ARMFTC_REQUIRE_GL=1 (CI installs it), where
# its absence must fail.
_HAS_OSMESA = ctypes.util.find_library("OSMesa") is not None
needs_osmesa = pytest.mark.skipif(
    not _HAS_OSMESA and os.environ.get("ARMFTC_REQUIRE_GL") != "1",
    reason="OSMesa is not installed (libOSMesa; Debian: libosmesa6): no fallback to test")


@needs_gl
@needs_osmesa
def test_falls_back_to_osmesa_when_egl_fails():
    out = _child(_RUN, **_BROKEN_EGL)
    assert out == {**out, "backend": "osmesa", "frames": 2, "required": "ok"}


@needs_gl
def test_no_working_backend_carries_on_without_frames():
    out = _child(_RUN, MUJOCO_GL="egl", **_BROKEN_EGL)  # the user forced the broken one
    assert out["frames"] == 0 and out["required"] == "raised"
    warnings = [ln for ln in out["stderr"].splitlines() if "rendering unavailable" in ln]
    assert len(warnings) == 1


@needs_gl
def test_configure_gl_after_mujoco_was_imported():
    out = _child("import mujoco\n" + textwrap.dedent(_RUN))
    assert out["backend"] in ("egl", "osmesa") and out["frames"] == 2
