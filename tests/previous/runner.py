"""The closed loop: plant + controller + reference (+ disturbance), sampled at the control rate.

``simulate`` returns a :class:`SimulationResult` of time series and metrics. Observers (the
Rerun logger, the renderer, a progress bar) watch the loop through three calls:

    on_start(plant, controller, result, recording)
                                             before the first step; ``recording`` is the
                                             Rerun stream given to ``simulate`` (or None)
    on_step(k, plant, result)                after row k of ``result`` is filled and the
                                             plant has advanced over control period k
    on_end(result, error)                    always, also when the run failed (error is the
                                             exception, or None); flush here

so a run that diverges or is interrupted still leaves everything up to the failure behind.

Controller telemetry: a controller may have ``telemetry() -> dict[str, array]``, its internal
signals after the last call (ARM-FTC: ``s``, ``phi_hat``, ``integral``; RISE: ``s``,
``integral``). The runner calls it after ``reset()`` to learn the keys and shapes, then after
every control call, and keeps each key as a (N, *shape) series in
``SimulationResult.telemetry``; the logger records each one under ``controller/<key>``, and
the reaching-time metric reads ``s`` from there. The keys and shapes must stay the same
during a run. A controller without ``telemetry()`` records none.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Protocol, Sequence

import numpy as np

from previous.controllers_base import State
from previous.disturbances import Disturbance
from armftc.errors import SimulationDivergedError
from previous.plants_base import Plant
from previous.references import Reference

__all__ = ["SimulationResult", "Observer", "simulate", "control_steps", "controller_telemetry"]


class Observer(Protocol):
    def on_start(self, plant: Plant, controller, result: "SimulationResult",
                 recording) -> None: ...
    def on_step(self, k: int, plant: Plant, result: "SimulationResult") -> None: ...
    def on_end(self, result: "SimulationResult", error: BaseException | None) -> None: ...


@dataclasses.dataclass
class SimulationResult:
    """Time series of one run. Row k is the control instant t_k = k control_dt: the state
    measured there, the reference, and the command issued then and held until t_{k+1}.
    Only the first ``n`` rows are filled (all of them unless the run failed)."""

    plant: str
    controller: str
    dt: float
    control_dt: float
    duration: float
    t: np.ndarray                 # (N,) s
    eta: np.ndarray               # (N, 4) world [x, y, z, psi]
    eta_dot: np.ndarray           # (N, 4)
    eta_d: np.ndarray             # (N, 4) desired
    eta_d_dot: np.ndarray         # (N, 4)
    e: np.ndarray                 # (N, 4) eta_d - eta
    tau_cmd: np.ndarray           # (N, 4) body-frame command before saturation
    tau_applied: np.ndarray       # (N, 4) body-frame force after saturation
    tau_disturbance: np.ndarray   # (N, 4) body-frame disturbance at t_k
    nu: np.ndarray                # (N, 4 or 6) body velocity of the plant
    position: np.ndarray          # (N, 3) world
    quat: np.ndarray              # (N, 4) [w, x, y, z]
    rpy: np.ndarray               # (N, 3) roll, pitch, continuous yaw
    tau_max: np.ndarray           # (4,) saturation limits
    #: The controller's telemetry, one (N, *shape) series per key (see the module docstring).
    telemetry: dict = dataclasses.field(default_factory=dict)
    n: int = 0
    metrics: dict = dataclasses.field(default_factory=dict)
    error: str | None = None
    #: Wall-clock seconds: "total", and one entry per observer class (time spent inside it).
    timings: dict = dataclasses.field(default_factory=dict)

    @property
    def s(self) -> np.ndarray:
        """(N, 4) the controller's sliding variable, telemetry key "s" (NaN if it has none)."""
        s = self.telemetry.get("s")
        return np.full((len(self.t), 4), np.nan) if s is None else s

    @property
    def phi_hat(self) -> np.ndarray | None:
        """(N, 32) learned parameters, telemetry key "phi_hat", or None."""
        return self.telemetry.get("phi_hat")

    @classmethod
    def allocate(cls, plant: Plant, controller, n_rows: int, *, control_dt: float,
                 duration: float, telemetry: dict | None = None) -> "SimulationResult":
        """Rows of NaN for a run of ``n_rows`` control steps; ``telemetry``: the shapes of
        the controller's telemetry (a dict of arrays, as from :func:`controller_telemetry`)."""
        nan = lambda *shape: np.full((n_rows, *shape), np.nan)  # noqa: E731
        tel = {} if telemetry is None else {k: nan(*np.shape(v)) for k, v in telemetry.items()}
        return cls(
            plant=plant.name, controller=getattr(controller, "name", type(controller).__name__),
            dt=plant.dt, control_dt=control_dt, duration=duration,
            t=np.full(n_rows, np.nan), eta=nan(4), eta_dot=nan(4), eta_d=nan(4),
            eta_d_dot=nan(4), e=nan(4), tau_cmd=nan(4), tau_applied=nan(4),
            tau_disturbance=nan(4), nu=nan(len(plant.nu)), position=nan(3), quat=nan(4),
            rpy=nan(3), tau_max=plant.params.tau_max_array, telemetry=tel)

    def trimmed(self) -> "SimulationResult":
        """A copy holding only the filled rows."""
        n = self.n
        out = dataclasses.replace(self)
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray) and v.ndim >= 1 and v.shape[0] == len(self.t) \
                    and f.name != "tau_max":
                setattr(out, f.name, v[:n].copy())
        out.telemetry = {k: v[:n].copy() for k, v in self.telemetry.items()}
        return out


def controller_telemetry(controller) -> dict[str, np.ndarray]:
    """The controller's ``telemetry()`` as a dict of float arrays ({} if it has none).

    Raises ValueError unless it returns a dict of string keys and numeric values."""
    fn = getattr(controller, "telemetry", None)
    if fn is None:
        return {}
    name = getattr(controller, "name", type(controller).__name__)
    tel = fn()
    if not isinstance(tel, dict):
        raise ValueError(f"controller {name!r}: telemetry() returned {type(tel).__name__}; "
                         "expected a dict of name -> array")
    out = {}
    for key, value in tel.items():
        if not isinstance(key, str) or not key or "/" in key:
            raise ValueError(f"controller {name!r}: telemetry key {key!r}: expected a "
                             "non-empty string without '/'")
        try:
            out[key] = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"controller {name!r}: telemetry[{key!r}] is not numeric "
                             f"({type(value).__name__})") from None
    return out


def control_steps(control_dt: float, dt: float) -> int:
    """Plant steps per control period; ValueError unless control_dt is a multiple of dt."""
    if not isinstance(control_dt, (int, float)) or not math.isfinite(control_dt) or control_dt <= 0:
        raise ValueError(f"control_dt: expected a finite period > 0 s, got {control_dt!r}")
    n = round(control_dt / dt)
    if n < 1 or abs(n * dt - control_dt) > 1e-9 * max(1.0, control_dt):
        raise ValueError(f"control_dt = {control_dt} s must be an integer multiple of the plant "
                         f"step dt = {dt} s (for example {max(n, 1) * dt:g} s)")
    return n


def _store_telemetry(series: dict, values: dict, k: int, name: str) -> None:
    if values.keys() != series.keys():
        raise ValueError(f"controller {name!r}: telemetry keys changed during the run, "
                         f"from {sorted(series)} to {sorted(values)}")
    for key, buf in series.items():
        v = np.asarray(values[key], dtype=float)
        if v.shape != buf.shape[1:]:
            raise ValueError(f"controller {name!r}: telemetry[{key!r}] changed shape during "
                             f"the run, from {buf.shape[1:]} to {v.shape}")
        buf[k] = v


def simulate(plant: Plant, controller, reference: Reference, duration: float, *,
             disturbance: Disturbance | None = None, control_dt: float | None = None,
             eta0=None, nu0=None, reset: bool = True,
             observers: Sequence[Observer] = (), reach_threshold: float = 0.05,
             recording=None) -> SimulationResult:
    """Run the closed loop for ``duration`` seconds and return the time series and metrics.

    Args:
      plant: any :class:`~armftc.plants.Plant`.
      controller: an object with ``reset()`` and ``__call__(t, state, reference) -> tau``.
      reference: callable ``reference(t) -> ReferenceSample``.
      duration: simulated seconds, > 0.
      disturbance: if given, installed on the plant (``plant.disturbance``) for this run.
      control_dt: control period (default: the plant step); an integer multiple of it.
      eta0, nu0: initial state passed to ``plant.reset`` when ``reset`` is true
        (default eta0 = reference(0) pose).
      observers: see the module docstring.
      recording: the Rerun stream handed to each observer's ``on_start`` (None: observers
        that log use the global recording, or none).
      reach_threshold: ||s|| level that defines the reaching time metric.

    Raises:
      ValueError: bad arguments.
      SimulationDivergedError: non-finite state or command (after observers were closed).
    """
    if not isinstance(duration, (int, float)) or not math.isfinite(duration) or duration <= 0:
        raise ValueError(f"duration: expected a finite number of seconds > 0, got {duration!r}")
    if not callable(controller) or not hasattr(controller, "reset"):
        raise ValueError("controller: expected an object with reset() and "
                         "__call__(t, state, reference) -> tau")
    if recording is not None:
        import rerun as rr
        if not isinstance(recording, rr.RecordingStream):
            raise ValueError(f"recording: expected a rerun.RecordingStream or None, got "
                             f"{type(recording).__name__}")
    control_dt = plant.dt if control_dt is None else control_dt
    substeps = control_steps(control_dt, plant.dt)
    n_rows = int(round(duration / control_dt))
    if n_rows < 1:
        raise ValueError(f"duration = {duration} s is shorter than one control period "
                         f"({control_dt} s)")
    if disturbance is not None:
        plant.disturbance = disturbance
    if reset:
        plant.reset(eta=reference(0.0).eta if eta0 is None else eta0, nu=nu0)
    controller.reset()

    result = SimulationResult.allocate(plant, controller, n_rows, control_dt=control_dt,
                                       duration=duration,
                                       telemetry=controller_telemetry(controller))
    telemetry = result.telemetry
    read_telemetry = getattr(controller, "telemetry", None)
    t0_plant = plant.t
    error: BaseException | None = None
    observers = list(observers)
    obs_time = [0.0] * len(observers)
    clock = time.perf_counter
    wall0 = clock()
    try:
        for i, obs in enumerate(observers):
            c0 = clock()
            obs.on_start(plant, controller, result, recording)
            obs_time[i] += clock() - c0
        for k in range(n_rows):
            t = t0_plant + k * control_dt
            eta, eta_dot = plant.eta, plant.eta_dot
            state = State(eta, eta_dot, plant.nu4)
            ref = reference(t)
            tau = np.asarray(controller(t, state, ref), dtype=float)
            if tau.shape != (4,):
                raise ValueError(f"controller {result.controller!r} returned shape {tau.shape};"
                                 " expected (4,) body-frame [X, Y, Z, N]")
            result.t[k] = t
            result.eta[k] = eta
            result.eta_dot[k] = eta_dot
            result.eta_d[k] = ref.eta
            result.eta_d_dot[k] = ref.eta_dot
            result.e[k] = ref.eta - eta
            if telemetry:
                _store_telemetry(telemetry, read_telemetry(), k, result.controller)
            result.nu[k] = plant.nu
            result.position[k] = plant.position
            result.quat[k] = plant.quat
            result.rpy[k] = plant.rpy
            result.tau_cmd[k] = tau
            for _ in range(substeps):
                plant.step(tau)
            result.tau_applied[k] = plant.tau_applied
            result.tau_disturbance[k] = plant.tau_disturbance
            result.n = k + 1
            for i, obs in enumerate(observers):
                c0 = clock()
                obs.on_step(k, plant, result)
                obs_time[i] += clock() - c0
    except BaseException as exc:  # noqa: BLE001 - re-raised below, after flushing
        error = exc
        result.error = f"{type(exc).__name__}: {exc}"
        if not isinstance(exc, SimulationDivergedError):  # that one names the time already
            exc.add_note(f"(raised at simulated t = {plant.t:.4f} s, control step {result.n}; "
                         f"{result.n} rows were recorded)")
        if not isinstance(exc, SimulationDivergedError) and isinstance(exc, FloatingPointError):
            error = SimulationDivergedError(plant.t, plant.state_vector(), str(exc))
    finally:
        from armftc.sim.metrics import compute_metrics  # local: metrics imports the result type
        sim_wall = clock() - wall0 - sum(obs_time)  # the loop itself, without the observers
        result.metrics = compute_metrics(result, wall_time=sim_wall,
                                         reach_threshold=reach_threshold)
        for i, obs in enumerate(observers):  # metrics first, so that observers record them
            c0 = clock()
            try:
                obs.on_end(result, error)
            except Exception as exc:  # an observer failing must not hide the run's own error
                if error is None:
                    error = exc
            obs_time[i] += clock() - c0
        wall = clock() - wall0
        result.timings = {"total": wall}
        for obs, dt_obs in zip(observers, obs_time):
            key = type(obs).__name__
            result.timings[key] = result.timings.get(key, 0.0) + dt_obs
        result.timings["simulation"] = sim_wall
        result.metrics["wall_time_total_s"] = wall
    if error is not None:
        raise error
    return result
