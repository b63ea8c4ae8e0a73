"""Plants: the paper's 4-DOF model and the MuJoCo bodies, behind one interface."""

from __future__ import annotations

__all__ = ["Plant", "SimplifiedPlant", "MujocoPlant", "make_plant", "PLANTS"]

_CLASSES = {"Plant": "base", "SimplifiedPlant": "simplified", "MujocoPlant": "mujoco"}


def __getattr__(name: str):
    # the classes on first use, so that the names (PLANTS) import without the engine
    if name in _CLASSES:
        import importlib
        return getattr(importlib.import_module(f"armftc.plants.{_CLASSES[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


#: Names accepted by :func:`make_plant`.
PLANTS = ("simplified", "mujoco-4dof", "mujoco")


def make_plant(name: str, params=None, *, dt: float = 1e-3, disturbance=None, **kwargs):
    """Plant by name: "simplified" (numpy 4-DOF), "mujoco-4dof" (MuJoCo, roll and pitch
    removed) or "mujoco" (6-DOF MuJoCo free body)."""
    if name == "simplified":
        from armftc.plants.simplified import SimplifiedPlant
        extra = set(kwargs) - {"thrusters", "current"}
        if extra:
            raise ValueError(f"make_plant('simplified'): unexpected options {sorted(extra)}")
        return SimplifiedPlant(params, dt=dt, disturbance=disturbance, **kwargs)
    if name in ("mujoco", "mujoco-4dof"):
        from armftc.plants.mujoco import MujocoPlant
        return MujocoPlant(params, dt=dt, disturbance=disturbance,
                           dof=6 if name == "mujoco" else 4, **kwargs)
    raise ValueError(f"unknown plant {name!r}; expected one of {', '.join(PLANTS)}")
