"""Controllers behind one interface (see :mod:`armftc.controllers.base`).

Built in: "armftc" (adaptive ARM-FTC), "known" (ARM-FTC with phi_hat frozen at phi_bar),
"rise" (RISE baseline). Any other controller is named "module:Class" (or "path/to/file.py:Class"),
constructed as ``Class(params)`` if it accepts a parameter argument, else ``Class()``.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import inspect
import re
import sys
from pathlib import Path

from armftc.controllers.armftc import ARMFTC, ARMFTCGains, KnownParameterFTC
from armftc.controllers.base import Controller, State
from armftc.controllers.rise import RISE, RISEGains

__all__ = ["Controller", "State", "ARMFTC", "ARMFTCGains", "KnownParameterFTC", "RISE",
           "RISEGains", "CONTROLLERS", "make_controller", "parse_gains", "load_object",
           "default_gains", "apply_gains", "gains_dict", "read_gains_file"]

#: The built-in controllers by name, in the order tables list them (the known-parameter
#: variant, adaptive ARM-FTC, the RISE baseline).
CONTROLLERS = {"known": KnownParameterFTC, "armftc": ARMFTC, "rise": RISE}


def load_object(spec: str):
    """Import ``module:attr`` or ``path/to/file.py:attr``; ValueError if it cannot."""
    module_name, sep, attr = spec.rpartition(":")  # a path may hold a ":" (drive letter)
    if not sep or not module_name or not attr:
        raise ValueError(f"expected 'module:Class' or 'file.py:Class', got {spec!r}")
    try:
        if module_name.endswith(".py"):
            path = Path(module_name)
            if not path.is_file():
                raise ValueError(f"controller file not found: {path}")
            mod_spec = importlib.util.spec_from_file_location(path.stem, path)
            module = importlib.util.module_from_spec(mod_spec)
            sys.modules.setdefault(path.stem, module)
            mod_spec.loader.exec_module(module)
        else:
            if "" not in sys.path and str(Path.cwd()) not in sys.path:
                sys.path.insert(0, str(Path.cwd()))  # like `python -m`: the cwd is importable
            module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ValueError(f"cannot import {module_name!r} for {spec!r}: {exc}") from None
    try:
        return getattr(module, attr)
    except AttributeError:
        raise ValueError(f"{module_name!r} has no attribute {attr!r}") from None


_GAINS = {ARMFTC: ARMFTCGains, KnownParameterFTC: ARMFTCGains, RISE: RISEGains}


def parse_gains(items) -> dict:
    """``["psi_gain=0.05", "K1=8,8,8,10"]`` -> {"psi_gain": 0.05, "K1": (8, 8, 8, 10)}."""
    out = {}
    for item in items:
        key, sep, text = str(item).partition("=")
        key = key.strip()
        if not sep or not key or not text.strip():
            raise ValueError(f"gain: expected NAME=VALUE (VALUE a number or comma-separated "
                             f"numbers), got {item!r}")
        try:
            values = tuple(float(v) for v in text.split(","))
        except ValueError:
            raise ValueError(f"gain {key}: expected numbers, got {text!r}") from None
        out[key] = values[0] if len(values) == 1 else values
    return out


def default_gains(name: str):
    """The default gains of controller ``name`` as its gain dataclass instance: the
    built-ins' :class:`ARMFTCGains` or :class:`RISEGains`, a user's controller's ``gains``
    attribute where that is a dataclass instance; None for a controller without one."""
    if name in CONTROLLERS:
        return _GAINS[CONTROLLERS[name]]()
    g = getattr(make_controller(name), "gains", None)
    return g if dataclasses.is_dataclass(g) and not isinstance(g, type) else None


_GAIN_KEY = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?$")


def apply_gains(name: str, changes: dict) -> dict:
    """The ``gains`` of :func:`make_controller` from changes keyed ``field`` (the whole
    value: a number, or a list for a vector field, one number ties all its axes) or
    ``field[i]`` (one component, on top of the default or of the whole value): {field:
    value}. ValueError (one line) for an unknown field, an index out of range or on a
    scalar field."""
    base = default_gains(name)
    if base is None:
        if changes:
            raise ValueError(f"controller {name!r} has no gain dataclass (a 'gains' attribute); "
                             f"it takes no gains")
        return {}
    known = {f.name for f in dataclasses.fields(base)}
    out: dict = {}
    for key, value in sorted(changes.items(), key=lambda kv: "[" in kv[0]):
        m = _GAIN_KEY.match(str(key))
        field = m.group(1) if m else str(key)
        if m is None or field not in known:
            raise ValueError(f"unknown gain {key!r} for controller {name!r}; expected one of "
                             f"{', '.join(sorted(known))}")
        if isinstance(value, list):
            value = tuple(value)
        if m.group(2) is None:
            out[field] = value
            continue
        default = getattr(base, field)
        if not isinstance(default, (tuple, list)):
            raise ValueError(f"gain {key!r} of controller {name!r}: {field} is a scalar, it "
                             f"takes no index")
        current = out.get(field, default)
        vec = list(current) if isinstance(current, (tuple, list)) else [current]
        if len(vec) == 1:           # one value tied across the axes: untie it
            vec = vec * len(default)
        i = int(m.group(2))
        if i >= len(vec):
            raise ValueError(f"gain {key!r} of controller {name!r}: index {i} out of range "
                             f"({field} has {len(vec)} values)")
        vec[i] = value
        out[field] = tuple(vec)
    return out


def gains_dict(controller) -> dict:
    """The gains a built controller runs with, as plain data ({field: number or list});
    {} for a controller without a gain dataclass."""
    g = getattr(controller, "gains", None)
    if not (dataclasses.is_dataclass(g) and not isinstance(g, type)):
        return {}
    return {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(g).items()}


def read_gains_file(path) -> dict:
    """A gains file (TOML: one ``[gains.<controller>]`` table per controller, as
    ``armftc-tune`` writes ``best_gains.toml``) -> {controller: {field: value}}. ValueError
    (one line) for a missing or malformed file."""
    import tomllib
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"gains file {str(p)!r}: no such file")
    try:
        data = tomllib.loads(p.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"gains file {str(p)!r}: malformed TOML: "
                         f"{str(exc).splitlines()[0]}") from None
    table = data.get("gains")
    if not isinstance(table, dict) or not table or not all(
            isinstance(v, dict) for v in table.values()):
        raise ValueError(f"gains file {str(p)!r}: expected [gains.<controller>] tables, e.g. "
                         f"[gains.armftc] with K1 = [8, 8, 8, 8]")
    return {k: dict(v) for k, v in table.items()}


def make_controller(name: str, params=None, *, gains: dict | None = None, **kwargs):
    """Controller by name ("armftc", "known", "rise") or by "module:Class".

    ``gains`` overrides fields of the built-ins' gain dataclass (:class:`ARMFTCGains`,
    :class:`RISEGains`); for a user's controller it is passed as ``gains=`` if the
    constructor takes one. Unknown or out-of-range gains raise ValueError.
    """
    if name in CONTROLLERS:
        cls = CONTROLLERS[name]
        if gains:
            gains_cls = _GAINS[cls]
            known = [f.name for f in dataclasses.fields(gains_cls)]
            unknown = sorted(set(gains) - set(known))
            if unknown:
                raise ValueError(f"unknown gain {unknown[0]!r} for controller {name!r}; "
                                 f"expected one of {', '.join(known)}")
            kwargs["gains"] = gains_cls(**gains)
        return cls(params, **kwargs)
    if name.endswith(".zip"):           # a trained policy (examples/train_ppo.py)
        from armftc.controllers.policy import PolicyController
        return PolicyController(name, params)
    if ":" not in name:
        raise ValueError(f"unknown controller {name!r}; expected one of "
                         f"{', '.join(CONTROLLERS)}, 'module:Class' or a policy .zip")
    factory = load_object(name)
    if not callable(factory):
        raise ValueError(f"{name!r} is not callable")
    try:
        accepted = inspect.signature(factory).parameters
    except (TypeError, ValueError):
        accepted = {}
    if gains:
        if "gains" not in accepted:
            raise ValueError(f"{name!r} takes no 'gains' argument; drop the gains")
        kwargs["gains"] = gains
    ctrl = factory(params, **kwargs) if "params" in accepted else factory(**kwargs)
    if not callable(ctrl) or not hasattr(ctrl, "reset"):
        raise ValueError(f"{name!r} did not build a controller: expected reset() and "
                         "__call__(t, state, reference) -> tau")
    return ctrl
