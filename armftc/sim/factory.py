"""The pieces of a run that name a vehicle: its preset, its helix, its actuators and the water,
built the same way by ``helix.py``, ``compare.py``, campaigns and batches.

    plant, vehicle = make_vehicle_plant("mujoco", vehicle="bluerov2-heavy",
                                        actuators="thrusters", current=(0.2, 0.0, 0.0))
    reference = preset("bluerov2-heavy").helix
"""

from __future__ import annotations

import dataclasses

from armftc.model.params import AUVParams
from armftc.vehicles import ACTUATORS
from armftc.vehicles.presets import preset

__all__ = ["PlantOptions", "plant_builder", "make_vehicle_plant", "ACTUATORS"]


@dataclasses.dataclass(frozen=True)
class PlantOptions:
    """How a plant is built beyond its name and parameters: the vehicle preset (its MJCF),
    an MJCF file instead (``model``), the actuators ("ideal" or "thrusters"), the roll and
    pitch hold gains (thrusters only), and the water's current (world m/s, optionally a
    Gauss-Markov variation: time constant s and standard deviation m/s, seeded)."""

    vehicle: str = "paper"
    model: object = None
    actuators: str = "ideal"
    hold: tuple[float, float] | None = None
    current: tuple[float, float, float] | None = None
    current_tau: float | None = None
    current_sigma: float = 0.0
    seed: int = 0
    faults: tuple = ()
    fault_aware: bool = False

    def __post_init__(self):
        preset(self.vehicle)                # ValueError naming the presets
        if self.actuators not in ACTUATORS:
            raise ValueError(f"unknown actuators {self.actuators!r}; expected one of "
                             f"{', '.join(ACTUATORS)}")
        if self.hold is not None and self.actuators != "thrusters":
            raise ValueError("the roll and pitch hold acts through the thrusters: it needs "
                             "actuators 'thrusters'")
        if self.current_tau is not None and self.current is None:
            object.__setattr__(self, "current", (0.0, 0.0, 0.0))
        from armftc.vehicles.faults import as_faults
        object.__setattr__(self, "faults", as_faults(self.faults))
        if (self.faults or self.fault_aware) and self.actuators != "thrusters":
            raise ValueError("thruster faults and the fault-aware allocation act on the "
                             "thrusters: they need actuators 'thrusters'")
        if self.fault_aware not in (True, False):
            raise ValueError(f"fault_aware: expected true or false, got {self.fault_aware!r}")

    def with_faults(self, plant):
        """``plant`` with these options' thruster faults and allocation (armftc.vehicles.faults)."""
        if self.faults or self.fault_aware:
            plant.set_faults(self.faults, aware=self.fault_aware)
        return plant

    def current_model(self):
        from armftc.model.environment import Current
        if self.current is None:
            return None
        return Current(self.current, time_constant=self.current_tau, sigma=self.current_sigma,
                       seed=self.seed)

    def thrusters(self, vehicle):
        """The thrusters of every plant: the 6-DOF model's (``vehicle`` when it is a 6-DOF
        one, as for the 6-DOF and the simplified plant, else the preset's 6-DOF MJCF), whose
        allocation every plant shares; None with the ideal actuator."""
        from armftc.vehicles.actuators import Thrusters
        from armftc.vehicles.vehicle import Vehicle
        if self.actuators != "thrusters":
            return None
        six = vehicle if (vehicle is not None and vehicle.layout == "free") else \
            Vehicle.preset(self.vehicle, dof=6)
        return Thrusters.from_vehicle(six, hold=self.hold)


def plant_builder(plant: str, params: AUVParams | None = None, *, dt: float = 1e-3,
                  options: PlantOptions | None = None, disturbance=None,
                  per_thread: bool = False, physics_only: bool = False):
    """``(build, vehicle)``: the one way every command, campaign and batch makes a plant.

    ``build(p)`` returns a plant of ``plant`` (a name of :data:`armftc.plants.PLANTS`) for
    the vehicle parameters ``p``, with the options' actuators and current; ``vehicle`` is
    the MJCF vehicle it simulates (for the simplified plant: the 6-DOF model it is drawn
    with and whose thrusters it allocates to), loaded with ``params`` (default: the
    preset's). ``per_thread``: the MuJoCo plants are built once per thread and given each
    ``p`` with ``set_params`` (what a batch does), instead of one plant per call.
    ``physics_only``: the MuJoCo plants step :meth:`Vehicle.physics_only` (the same
    numbers, bit for bit, from a model of kilobytes; nothing to render it with), where the
    plants are many and never drawn: a batch, the lockstep engine, the environments.
    """
    from armftc.plants import PLANTS, make_plant
    from armftc.vehicles.vehicle import Vehicle

    opts = PlantOptions() if options is None else options
    if not isinstance(opts, PlantOptions):
        raise ValueError(f"options: expected armftc.sim.factory.PlantOptions, got "
                         f"{type(opts).__name__}")
    if plant not in PLANTS:
        raise ValueError(f"unknown plant {plant!r}; expected one of {', '.join(PLANTS)}")
    params = preset(opts.vehicle).params if params is None else params
    dof = 4 if plant == "mujoco-4dof" else 6
    model = preset(opts.vehicle).models[dof] if opts.model is None else opts.model
    vehicle = Vehicle.load(model, params=params)   # model names its file: dof chose it
    thrusters, current = opts.thrusters(vehicle), opts.current_model()
    if plant == "simplified":
        def build(p):
            return opts.with_faults(make_plant("simplified", p, dt=dt, disturbance=disturbance,
                                               thrusters=thrusters, current=current))
        return build, vehicle

    stepped = vehicle.physics_only() if physics_only else vehicle

    def fresh():
        return opts.with_faults(make_plant(plant, dt=dt, vehicle=stepped,
                                           disturbance=disturbance, thrusters=thrusters,
                                           current=current))
    if not per_thread:
        def build(p):
            made = fresh()
            if p is not vehicle.params:
                made.set_params(p)
            return made
        return build, vehicle
    import threading
    local = threading.local()

    def build(p):
        mine = getattr(local, "plant", None)
        if mine is None:
            mine = local.plant = fresh()
        if p is not mine.params:
            mine.set_params(p)
        return mine
    return build, vehicle


def make_vehicle_plant(plant: str, params: AUVParams | None = None, *, dt: float = 1e-3,
                       options: PlantOptions | None = None, disturbance=None, **kw):
    """(plant, vehicle) for the plant name and ``options`` (or ``PlantOptions(**kw)``):
    ``params`` default to the preset's; the vehicle (an :class:`armftc.Vehicle`, also for
    the simplified plant, which is drawn with it) carries the MJCF and ``params``."""
    build, vehicle = plant_builder(plant, params, dt=dt, disturbance=disturbance,
                                   options=PlantOptions(**kw) if options is None else options)
    return build(vehicle.params), vehicle
