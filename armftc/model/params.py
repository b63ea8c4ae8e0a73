"""Physical parameters of the AUV (paper Table 1 plus the project's 6-DOF defaults).

Degree-of-freedom order for every 6-tuple is Fossen's: surge, sway, heave, roll, pitch, yaw
(X, Y, Z, K, M, N). The 4-DOF model uses the surge, sway, heave and yaw entries.

Table 1 of Wu (2022) lists hydrodynamic derivatives as magnitudes. With Fossen's signs
(X_udot < 0, X_u < 0, ...) every entry below is the positive magnitude that *adds* to the
inertia or *opposes* the motion. See ``docs/model.md`` sections 2 and 9 (assumptions).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = ["AUVParams", "DOF4"]

#: Indices of surge, sway, heave and yaw inside a 6-DOF vector.
DOF4 = (0, 1, 2, 5)


def _check_tuple(name: str, value, length: int, *, positive: bool = False,
                 nonnegative: bool = False, owner: str = "AUVParams.") -> tuple[float, ...]:
    """``value`` as a tuple of ``length`` finite floats (> 0, >= 0 if asked), else a
    ValueError naming ``owner + name``."""
    name = owner + name
    try:
        values = tuple(float(v) for v in value)
    except TypeError:
        raise ValueError(
            f"{name}: expected a sequence of {length} numbers, got {value!r}") from None
    if len(values) != length:
        raise ValueError(
            f"{name}: expected {length} values, got {len(values)} ({value!r})")
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{name}: values must be finite, got {values}")
    if positive and any(v <= 0 for v in values):
        raise ValueError(f"{name}: values must be > 0, got {values}")
    if nonnegative and any(v < 0 for v in values):
        raise ValueError(f"{name}: values must be >= 0, got {values}")
    return values


@dataclasses.dataclass(frozen=True)
class AUVParams:
    """Rigid-body and hydrodynamic parameters of the vehicle.

    Frames: body frame x forward, y port, z up (FLU); the body origin is the centre of
    buoyancy and the hydrodynamic reference point. Vary a parameter with
    ``dataclasses.replace(params, linear_damping=(0,) * 6)``.
    """

    mass: float = 10.0                     # kg, rigid-body mass m
    inertia: tuple[float, float, float] = (10.0, 30.0, 30.0)
    # kg m^2, principal moments (I_x, I_y, I_z) about the centre of gravity, body axes.
    # I_z = 30 is Table 1; I_x, I_y are project defaults (the paper gives none).
    added_mass: tuple[float, ...] = (34.0, 75.0, 33.0, 10.0, 62.0, 62.0)
    # kg (surge, sway, heave) and kg m^2 (roll, pitch, yaw): -X_udot, -Y_vdot, -Z_wdot,
    # -K_pdot, -M_qdot, -N_rdot. Roll/pitch entries are project defaults.
    linear_damping: tuple[float, ...] = (6.0, 10.0, 7.0, 10.0, 14.0, 14.0)
    # N s/m (translation) and N m s/rad (rotation): -X_u, -Y_v, -Z_w, -K_p, -M_q, -N_r.
    quadratic_damping: tuple[float, ...] = (18.0, 4.0, 4.0, 10.0, 14.0, 14.0)
    # N s^2/m^2 and N m s^2/rad^2: -X_u|u|, ..., drag force = coeff * v |v|.
    cg: tuple[float, float, float] = (0.0, 0.0, -0.061)
    # m, centre of gravity in the body frame (0.061 m below the centre of buoyancy;
    # Table 1's "z_g = 6.1 m" read as 6.1 cm, docs/model.md section 2).
    buoyancy: float | None = None          # N, buoyancy force B; None = weight (neutral)
    tau_max: tuple[float, float, float, float] = (300.0, 300.0, 300.0, 300.0)
    # N, N, N, N m: symmetric saturation of the body-frame command [X, Y, Z, N].
    gravity: float = 9.81                  # m/s^2, magnitude of gravitational acceleration

    def __post_init__(self) -> None:
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        for name in ("mass", "gravity"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise ValueError(f"AUVParams.{name}: expected a finite number > 0, got {value!r}")
            set_(name, float(value))
        set_("inertia", _check_tuple("inertia", self.inertia, 3, positive=True))
        set_("added_mass", _check_tuple("added_mass", self.added_mass, 6, nonnegative=True))
        set_("linear_damping",
             _check_tuple("linear_damping", self.linear_damping, 6, nonnegative=True))
        set_("quadratic_damping",
             _check_tuple("quadratic_damping", self.quadratic_damping, 6, nonnegative=True))
        set_("cg", _check_tuple("cg", self.cg, 3))
        set_("tau_max", _check_tuple("tau_max", self.tau_max, 4, positive=True))
        if self.buoyancy is not None:
            b = self.buoyancy
            if not isinstance(b, (int, float)) or not math.isfinite(b) or b < 0:
                raise ValueError(
                    f"AUVParams.buoyancy: expected None or a finite number >= 0, got {b!r}")
            set_("buoyancy", float(b))
        ix, iy, iz = self.inertia
        if ix + iy < iz or iy + iz < ix or ix + iz < iy:
            raise ValueError(
                f"AUVParams.inertia: {self.inertia} violates the triangle inequality "
                "(I_x + I_y >= I_z and permutations) that any real body satisfies")

    # ----------------------------------------------------------------- derived values
    @property
    def weight(self) -> float:
        """W = m g in N."""
        return self.mass * self.gravity

    @property
    def buoyancy_force(self) -> float:
        """B in N (equal to the weight when ``buoyancy`` is None)."""
        return self.weight if self.buoyancy is None else self.buoyancy

    @property
    def inertia_origin(self) -> np.ndarray:
        """3x3 rigid-body inertia tensor about the body origin (parallel-axis theorem)."""
        r = np.asarray(self.cg)
        return np.diag(self.inertia) + self.mass * (r @ r * np.eye(3) - np.outer(r, r))

    @property
    def rigid_mass_matrix(self) -> np.ndarray:
        """6x6 rigid-body mass matrix M_RB about the body origin (Fossen 2011, eq. 3.44)."""
        m, r = self.mass, np.asarray(self.cg)
        skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
        out = np.zeros((6, 6))
        out[:3, :3] = m * np.eye(3)
        out[:3, 3:] = -m * skew
        out[3:, :3] = m * skew
        out[3:, 3:] = self.inertia_origin
        return out

    @property
    def mass_matrix(self) -> np.ndarray:
        """6x6 total mass matrix M = M_RB + M_A about the body origin."""
        return self.rigid_mass_matrix + np.diag(self.added_mass)

    # The 4-DOF (surge, sway, heave, yaw) restriction used by the paper's model.
    @property
    def m4(self) -> np.ndarray:
        """Diagonal of the 4-DOF inertia matrix M: [m - X_udot, m - Y_vdot, m - Z_wdot,
        I_z - N_rdot] = [44, 85, 43, 92] for the defaults."""
        a = self.added_mass
        m = self.mass
        return np.array([m + a[0], m + a[1], m + a[2], self.inertia[2] + a[5]])

    @property
    def d4_linear(self) -> np.ndarray:
        """Linear damping of surge, sway, heave, yaw."""
        return np.array([self.linear_damping[i] for i in DOF4])

    @property
    def d4_quadratic(self) -> np.ndarray:
        """Quadratic damping of surge, sway, heave, yaw."""
        return np.array([self.quadratic_damping[i] for i in DOF4])

    @property
    def tau_max_array(self) -> np.ndarray:
        return np.array(self.tau_max)


#: Each AUVParams field in words or symbols, per component, and its unit per component.
FIELD_LABELS = {
    "mass": (("m",), ("kg",)),
    "inertia": (("I_x", "I_y", "I_z"), ("kg m^2",) * 3),
    "added_mass": (("X_udot", "Y_vdot", "Z_wdot", "K_pdot", "M_qdot", "N_rdot"),
                   ("kg",) * 3 + ("kg m^2",) * 3),
    "linear_damping": (("X_u", "Y_v", "Z_w", "K_p", "M_q", "N_r"),
                       ("N s/m",) * 3 + ("N m s/rad",) * 3),
    "quadratic_damping": (("X_u|u|", "Y_v|v|", "Z_w|w|", "K_p|p|", "M_q|q|", "N_r|r|"),
                          ("N s^2/m^2",) * 3 + ("N m s^2/rad^2",) * 3),
    "cg": (("x_g", "y_g", "z_g"), ("m",) * 3),
    "buoyancy": (("B",), ("N",)),
    "tau_max": (("X_max", "Y_max", "Z_max", "N_max"), ("N", "N", "N", "N m")),
    "gravity": (("g",), ("m/s^2",)),
}


def field_label(field: str, index: int | None = None) -> str:
    """``added_mass``, 1 -> ``"Y_vdot [kg]"``: a parameter as an axis label, in symbols and
    units (magnitudes: the added-mass and damping entries are stored as -X_udot, ...)."""
    names, units = FIELD_LABELS[field]
    i = 0 if index is None else index
    return f"{names[i]} [{units[i]}]"

