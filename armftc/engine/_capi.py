"""MuJoCo's C functions that the compiled kernels call, loaded from the library that the
``mujoco`` Python package ships (the same one its bindings use, so a model or data made in
Python is the struct these functions take: ``MjModel._address``, ``MjData._address``).

Only functions with plain pointer and number arguments are bound; the kernels call them
directly, without the GIL.
"""

from __future__ import annotations

import ctypes
import glob
import os

import llvmlite.binding as llvm
import mujoco
import numba
from numba import types

__all__ = ["library_path", "SUPPORTED_MUJOCO", "check_mujoco", "mj_step1", "mj_step2", "mj_jac", "mj_jacDot", "mj_fullM",
           "mju_cholFactor", "mju_cholSolve", "mj_fwdActuation"]


def library_path() -> str:
    """Path of the MuJoCo shared library inside the installed ``mujoco`` package."""
    here = os.path.dirname(mujoco.__file__)
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco*.dll"):
        found = sorted(glob.glob(os.path.join(here, pattern)))
        if found:
            return found[0]
    raise ImportError(f"no MuJoCo shared library next to {mujoco.__file__}")


#: The MuJoCo releases armftc's engine is tested on (pyproject.toml declares the same range):
#: the kernels call MuJoCo's C functions by symbol, with the argument lists of these releases,
#: so another release may change a signature under them.
SUPPORTED_MUJOCO = ((4, 0), (4, 2))          # >= 4.0, < 4.2
SUPPORTED_TEXT = "mujoco>=4.0,<4.2"

#: every function bound below
_FUNCTIONS = ("mj_step1", "mj_step2", "mj_fwdActuation", "mj_jac", "mj_jacDot", "mj_fullM",
              "mju_cholFactor", "mju_cholSolve")


def _release(version: str) -> tuple[int, int]:
    parts = []
    for piece in str(version).split(".")[:2]:
        digits = "".join(ch for ch in piece if ch.isdigit()) or "0"
        parts.append(int(digits))
    return tuple(parts + [0] * (2 - len(parts)))


def check_mujoco(version: str, lib) -> None:
    """One line, as an ImportError, when ``lib`` (the MuJoCo shared library, a ctypes CDLL)
    lacks a function the kernels call; a RuntimeWarning when ``version`` is outside the
    tested range (the symbols are there, but an argument list may have changed)."""
    missing = [name for name in _FUNCTIONS if not hasattr(lib, name)]
    if missing:
        raise ImportError(
            f"armftc's engine cannot bind {', '.join(missing)} in the installed mujoco "
            f"{version}; armftc supports {SUPPORTED_TEXT}: pip install '{SUPPORTED_TEXT}'")
    lo, hi = SUPPORTED_MUJOCO
    if not lo <= _release(version) < hi:
        import warnings
        warnings.warn(f"armftc is tested with {SUPPORTED_TEXT}, the installed mujoco is "
                      f"{version}: the engine binds MuJoCo's C functions by name and may "
                      f"compute wrong results if their arguments changed", RuntimeWarning,
                      stacklevel=2)


check_mujoco(mujoco.__version__, ctypes.CDLL(library_path()))

if numba.config.DISABLE_JIT:
    # NUMBA_DISABLE_JIT=1 (debugging, coverage, mutation testing): the kernels run as
    # Python, and these are ctypes functions taking the same integer addresses
    _lib = ctypes.CDLL(library_path())
    _p = ctypes.c_void_p
    _i, _d, _void = ctypes.c_int, ctypes.c_double, None

    def _bind(name, restype, *argtypes):
        fn = getattr(_lib, name)
        fn.argtypes, fn.restype = list(argtypes), restype
        return fn
else:
    # Loaded into LLVM's symbol table and declared by name (not by address), so that the
    # kernels that call them can be cached on disk and reloaded in another process.
    llvm.load_library_permanently(library_path())
    _p = types.intp             # pointers as integers: the same C ABI on the 64-bit platforms
    _i, _d, _void = types.int32, types.float64, types.void

    def _bind(name, restype, *argtypes):
        return types.ExternalFunction(name, restype(*argtypes))


mj_step1 = _bind("mj_step1", _void, _p, _p)
mj_step2 = _bind("mj_step2", _void, _p, _p)
#: mj_fwdActuation(m, d): actuator forces (qfrc_actuator) from the actuator states
mj_fwdActuation = _bind("mj_fwdActuation", _void, _p, _p)
#: mj_jac(m, d, jacp, jacr, point[3], body)
mj_jac = _bind("mj_jac", _void, _p, _p, _p, _p, _p, _i)
mj_jacDot = _bind("mj_jacDot", _void, _p, _p, _p, _p, _p, _i)
#: mj_fullM(m, d, dst)  (MuJoCo >= 3.4 reads the inertia from d)
mj_fullM = _bind("mj_fullM", _void, _p, _p, _p)
mju_cholFactor = _bind("mju_cholFactor", _i, _p, _i, _d)
mju_cholSolve = _bind("mju_cholSolve", _void, _p, _p, _p, _i)
