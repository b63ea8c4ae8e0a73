"""Thrust allocation (armftc.engine.allocation) on the BlueROV2 Heavy (8 thrusters, 4 and 6
controlled axes) and on random geometries, against independent computations written here:

* the maximal scale s of a wrench, by enumerating the bases of the LP max s s.t. B u = s w,
  lo <= u <= hi (an optimal vertex has n + 1 - m thrusters at a bound; the other m - 1 and s
  solve an m x m system), and by scipy's linprog where scipy is importable;
* the minimum-norm thrust, by enumerating the 3^n patterns (each thruster at lo, at hi or
  free): the optimum is clip(B^T lam), whose free part is the minimum-norm solution of
  B_F u_F = c - B_S u_S, so it is the smallest-norm feasible candidate;
* the capacities of the BlueROV2 Heavy, derived by hand from its geometry.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from armftc.engine.allocation import (Allocation, achieved, allocate, build_allocation,
                                      capacity, work_size)

# ----------------------------------------------------------------------------- geometry
R2 = math.sqrt(2.0)
POS = np.array([[0.156, -0.111, -0.095], [0.156, 0.111, -0.095], [-0.156, -0.111, -0.095],
                [-0.156, 0.111, -0.095], [0.12, -0.218, -0.01], [0.12, 0.218, -0.01],
                [-0.12, -0.218, -0.01], [-0.12, 0.218, -0.01]])
DIR = np.array([[1, 1, 0], [1, -1, 0], [-1, 1, 0], [-1, -1, 0],
                [0, 0, 1], [0, 0, -1], [0, 0, -1], [0, 0, 1]], dtype=float)
DIR[:4] /= R2
B6 = np.vstack([DIR.T, np.cross(POS, DIR).T])          # columns [d_i; r_i x d_i]
B4 = np.ascontiguousarray(B6[[0, 1, 2, 5]])             # [X, Y, Z, N]
LO, HI = -40.2, 51.5
RANGE2 = 2 * HI - 2 * LO                                # two thrusters' full swings: 183.4


@pytest.fixture(scope="module")
def a4() -> Allocation:
    return build_allocation(B4, LO, HI)


@pytest.fixture(scope="module")
def a6() -> Allocation:
    return build_allocation(B6, LO, HI)


def run(alloc: Allocation, w, work=None):
    """(u, s, diagnostics) of the kernel for w."""
    u = np.full(alloc.n, np.nan)
    work = alloc.new_work() if work is None else work
    s = allocate(alloc.B, alloc.lo, alloc.hi, alloc.normals, alloc.offsets,
                 np.asarray(w, dtype=float), u, work)
    return u, s, work[-3:].copy()


def assert_in_box(alloc, u):
    assert np.all(u >= alloc.lo) and np.all(u <= alloc.hi), u


def assert_reproduces(alloc, u, c, rel=1e-9):
    err = np.max(np.abs(alloc.B @ u - c))
    assert err <= rel * max(1.0, np.max(np.abs(c))), (err, c)


# ----------------------------------------------------------------------------- references
def lp_max_scale(B, lo, hi, w):
    """max s s.t. B u = s w, lo <= u <= hi, by enumeration of the LP's bases: m - 1 free
    thrusters and s basic, every other thruster at lo or hi."""
    m, n = B.shape
    lo = np.broadcast_to(lo, (n,))
    hi = np.broadcast_to(hi, (n,))
    best = 0.0
    for free in itertools.combinations(range(n), m - 1):
        fixed = [i for i in range(n) if i not in free]
        M = np.column_stack([B[:, list(free)], -w])
        if np.linalg.svd(M, compute_uv=False)[-1] < 1e-12 * np.linalg.norm(M):
            continue
        corners = np.array(list(itertools.product(*[(lo[i], hi[i]) for i in fixed]))).T
        sol = np.linalg.solve(M, -B[:, fixed] @ corners)       # (m, 2^(n-m+1))
        uf, s = sol[:-1], sol[-1]
        fl, fh = lo[list(free)][:, None], hi[list(free)][:, None]
        ok = np.all((uf >= fl - 1e-9) & (uf <= fh + 1e-9), axis=0) & (s >= 0.0)
        if np.any(ok):
            best = max(best, float(np.max(s[ok])))
    return best


class MinNorm:
    """Minimum-norm thrust for B u = c in the box, by enumeration of the 3^n patterns
    (0: at lo, 1: free, 2: at hi); the pseudo-inverses of the masked B are computed once."""

    def __init__(self, B, lo, hi):
        m, n = B.shape
        self.B = B
        self.lo, self.hi = np.broadcast_to(lo, (n,)), np.broadcast_to(hi, (n,))
        pat = np.array(list(itertools.product(range(3), repeat=n)))
        self.fix = np.where(pat == 0, self.lo, np.where(pat == 2, self.hi, 0.0))
        masked = B[None, :, :] * (pat == 1)[:, None, :]
        self.P = np.linalg.pinv(masked, rcond=1e-10)          # (3^n, n, m)

    def __call__(self, c):
        rhs = c - self.fix @ self.B.T
        u = self.fix + np.einsum("pnm,pm->pn", self.P, rhs)
        tol = 1e-9 * (1.0 + np.max(np.abs(c)))
        ok = (np.max(np.abs(u @ self.B.T - c), axis=1) <= tol) \
            & np.all(u >= self.lo - 1e-9, axis=1) & np.all(u <= self.hi + 1e-9, axis=1)
        assert np.any(ok), "no feasible pattern: c is not attainable"
        cand = u[ok]
        return cand[np.argmin(np.sum(cand * cand, axis=1))]


@pytest.fixture(scope="module")
def minnorm4():
    return MinNorm(B4, LO, HI)


@pytest.fixture(scope="module")
def minnorm6():
    return MinNorm(B6, LO, HI)


# ----------------------------------------------------------------------------- the geometry
def test_bluerov_columns_are_the_hand_values():
    """Column 1: d = (1, 1, 0)/sqrt2 at r = (0.156, -0.111, -0.095): r x d =
    (-r_z d_y, r_z d_x, r_x d_y - r_y d_x) = (0.095, -0.095, 0.267)/sqrt2. Column 5:
    d = e_z at r = (0.12, -0.218, -0.01): r x d = (r_y, -r_x, 0) = (-0.218, -0.12, 0)."""
    np.testing.assert_allclose(B6[:, 0], np.array([1, 1, 0, 0.095, -0.095, 0.267]) / R2,
                               atol=1e-15)
    np.testing.assert_allclose(B6[:, 4], [0, 0, 1, -0.218, -0.12, 0], atol=1e-15)
    # yaw arms of the horizontal thrusters: +-0.267/sqrt2 with signs (+, -, -, +)
    np.testing.assert_allclose(B4[3, :4], np.array([1, -1, -1, 1]) * 0.267 / R2, atol=1e-15)
    np.testing.assert_allclose(B4[3, 4:], 0.0, atol=1e-15)


def test_facets_are_the_zonotope(a4, a6):
    """Unit normals, each orthogonal to >= m - 1 columns; every box vertex maps inside every
    half-space and each half-space is touched by a vertex (h is the support function)."""
    for a, count in ((a4, 14), (a6, 24)):
        # m = 4: the four verticals are one generator direction e_z (2 facets) times the
        # 3-D zonotope of 4 horizontal generators in general position (2 C(4,2) = 12);
        # m = 6: horizontal and vertical generators span complementary 3-D subspaces,
        # 12 + 12 facets
        assert a.normals.shape == (count, a.m)
        np.testing.assert_allclose(np.linalg.norm(a.normals, axis=1), 1.0, atol=1e-12)
        p = a.normals @ a.B
        assert np.all(np.sum(np.abs(p) < 1e-9, axis=1) >= a.m - 1)
        verts = np.array(list(itertools.product((LO, HI), repeat=a.n)))
        vals = a.normals @ (a.B @ verts.T)                # (F, 256)
        assert np.all(vals <= a.offsets[:, None] + 1e-9)
        np.testing.assert_allclose(vals.max(axis=1), a.offsets, rtol=1e-12)
        assert np.all(a.offsets > 0)
        assert a.work_size == work_size(a.m, a.n)


# ----------------------------------------------------------------------------- attainable
@pytest.mark.parametrize("m", [4, 6])
def test_attainable_wrenches_are_reproduced_with_minimum_norm(m, a4, a6):
    a = a4 if m == 4 else a6
    rng = np.random.default_rng(10 + m)
    work = a.new_work()
    for _ in range(500):
        u0 = rng.uniform(LO, HI, a.n)
        w = a.B @ u0
        u, s, diag = run(a, w, work)
        assert s == 1.0
        assert diag[2] == 1.0 and diag[0] <= 10
        assert_in_box(a, u)
        assert_reproduces(a, u, w)
        assert np.linalg.norm(u) <= np.linalg.norm(u0) + 1e-9


@pytest.mark.parametrize("m", [4, 6])
def test_attainable_thrust_is_the_enumerated_minimum_norm(m, a4, a6, minnorm4, minnorm6):
    a, ref = (a4, minnorm4) if m == 4 else (a6, minnorm6)
    rng = np.random.default_rng(20 + m)
    clipped = 0
    for _ in range(60):
        # corners-heavy draws, so that the minimum-norm thrust often saturates
        u0 = np.where(rng.random(a.n) < 0.5, rng.uniform(LO, HI, a.n),
                      rng.choice([LO, HI], a.n))
        w = a.B @ u0
        u, s, _ = run(a, w)
        best = ref(w)
        np.testing.assert_allclose(u, best, atol=1e-7)
        clipped += np.any((u <= LO + 1e-12) | (u >= HI - 1e-12))
    assert clipped >= 10                                    # the box was active


@pytest.mark.parametrize("m", [4, 6])
def test_inside_box_pseudo_inverse_is_returned(m, a4, a6):
    a = a4 if m == 4 else a6
    pinv = np.linalg.pinv(a.B)
    rng = np.random.default_rng(30 + m)
    seen = 0
    for _ in range(300):
        w = a.B @ rng.uniform(LO, HI, a.n) * 0.5
        up = pinv @ w
        if np.all(up > LO) and np.all(up < HI):
            u, s, diag = run(a, w)
            assert s == 1.0
            np.testing.assert_allclose(u, up, rtol=0, atol=1e-9)
            assert diag[0] == 0                             # no active-set step
            seen += 1
    assert seen >= 50


@pytest.mark.parametrize("m", [4, 6])
def test_attainable_wrenches_on_faces_of_the_zonotope(m, a4, a6, minnorm4, minnorm6):
    """B v at the 256 box vertices and B u with most thrusters of u at a bound: attainable,
    on (or next to) low-dimensional faces of W, where the dual is flat (a semismooth Newton
    method on it stalled there). Reproduced to 1e-9 with s = 1 up to the 1e-12 shrink."""
    a, ref = (a4, minnorm4) if m == 4 else (a6, minnorm6)
    rng = np.random.default_rng(70 + m)
    verts = np.array(list(itertools.product((LO, HI), repeat=a.n)))
    u0s = rng.uniform(LO, HI, (400, a.n))
    u0s = np.where(rng.random(u0s.shape) < 0.8, rng.choice([LO, HI], u0s.shape), u0s)
    work = a.new_work()
    on_boundary = 0
    for j, u0 in enumerate(np.vstack([verts, u0s])):
        w = a.B @ u0
        u, s, diag = run(a, w, work)
        assert diag[2] == 1.0
        assert 1.0 - 1e-11 <= s <= 1.0
        assert_in_box(a, u)
        assert_reproduces(a, u, w)
        assert np.linalg.norm(u) <= np.linalg.norm(u0) + 1e-9
        on_boundary += s < 1.0
        if j % 8 == 0:
            np.testing.assert_allclose(u, ref(s * w), atol=1e-7)
    assert on_boundary >= 100


# ----------------------------------------------------------------------------- saturation
def _directions(rng, m, count):
    d = rng.normal(size=(count, m))
    d[: 2 * m] = np.vstack([np.eye(m), -np.eye(m)])        # the axes too
    return d / np.linalg.norm(d, axis=1)[:, None]


@pytest.mark.parametrize("m", [4, 6])
def test_saturated_scale_is_maximal(m, a4, a6):
    a = a4 if m == 4 else a6
    rng = np.random.default_rng(40 + m)
    work = a.new_work()
    below = 0
    for d in _directions(rng, m, 80):
        w = d * 10.0 ** rng.uniform(-1.0, 4.0)
        u, s, diag = run(a, w, work)
        assert diag[2] == 1.0
        assert_in_box(a, u)
        assert_reproduces(a, u, s * w)
        smax = lp_max_scale(a.B, LO, HI, w)
        assert 0.0 < s <= 1.0
        assert abs(s - min(1.0, smax)) <= 1e-7 * max(1.0, s)
        below += s < 1.0
    assert below >= 20


@pytest.mark.parametrize("m", [4, 6])
def test_saturated_scale_matches_linprog(m, a4, a6):
    linprog = pytest.importorskip("scipy.optimize").linprog
    a = a4 if m == 4 else a6
    rng = np.random.default_rng(50 + m)
    for d in _directions(rng, m, 100):
        w = d * 1e4                                           # far outside
        u, s, _ = run(a, w)
        # variables (u, s): max s  s.t.  B u - s w = 0,  lo <= u <= hi,  s >= 0
        res = linprog(np.r_[np.zeros(a.n), -1.0], A_eq=np.column_stack([a.B, -w]),
                      b_eq=np.zeros(m), bounds=[(LO, HI)] * a.n + [(0, None)],
                      method="highs")
        assert res.status == 0
        assert s < 1.0
        assert abs(s - res.x[-1]) <= 1e-7 * s
        assert_in_box(a, u)
        assert_reproduces(a, u, s * w)


@pytest.mark.parametrize("m", [4, 6])
def test_saturated_thrust_is_the_minimum_norm_at_the_boundary(m, a4, a6, minnorm4, minnorm6):
    a, ref = (a4, minnorm4) if m == 4 else (a6, minnorm6)
    rng = np.random.default_rng(60 + m)
    for d in _directions(rng, m, 25):
        w = d * 5e3
        u, s, _ = run(a, w)
        np.testing.assert_allclose(u, ref(s * w), atol=1e-6)


# ----------------------------------------------------------------------------- capacities
def test_capacity_of_the_bluerov_heavy_by_hand(a4, a6):
    """By hand. Horizontals: X = (u1+u2-u3-u4)/sqrt2, Y = (u1-u2+u3-u4)/sqrt2,
    N = 0.267 (u1-u2-u3+u4)/sqrt2, nothing in Z; in 6 DOF also K = 0.095 Y_h, M = -0.095 X_h.
    Verticals (a, b, c, d = u5..u8): Z = a-b-c+d, K = 0.218 (c+d-a-b), M = 0.12 (b+d-a-c),
    nothing in X, Y, N.

    * pure X: Y = N = 0 force u1 = u2, u3 = u4, so X = sqrt2 (u1 - u3) and the best is
      u1 - u3 = +-(hi - lo): a_X = RANGE2/sqrt2 (hi - lo symmetric, so both signs); in 6 DOF
      the pitch -0.095 X (<= 12.3) is cancelled by the verticals (a = c, b = d, Z = K = 0,
      M = 0.24 (b - a) up to 22), so the same. Y likewise (u1 = u3, u2 = u4; roll by a = b,
      c = d, K up to 40).
    * pure N: X = Y = 0 force u1 = u4, u2 = u3: N = 0.267 sqrt2 (u1 - u2), a_N =
      0.267 RANGE2/sqrt2 (the horizontals' K, M are then 0).
    * pure Z: in 4 DOF the verticals are free of the other axes: a = d = hi, b = c = lo,
      a_Z = RANGE2; in 6 DOF K = M = 0 force a = d, b = c, the same.
    * pure K (6 DOF): X = Y = N = 0 leave only u1 = u2 = u3 = u4 (no wrench); Z = M = 0 force
      a = b, c = d: K = 0.436 (c - a), a_K = 0.218 RANGE2. Pure M: a = c, b = d: M =
      0.24 (b - a), a_M = 0.12 RANGE2."""
    ax = RANGE2 / R2
    an = 0.267 * RANGE2 / R2
    np.testing.assert_allclose(capacity(a4), [ax, ax, RANGE2, an], rtol=1e-12)
    np.testing.assert_allclose(capacity(a6), [ax, ax, RANGE2, 0.218 * RANGE2,
                                              0.12 * RANGE2, an], rtol=1e-12)
    # the extreme thrusts of the derivation achieve the capacities exactly
    hl = [HI, HI, LO, LO, 0, 0, 0, 0]
    np.testing.assert_allclose(achieved(a4, hl), [ax, 0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(achieved(a4, [HI, LO, HI, LO, 0, 0, 0, 0]), [0, ax, 0, 0],
                               atol=1e-12)
    np.testing.assert_allclose(achieved(a4, [HI, LO, LO, HI, 0, 0, 0, 0]), [0, 0, 0, an],
                               atol=1e-12)
    np.testing.assert_allclose(achieved(a6, [0, 0, 0, 0, HI, LO, LO, HI]),
                               [0, 0, RANGE2, 0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(achieved(a6, [0, 0, 0, 0, LO, LO, HI, HI]),
                               [0, 0, 0, 0.218 * RANGE2, 0, 0], atol=1e-12)
    np.testing.assert_allclose(achieved(a6, [0, 0, 0, 0, LO, HI, LO, HI]),
                               [0, 0, 0, 0, 0.12 * RANGE2, 0], atol=1e-12)
    # pure X in 6 DOF: the verticals' pitch 0.24 (b - a) cancels -0.095 X
    b_minus_a = 0.095 * ax / 0.24
    ux = np.array([HI, HI, LO, LO, 0, b_minus_a, 0, b_minus_a])
    np.testing.assert_allclose(achieved(a6, ux), [ax, 0, 0, 0, 0, 0], atol=1e-12)


@pytest.mark.parametrize("m", [4, 6])
def test_capacity_is_the_allocators_boundary(m, a4, a6):
    a = a4 if m == 4 else a6
    cap = capacity(a)
    for k in range(m):
        for sign in (1.0, -1.0):
            e = np.zeros(m)
            e[k] = sign
            u, s, _ = run(a, 0.999 * cap[k] * e)
            assert s == 1.0
            assert_reproduces(a, u, 0.999 * cap[k] * e)
            u, s, _ = run(a, 2.0 * cap[k] * e)
            ray = lp_max_scale(a.B, LO, HI, e)
            assert abs(s * 2.0 * cap[k] - min(ray, 2.0 * cap[k])) <= 1e-7 * cap[k]
            u, s, _ = run(a, cap[k] * e)                     # on the boundary or inside
            assert 1.0 - 1e-11 <= s <= 1.0
            assert_reproduces(a, u, cap[k] * e)
        # the symmetric capacity is the shorter of the two rays
        rays = [lp_max_scale(a.B, LO, HI, sg * np.eye(m)[k]) for sg in (1, -1)]
        assert cap[k] == pytest.approx(min(rays), rel=1e-9)


# ----------------------------------------------------------------------------- other geometry
@pytest.mark.parametrize("m,n,seed", [(3, 6, 1), (4, 7, 2), (2, 5, 3), (1, 3, 4)])
def test_random_geometry_with_per_thruster_limits(m, n, seed):
    rng = np.random.default_rng(seed)
    B = rng.normal(size=(m, n))
    lo = -rng.uniform(5, 60, n)
    hi = rng.uniform(5, 60, n)
    a = build_allocation(B, lo, hi)
    ref = MinNorm(B, lo, hi)
    for _ in range(40):
        u0 = rng.uniform(lo, hi)
        u, s, _ = run(a, B @ u0)
        assert s == 1.0
        assert np.all(u >= lo) and np.all(u <= hi)
        assert_reproduces(a, u, B @ u0)
        np.testing.assert_allclose(u, ref(B @ u0), atol=1e-7)
        w = rng.normal(size=m) * 1e3
        u, s, _ = run(a, w)
        assert np.all(u >= lo) and np.all(u <= hi)
        assert_reproduces(a, u, s * w)
        assert abs(s - min(1.0, lp_max_scale(B, lo, hi, w))) <= 1e-7
        np.testing.assert_allclose(u, ref(s * w), atol=1e-6)


def test_one_axis_by_hand():
    """B = [1, 2], box [-1, 1]: capacity 3; w = 1.5 gives u = lam (1, 2) with 5 lam = 1.5;
    w = 2.5 clips thruster 2 at 1, u1 = 0.5; w = 10 saturates at s = 0.3."""
    a = build_allocation([[1.0, 2.0]], -1.0, 1.0)
    np.testing.assert_allclose(capacity(a), [3.0])
    u, s, _ = run(a, [1.5])
    assert s == 1.0
    np.testing.assert_allclose(u, [0.3, 0.6], atol=1e-12)
    u, s, _ = run(a, [2.5])
    np.testing.assert_allclose(u, [0.5, 1.0], atol=1e-12)
    u, s, _ = run(a, [-10.0])
    assert s == pytest.approx(0.3, rel=1e-11) and s < 0.3
    np.testing.assert_allclose(u, [-1.0, -1.0], atol=1e-9)


# ----------------------------------------------------------------------------- edges
def test_zero_and_non_finite_wrench(a4):
    u, s, _ = run(a4, np.zeros(4))
    assert s == 1.0 and np.all(u == 0.0)
    for bad in (np.nan, np.inf, -np.inf):
        u, s, _ = run(a4, [1.0, bad, 0.0, 0.0])
        assert math.isnan(s) and np.all(u == 0.0)


def test_deterministic_and_independent_of_the_scratch(a6):
    rng = np.random.default_rng(7)
    for w in (a6.B @ rng.uniform(LO, HI, 8), rng.normal(size=6) * 1e3):
        u1, s1, _ = run(a6, w)
        garbage = rng.normal(size=a6.work_size) * 1e6
        u2, s2, _ = run(a6, w, garbage)
        assert s1 == s2 and np.array_equal(u1, u2)


def test_solve_convenience_matches_the_kernel(a4):
    w = np.array([300.0, -20.0, 50.0, 4.0])
    u, s = a4.solve(w)
    u2, s2, _ = run(a4, w)
    assert s == s2 and np.array_equal(u, u2)
    with pytest.raises(ValueError, match="shape"):
        a4.solve(np.zeros(6))


def test_short_work_raises(a4):
    with pytest.raises(ValueError, match="work"):
        allocate(a4.B, a4.lo, a4.hi, a4.normals, a4.offsets, np.ones(4), np.zeros(8),
                 np.zeros(a4.work_size - 1))


@pytest.mark.parametrize("B,lo,hi,match", [
    (np.ones(8), LO, HI, "m x n"),                                  # not a matrix
    (np.ones((9, 8)), LO, HI, "m x n"),                             # more axes than thrusters
    (B4, np.full(7, LO), HI, "lo must"),                            # wrong limit shape
    (B4, LO, np.full((8, 1), HI), "hi must"),
    (B4, np.r_[np.full(7, LO), 0.0], HI, "lower limit"),            # lo >= 0
    (B4, LO, np.r_[np.full(7, HI), -1.0], "upper limit"),           # hi <= 0
    (B4, 1.0, 2.0, "lower limit"),
    (np.vstack([B4[:3], B4[2]]), LO, HI, "full row rank"),          # repeated row
    (B6[[0, 1, 2, 3, 4]] * [[1], [1], [1], [0], [1]], LO, HI, "full row rank"),  # zero row
    (np.where(B4 == B4[0, 0], np.nan, B4), LO, HI, "finite"),
    (B4, np.full(8, -np.inf), HI, "finite"),
])
def test_bad_inputs_raise(B, lo, hi, match):
    with pytest.raises(ValueError, match=match):
        build_allocation(B, lo, hi)


# ----------------------------------------------------------------------------- compiled use
_SCRIPT = textwrap.dedent("""
    import json, sys
    import numpy as np
    import numba
    from armftc.engine.allocation import allocate, build_allocation
    B, lo, hi, W = (np.array(x) for x in json.loads(sys.stdin.read()))
    a = build_allocation(B, lo, hi)
    out = {"jit": not numba.config.DISABLE_JIT, "u": [], "s": []}
    for w in W:
        u = np.zeros(a.n)
        out["s"].append(allocate(a.B, a.lo, a.hi, a.normals, a.offsets, w, u, a.new_work()))
        out["u"].append(u.tolist())
    if out["jit"]:
        from numba.core.runtime import rtsys

        @numba.njit
        def many(B, lo, hi, N, h, w, u, work, k):
            for _ in range(k):
                allocate(B, lo, hi, N, h, w, u, work)

        u, work = np.zeros(a.n), a.new_work()
        args = (a.B, a.lo, a.hi, a.normals, a.offsets, W[-1], u, work)
        many(*args, 1)
        counts = []
        for k in (1, 200):
            before = rtsys.get_allocation_stats().alloc
            many(*args, k)
            counts.append(rtsys.get_allocation_stats().alloc - before)
        out["allocs"] = counts
    print(json.dumps(out))
""")


def _run_script(env_extra, B, W):
    env = dict(os.environ, **env_extra)
    payload = json.dumps([B.tolist(), LO, HI, W.tolist()])
    done = subprocess.run([sys.executable, "-c", _SCRIPT], input=payload, env=env,
                          capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def _wrenches(a):
    rng = np.random.default_rng(8)
    return np.vstack([a.B @ rng.uniform(LO, HI, 8), rng.normal(size=6) * 1e3,
                      rng.normal(size=6) * 30, a.B @ rng.choice([LO, HI], 8)])


def test_kernel_runs_as_plain_python(a6):
    """NUMBA_DISABLE_JIT=1 runs allocate as Python, with the compiled answers."""
    W = _wrenches(a6)
    plain = _run_script({"NUMBA_DISABLE_JIT": "1"}, B6, W)
    assert not plain["jit"]
    for w, u, s in zip(W, plain["u"], plain["s"]):
        u2, s2, _ = run(a6, w)
        assert s == pytest.approx(s2, rel=1e-13)
        np.testing.assert_allclose(u, u2, atol=1e-10)
        assert_reproduces(a6, np.array(u), s * w)


def test_compiled_kernel_does_not_allocate(a6):
    """Compiled, a loop of 200 calls allocates no more than a loop of 1 (only the boxed
    arguments of the loop itself)."""
    compiled = _run_script({"NUMBA_DISABLE_JIT": "0", "NUMBA_NRT_STATS": "1"}, B6,
                           _wrenches(a6))
    assert compiled["jit"]
    assert compiled["allocs"][0] == compiled["allocs"][1]


def test_one_thruster_per_axis_is_the_box_itself():
    """B = I (one thruster along each axis; its largest singular value is exactly 1): the
    attainable set is the box, so a wrench inside it is its own thrust and one outside is
    scaled along its direction to the box's face (s = 1 / the largest ratio of w_k to its
    limit, less the relative 1e-12 shrink)."""
    lo, hi = np.array([-2.0, -1.0, -3.0]), np.array([1.0, 4.0, 2.0])
    al = build_allocation(np.eye(3), lo, hi)
    w = np.array([0.5, -0.5, 1.5])
    u, s = al.solve(w)
    assert s == 1.0
    np.testing.assert_allclose(u, w, atol=1e-12)
    w = np.array([3.0, 2.0, -1.0])                      # 3 / hi_x = 3 is the binding ratio
    u, s = al.solve(w)
    np.testing.assert_allclose(s, 1.0 / 3.0, rtol=1e-11)
    np.testing.assert_allclose(u, s * w, atol=1e-12)
