"""From objects to the compiled loop's arguments, and back: the one place that knows how a
plant, a controller, a reference and a disturbance travel into :mod:`armftc.engine.loop`.

Each built-in plant hands its kernel arguments over through ``kernel_args()`` and takes the
loop's clock and last forces back through ``kernel_advanced()``; a compiled controller
through ``kernel()``; references and disturbances through their ``compiled_*`` functions.
"""

from __future__ import annotations

import numpy as np

from armftc.engine import layout as Y
from armftc.engine import loop as L
from armftc.engine import packed, timers

__all__ = ["Fused", "controller_args", "extra_widths"]


def extra_widths(plant, noise: bool) -> dict[str, int]:
    """The extra series of a run on ``plant``: with thrusters, each thruster's force and
    set-point, the achieved body wrench (6) and the allocation's scale; with a current, the
    water's world velocity; with sensor noise, the pose the controller saw."""
    out = {}
    th = getattr(plant, "thrusters", None)
    if th is not None:
        out.update(thrust=th.n, thrust_setpoint=th.n, wrench=6, allocation_scale=1)
    if getattr(plant, "current", None) is not None:
        out["current"] = 3
    if noise:
        out["seen_eta"] = 4
    return out



def controller_args(controller):
    """The :class:`~armftc.controllers.compiled.ControllerKernel` of a compiled controller
    (one whose ``__call__`` is CompiledController's), or None."""
    from armftc.controllers.compiled import CompiledController

    if isinstance(controller, CompiledController) and \
            type(controller).__call__ is CompiledController.__call__:
        return controller.kernel()
    return None


class Fused:
    """The compiled closed loop of one (plant, controller, reference, disturbance), all of
    them built-in; :meth:`build` returns None when one is not."""

    def __init__(self, plant, pargs, cargs, rargs, dargs, noise=None, nav=None):
        self.plant = plant
        self.pargs, self.cargs, self.rargs, self.dargs = pargs, cargs, rargs, dargs
        self.nnu = len(plant.nu)
        self.columns = L.columns(self.nnu, cargs.telemetry,
                               extra_widths(plant, noise is not None))
        self.c_ext = L.extra_offsets(self.columns)
        self.tel_idx = L.telemetry_index(cargs.telemetry)
        self.s_lo = cargs.telemetry["s"][0] if "s" in cargs.telemetry else -1
        self.noise = L.NO_NOISE if noise is None else (True, *noise.packed())
        self.signals = Y.Signals(rargs[0], rargs[1], dargs[0], dargs[1], *self.noise,
                                 *(L.NO_NAV if nav is None else nav))
        self.buf = np.zeros(Y.BUF_SIZE)
        self.steps = np.zeros(1, dtype=np.int64)
        self._vs = None

    @classmethod
    def build(cls, plant, controller, reference, noise=None, nav=None) -> "Fused | None":
        cargs = controller_args(controller)
        return None if cargs is None else cls.build_parts(plant, cargs, reference, noise, nav)

    @classmethod
    def build_parts(cls, plant, cargs, reference, noise=None, nav=None) -> "Fused | None":
        """:meth:`build` with the controller's kernel arguments ``cargs`` given (a
        :class:`~armftc.controllers.compiled.ControllerKernel`); ``nav``: the run's
        navigation arrays (armftc.model.environment.navigation; None: none)."""
        from armftc.model.disturbances import compiled_disturbance
        from armftc.model.references import compiled_reference

        pargs = plant.kernel_args() if hasattr(plant, "kernel_args") else None
        rargs, dargs = compiled_reference(reference), compiled_disturbance(plant.disturbance)
        if pargs is None or rargs is None or dargs is None:
            return None
        return cls(plant, pargs, cargs, rargs, dargs, noise, nav)

    def run(self, k0, k1, *, n_rows, decimation, t0, control_dt, substeps, reach_threshold,
            capsize_rad, rows, row0, acc) -> tuple[int, int]:
        """Control steps k0 .. k1 - 1 (see closed_loop); the plant's clock and last forces
        follow."""
        plant = self.plant
        self.steps[0] = plant.steps_taken
        c = self.cargs
        span = Y.Span(k0, k1, n_rows, decimation, t0, control_dt, substeps, plant.dt,
                      self.steps)
        out = Y.Outputs(self.c_ext, reach_threshold, capsize_rad, rows, row0, acc, self.buf)
        if self._vs is None:
            # the bundle as one row of the packed tables (armftc.engine.packed): its middle
            # arrays live as long as self (pargs, cargs, signals), the span's and outputs'
            # as long as this call; from the next span on, only its ends are rewritten
            self._vs = packed.tables(1)
            packed.pack(Y.Vehicle(span, self.pargs,
                                  Y.LawArgs(c.params, c.state, self.tel_idx, self.s_lo),
                                  self.signals, out), self._vs, 0)
        else:
            packed.pack_ends(span, out, self._vs, 0)
        loop = L.BUILTIN_LOOPS.get(c.law)
        with timers.off():
            status, k = loop(self._vs) if loop is not None else \
                L.closed_loop_packed(self._vs, c.law)
        b = self.buf
        steps = int(self.steps[0])
        if status in (Y.ST_MUJOCO_WARNING, Y.ST_NOT_POSITIVE_DEFINITE):
            # the step that raised does not count, as in Plant.step
            steps -= 1
        plant.kernel_advanced(steps, b[Y.BUF_TAU:Y.BUF_TAU + 12] if (k > k0 or status) else None)
        return int(status), int(k)

    def error(self, status: int, k: int, controller_name: str) -> BaseException:
        """The exception of a failed span, as the per-step plant would have raised it."""
        from armftc.errors import SimulationDivergedError

        plant = self.plant
        if status == Y.ST_NONFINITE_COMMAND:
            return SimulationDivergedError(plant.t, plant.state_vector(),
                                           f"non-finite command tau = {self.buf[Y.BUF_TAU:Y.BUF_TAU + 4]}")
        if status == Y.ST_TIME_BACKWARDS:
            from armftc.controllers.compiled import law_error
            return ValueError(law_error(controller_name, int(self.buf[Y.BUF_LAW_CODE]), plant.t))
        if status == Y.ST_NONFINITE_STATE:
            return SimulationDivergedError(plant.t, plant.state_vector())
        try:
            plant.raise_status(status, plant.t + plant.dt)
        except BaseException as exc:  # noqa: BLE001 - returned, raised by the caller
            return exc
        return RuntimeError(f"closed loop stopped with status {status}")
