"""Crack events (dem/events.py): hand-made logs with known clusters in 2-D and 3-D, the power-law estimator on
samples of a known discrete power law, bad parameters, and the events.csv of real 2-D and 3-D runs."""

import csv
import functools
import json
import math

import numpy as np
import pytest

from dem.events import (
    DISTANCE_DIAMETERS,
    MODES,
    check_parameters,
    crack_events,
    event_columns,
    fit_power_law,
    label_events,
    linking_wave_speed,
    window_steps_for,
    write_events,
)

D = 1e-3  # linking distance of the hand-made logs (m)
W = 10  # linking window of the hand-made logs (steps)


def log(points, steps, dim, modes=None):
    """A crack log: ``points`` (m) along x, padded with zeros to ``dim`` coordinates."""
    xyz = np.zeros((len(steps), dim))
    xyz[:, : np.shape(points)[1]] = points
    return xyz, np.asarray(steps), np.asarray(modes or ["tensile"] * len(steps))


@pytest.mark.parametrize("dim", [2, 3])
def test_two_bursts_far_apart_are_two_events(dim):
    a = [[0.0, 0.0], [0.3e-3, 0.0], [0.0, 0.4e-3]]
    b = [[0.02, 0.02], [0.0203, 0.02]]
    xyz, step, mode = log(a + b, [100, 101, 103, 100, 102], dim, ["tensile", "shear", "tensile", "shear", "shear"])
    ev = crack_events(xyz, step, mode, D, W)
    assert len(ev) == 2
    assert ev.size.tolist() == [3, 2]
    assert ev.by_mode.tolist() == [[2, 1], [0, 2]]  # MODES order: tensile, shear
    assert ev.first_step.tolist() == [100, 100] and ev.last_step.tolist() == [103, 102]
    centroid = np.zeros((2, dim))
    centroid[:, :2] = [[0.1e-3, 0.4e-3 / 3], [0.02015, 0.02]]
    assert np.allclose(ev.centroid_m, centroid, rtol=0, atol=1e-15)
    assert ev.extent_m == pytest.approx([0.5e-3, 0.3e-3], rel=1e-12)  # the 3-4-5 triangle's hypotenuse


@pytest.mark.parametrize("dim", [2, 3])
def test_a_chain_in_space_is_one_event_by_transitivity(dim):
    x = np.arange(8) * 0.9 * D  # each within D of the next; the ends 6.3 D apart
    xyz, step, mode = log(np.column_stack([x, np.zeros(8)]), np.full(8, 50), dim)
    ev = crack_events(xyz, step, mode, D, W)
    assert len(ev) == 1 and ev.size[0] == 8
    assert ev.extent_m[0] == pytest.approx(7 * 0.9 * D, rel=1e-12)


@pytest.mark.parametrize("dim", [2, 3])
def test_a_chain_in_time_is_one_event_by_transitivity(dim):
    steps = 200 + np.arange(6) * W  # each exactly W after the last (inclusive), the ends 5 W apart
    xyz, step, mode = log(np.zeros((6, 2)), steps, dim)
    ev = crack_events(xyz, step, mode, D, W)
    assert len(ev) == 1 and (ev.first_step[0], ev.last_step[0]) == (200, 200 + 5 * W)


@pytest.mark.parametrize("dim", [2, 3])
def test_a_break_just_outside_the_distance_or_the_window_is_its_own_event(dim):
    inside = log([[0.0, 0.0], [0.0, D]], [10, 10], dim)  # exactly at the distance: linked
    apart = log([[0.0, 0.0], [0.0, 1.001 * D]], [10, 10], dim)
    late = log([[0.0, 0.0], [0.0, 0.5 * D]], [10, 11 + W], dim)
    assert len(crack_events(*inside, D, W)) == 1
    assert len(crack_events(*apart, D, W)) == 2
    assert len(crack_events(*late, D, W)) == 2


@pytest.mark.parametrize("flat", [False, True])
def test_the_extent_of_a_large_event_is_its_largest_pair_distance(flat):
    """Above EXTENT_PAIRS_MAX breaks the extent is taken on the convex hull (or, for a flat event, on every
    pair): the same as the largest distance over all pairs."""
    from scipy.spatial.distance import pdist

    rng = np.random.default_rng(5)
    xyz = rng.uniform(0, 0.01, (2500, 3))
    if flat:
        xyz[:, 2] = 0.0  # coplanar: no 3-D hull
    ev = crack_events(xyz, np.zeros(2500, dtype=int), np.full(2500, "shear"), 2e-3, 1)
    assert len(ev) == 1 and ev.extent_m[0] == pdist(xyz).max()


def test_events_are_numbered_by_first_break_whatever_the_log_order():
    rng = np.random.default_rng(3)
    xyz = rng.uniform(0, 0.05, (400, 3))
    step = rng.permutation(2000)[:400]  # no two first breaks at one step: ties go by position in the log
    mode = np.array(MODES)[rng.integers(0, 2, 400)]
    label = label_events(xyz, step, 4e-3, 40)
    first = [step[label == e].min() for e in range(label.max() + 1)]
    assert first == sorted(first)
    ev = crack_events(xyz, step, mode, 4e-3, 40)
    p = rng.permutation(400)
    again = crack_events(xyz[p], step[p], mode[p], 4e-3, 40)
    for name in ("first_step", "last_step", "size", "by_mode", "extent_m"):
        assert np.array_equal(getattr(ev, name), getattr(again, name)), name
    assert np.allclose(ev.centroid_m, again.centroid_m, rtol=1e-14, atol=0)


def test_the_links_are_exactly_the_pairs_close_in_space_and_time():
    """Against a brute-force union of every pair (independent of the k-d tree and the sparse graph)."""
    rng = np.random.default_rng(11)
    n = 300
    xy, step = rng.uniform(0, 0.03, (n, 2)), rng.integers(0, 3000, n)
    parent = list(range(n))

    def root(i):
        while parent[i] != i:
            i = parent[i]
        return i

    for i in range(n):
        for j in range(i + 1, n):
            if math.dist(xy[i], xy[j]) <= 2e-3 and abs(int(step[i]) - int(step[j])) <= 60:
                parent[root(i)] = root(j)
    groups = {}
    for i in range(n):
        groups.setdefault(root(i), []).append(i)
    label = label_events(xy, step, 2e-3, 60)
    assert sorted(map(tuple, groups.values())) == sorted(tuple(np.flatnonzero(label == e))
                                                        for e in range(label.max() + 1))
    assert 1 < label.max() + 1 < n  # some linked, not all


@pytest.mark.parametrize("dim", [2, 3])
def test_an_empty_log_has_no_events(tmp_path, dim):
    s = write_events(tmp_path / "events.csv", np.zeros((0, dim)), np.zeros(0), np.zeros(0, dtype=str), 1e-3,
                     1e-7, (1000.0, "bar: sqrt(E / rho_bulk)"))
    assert s["n_events"] == 0 and s["n_breaks"] == 0 and s["largest_event"] is None
    assert s["size_distribution"] == {"n_breaks": [], "n_events": []}
    assert s["power_law"]["alpha"] is None and "0 event(s)" in s["power_law"]["note"]
    assert (tmp_path / "events.csv").read_text() == ",".join(event_columns(dim)) + "\n"


def test_write_events_uses_the_stated_defaults(tmp_path):
    xyz, step, mode = log([[0.0, 0.0], [1.9e-3, 0.0], [5e-3, 0.0]], [0, 3, 3], 2, ["tensile", "shear", "shear"])
    s = write_events(tmp_path / "events.csv", xyz, step, mode, 1e-3, 1e-7, (2000.0, "bar: sqrt(E / rho_bulk)"))
    assert s["distance_m"] == DISTANCE_DIAMETERS * 1e-3
    assert s["window_steps"] == 10 and s["window_s"] == pytest.approx(1e-6)  # 2 mm at 2000 m/s is 1 us
    assert s["n_events"] == 2 and s["size_distribution"] == {"n_breaks": [1, 2], "n_events": [1, 1]}
    with open(tmp_path / "events.csv") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == event_columns(2)
    assert [(r["n_breaks"], r["n_tensile"], r["n_shear"]) for r in rows] == [("2", "1", "1"), ("1", "0", "1")]
    assert float(rows[0]["x_m"]) == pytest.approx(0.95e-3) and float(rows[0]["extent_m"]) == pytest.approx(1.9e-3)


def test_window_and_wave_speed():
    assert window_steps_for(2e-3, 1000.0, 1e-7) == 20
    assert window_steps_for(2e-3, 1000.0, 3e-7) == 7  # 6.67 steps, rounded up
    assert window_steps_for(1e-6, 1000.0, 1e-7) == 1
    assert linking_wave_speed(2.5e9, 2500.0, 1e7, 1e-4, 4e-3) == (1000.0, "bar: sqrt(E / rho_bulk)")
    speed, source = linking_wave_speed(None, 2500.0, 1e7, 1e-4, 4e-3)
    assert speed == pytest.approx(4e-3 * math.sqrt(1e11)) and source.startswith("chain")


@pytest.mark.parametrize(("args", "words"), [
    ((-1e-3, 10), "distance_m = -0.001 is not allowed: a finite number > 0 [unit: m]"),
    ((0.0, 10), "distance_m = 0.0 is not allowed: a finite number > 0 [unit: m]"),
    ((math.nan, 10), "distance_m = nan is not allowed"),
    ((1e-3, 0), "window_steps = 0 is not allowed: an integer >= 1 [unit: steps]"),
    ((1e-3, 2.5), "window_steps = 2.5 is not allowed: an integer >= 1 [unit: steps]"),
    ((1e-3, 10, 0), "s_min = 0 is not allowed: an integer >= 1 [unit: breaks]"),
])
def test_bad_parameters_are_refused_in_one_line(args, words):
    with pytest.raises(ValueError) as e:
        check_parameters(*args)
    assert words in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(ValueError, match=words.split(" is")[0]):
        if len(args) == 2:
            label_events(np.zeros((1, 2)), [0], *args)
        else:
            fit_power_law([1, 2], s_min=args[2])


def test_bad_mode_and_shape_are_refused():
    with pytest.raises(ValueError, match=r"mode = bending is not allowed: one of tensile, shear"):
        crack_events(np.zeros((1, 2)), [0], ["bending"], D, W)
    with pytest.raises(ValueError, match=r"xyz of shape \(2, 4\) is not allowed"):
        crack_events(np.zeros((2, 4)), [0, 1], ["shear", "shear"], D, W)
    with pytest.raises(ValueError, match=r"wave_speed_m_s = 0.0 is not allowed"):
        window_steps_for(1e-3, 0.0, 1e-7)


# --- the size distribution's exponent ---

@functools.cache
def power_law_cdf(alpha: float, s_min: int, cap: int = 10**6) -> np.ndarray:
    """P(S <= s) for s = s_min ... cap, summed directly (independent of scipy's zeta)."""
    cdf = np.cumsum(np.arange(s_min, cap + 1, dtype=float) ** -alpha)
    return cdf / cdf[-1]


def power_law_sample(alpha: float, s_min: int, n: int, seed: int) -> np.ndarray:
    """n sizes of P(s) = s^-alpha / zeta(alpha, s_min), s >= s_min, by inverting the cumulative distribution;
    the mass beyond 1e6 (1e-9 for alpha = 2.5, 1e-6 for alpha = 2) is dropped."""
    return s_min + np.searchsorted(power_law_cdf(alpha, s_min), np.random.default_rng(seed).uniform(size=n))


@pytest.mark.parametrize(("alpha", "s_min"), [(2.5, 1), (2.0, 1), (3.2, 1), (2.5, 4)])
def test_the_exponent_of_a_known_power_law_is_recovered_within_three_standard_errors(alpha, s_min):
    for seed in range(4):
        sample = power_law_sample(alpha, s_min, 3000, seed)
        fit = fit_power_law(sample, s_min)
        assert fit["n_fitted"] == 3000
        assert abs(fit["alpha"] - alpha) <= 3 * fit["alpha_se"], (seed, fit)
        assert fit["alpha_se"] < 0.1  # 3000 events pin the exponent down
        assert fit["b"] == pytest.approx(fit["alpha"] - 1) and fit["b_gr"] == pytest.approx(1.5 * fit["b"])
        assert fit["b_se"] == fit["alpha_se"] and fit["b_gr_se"] == pytest.approx(1.5 * fit["alpha_se"])
        assert fit["ks_distance"] < 0.03  # 1.36 / sqrt(3000) = 0.025 is the 5 % level of the KS test


def test_the_standard_error_is_the_spread_of_the_estimate():
    fits = [fit_power_law(power_law_sample(2.5, 1, 500, 100 + seed)) for seed in range(40)]
    alphas, errors = np.array([f["alpha"] for f in fits]), np.array([f["alpha_se"] for f in fits])
    assert 0.7 < alphas.std(ddof=1) / errors.mean() < 1.3  # sampling error of a 40-run spread: about 11 %


def test_the_estimate_is_the_maximum_of_the_likelihood_summed_directly():
    """The log-likelihood with zeta(alpha, s_min) summed to K = 1e4 plus the Euler-Maclaurin tail, on a fine
    grid: its maximum and its curvature give the same alpha and standard error."""
    sample = power_law_sample(2.3, 2, 800, 7)
    fit = fit_power_law(sample, 2)
    K = 10**4
    k = np.arange(2, K, dtype=float)

    def log_likelihood(a):
        z = np.sum(k**-a) + K ** (1 - a) / (a - 1) + K**-a / 2 + a * K ** (-a - 1) / 12
        return -len(sample) * math.log(z) - a * np.log(sample).sum()

    grid = np.linspace(fit["alpha"] - 0.05, fit["alpha"] + 0.05, 101)
    values = np.array([log_likelihood(a) for a in grid])
    assert grid[np.argmax(values)] == pytest.approx(fit["alpha"], abs=1e-3)
    c = np.polyfit(grid - fit["alpha"], values, 2)[0]  # L = L0 + c (a - a0)^2 near the top
    assert 1 / math.sqrt(-2 * c) == pytest.approx(fit["alpha_se"], rel=1e-3)


def test_the_exponent_has_no_finite_maximum_for_events_all_of_one_size():
    fit = fit_power_law([1, 1, 1, 1])
    assert fit["alpha"] is None and "all of size 1" in fit["note"]
    assert fit_power_law([5])["alpha"] is None
    assert fit_power_law([1, 1, 2, 3, 9], s_min=2)["n_fitted"] == 3


def test_the_ks_distance_is_the_largest_gap_of_the_cumulative_distributions():
    from scipy.special import zeta

    sample = np.array([1, 1, 1, 1, 2, 2, 5, 9])
    fit = fit_power_law(sample)
    s = np.arange(1, 10)
    model = 1 - zeta(fit["alpha"], s + 1) / zeta(fit["alpha"], 1)
    observed = np.array([(sample <= v).mean() for v in s])
    assert fit["ks_distance"] == pytest.approx(np.abs(model - observed).max(), rel=1e-12)


# --- real runs ---

def check_events_of_a_run(folder, dim):
    """events.csv, summary["events"] and cracks.csv of a finished run agree, and re-clustering cracks.csv with
    the summary's parameters gives events.csv again."""
    summary = json.loads((folder / "summary.json").read_text())["events"]
    with open(folder / "cracks.csv") as f:
        cracks = list(csv.DictReader(f))
    with open(folder / "events.csv") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == event_columns(dim)
    assert summary["n_breaks"] == len(cracks) == sum(int(r["n_breaks"]) for r in rows) > 0
    assert summary["n_events"] == len(rows)
    assert sum(int(r["n_tensile"]) for r in rows) == sum(c["mode"] == "tensile" for c in cracks)
    assert summary["largest_event"]["n_breaks"] == max(int(r["n_breaks"]) for r in rows)
    assert sum(summary["size_distribution"]["n_events"]) == len(rows)
    assert summary["window_steps"] >= 1 and summary["distance_m"] == pytest.approx(
        DISTANCE_DIAMETERS * summary["mean_diameter_m"])
    axes = ("x_m", "y_m", "z_m")[:dim]
    ev = crack_events(np.array([[float(c[a]) for a in axes] for c in cracks]),
                      np.array([int(float(c["step"])) for c in cracks]), np.array([c["mode"] for c in cracks]),
                      summary["distance_m"], summary["window_steps"])
    assert ev.size.tolist() == [int(r["n_breaks"]) for r in rows]


def test_events_of_a_small_2d_run(small_dem_run):
    check_events_of_a_run(small_dem_run, 2)


@pytest.mark.slow
def test_events_of_the_quick_3d_cube(tmp_path):
    from dem.spheres.params import CubeConfig
    from dem.spheres.run import run_cube

    run_cube(CubeConfig(size="quick"), tmp_path, progress=lambda _: None)
    check_events_of_a_run(tmp_path, 3)
