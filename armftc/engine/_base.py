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
_TWO_PI = 2.0 * math.pi

mj_step1 = _capi.mj_step1
mj_step2 = _capi.mj_step2
mj_fwdActuation = _capi.mj_fwdActuation
mj_jac = _capi.mj_jac
mj_jacDot = _capi.mj_jacDot
mj_fullM = _capi.mj_fullM
mju_cholFactor = _capi.mju_cholFactor
mju_cholSolve = _capi.mju_cholSolve
