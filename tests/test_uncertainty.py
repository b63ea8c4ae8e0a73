"""The uncertainty model of the robustness campaigns (armftc.campaign.uncertainty)."""

import dataclasses
import math

import numpy as np
import pytest

from armftc import AUVParams
from armftc.campaign.uncertainty import QuantitySpec, Uncertainty

NOMINAL = AUVParams()
N = 4000
KS_1PCT = 1.63 / math.sqrt(N)       # asymptotic 1 % critical value of the KS statistic

TABLE = {
    "mass": {"relative": 0.2},
    "added_mass": {"relative": 0.2, "distribution": "normal", "sigma": 0.1},   # h/sigma = 2
    "bg": {"absolute": 0.02},
    "buoyancy": {"absolute": 2.0},
    "disturbance_scale": {"relative": 0.3, "distribution": "normal", "sigma": 0.6},  # 0.5
    "initial_pose": {"absolute": [0.1, 0.2, 0.3, 0.05]},
}


@pytest.fixture(scope="module")
def draws():
    u = Uncertainty.from_table(TABLE)
    rng = np.random.default_rng(20220425)
    return [u.draw(NOMINAL, rng) for _ in range(N)]


def column(draws, name):
    return np.array([d.values[name] for d in draws])


def ks_statistic(x, cdf):
    """Kolmogorov-Smirnov distance between the sample x and the CDF (a numpy callable)."""
    f = cdf(np.sort(x))
    i = np.arange(1, len(x) + 1)
    return max(np.max(i / len(x) - f), np.max(f - (i - 1) / len(x)))


def uniform_cdf(h):
    return lambda x: np.clip((x + h) / (2 * h), 0.0, 1.0)


def phi(x):
    return 0.5 * (1.0 + math.erf(x / math.sqrt(2.0)))


def truncated_normal_cdf(sigma, h):
    lo, hi = phi(-h / sigma), phi(h / sigma)
    return np.vectorize(lambda x: (phi(min(max(x, -h), h) / sigma) - lo) / (hi - lo))


def truncated_normal_variance(sigma, h):
    a = h / sigma
    pdf = math.exp(-a * a / 2) / math.sqrt(2 * math.pi)
    return sigma ** 2 * (1.0 - 2 * a * pdf / (2 * phi(a) - 1))


# ----------------------------------------------------------------------- distributions
def test_uniform_mass_factors_follow_the_uniform_distribution(draws):
    x = column(draws, "mass") / NOMINAL.mass - 1.0
    assert np.all(np.abs(x) <= 0.2)
    assert ks_statistic(x, uniform_cdf(0.2)) < KS_1PCT
    assert abs(x.mean()) < 4 * 0.2 / math.sqrt(3 * N)
    assert x.var() == pytest.approx(0.2 ** 2 / 3, rel=0.08)
    assert x.min() < -0.199 and x.max() > 0.199     # fills both ends of its bounds
    # the check has power: the same sample is far from a normal of the same spread
    assert ks_statistic(x, truncated_normal_cdf(0.1, 0.2)) > 3 * KS_1PCT


@pytest.mark.parametrize("axis", range(6))
def test_added_mass_factors_follow_the_truncated_normal(draws, axis):
    x = column(draws, f"added_mass_{axis}") / NOMINAL.added_mass[axis] - 1.0
    assert np.all(np.abs(x) <= 0.2)
    assert ks_statistic(x, truncated_normal_cdf(0.1, 0.2)) < KS_1PCT
    assert ks_statistic(x, uniform_cdf(0.2)) > 3 * KS_1PCT
    assert abs(x.mean()) < 4 * 0.1 / math.sqrt(N)
    assert x.var() == pytest.approx(truncated_normal_variance(0.1, 0.2), rel=0.08)


def test_truncated_normal_wider_than_its_bounds(draws):
    # sigma = 0.6 > h = 0.3: the other branch of the sampler, close to (not) uniform
    x = column(draws, "disturbance_scale") - 1.0
    assert np.all(np.abs(x) <= 0.3)
    assert ks_statistic(x, truncated_normal_cdf(0.6, 0.3)) < KS_1PCT
    assert x.var() == pytest.approx(truncated_normal_variance(0.6, 0.3), rel=0.08)
    assert x.var() < 0.98 * 0.3 ** 2 / 3     # not the uniform's variance
    np.testing.assert_array_equal([d.disturbance_scale for d in draws], x + 1.0)


def test_absolute_quantities_stay_within_their_per_axis_bounds(draws):
    bg = column(draws, "bg")
    assert np.all(np.abs(bg - 0.061) <= 0.02) and np.ptp(bg) > 0.039
    assert ks_statistic(bg - 0.061, uniform_cdf(0.02)) < KS_1PCT
    pose = np.array([d.eta0_offset for d in draws])
    h = np.array([0.1, 0.2, 0.3, 0.05])
    assert np.all(np.abs(pose) <= h)
    np.testing.assert_allclose(np.abs(pose).max(axis=0), h, rtol=2e-3)


def test_draws_are_independent_across_axes_and_quantities(draws):
    names = ["mass", *(f"added_mass_{i}" for i in range(6)), "bg", "buoyancy",
             "disturbance_scale", *(f"initial_pose_{i}" for i in range(4))]
    r = np.corrcoef(np.array([column(draws, n) for n in names]))
    off = r[~np.eye(len(names), dtype=bool)]
    assert np.abs(off).max() < 4.5 / math.sqrt(N)


# ------------------------------------------------------------- what the plant receives
def test_drawn_params_are_the_values_of_the_table(draws):
    for d in draws[:50]:
        p, v = d.params, d.values
        assert p.mass == v["mass"]
        assert p.added_mass == tuple(v[f"added_mass_{i}"] for i in range(6))
        assert -p.cg[2] == pytest.approx(v["bg"], abs=1e-15)
        assert p.cg[:2] == NOMINAL.cg[:2]
        assert p.buoyancy == pytest.approx(p.weight + v["buoyancy"], abs=1e-12)
        np.testing.assert_array_equal(d.eta0_offset, [v[f"initial_pose_{i}"] for i in range(4)])
        # quantities not in the table stay nominal
        assert p.inertia == NOMINAL.inertia
        assert p.linear_damping == NOMINAL.linear_damping
        assert p.quadratic_damping == NOMINAL.quadratic_damping
        assert p.tau_max == NOMINAL.tau_max and p.gravity == NOMINAL.gravity
    assert set(draws[0].values) == set(Uncertainty.from_table(TABLE).columns)


def test_draw_reproduces_the_documented_stream():
    u = Uncertainty.from_table(TABLE)
    d = u.draw(NOMINAL, np.random.default_rng(7))
    root = int(np.random.default_rng(7).integers(2 ** 63))
    for q in u.quantities:
        sub = np.random.default_rng(np.random.SeedSequence(root, spawn_key=tuple(q.name.encode())))
        x = q.sample(sub)
        if q.name == "mass":
            assert d.params.mass == NOMINAL.mass * (1 + x[0]) == d.values["mass"]
        elif q.name == "added_mass":
            assert d.params.added_mass == tuple(np.array(NOMINAL.added_mass) * (1 + x))
        elif q.name == "bg":      # positive x lowers the CG: more BG
            assert d.params.cg[2] == NOMINAL.cg[2] - x[0]
            assert (d.values["bg"] > 0.061) == (x[0] > 0)
        elif q.name == "buoyancy":
            assert d.params.buoyancy == d.params.weight + x[0]
            assert d.values["buoyancy"] == x[0]
        elif q.name == "disturbance_scale":
            assert d.disturbance_scale == 1 + x[0]
        elif q.name == "initial_pose":
            np.testing.assert_array_equal(d.eta0_offset, x)


def test_bg_sign_positive_offset_lowers_the_cg():
    u = Uncertainty.from_table({"bg": {"absolute": 0.05}})
    rng = np.random.default_rng(3)
    ds = [u.draw(NOMINAL, rng) for _ in range(200)]
    more = [d for d in ds if d.values["bg"] > 0.061]
    assert 50 < len(more) < 150
    assert all(d.params.cg[2] < -0.061 for d in more)
    assert all(d.params.cg[2] >= -0.061 for d in ds if d.values["bg"] <= 0.061)


def test_mass_draw_keeps_the_buoyancy_excess():
    u = Uncertainty.from_table({"mass": {"relative": 0.2}})
    d = u.draw(NOMINAL, np.random.default_rng(1))
    assert d.params.mass != NOMINAL.mass and d.params.buoyancy is None   # neutral stays neutral
    trimmed = dataclasses.replace(NOMINAL, buoyancy=100.0)
    d = u.draw(trimmed, np.random.default_rng(1))
    assert d.params.buoyancy - d.params.weight == pytest.approx(100.0 - trimmed.weight)
    assert d.params.buoyancy != 100.0
    # with a trimmed nominal, the drawn excess is e0 + x
    ub = Uncertainty.from_table({"buoyancy": {"absolute": 1.0}})
    d = ub.draw(trimmed, np.random.default_rng(1))
    assert d.values["buoyancy"] == pytest.approx(d.params.buoyancy - d.params.weight)
    assert abs(d.params.buoyancy - 100.0) <= 1.0 and d.params.buoyancy != 100.0


def test_inertia_draws_are_conditioned_on_a_physical_body():
    u = Uncertainty.from_table({"inertia": {"relative": 0.4}})
    rng = np.random.default_rng(5)
    drawn = np.array([u.draw(NOMINAL, rng).params.inertia for _ in range(300)])
    factors = drawn / np.array(NOMINAL.inertia) - 1
    assert np.all(np.abs(factors) <= 0.4)
    ix, iy, iz = drawn.T
    assert np.all(ix + iy >= iz)
    # unconditioned, a sizeable share of such factors would have been no body at all
    raw = np.random.default_rng(5).uniform(-0.4, 0.4, size=(300, 3))
    rx, ry, rz = (1 + raw.T) * np.array(NOMINAL.inertia)[:, None]
    assert np.mean(rx + ry < rz) > 0.05


def test_buoyancy_bounds_that_allow_a_negative_force_are_rejected():
    u = Uncertainty.from_table({"buoyancy": {"absolute": 90.0}, "mass": {"relative": 0.2}})
    with pytest.raises(ValueError, match=r"^uncertainty\.buoyancy: .* < 0"):
        u.draw(NOMINAL, np.random.default_rng(0))
    Uncertainty.from_table({"buoyancy": {"absolute": 70.0}, "mass": {"relative": 0.2}}).check(
        NOMINAL)    # 98.1 * 0.8 - 70 > 0: fine


# -------------------------------------------------------------------- determinism, levels
def test_same_seed_same_draw_different_seed_different_draw():
    u = Uncertainty.from_table(TABLE)
    a, b = (u.draw(NOMINAL, np.random.default_rng(11)) for _ in range(2))
    c = u.draw(NOMINAL, np.random.default_rng(12))
    assert a.values == b.values and a.params == b.params
    np.testing.assert_array_equal(a.eta0_offset, b.eta0_offset)
    assert all(a.values[k] != c.values[k] for k in a.values)
    rng = np.random.default_rng(11)
    assert u.draw(NOMINAL, rng).values != u.draw(NOMINAL, rng).values   # the stream moves on


def test_each_draw_takes_one_number_and_quantities_do_not_shift_each_other():
    full, none = Uncertainty.from_table(TABLE), Uncertainty.none()
    r1, r2, r3 = (np.random.default_rng(4) for _ in range(3))
    full.draw(NOMINAL, r1)
    none.draw(NOMINAL, r2)
    r3.integers(2 ** 63)
    assert r1.random() == r2.random() == r3.random()
    only_mass = Uncertainty.from_table({"mass": TABLE["mass"]})
    d_full = full.draw(NOMINAL, np.random.default_rng(9))
    d_mass = only_mass.draw(NOMINAL, np.random.default_rng(9))
    assert d_mass.values == {"mass": d_full.values["mass"]}


def test_scaled_zero_is_the_nominal_and_two_doubles_the_spread():
    u = Uncertainty.from_table(TABLE)
    d0 = u.scaled(0).draw(NOMINAL, np.random.default_rng(2))
    assert d0.params == NOMINAL
    assert d0.disturbance_scale == 1.0 and not d0.eta0_offset.any()
    assert d0.values["mass"] == NOMINAL.mass and d0.values["buoyancy"] == 0.0

    def offsets(v, seed):
        d = v.draw(NOMINAL, np.random.default_rng(seed))
        return np.array([d.params.mass - NOMINAL.mass, d.values["added_mass_1"] - 75.0,
                         d.values["bg"] - 0.061, d.values["buoyancy"],
                         d.disturbance_scale - 1.0, *d.eta0_offset])

    one, two = u.scaled(1), u.scaled(2)
    # common random numbers: the same stream gives exactly proportional offsets
    for seed in range(20):
        np.testing.assert_allclose(offsets(two, seed), 2 * offsets(one, seed), rtol=1e-12,
                                   atol=1e-14)
    rng = np.random.default_rng(8)
    x = np.array([two.draw(NOMINAL, rng).params.mass / NOMINAL.mass - 1 for _ in range(500)])
    assert 0.39 < np.abs(x).max() <= 0.4
    q = two.quantities[1]
    assert q.name == "added_mass" and q.half_width == (0.4,) * 6 and q.sigma == (0.2,) * 6


@pytest.mark.parametrize("level, match", [
    (5, "relative half-width must be < 1"), (-1, ">= 0"), (float("nan"), ">= 0"),
    ("2", ">= 0"),
])
def test_scaled_rejects_bad_levels(level, match):
    with pytest.raises(ValueError, match=match):
        Uncertainty.from_table(TABLE).scaled(level)


def test_none_and_empty_table_draw_the_nominal():
    assert Uncertainty.from_table({}) == Uncertainty.none()
    d = Uncertainty.none().draw(NOMINAL, np.random.default_rng(0))
    assert d.params is NOMINAL and d.values == {} and d.disturbance_scale == 1.0
    np.testing.assert_array_equal(d.eta0_offset, np.zeros(4))
    with pytest.raises(ValueError):
        d.eta0_offset[0] = 1.0


def test_table_round_trip_and_broadcast():
    u = Uncertainty.from_table(TABLE)
    assert Uncertainty.from_table(u.to_table()) == u
    assert u.columns[:2] == ("mass", "added_mass_0")       # canonical, not table, order
    pose = Uncertainty.from_table({"initial_pose": {"absolute": 0.1}}).quantities[0]
    assert pose.half_width == (0.1,) * 4 and pose.distribution == "uniform"


# ----------------------------------------------------------------------- bad input
@pytest.mark.parametrize("table, match", [
    ({"mas": {"relative": 0.2}}, r"unknown uncertain quantity 'mas'; expected one of mass, "),
    ({"mass": {"absolute": 0.2}}, r"give its half-width as 'relative', not 'absolute'"),
    ({"bg": {"relative": 0.02}}, r"give its half-width as 'absolute', not 'relative'"),
    ({"buoyancy": {"relative": 0.1}}, r"'absolute'"),
    ({"mass": {"relative": 0.2, "distribution": "gauss"}}, r"unknown distribution 'gauss'"),
    ({"mass": {"relative": -0.1}}, r"half-width must be >= 0"),
    ({"bg": {"absolute": -0.01}}, r"half-width must be >= 0"),
    ({"mass": {"relative": float("nan")}}, r"finite"),
    ({"bg": {"absolute": float("inf")}}, r"finite"),
    ({"mass": {"relative": 1.0}}, r"must be < 1"),
    ({"disturbance_scale": {"relative": 1.5}}, r"must be < 1"),
    ({"added_mass": {"relative": [0.1, 0.1, 0.1, 0.1, 0.1, 1.0]}}, r"must be < 1"),
    ({"mass": {"relative": 0.2, "distribution": "normal", "sigma": 0}}, r"sigma must be > 0"),
    ({"mass": {"relative": 0.2, "distribution": "normal", "sigma": -0.1}}, r"sigma must be > 0"),
    ({"mass": {"relative": 0.2, "distribution": "normal"}}, r"needs 'sigma'"),
    ({"mass": {"relative": 0.2, "sigma": 0.1}}, r"'sigma' is for distribution = \"normal\""),
    ({"initial_pose": {"absolute": [0.1, 0.1, 0.1]}}, r"needs 4 values .* list of 3"),
    ({"added_mass": {"relative": [0.1] * 5}}, r"needs 6 values"),
    ({"initial_pose": {"absolute": 0.1, "distribution": "normal", "sigma": [0.1, 0.1]}},
     r"sigma needs 4 values"),
    ({"mass": {"relative": 0.2, "max": 3}}, r"unknown key 'max'"),
    ({"mass": 0.2}, r"expected a table"),
    ({"mass": {}}, r"missing 'relative'"),
    ({"mass": {"relative": "0.2"}}, r"must be a number"),
    ({"mass": {"relative": True}}, r"must be a number"),
    ([("mass", 0.2)], r"expected a table of quantities"),
])
def test_bad_tables_raise_one_line_errors(table, match):
    with pytest.raises(ValueError, match=match) as info:
        Uncertainty.from_table(table)
    assert "\n" not in str(info.value)
    if isinstance(table, dict):
        name = next(iter(table))
        assert name in str(info.value)        # the message names the quantity


def test_spec_rejects_a_zero_sigma_with_a_nonzero_half_width():
    with pytest.raises(ValueError, match="sigma must be > 0"):
        QuantitySpec("mass", (0.1,), "normal", (0.0,))
    with pytest.raises(ValueError, match="given twice"):
        Uncertainty((QuantitySpec("mass", (0.1,)), QuantitySpec("mass", (0.2,))))
