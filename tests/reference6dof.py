"""An independent 6-DOF reference model of the vehicle, for the tests (not part of armftc).

Fossen's equations of motion about the body origin O (centre of buoyancy), body frame FLU,
world frame z up, written out here in numpy without armftc.model.hydrodynamics or armftc.plants.
Only the numbers are read from an :class:`armftc.model.params.AUVParams`; every matrix is built
below.

State x (13,) = [p (3): world position of O, quat (4): unit quaternion [w, x, y, z] taking
body vectors to world, nu (6): body velocity [u, v, w, p, q, r] of O]:

    p_dot    = R(quat) v
    quat_dot = 0.5 quat (x) [0, omega]
    (M_RB + M_A) nu_dot + C_RB(nu) nu + C_A(nu) nu + D nu + d(nu) + g(quat) = tau

* M_RB about O with the CG at r_g (body frame), principal axes = body axes:
  [[m I, -m S(r_g)], [m S(r_g), I_g - m S(r_g)^2]], S(a) b = a x b. Derivation: the velocity
  of the CG is v + omega x r_g, so the kinetic energy is
  T = m/2 |v + omega x r_g|^2 + 1/2 omega^T I_g omega = 1/2 nu^T M_RB nu with
  m (v . (omega x r_g)) = v^T (-m S(r_g)) omega and |omega x r_g|^2 = -omega^T S(r_g)^2 omega.
* Coriolis from Kirchhoff's equations, valid for any symmetric constant mass matrix M about a
  point moving with the body: with the momenta [P; H] = M nu (P = dT/dv, H = dT/domega),
  d/dt P + omega x P = f and d/dt H + omega x H + v x P = m_O, so
  C(nu) nu = [omega x P; omega x H + v x P]. Applied to M_RB (C_RB) and to M_A = diag(a)
  (C_A) separately (the sum is the same, C is linear in M).
* D nu + d(nu) = diag(d_lin) nu + diag(d_quad) nu |nu| on all six axes.
* g(quat): weight W = m g_0 at the CG pointing to world -z, buoyancy B at O pointing to world
  +z (B = W unless params.buoyancy is set): with up = R^T e_z the world up in body axes,
  the restoring wrench on the right-hand side is [(B - W) up; r_g x (-W up)], and
  g = -(that).
* tau = [X - X_u, Y - Y_u, Z - Z_u, 0, 0, N - N_u]: the body-frame thrust [X, Y, Z, N] minus
  the body-frame disturbance, both at O (the plants' convention, armftc/plants/base.py,
  armftc/model/disturbances.py). The disturbance sees what a plant hands it: time, world position,
  yaw and nu4 = J(psi)^-1 eta_dot = [R_z(psi)^T [x_dot, y_dot], z_dot, psi_dot] with psi_dot
  the ZYX Euler yaw rate (on the 4-DOF model simply [u, v, w, r]).

The 4-DOF restriction (p = q = 0, roll = pitch = 0) keeps the rows surge, sway, heave, yaw of
the same equations: the roll and pitch rows are what the hinges' constraint moments absorb.

Integration: classic RK4 with the thrust held over each reference step (zero-order hold on
the step start, like the plants) and the disturbance evaluated at every stage time; the
quaternion is renormalised after each step.
"""

from __future__ import annotations

import math

import numpy as np

DOF4 = (0, 1, 2, 5)  # surge, sway, heave, yaw inside a 6-vector (redefined here on purpose)


def skew(a) -> np.ndarray:
    """S(a) with S(a) b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def cross(a, b) -> np.ndarray:
    """a x b for 3-vectors (np.cross is slow on tiny arrays)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def quat_mul(a, b) -> np.ndarray:
    """Hamilton product a (x) b of quaternions [w, x, y, z]."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw])


def quat_to_matrix(quat) -> np.ndarray:
    """Rotation matrix (world <- body) of the unit quaternion [w, x, y, z]."""
    w, x, y, z = quat
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def quat_from_yaw(psi: float) -> np.ndarray:
    return np.array([math.cos(psi / 2), 0.0, 0.0, math.sin(psi / 2)])


def quat_to_rpy(quat) -> np.ndarray:
    """ZYX (yaw-pitch-roll) Euler angles [roll, pitch, yaw] of [w, x, y, z], yaw wrapped."""
    w, x, y, z = quat
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([roll, pitch, yaw])


def rotation_angle(qa, qb) -> float:
    """Angle (rad) of the rotation taking qa to qb (sign of the quaternions ignored)."""
    d = quat_mul(np.array([qa[0], -qa[1], -qa[2], -qa[3]]), qb)
    return 2.0 * math.atan2(float(np.linalg.norm(d[1:])), abs(float(d[0])))


def euler_yaw_rate(rpy, omega) -> float:
    """ZYX yaw rate psi_dot = (q sin(roll) + r cos(roll)) / cos(pitch) (Fossen eq. 2.29)."""
    roll, pitch = rpy[0], rpy[1]
    return (omega[1] * math.sin(roll) + omega[2] * math.cos(roll)) / math.cos(pitch)


class Reference6DOF:
    """Reference model of ``params`` (see the module docstring).

    ``thrust(t) -> (4,)`` body [X, Y, Z, N] (held over each reference step; default zero),
    ``disturbance(t, position, yaw, nu4) -> (4,)`` body [X_u, Y_u, Z_u, N_u] (default zero),
    subtracted from the thrust. ``yaw`` is wrapped to (-pi, pi] here while the plants hand
    over a continuous yaw: use it only through 2 pi-periodic functions.
    """

    def __init__(self, params, thrust=None, disturbance=None):
        m = float(params.mass)
        rg = np.array(params.cg, dtype=float)
        self.mass = m
        self.rg = rg
        self.inertia_cg = np.diag(np.array(params.inertia, dtype=float))
        self.added = np.array(params.added_mass, dtype=float)
        self.d_lin = np.array(params.linear_damping, dtype=float)
        self.d_quad = np.array(params.quadratic_damping, dtype=float)
        self.weight = m * float(params.gravity)
        self.buoyancy = self.weight if params.buoyancy is None else float(params.buoyancy)
        self.thrust = thrust
        self.disturbance = disturbance

        S = skew(rg)
        mrb = np.zeros((6, 6))
        mrb[:3, :3] = m * np.eye(3)
        mrb[:3, 3:] = -m * S
        mrb[3:, :3] = m * S
        mrb[3:, 3:] = self.inertia_cg - m * S @ S     # parallel-axis theorem about O
        self.M_RB = mrb
        self.M_A = np.diag(self.added)
        self.M = mrb + self.M_A
        self.M_inv = np.linalg.inv(self.M)
        rows = list(DOF4)
        self.M4 = self.M[np.ix_(rows, rows)]
        self.M4_inv = np.linalg.inv(self.M4)

    # ------------------------------------------------------------------ the terms
    @staticmethod
    def kirchhoff(M, nu) -> np.ndarray:
        """C(nu) nu = [omega x P; omega x H + v x P] with [P; H] = M nu."""
        nu = np.asarray(nu, dtype=float)
        h = M @ nu
        v, om, P, H = nu[:3].tolist(), nu[3:].tolist(), h[:3].tolist(), h[3:].tolist()
        out = np.empty(6)
        out[:3] = cross(om, P)
        out[3:] = cross(om, H) + cross(v, P)
        return out

    def coriolis_rb(self, nu) -> np.ndarray:
        return self.kirchhoff(self.M_RB, nu)

    def coriolis_added(self, nu) -> np.ndarray:
        return self.kirchhoff(self.M_A, nu)

    def damping(self, nu) -> np.ndarray:
        nu = np.asarray(nu, dtype=float)
        return self.d_lin * nu + self.d_quad * nu * np.abs(nu)

    def restoring(self, up) -> np.ndarray:
        """g (left-hand side) from the world up direction in body axes, up = R^T e_z."""
        up = np.asarray(up, dtype=float)
        weight = -self.weight * up                     # at the CG
        buoy = self.buoyancy * up                      # at O: no moment about O
        out = np.empty(6)
        out[:3] = weight + buoy
        out[3:] = cross(self.rg, weight)
        return -out

    def forcing(self, t, thrust, position, yaw, nu4) -> np.ndarray:
        """tau (6,) = [X, Y, Z, 0, 0, N] - [X_u, Y_u, Z_u, 0, 0, N_u]."""
        f = np.zeros(6)
        f[list(DOF4)] = thrust
        if self.disturbance is not None:
            f[list(DOF4)] -= np.asarray(self.disturbance(t, position, yaw, nu4), dtype=float)
        return f

    def nu_dot(self, nu, up, tau) -> np.ndarray:
        """(M_RB + M_A)^-1 (tau - C_RB nu - C_A nu - D nu - d(nu) - g)."""
        rhs = (tau - self.coriolis_rb(nu) - self.coriolis_added(nu) - self.damping(nu)
               - self.restoring(up))
        return self.M_inv @ rhs

    # ------------------------------------------------------------------ 6-DOF
    def derivative(self, t, x, thrust) -> np.ndarray:
        pos, quat, nu = x[:3], x[3:7], x[7:]
        R = quat_to_matrix(quat)
        velocity = R @ nu[:3]
        tau = self.forcing(t, thrust, pos, *self._yaw_and_nu4(R, velocity, nu[3:]))
        out = np.empty(13)
        out[:3] = velocity
        out[3:7] = 0.5 * quat_mul(quat, np.array([0.0, nu[3], nu[4], nu[5]]))
        out[7:] = self.nu_dot(nu, R[2], tau)          # R[2] = R^T e_z
        return out

    @staticmethod
    def _yaw_and_nu4(R, velocity, omega):
        """ZYX yaw of R and the 4-DOF lens nu4 of the 6-DOF state."""
        yaw = math.atan2(R[1, 0], R[0, 0])
        roll = math.atan2(R[2, 1], R[2, 2])
        pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
        c, s = math.cos(yaw), math.sin(yaw)
        nu4 = np.array([c * velocity[0] + s * velocity[1], -s * velocity[0] + c * velocity[1],
                        velocity[2], euler_yaw_rate((roll, pitch), omega)])
        return yaw, nu4

    def simulate(self, x0, t_end: float, h: float, every: int = 1):
        """RK4 from x0 (13,) over [0, t_end] at step h; returns (times, states) sampled every
        ``every`` steps, the initial state included."""
        return _rk4(self.derivative, self._thrust_at, np.array(x0, dtype=float), t_end, h,
                    every, quat_slice=slice(3, 7))

    def _thrust_at(self, t):
        return np.zeros(4) if self.thrust is None else np.asarray(self.thrust(t), dtype=float)

    # ------------------------------------------------------------------ 4-DOF
    def derivative4(self, t, x, thrust) -> np.ndarray:
        """x = [x, y, z, psi, u, v, w, r]: the surge, sway, heave and yaw rows of the 6-DOF
        equations at p = q = 0 and zero roll and pitch (up = e_z)."""
        psi = x[3]
        nu = np.zeros(6)
        nu[list(DOF4)] = x[4:]
        tau = self.forcing(t, thrust, x[:3], psi, x[4:])
        rhs = (tau - self.coriolis_rb(nu) - self.coriolis_added(nu) - self.damping(nu)
               - self.restoring(np.array([0.0, 0.0, 1.0])))
        c, s = math.cos(psi), math.sin(psi)
        out = np.empty(8)
        out[0] = c * x[4] - s * x[5]
        out[1] = s * x[4] + c * x[5]
        out[2] = x[6]
        out[3] = x[7]
        out[4:] = self.M4_inv @ rhs[list(DOF4)]
        return out

    def simulate4(self, x0, t_end: float, h: float, every: int = 1):
        return _rk4(self.derivative4, self._thrust_at, np.array(x0, dtype=float), t_end, h,
                    every, quat_slice=None)


def _rk4(f, thrust_at, x, t_end, h, every, quat_slice):
    n = int(round(t_end / h))
    if abs(n * h - t_end) > 1e-9 * max(1.0, t_end):
        raise ValueError("t_end must be a multiple of h")
    times, states = [0.0], [x.copy()]
    for k in range(n):
        t = k * h
        u = thrust_at(t)                                # held over the step
        k1 = f(t, x, u)
        k2 = f(t + h / 2, x + (h / 2) * k1, u)
        k3 = f(t + h / 2, x + (h / 2) * k2, u)
        k4 = f(t + h, x + h * k3, u)
        x = x + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4)
        if quat_slice is not None:
            x[quat_slice] /= np.linalg.norm(x[quat_slice])
        if (k + 1) % every == 0:
            times.append((k + 1) * h)
            states.append(x.copy())
    return np.array(times), np.array(states)
