"""Many vehicles at once: :func:`simulate_batch` runs N closed loops, each with its own
vehicle parameters, controller, reference, disturbance and initial state, on a pool of
threads, and returns one :class:`~armftc.SimulationResult` (with its metrics) per vehicle.

    runs = [BatchRun(ARMFTC(nominal), params=drawn[i], eta0=(0, 1, 0, 0)) for i in range(N)]
    batch = simulate_batch("mujoco", runs, duration=60.0, threads=2,
                           run=RunOptions(decimation=100))
    batch.results[i].metrics["rms_error"], batch.errors[i], batch.steps_per_second

How it runs. Vehicles do not interact, so the batch advances each vehicle over its whole
run before taking the next: every thread owns one plant (one MuJoCo model and data, the
model's rigid body rewritten for each vehicle with :meth:`MujocoPlant.set_params`) and
calls :func:`armftc.simulate` on it, whose compiled loop releases the GIL; the threads
take vehicles from a shared queue. The answers are those of ``simulate`` on a plant built
for that vehicle, bit for bit, whatever the number of threads and the order in which they
finish (tested).

A vehicle whose controller, reference or disturbance is not one of armftc's runs through
the Python loop of ``simulate`` (the per-vehicle fallback: same answers, holding the GIL,
at the Python loop's speed; docs/engine.md). A vehicle that diverges or raises stops alone: its error is in
``errors[i]`` and its partial result in ``results[i]``; the others run on.

Memory: each result keeps every ``decimation``-th control step (89 floats a row for ARM-FTC
on the 6-DOF plant); the metrics are computed from every step.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Sequence

from armftc.model.params import AUVParams
from armftc.model.references import Helix
from armftc.sim.runner import KeepResult

__all__ = ["BatchRun", "BatchResult", "simulate_batch", "PLANTS"]

from armftc.plants import PLANTS  # noqa: E402 - re-exported: the plants a batch simulates



@dataclasses.dataclass
class BatchRun:
    """One vehicle of a batch.

    controller: an object with ``reset()`` and ``__call__`` (armftc's own run compiled).
    reference: ``reference(t)``; default the paper's helix.
    disturbance: ``disturbance(t, eta, nu)`` or None.
    params: the plant's vehicle (None: the batch's ``params``).
    eta0, nu0: initial pose (default reference(0)) and body velocity.
    sensor_noise: an :class:`armftc.model.environment.SensorNoise` on what its controller sees.
    faults: thruster faults of this vehicle (armftc.vehicles.faults), after the batch
      options' own (a campaign's drawn fault), with the options' allocation.
    """

    controller: object
    reference: object = dataclasses.field(default_factory=Helix)
    disturbance: object = None
    params: AUVParams | None = None
    eta0: object = None
    nu0: object = None
    sensor_noise: object = None
    faults: tuple = ()


def _with_faults(p, r: "BatchRun", options):
    """The plant ``p`` of run ``r`` with the options' faults and the run's own (a plant
    reused from the run before is given its faults again, or none)."""
    if r.faults or p.faults != tuple(getattr(options, "faults", ())):
        p.set_faults(tuple(getattr(options, "faults", ())) + tuple(r.faults),
                     aware=getattr(options, "fault_aware", False))
    return p


@dataclasses.dataclass
class BatchResult:
    """Per-vehicle results of :func:`simulate_batch`, in the order of the runs."""

    results: list            # SimulationResult per vehicle (partial where it failed)
    errors: list             # the exception each vehicle raised, or None
    wall_s: float            # wall-clock seconds of the whole batch
    threads: int
    control_steps: int       # control steps simulated, all vehicles together

    @property
    def steps_per_second(self) -> float:
        """Vehicle control steps per wall-clock second."""
        return self.control_steps / self.wall_s if self.wall_s > 0 else math.nan

    @property
    def metrics(self) -> list[dict]:
        return [r.metrics if r is not None else {} for r in self.results]

    def failed(self) -> list[int]:
        """Indices of the vehicles that raised."""
        return [i for i, e in enumerate(self.errors) if e is not None]


def _plant_factory(plant: str, params: AUVParams, dt: float, options=None):
    """A function of (vehicle params) -> plant ready for that vehicle, one per thread
    (:func:`armftc.sim.factory.plant_builder`)."""
    from armftc.sim.factory import PlantOptions, plant_builder

    opts = PlantOptions() if options is None else options
    if plant == "simplified" and isinstance(opts, PlantOptions) and opts.model is not None \
            and opts.actuators != "thrusters":
        raise ValueError("model: the simplified plant has no MJCF model; a model only "
                         "brings its thrusters (actuators 'thrusters')")
    return plant_builder(plant, params, dt=dt, options=opts, per_thread=True,
                         physics_only=True)[0]


def simulate_batch(plant: str, runs: Sequence[BatchRun], duration: float, *,
                   params: AUVParams | None = None, dt: float = 1e-3,
                   threads: int | None = None, run=None, progress=None,
                   options=None) -> BatchResult:
    """Run every vehicle of ``runs`` for ``duration`` seconds (module docstring).

    Args:
      plant: one of :data:`PLANTS`.
      runs: the vehicles (:class:`BatchRun`).
      duration, run: as :func:`armftc.simulate` (``run`` an
        :class:`armftc.sim.runner.RunOptions`: control period, rows kept, thresholds), the
        same for all.
      params: the vehicle of runs without their own (default the paper's).
      dt: plant step.
      threads: worker threads (None: every core this process may use).
      progress: optional callable ``progress(done, total)``, called as vehicles finish
        (from the worker threads).
      options: an :class:`armftc.sim.factory.PlantOptions` (vehicle preset or MJCF
        ``model``, actuators, current) of every vehicle's plant; default the paper's
        vehicle, ideal, still water.

    Raises ValueError for bad arguments (before anything runs); a vehicle's own failure
    is reported in ``errors`` instead.
    """
    from armftc.sim.runner import check_threads, control_steps, run_options, simulate

    if plant not in PLANTS:
        raise ValueError(f"unknown plant {plant!r}; expected one of {', '.join(PLANTS)}")
    runs = list(runs)
    if not runs:
        raise ValueError("runs: expected at least one BatchRun")
    for i, r in enumerate(runs):
        if not isinstance(r, BatchRun):
            raise ValueError(f"runs[{i}]: expected a BatchRun, got {type(r).__name__}")
    threads = min(check_threads(threads), len(runs))
    run = run_options(run)
    if params is None:
        from armftc.vehicles.presets import preset
        base = preset(getattr(options, "vehicle", "paper")).params
    else:
        base = params
    if not isinstance(base, AUVParams):
        raise ValueError(f"params: expected AUVParams, got {type(base).__name__}")
    for i, r in enumerate(runs):
        if r.params is not None and not isinstance(r.params, AUVParams):
            raise ValueError(f"runs[{i}].params: expected AUVParams, got "
                             f"{type(r.params).__name__}")
    get_plant = _plant_factory(plant, base, dt, options)
    # arguments that simulate would reject are rejected once, before any thread starts
    probe = get_plant(base)
    control_steps(probe.dt if run.control_dt is None else run.control_dt, probe.dt)
    if not isinstance(duration, (int, float)) or not math.isfinite(duration) or duration <= 0:
        raise ValueError(f"duration: expected a finite number of seconds > 0, got {duration!r}")

    results: list = [None] * len(runs)
    errors: list = [None] * len(runs)
    wall0 = time.perf_counter()
    order, vsteps, vthreads = _vector_groups(plant, runs, duration, base, dt, threads, run,
                                             options, progress, results, errors)
    if order is None:             # every run had a vector controller
        return BatchResult(results, errors, time.perf_counter() - wall0, vthreads, vsteps)
    steps = [0] * len(runs)
    done = [sum(r is not None for r in results)]
    lock = threading.Lock()
    queue = order
    stop = threading.Event()          # set on Ctrl-C: the threads take no further vehicle

    def worker() -> None:
        while not stop.is_set():
            with lock:
                i = next(queue, None)
            if i is None:
                return
            r = runs[i]
            keep = KeepResult()
            try:
                p = _with_faults(get_plant(base if r.params is None else r.params), r,
                                 options)
                simulate(p, r.controller, r.reference, duration,
                         disturbance=r.disturbance, sensor_noise=r.sensor_noise,
                         eta0=r.eta0, nu0=r.nu0, observers=[keep], run=run)
            except Exception as exc:  # noqa: BLE001 - a vehicle's failure is its own
                errors[i] = exc
            results[i] = keep.result
            steps[i] = 0 if keep.result is None else int(keep.result.online.get("steps", 0))
            with lock:
                done[0] += 1
                n = done[0]
            if progress is not None:
                progress(n, len(runs))

    if threads == 1:
        worker()
    else:
        with ThreadPoolExecutor(threads, thread_name_prefix="armftc-batch") as pool:
            futures = [pool.submit(worker) for _ in range(threads)]
            try:
                for f in futures:
                    f.result()
            except BaseException:     # KeyboardInterrupt: finish the vehicles under way only
                stop.set()
                raise
    wall = time.perf_counter() - wall0
    return BatchResult(results, errors, wall, threads, int(sum(steps)) + vsteps)


def _vector_groups(plant, runs, duration, base, dt, threads, run, options, progress, results,
                   errors):
    """Fly the runs of each vector controller (one object, several runs) in the lockstep
    engine, their results and errors written in place; returns (the iterator of the other
    runs' indices, or None when there are none; their control steps; threads used)."""
    from armftc.controllers.vector import is_vector_controller
    groups: dict = {}
    for i, r in enumerate(runs):
        if is_vector_controller(r.controller):
            groups.setdefault(id(r.controller), []).append(i)
    if not groups:
        return iter(range(len(runs))), 0, threads
    steps = 0
    for idx in groups.values():
        got = _lockstep_batch(plant, [runs[i] for i in idx], duration, base, dt, threads, run,
                              options)
        for i, res, err in zip(idx, got.results, got.errors):
            results[i], errors[i] = res, err
        steps += got.control_steps
        if progress is not None:
            progress(sum(r is not None for r in results), len(runs))
    done = {i for idx in groups.values() for i in idx}
    rest = [i for i in range(len(runs)) if i not in done]
    used = min(threads, max(len(v) for v in groups.values()))
    return (iter(rest) if rest else None), steps, used


def _lockstep_batch(plant, runs, duration, base, dt, threads, run, options):
    """simulate_batch with one vector controller for all runs: the lockstep engine
    (:mod:`armftc.sim.vector`), every vehicle its own plant."""
    from armftc.sim.factory import PlantOptions, plant_builder
    from armftc.sim.vector import Lockstep, fly

    controller = runs[0].controller
    build = plant_builder(plant, base, dt=dt,
                          options=PlantOptions() if options is None else options,
                          physics_only=True)[0]
    plants = []
    for r in runs:
        p = _with_faults(build(base if r.params is None else r.params), r, options)
        if r.disturbance is not None:
            p.disturbance = r.disturbance
        p.reset(eta=r.reference(0.0).eta if r.eta0 is None else r.eta0, nu=r.nu0)
        plants.append(p)
    wall0 = time.perf_counter()
    from armftc.controllers.vector import residual_laws
    laws = residual_laws(controller, len(runs))
    engine = Lockstep(plants, [r.reference for r in runs], duration, run=run,
                      name=getattr(controller, "name", type(controller).__name__),
                      telemetry_widths=getattr(controller, "telemetry_widths", {}),
                      laws=laws, sensor_noise=[r.sensor_noise for r in runs],
                      threads=threads)
    try:
        results = fly(engine, controller)
    finally:
        engine.close()
    wall = time.perf_counter() - wall0
    steps = sum(int(r.online.get("steps", 0)) for r in results)
    return BatchResult(results, list(engine.errors), wall, threads, steps)
