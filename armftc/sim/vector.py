"""Controllers of N vehicles at once, and the lockstep engine that runs them.

A :class:`VectorController` computes the commands of N vehicles in one call, with arrays
of shape (N, ...): NumPy, PyTorch, a learned policy. The :class:`Lockstep` engine advances
the N vehicles together, one control period at a time, in compiled code on all cores, and
hands the control step to Python once per period for all of them::

    class PD(VectorController):
        def __call__(self, t, states, references):      # (N, 4) arrays
            return 40.0 * (references.eta - states.eta) + 30.0 * (
                references.eta_dot - states.eta_dot)

    runs = [BatchRun(pd, params=drawn[i]) for i in range(1024)]
    batch = simulate_batch("mujoco", runs, 60.0)          # the lockstep engine

Each vehicle keeps its own parameters, reference, disturbance, current, thrusters, sensor
noise and seed, and flies exactly what :func:`armftc.simulate` flies under the same
commands, bit for bit (the engine calls the closed loop's own read-out and plant-step
kernels, :mod:`armftc.engine.lockstep`). A vehicle that diverges stops alone (its
``active`` flag drops); the others go on.

``states`` is a :class:`VectorState`: what the controllers see (with sensor noise, the
noisy pose, rate and body velocity), plus the true roll-pitch-yaw and 6-DOF body
velocity; ``references`` a :class:`~armftc.model.references.ReferenceSample` of (N, 4)
arrays. Rows of vehicles that have stopped hold their last values; their commands are
not used.
"""

from __future__ import annotations

import math
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Sequence

import numpy as np

from armftc.controllers.vector import (VectorController, VectorState, is_vector_controller,
                                       residual_laws)
from armftc.model.references import ReferenceSample

__all__ = ["Lockstep", "fly", "VectorController", "VectorState", "is_vector_controller",
           "residual_laws"]


def _layout(widths: dict) -> dict:
    out, c = {}, 0
    for name, w in widths.items():
        if not isinstance(name, str) or not name or "/" in name:
            raise ValueError(f"telemetry_widths: key {name!r}: expected a non-empty string "
                             "without '/'")
        if isinstance(w, bool) or not isinstance(w, (int, np.integer)) or w < 1:
            raise ValueError(f"telemetry_widths[{name!r}]: expected an integer width >= 1, "
                             f"got {w!r}")
        out[name] = (c, c + int(w))
        c += int(w)
    return out


class _Named:
    def __init__(self, name):
        self.name = name


class Lockstep:
    """N vehicles in lockstep (module docstring).

    Args:
      plants: N built-in plants (``plant.kernel_args()``), each reset to its initial state,
        all at t = 0 and with the same step.
      references: N built-in references (Helix, Constant).
      duration: simulated seconds of each run.
      run: :class:`armftc.RunOptions` (control period, decimation, thresholds; no window).
      name: the controller's name in the results.
      telemetry_widths: {name: width} recorded per vehicle after each control call.
      laws: N compiled controllers whose command the caller's corrects (``residual``), or
        None. With laws, each result records the law's telemetry, not the caller's.
      sensor_noise: N :class:`~armftc.model.environment.SensorNoise` or None.
      threads: worker threads (None: every core).

    Per period: :meth:`observe` (the read-out; with ``laws`` also their commands
    ``tau0``), then :meth:`advance` with the (N, 4) commands; :meth:`results` at the end.
    """

    def __init__(self, plants: Sequence, references: Sequence, duration: float, *,
                 run=None, name: str = "vector", telemetry_widths: dict | None = None,
                 laws: Sequence | None = None, sensor_noise: Sequence | None = None,
                 threads: int | None = None):
        from armftc.engine import lockstep as LS
        from armftc.engine import packed
        from armftc.sim.runner import check_threads, control_steps, run_options

        plants, references = list(plants), list(references)
        n = len(plants)
        if n < 1:
            raise ValueError("plants: expected at least one plant")
        if len(references) != n:
            raise ValueError(f"references: expected {n} (one per plant), got {len(references)}")
        run = run_options(run)
        if run.window is not None:
            raise ValueError("window: the lockstep engine keeps every kept row (bound the "
                             "memory with decimation)")
        if not isinstance(duration, (int, float)) or not math.isfinite(duration) \
                or duration <= 0:
            raise ValueError(f"duration: expected a finite number of seconds > 0, got "
                             f"{duration!r}")
        dt = plants[0].dt
        control_dt = dt if run.control_dt is None else run.control_dt
        substeps = control_steps(control_dt, dt)
        n_rows = int(round(duration / control_dt))
        if n_rows < 1:
            raise ValueError(f"duration = {duration} s is shorter than one control period "
                             f"({control_dt} s)")
        noise = [None] * n if sensor_noise is None else list(sensor_noise)
        if len(noise) != n:
            raise ValueError(f"sensor_noise: expected {n} entries, got {len(noise)}")
        self.laws = None if laws is None else list(laws)
        if self.laws is not None and len(self.laws) != n:
            raise ValueError(f"laws: expected {n} compiled controllers, got {len(self.laws)}")
        widths = dict(telemetry_widths or {})
        layout = _layout(widths) if self.laws is None else {}
        w = max([b for _, b in layout.values()], default=0)
        self.cs = np.zeros((n, max(w, 1)))
        self.telemetry_layout = layout
        self.n, self.n_rows, self.control_dt, self.substeps = n, n_rows, control_dt, substeps
        self.decimation = run.decimation
        self.run_opts = run
        self.plants = plants
        self._named = _Named(name)
        self._fused, self._results, self._acc = [None] * n, [None] * n, [None] * n
        # each vehicle's bundle, kept alive here, and its row of the kernels' tables
        self._bundles = [None] * n
        self._vs = packed.tables(n)
        self._law_fn = None
        for i, (p, ref) in enumerate(zip(plants, references)):
            if p.dt != dt:
                raise ValueError(f"plants[{i}]: expected step {dt} s, got {p.dt} s")
            self._install(i, p, ref, None if self.laws is None else self.laws[i], noise[i])
        law_fn = self._law_fn
        if law_fn is not None and law_fn not in LS.LAW_OBSERVERS:
            raise ValueError("laws: the lockstep engine corrects armftc's own laws only")
        self._observe_law = None if law_fn is None else LS.LAW_OBSERVERS[law_fn]
        self._ls = LS
        self.obs = np.zeros((n, LS.OBS_SIZE))
        self.tau0 = np.zeros((n, 4))
        self._code = np.zeros(n, dtype=np.int64)
        self.status = np.zeros(n, dtype=np.int64)
        self.active = np.ones(n, dtype=np.bool_)
        self.stopped_at = np.full(n, -1, dtype=np.int64)   # the control step that failed
        self.errors: list = [None] * n
        self.k = 0                                        # control periods run
        self.ks = np.zeros(n, dtype=np.int64)             # each vehicle's control step
        self.t0 = 0.0
        threads = min(check_threads(threads), n)
        bounds = np.linspace(0, n, threads + 1).round().astype(int)
        self._slices = [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]
        self._pool = ThreadPoolExecutor(len(self._slices), thread_name_prefix="armftc-lockstep") \
            if len(self._slices) > 1 else None
        self._lock = threading.Lock()
        self._observed = False
        self._finished = False

    def _install(self, i, p, ref, law, noise):
        """Vehicle i's bundle, kept alive in ``_bundles``, written as row i of the tables."""
        from armftc.engine import packed
        self._bundles[i] = self._vehicle(i, p, ref, law, noise)
        packed.pack(self._bundles[i], self._vs, i)

    def _vehicle(self, i, p, ref, law, noise):
        """Vehicle i's bundle (armftc.engine.layout.Vehicle), its result and statistics."""
        from armftc.controllers.compiled import ControllerKernel
        from armftc.engine import layout as Y
        from armftc.engine import loop as L
        from armftc.sim.adapter import Fused, controller_args
        from armftc.sim.runner import _new_result

        if not hasattr(p, "kernel_args"):
            raise ValueError(f"plants[{i}]: {type(p).__name__} has no compiled step; the "
                             "lockstep engine runs armftc's plants")
        if p.t != 0.0:
            raise ValueError(f"plants[{i}]: expected a plant reset to t = 0, got t = {p.t}")
        if law is not None:
            cargs = controller_args(law)
            if cargs is None:
                raise ValueError(f"laws[{i}]: expected a compiled controller (ARM-FTC, the "
                                 "known variant, RISE)")
            if self._law_fn is None:
                self._law_fn = cargs.law
            elif cargs.law is not self._law_fn:
                raise ValueError("laws: every vehicle must run the same law")
            law.reset()
        else:
            self.cs[i] = 0.0
            cargs = ControllerKernel(None, np.zeros(1), self.cs[i], dict(self.telemetry_layout))
        from armftc.model.environment import navigation
        fused = Fused.build_parts(p, cargs, ref, noise,
                                  navigation(noise, self.control_dt,
                                             self.run_opts.command_latency))
        if fused is None:
            raise ValueError(f"vehicle {i}: its reference and disturbance must be armftc's "
                             "own (Helix, Constant; the paper's disturbance)")
        run = self.run_opts
        result, rows, _ = _new_result(p, self._named, fused, self.n_rows, run.decimation, None,
                                      self.control_dt, self.n_rows * self.control_dt, noise)
        acc = L.new_acc()
        fused.steps[0] = p.steps_taken
        self._fused[i], self._results[i], self._acc[i] = fused, result, acc
        return Y.Vehicle(
            Y.Span(0, self.n_rows, self.n_rows, run.decimation, 0.0, self.control_dt,
                   self.substeps, p.dt, fused.steps),
            fused.pargs, Y.LawArgs(cargs.params, cargs.state, fused.tel_idx, fused.s_lo),
            fused.signals,
            Y.Outputs(fused.c_ext, run.reach_threshold, math.radians(run.capsize_deg), rows, 0,
                      acc, fused.buf))

    def replace(self, i: int, plant, reference, *, law=None, sensor_noise=None) -> None:
        """Start vehicle i again at control step 0 on ``plant`` (reset to t = 0), the
        others where they are: an episode's reset in a vector environment."""
        if (law is None) != (self.laws is None):
            raise ValueError("replace: give a law exactly when the engine runs laws")
        if plant.dt != self.plants[0].dt:
            raise ValueError(f"plant: expected step {self.plants[0].dt} s, got {plant.dt} s")
        self._install(i, plant, reference, law, sensor_noise)
        self.plants[i] = plant
        if law is not None:
            self.laws[i] = law
        self.ks[i] = 0
        self.active[i] = True
        self.stopped_at[i] = -1
        self.status[i] = 0
        self.errors[i] = None

    # ------------------------------------------------------------------ per period
    @property
    def t(self) -> float:
        return self.t0 + self.k * self.control_dt

    @property
    def done(self) -> bool:
        return self.k >= self.n_rows or not self.active.any()

    def _each(self, fn, *args):
        """``fn`` (a kernel of armftc.engine.lockstep) over every thread's slice of the
        vehicles, MuJoCo's timers off (armftc.engine.timers)."""
        from armftc.engine import timers
        with timers.off():
            if self._pool is None:
                lo, hi = self._slices[0]
                fn(self._vs, lo, hi, *args)
                return
            futures = [self._pool.submit(fn, self._vs, lo, hi, *args)
                       for lo, hi in self._slices]
            for f in futures:
                f.result()

    def observe(self):
        """The read-out of the current control step: (states, references) as the
        controller takes them, views of ``obs``; with ``laws`` their commands in ``tau0``."""
        if self.done:
            raise ValueError(f"the run is over (control step {self.k} of {self.n_rows})")
        LS = self._ls
        if self._observe_law is None:
            self._each(LS.observe_many, self.ks, self.active, self.obs)
        else:
            self._each(self._observe_law, self.ks, self.active, self.obs, self.tau0,
                       self._code)
            bad = self.active & (self._code != 0)
            for i in np.flatnonzero(bad):
                self._stop(int(i), LS.LAW_FAILED)
        self._observed = True
        return self.views()

    def start(self, mask=None):
        """The read-out of the current control step of the vehicles in ``mask`` (default:
        the active ones) into ``obs``, without a law: an episode's first observation."""
        m = self.active if mask is None else (np.asarray(mask, dtype=np.bool_) & self.active)
        self._each(self._ls.observe_many, self.ks, m, self.obs)
        return self.views()

    def hold(self, u, n: int = 1) -> np.ndarray:
        """A vector environment's step, after :meth:`start` (or the previous hold): without
        laws, one control period under the commands ``u`` (N, 4); with laws, ``n`` control
        periods of each vehicle's law plus the correction ``u``, held; then the read-out of
        the next step into ``obs``. Vehicles at their last control step are not stepped.
        Returns the ``active`` flags."""
        u = np.ascontiguousarray(u, dtype=float)
        if u.shape != (self.n, 4):
            raise ValueError(f"u: expected shape ({self.n}, 4), got {u.shape}")
        if isinstance(n, bool) or int(n) != n or n < 1:
            raise ValueError(f"hold: n: expected a whole number of control periods >= 1, got "
                             f"{n!r}")
        if self.laws is None and n != 1:
            raise ValueError("hold: n > 1 needs laws (without them the period is control_dt)")
        go = self.active & (self.ks < self.n_rows)
        self.status[:] = 0
        if self.laws is None:
            self._each(self._ls.hold_many, self.ks, go, u, self.obs, self.status)
        else:
            self._each(self._ls.LAW_HOLDERS[self._law_fn], self.ks, go, u, int(n), self.obs,
                       self.status)
        for i in np.flatnonzero(go & (self.status != 0)):
            self._stop(int(i), int(self.status[i]))
        return self.active

    def views(self):
        o, LS = self.obs, self._ls
        states = VectorState(o[:, LS.O_SEEN_ETA:LS.O_SEEN_ETA + 4],
                             o[:, LS.O_SEEN_ETA_DOT:LS.O_SEEN_ETA_DOT + 4],
                             o[:, LS.O_SEEN_NU:LS.O_SEEN_NU + 4],
                             o[:, LS.O_RPY:LS.O_RPY + 3], o[:, LS.O_NU6:LS.O_NU6 + 6])
        refs = ReferenceSample(o[:, LS.O_REF:LS.O_REF + 4], o[:, LS.O_REF_DOT:LS.O_REF_DOT + 4],
                               o[:, LS.O_REF_DDOT:LS.O_REF_DDOT + 4])
        return states, refs

    def set_telemetry(self, values: dict) -> None:
        """Write the controller's telemetry of this control step ({name: (N, width)})."""
        if values.keys() != self.telemetry_layout.keys():
            raise ValueError(f"telemetry(): expected the keys {sorted(self.telemetry_layout)}"
                             f" (telemetry_widths), got {sorted(values)}")
        for key, (a, b) in self.telemetry_layout.items():
            v = np.asarray(values[key], dtype=float)
            if v.shape != (self.n, b - a):
                raise ValueError(f"telemetry()[{key!r}]: expected shape {(self.n, b - a)}, "
                                 f"got {v.shape}")
            self.cs[:, a:b] = v

    def advance(self, tau) -> np.ndarray:
        """One control period of every active vehicle under ``tau`` (N, 4); returns the
        ``active`` flags after it."""
        if not self._observed:
            raise ValueError("advance: call observe() first, once per control step")
        tau = np.ascontiguousarray(tau, dtype=float)
        if tau.shape != (self.n, 4):
            raise ValueError(f"tau: expected shape ({self.n}, 4) body-frame [X, Y, Z, N], got "
                             f"{tau.shape}")
        self.status[:] = 0
        self._each(self._ls.advance_many, self.ks, self.active, tau, self.status)
        for i in np.flatnonzero(self.active & (self.status != 0)):
            self._stop(int(i), int(self.status[i]))
        self.k += 1
        self._observed = False
        return self.active

    def _stop(self, i: int, status: int) -> None:
        self.active[i] = False
        self.stopped_at[i] = self.ks[i]
        self.status[i] = status
        f = self._fused[i]
        self._advanced(i, status)
        self.errors[i] = f.error(status, int(self.ks[i]), self._results[i].controller)

    def _advanced(self, i: int, status: int) -> None:
        """Hand the plant its clock and last forces back, as Fused.run does."""
        from armftc.engine import layout as Y
        f = self._fused[i]
        steps = int(f.steps[0])
        if status in (Y.ST_MUJOCO_WARNING, Y.ST_NOT_POSITIVE_DEFINITE):
            steps -= 1
        took = self.ks[i] > 0 or status
        f.plant.kernel_advanced(steps, f.buf[Y.BUF_TAU:Y.BUF_TAU + 12] if took else None)

    # ------------------------------------------------------------------ the end
    def results(self, sim_wall: float = 0.0) -> list:
        """Each vehicle's :class:`~armftc.SimulationResult` with its metrics (a vehicle that
        stopped: the rows up to its failure, ``error`` set)."""
        from armftc.sim.runner import _summarize
        if not self._finished:
            for i in range(self.n):
                if self.active[i]:
                    self._advanced(i, 0)
            self._finished = True
            if self._pool is not None:
                self._pool.shutdown()
        out = []
        d = self.decimation
        for i, (r, acc) in enumerate(zip(self._results, self._acc)):
            k_end = int(self.ks[i])
            r.n = (k_end + d - 1) // d          # the rows of the steps finished, as simulate
            if self.errors[i] is not None:
                e = self.errors[i]
                r.error = f"{type(e).__name__}: {e}"
            _summarize(r, acc, k_end, self.n_rows, d, self.t0, self.control_dt,
                       self.run_opts.capsize_deg, self.run_opts.reach_threshold, sim_wall)
            out.append(r)
        return out

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None


def fly(engine: Lockstep, controller: VectorController | None = None) -> list:
    """Run ``engine`` to its end under ``controller`` (with the engine's ``laws``: their
    commands plus the controller's correction, or the laws alone when it is None); returns
    :meth:`Lockstep.results`."""
    import time

    if controller is None and engine.laws is None:
        raise ValueError("fly: give a controller, or an engine with laws")
    if controller is not None:
        controller.reset(np.ones(engine.n, dtype=np.bool_))
    wall0 = time.perf_counter()
    try:
        states, refs = engine.start()
        zero = np.zeros((engine.n, 4))
        while not engine.done:
            if controller is None:
                u = zero
            else:
                u = np.asarray(controller(engine.t, states, refs), dtype=float)
                if u.shape != (engine.n, 4):
                    raise ValueError(f"controller {controller.name!r} returned shape "
                                     f"{u.shape}; expected ({engine.n}, 4) body-frame "
                                     "[X, Y, Z, N]")
                if engine.laws is None and engine.telemetry_layout:
                    engine.set_telemetry(controller.telemetry())
            engine.hold(u)
            engine.k += 1
    finally:
        wall = time.perf_counter() - wall0
    return engine.results(wall)


