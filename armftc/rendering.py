"""Headless frames of the chase camera, for any plant, into the recording and an MP4.

OpenGL backend: MuJoCo picks its backend from ``MUJOCO_GL`` when ``mujoco`` is first
imported, and PyOpenGL binds its platform (EGL or OSMesa) the first time an EGL/OSMesa
context module loads; after that a process cannot switch. Measured with mujoco 4.0.1 and
Mesa (CPU, llvmpipe): EGL and OSMesa both work headless; with EGL broken
(``__EGL_VENDOR_LIBRARY_FILENAMES=/nonexistent``) creating the EGL context raises
ImportError, and importing ``mujoco.osmesa`` afterwards in the same process fails
(PyOpenGL is already on its EGL platform). So the fallback is decided *before* mujoco is
imported, by probing each backend in a short subprocess (about 0.5 s each):

    from armftc.rendering import configure_gl
    configure_gl()          # first, before importing mujoco or armftc.plants.mujoco
    import armftc, ...      # then everything else

``configure_gl`` respects a ``MUJOCO_GL`` the user set. Called late (mujoco already imported
without an explicit ``MUJOCO_GL``, so bound to GLFW, which needs a display), it rebinds
MuJoCo's context class to the probed backend as long as PyOpenGL has not been imported yet.

:class:`FrameRenderer` loads its own copy of the MJCF model (default ``models/auv.xml``),
sets the free joint of body "auv" from each logged row's position and quaternion (so it
renders the numpy plant as well as the MuJoCo ones), and renders camera "chase" at ``rate``
frames per simulated second: frames at t = t0 + j / rate for j = 0, 1, ... while
j / rate < duration, i.e. ceil(rate * duration) frames, each showing the state of the last
control row at or before its time. One :class:`mujoco.Renderer` and one pixel buffer are
reused for all frames.
"""

from __future__ import annotations

import io
import logging
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from armftc.assets import model_path

__all__ = ["configure_gl", "probe_gl_backend", "gl_backend", "frame_count", "frame_times",
           "FrameRenderer", "RenderingUnavailableError"]

_log = logging.getLogger("armftc.rendering")

#: Backends tried by :func:`configure_gl`, in order.
HEADLESS_BACKENDS = ("egl", "osmesa")

_configured: str | None = None
_reason: str | None = None   # why no backend works, once known

_PROBE = (
    "import mujoco\n"
    "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\"1\"/></worldbody>"
    "</mujoco>')\n"
    "r = mujoco.Renderer(m, 8, 8)\n"
    "r.update_scene(mujoco.MjData(m))\n"
    "r.render()\n"
    "r.close()\n"
)


class RenderingUnavailableError(RuntimeError):
    """No OpenGL backend could create a MuJoCo rendering context."""


def probe_gl_backend(backend: str, *, timeout: float = 60.0) -> str | None:
    """Try ``backend`` in a fresh subprocess; None if it works, else the last error line."""
    env = dict(os.environ, MUJOCO_GL=backend)
    env.pop("PYOPENGL_PLATFORM", None)
    try:
        p = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                           text=True, timeout=timeout)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"{type(exc).__name__}: {exc}"
    if p.returncode == 0:
        return None
    lines = [ln for ln in p.stderr.strip().splitlines() if ln.strip()]
    return lines[-1] if lines else f"exit status {p.returncode}"


def _bound_backend() -> str | None:
    """The backend mujoco bound at import (None if mujoco is not imported)."""
    if "mujoco" not in sys.modules:
        return None
    try:
        from mujoco.rendering.classic import gl_context
    except ImportError:
        return None
    cls = getattr(gl_context, "GLContext", None)
    mod = getattr(cls, "__module__", "") or ""
    for name in ("egl", "osmesa", "glfw", "cgl", "wgl"):
        if f"mujoco.{name}" in mod:
            return name
    return "unknown"


def _rebind(backend: str) -> bool:
    """Point an already imported mujoco at ``backend`` (possible only before PyOpenGL loads)."""
    if "OpenGL" in sys.modules and os.environ.get("PYOPENGL_PLATFORM", "") != backend:
        return False
    try:
        import importlib

        from mujoco.rendering.classic import gl_context
        os.environ.setdefault("PYOPENGL_PLATFORM", backend)
        gl_context.GLContext = importlib.import_module(f"mujoco.{backend}").GLContext
    except Exception:  # noqa: BLE001 - any failure means: cannot rebind
        return False
    return True


def configure_gl(backend: str | None = None, *, probe: bool = True) -> str | None:
    """Choose MuJoCo's OpenGL backend for this process and return its name (None: none works).

    Call it before ``import mujoco`` (see the module docstring). ``backend`` forces one of
    "egl", "osmesa", "glfw"; None keeps a ``MUJOCO_GL`` already set by the user, else takes
    the first of EGL, OSMesa that renders in a probe subprocess (``probe=False``: EGL without
    probing). The answer is cached for the process.
    """
    global _configured, _reason
    if backend is not None and backend not in ("egl", "osmesa", "glfw"):
        raise ValueError(f"GL backend: expected 'egl', 'osmesa' or 'glfw', got {backend!r}")
    user = os.environ.get("MUJOCO_GL", "").strip().lower()
    if backend is None and _configured is not None:
        return _configured
    if backend is None and user:
        _configured = user
        return user
    if backend is None:
        if probe:
            reasons = []
            for cand in HEADLESS_BACKENDS:
                err = probe_gl_backend(cand)
                if err is None:
                    backend = cand
                    break
                reasons.append(f"{cand}: {err}")
            if backend is None:
                _reason = "; ".join(reasons)
                return None
        else:
            backend = "egl"
    bound = _bound_backend()
    if bound is not None and bound != backend and not _rebind(backend):
        _reason = (f"mujoco was imported with GL backend {bound!r} before configure_gl(); "
                   f"set MUJOCO_GL={backend} or call configure_gl() before importing mujoco")
        return None
    os.environ["MUJOCO_GL"] = backend
    _configured = backend
    _reason = None
    return backend


def gl_backend() -> str | None:
    """The backend :func:`configure_gl` chose (None if it was not called or none works)."""
    return _configured


def _gl_renderer_name() -> str | None:
    """GL_RENDERER of the current context (mujoco.Renderer leaves its context current)."""
    try:
        from OpenGL import GL
        name = GL.glGetString(GL.GL_RENDERER)
    except Exception:  # noqa: BLE001 - only informative
        return None
    return name.decode(errors="replace") if isinstance(name, bytes) else None


# ----------------------------------------------------------------------------- frame times
_EPS = 1e-9


def frame_count(rate: float, duration: float) -> int:
    """Frames at t = j / rate for j = 0, 1, ... with j / rate < duration: ceil(rate * T)."""
    return max(0, int(math.ceil(rate * duration - _EPS)))


def frame_times(rate: float, duration: float, t0: float = 0.0) -> np.ndarray:
    return t0 + np.arange(frame_count(rate, duration)) / rate


# ----------------------------------------------------------------------------- the observer
class FrameRenderer:
    """Observer that renders the chase camera at ``rate`` frames per simulated second.

    Args:
      recording: Rerun stream for the frames (entity ``camera/chase``, timeline
        ``sim_time``, JPEG); None: no logging (e.g. video only). ``log_frames=False`` also
        turns logging off.
      rate: frames per simulated second (> 0).
      width, height: pixels.
      camera: MJCF camera name.
      model: MJCF file (default ``models/auv.xml``), which must hold body ``body`` with a
        free joint.
      video_path: if given, also write an MP4 there (needs imageio and imageio-ffmpeg).
      jpeg_quality: 1..95.
      required: True makes a missing GL backend an error (RenderingUnavailableError);
        False (default) logs one warning line and the run carries on without frames.
      chunk_frames: frames per ``send_columns`` batch.
      shadows: shadow mapping on or off; None (default): on, except on a software
        rasterizer (Mesa llvmpipe/softpipe/swrast), where shadows cost more than half of
        each frame (640x480 with models/auv.xml: about 95-160 ms with, 42-53 ms without).

    Raises ValueError for bad arguments (before any file is touched).
    """

    def __init__(self, recording=None, *, rate: float = 30.0, width: int = 640,
                 height: int = 480, camera: str = "chase", model: str | Path = "auv.xml",
                 body: str = "auv", video_path: str | Path | None = None,
                 jpeg_quality: int = 80, required: bool = False, chunk_frames: int = 30,
                 log_frames: bool = True, entity: str | None = None, shadows: bool | None = None):
        if isinstance(rate, bool) or not isinstance(rate, (int, float)) or \
                not math.isfinite(rate) or rate <= 0:
            raise ValueError(f"rate: expected frames per simulated second > 0, got {rate!r}")
        for name, v in (("width", width), ("height", height), ("chunk_frames", chunk_frames)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"{name}: expected an integer >= 1, got {v!r}")
        if width > 8192 or height > 8192:
            raise ValueError(f"frame size {width}x{height}: expected at most 8192 per side")
        if not (isinstance(jpeg_quality, (int, np.integer)) and 1 <= jpeg_quality <= 95):
            raise ValueError(f"jpeg_quality: expected an integer in 1..95, got {jpeg_quality!r}")
        if recording is not None:
            import rerun as rr
            if not isinstance(recording, rr.RecordingStream):
                raise ValueError(f"recording: expected a rerun.RecordingStream or None, got "
                                 f"{type(recording).__name__}")
        self.model_file = model_path(model)
        self._imageio = None
        if video_path is not None:
            video_path = Path(video_path)
            if video_path.suffix.lower() != ".mp4":
                raise ValueError(f"video_path: expected a .mp4 file name, got {str(video_path)!r}")
            if not video_path.parent.is_dir():
                raise ValueError(f"video_path {str(video_path)!r}: folder "
                                 f"{str(video_path.parent)!r} does not exist")
            try:
                import imageio.v2 as imageio
                import imageio_ffmpeg  # noqa: F401
            except ImportError:
                raise ValueError("writing a video needs imageio and imageio-ffmpeg: "
                                 "pip install 'armftc[video]'") from None
            self._imageio = imageio
        self.recording = recording
        self.rate = float(rate)
        self.width, self.height = int(width), int(height)
        self.camera, self.body = camera, body
        self.video_path = video_path
        self.jpeg_quality = int(jpeg_quality)
        self.required = bool(required)
        self.chunk_frames = int(chunk_frames)
        self.log_frames = bool(log_frames) and recording is not None
        self._shadows_arg = None if shadows is None else bool(shadows)
        self.shadows = self._shadows_arg
        self.gl_renderer: str | None = None  # GL_RENDERER of the context, once created
        from armftc.recording import CAMERA
        self.entity = CAMERA if entity is None else entity
        self.frames_rendered = 0
        self.unavailable_reason: str | None = None
        self._renderer = None
        self._writer = None
        self._buf = np.empty((self.height, self.width, 3), dtype=np.uint8)
        self._times: list[float] = []
        self._jpegs: list[bytes] = []
        self._load_model()

    # ------------------------------------------------------------------ setup
    def _load_model(self) -> None:
        if configure_gl() is None:
            self._unavailable(_reason or "no OpenGL backend works")
            return
        import mujoco
        self._mj = mujoco
        self.model = mujoco.MjModel.from_xml_path(str(self.model_file))
        self.data = mujoco.MjData(self.model)
        try:
            b = self.model.body(self.body)
        except KeyError:
            raise ValueError(f"{self.model_file}: no body named {self.body!r}") from None
        jnt = int(b.jntadr[0]) if b.jntnum[0] > 0 else -1
        if jnt < 0 or self.model.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_FREE:
            raise ValueError(f"{self.model_file}: body {self.body!r} needs a free joint to be "
                             f"placed from the plant's position and quaternion")
        self._qadr = int(self.model.jnt_qposadr[jnt])
        try:
            self._cam = self.model.camera(self.camera).id
        except KeyError:
            names = [self.model.camera(i).name for i in range(self.model.ncam)]
            raise ValueError(f"{self.model_file}: no camera named {self.camera!r}; "
                             f"cameras: {names}") from None
        g = self.model.vis.global_
        g.offwidth, g.offheight = max(g.offwidth, self.width), max(g.offheight, self.height)
        self._open_renderer()

    def _open_renderer(self) -> None:
        if self._renderer is not None or self.unavailable_reason is not None:
            return
        try:
            self._renderer = self._mj.Renderer(self.model, self.height, self.width)
        except Exception as exc:  # noqa: BLE001 - any GL failure: no frames
            first = str(exc).splitlines()[0] if str(exc) else ""
            self._unavailable(f"{type(exc).__name__}: {first}")
            return
        self.gl_renderer = _gl_renderer_name()
        if self._shadows_arg is None:
            soft = any(k in (self.gl_renderer or "").lower()
                       for k in ("llvmpipe", "softpipe", "swrast"))
            self.shadows = not soft
        self._renderer.scene.flags[self._mj.mjtRndFlag.mjRND_SHADOW] = self.shadows

    def _unavailable(self, reason: str) -> None:
        self.unavailable_reason = reason
        if self.required:
            raise RenderingUnavailableError(f"rendering was required but no OpenGL backend "
                                            f"works ({reason})")
        msg = f"rendering unavailable ({reason}); continuing without frames"
        _log.warning(msg)

    @property
    def available(self) -> bool:
        return self.unavailable_reason is None

    # ------------------------------------------------------------------ rendering
    def render(self, position, quat) -> np.ndarray:
        """The chase-camera image (H, W, 3 uint8; a reused buffer) of the vehicle at world
        ``position`` (3,) with orientation ``quat`` [w, x, y, z]."""
        if self._renderer is None:
            self._open_renderer()
            if self._renderer is None:
                raise RenderingUnavailableError(self.unavailable_reason)
        a = self._qadr
        self.data.qpos[a:a + 3] = position
        self.data.qpos[a + 3:a + 7] = quat
        self._mj.mj_forward(self.model, self.data)
        self._renderer.update_scene(self.data, camera=self._cam)
        return self._renderer.render(out=self._buf)

    def on_start(self, plant, controller, result) -> None:
        self.frames_rendered = 0
        self._times.clear()
        self._jpegs.clear()
        self._t0 = float(plant.t)
        self._n_frames = frame_count(self.rate, float(result.duration))
        self._next = 0
        if not self.available:
            return
        self._open_renderer()
        if self.video_path is not None and self.available:
            self._writer = self._imageio.get_writer(
                str(self.video_path), fps=self.rate, codec="libx264", quality=7,
                pixelformat="yuv420p", macro_block_size=2)

    def on_step(self, k: int, plant, result) -> None:
        if self._renderer is None or self._next >= self._n_frames:
            return
        # frames j with t_k <= t0 + j / rate < t_k + control_dt show row k
        t_end = result.t[k] - self._t0 + result.control_dt
        while self._next < self._n_frames and self._next / self.rate < t_end - _EPS:
            self._frame(self._t0 + self._next / self.rate, result.position[k], result.quat[k])
            self._next += 1

    def _frame(self, t: float, position, quat) -> None:
        img = self.render(position, quat)
        self.frames_rendered += 1
        if self._writer is not None:
            self._writer.append_data(img)
        if self.log_frames:
            from PIL import Image
            out = io.BytesIO()
            Image.fromarray(img).save(out, format="JPEG", quality=self.jpeg_quality)
            self._times.append(t)
            self._jpegs.append(out.getvalue())
            if len(self._jpegs) >= self.chunk_frames:
                self._send()

    def _send(self) -> None:
        if not self._jpegs:
            return
        import rerun as rr
        from armftc.recording import TIMELINE
        rr.send_columns(self.entity, indexes=[rr.TimeColumn(TIMELINE, duration=self._times)],
                        columns=rr.EncodedImage.columns(blob=self._jpegs,
                                                        media_type=["image/jpeg"] * len(self._jpegs)),
                        recording=self.recording)
        self._times, self._jpegs = [], []

    def on_end(self, result, error) -> None:
        try:
            if self.log_frames:
                self._send()
                self.recording.flush()
        finally:
            self.close()

    def close(self) -> None:
        """Finish the video and release the GL context (reopened by the next ``on_start``)."""
        if self._writer is not None:
            w, self._writer = self._writer, None
            w.close()
        if self._renderer is not None:
            r, self._renderer = self._renderer, None
            r.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
