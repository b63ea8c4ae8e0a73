"""The vehicle presets, one entry each: its parameters with their source, its MJCF files, the
helix it flies by default, the disturbance of its runs and its roll and pitch hold gains.
Every other part of armftc (``--vehicle``, campaigns' ``vehicle`` factor, the plant factory,
batches) reads them from :data:`VEHICLES`.

    from armftc.vehicles.presets import preset
    rov = preset("bluerov2-heavy")
    rov.params.mass, rov.models[6], rov.helix.omega, rov.hold    # 13.5, 'bluerov2_heavy.xml', ...
"""

from __future__ import annotations

import dataclasses
import math
import types
from typing import Mapping

from armftc.model.params import AUVParams
from armftc.model.references import Helix

__all__ = ["VehiclePreset", "VEHICLES", "PRESETS", "preset"]


@dataclasses.dataclass(frozen=True)
class VehiclePreset:
    """One vehicle: ``params`` (what the plant simulates and the known-parameter law is told),
    ``models`` (plant dof -> MJCF file name among the package's models), ``helix`` (its
    default reference), ``disturbance`` (the default disturbance of its runs: "paper" or
    "none"), ``hold`` (roll and pitch hold gains kp N m/rad, kd N m s/rad of
    ``--roll-pitch-hold`` without a value; None where it has no thrusters to hold with) and
    ``source`` (where the numbers come from)."""

    name: str
    params: AUVParams
    models: Mapping[int, str]
    helix: Helix
    disturbance: str
    hold: tuple[float, float] | None
    source: str

    def hold_gains(self) -> tuple[float, float]:
        """``hold``, or a ValueError where the vehicle has none (it has no thrusters)."""
        if self.hold is None:
            raise ValueError(f"vehicle {self.name!r} has no hold gains (it has no thrusters)")
        return self.hold


PAPER = VehiclePreset(
    name="paper",
    params=AUVParams(),
    models=types.MappingProxyType({6: "auv.xml", 4: "auv_4dof.xml"}),
    # 2 m radius at 0.5 rad/s (1 m/s along the path), climbing 0.1 m/s, yawing 0.5 rad/s
    helix=Helix(),
    disturbance="paper",
    hold=None,
    source="Wu (2022), Sensors 22(12):4523, Table 1, plus the project's 6-DOF defaults "
           "(docs/model.md section 9)")

# BlueROV2 Heavy, von Benzon, Fossen, Galeazzi et al., "An Open-Source Benchmark Simulator:
# Control of a BlueROV2 Underwater Robot", J. Mar. Sci. Eng. 10(12):1898, 2022, Table A1, as
# transcribed in the simulator's public MATLAB code (BlueROV2 Heavy configuration file):
# rho = 1000 kg/m^3, m = 13.5 kg, V = 0.0134 m^3, I = (0.26, 0.23, 0.37) kg m^2, the CB 0.01 m
# above the CG, added mass and drag as below. Their g = 9.82 m/s^2; armftc keeps 9.81 for
# every vehicle, so B = rho g V = 131.45 N against W = 132.44 N: 0.98 N heavy in water.
BLUEROV2_WATER_DENSITY = 1000.0           # kg/m^3
BLUEROV2_VOLUME = 0.0134                  # m^3, displaced volume
# T200 thrusters at 16 V (Blue Robotics, T200 technical details): 5.25 kgf forward, 4.1 kgf
# reverse; the thrust limits of models/bluerov2_actuators.xml.
T200_FORWARD = 51.5                       # N
T200_REVERSE = 40.2                       # N


def _bluerov2_heavy() -> AUVParams:
    """Its ``tau_max`` is what the eight T200 thrusters of ``models/bluerov2_heavy.xml``
    deliver along each of X, Y, Z and N alone, in both directions (the 45 degree horizontal
    four: X = Y = sqrt(2) (F + R), N = sqrt(2) (F + R) (0.156 + 0.111); the vertical four:
    Z = 2 (F + R), F and R the forward and reverse thrust), so that the ideal actuator clips
    where the thrusters would (tests/test_bluerov2.py checks it against the allocation)."""
    g = 9.81
    fr = T200_FORWARD + T200_REVERSE
    c = math.sqrt(2.0)
    return AUVParams(
        mass=13.5, inertia=(0.26, 0.23, 0.37),
        added_mass=(6.36, 7.12, 18.68, 0.189, 0.135, 0.222),
        linear_damping=(13.7, 0.0, 33.0, 0.0, 0.8, 0.0),
        quadratic_damping=(141.0, 217.0, 190.0, 1.19, 0.47, 1.5),
        cg=(0.0, 0.0, -0.01),
        buoyancy=BLUEROV2_WATER_DENSITY * g * BLUEROV2_VOLUME,
        tau_max=(c * fr, c * fr, 2.0 * fr, c * fr * (0.156 + 0.111)),
        gravity=g)


BLUEROV2_HEAVY = VehiclePreset(
    name="bluerov2-heavy",
    params=_bluerov2_heavy(),
    models=types.MappingProxyType({6: "bluerov2_heavy.xml", 4: "bluerov2_heavy_4dof.xml"}),
    # the paper's helix at half the rates (0.5 m/s along the path, 0.05 m/s climb, 0.25 rad/s
    # yaw): its quadratic drag (141 and 217 N s^2/m^2 in surge and sway) would need 141 N at
    # the paper's 1 m/s, more than the 130 N its thrusters give along X; at 0.5 m/s, with
    # 0.2 m/s of current on top, the drag stays within about 110 N
    helix=Helix(radius=2.0, omega=0.25, climb_rate=0.05, yaw_rate=0.25),
    disturbance="none",
    # roll inertia with added mass 0.45 kg m^2: a natural frequency of about 6.7 rad/s,
    # damping ratio 0.8
    hold=(20.0, 5.0),
    source="von Benzon et al. (2022), J. Mar. Sci. Eng. 10(12):1898, Table A1; Blue "
           "Robotics T200 technical details (models/README.md)")

#: Every vehicle preset by name (``--vehicle``, a campaign's ``vehicle`` factor).
VEHICLES: Mapping[str, VehiclePreset] = types.MappingProxyType(
    {v.name: v for v in (PAPER, BLUEROV2_HEAVY)})
#: Their names, in order.
PRESETS = tuple(VEHICLES)


def preset(name: str) -> VehiclePreset:
    """The preset called ``name``; ValueError naming the presets for any other name."""
    try:
        return VEHICLES[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown vehicle {name!r}; expected one of {', '.join(PRESETS)}") \
            from None
