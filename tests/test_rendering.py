"""Headless chase-camera frames on the CPU (Mesa EGL/OSMesa): visible vehicle, exact count."""

from __future__ import annotations

import ctypes.util
import io
import json
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from armftc.rendering import configure_gl, frame_count, frame_times

BACKEND = configure_gl()  # before anything imports mujoco in this module's tests

import armftc  # noqa: E402
from armftc.recording import CAMERA, open_recording, read_recording  # noqa: E402
from armftc.rendering import FrameRenderer  # noqa: E402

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


def _decode(chunks):
    from PIL import Image
    blobs = []
    for c in chunks:
        if c.is_static:
            continue
        col = c.to_record_batch().column("EncodedImage:blob").to_pylist()
        blobs += [bytes(v[0]) if isinstance(v, list) else bytes(v) for v in col]
    return [np.asarray(Image.open(io.BytesIO(b)).convert("RGB")) for b in blobs]


def _simulate(duration, observers, control_dt=0.01):
    return armftc.simulate(armftc.SimplifiedPlant(dt=1e-3), PD(), armftc.Helix(), duration,
                           control_dt=control_dt, observers=observers)


@pytest.mark.parametrize("rate, duration, n", [(30, 1.0, 30), (30, 1.01, 31), (30, 0.999, 30),
                                               (10, 0.25, 3), (20, 0.05, 1), (7, 3.0, 21)])
def test_frame_count_is_ceil_rate_times_duration(rate, duration, n):
    assert frame_count(rate, duration) == n
    t = frame_times(rate, duration)
    assert len(t) == n and t[0] == 0.0 and t[-1] < duration


@needs_gl
def test_vehicle_is_visible_and_moves():
    fr = FrameRenderer(None, width=W, height=H)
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
def test_frames_logged_on_sim_time_with_exact_count(tmp_path):
    path = tmp_path / "run.rrd"
    rec = open_recording(path)
    fr = FrameRenderer(rec, rate=20, width=W, height=H, chunk_frames=4)
    _simulate(0.5, [fr])
    rec.disconnect()
    cam = read_recording(path)[CAMERA]
    assert fr.frames_rendered == frame_count(20, 0.5) == 10
    assert cam["rows"] == 10
    np.testing.assert_allclose(cam["times"], np.arange(10) / 20, atol=1e-9)
    frames = _decode(cam["chunks"])
    assert len(frames) == 10 and frames[0].shape == (H, W, 3)
    assert all(f.std() > 10.0 for f in frames)
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).mean() > 1.0


@needs_gl
def test_frame_count_with_a_rate_not_dividing_the_control_period(tmp_path):
    fr = FrameRenderer(None, rate=30, width=32, height=24)
    _simulate(0.35, [fr], control_dt=0.02)  # frames every 33.3 ms, rows every 20 ms
    assert fr.frames_rendered == frame_count(30, 0.35) == 11


@needs_gl
def test_interrupted_run_frames_stop_at_failure(tmp_path):
    path = tmp_path / "run.rrd"
    rec = open_recording(path)
    fr = FrameRenderer(rec, rate=20, width=W, height=H)
    with pytest.raises(RuntimeError):
        _simulate(1.0, [fr, Bomb(24)])  # rows every 10 ms; row 24 is t = 0.24 s
    cam = read_recording(path)[CAMERA]  # no disconnect: as after a crash
    assert cam["rows"] == 5  # frames at 0, 0.05, ..., 0.20 (t <= 0.24 + 0.01)
    assert cam["times"][-1] == pytest.approx(0.20)
    rec.disconnect()


@needs_gl
def test_video_file(tmp_path):
    pytest.importorskip("imageio")
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    video = tmp_path / "run.mp4"
    fr = FrameRenderer(None, rate=20, width=W, height=H, video_path=video)
    _simulate(0.5, [fr])
    n, secs = imageio_ffmpeg.count_frames_and_secs(str(video))
    assert n == 10 and secs == pytest.approx(0.5, abs=0.06)


def test_bad_arguments_raise_value_error(tmp_path):
    for kw in ({"rate": 0}, {"rate": float("nan")}, {"width": 0}, {"height": 1.5},
               {"jpeg_quality": 100}, {"video_path": tmp_path / "a.avi"},
               {"video_path": tmp_path / "no" / "a.mp4"}, {"model": "nope.xml"},
               {"recording": "x.rrd"}):
        with pytest.raises(ValueError):
            FrameRenderer(**kw)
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
    from armftc.rendering import configure_gl, FrameRenderer, RenderingUnavailableError
    backend = configure_gl()
    fr = FrameRenderer(None, rate=10, width=32, height=24)
    ref = armftc.Helix()
    ctl = type("Zero", (), {"reset": lambda s: None,
                            "__call__": lambda s, t, st, r: np.zeros(4)})()
    armftc.simulate(armftc.SimplifiedPlant(), ctl, ref, 0.2, control_dt=0.01, observers=[fr])
    try:
        FrameRenderer(None, width=8, height=8, required=True); required = "ok"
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
