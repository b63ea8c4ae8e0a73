"""Cost of recording and rendering a run: a 10 s helix on the numpy plant (1 ms steps).

    python benchmarks/bench_logging.py [--duration 10] [--controller armftc] [--width 640 ...]

Prints one table: wall time without observers, with the Rerun logger (decimation 1 and 10),
and with the chase-camera renderer at 30 frames per simulated second (quality "full" and
"fast", in the main process and in worker processes); the time spent inside the observer's
calls, per 1000 control rows or per frame (in the main process: rendering, H.264 encoding
and logging; with workers: mostly waiting for them at the end), the rendering and encoding
seconds per frame summed over the processes, and the .rrd size. Timing lives here, never
in tests.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

from armftc.viz.gl import configure_gl

BACKEND = configure_gl()  # before mujoco is imported (see armftc.viz.gl)

import armftc  # noqa: E402
from armftc.controllers import make_controller  # noqa: E402
from armftc.viz.recording import RerunLogger, make_blueprint, open_recording  # noqa: E402
from armftc.viz.rendering import FrameRenderer  # noqa: E402


class _Timed:
    """Wraps an observer and adds up the wall time spent in its three calls (robust
    against other load on the machine, unlike a difference of two whole-run times)."""

    def __init__(self, obs):
        self.obs, self.seconds = obs, 0.0

    def on_start(self, *a):
        t = time.perf_counter()
        self.obs.on_start(*a)
        self.seconds += time.perf_counter() - t

    def on_step(self, *a):
        t = time.perf_counter()
        self.obs.on_step(*a)
        self.seconds += time.perf_counter() - t

    def on_end(self, *a):
        t = time.perf_counter()
        self.obs.on_end(*a)
        self.seconds += time.perf_counter() - t


def _run(args, observers=(), recording=None):
    plant = armftc.SimplifiedPlant(dt=1e-3)
    ctl = make_controller(args.controller)
    t = time.perf_counter()
    result = armftc.simulate(plant, ctl, armftc.Helix(), args.duration,
                             disturbance=armftc.PaperDisturbance(), observers=list(observers),
                             recording=recording)
    return time.perf_counter() - t, result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds")
    ap.add_argument("--controller", default="armftc")
    ap.add_argument("--rate", type=float, default=30.0, help="frames per simulated second")
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--repeat", type=int, default=3, help="best of N for the non-render runs")
    ap.add_argument("--no-render", action="store_true")
    args = ap.parse_args(argv)

    rows = []
    gl_name = None
    with tempfile.TemporaryDirectory() as tmp:
        base = min(_run(args)[0] for _ in range(args.repeat))
        n_rows = int(round(args.duration / 1e-3))
        rows.append(("no observers", base, None, None, None, None, None))
        for dec in (1, 10):
            best, size = float("inf"), 0
            for i in range(args.repeat):
                path = Path(tmp) / f"log{dec}_{i}.rrd"
                rec = open_recording(path, blueprint=make_blueprint(
                    telemetry=["s", "phi_hat", "integral"]))
                timed = _Timed(RerunLogger(decimation=dec))
                wall, _ = _run(args, [timed], rec)
                rec.disconnect()
                if timed.seconds < best:
                    best, best_wall, size = timed.seconds, wall, path.stat().st_size
            rows.append((f"rerun logger, decimation {dec}", best_wall, best,
                         1000 * best / n_rows * 1000, None, None, size))
        if not args.no_render:
            if BACKEND is None:
                print("rendering skipped: no OpenGL backend works", file=sys.stderr)
            workers = min(8, os.cpu_count() or 1)
            for quality, n in (("full", 0), ("fast", 0), ("fast", workers)):
                if BACKEND is None:
                    break
                path = Path(tmp) / f"render{quality}{n}.rrd"
                rec = open_recording(path, blueprint=make_blueprint(has_video=True))
                fr = FrameRenderer(rate=args.rate, width=args.width, height=args.height,
                                   quality=quality, workers=n)
                timed = _Timed(fr)
                wall, _ = _run(args, [RerunLogger(), timed], rec)
                gl_name = fr.gl_renderer
                rec.disconnect()
                frames = max(fr.frames_rendered, 1)
                rows.append((f"logger + {args.rate:g} fps {args.width}x{args.height}, {quality}, "
                             f"{n or 'no'} workers", wall, timed.seconds, None,
                             1000 * timed.seconds / frames,
                             (1000 * fr.stats["render"] / frames,
                              1000 * fr.stats["encode"] / frames), path.stat().st_size))

    print(f"{args.duration:g} s simulated, dt = 1 ms ({n_rows} rows), controller "
          f"{args.controller}, GL backend {BACKEND} ({gl_name})")
    head = (f"{'case':<48} {'wall [s]':>9} {'in observer [s]':>16} "
            f"{'ms per 1000 rows':>17} {'ms/frame':>9} {'render+encode ms/frame':>23} "
            f"{'rrd [MB]':>9}")
    print(head)
    print("-" * len(head))
    for name, wall, inside, per_rows, per_frame, work, size in rows:
        f = lambda v, spec: "-" if v is None else format(v, spec)  # noqa: E731
        w = "-" if work is None else f"{work[0]:.1f} + {work[1]:.1f}"
        print(f"{name:<48} {wall:>9.3f} {f(inside, '.3f'):>16} {f(per_rows, '.1f'):>17} "
              f"{f(per_frame, '.1f'):>9} {w:>23} "
              f"{f(None if size is None else size / 1e6, '.2f'):>9}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
