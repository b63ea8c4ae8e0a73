"""What every kernel module shares: numba's decorator as the engine uses it (cached on disk,
no GIL, numpy's error model) and MuJoCo's C API functions bound by name."""

from __future__ import annotations

import math

import numba as nb

from armftc.engine import _capi

_jit = nb.njit(cache=True, nogil=True, error_model="numpy")
#: the same, inlined into its callers by numba (a hot kernel that takes whole bundles: passed
#: to a function, each of their arrays is copied field by field and reference-counted)
_inline = nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
#: the same without numba's reference counting (NRT): for the per-step kernels whose arrays
#: all live in memory that Python owns for the call (the packed tables of
#: armftc.engine.packed, MuJoCo's data, a plant's arrays) and that allocate nothing (numba
#: refuses to compile an allocation without NRT). With it, every view a kernel takes
#: (``xmat[body]``, ``six[5]``, ``cs[4:36]``) calls NRT_incref and NRT_decref, even on
#: the packed arrays' null meminfo: over a thousand such calls in the loop's code, a third
#: of a batch's time.
_jit_norc = nb.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
#: _jit_norc for kernels that take a function (a law) as an argument: not cached on disk
#: (numba's cache cannot key on a function type)
_njit_norc = nb.njit(nogil=True, error_model="numpy", _nrt=False)
_TWO_PI = 2.0 * math.pi

mj_step1 = _capi.mj_step1
mj_step2 = _capi.mj_step2
mj_fwdActuation = _capi.mj_fwdActuation
mj_jac = _capi.mj_jac
mj_jacDot = _capi.mj_jacDot
mj_fullM = _capi.mj_fullM
mju_cholFactor = _capi.mju_cholFactor
mju_cholSolve = _capi.mju_cholSolve
