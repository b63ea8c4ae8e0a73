"""Cost of recording and rendering a run: a 10 s helix on the numpy plant (1 ms steps).

    python benchmarks/bench_logging.py [--duration 10] [--controller armftc] [--width 640 ...]

Prints one table: wall time without observers, with the Rerun logger (decimation 1 and 10),
and with the chase-camera renderer at 30 frames per simulated second (with and without
shadows); the time spent inside the observer's calls, per 1000 control rows or per frame
(render + JPEG + send); and the .rrd size. Timing lives here, never in tests.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from armftc.rendering import configure_gl

BACKEND = configure_gl()  # before mujoco is imported (see armftc.rendering)

import armftc  # noqa: E402
from armftc.controllers import make_controller  # noqa: E402
from armftc.recording import RerunLogger, make_blueprint, open_recording  # noqa: E402
from armftc.rendering import FrameRenderer  # noqa: E402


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


def _run(args, observers=()):
    plant = armftc.SimplifiedPlant(dt=1e-3)
    ctl = make_controller(args.controller)
    t = time.perf_counter()
    result = armftc.simulate(plant, ctl, armftc.Helix(), args.duration,
                             disturbance=armftc.PaperDisturbance(), observers=list(observers))
    return time.perf_counter() - t, result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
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
        rows.append(("no observers", base, None, None, None, None))
        for dec in (1, 10):
            best, size = float("inf"), 0
            for i in range(args.repeat):
                path = Path(tmp) / f"log{dec}_{i}.rrd"
                rec = open_recording(path, blueprint=make_blueprint(has_phi=True))
                timed = _Timed(RerunLogger(rec, decimation=dec))
                wall, _ = _run(args, [timed])
                rec.disconnect()
                if timed.seconds < best:
                    best, best_wall, size = timed.seconds, wall, path.stat().st_size
            rows.append((f"rerun logger, decimation {dec}", best_wall, best,
                         1000 * best / n_rows * 1000, None, size))
        if not args.no_render:
            if BACKEND is None:
                print("rendering skipped: no OpenGL backend works", file=sys.stderr)
            for shadows in (True, False):
                if BACKEND is None:
                    break
                path = Path(tmp) / f"render{shadows}.rrd"
                rec = open_recording(path, blueprint=make_blueprint(has_video=True))
                fr = FrameRenderer(rec, rate=args.rate, width=args.width, height=args.height,
                                   shadows=shadows)
                timed = _Timed(fr)
                wall, _ = _run(args, [RerunLogger(rec), timed])
                gl_name = fr.gl_renderer
                rec.disconnect()
                rows.append((f"logger + {args.rate:g} fps {args.width}x{args.height}, "
                             f"{'shadows' if shadows else 'no shadows'}", wall, timed.seconds, None,
                             1000 * timed.seconds / max(fr.frames_rendered, 1),
                             path.stat().st_size))

    print(f"{args.duration:g} s simulated, dt = 1 ms ({n_rows} rows), controller "
          f"{args.controller}, GL backend {BACKEND} ({gl_name})")
    head = (f"{'case':<44} {'wall [s]':>9} {'in observer [s]':>16} "
            f"{'ms per 1000 control rows':>25} {'ms/frame':>9} {'rrd [MB]':>9}")
    print(head)
    print("-" * len(head))
    for name, wall, inside, per_rows, per_frame, size in rows:
        f = lambda v, spec: "-" if v is None else format(v, spec)  # noqa: E731
        print(f"{name:<44} {wall:>9.3f} {f(inside, '.3f'):>16} {f(per_rows, '.1f'):>25} "
              f"{f(per_frame, '.1f'):>9} "
              f"{f(None if size is None else size / 1e6, '.2f'):>9}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
