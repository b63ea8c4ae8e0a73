"""The control laws as kernels: the paper's 4 x 32 regressor, ARM-FTC (adaptive and
known-parameter) and the RISE baseline, with the sizes of their gains and states."""

from __future__ import annotations

import math

from armftc.engine._base import _jit, _jit_norc
from armftc.engine.signals import world_to_body

# the gains' and states' sizes and offsets (their layout is in armftc.engine.layout)
from armftc.engine.layout import (ARMFTC_GAINS, ARMFTC_STATE, ARMFTC_Z,  # noqa: F401,E402
                                  RISE_GAINS, RISE_STATE)

# ----------------------------------------------------------------------------- ARM-FTC


@_jit
def regressor(psi, q, v, a, Z):
    """Z (4, 32) of the paper's section 4 (armftc.model.regressor)."""
    c, s = math.cos(psi), math.sin(psi)
    cc, ss, cs = c * c, s * s, c * s
    u, sw, w, r = q[0], q[1], q[2], q[3]
    a1, a2, a3, a4 = a[0], a[1], a[2], a[3]
    v1, v2, v3, v4 = v[0], v[1], v[2], v[3]
    uu, vv = u * abs(u), sw * abs(sw)
    Z[:, :] = 0.0
    Z[0, 0] = a1 * cc
    Z[0, 1] = a1 * ss
    Z[0, 2] = a2 * cs
    Z[0, 3] = v1 * sw * cs
    Z[0, 4] = v1 * r * cs
    Z[0, 5] = v1 * cc
    Z[0, 6] = v1 * ss
    Z[0, 7] = v2 * r * cc
    Z[0, 8] = v2 * r * ss
    Z[0, 9] = v2 * cs
    Z[0, 10] = uu * c
    Z[0, 11] = vv * s
    Z[1, 12] = a1 * cs
    Z[1, 13] = a2 * cc
    Z[1, 14] = a2 * ss
    Z[1, 15] = v1 * r * cc
    Z[1, 16] = v1 * r * ss
    Z[1, 17] = v1 * cs
    Z[1, 18] = v2 * r * cs
    Z[1, 19] = v2 * cc
    Z[1, 20] = v2 * ss
    Z[1, 21] = uu * s
    Z[1, 22] = vv * c
    Z[2, 23] = a3
    Z[2, 24] = v3
    Z[2, 25] = w * abs(u)
    Z[3, 26] = a4
    Z[3, 27] = v1 * sw * c
    Z[3, 28] = v2 * sw * s
    Z[3, 29] = v4 * u
    Z[3, 30] = v4
    Z[3, 31] = r * abs(r)


@_jit
def elapsed(cs, i, t):
    """Seconds since a law's previous call, its time kept at cs[i] and a "called" flag at
    cs[i + 1] (0 on the first call after a reset); negative if time went backwards, and
    then the clock is left as it was."""
    if cs[i + 1] == 0.0:
        dt = 0.0
    else:
        dt = t - cs[i]
        if dt < 0:
            return dt
    cs[i] = t
    cs[i + 1] = 1.0
    return dt


@_jit
def _sign(x):
    return 1.0 if x > 0 else (-1.0 if x < 0 else (0.0 if x == 0 else x))


@_jit_norc
def armftc_law(t, eta, eta_dot, q, ref_eta, ref_eta_dot, ref_eta_ddot, tau_max, g, cs, tau):
    """ARM-FTC (Wu 2022 eqs. 9-19, controllers.armftc): tau (4,) body frame; state cs.
    Returns 0, or 1 if time went backwards. (A compiled law: controllers.compiled.)"""
    Z = cs[83:211].reshape((4, 32))
    work = cs[211:227]
    alpha, beta = g[0], g[1]
    K1, K2, Fn = g[2:6], g[6:10], g[10:14]
    g1a, g1b, g1e, g2a, g2b, g2e = g[14], g[15], g[16], g[17], g[18], g[19]
    mu, psi_gain, sigma = g[20], g[21], g[22:26]
    phi_max, phi_min, eps, delta, e_min, s_min = g[26], g[27], g[28], g[29], g[30], g[31]
    freeze, adaptive = g[32] != 0.0, g[33] != 0.0
    integral, phi_hat, phi_dot = cs[0:4], cs[4:36], cs[36:68]
    e_prev, s, tau_world = cs[68:72], cs[72:76], cs[76:80]
    dt = elapsed(cs, 81, t)
    if dt < 0:
        return 1
    if cs[80] != 0.0:
        for i in range(4):
            integral[i] += dt * e_prev[i]
        if adaptive:
            for j in range(32):
                phi_hat[j] += dt * phi_dot[j]
    e, e_dot, vr, ar = work[0:4], work[4:8], work[8:12], work[12:16]
    ss = 0.0
    for i in range(4):
        e[i] = ref_eta[i] - eta[i]
        e_dot[i] = ref_eta_dot[i] - eta_dot[i]
        abs_e = abs(e[i])
        pa = abs_e ** alpha
        sig = pa * _sign(e[i])
        s[i] = e_dot[i] + K1[i] * e[i] + K2[i] * integral[i] + Fn[i] * sig
        # max(|e|, e_min)^(alpha - 1) = |e|^alpha / |e| above the floor: one power, not two
        pm1 = pa / abs_e if abs_e >= e_min and abs_e > 0.0 else \
            max(abs_e, e_min) ** (alpha - 1.0)
        frac = alpha * Fn[i] * pm1 * e_dot[i]
        vr[i] = eta_dot[i] + s[i]
        ar[i] = ref_eta_ddot[i] + K1[i] * e_dot[i] + K2[i] * e[i] + frac
    for i in range(4):
        ss += s[i] * s[i]
    regressor(eta[3], q, vr, ar, Z)
    ns = math.sqrt(ss)
    ns_g = max(ns, s_min)
    G1 = g1a + g1b * ns_g ** g1e
    G2 = g2a + g2b * ns_g ** g2e
    nsb = ns ** (1.0 + beta)                   # ||s||^(1 + beta); and from it, above the
    if ns >= s_min and ns > 0.0:               # floor, ||s||^(beta - 1) = nsb / ||s||^2
        nl = G2 * (nsb / ss) / (nsb + mu)
    else:
        nl = G2 * ns_g ** (beta - 1.0) / (nsb + mu)
    for i in range(4):
        acc = 0.0
        for j in range(32):
            acc += Z[i, j] * phi_hat[j]
        tau_world[i] = acc + (G1 + nl) * s[i]
    if adaptive:
        leak = 0.0
        for i in range(4):
            leak += sigma[i] * abs(s[i])
        leak = leak * (nsb / ns if ns > 0.0 else ns ** beta)
        for j in range(32):
            zs = 0.0
            for i in range(4):
                zs += Z[i, j] * s[i]
            pd = zs - phi_hat[j] * leak
            ph = phi_hat[j]
            if ph > phi_max or ph < phi_min:
                dev = ph - (phi_max if ph > phi_max else phi_min)
                pd = pd - delta * nsb * dev / (eps + abs(dev))
            phi_dot[j] = psi_gain * pd
    world_to_body(eta[3], tau_world, tau)
    if adaptive and freeze:
        for i in range(4):
            if abs(tau[i]) > tau_max[i]:
                phi_dot[:] = 0.0
                break
    for i in range(4):
        e_prev[i] = e[i]
    cs[80] = 1.0
    return 0


# ----------------------------------------------------------------------------- RISE


@_jit_norc
def rise_law(t, eta, eta_dot, nu, ref_eta, ref_eta_dot, ref_eta_ddot, tau_max, g, cs, tau):
    """RISE (controllers.rise): tau (4,) body frame; state cs. Returns 0, or 1 if time went
    backwards. (A compiled law: controllers.compiled.)"""
    work = cs[24:36]
    a1, a2, ks, b = g[0], g[1], g[2], g[3]
    integral, e2_0, prev = cs[0:4], cs[4:8], cs[8:12]
    s, tau_world = cs[12:16], cs[16:20]
    dt = elapsed(cs, 22, t)
    if dt < 0:
        return 1
    if cs[21] != 0.0:
        for i in range(4):
            integral[i] += dt * prev[i]
    e2 = work[0:4]
    for i in range(4):
        e1 = ref_eta[i] - eta[i]
        e2[i] = (ref_eta_dot[i] - eta_dot[i]) + a1 * e1
    if cs[20] == 0.0:
        for i in range(4):
            e2_0[i] = e2[i]
        cs[20] = 1.0
    k = ks + 1.0
    for i in range(4):
        tau_world[i] = k * (e2[i] - e2_0[i]) + integral[i]
    if g[4] != 0.0:
        ab, aw = work[4:8], work[8:12]
        world_to_body(eta[3], ref_eta_ddot, ab)
        for i in range(4):
            ab[i] = g[5 + i] * ab[i]
        c, sn = math.cos(eta[3]), math.sin(eta[3])
        aw[0] = c * ab[0] - sn * ab[1]
        aw[1] = sn * ab[0] + c * ab[1]
        aw[2] = ab[2]
        aw[3] = ab[3]
        for i in range(4):
            tau_world[i] = tau_world[i] + aw[i]
    for i in range(4):
        prev[i] = k * a2 * e2[i] + b * _sign(e2[i])
        s[i] = e2[i]
    cs[21] = 1.0
    world_to_body(eta[3], tau_world, tau)
    return 0
