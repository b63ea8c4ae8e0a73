"""Rerun recordings of a run: one ``.rrd`` per run, on the duration timeline ``sim_time``.

:class:`RerunLogger` is a :mod:`runner <armftc.runner>` observer. It never logs one call per
physics step: ``on_step`` only counts rows (the rows already live in the
:class:`~armftc.runner.SimulationResult`), and every ``chunk_rows`` rows the new slice goes
out in one ``send_columns`` call per entity. ``on_end`` always sends the rest, the metrics
and, for a failed run, the error, then flushes the stream, so a run that diverged or was
interrupted still leaves a readable recording of everything up to the failure.

Entity paths (the constants below; values per row unless marked static):

  world                      static z-up view coordinates
  world/vehicle              Transform3D: position and orientation of the body origin
  world/vehicle/hull/*       static: shapes built from the vehicle's MJCF geoms
                             (:func:`armftc.shapes.hull_shapes`)
  world/path/desired         static line strip of the reference path
  world/path/actual          the path flown: a segment every ``trail_period`` s, shown up to
                             the time cursor (the blueprint's visible time range)
  error/{x,y,z,psi}          eta_d - eta, m and rad
  s_norm                     ||s|| of the controller (when its telemetry has ``s``)
  thrust/{X,Y,Z,N}           [commanded, applied] body-frame force/moment, N and N m
  thrust/{X,Y,Z,N}/limit     [+tau_max, -tau_max], two rows spanning the run
  controller/<key>           every key of the controller's ``telemetry()`` (ARM-FTC:
                             s, phi_hat, integral; RISE: s, integral), one series per
                             component, named <key>[i]
  attitude                   [roll, pitch], rad
  disturbance                body-frame [X, Y, Z, N] of the disturbance
  metrics                    TextDocument (markdown) written at the end, headed by the
                             run's outcome (armftc.outcome: tracked, capsized, ...)
  error_message              TextDocument, only when the run failed
  camera/chase               H.264 VideoStream of :class:`armftc.rendering.FrameRenderer`

Typical use (the Rerun example pattern)::

    parser = argparse.ArgumentParser(); rr.script_add_args(parser)
    parser.set_defaults(save="helix.rrd")          # a file unless --serve / --connect
    args = parser.parse_args()
    rec = rr.script_setup(args, "armftc_helix", default_blueprint=make_blueprint(
        telemetry=controller_telemetry(controller), has_video=True))
    try:
        simulate(..., observers=[RerunLogger(vehicle=vehicle)], recording=rec)
    finally:
        rr.script_teardown(args)

or ``rec = open_recording("run.rrd", blueprint=make_blueprint(...))`` without argparse.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from armftc.metrics import AXES, format_table
from armftc.outcome import OutcomeThresholds, classify

__all__ = ["RerunLogger", "make_blueprint", "open_recording", "metrics_markdown",
           "read_recording", "read_video_stream", "TIMELINE", "VEHICLE", "DESIRED_PATH", "ACTUAL_PATH", "ERROR",
           "S_NORM", "THRUST", "CONTROLLER", "ATTITUDE", "DISTURBANCE", "METRICS",
           "ERROR_MESSAGE", "CAMERA"]

TIMELINE = "sim_time"
WORLD = "world"
VEHICLE = "world/vehicle"
HULL = "world/vehicle/hull"
DESIRED_PATH = "world/path/desired"
ACTUAL_PATH = "world/path/actual"
ERROR = "error"                  # error/x, error/y, error/z, error/psi
S_NORM = "s_norm"
THRUST = "thrust"                # thrust/X ... thrust/N and thrust/<axis>/limit
CONTROLLER = "controller"      # controller/<telemetry key>
ATTITUDE = "attitude"
DISTURBANCE = "disturbance"
METRICS = "metrics"
ERROR_MESSAGE = "error_message"
CAMERA = "camera/chase"

THRUST_AXES = ("X", "Y", "Z", "N")

_DESIRED_COLOR = (80, 200, 255)
_ACTUAL_COLOR = (255, 140, 0)
# Series colours live in the blueprint (view overrides), the series names in the data.
_COMMAND_COLORS = [(90, 160, 255), (255, 120, 40)]   # commanded, applied
_LIMIT_COLOR = (150, 150, 150)
_AXIS_COLORS = [(230, 60, 60), (60, 180, 75), (60, 110, 230), (200, 120, 230)]  # x y z psi


# ----------------------------------------------------------------------------- blueprint
def make_blueprint(*, telemetry=(), has_video: bool = False) -> rrb.Blueprint:
    """The default layout: 3-D scene, camera and metrics on the left; tracking error, ||s||,
    thrust, the controller's telemetry (one tab per key of ``telemetry``, a dict or a
    sequence of key names), attitude and disturbance on the right. Series colours are view
    overrides here (commanded blue, applied orange, limits grey; x, y, z, psi red, green,
    blue, violet); the series names are logged with the data."""
    keys = list(telemetry)
    # the flown path is logged as segments; show every segment up to the cursor
    flown = rrb.VisibleTimeRanges(rrb.VisibleTimeRange(
        TIMELINE, start=rrb.TimeRangeBoundary.infinite(),
        end=rrb.TimeRangeBoundary.cursor_relative()))
    left: list = [rrb.Spatial3DView(origin=WORLD, name="scene",
                                    overrides={ACTUAL_PATH: flown})]
    if has_video:
        left.append(rrb.Spatial2DView(origin=CAMERA, name="chase camera"))
    left.append(rrb.TextDocumentView(origin=METRICS, name="metrics"))

    top = [rrb.TimeSeriesView(origin=ERROR, name="tracking error [m, rad]", overrides={
        f"{ERROR}/{a}": rr.SeriesLines(colors=[c]) for a, c in zip(AXES, _AXIS_COLORS)})]
    if "s" in keys:
        top.append(rrb.TimeSeriesView(origin=S_NORM, name="||s||"))
    thrust = rrb.Tabs(*[rrb.TimeSeriesView(
        origin=f"{THRUST}/{a}", name=f"thrust {a}", overrides={
            f"{THRUST}/{a}": rr.SeriesLines(colors=_COMMAND_COLORS),
            f"{THRUST}/{a}/limit": rr.SeriesLines(colors=[_LIMIT_COLOR] * 2, widths=[1.0] * 2)})
        for a in THRUST_AXES], name="thrust")
    bottom: list = [thrust]
    if keys:  # phi_hat has 32 series: no legend
        bottom.append(rrb.Tabs(*[rrb.TimeSeriesView(
            origin=f"{CONTROLLER}/{k}", name=k,
            plot_legend=rrb.PlotLegend(visible=k != "phi_hat")) for k in keys],
            name="controller"))
    bottom.append(rrb.Tabs(rrb.TimeSeriesView(origin=ATTITUDE, name="roll, pitch [rad]",
                                              overrides={ATTITUDE: rr.SeriesLines(
                                                  colors=_AXIS_COLORS[:2])}),
                           rrb.TimeSeriesView(origin=DISTURBANCE, name="disturbance"),
                           name="attitude / disturbance"))
    right = rrb.Vertical(rrb.Horizontal(*top), rrb.Grid(*bottom))
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(*left, row_shares=[3, 2, 1][:len(left)]), right,
                       column_shares=[1, 1]),
        rrb.TimePanel(state="expanded"),
        collapse_panels=False,
    )


def open_recording(path: str | Path, *, application_id: str = "armftc",
                   recording_id: str | None = None,
                   blueprint: rrb.Blueprint | None = None) -> rr.RecordingStream:
    """A new recording stream that saves to ``path`` (an ``.rrd`` file).

    The path is checked before anything is written, so bad input leaves an existing file
    untouched. Call ``rec.disconnect()`` at the end to write the file's footer (a file without
    it, e.g. after a crash, is still readable).
    """
    p = Path(path)
    if p.suffix != ".rrd":
        raise ValueError(f"recording path: expected a file name ending in .rrd, got {str(p)!r}")
    if p.is_dir():
        raise ValueError(f"recording path {str(p)!r} is a directory; expected a .rrd file name")
    if not p.parent.is_dir():
        raise ValueError(f"recording path {str(p)!r}: folder {str(p.parent)!r} does not exist")
    if not isinstance(application_id, str) or not application_id:
        raise ValueError(f"application_id: expected a non-empty string, got {application_id!r}")
    rec = rr.RecordingStream(application_id, recording_id=recording_id)
    rec.save(p, default_blueprint=blueprint)
    return rec


def read_recording(path: str | Path) -> dict[str, dict]:
    """What a ``.rrd`` file holds, per entity path (without the leading "/"):
    ``{"rows": temporal rows, "static": static rows, "times": sorted sim_time values (s),
    "chunks": [rerun.chunk.Chunk, ...]}``. Reads files without a footer too (a run that
    crashed before ``disconnect``)."""
    import warnings

    import pyarrow as pa
    from rerun.chunk import RrdReader

    out: dict[str, dict] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "no footer" for files of interrupted runs
        reader = RrdReader(str(path))
    for ch in reader.stream():
        e = out.setdefault(ch.entity_path.lstrip("/"),
                           {"rows": 0, "static": 0, "times": [], "chunks": []})
        e["chunks"].append(ch)
        if ch.is_static:
            e["static"] += ch.num_rows
            continue
        e["rows"] += ch.num_rows
        if TIMELINE in ch.timeline_names:
            col = ch.to_record_batch().column(TIMELINE).cast(pa.int64())
            e["times"].extend(v * 1e-9 for v in col.to_pylist())
    for e in out.values():
        e["times"] = sorted(e["times"])
    return out


def read_video_stream(path: str | Path, entity: str = CAMERA) -> tuple[np.ndarray, list[bytes]]:
    """The H.264 samples of a ``VideoStream`` entity in a ``.rrd`` file and their sim_time
    values (s), in time order (decode them with :func:`armftc.video.decode_samples`)."""
    import pyarrow as pa

    rows = []
    for ch in read_recording(path).get(entity.lstrip("/"), {"chunks": []})["chunks"]:
        batch = ch.to_record_batch()
        if ch.is_static or "VideoStream:sample" not in batch.schema.names:
            continue
        times = batch.column(TIMELINE).cast(pa.int64()).to_pylist()
        samples = batch.column("VideoStream:sample").to_pylist()
        rows += [(t * 1e-9, bytes(s[0])) for t, s in zip(times, samples)]
    rows.sort(key=lambda r: r[0])
    return np.array([t for t, _ in rows]), [s for _, s in rows]


# ----------------------------------------------------------------------------- metrics text
def _num(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        return ", ".join(_num(x) for x in v)
    return str(v)


def metrics_markdown(metrics: dict, error: str | None = None,
                     outcome: str | None = None) -> str:
    """A markdown document of a run's metrics (and its error, if it failed); ``outcome``:
    a line (:meth:`armftc.outcome.Outcome.summary`) shown at the top."""
    lines = ["# Run", ""]
    if outcome:
        lines += [f"**Outcome:** {outcome}", ""]
    if error:
        lines += [f"**Run failed:** `{error}`", ""]
    else:
        lines += ["Completed." if metrics.get("completed") else "Not completed.", ""]
    lines += ["| metric | value |", "|---|---|"]
    lines += [f"| {k} | {_num(v)} |" for k, v in metrics.items()]
    try:
        table = format_table([metrics])
    except (KeyError, TypeError, ValueError):
        table = None
    if table:
        lines += ["", "```", table, "```"]
    lines += ["", f"Per-axis lists are [{', '.join(AXES)}] (error) or [X, Y, Z, N] (thrust)."]
    return "\n".join(lines)


# ----------------------------------------------------------------------------- the observer
class RerunLogger:
    """Observer that writes a run into the Rerun recording handed to ``on_start`` (see the
    module docstring; None there means the global recording).

    Args:
      decimation: log every ``decimation``-th control row (rows 0, d, 2d, ...).
      chunk_rows: control rows per ``send_columns`` batch.
      vehicle: the :class:`~armftc.vehicle.Vehicle` whose geoms give the hull shapes
        (default: ``Vehicle.load()``, the package's ``auv.xml``).
      trail_period: simulated seconds between updates of the flown path line.
      reference: optional ``reference(t)``; when given, the full desired path is logged at
        the start (else at the end, from the rows).
      thresholds: :class:`~armftc.outcome.OutcomeThresholds` of the run's outcome, which
        ``on_end`` computes (kept as ``self.outcome``) and writes at the top of ``metrics``.
    """

    def __init__(self, *, decimation: int = 1, chunk_rows: int = 1000, vehicle=None,
                 trail_period: float = 0.2, reference=None, thresholds=None):
        for name, v in (("decimation", decimation), ("chunk_rows", chunk_rows)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"{name}: expected an integer >= 1, got {v!r}")
        if not isinstance(trail_period, (int, float)) or not trail_period > 0:
            raise ValueError(f"trail_period: expected seconds > 0, got {trail_period!r}")
        if reference is not None and not callable(reference):
            raise ValueError("reference: expected a callable reference(t) -> ReferenceSample")
        from armftc.shapes import hull_shapes  # imports mujoco: only when a logger is made
        from armftc.vehicle import Vehicle

        self.recording: rr.RecordingStream | None = None
        self.decimation = int(decimation)
        self.chunk_rows = int(chunk_rows)
        self.trail_period = float(trail_period)
        self.reference = reference
        if thresholds is not None and not isinstance(thresholds, OutcomeThresholds):
            raise ValueError(f"thresholds: expected OutcomeThresholds or None, got "
                             f"{type(thresholds).__name__}")
        self.thresholds = thresholds
        self.outcome = None     # the Outcome of the last run, set by on_end
        self.vehicle = Vehicle.load() if vehicle is None else vehicle
        self._hull = hull_shapes(self.vehicle)  # validated now, before a run opens anything
        self._sent = 0          # next row index (a multiple of decimation) not yet sent
        self._pending = 0       # rows filled since the last send
        self._trail_next = 0.0  # simulated time of the next flown-path update
        self.rows_sent = 0

    # ------------------------------------------------------------------ helpers
    def _rec(self):
        return {} if self.recording is None else {"recording": self.recording}

    def _log(self, path, *archetypes, static=False):
        rr.log(path, *archetypes, static=static, **self._rec())

    def _send(self, path, t, columns):
        rr.send_columns(path, indexes=[rr.TimeColumn(TIMELINE, duration=t)], columns=columns,
                        **self._rec())

    # ------------------------------------------------------------------ observer
    def on_start(self, plant, controller, result, recording=None) -> None:
        if recording is not None and not isinstance(recording, rr.RecordingStream):
            raise ValueError(f"recording: expected a rerun.RecordingStream or None, got "
                             f"{type(recording).__name__}")
        self.recording = recording
        self._sent = 0
        self._pending = 0
        self.rows_sent = 0
        self.outcome = None
        t0 = float(plant.t)
        self._t0 = t0
        self._trail_next = t0
        self._trail_last = -1
        self._desired, self._desired_last, self._desired_next = [], None, 0
        self._log(WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self._log(VEHICLE, rr.TransformAxes3D(0.5), static=True)
        for name, arch in self._hull:
            self._log(f"{HULL}/{name}", arch, static=True)
        # series styles
        for a in AXES:
            self._log(f"{ERROR}/{a}", rr.SeriesLines(names=[f"e_{a}"]), static=True)
        if "s" in result.telemetry:
            self._log(S_NORM, rr.SeriesLines(names=["||s||"]), static=True)
        for key, series in result.telemetry.items():
            width = int(np.prod(series.shape[1:]))
            names = [key] if series.ndim == 1 else [f"{key}[{j}]" for j in range(width)]
            self._log(f"{CONTROLLER}/{key}", rr.SeriesLines(names=names), static=True)
        lim = np.asarray(result.tau_max, dtype=float)
        t_span = np.array([t0, t0 + float(result.duration)])
        for i, a in enumerate(THRUST_AXES):
            self._log(f"{THRUST}/{a}", rr.SeriesLines(names=["commanded", "applied"]),
                      static=True)
            self._log(f"{THRUST}/{a}/limit", rr.SeriesLines(names=["+max", "-max"]),
                      static=True)
            self._send(f"{THRUST}/{a}/limit", t_span,
                       rr.Scalars.columns(scalars=np.tile([lim[i], -lim[i]], (2, 1))))
        self._log(ATTITUDE, rr.SeriesLines(names=["roll", "pitch"]), static=True)
        self._log(DISTURBANCE, rr.SeriesLines(names=list(THRUST_AXES)), static=True)
        if self.reference is not None:
            ts = np.linspace(t0, t0 + float(result.duration),
                             max(2, int(math.ceil(50 * float(result.duration))) + 1))
            pts = np.array([np.asarray(self.reference(t).eta, dtype=float)[:3] for t in ts])
            self._log_desired(pts)

    def _log_desired(self, pts):
        self._log(DESIRED_PATH, rr.LineStrips3D([pts], colors=[_DESIRED_COLOR], radii=[0.01]),
                  static=True)

    def on_step(self, k: int, plant, result) -> None:
        self._pending += 1
        if self._pending >= self.chunk_rows:
            self.send_pending(result)

    def send_pending(self, result, *, final: bool = False) -> None:
        """Send the rows filled since the last call (``on_step`` calls it every chunk)."""
        self._pending = 0
        if result.n:
            self._send_trail(result, result.n, final=final)
        n, d, off = result.n, self.decimation, result.offset
        if n <= self._sent:
            return
        if self.reference is None:     # the desired path, 50 points per simulated second
            stride = max(1, int(round(0.02 / result.row_dt)))
            first = -(-self._desired_next // stride) * stride
            self._desired.append(result.eta_d[first - off:n - off:stride, :3].copy())
            self._desired_next = n
            self._desired_last = (None if (n - 1) % stride == 0
                                  else result.eta_d[n - 1 - off, :3].copy())
        idx = slice(self._sent - off, n - off, d)
        self._sent = ((n + d - 1) // d) * d
        t = result.t[idx]
        if len(t) == 0:
            return
        self.rows_sent += len(t)
        self._send(VEHICLE, t, rr.Transform3D.columns(
            translation=result.position[idx], quaternion=result.quat[idx][:, [1, 2, 3, 0]]))
        e = result.e[idx]
        for i, a in enumerate(AXES):
            self._send(f"{ERROR}/{a}", t, rr.Scalars.columns(scalars=e[:, i]))
        tel = result.telemetry
        if "s" in tel:
            self._send(S_NORM, t, rr.Scalars.columns(
                scalars=np.linalg.norm(tel["s"][idx].reshape(len(t), -1), axis=1)))
        for key, series in tel.items():
            self._send(f"{CONTROLLER}/{key}", t, rr.Scalars.columns(
                scalars=series[idx].reshape(len(t), -1)))
        tc, ta = result.tau_cmd[idx], result.tau_applied[idx]
        for i, a in enumerate(THRUST_AXES):
            self._send(f"{THRUST}/{a}", t, rr.Scalars.columns(
                scalars=np.stack([tc[:, i], ta[:, i]], axis=1)))
        self._send(ATTITUDE, t, rr.Scalars.columns(scalars=result.rpy[idx][:, :2]))
        self._send(DISTURBANCE, t, rr.Scalars.columns(scalars=result.tau_disturbance[idx]))

    def _send_trail(self, result, n: int, *, final: bool = False) -> None:
        """The flown path as line-strip segments, one every ``trail_period`` simulated
        seconds (and, with ``final``, one to the last row), each from the previous segment's
        end to the row of its time, thinned to at most 20 points per simulated second. Each
        point is logged once, so the recording grows linearly with the duration; the
        blueprint's visible time range on this entity draws every segment up to the time
        cursor, which is the path flown so far."""
        cdt, off = result.row_dt, result.offset
        stride = max(1, int(round(0.05 / cdt)))
        last = n - 1
        rows = []
        while self._trail_next <= result.t[last - off] + 1e-9:
            rows.append(min(last, int(round((self._trail_next - self._t0) / cdt))))
            self._trail_next += self.trail_period
        if final and (not rows or rows[-1] != last) and self._trail_last != last:
            rows.append(last)
        if not rows:
            return
        strips = []
        for k in rows:
            k0 = max(self._trail_last, 0)
            first = -(-(k0 + 1) // stride) * stride          # next multiple of the stride
            idx = np.unique(np.r_[k0, np.arange(first, k + 1, stride), k])
            strips.append(result.position[idx - off])
            self._trail_last = k
        self._send(ACTUAL_PATH, result.t[np.array(rows) - off], rr.LineStrips3D.columns(
            strips=strips, colors=[_ACTUAL_COLOR] * len(strips), radii=[0.01] * len(strips)))

    def on_end(self, result, error: BaseException | None) -> None:
        try:
            self.send_pending(result, final=True)
            n = result.n
            if n and self.reference is None:  # thinned to 50 points per simulated second
                last = [] if self._desired_last is None else [self._desired_last[None]]
                pts = np.vstack(self._desired + last)
                self._log_desired(pts)
            msg = result.error or (None if error is None else f"{type(error).__name__}: {error}")
            self.outcome = classify(result, error, self.thresholds)
            self._log(METRICS, rr.TextDocument(metrics_markdown(result.metrics, msg,
                                                                self.outcome.summary()),
                                               media_type=rr.MediaType.MARKDOWN), static=True)
            if msg:
                self._log(ERROR_MESSAGE, rr.TextDocument(
                    f"# Run failed\n\nat t = {result.t[n - 1 - result.offset] if n else 0.0:.4f} s "
                    f"(last logged row {n - 1})\n\n```\n{msg}\n```",
                    media_type=rr.MediaType.MARKDOWN), static=True)
        finally:
            self._flush_stream()

    def _flush_stream(self) -> None:
        rec = self.recording if self.recording is not None else rr.get_global_data_recording()
        if rec is not None:
            rec.flush()  # blocking until the data is written to the sink
