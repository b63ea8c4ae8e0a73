"""armftc: ARM-FTC (Wu, Sensors 2022) and baselines for AUV trajectory tracking.

The controllers are designed on the paper's simplified 4-DOF model (surge, sway, heave,
yaw); the plants are that model (numpy) and MuJoCo bodies with 4 and 6 degrees of freedom.

Subpackages, from the bottom up (each may import only those below it):

* :mod:`armftc.engine`: the compiled kernels and the closed loop (imports nothing else);
* :mod:`armftc.model`: the paper's mathematics and the water;
* :mod:`armftc.vehicles`: MJCF vehicles, their parameters and thrusters;
* :mod:`armftc.plants`: the 4-DOF model and the MuJoCo bodies behind one interface;
* :mod:`armftc.controllers`: ARM-FTC, its known-parameter variant, RISE, users' laws;
* :mod:`armftc.sim`: the plant factory, single runs, batches, metrics and outcomes;
* :mod:`armftc.viz`: recordings, rendering and video;
* :mod:`armftc.campaign`: robustness campaigns;
* :mod:`armftc.apps`: the command-line programs.
"""

from armftc.model.params import AUVParams
from armftc.model.references import Helix, Constant, ReferenceSample
from armftc.model.disturbances import PaperDisturbance, NoDisturbance, make_disturbance
from armftc.errors import SimulationDivergedError
from armftc.plants import Plant, SimplifiedPlant, make_plant, PLANTS
from armftc.controllers import (ARMFTC, ARMFTCGains, Controller, KnownParameterFTC, RISE,
                                RISEGains, State, make_controller)
from armftc.model.regressor import known_phi, regressor
from armftc.sim.runner import RunOptions, SimulationResult, simulate
from armftc.vehicles.presets import VEHICLES, VehiclePreset, preset

__all__ = [
    "AUVParams", "Helix", "Constant", "ReferenceSample", "PaperDisturbance", "NoDisturbance",
    "make_disturbance", "SimulationDivergedError", "Plant", "SimplifiedPlant", "make_plant",
    "PLANTS", "Controller", "State", "ARMFTC", "ARMFTCGains", "KnownParameterFTC", "RISE",
    "RISEGains", "make_controller", "known_phi", "regressor", "SimulationResult", "simulate",
    "RunOptions", "Vehicle", "Thrusters", "Current", "SensorNoise", "PlantOptions",
    "make_vehicle_plant", "VEHICLES", "VehiclePreset", "preset",
]

#: names imported on first use (module: names), see __getattr__
_LAZY = {"armftc.vehicles.vehicle": ("Vehicle",), "armftc.vehicles.actuators": ("Thrusters",),
         "armftc.model.environment": ("Current", "SensorNoise"),
         "armftc.sim.factory": ("PlantOptions", "make_vehicle_plant")}
from armftc._version import __version__  # noqa: F401

#: modules that moved into the subpackages: their old names still import (the same module
#: object, so that ``armftc.viz.recording is armftc.viz.recording``)
_MOVED = {
    "params": "model.params", "kinematics": "model.kinematics", "model4": "model.model4",
    "regressor": "model.regressor", "references": "model.references",
    "disturbances": "model.disturbances", "environment": "model.environment",
    "hydrodynamics": "model.hydrodynamics", "vehicle": "vehicles.vehicle",
    "assets": "vehicles.assets", "actuators": "vehicles.actuators", "runner": "sim.runner",
    "batch": "sim.batch", "scenario": "sim.factory", "metrics": "sim.metrics",
    "outcome": "sim.outcome", "progress": "sim.progress", "recording": "viz.recording",
    "shapes": "viz.shapes", "rendering": "viz.rendering", "video": "viz.video",
    "gl": "viz.gl", "figures": "viz.figures", "engine.warmup": "apps.warmup",
    "cli": "apps.cli",
}


class _MovedModules:
    """A meta-path finder that imports ``armftc.<old>`` as the module it moved to."""

    @staticmethod
    def find_spec(name, path=None, target=None):
        import importlib.util
        if not name.startswith("armftc.") or name[7:] not in _MOVED:
            return None
        return importlib.util.spec_from_loader(name, _MovedModules)

    @staticmethod
    def create_module(spec):
        import importlib
        return importlib.import_module("armftc." + _MOVED[spec.name[7:]])

    @staticmethod
    def exec_module(module):
        pass


if not any(f is _MovedModules or type(f).__name__ == "_MovedModules" for f in
           __import__("sys").meta_path):
    __import__("sys").meta_path.append(_MovedModules)


def _auvparams_preset(cls, name: str) -> AUVParams:
    """Deprecated: ``armftc.preset(name).params``. The presets are one entry each in
    :mod:`armftc.vehicles.presets` now; this keeps code written against the old name running
    (attached here, above both floors, so that model/ imports nothing of vehicles/)."""
    import warnings
    warnings.warn("AUVParams.preset(name) is deprecated; use armftc.preset(name).params",
                  DeprecationWarning, stacklevel=2)
    return preset(name).params


AUVParams.preset = classmethod(_auvparams_preset)


def __getattr__(name: str):
    # Vehicle and Thrusters (like MujocoPlant) import mujoco's model compiler: only when
    # asked for, so that ``import armftc`` stays light.
    import importlib
    for module, names in _LAZY.items():
        if name in names:
            return getattr(importlib.import_module(module), name)
    if name in _MOVED:          # armftc.sim.batch, armftc.viz.recording, ... by their old names
        return importlib.import_module(f"armftc.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
