"""A fresh recording opened in Rerun's web viewer (headless Chromium, tools/web_viewer.py)
shows its views, its plots and the chase camera's frame at the time cursor, not the loading
screen.

Needs playwright's Python package and a Chromium (Debian: chromium); without them the test is
skipped, unless ARMFTC_REQUIRE_BROWSER=1 (CI installs both), where their absence fails. The
frames need GL (Mesa EGL/OSMesa), as in test_rendering.py (ARMFTC_REQUIRE_GL=1 likewise).
"""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import numpy as np
import pytest

from armftc.viz.gl import configure_gl

BACKEND = configure_gl()  # before anything imports mujoco

import armftc  # noqa: E402
from armftc.viz.recording import (ERROR, CAMERA, METRICS, RerunLogger, TIMELINE,  # noqa: E402
                              make_blueprint, open_recording, read_recording,
                              read_video_stream)
from armftc.viz.rendering import FrameRenderer  # noqa: E402
from armftc.sim.runner import controller_telemetry  # noqa: E402
from armftc.viz.video import decode_samples  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("web_viewer", ROOT / "tools" / "web_viewer.py")
web_viewer = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(web_viewer)

MISSING = web_viewer.missing()
# CI installs Chromium and playwright and sets ARMFTC_REQUIRE_BROWSER=1: there, a missing
# browser fails instead of skipping.
if MISSING and os.environ.get("ARMFTC_REQUIRE_BROWSER") == "1":
    raise RuntimeError(f"ARMFTC_REQUIRE_BROWSER=1 but the web viewer cannot be driven: {MISSING}")
if BACKEND is None and os.environ.get("ARMFTC_REQUIRE_GL") == "1":
    raise RuntimeError("ARMFTC_REQUIRE_GL=1 but no OpenGL backend (EGL/OSMesa) works")

pytestmark = [
    pytest.mark.slow,  # a recording, a server and a browser: not in the mutation selection
    pytest.mark.usefixtures("strict_rerun"),
    pytest.mark.skipif(MISSING is not None, reason=f"no headless browser: {MISSING}"),
    pytest.mark.skipif(BACKEND is None, reason="no OpenGL backend (EGL/OSMesa) works"),
]

RECORDING_ID = "web-viewer-test"
APP = "armftc_test"
W, H = 320, 240                 # the chase camera's frames
VIEWPORT = (1280, 800)
# the series colours the blueprint gives tracking error x, y, z, psi (armftc.viz.recording)
AXIS_COLORS = [(230, 60, 60), (60, 180, 75), (60, 110, 230), (200, 120, 230)]


def _record(path: Path) -> Path:
    """3 s of the known-parameter controller on the helix, with 10 frames per second, and the
    default layout of a run with video (as armftc-helix writes it)."""
    controller = armftc.make_controller("known")
    rec = open_recording(path, application_id=APP, recording_id=RECORDING_ID,
                         blueprint=make_blueprint(telemetry=controller_telemetry(controller),
                                                  has_video=True))
    frames = FrameRenderer(rate=10, width=W, height=H, workers=0, required=True)
    try:
        armftc.simulate(armftc.SimplifiedPlant(dt=1e-3), controller, armftc.Helix(), 3.0,
                        observers=[RerunLogger(), frames], recording=rec,
                        run=armftc.RunOptions(control_dt=0.01))
    finally:
        frames.close()
        rec.disconnect()
    return path


def _psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = np.mean((a.astype(float) - b.astype(float)) ** 2)
    return float(10 * np.log10(255 ** 2 / max(mse, 1e-9)))


def _near(img: np.ndarray, color, tol: int = 12) -> np.ndarray:
    return np.abs(img.astype(int) - np.asarray(color, dtype=int)).max(axis=-1) <= tol


def _video_in(shot: np.ndarray, frame: np.ndarray) -> np.ndarray | None:
    """The part of the screenshot that shows ``frame`` (found by the frame's sea-floor and
    water colours), scaled to the frame's size; None when those colours are not there."""
    from PIL import Image

    floor = np.median(frame[H * 2 // 3:].reshape(-1, 3), axis=0)
    water = np.median(frame[:H // 12].reshape(-1, 3), axis=0)
    mask = _near(shot, floor) | _near(shot, water)
    if mask.sum() < 0.05 * W * H:
        return None
    ys, xs = np.nonzero(mask)
    crop = shot[ys.min():ys.max() + 1, xs.min():xs.max() + 1]
    return np.asarray(Image.fromarray(crop).resize((W, H), Image.BILINEAR))


def test_web_viewer_shows_the_views_plots_and_video_of_a_recording(tmp_path):
    path = _record(tmp_path / "run.rrd")
    content = read_recording(path)
    end_ns = round(max(max(e["times"], default=0.0) for e in content.values()) * 1e9)
    times, samples = read_video_stream(path)
    frames = decode_samples(samples)
    assert len(frames) == 30 and times[-1] == pytest.approx(2.9)
    last = frames[-1]
    store = f"Recording:{APP}:{RECORDING_ID}"
    with web_viewer.serve_web(path) as url:
        assert url.startswith("http://127.0.0.1:")
        with web_viewer.open_viewer(url, width=VIEWPORT[0], height=VIEWPORT[1]) as page:
            # settled, with everything arrived: the time cursor on the recording's last time
            shot = web_viewer.wait_until_loaded(
                page, timeout=240, ready=web_viewer.cursor_at(end_ns, TIMELINE, store))
            state = web_viewer.viewer_state(page)
            report = web_viewer.viewer_report(page)

    # the app runs on its canvas: the HTML loading screen is gone, no error, no crash
    assert state["started"] and state["canvas"] and not state["loading_screen"]
    assert state["error"] is None and not state["panicked"]
    assert shot.shape == (VIEWPORT[1], VIEWPORT[0], 3)

    # the viewer says it shows this recording, to its end, in the recording's layout
    import rerun
    assert report["version"] == rerun.__version__
    assert report["active_recording"] == store
    assert report["recordings"][store]["timelines"][TIMELINE] == (0, end_ns)
    views = {(v["class"], v["name"], v["origin"]) for v in report["views"] if v["visible"]}
    assert {("3D", "scene", "/world"), ("2D", "chase camera", f"/{CAMERA}"),
            ("TimeSeries", "tracking error [m, rad]", f"/{ERROR}"),
            ("TextDocument", "metrics", f"/{METRICS}")} <= views

    # and the picture has them: the error plot's four series colours and the two paths...
    for color in AXIS_COLORS:
        assert _near(shot, color).sum() > 30, f"no tracking-error line of colour {color}"
    assert _near(shot, (80, 200, 255)).sum() > 10, "the desired path is not drawn"
    assert _near(shot, (255, 140, 0)).sum() > 10, "the flown path is not drawn"
    # ...and the chase camera's frame at the cursor (the last), decoded by the browser: it
    # matches that frame far better than an earlier one (which the vehicle's motion changes)
    shown = _video_in(shot, last)
    assert shown is not None, "the chase camera's video is not in the picture"
    assert _psnr(shown, last) > 30.0
    assert _psnr(shown, last) > _psnr(shown, frames[0]) + 5.0
