"""The closed loop: plant + controller + reference (+ disturbance), sampled at the control rate.

``simulate`` returns a :class:`SimulationResult` of time series and metrics. Observers (the
Rerun logger, the renderer, a progress bar) watch the loop through three calls:

    on_start(plant, controller, result, recording)
                                             before the first step; ``recording`` is the
                                             Rerun stream given to ``simulate`` (or None)
    on_step(k, plant, result)                after row k of ``result`` is filled (row k is
                                             at index k - result.offset of its arrays)
    on_end(result, error)                    always, also when the run failed (error is the
                                             exception, or None); flush here

so a run that diverges or is interrupted still leaves everything up to the failure behind.
In the Python loop ``on_step(k)`` comes right after control period k; the compiled loop
(:mod:`armftc.engine.loop`) runs spans of CHUNK_STEPS control steps and then calls
``on_step`` for each row of the span in order, with the plant already at the span's end:
read the row from ``result``, not the state from ``plant``.

Rows: row j is control step j * ``decimation``; with ``window`` only the latest rows are
held. The metrics are summed over every control step as the run goes, whatever is kept.

Controller telemetry: a controller may have ``telemetry() -> dict[str, array]``, its internal
signals after the last call (ARM-FTC: ``s``, ``phi_hat``, ``integral``; RISE: ``s``,
``integral``). The runner calls it after ``reset()`` to learn the keys and shapes, then after
every control call, and keeps each key as a (N, *shape) series in
``SimulationResult.telemetry``; the logger records each one under ``controller/<key>``, and
the reaching-time metric reads ``s`` from there. The keys and shapes must stay the same
during a run. A controller without ``telemetry()`` records none. (A compiled controller's
telemetry is its ``telemetry_layout``, copied by the compiled loop.)
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Protocol, Sequence

import numpy as np

from armftc.controllers.base import State
from armftc.model.disturbances import Disturbance
from armftc.errors import SimulationDivergedError
from armftc.plants.base import Plant
from armftc.model.references import Reference

__all__ = ["SimulationResult", "Observer", "RunOptions", "simulate", "control_steps",
           "controller_telemetry", "KeepResult"]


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
    #: Rows kept: row j is control step j * decimation (1: every control step).
    decimation: int = 1
    #: Statistics of every control step, whatever the rows kept (armftc.engine.loop):
    #: ``steps`` done, ``capsize_row``, ``capsize_t`` and ``capsize_rp`` for
    #: ``capsize_deg``; {} until the run ends.
    online: dict = dataclasses.field(default_factory=dict)
    #: Row index of the first row the arrays hold: 0, unless ``RunOptions(window=...)``
    #: kept only the latest rows (then row j is at index j - offset).
    offset: int = 0
    #: Series of the real-vehicle effects present in the run (armftc.sim.adapter.extra_widths):
    #: "thrust", "thrust_setpoint" (N, n), "wrench" (N, 6) achieved, "allocation_scale"
    #: (N, 1), "current" (N, 3) world, "seen_eta" (N, 4) what the controller saw.
    extras: dict = dataclasses.field(default_factory=dict)

    @property
    def row_dt(self) -> float:
        """Simulated seconds between two rows: control_dt times the decimation."""
        return self.control_dt * self.decimation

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
    def from_rows(cls, plant: Plant, controller, rows: np.ndarray, cols: dict, *,
                  control_dt: float, duration: float, decimation: int,
                  telemetry_shapes: dict | None = None) -> "SimulationResult":
        """A result whose fields are column views of one (n_rows, width) array, laid out by
        :func:`armftc.engine.loop.columns`, as both loops fill it; ``telemetry_shapes``: the
        shape of each telemetry series where it is not a vector (a Python controller's)."""
        from armftc.engine.loop import EXT, TEL
        shapes = telemetry_shapes or {}
        f = {name: rows[:, sl] for name, sl in cols.items()
             if not name.startswith(TEL) and not name.startswith(EXT)}
        tel = {name[len(TEL):]: rows[:, sl] for name, sl in cols.items()
               if name.startswith(TEL)}
        tel = {k: v.reshape(v.shape[0], *shapes[k]) if k in shapes else v
               for k, v in tel.items()}
        ext = {name[len(EXT):]: rows[:, sl] for name, sl in cols.items()
               if name.startswith(EXT)}
        f["t"] = f["t"][:, 0]
        return cls(plant=plant.name,
                   controller=getattr(controller, "name", type(controller).__name__),
                   dt=plant.dt, control_dt=control_dt, duration=duration,
                   tau_max=plant.params.tau_max_array, telemetry=tel, decimation=decimation,
                   extras=ext, **f)

    def trimmed(self) -> "SimulationResult":
        """A copy holding only the filled rows (those held: rows offset .. n - 1)."""
        n = self.n - self.offset
        out = dataclasses.replace(self)
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray) and v.ndim >= 1 and v.shape[0] == len(self.t) \
                    and f.name != "tau_max":
                setattr(out, f.name, v[:n].copy())
        out.telemetry = {k: v[:n].copy() for k, v in self.telemetry.items()}
        out.extras = {k: v[:n].copy() for k, v in self.extras.items()}
        return out


class KeepResult:
    """Observer that keeps the result, also of a run that raised."""

    result = None

    def on_start(self, plant, controller, result, recording=None):
        self.result = result

    def on_step(self, k, plant, result):
        pass

    def on_end(self, result, error):
        self.result = result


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


def check_threads(threads) -> int:
    """Worker threads: an integer >= 1, or None for every core this process may use."""
    import os
    if threads is None:
        return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
                   else (os.cpu_count() or 1))
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
        raise ValueError(f"threads: expected an integer >= 1 (or None: all cores), got "
                         f"{threads!r}")
    return int(threads)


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


def _check_decimation(decimation) -> int:
    if isinstance(decimation, bool) or not isinstance(decimation, (int, np.integer)) \
            or decimation < 1:
        raise ValueError(f"decimation: expected an integer >= 1 (keep every n-th control "
                         f"step), got {decimation!r}")
    return int(decimation)


ENGINES = ("auto", "python")

#: Control steps the compiled loop runs between two calls of the observers.
CHUNK_STEPS = 1000


@dataclasses.dataclass(frozen=True)
class RunOptions:
    """How a run is sampled, kept and measured, the same for :func:`simulate` and
    :func:`armftc.sim.batch.simulate_batch`: nothing here is the vehicle, the law or the
    water.

    Attributes:
      control_dt: control period in s (None: the plant step); an integer multiple of it.
      decimation: keep every n-th control step in the result (row j is step j n), so that a
        long run's memory stays bounded. The metrics see every step whatever n: they are
        summed as the run goes (:func:`armftc.sim.metrics.online_metrics`), so they do not
        depend on n, nor on the engine.
      window: keep only the latest rows, at least this many (None: all): memory no longer
        grows with the duration. Row j is then at index j - ``result.offset``, and observers
        must read each row within ``window`` rows of its filling (the Rerun logger and the
        renderer do).
      engine: "auto" runs the compiled loop (:mod:`armftc.engine.loop`) when the plant, the
        controller, the reference and the disturbance are all armftc's own, and the Python
        loop otherwise; "python" always runs the Python loop (same answers, slower).
      reach_threshold: ||s|| level that defines the reaching time metric.
      capsize_deg: roll or pitch limit whose first crossing the online statistics keep
        (``result.online``), for :func:`armftc.sim.outcome.classify` of a decimated result.
      command_latency: control periods between a command and the actuators receiving it
        (0: the same step); the result's ``tau_cmd`` is the controller's command, the
        actuators get the one of ``command_latency`` periods earlier (zero before).
    """

    control_dt: float | None = None
    decimation: int = 1
    window: int | None = None
    engine: str = "auto"
    reach_threshold: float = 0.05
    capsize_deg: float = 60.0
    command_latency: int = 0

    def __post_init__(self):
        if self.control_dt is not None and (
                isinstance(self.control_dt, bool)
                or not isinstance(self.control_dt, (int, float, np.floating))
                or not math.isfinite(self.control_dt) or self.control_dt <= 0):
            raise ValueError(f"control_dt: expected a finite number of seconds > 0 or None, "
                             f"got {self.control_dt!r}")
        object.__setattr__(self, "decimation", _check_decimation(self.decimation))
        w = self.window
        if w is not None and (isinstance(w, bool) or not isinstance(w, (int, np.integer))
                              or w < 1):
            raise ValueError(f"window: expected an integer number of rows >= 1 or None, got "
                             f"{w!r}")
        if self.engine not in ENGINES:
            raise ValueError(f"engine: expected one of {', '.join(ENGINES)}, got "
                             f"{self.engine!r}")
        r = self.reach_threshold
        if isinstance(r, bool) or not isinstance(r, (int, float, np.floating)) \
                or not math.isfinite(r) or r < 0:
            raise ValueError(f"reach_threshold: expected a finite ||s|| level >= 0, got {r!r}")
        c = self.capsize_deg
        if isinstance(c, bool) or not isinstance(c, (int, float, np.floating)) \
                or not 0 < c <= 180:
            raise ValueError(f"capsize_deg: expected degrees in (0, 180], got {c!r}")
        k = self.command_latency
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 0:
            raise ValueError(f"command_latency: expected a whole number of control periods "
                             f">= 0, got {k!r}")


def run_options(run) -> RunOptions:
    """``run`` as simulate and simulate_batch take it: RunOptions, or None for the
    defaults; ValueError otherwise."""
    if run is None:
        return RunOptions()
    if not isinstance(run, RunOptions):
        raise ValueError(f"run: expected an armftc.RunOptions or None, got "
                         f"{type(run).__name__}")
    return run


def _check_arguments(duration, controller, recording, run, sensor_noise) -> RunOptions:
    """simulate's checks of its arguments, before anything runs; returns the run options."""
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
    run = run_options(run)
    from armftc.model.environment import SensorNoise
    if sensor_noise is not None and not isinstance(sensor_noise, SensorNoise):
        raise ValueError(f"sensor_noise: expected None or armftc.model.environment.SensorNoise, got "
                         f"{type(sensor_noise).__name__}")
    return run


def _new_result(plant, controller, fused, n_rows, decimation, window, control_dt, duration,
                sensor_noise):
    """(result, rows, n_kept): the rows a run fills, bounded by ``window``, and the result
    whose fields are views of them. Both loops fill the same layout
    (:func:`armftc.engine.loop.columns`): the compiled loop the rows, the Python loop the
    fields."""
    from armftc.engine.loop import columns
    from armftc.sim.adapter import extra_widths
    n_kept = (n_rows + decimation - 1) // decimation
    span_rows = max(1, CHUNK_STEPS // decimation)
    if window is not None:   # the window, and as much again, so that rows move seldom
        n_kept = min(n_kept, 2 * int(window) + span_rows)
    shapes = None
    if fused is not None:
        cols = fused.columns
    else:
        shapes = {k: np.shape(v) for k, v in controller_telemetry(controller).items()}
        widths, c = {}, 0
        for k, sh in shapes.items():
            widths[k] = (c, c + int(np.prod(sh, dtype=int)))
            c = widths[k][1]
        cols = columns(len(plant.nu), widths, extra_widths(plant, sensor_noise is not None))
    rows = np.full((n_kept, max(sl.stop for sl in cols.values())), np.nan)
    result = SimulationResult.from_rows(plant, controller, rows, cols, control_dt=control_dt,
                                        duration=duration, decimation=decimation,
                                        telemetry_shapes=shapes)
    return result, rows, n_kept


def simulate(plant: Plant, controller, reference: Reference, duration: float, *,
             disturbance: Disturbance | None = None, sensor_noise=None,
             eta0=None, nu0=None, reset: bool = True,
             observers: Sequence[Observer] = (), recording=None,
             run: RunOptions | None = None) -> SimulationResult:
    """Run the closed loop for ``duration`` seconds and return the time series and metrics.

    Args:
      plant: any :class:`~armftc.plants.Plant`.
      controller: an object with ``reset()`` and ``__call__(t, state, reference) -> tau``.
      reference: callable ``reference(t) -> ReferenceSample``.
      duration: simulated seconds, > 0.
      disturbance: if given, installed on the plant (``plant.disturbance``) for this run.
      sensor_noise: an :class:`armftc.model.environment.SensorNoise`: the controller receives
        the state with its seeded noise and biases (drawn once per control step); the
        metrics and the rows keep the true state, and ``result.extras["seen_eta"]`` what
        the controller saw. None: the true state.
      eta0, nu0: initial state passed to ``plant.reset`` when ``reset`` is true
        (default eta0 = reference(0) pose); ``reset=False`` goes on from the plant's state.
      observers: see the module docstring.
      recording: the Rerun stream handed to each observer's ``on_start`` (None: observers
        that log use the global recording, or none).
      run: a :class:`RunOptions`: the control period, the rows kept (decimation, window),
        the engine, the metrics' thresholds (None: the defaults).

    Raises:
      ValueError: bad arguments.
      SimulationDivergedError: non-finite state or command (after observers were closed).
    """
    from armftc.controllers.vector import SingleVehicle, is_vector_controller
    if is_vector_controller(controller):
        controller = SingleVehicle(controller, plant)
    run = _check_arguments(duration, controller, recording, run, sensor_noise)
    decimation, window = run.decimation, run.window
    reach_threshold, capsize_deg = run.reach_threshold, run.capsize_deg
    control_dt = plant.dt if run.control_dt is None else run.control_dt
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

    from armftc.engine.loop import new_acc
    from armftc.sim.adapter import Fused
    from armftc.model.environment import navigation
    nav = navigation(sensor_noise, control_dt, run.command_latency)
    fused = (Fused.build(plant, controller, reference, sensor_noise, nav)
             if run.engine == "auto" else None)
    result, rows, n_kept = _new_result(plant, controller, fused, n_rows, decimation, window,
                                       control_dt, duration, sensor_noise)
    acc = new_acc()
    capsize_rad = math.radians(capsize_deg)
    t0_plant = plant.t
    error: BaseException | None = None
    observers = list(observers)
    obs_time = [0.0] * len(observers)
    clock = time.perf_counter
    wall0 = clock()
    steps_done = [0]
    try:
        for i, obs in enumerate(observers):
            c0 = clock()
            obs.on_start(plant, controller, result, recording)
            obs_time[i] += clock() - c0

        def notify(j0: int, j1: int) -> None:
            for j in range(j0, j1):
                for i, obs in enumerate(observers):
                    c0 = clock()
                    obs.on_step(j, plant, result)
                    obs_time[i] += clock() - c0

        keep = _Window(result, n_kept, window)
        if fused is not None:
            _run_fused(fused, result, rows, acc, n_rows, decimation, t0_plant, control_dt,
                       substeps, reach_threshold, capsize_rad, notify, steps_done, keep)
        else:
            _run_python(plant, controller, reference, result, acc, n_rows, decimation,
                        t0_plant, control_dt, substeps, reach_threshold, capsize_rad,
                        notify, steps_done, keep, sensor_noise, nav)
    except BaseException as exc:  # noqa: BLE001 - re-raised below, after flushing
        result.error = f"{type(exc).__name__}: {exc}"
        error = _located(exc, plant, steps_done[0], result.n)
    finally:
        sim_wall = clock() - wall0 - sum(obs_time)  # the loop itself, without the observers
        _summarize(result, acc, steps_done[0], n_rows, decimation, t0_plant, control_dt,
                   capsize_deg, reach_threshold, sim_wall)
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


def _located(exc: BaseException, plant, steps: int, n_rows: int) -> BaseException:
    """The error a run raises: ``exc`` with a note of the simulated time, the control step
    and the rows recorded (a divergence names its time already), a floating-point error
    as a divergence."""
    if isinstance(exc, SimulationDivergedError):
        return exc
    exc.add_note(f"(raised at simulated t = {plant.t:.4f} s, control step {steps}; "
                 f"{n_rows} rows were recorded)")
    if isinstance(exc, FloatingPointError):
        return SimulationDivergedError(plant.t, plant.state_vector(), str(exc))
    return exc


def _summarize(result, acc, steps, n_rows, decimation, t0, control_dt, capsize_deg,
               reach_threshold, sim_wall) -> None:
    """The run's online statistics and metrics, from the accumulators ``acc`` of the
    ``steps`` control steps it took (of ``n_rows`` planned)."""
    from armftc.sim.metrics import online_metrics  # local: metrics imports the result type
    from armftc.engine import loop as L
    row = int(acc[L.ACC_CAPSIZE_ROW])
    result.online = {"capsize_deg": float(capsize_deg),
                     "capsize_row": None if row < 0 else row,
                     "capsize_t": None if row < 0 else t0 + row * control_dt,
                     "capsize_rp": [float(v) for v in
                                    acc[L.ACC_CAPSIZE_RP:L.ACC_CAPSIZE_RP + 2]],
                     "steps": steps, "t0": t0,
                     "planned_rows": (n_rows + decimation - 1) // decimation}
    result.metrics = online_metrics(result, acc, steps, n_rows, t0=t0, wall_time=sim_wall,
                                    reach_threshold=reach_threshold)


class _Window:
    """Where the rows of a run go: all of them, or (``window``) the latest ones, the held
    rows moved to the front of the arrays when the next ones would not fit."""

    def __init__(self, result: SimulationResult, capacity: int, window: int | None):
        self.result, self.capacity, self.window = result, capacity, window

    def make_room(self, j_end: int) -> None:
        """Room for rows up to j_end - 1 (a window run only; the others have it all)."""
        r = self.result
        if self.window is None or j_end - r.offset <= self.capacity:
            return
        keep = min(self.window, r.n - r.offset)
        start = r.n - r.offset - keep
        shift = r.n - keep - r.offset
        for f in dataclasses.fields(r):
            v = getattr(r, f.name)
            if isinstance(v, np.ndarray) and v.ndim >= 1 and f.name != "tau_max":
                v[:keep] = v[start:start + keep].copy()
                v[keep:] = np.nan
        for v in list(r.telemetry.values()) + list(r.extras.values()):
            v[:keep] = v[start:start + keep].copy()
            v[keep:] = np.nan
        r.offset += shift


def _run_fused(fused, result, rows, acc, n_rows, decimation, t0, control_dt, substeps,
               reach_threshold, capsize_rad, notify, steps_done, keep) -> None:
    """The compiled loop in spans of CHUNK_STEPS control steps (rounded to the decimation),
    with the observers called for the rows of each span after it."""
    span = max(decimation, (CHUNK_STEPS // decimation) * decimation)
    k = 0
    while k < n_rows:
        k1 = min(n_rows, k + span)
        keep.make_room((k1 + decimation - 1) // decimation)
        status, k_end = fused.run(k, k1, n_rows=n_rows, decimation=decimation, t0=t0,
                                  control_dt=control_dt, substeps=substeps,
                                  reach_threshold=reach_threshold, capsize_rad=capsize_rad,
                                  rows=rows, row0=result.offset, acc=acc)
        j0, j1 = result.n, (k_end + decimation - 1) // decimation
        result.n = j1
        steps_done[0] = k_end
        notify(j0, j1)
        if status:
            raise fused.error(status, k_end, result.controller)
        k = k_end


def _run_python(plant, controller, reference, result, acc, n_rows, decimation, t0_plant,
                control_dt, substeps, reach_threshold, capsize_rad, notify,
                steps_done, window, sensor_noise=None, nav=None) -> None:
    """The loop in Python, for any plant, controller, reference and disturbance."""
    from armftc.engine.effects import delay_command, navigate, sense
    from armftc.engine.layout import NAV_CMD
    from armftc.engine.loop import accumulate, accumulate_effort

    telemetry = result.telemetry
    read_telemetry = getattr(controller, "telemetry", None)
    tau_max = np.ascontiguousarray(plant.params.tau_max_array, dtype=float)
    no_s = np.full(4, np.nan)
    tail0 = n_rows // 2
    limits = (float(reach_threshold), float(capsize_rad))
    f = lambda x: np.ascontiguousarray(x, dtype=float)  # noqa: E731
    ext = result.extras
    th_on = getattr(plant, "thrusters", None) is not None
    if sensor_noise is not None:
        sn, sn_rng = sensor_noise.packed()
        seen = np.zeros((3, 4))
    for k in range(n_rows):
        t = t0_plant + k * control_dt
        eta, eta_dot = plant.eta, plant.eta_dot
        if sensor_noise is not None:
            sense(sn, sn_rng, f(eta), f(eta_dot), f(plant.nu4), seen[0], seen[1], seen[2])
            if nav is not None:
                navigate(nav[0], nav[1], k, seen[0], seen[1], seen[2])
            state = State(seen[0].copy(), seen[1].copy(), seen[2].copy())
        else:
            state = State(eta, eta_dot, plant.nu4)
        ref = reference(t)
        tau = np.asarray(controller(t, state, ref), dtype=float)
        if tau.shape != (4,):
            raise ValueError(f"controller {result.controller!r} returned shape {tau.shape};"
                             " expected (4,) body-frame [X, Y, Z, N]")
        keep = k % decimation == 0
        if keep:
            window.make_room(k // decimation + 1)
        j = k // decimation - result.offset
        tel = read_telemetry() if telemetry else {}
        rpy = plant.rpy
        if keep:
            result.t[j] = t
            result.eta[j] = eta
            result.eta_dot[j] = eta_dot
            result.eta_d[j] = ref.eta
            result.eta_d_dot[j] = ref.eta_dot
            result.e[j] = ref.eta - eta
            if telemetry:
                _store_telemetry(telemetry, tel, j, result.controller)
            result.nu[j] = plant.nu
            result.position[j] = plant.position
            result.quat[j] = plant.quat
            result.rpy[j] = rpy
            result.tau_cmd[j] = tau
            if "thrust" in ext:
                ext["thrust"][j] = plant.thrust
            if "current" in ext:
                ext["current"][j] = plant.current_velocity
            if "seen_eta" in ext:
                ext["seen_eta"][j] = seen[0]
        if not np.all(np.isfinite(tau)):
            raise SimulationDivergedError(plant.t, plant.state_vector(),
                                          f"non-finite command tau = {tau}")
        cmd = tau
        if nav is not None and nav[0][NAV_CMD] > 0:
            cmd = np.zeros(4)
            delay_command(nav[0], nav[2], k, f(tau), cmd)
        for _ in range(substeps):
            plant.step(cmd)
        s = np.asarray(tel["s"], dtype=float) if "s" in tel else no_s
        accumulate(acc, k, tail0, f(ref.eta), f(eta), f(cmd), tau_max,
                   f(s) if s.shape == (4,) else no_s, f(rpy), limits,
                   th_on, plant.allocation_scale if th_on else 1.0)
        accumulate_effort(acc, f(plant.tau_applied))
        if keep:
            result.tau_applied[j] = plant.tau_applied
            result.tau_disturbance[j] = plant.tau_disturbance
            if th_on:
                ext["thrust_setpoint"][j] = plant.thrust_setpoint
                ext["wrench"][j] = plant.wrench_achieved
                ext["allocation_scale"][j] = plant.allocation_scale
            result.n = k // decimation + 1
        steps_done[0] = k + 1
        if keep:
            notify(result.n - 1, result.n)
