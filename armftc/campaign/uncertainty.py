"""Uncertainty model of the robustness campaigns: the plant's parameters, the
disturbance amplitude and the initial pose drawn around the nominal, once per run.

Each uncertain quantity has a distribution of its offset x on [-h, +h] (h the half-width):

* ``"uniform"``: x ~ U(-h, +h);
* ``"normal"``: x ~ N(0, sigma^2) truncated exactly to [-h, +h] (rejection sampling), sigma in
  the units of h.

Quantities (``QUANTITIES``; a vector quantity draws its axes independently, in Fossen's order
surge, sway, heave, roll, pitch, yaw for the 6-tuples of ``AUVParams``):

=====================  ========  =====  ==================================================
name                   kind      axes   drawn value
=====================  ========  =====  ==================================================
``mass``               relative  1      m = m0 (1 + x), kg
``inertia``            relative  3      I_i = I0_i (1 + x_i), kg m^2 (about the CG)
``added_mass``         relative  6      nominal_i (1 + x_i), kg or kg m^2
``linear_damping``     relative  6      nominal_i (1 + x_i), N s/m or N m s/rad
``quadratic_damping``  relative  6      nominal_i (1 + x_i), N s^2/m^2 or N m s^2/rad^2
``bg``                 absolute  1      BG = BG0 + x, m, BG = -cg[2] (CG below the CB)
``buoyancy``           absolute  1      buoyancy excess B - W = e0 + x, N
``disturbance_scale``  relative  1      factor 1 + x on the disturbance amplitude
``initial_pose``       absolute  4      offset x of the initial [x, y, z, psi], m and rad
=====================  ========  =====  ==================================================

Signs and conventions:

* ``bg``: the body origin is the centre of buoyancy and z points up, so the CG sits at
  cg[2] = -BG (nominal -0.061 m, BG0 = 0.061 m). A positive x *lowers* the CG (more BG, a
  stiffer restoring moment W BG per radian); the drawn cg[2] is cg0[2] - x. cg[0], cg[1] stay.
* ``buoyancy``: the excess e = B - W is the net upward heave force at rest; e0 = 0 when the
  nominal ``buoyancy`` is None (B = W). The drawn plant has B = W + e0 + x with W its *drawn*
  weight, and a mass draw keeps the nominal excess (B = W + e0): mass uncertainty is an
  inertial error, the trim error is this quantity. A nominal ``buoyancy`` of None with
  a zero excess stays None (neutral at any drawn mass). ``Uncertainty.check`` rejects a
  table that could make B negative.
* ``inertia``: a draw whose moments violate the triangle inequality (no real body has them,
  ``AUVParams`` rejects them) is redrawn, so the inertia factors follow the declared
  distribution conditioned on a physical body. With the defaults (10, 30, 30) this can happen
  only for half-widths above 1/7 (I_x + I_y >= I_z is tight: 10 + 30 vs 30).
* ``initial_pose``: ``Draw.values`` holds the offsets (the nominal pose belongs to the
  reference, not to the vehicle); every other entry holds the drawn value itself.

A random **thruster fault** (``[uncertainty.thruster_fault]``, vehicles with thrusters only):
with probability ``probability`` (default 1) one of ``thrusters`` (names of the MJCF's
actuators, drawn uniformly) takes the fault ``kind`` (``"failure"`` by default, or
``"loss:V"``, ``"stuck:V"``, ``"bias:V"`` as in :mod:`armftc.vehicles.faults`) at a time
drawn uniformly in ``start = [t0, t1]`` s, for ``duration`` s (default: to the end). Its
columns are ``fault_thruster`` (the index in ``thrusters``, -1 for none) and ``fault_start``
(s, NaN for none); ``Draw.fault`` is the :class:`~armftc.vehicles.faults.ThrusterFault`.
``scaled(level)`` leaves it as it is.

Random stream: ``Uncertainty.draw`` takes exactly one integer from the caller's generator per
draw, whatever the table, and gives each quantity its own generator,
``SeedSequence(that integer, spawn_key=<bytes of the quantity's name>)``. So a draw is a
function of the generator's state alone; adding, removing or changing a quantity never shifts
the draws of the others; and ``scaled(level)`` of the same stream gives offsets exactly
proportional to the level (common random numbers across an uncertainty sweep: the truncated
normal is sampled in units of sigma on [-h/sigma, h/sigma], which the scaling leaves alone).
Quantities are applied and listed (``Uncertainty.columns``) in the canonical order of
``QUANTITIES``; since the streams are keyed by name, that order does not affect any value.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

from armftc.model.params import AUVParams

__all__ = ["QUANTITIES", "DISTRIBUTIONS", "QuantitySpec", "FaultSpec", "Uncertainty", "Draw"]

#: name -> (kind, number of axes), in the canonical order. "relative": factor 1 + x (give the
#: half-width with the key "relative", a fraction, < 1); "absolute": nominal + x ("absolute",
#: in the quantity's unit).
QUANTITIES: dict[str, tuple[str, int]] = {
    "mass": ("relative", 1),
    "inertia": ("relative", 3),
    "added_mass": ("relative", 6),
    "linear_damping": ("relative", 6),
    "quadratic_damping": ("relative", 6),
    "bg": ("absolute", 1),
    "buoyancy": ("absolute", 1),
    "disturbance_scale": ("relative", 1),
    "initial_pose": ("absolute", 4),
}
DISTRIBUTIONS = ("uniform", "normal")
_TABLE_KEYS = ("relative", "absolute", "distribution", "sigma")
_INERTIA_TRIES = 1000


def _numbers(where: str, what: str, value, size: int) -> tuple[float, ...]:
    """One number (the same for every axis) or a list of ``size`` numbers, as floats."""
    items = list(value) if isinstance(value, (list, tuple)) else [value]
    if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in items):
        raise ValueError(f"{where}: {what} must be a number or a list of {size} numbers, "
                         f"got {value!r}")
    if isinstance(value, (list, tuple)) and len(items) != size:
        raise ValueError(f"{where}: {what} needs {size} values (one per axis) or one number, "
                         f"got a list of {len(items)}")
    out = tuple(float(v) for v in items) * (size if len(items) == 1 else 1)
    if not all(math.isfinite(v) for v in out):
        raise ValueError(f"{where}: {what} must be finite, got {value!r}")
    return out


def _truncated_standard_normal(a: float, rng: np.random.Generator) -> float:
    """z ~ N(0, 1) conditioned on |z| <= a (a >= 0), exactly, by rejection.

    For a >= 1 the proposal is N(0, 1) (acceptance >= 68 %); below, U(-a, a) accepted with
    probability exp(-z^2 / 2) (acceptance >= 60 %). a = 0 gives 0.
    """
    if a >= 1.0:
        while True:
            z = rng.standard_normal()
            if abs(z) <= a:
                return z
    while True:
        z = a * rng.uniform(-1.0, 1.0)
        if rng.random() < math.exp(-0.5 * z * z):
            return z


@dataclasses.dataclass(frozen=True)
class QuantitySpec:
    """Distribution of one uncertain quantity's offset x (see the module docstring).

    ``half_width`` and ``sigma`` have one entry per axis, in the quantity's unit (a fraction
    of the nominal for a relative quantity). ``sigma`` is given only for "normal"; it may be
    0 only where the half-width is 0 (the point mass that ``Uncertainty.scaled(0)`` makes).
    """

    name: str
    half_width: tuple[float, ...]
    distribution: str = "uniform"
    sigma: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.name not in QUANTITIES:
            raise ValueError(f"unknown uncertain quantity {self.name!r}; expected one of "
                             f"{', '.join(QUANTITIES)}")
        where, (kind, size) = f"uncertainty.{self.name}", QUANTITIES[self.name]
        h = _numbers(where, "half-width", self.half_width, size)
        object.__setattr__(self, "half_width", h)
        if any(v < 0 for v in h):
            raise ValueError(f"{where}: half-width must be >= 0, got {list(h)}")
        if kind == "relative" and any(v >= 1 for v in h):
            raise ValueError(f"{where}: relative half-width must be < 1 (the factor 1 + x "
                             f"must stay positive), got {list(h)}")
        if self.distribution not in DISTRIBUTIONS:
            raise ValueError(f"{where}: unknown distribution {self.distribution!r}; expected "
                             f"one of {', '.join(DISTRIBUTIONS)}")
        if self.distribution == "uniform":
            if self.sigma is not None:
                raise ValueError(f"{where}: 'sigma' is for distribution = \"normal\" only")
            return
        if self.sigma is None:
            raise ValueError(f"{where}: distribution \"normal\" needs 'sigma' (the standard "
                             "deviation, in the units of the half-width)")
        s = _numbers(where, "sigma", self.sigma, size)
        object.__setattr__(self, "sigma", s)
        if any(si < 0 or (si == 0 and hi > 0) for si, hi in zip(s, h)):
            raise ValueError(f"{where}: sigma must be > 0, got {list(s)}")

    @property
    def kind(self) -> str:
        """"relative" (factor 1 + x) or "absolute" (nominal + x)."""
        return QUANTITIES[self.name][0]

    @property
    def columns(self) -> tuple[str, ...]:
        """Keys of this quantity in ``Draw.values``: the name, or name_0, name_1, ..."""
        size = QUANTITIES[self.name][1]
        return (self.name,) if size == 1 else tuple(f"{self.name}_{i}" for i in range(size))

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """One draw of the offsets x, shape (axes,), each within [-h, +h]."""
        h = np.asarray(self.half_width)
        if self.distribution == "uniform":
            return h * rng.uniform(-1.0, 1.0, size=h.size)
        s = np.asarray(self.sigma)
        z = np.array([_truncated_standard_normal(hi / si if si > 0 else 0.0, rng)
                      for hi, si in zip(h, s)])
        return np.clip(s * z, -h, h)   # s (h / s) may exceed h by an ulp

    def scaled(self, level: float) -> QuantitySpec:
        sigma = None if self.sigma is None else tuple(level * v for v in self.sigma)
        return QuantitySpec(self.name, tuple(level * v for v in self.half_width),
                            self.distribution, sigma)


@dataclasses.dataclass(frozen=True)
class FaultSpec:
    """The random thruster fault of ``[uncertainty.thruster_fault]`` (module docstring)."""

    thrusters: tuple[str, ...]
    start: tuple[float, float]
    kind: str = "failure"
    duration: float | None = None
    probability: float = 1.0

    def __post_init__(self) -> None:
        from armftc.vehicles.faults import parse_fault
        where = "uncertainty.thruster_fault"
        th = self.thrusters
        if not (isinstance(th, (list, tuple)) and th and all(isinstance(n, str) and n
                                                             for n in th)):
            raise ValueError(f"{where}: thrusters: expected a list of thruster names, got "
                             f"{th!r}")
        if len(set(th)) != len(th):
            raise ValueError(f"{where}: thrusters: a name is given twice in {list(th)}")
        object.__setattr__(self, "thrusters", tuple(th))
        st = self.start
        if not (isinstance(st, (list, tuple)) and len(st) == 2 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                for v in st) and 0 <= st[0] <= st[1]):
            raise ValueError(f"{where}: start: expected [t0, t1] s with 0 <= t0 <= t1, got "
                             f"{st!r}")
        object.__setattr__(self, "start", (float(st[0]), float(st[1])))
        d = self.duration
        if d is not None and not (isinstance(d, (int, float)) and not isinstance(d, bool)
                                  and math.isfinite(d) and d > 0):
            raise ValueError(f"{where}: duration: expected seconds > 0, got {d!r}")
        pr = self.probability
        if isinstance(pr, bool) or not isinstance(pr, (int, float)) or not 0 <= pr <= 1:
            raise ValueError(f"{where}: probability: expected a number in [0, 1], got {pr!r}")
        try:
            parse_fault(f"{th[0]}={self.kind}@0")        # the kind and its value
        except ValueError as exc:
            raise ValueError(f"{where}: kind {self.kind!r}: {exc}") from None

    @classmethod
    def from_table(cls, table) -> "FaultSpec":
        where = "uncertainty.thruster_fault"
        if not isinstance(table, Mapping):
            raise ValueError(f"{where}: expected a table (thrusters, start, kind, duration, "
                             f"probability), got {table!r}")
        keys = ("thrusters", "start", "kind", "duration", "probability")
        extra = [k for k in table if k not in keys]
        if extra:
            raise ValueError(f"{where}: unknown key {extra[0]!r}; expected {', '.join(keys)}")
        for k in ("thrusters", "start"):
            if k not in table:
                raise ValueError(f"{where}: missing '{k}'")
        return cls(**{k: table[k] for k in keys if k in table})

    def to_table(self) -> dict:
        out = {"thrusters": list(self.thrusters), "start": list(self.start), "kind": self.kind,
               "probability": self.probability}
        if self.duration is not None:
            out["duration"] = self.duration
        return out

    def draw(self, rng: np.random.Generator):
        """(the ThrusterFault or None, its column values), from ``rng`` alone."""
        from armftc.vehicles.faults import parse_fault
        u, pick, when = rng.random(), int(rng.integers(len(self.thrusters))), \
            float(rng.uniform(self.start[0], self.start[1]))
        if not u < self.probability:
            return None, {"fault_thruster": -1.0, "fault_start": math.nan}
        name = self.thrusters[pick]
        f = parse_fault(f"{name}={self.kind}@0")
        f = dataclasses.replace(f, start=when, end=math.inf if self.duration is None
                                else when + self.duration)
        return f, {"fault_thruster": float(pick), "fault_start": when}


@dataclasses.dataclass(frozen=True, eq=False)
class Draw:
    """One run's draw: the plant's parameters and the run's other uncertain inputs.

    ``params`` go to the plant only (controllers keep the nominal). ``disturbance_scale``
    multiplies the disturbance amplitude (1 when not uncertain); ``eta0_offset`` (4,) is
    added to the initial [x, y, z, psi] (m, m, m, rad; zeros when not uncertain). ``values``
    holds, for the uncertain quantities only, their drawn values under the column names of
    ``Uncertainty.columns`` (see the module docstring for units and signs).
    """

    params: AUVParams
    disturbance_scale: float
    eta0_offset: np.ndarray
    values: dict[str, float]
    fault: object = None      # a ThrusterFault (armftc.vehicles.faults) or None


@dataclasses.dataclass(frozen=True)
class Uncertainty:
    """The uncertain quantities of a campaign; ``Uncertainty()`` is the nominal vehicle."""

    quantities: tuple[QuantitySpec, ...] = ()
    fault: FaultSpec | None = None

    def __post_init__(self) -> None:
        names = [q.name for q in self.quantities]
        if len(set(names)) != len(names):
            raise ValueError(f"uncertainty: a quantity is given twice in {names}")
        order = list(QUANTITIES)
        object.__setattr__(self, "quantities", tuple(
            sorted(self.quantities, key=lambda q: order.index(q.name))))

    @classmethod
    def none(cls) -> Uncertainty:
        """No uncertainty: every draw is the nominal vehicle, with ``values`` empty."""
        return cls()

    @classmethod
    def from_table(cls, table: Mapping) -> Uncertainty:
        """Parse a TOML-like table, e.g. ``{"mass": {"relative": 0.2}, "bg": {"absolute":
        0.02}, "added_mass": {"relative": 0.2, "distribution": "normal", "sigma": 0.1}}``.

        Each entry has the half-width under "relative" (multiplicative quantities, a fraction)
        or "absolute" (the others, in the quantity's unit), one number or a list of one per
        axis; "distribution" ("uniform", the default, or "normal"); "sigma" (with "normal"
        only, > 0, units of the half-width). Raises ValueError with one line otherwise.
        """
        if not isinstance(table, Mapping):
            raise ValueError(f"uncertainty: expected a table of quantities, got {table!r}")
        specs = []
        fault = None
        for name, entry in table.items():
            if name == "thruster_fault":
                fault = FaultSpec.from_table(entry)
                continue
            if name not in QUANTITIES:
                raise ValueError(f"unknown uncertain quantity {name!r}; expected one of "
                                 f"{', '.join(QUANTITIES)}")
            where, kind = f"uncertainty.{name}", QUANTITIES[name][0]
            other = "absolute" if kind == "relative" else "relative"
            if not isinstance(entry, Mapping):
                raise ValueError(f"{where}: expected a table such as {{{kind} = ...}}, "
                                 f"got {entry!r}")
            extra = [k for k in entry if k not in _TABLE_KEYS]
            if extra:
                raise ValueError(f"{where}: unknown key {extra[0]!r}; expected {kind}, "
                                 "distribution, sigma")
            if other in entry:
                what = "multiplicative" if kind == "relative" else "additive"
                raise ValueError(f"{where} is {what}: give its half-width as '{kind}', "
                                 f"not '{other}'")
            if kind not in entry:
                raise ValueError(f"{where}: missing '{kind}' (the half-width)")
            sigma = entry.get("sigma")
            if sigma is not None and entry.get("distribution") == "normal":
                # QuantitySpec allows sigma = 0 for a zero half-width (scaled(0)); a table not.
                values = sigma if isinstance(sigma, (list, tuple)) else [sigma]
                if any(isinstance(v, (int, float)) and not isinstance(v, bool) and v <= 0
                       for v in values):
                    raise ValueError(f"{where}: sigma must be > 0, got {sigma!r}")
            specs.append(QuantitySpec(name, entry[kind], entry.get("distribution", "uniform"),
                                      sigma))
        return cls(tuple(specs), fault)

    def to_table(self) -> dict:
        """The table that ``from_table`` reads back into this object."""
        out = {}
        for q in self.quantities:
            one = (lambda v: v[0]) if len(q.half_width) == 1 else list
            entry = {q.kind: one(q.half_width), "distribution": q.distribution}
            if q.sigma is not None:
                entry["sigma"] = one(q.sigma)
            out[q.name] = entry
        if self.fault is not None:
            out["thruster_fault"] = self.fault.to_table()
        return out

    @property
    def columns(self) -> tuple[str, ...]:
        """Keys of ``Draw.values``, in the canonical order (the fault's last)."""
        return tuple(c for q in self.quantities for c in q.columns) + (
            ("fault_thruster", "fault_start") if self.fault is not None else ())

    def scaled(self, level: float) -> Uncertainty:
        """Every half-width and sigma times ``level`` >= 0 (0: the nominal; 2: twice the
        spread). A relative half-width that reaches 1 raises ValueError."""
        if isinstance(level, bool) or not isinstance(level, (int, float)) \
                or not math.isfinite(level) or level < 0:
            raise ValueError(f"uncertainty level must be a finite number >= 0, got {level!r}")
        return Uncertainty(tuple(q.scaled(float(level)) for q in self.quantities), self.fault)

    def check(self, nominal: AUVParams) -> None:
        """Raise ValueError if some draw around ``nominal`` could be no valid vehicle: the
        buoyancy B = W + e0 + x must stay >= 0 at the bounds of mass and buoyancy."""
        specs = {q.name: q for q in self.quantities}
        if "buoyancy" not in specs:
            return
        h_m = specs["mass"].half_width[0] if "mass" in specs else 0.0
        h_b = specs["buoyancy"].half_width[0]
        e0 = 0.0 if nominal.buoyancy is None else nominal.buoyancy - nominal.weight
        low = nominal.weight * (1.0 - h_m) + e0 - h_b
        if low < 0:
            raise ValueError(f"uncertainty.buoyancy: half-width {h_b:g} N lets the buoyancy "
                             f"drop to {low:.3g} N < 0 (weight {nominal.weight:g} N)")

    def draw(self, nominal: AUVParams, rng: np.random.Generator) -> Draw:
        """One draw around ``nominal``: takes exactly one integer from ``rng``, whatever the
        table (module docstring, "Random stream"), and returns a valid ``AUVParams``."""
        self.check(nominal)
        root = int(rng.integers(2 ** 63))
        changes: dict = {}
        values: dict[str, float] = {}
        scale, offset, buoyancy_x = 1.0, np.zeros(4), None
        for q in self.quantities:
            sub = np.random.default_rng(
                np.random.SeedSequence(root, spawn_key=tuple(q.name.encode())))
            x = q.sample(sub)
            if q.name == "inertia":
                for _ in range(_INERTIA_TRIES):
                    ix, iy, iz = np.asarray(nominal.inertia) * (1.0 + x)
                    if ix + iy >= iz and iy + iz >= ix and ix + iz >= iy:
                        break
                    x = q.sample(sub)
                else:
                    raise ValueError(f"uncertainty.inertia: none of {_INERTIA_TRIES} draws "
                                     "satisfies the triangle inequality of the moments")
            if q.name == "mass":
                drawn = nominal.mass * (1.0 + x)
                changes["mass"] = float(drawn[0])
            elif q.name in ("inertia", "added_mass", "linear_damping", "quadratic_damping"):
                drawn = np.asarray(getattr(nominal, q.name)) * (1.0 + x)
                changes[q.name] = tuple(float(v) for v in drawn)
            elif q.name == "bg":
                cg = nominal.cg
                changes["cg"] = (cg[0], cg[1], cg[2] - float(x[0]))
                drawn = [-changes["cg"][2]]
            elif q.name == "buoyancy":
                buoyancy_x = float(x[0])
                e0 = 0.0 if nominal.buoyancy is None else nominal.buoyancy - nominal.weight
                drawn = [e0 + buoyancy_x]
            elif q.name == "disturbance_scale":
                scale = 1.0 + float(x[0])
                drawn = [scale]
            else:  # initial_pose
                offset = x.astype(float)
                drawn = offset
            values.update(zip(q.columns, (float(v) for v in drawn)))
        weight = changes.get("mass", nominal.mass) * nominal.gravity    # drawn W
        if nominal.buoyancy is None:    # None = neutral at any mass; an excess x makes B
            if buoyancy_x:
                changes["buoyancy"] = weight + buoyancy_x
        elif buoyancy_x is not None or "mass" in changes:
            # B = drawn W + e0 + x, written so that an undrawn mass leaves B0 + x exactly
            changes["buoyancy"] = (nominal.buoyancy + (weight - nominal.weight)
                                   + (buoyancy_x or 0.0))
        params = dataclasses.replace(nominal, **changes) if changes else nominal
        offset.setflags(write=False)
        fault = None
        if self.fault is not None:
            fault, cols = self.fault.draw(np.random.default_rng(
                np.random.SeedSequence(root, spawn_key=tuple(b"thruster_fault"))))
            values.update(cols)
        return Draw(params, scale, offset, values, fault)
