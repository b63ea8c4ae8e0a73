"""Controller telemetry: what a controller reports after each call becomes a series of the
result, row for row; the reaching time is read from its "s"; bad telemetry is refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

import armftc
from armftc.controllers import ARMFTC, RISE, Controller, KnownParameterFTC
from armftc.sim.runner import controller_telemetry

DT = 1e-3


class Recorder:
    """Wraps a controller and keeps a copy of its telemetry after every call."""

    def __init__(self, inner):
        self.inner, self.seen = inner, []
        self.name = inner.name

    def reset(self):
        self.inner.reset()
        self.seen = []

    def telemetry(self):
        return self.inner.telemetry()

    def __call__(self, t, state, ref):
        tau = self.inner(t, state, ref)
        self.seen.append({k: np.array(v, dtype=float) for k, v in self.inner.telemetry().items()})
        return tau


def _run(ctrl, duration=0.05, **kw):
    return armftc.simulate(armftc.SimplifiedPlant(dt=DT), ctrl, armftc.Helix(), duration,
                           disturbance=armftc.PaperDisturbance(), eta0=(0.0, 1.0, 0.0, 0.0),
                           **kw)


@pytest.mark.parametrize("make, keys", [
    (ARMFTC, {"s": (4,), "phi_hat": (32,), "integral": (4,)}),
    (KnownParameterFTC, {"s": (4,), "phi_hat": (32,), "integral": (4,)}),
    (RISE, {"s": (4,), "integral": (4,)}),
])
def test_series_are_the_values_after_each_call(make, keys):
    rec = Recorder(make())
    r = _run(rec)
    assert {k: v.shape[1:] for k, v in r.telemetry.items()} == keys
    assert len(rec.seen) == r.n == 50
    for key in keys:
        np.testing.assert_array_equal(r.telemetry[key], np.array([s[key] for s in rec.seen]))
    # the values are the controller's own states, not copies of one another
    inner = rec.inner
    np.testing.assert_array_equal(r.telemetry["s"][-1], inner.s)
    np.testing.assert_array_equal(r.telemetry["integral"][-1], inner.integral)
    if "phi_hat" in keys:
        np.testing.assert_array_equal(r.telemetry["phi_hat"][-1], inner.phi_hat)
        assert r.phi_hat is r.telemetry["phi_hat"]
    assert r.s is r.telemetry["s"]
    assert np.any(r.telemetry["integral"][-1] != 0) and np.any(r.telemetry["s"][-1] != 0)


def test_controller_methods_report_their_states():
    a = ARMFTC()
    assert set(a.telemetry()) == {"s", "phi_hat", "integral"}
    a.integral = [1.0, 2.0, 3.0, 4.0]
    before = a.telemetry()
    np.testing.assert_array_equal(before["phi_hat"], a.phi_hat)
    np.testing.assert_array_equal(before["integral"], [1.0, 2.0, 3.0, 4.0])
    a.reset()                       # a snapshot: the state moving on does not change it
    np.testing.assert_array_equal(before["integral"], [1.0, 2.0, 3.0, 4.0])
    np.testing.assert_array_equal(a.telemetry()["integral"], np.zeros(4))
    r = RISE()
    r.integral = [5.0, 6.0, 7.0, 8.0]
    assert set(r.telemetry()) == {"s", "integral"}
    np.testing.assert_array_equal(r.telemetry()["integral"], [5.0, 6.0, 7.0, 8.0])

    class Mine(Controller):
        name = "mine"

        def __call__(self, t, state, ref):
            self.s = ref.eta - state.eta
            return np.zeros(4)

    m = Mine()
    assert set(m.telemetry()) == {"s"} and m.telemetry()["s"] is m.s


def test_trimmed_keeps_only_the_filled_rows_of_the_telemetry():
    r = _run(ARMFTC())
    r.n = 20
    t = r.trimmed()
    assert t.telemetry["phi_hat"].shape == (20, 32)
    np.testing.assert_array_equal(t.telemetry["s"], r.telemetry["s"][:20])
    assert t.telemetry["s"] is not r.telemetry["s"]


class Decaying:
    """telemetry s = exp(-t) [1, 0, 0, 0] and an extra scalar key."""

    name = "decay"

    def reset(self):
        self.t = 0.0

    def telemetry(self):
        return {"s": np.array([math.exp(-self.t), 0.0, 0.0, 0.0]), "clock": self.t}

    def __call__(self, t, state, ref):
        self.t = t
        return np.zeros(4)


class Matrix(Decaying):
    """A matrix-valued series besides the vector and the scalar."""

    def telemetry(self):
        return {**super().telemetry(), "m": self.t * np.arange(6.0).reshape(2, 3)}


def test_both_loops_fill_one_row_layout():
    """The Python loop's result, like the compiled loop's, is column views of one array laid
    out by engine.loop.columns (a scalar and a matrix series included), so a series written
    into the wrong columns, or reshaped in the wrong order, shows."""
    from armftc.engine.loop import columns

    py = _run(Matrix(), duration=0.05, run=armftc.RunOptions(control_dt=0.01))
    fast = armftc.simulate(armftc.make_plant("simplified"), ARMFTC(), armftc.Helix(), 0.05)
    for r in (py, fast):
        rows = r.t.base
        assert rows is not None and rows.ndim == 2
        for series in (r.eta, r.nu, r.tau_applied, *r.telemetry.values()):
            assert series.base is rows or series.base.base is rows
    cols = columns(4, {"s": (0, 4), "clock": (4, 5), "m": (5, 11)})
    rows = py.t.base
    assert py.telemetry["m"].shape == (5, 2, 3) and py.telemetry["clock"].shape == (5,)
    np.testing.assert_array_equal(rows[:, cols["telemetry/m"]].reshape(5, 2, 3),
                                  py.telemetry["m"])
    np.testing.assert_array_equal(py.telemetry["m"][:, 1, 2], 5.0 * py.t)
    np.testing.assert_array_equal(rows[:, cols["eta"]], py.eta)
    np.testing.assert_array_equal(rows[:, cols["nu"]], py.nu)


def test_reaching_time_is_read_from_the_telemetry_s():
    r = _run(Decaying(), duration=4.0, run=armftc.RunOptions(control_dt=0.01))
    # exp(-t) <= 0.05 from t = ln 20 = 2.996 s on: the first control instant after it, 3.00
    assert r.metrics["reaching_time_s"] == pytest.approx(3.0)
    assert r.telemetry["clock"].shape == (400,)
    np.testing.assert_allclose(r.telemetry["clock"], r.t)


def test_without_telemetry_nothing_is_recorded():
    class Zero:
        name = "zero"

        def reset(self):
            pass

        def __call__(self, t, state, ref):
            return np.zeros(4)

    r = _run(Zero())
    assert r.telemetry == {} and r.phi_hat is None
    assert r.s.shape == (50, 4) and np.all(np.isnan(r.s))
    assert r.metrics["reaching_time_s"] is None
    assert controller_telemetry(Zero()) == {}


class Bad(Decaying):
    def __init__(self, out):
        self.out = out

    def telemetry(self):
        return self.out(self.t)


@pytest.mark.parametrize("out, match", [
    (lambda t: [1.0, 2.0], "dict"),
    (lambda t: {"a/b": 1.0}, "without '/'"),
    (lambda t: {"": 1.0}, "non-empty"),
    (lambda t: {3: 1.0}, "string"),
    (lambda t: {"x": "high"}, "not numeric"),
])
def test_malformed_telemetry_is_refused_before_the_run(out, match):
    with pytest.raises(ValueError, match=match):
        _run(Bad(out))


@pytest.mark.parametrize("out, match", [
    (lambda t: {"x": np.zeros(2 if t < 0.02 else 3)}, r"telemetry\['x'\] changed shape"),
    (lambda t: {"x": 0.0} if t < 0.02 else {"y": 0.0}, "keys changed"),
])
def test_telemetry_that_changes_during_the_run_stops_it(out, match):
    with pytest.raises(ValueError, match=match) as info:
        _run(Bad(out))
    assert "t = 0.02" in "".join(getattr(info.value, "__notes__", []))
