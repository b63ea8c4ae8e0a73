"""Rerun recordings: written in batches, read back, complete up to a failure."""

from __future__ import annotations

import math
import shutil
import subprocess

import numpy as np
import pytest
import rerun as rr
import rerun.blueprint as rrb

import armftc
from armftc.viz.recording import (ACTUAL_PATH, ATTITUDE, CAMERA, CONTROLLER, DESIRED_PATH,
                              DISTURBANCE, ERROR, ERROR_MESSAGE, METRICS, S_NORM, THRUST,
                              VEHICLE, RerunLogger, make_blueprint, open_recording,
                              read_recording)

DT = 1e-3
PER_ROW = [VEHICLE, *(f"{ERROR}/{a}" for a in ("x", "y", "z", "psi")), S_NORM,
           *(f"{THRUST}/{a}" for a in "XYZN"), f"{CONTROLLER}/s", f"{CONTROLLER}/phi_hat",
           ATTITUDE, DISTURBANCE]


class PD:
    """World-frame PD rotated into the body frame, with telemetry ``s`` and a fake
    ``phi_hat`` so that every logged series exists. ``nan_after`` makes it diverge."""

    name = "pd"

    def __init__(self, *, nan_after: float | None = None, adaptive: bool = True):
        self.nan_after = nan_after
        self.s = np.zeros(4)
        if adaptive:
            self.phi_hat = np.zeros(32)

    def reset(self):
        self.s = np.zeros(4)

    def telemetry(self):
        out = {"s": self.s}
        if hasattr(self, "phi_hat"):
            out["phi_hat"] = self.phi_hat
        return out

    def __call__(self, t, state, ref):
        e, ed = ref.eta - state.eta, ref.eta_dot - state.eta_dot
        self.s = ed + e
        if hasattr(self, "phi_hat"):
            self.phi_hat = np.full(32, t)
        if self.nan_after is not None and t >= self.nan_after:
            return np.full(4, np.nan)
        f = 200.0 * e + 100.0 * ed
        c, s = math.cos(state.eta[3]), math.sin(state.eta[3])
        return np.array([c * f[0] + s * f[1], -s * f[0] + c * f[1], f[2], f[3]])


class Bomb:
    """Observer that raises ``exc`` after step ``k``."""

    def __init__(self, k, exc):
        self.k, self.exc = k, exc

    def on_start(self, *a):
        pass

    def on_step(self, k, plant, result):
        if k == self.k:
            raise self.exc

    def on_end(self, *a):
        pass


pytestmark = [pytest.mark.usefixtures("strict_rerun"),
              pytest.mark.slow]  # recordings and frames: not in the mutation selection


def _text(entity):
    col = entity["chunks"][0].to_record_batch().column("TextDocument:text")
    v = col.to_pylist()[0]
    return v[0] if isinstance(v, list) else v


def _run(path, duration, *, controller=None, observers=(), blueprint=None, **logger_kw):
    rec = open_recording(path, blueprint=make_blueprint(telemetry=["s", "phi_hat"])
                         if blueprint is None else blueprint)
    logger = RerunLogger(**logger_kw)
    try:
        armftc.simulate(armftc.SimplifiedPlant(dt=DT), controller or PD(), armftc.Helix(),
                        duration, observers=[logger, *observers], recording=rec)
    finally:
        rec.flush()
    return rec, logger


@pytest.mark.parametrize("decimation, chunk_rows", [(1, 1000), (3, 100), (7, 64)])
def test_rows_match_run_length_and_decimation(tmp_path, decimation, chunk_rows):
    path = tmp_path / "run.rrd"
    rec, logger = _run(path, 0.5, decimation=decimation, chunk_rows=chunk_rows)
    rec.disconnect()
    data = read_recording(path)
    n_rows = 500
    expected = math.ceil(n_rows / decimation)
    assert logger.rows_sent == expected
    for ent in PER_ROW:
        assert data[ent]["rows"] == expected, ent
        np.testing.assert_allclose(data[ent]["times"], np.arange(0, n_rows, decimation) * DT,
                                   atol=1e-9)
    # saturation limits span the run; the paths and the hull are there
    for a in "XYZN":
        np.testing.assert_allclose(data[f"{THRUST}/{a}/limit"]["times"], [0.0, 0.5])
    assert data[DESIRED_PATH]["static"] == 1
    strip = data[DESIRED_PATH]["chunks"][0].to_record_batch().column("LineStrips3D:strips")
    pts = strip.to_pylist()[0][0]
    assert len(pts) == 26  # rows 0, 20, ..., 480 (50 per second) and the last row, 499
    np.testing.assert_allclose(pts[-1], armftc.Helix()((n_rows - 1) * DT).eta[:3], atol=1e-6)
    assert data[ACTUAL_PATH]["rows"] >= 3
    assert data[ACTUAL_PATH]["times"][-1] == pytest.approx((n_rows - 1) * DT)
    assert any(k.startswith(f"{VEHICLE}/hull/") for k in data)
    doc = _text(data[METRICS])
    assert "rms_error" in doc and "Completed" in doc
    assert ERROR_MESSAGE not in data


def test_batched_not_per_step(tmp_path):
    """One chunk per entity per batch: 500 rows in chunks of 100 give about 5 chunks."""
    path = tmp_path / "run.rrd"
    rec, _ = _run(path, 0.5, chunk_rows=100)
    rec.disconnect()
    chunks = read_recording(path)[f"{ERROR}/x"]["chunks"]
    temporal = [c for c in chunks if not c.is_static]
    assert 1 <= len(temporal) <= 6
    assert sum(c.num_rows for c in temporal) == 500


def test_controller_without_s_or_phi(tmp_path):
    class Plain:
        name = "plain"

        def reset(self):
            pass

        def __call__(self, t, state, ref):
            return np.zeros(4)

    path = tmp_path / "run.rrd"
    rec, _ = _run(path, 0.1, controller=Plain())
    rec.disconnect()
    data = read_recording(path)
    assert S_NORM not in data and not any(k.startswith(f"{CONTROLLER}/") for k in data)
    assert data[f"{ERROR}/x"]["rows"] == 100


def _scalars(entity):
    """(rows, components) of a Scalars entity, in time order."""
    rows = []
    for ch in entity["chunks"]:
        if ch.is_static:
            continue
        batch = ch.to_record_batch()
        if "Scalars:scalars" in batch.schema.names:
            rows += batch.column("Scalars:scalars").to_pylist()
    return np.array(rows, dtype=float)


def test_a_new_telemetry_key_is_recorded_without_touching_runner_or_logger(tmp_path):
    """A user controller adds a signal of its own: it reaches the result and the recording
    under controller/<key>, with the values it had after each call."""

    class Gained(PD):
        name = "gained"

        def telemetry(self):
            return {**super().telemetry(), "gain": np.array([self.s[0], 2.0 * self.s[1]])}

    path = tmp_path / "run.rrd"
    rec, _ = _run(path, 0.2, controller=Gained(), decimation=5)
    rec.disconnect()
    data = read_recording(path)
    ent = data[f"{CONTROLLER}/gain"]
    np.testing.assert_allclose(ent["times"], np.arange(0, 200, 5) * DT, atol=1e-9)
    got = _scalars(ent)
    s = _scalars(data[f"{CONTROLLER}/s"])
    assert got.shape == (40, 2)
    np.testing.assert_allclose(got, np.stack([s[:, 0], 2.0 * s[:, 1]], axis=1))
    names = [c for c in ent["chunks"] if c.is_static][0].to_record_batch()
    assert names.column("SeriesLines:names").to_pylist()[0] == ["gain[0]", "gain[1]"]
    # ||s|| is the norm of the recorded s (the series the reaching time is read from)
    np.testing.assert_allclose(_scalars(data[S_NORM])[:, 0], np.linalg.norm(s, axis=1))


@pytest.mark.parametrize("exc", [RuntimeError("boom"), KeyboardInterrupt()],
                         ids=["exception", "keyboard-interrupt"])
def test_interrupted_run_leaves_readable_recording(tmp_path, exc):
    path = tmp_path / "run.rrd"
    rec = open_recording(path)
    with pytest.raises(type(exc)):
        armftc.simulate(armftc.SimplifiedPlant(dt=DT), PD(), armftc.Helix(), 1.0,
                        observers=[RerunLogger(chunk_rows=100), Bomb(250, exc)],
                        recording=rec)
    # no disconnect: the file has no footer, as after a crash, and must still read back
    data = read_recording(path)
    for ent in PER_ROW:
        assert data[ent]["rows"] == 251, ent
        assert data[ent]["times"][-1] == pytest.approx(0.25)
    assert type(exc).__name__ in _text(data[ERROR_MESSAGE])
    assert "failed" in _text(data[METRICS])
    rec.disconnect()


def test_diverged_run_leaves_rows_up_to_failure(tmp_path):
    path = tmp_path / "run.rrd"
    rec = open_recording(path)
    with pytest.raises(armftc.SimulationDivergedError):
        armftc.simulate(armftc.SimplifiedPlant(dt=DT), PD(nan_after=0.3), armftc.Helix(), 1.0,
                        observers=[RerunLogger(chunk_rows=128)], recording=rec)
    data = read_recording(path)
    # the row at t = 0.3 s issued the NaN command and was never completed
    assert data[f"{ERROR}/x"]["rows"] == 300
    assert data[f"{ERROR}/x"]["times"][-1] == pytest.approx(0.299)
    assert "SimulationDivergedError" in _text(data[ERROR_MESSAGE])
    rec.disconnect()


def test_bad_input_leaves_existing_file_alone(tmp_path):
    good = tmp_path / "keep.rrd"
    rec, _ = _run(good, 0.05)
    rec.disconnect()
    before = good.read_bytes()
    with pytest.raises(ValueError, match=r"\.rrd"):
        open_recording(tmp_path / "keep.txt")
    with pytest.raises(ValueError, match="does not exist"):
        open_recording(tmp_path / "missing" / "keep.rrd")
    (tmp_path / "dir.rrd").mkdir()
    with pytest.raises(ValueError, match="directory"):
        open_recording(tmp_path / "dir.rrd")
    for kw in ({"decimation": 0}, {"chunk_rows": 2.5}, {"trail_period": -1},
               {"reference": 3}):
        with pytest.raises(ValueError):
            RerunLogger(**kw)
    with pytest.raises(ValueError, match="RecordingStream"):
        armftc.simulate(armftc.SimplifiedPlant(dt=DT), PD(), armftc.Helix(), 0.01,
                        observers=[RerunLogger()], recording="keep.rrd")
    assert good.read_bytes() == before


@pytest.mark.parametrize("telemetry, has_video", [(["s", "phi_hat", "extra"], True), ([], False)])
def test_blueprint_is_saved_with_the_recording(tmp_path, telemetry, has_video):
    bp = make_blueprint(telemetry=telemetry, has_video=has_video)
    assert isinstance(bp, rrb.Blueprint)
    path = tmp_path / "run.rrd"
    rec, _ = _run(path, 0.05, blueprint=bp)
    rec.disconnect()
    from rerun.chunk import RrdReader
    reader = RrdReader(str(path))
    (store,) = reader.blueprints()
    views = set()  # (view class, origin) of every view the saved blueprint holds
    colors = {}    # entity -> series colours set by a view override
    for chunk in reader.stream(store=store):
        batch = chunk.to_record_batch()
        path = chunk.entity_path
        if "/overrides/" in path and "SeriesLines:colors" in batch.schema.names:
            entity = path.split("/overrides/", 1)[1].split("/visualizers/", 1)[0]
            colors[entity] = batch.column("SeriesLines:colors").to_pylist()[0]
        if "ViewBlueprint:class_identifier" in batch.schema.names:
            kind, origin = (batch.column(f"ViewBlueprint:{c}").to_pylist()[0][0]
                            for c in ("class_identifier", "space_origin"))
            views.add((kind, origin))
    expected = {("3D", "world"), ("TextDocument", METRICS), ("TimeSeries", ERROR),
                ("TimeSeries", ATTITUDE), ("TimeSeries", DISTURBANCE),
                *(("TimeSeries", f"{THRUST}/{a}") for a in "XYZN"),
                *(("TimeSeries", f"{CONTROLLER}/{k}") for k in telemetry)}
    if "s" in telemetry:
        expected.add(("TimeSeries", S_NORM))
    if has_video:
        expected.add(("2D", CAMERA))
    assert views == expected
    # styling through the blueprint: commanded / applied thrust in two colours, limits grey
    for a in "XYZN":
        assert len(set(colors[f"{THRUST}/{a}"])) == 2
        assert colors[f"{THRUST}/{a}/limit"] == [0x969696FF] * 2
    assert len({colors[f"{ERROR}/{a}"][0] for a in ("x", "y", "z", "psi")}) == 4


def test_reference_gives_the_full_desired_path_at_start(tmp_path):
    path = tmp_path / "run.rrd"
    rec = open_recording(path)
    with pytest.raises(RuntimeError):
        armftc.simulate(armftc.SimplifiedPlant(dt=DT), PD(), armftc.Helix(), 2.0,
                        observers=[RerunLogger(reference=armftc.Helix()),
                                   Bomb(10, RuntimeError("stop"))], recording=rec)
    rec.disconnect()
    strip = read_recording(path)[DESIRED_PATH]["chunks"][0].to_record_batch()
    pts = strip.column("LineStrips3D:strips").to_pylist()[0][0]
    assert len(pts) == 101  # 50 points per second over the whole 2 s, not just 10 rows
    np.testing.assert_allclose(pts[-1], armftc.Helix()(2.0).eta[:3], atol=1e-6)


@pytest.mark.skipif(shutil.which("rerun") is None, reason="rerun CLI not installed")
def test_rerun_cli_verifies_file(tmp_path):
    path = tmp_path / "run.rrd"
    rec, _ = _run(path, 0.1)
    rec.disconnect()
    p = subprocess.run(["rerun", "rrd", "verify", str(path)], capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 0, p.stderr


def test_progress_line(tmp_path):
    import io

    from armftc.sim.progress import Progress
    out = io.StringIO()
    with pytest.raises(RuntimeError):
        armftc.simulate(armftc.SimplifiedPlant(dt=DT), PD(), armftc.Helix(), 0.2,
                        observers=[Progress(out, interval=1e-9, force=True),
                                   Bomb(99, RuntimeError("stop"))])
    last = out.getvalue().rstrip("\n").split("\r")[-1]
    # tqdm's last line: the label, how far the run got (0.1 of 0.2 s), and the outcome
    assert last.startswith("simplified/pd stopped: RuntimeError:  50%")
    assert "0.1/0.2 s" in last and "x real time" in last
    assert Progress(io.StringIO()).enabled is False  # not a terminal: silent


def test_hull_shapes_are_the_vehicles_visible_geoms(tmp_path):
    """Every visible geom of the body, in the body frame, with its own size and colour; a
    different hull gives different shapes."""
    from armftc.viz.shapes import hull_shapes
    from armftc.vehicles.vehicle import Vehicle
    from test_rendering import red_hull_model

    default = Vehicle.load()
    m = default.model
    visible = {m.geom(i).name for i in range(m.ngeom)
               if m.geom_bodyid[i] == default.body_id and m.geom_group[i] < 3
               and m.geom_rgba[i][3] > 0}
    assert {name for name, _ in hull_shapes(default)} == visible and len(visible) >= 5

    red = dict(hull_shapes(Vehicle.load(red_hull_model(tmp_path / "red.xml"))))
    assert set(red) == visible | {"sonar_dome"}
    dome = red["sonar_dome"]
    assert isinstance(dome, rr.Ellipsoids3D)
    np.testing.assert_allclose(dome.centers.as_arrow_array().to_pylist()[0], [0.2, 0, 0.12],
                               atol=1e-6)
    np.testing.assert_allclose(dome.half_sizes.as_arrow_array().to_pylist()[0], [0.09] * 3)
    hull = red["hull"]
    assert isinstance(hull, rr.Cylinders3D)
    assert hull.colors.as_arrow_array().to_pylist() == [0xFF0000FF]
    g = m.geom("hull")
    assert hull.lengths.as_arrow_array().to_pylist()[0] == pytest.approx(2 * g.size[1])
    with pytest.raises(ValueError, match="Vehicle"):
        hull_shapes("auv.xml")
    bare = tmp_path / "bare.xml"
    bare.write_text("<mujoco><worldbody><body name='auv'><freejoint/>"
                    "<geom size='0.1' group='3'/></body></worldbody></mujoco>")
    with pytest.raises(ValueError, match="no visible geom"):
        hull_shapes(Vehicle.load(bare))
