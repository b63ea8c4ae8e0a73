"""Actuators between the controller's body command and the vehicle: ideal, or thrusters.

``"ideal"`` is the per-axis clip of the body command [X, Y, Z, N] at ``params.tau_max``
(the paper's actuator). ``"thrusters"`` (:class:`Thrusters`) are the MJCF's own actuators:
MuJoCo ``<general>`` actuators on sites, thrust along each site's z axis, first-order lag
(``dyntype="filterexact"``, time constant ``dynprm[0]``) and asymmetric limits
(``ctrlrange``). Each control step the body command is allocated to thrust set-points
(:mod:`armftc.engine.allocation`: the minimum-norm thrusts that produce it exactly when the
thrusters can, else the largest achievable wrench in the command's own direction); the
wrench the lagging thrusts really produce is what the plant feels, and what the logs show
beside the command. On the 6-DOF plant that wrench includes the roll and pitch moments of the
thrust, which the 4-DOF controller never sees; an optional roll and pitch hold (a PD,
``hold=(kp, kd)``) allocates [X, Y, Z, K, M, N] with K and M from it instead.

The allocation matrix B (6 x n, the body wrench at the origin per newton of each thruster)
comes from the model's actuator moment matrix at the neutral pose: qfrc = moment^T u and
qfrc = T^T w give w = T^-T moment^T u (T the body-velocity Jacobian of the origin), so it is
whatever the MJCF says, for any thruster layout.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from armftc.engine import allocation as _alloc
from armftc.engine import effects as E
from armftc.vehicles import ACTUATORS

__all__ = ["Thrusters", "ACTUATORS", "actuator_matrix"]


#: rows of a 6-DOF wrench that the 4-DOF controller commands
ROWS4 = (0, 1, 2, 5)


def _neutral_data(vehicle) -> mujoco.MjData:
    """MjData of ``vehicle`` at the origin, level, at rest, with its kinematics."""
    m = vehicle.model
    d = mujoco.MjData(m)
    vehicle.set_pose(d, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))
    mujoco.mj_forward(m, d)
    return d


def actuator_matrix(vehicle) -> np.ndarray:
    """(6, nu) body wrench [X, Y, Z, K, M, N] at the vehicle's origin per unit control of
    each actuator, from MuJoCo's actuator moment matrix at the neutral pose (module
    docstring). On a slides + yaw model the K and M rows are zero (those DOFs do not
    exist there)."""
    m = vehicle.model
    d = _neutral_data(vehicle)
    moment = np.zeros((m.nu, m.nv))
    mujoco.mju_sparse2dense(moment, d.actuator_moment, d.moment_rownnz, d.moment_rowadr,
                            d.moment_colind)
    b = vehicle.body_id
    jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jac(m, d, jacp, jacr, d.xpos[b], b)
    R = d.xmat[b].reshape(3, 3)
    T = np.vstack([R.T @ jacp, R.T @ jacr])             # nu = T qvel
    rows = list(range(6)) if m.nv == 6 else list(ROWS4)
    out = np.zeros((6, m.nu))
    out[rows] = np.linalg.solve(T[rows].T, moment.T)    # T^T w = moment^T u
    out[np.abs(out) < 1e-14] = 0.0
    return out


@dataclasses.dataclass(frozen=True, eq=False)
class Thrusters:
    """The thrusters of a vehicle model: names, B (6, n), limits lo < 0 < hi (N), the lag's
    time constant (s), and the allocation (:mod:`armftc.engine.allocation`) of [X, Y, Z, N]
    or, with ``hold = (kp, kd)``, of [X, Y, Z, K, M, N]. Build with :meth:`from_vehicle`."""

    names: tuple[str, ...]
    B: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    time_constant: float
    hold: tuple[float, float] | None = None
    site_pos: np.ndarray | None = None        # (n, 3) body-frame positions (for drawing)
    site_dir: np.ndarray | None = None        # (n, 3) body-frame thrust directions

    @classmethod
    def from_vehicle(cls, vehicle, *, hold=None) -> "Thrusters":
        """The actuators of ``vehicle``'s model (all must be site actuators with the same
        ``filterexact`` or ``filter`` time constant and limited controls)."""
        m = vehicle.model
        if m.nu == 0:
            raise ValueError(f"model {vehicle.path} has no actuators: --actuators thrusters "
                             f"needs thrusters in the MJCF (e.g. --vehicle bluerov2-heavy)")
        names, taus = [], []
        for i in range(m.nu):
            names.append(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i) or f"a{i}")
            if m.actuator_trntype[i] != mujoco.mjtTrn.mjTRN_SITE:
                raise ValueError(f"model {vehicle.path}: actuator {names[-1]!r} is not on a "
                                 f"site; thrusters are site actuators")
            if m.actuator_dyntype[i] != mujoco.mjtDyn.mjDYN_FILTEREXACT:
                raise ValueError(f"model {vehicle.path}: actuator {names[-1]!r} needs "
                                 f"dyntype=\"filterexact\" (the thrust lag)")
            if not m.actuator_ctrllimited[i]:
                raise ValueError(f"model {vehicle.path}: actuator {names[-1]!r} needs a "
                                 f"ctrlrange (the thrust limits)")
            taus.append(float(m.actuator_dynprm[i, 0]))
        if max(taus) - min(taus) > 1e-12:
            raise ValueError(f"model {vehicle.path}: thrusters with different time constants "
                             f"{taus}; armftc models one lag for all")
        if hold is not None:
            kp, kd = (float(v) for v in hold)
            if not (np.isfinite(kp) and np.isfinite(kd) and kp >= 0 and kd >= 0):
                raise ValueError(f"hold: expected (kp, kd) >= 0, got {hold!r}")
            if m.nv != 6:
                raise ValueError("hold: the roll and pitch hold needs the 6-DOF plant")
            hold = (kp, kd)
        gear = m.actuator_gear[:, 0:3]
        d = _neutral_data(vehicle)
        b = vehicle.body_id
        R = d.xmat[b].reshape(3, 3)
        sites = m.actuator_trnid[:, 0]
        pos = (d.site_xpos[sites] - d.xpos[b]) @ R
        dirs = np.array([(R.T @ d.site_xmat[s].reshape(3, 3) @ g) for s, g in zip(sites, gear)])
        return cls(names=tuple(names), B=actuator_matrix(vehicle),
                   lo=m.actuator_ctrlrange[:, 0].astype(float).copy(),
                   hi=m.actuator_ctrlrange[:, 1].astype(float).copy(),
                   time_constant=taus[0], hold=hold, site_pos=pos, site_dir=dirs)

    @property
    def n(self) -> int:
        return len(self.names)

    @property
    def rows(self) -> tuple[int, ...]:
        return tuple(range(6)) if self.hold is not None else ROWS4

    def __post_init__(self):
        alloc = _alloc.build_allocation(np.ascontiguousarray(self.B[list(self.rows)]),
                                        self.lo, self.hi)
        object.__setattr__(self, "allocation", alloc)
        tp = np.zeros(E.TP_SIZE)
        tp[E.TP_N] = self.n
        tp[E.TP_TAU] = self.time_constant
        tp[E.TP_ROWS] = len(self.rows)
        if self.hold is not None:
            tp[E.TP_KP], tp[E.TP_KD] = self.hold
        object.__setattr__(self, "packed", tp)

    def capacity(self) -> np.ndarray:
        """(4,) the largest |X|, |Y|, |Z|, |N| the thrusters deliver along each axis alone,
        both signs (the ideal actuator's matching ``tau_max``); with the hold, K = M = 0."""
        cap = _alloc.capacity(self.allocation)
        return np.asarray(cap)[[0, 1, 2, 5]] if self.hold is not None else np.asarray(cap)

    def kernel_args(self):
        """The kernels' ThrusterArrays bundle (armftc.engine.layout) of these thrusters."""
        from armftc.engine.layout import ThrusterArrays
        from armftc.vehicles.faults import fault_table
        a = self.allocation
        gp, bp = np.zeros((self.n, 10)), np.zeros((self.n, 10))
        gp[:, 0] = 1.0
        return ThrusterArrays(self.packed, np.ascontiguousarray(self.B), a.B, a.lo, a.hi,
                              a.normals, a.offsets, np.zeros(a.work_size),
                              fault_table((), self), a.B, a.offsets, gp, bp)

    def allocate(self, tau, rpy=(0.0, 0.0, 0.0), pq=(0.0, 0.0)) -> tuple[np.ndarray, float]:
        """(set-points (n,), saturation scale s) for the body command ``tau`` (4,)."""
        ctrl, wd = np.zeros(self.n), np.zeros(6)
        s = E.thrusters_command(self.kernel_args(), np.ascontiguousarray(tau, dtype=float),
                                np.ascontiguousarray(rpy, dtype=float), float(pq[0]),
                                float(pq[1]), wd, ctrl)
        return ctrl, float(s)

    def wrench(self, thrust) -> np.ndarray:
        """(6,) body wrench of the thrusts ``thrust`` (n,)."""
        out = np.zeros(6)
        E.thrusters_wrench(np.ascontiguousarray(self.B), np.ascontiguousarray(thrust,
                                                                               dtype=float), out)
        return out

