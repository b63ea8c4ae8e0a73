"""The paper's regression matrix (Wu 2022, section 4, eq. 43) read from its printed text.

The nonzero entries are kept below nearly verbatim and evaluated by a tiny interpreter, so the
tests have a Z that shares no code with ``armftc.model.regressor``: `test_regressor_columns.py`
holds the library to it entry by entry, and the controller tests use it for their expected
values.
"""

from __future__ import annotations

import re

import numpy as np

# The paper's nonzero entries (x4 = psi, x5 = u, x6 = v, x7 = w, x8 = r;
# [eta_dot_i + s_i] is eta_dot_r, [eta_ddot_i + s_dot_i] is eta_ddot_r).
PAPER_ENTRIES = """
z1,1 = [eta_ddot_1 + s_dot_1] cos^2 x4; z1,2 = [eta_ddot_1 + s_dot_1] sin^2 x4;
z1,3 = [eta_ddot_2 + s_dot_2] cos x4 sin x4; z1,4 = [eta_dot_1 + s_1] x6 cos x4 sin x4;
z1,5 = [eta_dot_1 + s_1] x8 cos x4 sin x4; z1,6 = [eta_dot_1 + s_1] cos^2 x4;
z1,7 = [eta_dot_1 + s_1] sin^2 x4; z1,8 = [eta_dot_2 + s_2] x8 cos^2 x4;
z1,9 = [eta_dot_2 + s_2] x8 sin^2 x4; z1,10 = [eta_dot_2 + s_2] cos x4 sin x4;
z1,11 = x5 |x5| cos x4; z1,12 = x6 |x6| sin x4;
z2,13 = [eta_ddot_1 + s_dot_1] cos x4 sin x4; z2,14 = [eta_ddot_2 + s_dot_2] cos^2 x4;
z2,15 = [eta_ddot_2 + s_dot_2] sin^2 x4; z2,16 = [eta_dot_1 + s_1] x8 cos^2 x4;
z2,17 = [eta_dot_1 + s_1] x8 sin^2 x4; z2,18 = [eta_dot_1 + s_1] cos x4 sin x4;
z2,19 = [eta_dot_2 + s_2] x8 cos x4 sin x4; z2,20 = [eta_dot_2 + s_2] cos^2 x4;
z2,21 = [eta_dot_2 + s_2] sin^2 x4; z2,22 = x5 |x5| sin x4; z2,23 = x6 |x6| cos x4;
z3,24 = [eta_ddot_3 + s_dot_3]; z3,25 = [eta_dot_3 + s_3]; z3,26 = x7 |x5|;
z4,27 = [eta_ddot_4 + s_dot_4]; z4,28 = [eta_dot_1 + s_1] x6 cos x4;
z4,29 = [eta_dot_2 + s_2] x6 sin x4; z4,30 = [eta_dot_4 + s_4] x5; z4,31 = [eta_dot_4 + s_4];
z4,32 = x8 |x8|; every other entry is 0.
"""

_TOKEN = re.compile(r"""\s*(?:
      \[eta_ddot_(?P<a>\d)\ \+\ s_dot_(?P<a2>\d)\]    # eta_ddot_r component
    | \[eta_dot_(?P<v>\d)\ \+\ s_(?P<v2>\d)\]          # eta_dot_r component
    | (?P<f2>cos|sin)\^2\ x4                          # squared trig of psi
    | (?P<f1>cos|sin)\ x4                             # trig of psi
    | \|x(?P<absx>\d)\|                               # |x_k|
    | x(?P<x>\d)                                      # x_k
    )""", re.VERBOSE)


def _parse_entries(text):
    """{(row, col): [factor tokens]} from the paper's text (1-based row and column)."""
    body, tail = text.strip().split("every other entry is 0.")
    assert tail.strip() == ""
    entries = {}
    for item in body.split(";"):
        if not item.strip():
            continue
        lhs, rhs = item.split("=")
        m = re.fullmatch(r"\s*z(\d),(\d+)\s*", lhs)
        key = (int(m.group(1)), int(m.group(2)))
        assert key not in entries
        pos, factors = 0, []
        rhs = rhs.rstrip()
        while pos < len(rhs):
            t = _TOKEN.match(rhs, pos)
            assert t is not None and t.end() > pos, f"cannot read {rhs[pos:]!r} in {item!r}"
            if t.group("a"):
                assert t.group("a") == t.group("a2")
            if t.group("v"):
                assert t.group("v") == t.group("v2")
            factors.append({k: val for k, val in t.groupdict().items() if val})
            pos = t.end()
        entries[key] = factors
    return entries


def evaluate(factors, psi, q, v, a):
    """Product of the factors; x4 = psi, x5..x8 = q[..., 0..3]."""
    x = {4: psi, 5: q[..., 0], 6: q[..., 1], 7: q[..., 2], 8: q[..., 3]}
    trig = {"cos": np.cos, "sin": np.sin}
    out = np.ones(np.shape(psi))
    for f in factors:
        if "a" in f:
            out = out * a[..., int(f["a"]) - 1]
        elif "v" in f:
            out = out * v[..., int(f["v"]) - 1]
        elif "f2" in f:
            out = out * trig[f["f2"]](psi) ** 2
        elif "f1" in f:
            out = out * trig[f["f1"]](psi)
        elif "absx" in f:
            out = out * np.abs(x[int(f["absx"])])
        else:
            out = out * x[int(f["x"])]
    return out


PAPER = _parse_entries(PAPER_ENTRIES)


def paper_Z(psi, q, v, a) -> np.ndarray:
    """Z (..., 4, 32) at yaw psi, body velocity q, eta_dot_r = v and eta_ddot_r = a."""
    psi = np.asarray(psi, dtype=float)
    q, v, a = (np.asarray(x, dtype=float) for x in (q, v, a))
    shape = np.broadcast_shapes(psi.shape, q.shape[:-1], v.shape[:-1], a.shape[:-1])
    Z = np.zeros(shape + (4, 32))
    for (row, col), factors in PAPER.items():
        Z[..., row - 1, col - 1] = evaluate(factors, psi, q, v, a)
    return Z
