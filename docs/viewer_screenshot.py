"""Regenerate docs/images/rerun_viewer.png: a 12 s helix run in Rerun's web viewer, in
headless Chromium, with no display and no GPU (tools/web_viewer.py).

    python docs/viewer_screenshot.py [--out PATH]

Needs what the recording needs (MuJoCo with Mesa EGL/OSMesa for the chase camera), playwright's
Python package (pip install playwright) and a Chromium (Debian: apt-get install chromium; or
ARMFTC_CHROMIUM=/path/to/chromium). Nothing is downloaded; the viewer's servers bind to
127.0.0.1 only. Takes one to three minutes on a CPU.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))

import web_viewer  # noqa: E402

from armftc.viz.recording import TIMELINE, read_recording  # noqa: E402

SIZE = (1600, 1000)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "images" / "rerun_viewer.png",
                        help="where the PNG goes (default: %(default)s)")
    args = parser.parse_args(argv)
    why = web_viewer.missing()
    if why:
        print(f"viewer_screenshot: {why}", file=sys.stderr)
        return 2
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory() as tmp:
        rrd = Path(tmp) / "demo.rrd"
        subprocess.run([sys.executable, str(ROOT / "scenarios" / "helix.py"), "--plant", "mujoco",
                        "--controller", "known", "--duration", "12", "--save", rrd.name,
                        "--quiet", "--width", "480", "--height", "360"],
                       cwd=tmp, check=True, stdout=subprocess.DEVNULL)
        content = read_recording(rrd)
        end_ns = round(max(max(e["times"], default=0.0) for e in content.values()) * 1e9)
        recorded = time.monotonic()
        with web_viewer.serve_web(rrd) as url, \
                web_viewer.open_viewer(url, width=SIZE[0], height=SIZE[1]) as page:
            # settled, with everything arrived: the time cursor on the recording's last time
            web_viewer.wait_until_loaded(page, timeout=300,
                                         ready=web_viewer.cursor_at(end_ns, TIMELINE))
            args.out.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(args.out))
    print(f"wrote {args.out} ({SIZE[0]}x{SIZE[1]}; recording {recorded - t0:.0f} s, "
          f"viewer {time.monotonic() - recorded:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
