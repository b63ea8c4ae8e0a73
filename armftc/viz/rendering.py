"""Headless frames of the chase camera, for any plant: an H.264 video stream in the recording
and, optionally, the same stream as an MP4.

:class:`FrameRenderer` is a :mod:`runner <armftc.sim.runner>` observer. It draws the scene of a
:class:`~armftc.vehicles.vehicle.Vehicle` (default: the package's ``auv.xml``) with the vehicle
placed at each recorded state (so it renders the numpy plant as well as the MuJoCo ones),
from camera "chase", at ``rate`` frames per simulated second: frames at t = t0 + j / rate for
j = 0, 1, ... while j / rate < duration, i.e. ceil(rate * duration) frames, each showing the
state of the last control row at or before its time.

Frames are rendered and encoded in segments of one keyframe interval (``segment_seconds``,
default 2 s): while the simulation runs, every completed segment of poses goes to a pool of
worker processes (``workers``; each has its own GL context and its own H.264 encoder, see
:mod:`armftc.viz.video`), which return its encoded samples; the main process logs them, in
order, as ``rr.VideoStream`` samples at the frames' simulated times. Each segment starts with
a keyframe and is encoded on its own, so the stream does not depend on how many workers
there are or on their timing (``workers=0`` renders in the main process and gives the same
bytes). The GL backend is chosen by :func:`armftc.viz.gl.configure_gl` before anything imports
mujoco; workers inherit it through ``MUJOCO_GL``.

Quality: ``quality="full"`` renders what the MJCF asks for (shadows, reflections, 4x MSAA
by default); "fast" turns shadows, reflections and multisampling off; "auto" (default) is
"full" on a GPU and "fast" on a software rasterizer (Mesa llvmpipe), where reflections and
multisampling are most of a frame's cost (docs/engine.md gives it; the reflection of this
scene's seabed does not show in the chase view: the frames are the same pixels without it).
"""

from __future__ import annotations

import logging
import math
import os
import time
from concurrent.futures import Future
from pathlib import Path

import numpy as np

from armftc.viz.gl import RenderingUnavailableError, configure_gl, gl_renderer_name, \
    is_software_renderer, unavailable_reason

__all__ = ["FrameRenderer", "frame_count", "frame_times", "RenderingUnavailableError",
           "QUALITIES"]

_log = logging.getLogger("armftc.viz.rendering")

#: Values of ``FrameRenderer(quality=...)``.
QUALITIES = ("auto", "full", "fast")

_EPS = 1e-9


# ----------------------------------------------------------------------------- frame times
def frame_count(rate: float, duration: float) -> int:
    """Frames at t = j / rate for j = 0, 1, ... with j / rate < duration: ceil(rate * T)."""
    return max(0, int(math.ceil(rate * duration - _EPS)))


def frame_times(rate: float, duration: float, t0: float = 0.0) -> np.ndarray:
    return t0 + np.arange(frame_count(rate, duration)) / rate


# ----------------------------------------------------------------------------- one GL context
class _Canvas:
    """A MuJoCo Renderer of the vehicle's scene and the H.264 settings: renders poses and
    encodes them as one segment. Lives in a worker process, or in the main process."""

    def __init__(self, vehicle, *, width: int, height: int, camera: str, quality: str,
                 rate: float, segment_seconds: float, crf: float, preset: str):
        import copy

        import mujoco
        self._mj = mujoco
        self.vehicle = vehicle
        self.model = copy.copy(vehicle.model)   # our own: offscreen size and samples change
        self.data = mujoco.MjData(self.model)
        self.width, self.height = width, height
        self.camera = camera
        self.quality = quality
        self.rate = rate
        self.encoder_args = dict(gop_seconds=segment_seconds, crf=crf, preset=preset)
        g = self.model.vis.global_
        g.offwidth, g.offheight = max(g.offwidth, width), max(g.offheight, height)
        self._renderer = None
        self.gl_renderer: str | None = None
        self.fast = quality == "fast"
        self._buf = np.empty((height, width, 3), dtype=np.uint8)
        self.render_s = 0.0   # wall seconds spent rendering / encoding in this process
        self.encode_s = 0.0

    def open(self) -> None:
        if self._renderer is not None:
            return
        mj = self._mj
        if self.fast:
            self.model.vis.quality.offsamples = 0
        self._renderer = mj.Renderer(self.model, self.height, self.width)
        self.gl_renderer = gl_renderer_name()
        if self.quality == "auto" and not self.fast and is_software_renderer(self.gl_renderer):
            self.fast = True       # multisampling is set when the context is made: remake it
            self._renderer.close()
            self.model.vis.quality.offsamples = 0
            self._renderer = mj.Renderer(self.model, self.height, self.width)
        flags = self._renderer.scene.flags
        flags[mj.mjtRndFlag.mjRND_SHADOW] = not self.fast
        flags[mj.mjtRndFlag.mjRND_REFLECTION] = not self.fast

    def render(self, position, quat) -> np.ndarray:
        """The image (H, W, 3 uint8; a reused buffer) of the vehicle at ``position`` (3,)
        with orientation ``quat`` [w, x, y, z]."""
        self.open()
        mj = self._mj
        self.vehicle.set_pose(self.data, position, quat)
        mj.mj_kinematics(self.model, self.data)
        mj.mj_comPos(self.model, self.data)      # the chase camera tracks the subtree COM
        mj.mj_camlight(self.model, self.data)
        self._renderer.update_scene(self.data, camera=self.camera)
        return self._renderer.render(out=self._buf)

    def segment(self, poses: np.ndarray) -> list[bytes]:
        """H.264 samples of the frames of ``poses`` (n, 7) [x, y, z, qw, qx, qy, qz]."""
        from armftc.viz.video import H264Encoder

        enc = H264Encoder(self.width, self.height, self.rate, **self.encoder_args)
        out: list[bytes] = []
        clock = time.perf_counter
        for pose in poses:
            c0 = clock()
            img = self.render(pose[:3], pose[3:])
            c1 = clock()
            out += enc.encode(img)
            self.encode_s += clock() - c1
            self.render_s += c1 - c0
        c1 = clock()
        out += enc.flush()
        self.encode_s += clock() - c1
        return out

    def close(self) -> None:
        if self._renderer is not None:
            r, self._renderer = self._renderer, None
            r.close()


class _Workers:
    """Rendering processes, each a fresh interpreter (``python -c``, not multiprocessing:
    that would re-run an unguarded ``__main__`` of the user's script in every worker) with
    its own :class:`_Canvas`, fed one segment at a time through pickles on its stdin and
    stdout. A thread per process waits for the answer, so :meth:`submit` returns a Future
    at once; the workers are in their own session, so a Ctrl-C reaches only the main
    process, which decides what to finish."""

    _MAIN = "from armftc.viz.rendering import _worker_main; _worker_main()"

    def __init__(self, n: int, canvas_args: dict):
        import pickle
        import queue
        import subprocess
        import sys
        from concurrent.futures import ThreadPoolExecutor

        self._pickle = pickle
        env = dict(os.environ)
        env.setdefault("LP_NUM_THREADS", "1")   # llvmpipe: the workers are the parallelism
        self._idle: queue.Queue = queue.Queue()
        self._procs = []
        for _ in range(n):
            proc = subprocess.Popen([sys.executable, "-c", self._MAIN], stdin=subprocess.PIPE,
                                    stdout=subprocess.PIPE, env=env, start_new_session=True)
            pickle.dump(canvas_args, proc.stdin, protocol=pickle.HIGHEST_PROTOCOL)
            proc.stdin.flush()
            self._procs.append(proc)
            self._idle.put(proc)
        self._threads = ThreadPoolExecutor(max_workers=n, thread_name_prefix="armftc-render")

    def _run(self, poses: np.ndarray):
        proc = self._idle.get()
        try:
            self._pickle.dump(poses, proc.stdin, protocol=self._pickle.HIGHEST_PROTOCOL)
            proc.stdin.flush()
            status, payload = self._pickle.load(proc.stdout)
        except (EOFError, OSError, self._pickle.UnpicklingError):
            raise RuntimeError(f"rendering worker {proc.pid} stopped (exit status "
                               f"{proc.poll()}); its error is above") from None
        finally:
            self._idle.put(proc)
        if status != "ok":
            raise RuntimeError(payload)
        return payload

    def submit(self, poses: np.ndarray) -> Future:
        return self._threads.submit(self._run, poses)

    def close(self) -> None:
        self._threads.shutdown(wait=True, cancel_futures=True)
        for proc in self._procs:
            try:
                proc.stdin.close()                # EOF: the worker exits
            except OSError:
                pass
        for proc in self._procs:
            try:
                proc.wait(timeout=10)
            except Exception:  # noqa: BLE001 - a stuck worker is killed
                proc.kill()
                proc.wait()
            proc.stdout.close()


def _worker_main() -> None:
    """A rendering worker (see :class:`_Workers`): read the canvas settings, then render and
    encode each segment of poses that arrives, until end of input."""
    import pickle
    import sys

    proto = os.fdopen(os.dup(1), "wb")   # the protocol; stray prints go to stderr
    os.dup2(2, 1)
    inp = sys.stdin.buffer
    try:
        canvas = _Canvas(**pickle.load(inp))
    except EOFError:
        return
    while True:
        try:
            poses = pickle.load(inp)
        except EOFError:
            break
        try:
            r0, e0 = canvas.render_s, canvas.encode_s
            samples = canvas.segment(poses)
            reply = ("ok", (samples, canvas.render_s - r0, canvas.encode_s - e0,
                            canvas.gl_renderer))
        except Exception as exc:  # noqa: BLE001 - reported to the main process
            first = str(exc).splitlines()[0] if str(exc) else ""
            reply = ("error", f"{type(exc).__name__}: {first}")
        pickle.dump(reply, proto, protocol=pickle.HIGHEST_PROTOCOL)
        proto.flush()
    canvas.close()


# ----------------------------------------------------------------------------- the observer
class FrameRenderer:
    """Observer that renders the chase camera at ``rate`` frames per simulated second into an
    H.264 ``VideoStream`` (entity ``camera/chase``, timeline ``sim_time``) of the recording
    handed to ``on_start``, and optionally an MP4 (see the module docstring).

    Args:
      vehicle: the :class:`~armftc.vehicles.vehicle.Vehicle` to draw (default ``Vehicle.load()``);
        its body needs a free joint or x, y, z slides and a yaw hinge.
      rate: frames per simulated second (> 0).
      width, height: pixels, even (H.264 4:2:0), at most 8192.
      camera: MJCF camera name.
      video_path: if given, also write the stream to this ``.mp4`` (no re-encoding).
      required: True makes a missing GL backend an error (RenderingUnavailableError);
        False (default) logs one warning line and the run carries on without frames.
      log_frames: False keeps the frames out of the recording (e.g. video file only).
      entity: entity path of the stream (default ``camera/chase``).
      quality: "auto", "full" or "fast" (module docstring).
      workers: rendering processes (default: the number of CPU cores, at most 8); 0 renders
        in the main process, after each segment's last control step.
      encoding: an :class:`armftc.viz.video.Encoding` (libx264's crf and preset, the
        segment length, which is also the keyframe interval); default ``Encoding()``.

    After a run: ``frames_rendered``, ``samples`` (the H.264 samples), ``times`` (their
    simulated times) and ``stats`` (wall seconds: ``render`` and ``encode`` summed over the
    workers, ``wait``: how long ``on_end`` waited for them, and ``workers``).

    Raises ValueError for bad arguments (before any file is touched).
    """

    def __init__(self, *, vehicle=None, rate: float = 30.0, width: int = 640,
                 height: int = 480, camera: str = "chase", video_path: str | Path | None = None,
                 required: bool = False, log_frames: bool = True, entity: str | None = None,
                 quality: str = "auto", workers: int | None = None,
                 encoding=None):
        from armftc.viz import video
        if isinstance(rate, bool) or not isinstance(rate, (int, float)) or \
                not math.isfinite(rate) or rate <= 0:
            raise ValueError(f"rate: expected frames per simulated second > 0, got {rate!r}")
        for name, v in (("width", width), ("height", height)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 2 or v % 2:
                raise ValueError(f"{name}: expected an even integer >= 2 (H.264 4:2:0), "
                                 f"got {v!r}")
        if width > 8192 or height > 8192:
            raise ValueError(f"frame size {width}x{height}: expected at most 8192 per side")
        if quality not in QUALITIES:
            raise ValueError(f"quality: expected one of {', '.join(QUALITIES)}, got {quality!r}")
        if workers is None:
            workers = min(8, os.cpu_count() or 1)
        if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 0:
            raise ValueError(f"workers: expected an integer >= 0, got {workers!r}")
        encoding = video.Encoding() if encoding is None else encoding
        if not isinstance(encoding, video.Encoding):
            raise ValueError(f"encoding: expected armftc.viz.video.Encoding, got "
                             f"{type(encoding).__name__}")
        segment_seconds, crf, preset = encoding.segment_seconds, encoding.crf, encoding.preset
        # the encoder checks its own arguments: build one now, so that bad ones fail here
        video.H264Encoder(int(width), int(height), rate, gop_seconds=segment_seconds,
                          crf=crf, preset=preset).flush()
        if video_path is not None:
            video_path = Path(video_path)
            if video_path.suffix.lower() != ".mp4":
                raise ValueError(f"video_path: expected a .mp4 file name, got {str(video_path)!r}")
            if not video_path.parent.is_dir():
                raise ValueError(f"video_path {str(video_path)!r}: folder "
                                 f"{str(video_path.parent)!r} does not exist")
        from armftc.viz.recording import CAMERA

        self.rate = float(rate)
        self.width, self.height = int(width), int(height)
        self.camera = camera
        self.video_path = video_path
        self.required = bool(required)
        self.log_frames = bool(log_frames)
        self.entity = CAMERA if entity is None else entity
        self.quality = quality
        self.workers = int(workers)
        self.segment_frames = max(1, round(segment_seconds * self.rate))
        self.recording = None
        self.frames_rendered = 0
        self.samples: list[bytes] = []
        self.times: list[float] = []
        self.stats: dict = {}
        self.gl_renderer: str | None = None
        self.unavailable_reason: str | None = None
        self._pool: _Workers | None = None
        self._pending: list[tuple[Future, np.ndarray]] = []
        self._poses: list[np.ndarray] = []
        self._canvas: _Canvas | None = None

        backend = configure_gl()  # before this imports mujoco (armftc.viz.gl)
        from armftc.vehicles.vehicle import Vehicle
        self.vehicle = Vehicle.load() if vehicle is None else vehicle
        if not isinstance(self.vehicle, Vehicle):
            raise ValueError(f"vehicle: expected an armftc.Vehicle, got "
                             f"{type(self.vehicle).__name__}")
        m = self.vehicle.model
        if self.vehicle.layout is None:
            raise ValueError(f"{self.vehicle.path}: body {self.vehicle.body!r} needs a free "
                             f"joint, or x, y, z slides and a yaw hinge, to be placed from a pose")
        names = [m.camera(i).name for i in range(m.ncam)]
        if camera not in names:
            raise ValueError(f"{self.vehicle.path}: no camera named {camera!r}; "
                             f"cameras: {names}")
        self._canvas_args = dict(vehicle=self.vehicle, width=self.width, height=self.height,
                                 camera=camera, quality=quality, rate=self.rate,
                                 segment_seconds=segment_seconds, crf=crf, preset=preset)
        if backend is None:
            self._unavailable(unavailable_reason() or "no OpenGL backend works")
            return
        # Find out now whether frames can be made where they will be: a context here, or a
        # probe process like the workers (cached; configure_gl may have probed already).
        if self.workers == 0:
            self._local()
        else:
            from armftc.viz.gl import gl_backend, probe_gl_backend
            err = probe_gl_backend(gl_backend())
            if err is not None:
                self._unavailable(f"{gl_backend()}: {err}")

    # ------------------------------------------------------------------ setup
    def _unavailable(self, reason: str) -> None:
        self.unavailable_reason = reason
        if self.required:
            raise RenderingUnavailableError(f"rendering was required but no OpenGL backend "
                                            f"works ({reason})")
        _log.warning(f"rendering unavailable ({reason}); continuing without frames")

    @property
    def available(self) -> bool:
        return self.unavailable_reason is None

    def _local(self) -> _Canvas | None:
        """The main process's canvas (made on first use); None if GL fails here."""
        if self._canvas is None and self.available:
            canvas = _Canvas(**self._canvas_args)
            try:
                canvas.open()
            except Exception as exc:  # noqa: BLE001 - any GL failure: no frames
                first = str(exc).splitlines()[0] if str(exc) else ""
                self._unavailable(f"{type(exc).__name__}: {first}")
                return None
            self._canvas = canvas
            self.gl_renderer = canvas.gl_renderer
        return self._canvas

    def render(self, position, quat) -> np.ndarray:
        """One chase-camera image (H, W, 3 uint8; a reused buffer) of the vehicle at world
        ``position`` (3,) with orientation ``quat`` [w, x, y, z], rendered here."""
        canvas = self._local()
        if canvas is None:
            raise RenderingUnavailableError(self.unavailable_reason)
        return canvas.render(position, quat)

    # ------------------------------------------------------------------ observer
    def on_start(self, plant, controller, result, recording=None) -> None:
        self.recording = recording
        self.frames_rendered = 0
        self.samples, self.times = [], []
        self.stats = {"render": 0.0, "encode": 0.0, "wait": 0.0, "workers": 0}
        self._poses, self._pending = [], []
        self._t0 = float(plant.t)
        self._n_frames = frame_count(self.rate, float(result.duration))
        self._next = 0
        if not self.available:
            return
        if self.workers > 0 and self._pool is None:
            self._pool = _Workers(self.workers, self._canvas_args)
            self.stats["workers"] = self.workers
        elif self.workers == 0:
            self._local()

    def on_step(self, k: int, plant, result) -> None:
        if not self.available or self._next >= self._n_frames:
            return
        # frames j with t_k <= t0 + j / rate < t_k + row_dt show row k
        j = k - result.offset
        t_end = result.t[j] - self._t0 + result.row_dt
        while self._next < self._n_frames and self._next / self.rate < t_end - _EPS:
            self._poses.append(np.concatenate([result.position[j], result.quat[j]]))
            self.times.append(self._t0 + self._next / self.rate)
            self._next += 1
            if len(self._poses) == self.segment_frames:
                self._submit()
        self._collect(block=False)

    def _submit(self) -> None:
        if not self._poses:
            return
        poses, self._poses = np.array(self._poses), []
        if self._pool is not None:
            self._pending.append((self._pool.submit(poses), poses))
        else:
            canvas = self._local()
            if canvas is None:
                return
            r0, e0 = canvas.render_s, canvas.encode_s
            samples = canvas.segment(poses)
            self._done(samples, canvas.render_s - r0, canvas.encode_s - e0, canvas.gl_renderer)

    def _collect(self, *, block: bool) -> None:
        """Log the finished segments at the head of the queue (all of them if ``block``)."""
        while self._pending and (block or self._pending[0][0].done()):
            fut, poses = self._pending.pop(0)
            try:
                self._done(*fut.result())
            except Exception as exc:  # noqa: BLE001 - a worker failed: GL, or killed
                for f, _ in self._pending:
                    f.cancel()
                self._pending = []
                self.times = self.times[:len(self.samples)]
                first = str(exc).splitlines()[0] if str(exc) else ""
                self._unavailable(f"rendering worker failed: {type(exc).__name__}: {first}")
                return

    def _done(self, samples: list[bytes], render_s: float, encode_s: float,
              gl_name: str | None) -> None:
        a = len(self.samples)
        self.samples += samples
        self.frames_rendered = len(self.samples)
        self.stats["render"] += render_s
        self.stats["encode"] += encode_s
        self.gl_renderer = gl_name
        if self.log_frames:
            from armftc.viz.video import log_video_stream
            log_video_stream(self.recording, self.entity, self.times[a:a + len(samples)],
                             samples)

    def on_end(self, result, error) -> None:
        try:
            if self.available:
                c0 = time.perf_counter()
                self._submit()
                self._collect(block=True)
                self.stats["wait"] = time.perf_counter() - c0
                if self.log_frames and self.recording is not None:
                    self.recording.flush()
                if self.video_path is not None and self.samples:
                    from armftc.viz.video import write_mp4
                    write_mp4(self.video_path, self.samples, self.rate, self.width, self.height)
        finally:
            self.close()

    def close(self) -> None:
        """Stop the workers and release the GL context (remade by the next run)."""
        if self._pool is not None:
            pool, self._pool = self._pool, None
            pool.close()
        if self._canvas is not None:
            c, self._canvas = self._canvas, None
            c.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
