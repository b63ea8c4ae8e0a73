"""Rerun's web viewer on a ``.rrd`` file, in headless Chromium: serve, open, wait, screenshot.

Used by ``docs/viewer_screenshot.py`` (docs/images/rerun_viewer.png) and by
``tests/test_web_viewer.py`` (the viewer shows a recording's views)::

    with serve_web("run.rrd") as url, open_viewer(url) as page:
        shot = wait_until_loaded(page)          # RGB array of the settled viewer
        page.screenshot(path="shot.png")

Needs the ``rerun`` CLI of rerun-sdk, playwright's Python package (``pip install
playwright``) and a Chromium (Debian: ``apt-get install chromium``), found as
``$ARMFTC_CHROMIUM``, else ``chromium`` on the PATH, else ``/usr/bin/chromium``. Playwright
drives that Chromium: no browser is downloaded (do not run ``playwright install``). WebGL and
WebGPU run on the CPU (SwiftShader), so no GPU or display is needed. The servers bind to
127.0.0.1 only, on free ports, and are stopped when the ``with`` block ends.
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse
import urllib.request
from pathlib import Path

import numpy as np

__all__ = ["CHROMIUM_ARGS", "find_chromium", "missing", "serve_web", "open_viewer",
           "viewer_state", "viewer_report", "cursor_at", "wait_until_loaded", "screenshot_array"]

HOST = "127.0.0.1"
DEFAULT_CHROMIUM = "/usr/bin/chromium"
# Software WebGL/WebGPU (SwiftShader through ANGLE), no sandbox (containers, root), and none
# of Chromium's own network traffic (updates, sync, first-run pages).
CHROMIUM_ARGS = ("--no-sandbox", "--disable-gpu", "--use-gl=angle", "--use-angle=swiftshader",
                 "--enable-unsafe-swiftshader", "--disable-dev-shm-usage",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run", "--disable-default-apps")


def find_chromium() -> str | None:
    """The Chromium to drive: ``$ARMFTC_CHROMIUM`` (a path or a command name; None when it
    names nothing runnable), else ``chromium`` / ``chromium-browser`` on the PATH, else
    /usr/bin/chromium when it exists."""
    env = os.environ.get("ARMFTC_CHROMIUM")
    if env:
        return shutil.which(env)
    for name in ("chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    return DEFAULT_CHROMIUM if shutil.which(DEFAULT_CHROMIUM) else None


def missing() -> str | None:
    """Why the web viewer cannot be driven here (a sentence), or None when it can."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright's Python package is not installed (pip install playwright)"
    if find_chromium() is None:
        where = os.environ.get("ARMFTC_CHROMIUM")
        return (f"ARMFTC_CHROMIUM={where!r} is not an executable" if where else
                "no Chromium found (chromium on the PATH or /usr/bin/chromium; Debian: "
                "apt-get install chromium; or set ARMFTC_CHROMIUM)")
    try:
        import rerun_cli  # noqa: F401  (the rerun binary of rerun-sdk)
    except ImportError:
        return "rerun-sdk's rerun CLI (rerun_cli) is not installed"
    return None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind((HOST, 0))
        return s.getsockname()[1]


def _answers(url: str) -> bool:
    try:
        with urllib.request.urlopen(url, timeout=2) as r:
            return r.status == 200
    except OSError:
        return False


def _stop(proc: subprocess.Popen) -> None:
    """Stop ``proc`` and what it started (its own process group, from start_new_session)."""
    if proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
    with contextlib.suppress(ProcessLookupError):  # the rerun binary under python -m rerun_cli
        os.killpg(proc.pid, signal.SIGKILL)


@contextlib.contextmanager
def serve_web(rrd: str | Path, *, timeout: float = 60.0, theme: str = "dark"):
    """Serve ``rrd`` with Rerun's web viewer (``rerun --serve-web``: the viewer over HTTP and
    the file through a gRPC proxy, both on 127.0.0.1 and free ports); yields the URL that
    opens the viewer on it. The server is stopped when the block ends."""
    rrd = Path(rrd)
    if not rrd.is_file():
        raise FileNotFoundError(f"recording not found: {rrd}")
    with tempfile.TemporaryFile("w+") as log:
        proc = None
        for _ in range(3):  # a port taken between picking and binding: try others
            grpc_port, web_port = _free_port(), _free_port()
            proc = subprocess.Popen(
                [sys.executable, "-m", "rerun_cli", "--serve-web", "--bind", HOST,
                 "--port", str(grpc_port), "--web-viewer-port", str(web_port), str(rrd)],
                stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                start_new_session=True, env={**os.environ, "RUST_LOG": "warn"})
            deadline = time.monotonic() + timeout
            while (proc.poll() is None and time.monotonic() < deadline
                   and not _answers(f"http://{HOST}:{web_port}/")):
                time.sleep(0.2)
            if proc.poll() is None and _answers(f"http://{HOST}:{web_port}/"):
                break
            _stop(proc)
            proc = None
            if time.monotonic() >= deadline:
                break
        try:
            if proc is None:
                log.seek(0)
                raise RuntimeError(f"rerun --serve-web {rrd} did not start:\n{log.read()[-2000:]}")
            source = f"rerun+http://{HOST}:{grpc_port}/proxy"
            query = urllib.parse.urlencode({"url": source, "theme": theme, "persist": "0",
                                            "hide_welcome_screen": ""})
            yield f"http://{HOST}:{web_port}/?{query}"
        finally:
            if proc is not None:
                _stop(proc)


@contextlib.contextmanager
def open_viewer(url: str, *, width: int = 1600, height: int = 1000,
                chromium: str | None = None, timeout: float = 60.0):
    """Headless Chromium (``chromium`` or :func:`find_chromium`) at ``width`` x ``height`` CSS
    pixels on ``url``; yields the playwright page. The browser is closed when the block ends."""
    from playwright.sync_api import sync_playwright

    exe = chromium or find_chromium()
    if exe is None:
        raise RuntimeError(missing() or "no Chromium found")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, args=list(CHROMIUM_ARGS),
                                    headless=True, timeout=timeout * 1000)
        try:
            page = browser.new_page(viewport={"width": width, "height": height},
                                    device_scale_factor=1, color_scheme="dark")
            # the viewer's page may reach out (its examples' catalog, analytics): only what
            # the local servers answer is fetched
            page.route("**/*", lambda route: route.continue_()
                       if urllib.parse.urlsplit(route.request.url).hostname in (HOST, "localhost")
                       or route.request.url.startswith("data:") else route.abort())
            page.goto(url, wait_until="domcontentloaded", timeout=timeout * 1000)
            yield page
        finally:
            browser.close()


_STATE_JS = """() => {
  const shown = (id) => document.getElementById(id)?.classList.contains('visible') ?? false;
  const h = window._handle;
  return {
    started: h !== undefined,
    panicked: h !== undefined && h.has_panicked(),
    error: shown('center_text') ? document.getElementById('center_text').innerText : null,
    loading_screen: shown('loading_screen'),
    loading_status: document.getElementById('loading_status')?.textContent ?? '',
    canvas: shown('the_canvas_id'),
  };
}"""


def viewer_state(page) -> dict:
    """What the viewer's page shows: ``started`` (the app runs), ``panicked``, ``error`` (the
    text of the page's error or crash message, else None), ``loading_screen`` (the HTML
    loading screen is up), ``loading_status`` (its text) and ``canvas`` (the app's canvas is
    shown)."""
    return page.evaluate(_STATE_JS)


def _fields(data: bytes) -> list[tuple[int, int | bytes]]:
    """The (field number, value) pairs of one protobuf message: varints as ints,
    length-delimited values as bytes (fixed-width ones as bytes too)."""
    out, i = [], 0

    def varint():
        nonlocal i
        value = shift = 0
        while True:
            byte = data[i]
            i += 1
            value |= (byte & 0x7F) << shift
            shift += 7
            if byte < 0x80:
                return value

    while i < len(data):
        key = varint()
        number, wire = key >> 3, key & 7
        if wire == 0:
            value = varint()
        elif wire == 2:
            n = varint()
            value, i = data[i:i + n], i + n
        elif wire in (1, 5):
            n = 8 if wire == 1 else 4
            value, i = data[i:i + n], i + n
        else:
            raise ValueError(f"protobuf wire type {wire} (field {number}) is not handled")
        out.append((number, value))
    return out


def _get(message: bytes, number: int, default=None):
    return next((v for f, v in _fields(message) if f == number), default)


def _all(message: bytes, number: int) -> list:
    return [v for f, v in _fields(message) if f == number]


def _text(value) -> str:
    return value.decode() if isinstance(value, bytes) else ""


def viewer_report(page) -> dict:
    """What the viewer itself says it shows (its Viewer Control state, as ``rerun.Viewer.
    get_state`` reports it from a native viewer), decoded from the page's
    ``_handle.viewer_state()``: ``{"version": str, "active_recording": store id or None,
    "recordings": {store id: {"timelines": {name: (start, end)}, "cursor": (timeline, time)
    or None}}, "views": [{"class", "name", "origin", "visible"}]}``, times in the timeline's
    unit (ns for a duration timeline). {} before the viewer runs.

    The field numbers are those rerun 0.46 sends (its viewer_control GetStateResponse; only
    the fields named above are read). Another Rerun may number them differently: then the
    report comes back without views or recordings."""
    raw = page.evaluate("() => window._handle ? Array.from(window._handle.viewer_state()) : null")
    if raw is None:
        return {}
    state = bytes(raw)
    recordings = {}
    for rec in _all(state, 3):
        timelines = {}
        for tl in _all(rec, 2):
            span = _get(tl, 3, b"")
            timelines[_text(_get(_get(tl, 1, b""), 1))] = (_get(span, 1, 0), _get(span, 2, 0))
        cursor = _get(rec, 3)
        recordings[_text(_get(rec, 1))] = {
            "timelines": timelines,
            "cursor": None if cursor is None else (_text(_get(_get(cursor, 1, b""), 1)),
                                                   _get(_get(cursor, 3, b""), 1, 0))}
    views = [{"class": _text(_get(v, 2)), "name": _text(_get(v, 3)),
              "origin": _text(_get(v, 4)), "visible": bool(_get(v, 5, 0))}
             for v in _all(state, 5)]
    return {"version": _text(_get(state, 6)), "active_recording": _text(_get(state, 2)) or None,
            "recordings": recordings, "views": views}


def cursor_at(t: int, timeline: str = "sim_time", store: str | None = None):
    """A ``ready`` for :func:`wait_until_loaded`: the viewer shows ``store`` (default: its
    active recording) with the time cursor on ``timeline`` at ``t`` (ns for a duration
    timeline), e.g. the recording's last time: everything up to there has arrived."""
    def ready(shot, report) -> bool:
        rec = report.get("recordings", {}).get(store or report.get("active_recording"))
        return rec is not None and rec["cursor"] == (timeline, t)
    return ready


def screenshot_array(page, *, timeout: float = 120.0) -> np.ndarray:
    """The page as an (height, width, 3) uint8 RGB array. ``timeout`` (s): Chromium's
    software WebGL can take longer than Playwright's default 30 s for one screenshot of
    the viewer on a busy 2-core machine (seen beside a mutation run)."""
    from PIL import Image

    shot = page.screenshot(timeout=timeout * 1000)
    return np.asarray(Image.open(io.BytesIO(shot)).convert("RGB"))


def wait_until_loaded(page, *, timeout: float = 180.0, interval: float = 2.0,
                      settled: int = 3, ready=None) -> np.ndarray:
    """Wait until the viewer runs and its picture has settled: ``settled`` screenshots in a
    row, ``interval`` seconds apart, identical (the viewer repaints while data streams in and
    while video decodes; idle, it stops) and, when given, ``ready(rgb, report)`` true of the
    last screenshot and :func:`viewer_report`. Returns that last screenshot (RGB array).
    Raises RuntimeError when the page shows an error or the viewer crashed, TimeoutError
    after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout

    def check(state):
        if state["error"] or state["panicked"]:
            raise RuntimeError(f"the web viewer failed: {state['error'] or 'it crashed'}")

    state = viewer_state(page)
    while not (state["started"] and state["canvas"]):
        check(state)
        if time.monotonic() > deadline:
            raise TimeoutError(f"the web viewer did not start in {timeout:.0f} s: {state}")
        time.sleep(0.5)
        state = viewer_state(page)
    last, same = None, 0
    while True:
        shot = screenshot_array(page)
        check(viewer_state(page))
        same = same + 1 if last is not None and np.array_equal(shot, last) else 1
        last = shot
        if same >= settled and (ready is None or ready(shot, viewer_report(page))):
            return shot
        if time.monotonic() > deadline:
            why = ("did not settle" if same < settled else
                   f"settled, but not as asked: {viewer_report(page)}")
            raise TimeoutError(f"the web viewer's picture {why} in {timeout:.0f} s")
        time.sleep(interval)
