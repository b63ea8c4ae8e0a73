"""Thrust allocation: from a desired body wrench w (m,) to the forces u (n,) of n thrusters
with box limits lo_i < 0 < hi_i, for the m x n matrix B whose column b_i is the body wrench
of one newton of thruster i (full row rank m <= n).

The attainable set W = {B u : lo <= u <= hi} is a zonotope. :func:`allocate` (a numba kernel,
no allocation, deterministic) returns u and a scale s in (0, 1] with B u = s w:

* if w is attainable (w in W), s = 1 and u is the minimum-norm thrust that reproduces it,
  ``argmin 1/2 |u|^2  s.t.  B u = w, lo <= u <= hi``;
* otherwise w is scaled down along its own direction to the boundary of W (direction-
  preserving saturation), s = s* (1 - 1e-12) with s* the largest scale for which s* w is in
  W, and u is the minimum-norm thrust that reproduces s w.

Build time (:func:`build_allocation`, numpy). A facet of a zonotope is a translate of the sum
of the generators b_i that lie in a hyperplane spanned by m - 1 of them, so every facet normal
nu is orthogonal to m - 1 linearly independent columns of B: the left null vector of each
rank-(m-1) subset of m - 1 columns (SVD), deduplicated up to sign, both signs kept. The
support function of W in direction nu is

    h(nu) = max_{u in box} nu . B u = sum_i max(p_i lo_i, p_i hi_i),    p = B^T nu,

and W = {x : nu_f . x <= h_f for every normal f}. Because lo < 0 < hi and B has full row
rank, 0 is interior to W and every h_f > 0.

Run time (:func:`allocate`):

1. Scale. The ray from 0 along w leaves W through the facet that minimizes h_f / (nu_f . w)
   over nu_f . w > 0; call that minimum s*. The target is c = s w with

       s = min(1, s* (1 - 1e-12)):

   strictly inside W by a relative 1e-12, so that rounding in s* or in w can never make the
   problem below infeasible. An attainable w within a relative 1e-12 of the boundary (a
   full-thrust command, a box vertex B u) therefore comes back with s = 1 - O(1e-12), and
   B u = s w reproduces it to 1e-12.

2. Minimum-norm thrust, min 1/2 |u|^2 s.t. B u = c, lo <= u <= hi, by the dual active-set
   method of Goldfarb and Idnani (Math. Programming 27, 1983), written out for the identity
   Hessian and bound constraints. The state is a set S of thrusters held at a bound (sigma_i
   = +1 at lo: constraint normal +e_i; sigma_i = -1 at hi: normal -e_i) with multipliers
   mu_i >= 0, the free set F (the rest), the equality multipliers lam, and
   u = B^T lam + sum_S sigma_i mu_i e_i (stationarity); u is always the minimizer of
   1/2 |u|^2 under B u = c and u_S at its bounds (and, inside a drop sequence, the current
   value of the constraint being added). Start: S empty, lam = (B B^T)^-1 c, u = B^T lam
   (the pseudo-inverse solution, final when it is inside the box). Then, while some free
   thruster p violates its box by more than 1e-12 max_i(|lo_i|, hi_i), add the most
   violated one (sigma_p by the side it violates):

       r   = sigma_p (B_F B_F^T)^-1 b_p                        (F includes p)
       z_i = sigma_p [i = p] - b_i . r  (i in F),   rho_i = -sigma_i b_i . r  (i in S)
       t2  = (bound_p - u_p) / z_p      (the full step: u_p reaches its bound)
       t1  = min over i in S with rho_i > 0 of mu_i / rho_i   (a multiplier reaches 0)
       t   = min(t1, t2):   u_F += t z_F,  mu_S -= t rho_S,  mu_p += t

   (and lam -= t r, which the iteration never needs, so it is not kept).

   z is the projection of the new constraint's normal sigma_p e_p on the null space of the
   active normals (the rows of B and the e_i of S) and r, rho its coefficients on them, so
   sigma_p z_p = |z|^2 = 1 - b_p^T (B_F B_F^T)^-1 b_p in [0, 1]. On a full step p joins S
   at its bound; on a partial step the thruster of t1 leaves S and the step is recomputed
   for the same p. A new normal that depends on the active ones (sigma_p z_p <= 1e-12:
   without p, B_F would lose full row rank) takes pure dual steps (t2 = inf, u unchanged)
   until a drop frees it. The dual objective increases strictly at each full step and no
   active set repeats, so the method ends in finitely many steps, at the unique KKT point
   u = clip(B^T lam, lo, hi): the minimum-norm thrust. The m rows of B and the active e_i
   stay linearly independent, so at most n - m thrusters are held at once; on the BlueROV2
   Heavy no wrench of 10^6 (random, saturated, on faces of W) took more than 3 steps for
   m = 4 or 2 for m = 6. Both t1 = t2 = inf would mean c is not attainable (it cannot be,
   after step 1, unless the facet list is wrong). Last, u is clipped to the box (a change
   within the 1e-12 tolerance). The updates of u carry no visible rounding: the relative
   residual |c - B u| / |c| stayed below 1e-14 on the BlueROV2 Heavy and 2e-12 on random
   geometries, the same as with u recomputed from the final S.

   Why not a semismooth Newton method on the dual g(lam) = c . lam - sum_i phi_i(b_i . lam)
   (phi_i' = clip_i, gradient c - B clip(B^T lam), generalized Hessian -B D B^T)? It was
   tried first, from lam_0 = (B B^T)^-1 c, with the step (B D B^T + eps I) d = c - B u and
   an exact line search (Armijo backtracking took up to ~35 iterations and ~140 halvings on
   a few wrenches in 10^4): 2 to 3 iterations on average, but it does not converge (to
   1e-12 (1 + |c|)) on targets near a low-dimensional face of W (several thrusters
   saturated, as at full-thrust commands), where the optimal dual cell is tiny and the dual
   is flat. On wrenches B u with 70 % of the thrusters of u at a bound, 0.5 % (m = 4) and
   5.5 % (m = 6) stopped at 50 iterations with relative errors up to 2e-6 (eps = 1e-10
   tr(B B^T) / m); no eps removed every failure. The active-set method is exact on all of
   them, and no slower.

``work`` (:meth:`Allocation.new_work`) is the kernel's scratch; after a call its last three
entries hold diagnostics: the number of active-set steps (additions and drops), the final
|c - B u|_inf, and 1.0 if that is within 1e-9 (1 + |c|_inf) and the method ended normally.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np

from armftc.engine._base import _jit

__all__ = ["Allocation", "build_allocation", "allocate", "capacity", "achieved", "work_size",
           "SHRINK", "BOX_TOL", "RES_TOL"]

#: active-set steps at most, per thruster (the method needs at most a few in all)
MAX_STEPS_PER_THRUSTER = 8
#: box tolerance of the active-set method, relative to max_i(|lo_i|, hi_i)
BOX_TOL = 1e-12
#: relative shrink of the boundary scale s* (module docstring, step 1)
SHRINK = 1e-12
#: the diagnostics' test of the final residual: |c - B u|_inf <= RES_TOL (1 + |c|_inf)
RES_TOL = 1e-9
#: a constraint being added depends on the active ones when 1 - b_p^T (B_F B_F^T)^-1 b_p
#: is below this
_DEP_TOL = 1e-12
#: relative tolerances of the build: a subset is rank m - 1 if sigma_min > _RANK_TOL sigma_max;
#: two unit normals are the same if |nu_a . nu_b| > 1 - _DEDUPE_TOL
_RANK_TOL = 1e-10
_DEDUPE_TOL = 1e-13
#: diagnostics at the end of ``work``
N_DIAG = 3


def work_size(m: int, n: int) -> int:
    """Scratch length of :func:`allocate`: c, lam, r, rhs (m each), B_F B_F^T (m x m), the
    bound states, multipliers and step z (n each), and the diagnostics (3)."""
    return 4 * m + m * m + 3 * n + N_DIAG


@dataclasses.dataclass(frozen=True, eq=False)
class Allocation:
    """What :func:`allocate` needs, as contiguous float64 arrays: B (m, n), lo, hi (n,), the
    facet normals (F, m) (unit, both signs) and the support offsets (F,) of the attainable
    zonotope, and the scratch length ``work_size``."""

    B: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray
    work_size: int

    @property
    def m(self) -> int:
        return self.B.shape[0]

    @property
    def n(self) -> int:
        return self.B.shape[1]

    def new_work(self) -> np.ndarray:
        """A zeroed scratch array for :func:`allocate`."""
        return np.zeros(self.work_size)

    def solve(self, w, u: np.ndarray | None = None,
              work: np.ndarray | None = None) -> tuple[np.ndarray, float]:
        """(u, s) of :func:`allocate` for the wrench w (convenience, allocates if u or work
        is not given)."""
        w = np.ascontiguousarray(w, dtype=np.float64)
        if w.shape != (self.m,):
            raise ValueError(f"w must have shape ({self.m},), got {w.shape}")
        u = np.zeros(self.n) if u is None else u
        work = self.new_work() if work is None else work
        s = allocate(self.B, self.lo, self.hi, self.normals, self.offsets, w, u, work)
        return u, s


def _limits(value, n: int, name: str) -> np.ndarray:
    a = np.asarray(value, dtype=np.float64)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have shape ({n},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    return np.ascontiguousarray(a)


def _facet_normals(B: np.ndarray) -> np.ndarray:
    """Unit normals (both signs) of the hyperplanes spanned by m - 1 independent columns."""
    m, n = B.shape
    if m == 1:
        return np.array([[1.0], [-1.0]])
    subsets = np.array(list(itertools.combinations(range(n), m - 1)), dtype=np.intp)
    cols = B.T[subsets]                                # (K, m - 1, m): rows = columns of B
    U, sv, _ = np.linalg.svd(np.transpose(cols, (0, 2, 1)), full_matrices=True)
    good = sv[:, -1] > _RANK_TOL * sv[:, 0]
    cand = U[good][:, :, m - 1]                        # left null vector of each subset
    kept: list[np.ndarray] = []
    for nu in cand:
        nu = nu / np.linalg.norm(nu)
        if kept and np.max(np.abs(np.asarray(kept) @ nu)) > 1.0 - _DEDUPE_TOL:
            continue
        kept.append(nu)
    half = np.asarray(kept)
    return np.ascontiguousarray(np.concatenate([half, -half]))


def build_allocation(B, lo, hi) -> Allocation:
    """The facets of the attainable zonotope {B u : lo <= u <= hi} and everything
    :func:`allocate` takes. B: (m, n) wrench per newton of each thruster (full row rank,
    m <= n); lo, hi: (n,) or scalars with lo < 0 < hi. Raises ValueError on bad input."""
    B = np.array(B, dtype=np.float64)
    if B.ndim != 2 or B.shape[0] < 1 or B.shape[1] < B.shape[0]:
        raise ValueError(f"B must be an m x n matrix with 1 <= m <= n, got shape {B.shape}")
    if not np.all(np.isfinite(B)):
        raise ValueError("B must be finite")
    m, n = B.shape
    lo = _limits(lo, n, "lo")
    hi = _limits(hi, n, "hi")
    if not np.all(lo < 0.0):
        raise ValueError("every lower limit lo must be < 0 (0 must be strictly inside the box)")
    if not np.all(hi > 0.0):
        raise ValueError("every upper limit hi must be > 0 (0 must be strictly inside the box)")
    sv = np.linalg.svd(B, compute_uv=False)
    if sv[0] == 0.0 or sv[-1] <= _RANK_TOL * sv[0]:
        raise ValueError(f"B must have full row rank {m} (singular values {sv})")
    B = np.ascontiguousarray(B)
    normals = _facet_normals(B)
    p = normals @ B                                    # (F, n): nu . b_i
    offsets = np.ascontiguousarray(np.maximum(p * lo, p * hi).sum(axis=1))
    return Allocation(B=B, lo=lo, hi=hi, normals=normals, offsets=offsets,
                      work_size=work_size(m, n))


def capacity(alloc: Allocation) -> np.ndarray:
    """Per axis k, the largest a_k such that +a_k e_k and -a_k e_k are both attainable: the
    shorter of the two rays from 0 along +-e_k to the boundary of the zonotope."""
    N, h = alloc.normals, alloc.offsets
    out = np.empty(alloc.m)
    for k in range(alloc.m):
        pos = N[:, k] > 0.0
        neg = N[:, k] < 0.0
        out[k] = min(np.min(h[pos] / N[pos, k]), np.min(h[neg] / -N[neg, k]))
    return out


def achieved(alloc: Allocation, u) -> np.ndarray:
    """The body wrench B u of the thrust u."""
    return alloc.B @ np.asarray(u, dtype=np.float64)


# ----------------------------------------------------------------------------- kernels
@_jit
def _cholesky_solve(H, m, rhs, out):
    """out = H^-1 rhs for the symmetric positive definite m x m matrix H held row-major in
    the flat array H; H is overwritten by its Cholesky factor L (lower triangle)."""
    for j in range(m):
        acc = H[j * m + j]
        for k in range(j):
            acc -= H[j * m + k] * H[j * m + k]
        if acc <= 1e-300:
            acc = 1e-300
        ljj = math.sqrt(acc)
        H[j * m + j] = ljj
        for i in range(j + 1, m):
            acc = H[i * m + j]
            for k in range(j):
                acc -= H[i * m + k] * H[j * m + k]
            H[i * m + j] = acc / ljj
    for i in range(m):                                 # L x = rhs
        acc = rhs[i]
        for k in range(i):
            acc -= H[i * m + k] * out[k]
        out[i] = acc / H[i * m + i]
    for i in range(m - 1, -1, -1):                     # L^T out = x
        acc = out[i]
        for k in range(i + 1, m):
            acc -= H[k * m + i] * out[k]
        out[i] = acc / H[i * m + i]


@_jit
def _free_solve(B, st, H, rhs, out):
    """out = (B_F B_F^T)^-1 rhs over the free thrusters F = {i : st_i = 0}; H: m x m scratch."""
    m = B.shape[0]
    for j in range(m):
        for k in range(m):
            H[j * m + k] = 0.0
    for i in range(B.shape[1]):
        if st[i] == 0.0:
            for j in range(m):
                bji = B[j, i]
                for k in range(m):
                    H[j * m + k] += bji * B[k, i]
    _cholesky_solve(H, m, rhs, out)


@_jit
def allocate(B, lo, hi, normals, offsets, w, u, work):
    """Thrust u (n,) for the body wrench w (m,) under lo <= u <= hi; returns the scale s in
    (0, 1] that u achieves, B u = s w (module docstring: s = 1 and u the minimum-norm thrust
    when w is attainable, otherwise the direction-preserving saturation s = s* (1 - 1e-12)).
    w = 0 gives u = 0, s = 1; a non-finite w gives u = 0 and s = nan. work: (work_size(m, n),)
    scratch, its last three entries the diagnostics (steps, final |c - B u|_inf, 1.0 if
    converged)."""
    m = B.shape[0]
    n = B.shape[1]
    nw = work.shape[0]
    if nw < 4 * m + m * m + 3 * n + 3:
        raise ValueError("allocate: work is shorter than work_size(m, n)")
    work[nw - 3] = 0.0
    work[nw - 2] = 0.0
    work[nw - 1] = 1.0
    wmax = 0.0
    for k in range(m):
        wk = abs(w[k])
        if not wk < math.inf:                          # nan or inf
            for i in range(n):
                u[i] = 0.0
            work[nw - 1] = 0.0
            return math.nan
        if wk > wmax:
            wmax = wk
    if wmax == 0.0:
        for i in range(n):
            u[i] = 0.0
        return 1.0

    # 1. scale: the ray along w leaves the zonotope at s* = min h_f / (nu_f . w), nu_f . w > 0
    sstar = math.inf
    for f in range(normals.shape[0]):
        nw_f = 0.0
        for k in range(m):
            nw_f += normals[f, k] * w[k]
        if nw_f > 0.0:
            q = offsets[f] / nw_f
            if q < sstar:
                sstar = q
    s = sstar * (1.0 - SHRINK)
    if s > 1.0:
        s = 1.0

    c = work[0:m]
    lam = work[m:2 * m]
    r = work[2 * m:3 * m]
    rhs = work[3 * m:4 * m]
    H = work[4 * m:4 * m + m * m]
    st = work[4 * m + m * m:4 * m + m * m + n]         # 0 free, +1 at lo, -1 at hi
    mu = work[4 * m + m * m + n:4 * m + m * m + 2 * n]
    z = work[4 * m + m * m + 2 * n:4 * m + m * m + 3 * n]
    cmax = 0.0
    for k in range(m):
        c[k] = s * w[k]
        if abs(c[k]) > cmax:
            cmax = abs(c[k])
    bmax = 0.0
    for i in range(n):
        st[i] = 0.0
        mu[i] = 0.0
        if -lo[i] > bmax:
            bmax = -lo[i]
        if hi[i] > bmax:
            bmax = hi[i]
    tolb = BOX_TOL * bmax

    # 2. dual active set (Goldfarb-Idnani), from the pseudo-inverse solution
    _free_solve(B, st, H, c, lam)
    for i in range(n):
        acc = 0.0
        for k in range(m):
            acc += B[k, i] * lam[k]
        u[i] = acc
    steps = 0
    max_steps = MAX_STEPS_PER_THRUSTER * n
    ok = True
    while ok:
        p = -1                                         # the most violated free thruster
        vmax = tolb
        for i in range(n):
            if st[i] == 0.0:
                v = lo[i] - u[i]
                if u[i] - hi[i] > v:
                    v = u[i] - hi[i]
                if v > vmax:
                    vmax = v
                    p = i
        if p < 0:
            break
        sp = 1.0 if u[p] < lo[p] else -1.0
        bound = lo[p] if sp > 0.0 else hi[p]
        mup = 0.0
        while True:
            if steps >= max_steps:
                ok = False
                break
            steps += 1
            for k in range(m):
                rhs[k] = sp * B[k, p]
            _free_solve(B, st, H, rhs, r)              # r = sigma_p (B_F B_F^T)^-1 b_p
            for i in range(n):                         # z_i (free), rho_i (held)
                acc = 0.0
                for k in range(m):
                    acc += B[k, i] * r[k]
                if st[i] == 0.0:
                    z[i] = (sp if i == p else 0.0) - acc
                else:
                    z[i] = -st[i] * acc
            zn = sp * z[p]
            t1 = math.inf
            kdrop = -1
            for i in range(n):
                if st[i] != 0.0 and z[i] > 0.0:
                    q = mu[i] / z[i]
                    if q < 0.0:                        # a rounded mu_i = 0
                        q = 0.0
                    if q < t1:
                        t1 = q
                        kdrop = i
            primal = zn > _DEP_TOL
            t2 = sp * (bound - u[p]) / zn if primal else math.inf
            if t1 == math.inf and t2 == math.inf:      # c not attainable
                ok = False
                break
            full = t2 <= t1
            t = t2 if full else t1
            for i in range(n):
                if st[i] == 0.0:
                    if primal:
                        u[i] += t * z[i]
                else:
                    mu[i] -= t * z[i]
            mup += t
            if full:
                st[p] = sp
                mu[p] = mup
                u[p] = bound
                break
            st[kdrop] = 0.0                            # partial step: release kdrop

    for i in range(n):                                 # within BOX_TOL of the box: clip
        u[i] = lo[i] if u[i] < lo[i] else (hi[i] if u[i] > hi[i] else u[i])
    res = 0.0
    for k in range(m):
        acc = c[k]
        for i in range(n):
            acc -= B[k, i] * u[i]
        if abs(acc) > res:
            res = abs(acc)
    work[nw - 3] = steps
    work[nw - 2] = res
    work[nw - 1] = 1.0 if ok and res <= RES_TOL * (1.0 + cmax) else 0.0
    return s
