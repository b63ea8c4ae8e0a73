"""The engine's vehicles as rows of four tables instead of bundles of numba arrays (the
lockstep engine's N vehicles, and the one vehicle of ``simulate``'s compiled loop).

A :data:`~armftc.engine.layout.Vehicle` bundle is a tree of named tuples holding 63 arrays
and 21 numbers. Fetched from a numba typed List, every array in it is reference-counted
on the way in and out (126 atomic operations on 63 separately allocated headers) and the
whole tree is copied: about 2-4 us a vehicle and a control period, a third of what a
period of the 6-DOF plant costs, and with N vehicles in turn each header is a cache miss.

:func:`pack` writes a bundle as one row of each of four tables: the arrays' data addresses
``P`` (int64), their shapes and strides ``S`` (int64, two slots an array), the integers
and flags ``I`` (int64) and the floats ``F``; :func:`vehicle` rebuilds the same bundle in a
kernel from row i, each array a view of the same memory made with ``numba.carray``
(unmanaged: no reference count). The arrays themselves stay where they are: the caller
keeps the bundles alive as long as the tables are used, and reads its results from them
as before. The kernels that take the rebuilt bundle are those the bundle always met, so
a vehicle flies exactly the same numbers.

The order of the leaves is the order of the named tuples' fields, depth first
(:func:`leaves`); :func:`vehicle` spells it out, and ``tests/test_vector.py`` holds the two
to each other leaf by leaf.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from armftc.engine.layout import (Effects, LawArgs, Mujoco, MjWorkspace, Outputs, PlantArgs,
                                  Signals, Simplified, Span, ThrusterArrays, Vehicle)

#: arrays, integers (and flags) and floats of one bundle
N_ARRAYS, N_INTS, N_FLOATS = 63, 16, 5

_inline = nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")


@intrinsic
def _voidptr(typingctx, addr):
    """The int64 ``addr`` as a void pointer (for numba.carray)."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)
    return types.voidptr(types.int64), codegen


def leaves(bundle) -> list:
    """The bundle's leaves (arrays and numbers), depth first in field order."""
    out = []

    def walk(x):
        if isinstance(x, tuple):
            for e in x:
                walk(e)
        else:
            out.append(x)
    walk(bundle)
    return out


def tables(n: int) -> tuple:
    """Empty tables (P, S, I, F) for ``n`` vehicles."""
    return (np.zeros((n, N_ARRAYS), dtype=np.int64),
            np.zeros((n, 2 * N_ARRAYS), dtype=np.int64),
            np.zeros((n, N_INTS), dtype=np.int64), np.zeros((n, N_FLOATS)))


def pack(bundle, tabs: tuple, i: int) -> None:
    """Write ``bundle`` (a Vehicle) as row i of ``tabs`` (:func:`tables`). Raises
    ValueError for a bundle of another make: an array not C-contiguous (but the strided
    MuJoCo warning counters), of another dtype or number of dimensions."""
    xs = leaves(bundle)
    counts = _counts(xs)
    if counts != (N_ARRAYS, N_INTS, N_FLOATS):
        raise ValueError(f"vehicle bundle: {counts[0]} arrays, {counts[1]} integers and "
                         f"{counts[2]} floats, expected {N_ARRAYS}, {N_INTS} and {N_FLOATS}")
    _write(xs, tabs, i, 0, 0, 0)


def pack_ends(span, out, tabs: tuple, i: int) -> None:
    """Rewrite only the Span and the Outputs of row i, the first and the last parts of a
    Vehicle bundle, leaving the rest as :func:`pack` wrote it: what changes from one span
    of control steps to the next (which steps, the rows, the statistics) at a fraction of
    the cost of packing all 63 arrays again."""
    _write(leaves(span), tabs, i, 0, 0, 0)
    xs = leaves(out)
    a, n, f = _counts(xs)
    _write(xs, tabs, i, N_ARRAYS - a, N_INTS - n, N_FLOATS - f)


def _kind(x) -> int:
    """0 for an array, 1 for an integer (or flag), 2 for a float."""
    if isinstance(x, np.ndarray):
        return 0
    return 2 if isinstance(x, (float, np.floating)) else 1


def _counts(xs) -> tuple:
    kinds = [_kind(x) for x in xs]
    return kinds.count(0), kinds.count(1), kinds.count(2)


def _write(xs, tabs, i, a0, n0, f0) -> None:
    """The leaves ``xs`` into row i, the arrays from slot a0, the integers from n0, the
    floats from f0, each array checked against the slot's dtype and dimensions."""
    P, S, I, F = tabs
    a, n, f = a0, n0, f0
    for x in xs:
        kind = _kind(x)
        if kind == 1:
            I[i, n] = int(x)
            n += 1
            continue
        if kind == 2:
            F[i, f] = x
            f += 1
            continue
        want = _ARRAYS[a]
        if (x.dtype, x.ndim) != want:
            raise ValueError(f"vehicle bundle: array {a} is {x.dtype} {x.ndim}-D, expected "
                             f"{want[0]} {want[1]}-D")
        if x.ndim == 2:
            if not x.flags.c_contiguous:
                raise ValueError(f"vehicle bundle: array {a} is not contiguous")
            shape = x.shape
        else:
            step = x.strides[0] // x.itemsize if x.shape[0] > 1 else 1
            if step != 1 and (a != _WARNING or step < 1 or x.strides[0] % x.itemsize):
                raise ValueError(f"vehicle bundle: array {a} is not contiguous")
            shape = (x.shape[0], step)
        P[i, a] = x.ctypes.data
        S[i, 2 * a], S[i, 2 * a + 1] = shape
        a += 1


_F, _I = np.dtype(np.float64), np.dtype(np.int64)
#: (dtype, ndim) of each array, in leaf order
_ARRAYS = ([(_I, 1)] + [(_F, 1)] * 7 + [(_F, 2)] * 3 + [(np.dtype(np.int32), 1), (_F, 1)]
           + [(_F, 2)] * 9 + [(_F, 1), (_F, 2)] + [(_F, 1), (_F, 2), (_F, 2), (_F, 1)]
           + [(_F, 1), (_I, 1), (_F, 1), (_F, 2), (_F, 2), (_F, 1), (_F, 1), (_F, 2)]
           + [(_F, 1)] * 2 + [(_F, 2), (_F, 2), (_F, 1), (_F, 2), (_F, 2)]
           + [(_F, 1)] * 8 + [(_I, 1)] + [(_F, 1)] * 3 + [(_I, 1)]
           + [(_F, 1), (_F, 2), (_F, 2)] + [(_I, 1), (_F, 2)]
           + [(_F, 1)] * 2)
_WARNING = 11
assert len(_ARRAYS) == N_ARRAYS


@_inline
def _f1(p, s, j):
    return nb.carray(_voidptr(p[j]), s[2 * j], np.float64)


@_inline
def _f2(p, s, j):
    return nb.carray(_voidptr(p[j]), (s[2 * j], s[2 * j + 1]), np.float64)


@_inline
def _i1(p, s, j):
    return nb.carray(_voidptr(p[j]), s[2 * j], np.int64)


@_inline
def _strided_i4(p, s, j):
    # MuJoCo's warning counters: one int32 every s[2j + 1] of them (mjWarningStat)
    n, step = s[2 * j], s[2 * j + 1]
    return nb.carray(_voidptr(p[j]), (n - 1) * step + 1, np.int32)[::step]


@_inline
def vehicle(tabs, i):
    """Row i of ``tabs`` as the Vehicle bundle :func:`pack` wrote (module docstring)."""
    P, S, I, F = tabs
    p, s, n, f = P[i], S[i], I[i], F[i]
    span = Span(n[0], n[1], n[2], n[3], f[0], f[1], n[4], f[2], _i1(p, s, 0))
    simplified = Simplified(_f1(p, s, 1), _f1(p, s, 2), _f1(p, s, 3))
    ws = MjWorkspace(_f2(p, s, 13), _f2(p, s, 14), _f2(p, s, 15), _f2(p, s, 16),
                     _f2(p, s, 17), _f2(p, s, 18), _f2(p, s, 19), _f2(p, s, 20),
                     _f2(p, s, 21), _f1(p, s, 22), _f2(p, s, 23))
    mj = Mujoco(n[6], n[7], n[8], n[9], _f1(p, s, 4), _f1(p, s, 5), _f1(p, s, 6),
                _f1(p, s, 7), _f2(p, s, 8), _f2(p, s, 9), _f2(p, s, 10),
                _strided_i4(p, s, 11), _f1(p, s, 12), ws,
                (_f1(p, s, 24), _f2(p, s, 25), _f2(p, s, 26), _f1(p, s, 27)))
    th = ThrusterArrays(_f1(p, s, 30), _f2(p, s, 31), _f2(p, s, 32), _f1(p, s, 33),
                        _f1(p, s, 34), _f2(p, s, 35), _f1(p, s, 36), _f1(p, s, 37),
                        _f2(p, s, 38), _f2(p, s, 39), _f1(p, s, 40), _f2(p, s, 41),
                        _f2(p, s, 42))
    fx = Effects(_f1(p, s, 28), _i1(p, s, 29), n[10] != 0, th, _f1(p, s, 43),
                 _f1(p, s, 44), _f1(p, s, 45), _f1(p, s, 46), _f1(p, s, 47))
    plant = PlantArgs(n[5], simplified, mj, fx, _f1(p, s, 48))
    la = LawArgs(_f1(p, s, 49), _f1(p, s, 50), _i1(p, s, 51), n[11])
    sig = Signals(n[12], _f1(p, s, 52), n[13], _f1(p, s, 53), n[14] != 0, _f1(p, s, 54),
                  _i1(p, s, 55), _f1(p, s, 56), _f2(p, s, 57), _f2(p, s, 58))
    out = Outputs(_i1(p, s, 59), f[3], f[4], _f2(p, s, 60), n[15], _f1(p, s, 61),
                  _f1(p, s, 62))
    return Vehicle(span, plant, la, sig, out)
