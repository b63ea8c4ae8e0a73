"""Cost of recording and rendering a run: a 10 s helix on the numpy plant (1 ms steps).

    python benchmarks/bench_logging.py [--duration 10] [--controller armftc] [--width 640 ...]

Prints one table: wall time without observers, with the Rerun logger (per decimation), and
with the chase-camera renderer at 30 frames per simulated second (with and without shadows),
as ms per 1000 logged rows, ms per frame and the .rrd size. Timing lives here, never in tests.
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
        rows.append(("no observers", base, None, None, None))
        for dec in (1, 10):
            best, size = float("inf"), 0
            for i in range(args.repeat):
                path = Path(tmp) / f"log{dec}_{i}.rrd"
                rec = open_recording(path, blueprint=make_blueprint(has_phi=True))
                wall, _ = _run(args, [RerunLogger(rec, decimation=dec)])
                rec.disconnect()
                best, size = min(best, wall), path.stat().st_size
            logged = -(-n_rows // dec)
            rows.append((f"rerun logger, decimation {dec}", best,
                         1000 * (best - base) / logged * 1000, None, size))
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
                wall, _ = _run(args, [RerunLogger(rec), fr])
                gl_name = fr.gl_renderer
                rec.disconnect()
                log_wall = rows[1][1]
                rows.append((f"logger + {args.rate:g} fps {args.width}x{args.height}, "
                             f"{'shadows' if shadows else 'no shadows'}", wall, None,
                             1000 * (wall - log_wall) / max(fr.frames_rendered, 1),
                             path.stat().st_size))

    print(f"{args.duration:g} s simulated, dt = 1 ms ({n_rows} rows), controller "
          f"{args.controller}, GL backend {BACKEND} ({gl_name})")
    head = f"{'case':<44} {'wall [s]':>9} {'overhead ms/1000 rows':>22} {'ms/frame':>9} {'rrd [MB]':>9}"
    print(head)
    print("-" * len(head))
    for name, wall, per_rows, per_frame, size in rows:
        f = lambda v, spec: "-" if v is None else format(v, spec)  # noqa: E731
        print(f"{name:<44} {wall:>9.3f} {f(per_rows, '.1f'):>22} {f(per_frame, '.1f'):>9} "
              f"{f(None if size is None else size / 1e6, '.2f'):>9}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
