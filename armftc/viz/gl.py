"""MuJoCo's OpenGL backend for headless rendering: which one, decided before mujoco loads.

MuJoCo picks its backend from ``MUJOCO_GL`` when ``mujoco`` is first
imported, and PyOpenGL binds its platform (EGL or OSMesa) the first time an EGL/OSMesa
context module loads; after that a process cannot switch. Measured with mujoco 4.0.1 and
Mesa (CPU, llvmpipe): EGL and OSMesa both work headless; with EGL broken
(``__EGL_VENDOR_LIBRARY_FILENAMES=/nonexistent``) creating the EGL context raises
ImportError, and importing ``mujoco.osmesa`` afterwards in the same process fails
(PyOpenGL is already on its EGL platform). So the fallback is decided *before* mujoco is
imported, by probing each backend in a short subprocess:

    from armftc.viz.gl import configure_gl
    configure_gl()          # first, before importing mujoco or armftc.plants.mujoco
    import armftc, ...      # then everything else

``configure_gl`` respects a ``MUJOCO_GL`` the user set. Called late (mujoco already imported
without an explicit ``MUJOCO_GL``, so bound to GLFW, which needs a display), it rebinds
MuJoCo's context class to the probed backend as long as PyOpenGL has not been imported yet.
"""

from __future__ import annotations

import os
import subprocess
import sys

__all__ = ["configure_gl", "probe_gl_backend", "gl_backend", "unavailable_reason",
           "gl_renderer_name", "is_software_renderer", "RenderingUnavailableError",
           "HEADLESS_BACKENDS"]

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


_probed: dict[str, str | None] = {}   # backend -> None (works) or the error, per process


def probe_gl_backend(backend: str, *, timeout: float = 60.0) -> str | None:
    """Try ``backend`` in a fresh subprocess; None if it works, else the last error line.
    The answer is cached for the process."""
    if backend not in _probed:
        _probed[backend] = _probe(backend, timeout)
    return _probed[backend]


def _probe(backend: str, timeout: float) -> str | None:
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


def gl_renderer_name() -> str | None:
    """GL_RENDERER of the current context (mujoco.Renderer leaves its context current)."""
    try:
        from OpenGL import GL
        name = GL.glGetString(GL.GL_RENDERER)
    except Exception:  # noqa: BLE001 - only informative
        return None
    return name.decode(errors="replace") if isinstance(name, bytes) else None




def unavailable_reason() -> str | None:
    """Why :func:`configure_gl` found no backend (None if one works or it was not called)."""
    return _reason


def is_software_renderer(name: str | None) -> bool:
    """True for Mesa's CPU rasterizers (llvmpipe, softpipe, swrast), by GL_RENDERER."""
    return any(k in (name or "").lower() for k in ("llvmpipe", "softpipe", "swrast"))
