"""Effect models of the sim-to-real diagnosis against closed forms; the features' insensitivity to sampling."""

import math

import numpy as np
import pytest
from tolerances import ELASTIC, solved

from compare.gap import dem_tables
from compare.gap import effects as fx
from compare.gap.features import Curve, features, misfit, phase_shares, resample, residuals
from compare.gap.fem_responses import MU_GRID, FemSpec, fem_response, solve_spec
from fem.params import FemConfig

H, A = 0.05, 0.0025
E = 3.0e9


def linear(peak=30e6, n=200, failed=True) -> Curve:
    s = np.linspace(0.0, peak, n)
    return Curve(s / E, s, failed=failed, post_peak=False, meta={"height_m": H, "area_m2": A})


def softening() -> Curve:
    """A curve with a rounded peak and a softening branch (and a pattern)."""
    e = np.linspace(0.0, 0.02, 400)
    ep = 0.01
    s = 30e6 * (e / ep) * np.exp(1 - e / ep)
    return Curve(e, s, pattern={"cones": 0.2, "skins": 0.5, "core": 0.3}, meta={"height_m": H, "area_m2": A})


def cycles() -> Curve:
    """Load cycles between 5 and 15 MPa with a little hysteresis (an E-modulus test)."""
    up = np.linspace(5e6, 15e6, 60)
    hold_hi, hold_lo = np.full(10, 15e6), np.full(10, 5e6)
    s = np.concatenate([up, hold_hi, up[::-1], hold_lo] * 3 + [up, hold_hi])
    e = (s - 5e6) / 30e9 + 1e-5 * np.sin(np.linspace(0, 20, len(s))) ** 2
    return Curve(e, s, failed=False, post_peak=False, meta={"height_m": 0.3, "area_m2": 7.7e-3})


def test_series_spring_closed_form():
    """1/E_crosshead = 1/E + C A / H: the compliance effect is a spring in series."""
    C = 2e-9
    f = features(fx.COMPLIANCE.transform(linear(), {"machine_compliance_m_N": C}))
    assert f["E_tan50_Pa"] == pytest.approx(1 / (1 / E + C * A / H), rel=1e-6)
    assert f["peak_stress_Pa"] == pytest.approx(30e6, rel=1e-12)
    assert abs(f["toe_strain"]) < 1e-9


def test_gap_closure_closed_form():
    """A gap that closes before any load (sigma_s -> 0) shifts the curve by g / H: toe = g / H, E unchanged; the
    soft layer's closure is g (1 - exp(-sigma / sigma_s))."""
    g = 1e-4
    f0 = features(linear())
    f = features(fx.SEATING.transform(linear(), {"seating_gap_m": g, "seating_stress_Pa": 1e4}))
    assert f["toe_strain"] == pytest.approx(g / H, rel=1e-3)
    assert f["E_tan50_Pa"] == pytest.approx(f0["E_tan50_Pa"], rel=1e-4)
    v = {"seating_gap_m": g, "seating_stress_Pa": 2e6}
    assert fx.SEATING.closure_m(v, np.array([2e6]))[0] == pytest.approx(g * (1 - math.exp(-1)), rel=1e-12)


def test_seating_closes_from_the_first_reading():
    """The layer closes with the load above the record's first reading, where the strain is zeroed: a record
    whose first reading is noise of +sigma_s about zero load keeps its whole toe g / H (counted from zero stress
    it lost g (1 - 1/e) of it), and a curve that starts at a preload sigma_0 closes as
    g (1 - exp(-(sigma - sigma_0) / sigma_s)), the law with the gap left at the first reading."""
    g, sigma_s = 1e-4, 3e5
    v = {"seating_gap_m": g, "seating_stress_Pa": sigma_s}
    c = linear()
    noisy_start = Curve(c.strain, np.concatenate([[sigma_s], c.stress_Pa[1:]]), failed=True, post_peak=False,
                        meta=c.meta)
    assert features(fx.SEATING.transform(noisy_start, v))["toe_strain"] == pytest.approx(g / H, rel=1e-3)
    s = np.array([5e6, 5.2e6, 5.1e6, 6e6])
    assert np.array_equal(fx.SEATING.load_since_start(s), [0.0, 0.2e6, 0.2e6, 1e6])
    preloaded = Curve(s / E, s, failed=False, post_peak=False, meta=c.meta)
    shift = fx.SEATING.transform(preloaded, v).strain - preloaded.strain
    assert shift * H == pytest.approx(g * -np.expm1(-(np.maximum.accumulate(s) - s[0]) / sigma_s), rel=1e-12)


def test_seating_is_irreversible_so_cycles_keep_their_secant():
    """The layer closes with the largest stress so far: later cycles (EN 12390-13 secant) do not see it."""
    c = cycles()
    f0 = features(c)
    f = features(fx.SEATING.transform(c, {"seating_gap_m": 5e-5, "seating_stress_Pa": 3e6}))
    assert f["E_cycle_Pa"] == pytest.approx(f0["E_cycle_Pa"], rel=1e-9)
    assert f["E_tan50_Pa"] < f0["E_tan50_Pa"]


@pytest.mark.parametrize("effect, values", [
    (fx.COMPLIANCE, {"machine_compliance_m_N": 5e-9}),
    (fx.SEATING, {"seating_gap_m": 2e-4, "seating_stress_Pa": 1e6}),
])
def test_transforms_move_only_their_signature(effect, values):
    """Outside its signature an effect moves no feature by more than 5 % of the feature's declared resolution."""
    for curve in (softening(), cycles()):
        before, after = features(curve), features(effect.transform(curve, values))
        moved = {n for n, r in residuals(after, before).items() if abs(r) > 0.05}
        assert moved <= effect.signature, moved - effect.signature
        assert moved, "the effect should move something"


def test_friction_limits_equal_frictionless_and_fixed():
    """Coulomb mu = 0 (solved through the Coulomb stick/slip platens, not the frictionless condition) is the
    frictionless cube, mu -> infinity the fixed one (apparent modulus and capacity)."""
    free = fem_response(FemSpec("prism", 1.0, 0.2, "both-frictionless"), exact=True)
    zero = fem_response(FemSpec("prism", 1.0, 0.2, "coulomb", 0.0), exact=True)
    assert solve_spec.cache_info().currsize >= 2  # two distinct solves, not one cached object compared with itself
    # the Coulomb runs are ADMM to solve_specimen's default contact_tol (FemConfig's): measured 5.8e-10 at mu = 0;
    # the others SuperLU
    contact = solved(FemConfig().solver.contact_tol)
    assert zero.capacity_ratio == pytest.approx(free.capacity_ratio, rel=contact)
    stuck = fem_response(FemSpec("prism", 1.0, 0.2, "coulomb", 1e3), exact=True)
    fixed = fem_response(FemSpec("prism", 1.0, 0.2, "fixed"), exact=True)
    assert zero.E_ratio == pytest.approx(free.E_ratio, rel=contact)
    assert free.E_ratio == pytest.approx(1.0, rel=ELASTIC) and free.capacity_ratio == pytest.approx(1.0, rel=ELASTIC)
    assert stuck.E_ratio == pytest.approx(fixed.E_ratio, rel=contact)
    assert stuck.capacity_ratio == pytest.approx(fixed.capacity_ratio, rel=contact)
    assert 1.0 < fem_response(FemSpec("prism", 1.0, 0.2, "coulomb", 0.1)).E_ratio < fixed.E_ratio


def test_the_mu_table_interpolates_the_exact_solve_between_its_nodes():
    """Midway between the table's nodes over the twins' and the lab's range of mu (0.05-0.35), where its error is
    largest, the interpolated cube is the exact Coulomb solve to 0.05 % (modulus, capacity) and 0.15 % (onset). The
    table of spacing 0.05 it replaced was 0.16 % low in capacity at mu = 0.175."""
    grid = np.array(MU_GRID)
    inside = grid[(grid >= 0.05) & (grid <= 0.35)]
    for mu in (inside[1:] + inside[:-1]) / 2:
        spec = FemSpec("prism", 1.0, 0.2, "coulomb", float(mu))
        table, exact = fem_response(spec), fem_response(spec, exact=True)
        assert table != exact  # interpolated, not the cached solve
        assert table.E_ratio == pytest.approx(exact.E_ratio, rel=5e-4)
        assert table.capacity_ratio == pytest.approx(exact.capacity_ratio, rel=5e-4)
        assert table.onset_ratio == pytest.approx(exact.onset_ratio, rel=1.5e-3)


def test_plane_strain_frictionless_is_e_over_one_minus_nu_squared():
    nu = 0.2
    r = fem_response(FemSpec("square", 1.0, nu, "both-frictionless", mode="plane-strain"))
    assert r.E_ratio == pytest.approx(1 / (1 - nu**2), rel=ELASTIC)  # fem.plane: a direct solve
    assert fem_response(FemSpec("square", 1.0, nu, "both-frictionless", mode="plane-stress")).E_ratio == \
        pytest.approx(1.0, rel=ELASTIC)


def test_parameters_are_bounded_with_clear_errors():
    with pytest.raises(ValueError, match=r"machine_compliance_m_N = -1e-09 is outside \[0, 1e-07\] \[unit: m/N\]"):
        fx.COMPLIANCE.checked({"machine_compliance_m_N": -1e-9})
    with pytest.raises(ValueError, match="dimension = 3.0 is not one of"):
        fx.DIMENSION.checked({"dimension": 3.0})
    for p in (fx.COMPLIANCE.params[0], fx.SEATING.params[1], fx.FRICTION.params[0]):
        for v in (p.lower, p.upper, 0.5 * (p.lower + p.upper)):
            assert p.from_unit(p.to_unit(v)) == pytest.approx(v, rel=1e-12, abs=1e-300)


def smooth_sampled(n: int, seed: int) -> Curve:
    """The analytic softening curve 30 MPa (e / ep) exp(1 - e / ep) at ``n`` random (non-uniform) strains."""
    rng = np.random.default_rng(seed)
    e = np.sort(np.concatenate([[0.0, 0.02], rng.uniform(0.0, 0.02, n - 2)]))
    s = 30e6 * (e / 0.01) * np.exp(1 - e / 0.01)
    return Curve(e, s, pattern={"cones": 0.2, "skins": 0.5, "core": 0.3}, meta={"height_m": H, "area_m2": A})


SAMPLING_TOLERANCE = {300: 1.0, 1000: 0.1}
"""Points of a random sampling -> largest difference (in declared resolutions) of any feature from the 3000-point
sampling. Measured over 20 seeds: 0.64 at 300 points (the ISRM tangent at 50 %, a local slope of the polyline,
where random positions leave a gap), 0.05 at 1000."""


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("n", sorted(SAMPLING_TOLERANCE))
def test_features_do_not_depend_on_sampling_rate(n, seed):
    """One smooth curve sampled at n and at 3000 random positions (different positions, not a refinement of the
    same polyline): every feature agrees within SAMPLING_TOLERANCE[n] resolutions; the peak and the energy agree
    with their closed forms (30 MPa; the energy up to the strain at peak, where the rising branch reaches
    AT_PEAK of the peak: 30 MPa x 0.01 x e x (1 - (1 + x) e^-x), x e^(1 - x) = AT_PEAK)."""
    from scipy.optimize import brentq

    from compare.gap.features import AT_PEAK

    x = brentq(lambda x: x * math.exp(1 - x) - AT_PEAK, 0.1, 1.0)
    energy = 30e6 * 0.01 * math.e * (1 - (1 + x) * math.exp(-x))
    sparse, dense = features(smooth_sampled(n, seed)), features(smooth_sampled(3000, 100 + seed))
    r = residuals(sparse, dense)
    assert set(r) >= {"toe_strain", "E_tan50_Pa", "E_sec50_Pa", "peak_stress_Pa", "strain_at_peak",
                      "energy_to_peak_J_m3", "post_peak_slope_Pa", "residual_strength_Pa"}
    assert max(abs(v) for v in r.values()) < SAMPLING_TOLERANCE[n], r
    assert misfit(sparse, dense) < len(r) * SAMPLING_TOLERANCE[n] ** 2
    for f in (sparse, dense):
        assert f["peak_stress_Pa"] == pytest.approx(30e6, rel=1e-4)
        assert f["strain_at_peak"] == pytest.approx(0.01 * x, rel=0.005)
        assert f["energy_to_peak_J_m3"] == pytest.approx(energy, rel=0.005)
    f, f10 = features(cycles()), features(resample(cycles(), 10))
    assert f10["E_cycle_Pa"] == pytest.approx(f["E_cycle_Pa"], rel=0.01)


@pytest.mark.parametrize("effect, values", [
    (fx.COMPLIANCE, {"machine_compliance_m_N": 5e-9}),
    (fx.SEATING, {"seating_gap_m": 2e-4, "seating_stress_Pa": 1e6}),
])
def test_closed_form_effects_remove_what_they_add(effect, values):
    """``Effect.remove`` inverts ``transform`` on the rising branch; re-simulated effects have no inverse."""
    c = linear(failed=False)
    back = effect.remove(effect.transform(c, values), values)
    assert np.allclose(back.strain, c.strain, rtol=0, atol=1e-12)
    assert effect.invertible and not fx.FRICTION.invertible
    with pytest.raises(NotImplementedError):
        fx.FRICTION.remove(c, {"platen_mu": 0.1})


def test_features_do_not_depend_on_curve_length():
    """A record that runs on past the features' windows gives the same features."""
    c = softening()
    longer = Curve(np.concatenate([c.strain, c.strain[-1] + np.linspace(1e-4, 0.02, 100)]),
                   np.concatenate([c.stress_Pa, np.full(100, c.stress_Pa[-1])]), meta=c.meta, pattern=c.pattern)
    f, g = features(c), features(longer)
    for name, v in f.items():
        if v is not None:
            assert g[name] == pytest.approx(v, rel=1e-9), name


def test_misfit_and_phase_shares():
    f = features(softening())
    g = dict(f, E_tan50_Pa=f["E_tan50_Pa"] * 1.02, toe_strain=f["toe_strain"] + 0.01 * f["strain_at_peak"])
    r = residuals(g, f)
    assert r["E_tan50_Pa"] == pytest.approx(2.0, rel=1e-9)
    assert r["toe_strain"] == pytest.approx(1.0, rel=1e-9)
    assert misfit(g, f) == pytest.approx(5.0, rel=1e-9)
    shares = phase_shares({"peak_stress_Pa": 2.0, "toe_strain": 1.0})
    assert shares["pre-peak"] == pytest.approx(0.8) and shares["toe"] == pytest.approx(0.2)
    assert sum(shares.values()) == pytest.approx(1.0)


def test_curve_table_returns_its_runs_at_their_values():
    curves = [softening(), fx.COMPLIANCE.transform(softening(), {"machine_compliance_m_N": 1e-8})]
    table = dem_tables.CurveTable(np.array([0.0, 1.0]), curves)
    for v, c in zip((0.0, 1.0), curves):
        got = features(table(v))
        assert got["peak_stress_Pa"] == pytest.approx(features(c)["peak_stress_Pa"], rel=1e-3)
        assert got["strain_at_peak"] == pytest.approx(features(c)["strain_at_peak"], rel=1e-3)
    mid = features(table(0.5))["strain_at_peak"]
    assert features(curves[0])["strain_at_peak"] < mid < features(curves[1])["strain_at_peak"]


def test_weibull_bond_multipliers():
    """The DEM's bond-strength scatter: the weaker of two disks' Weibull multipliers has mean 1 and the configured
    coefficient of variation; no scatter is exactly 1 (the run without scatter, bit for bit)."""
    from dem.genesis import bond_multipliers, weibull_modulus
    from dem.params import DemConfig

    for cov in (0.1, 0.3, 0.6, 1.0):
        k = weibull_modulus(cov)
        assert math.sqrt(math.gamma(1 + 2 / k) / math.gamma(1 + 1 / k) ** 2 - 1) == pytest.approx(cov, rel=1e-9)
    m = bond_multipliers(DemConfig(bond_strength_cov=0.3, seed=3), 400_000)
    bond = np.minimum(m[::2], m[1::2])
    assert bond.mean() == pytest.approx(1.0, rel=0.01)
    assert bond.std() / bond.mean() == pytest.approx(0.3, rel=0.02)
    assert np.array_equal(bond_multipliers(DemConfig(), 10), np.ones(10))
    assert fx.HETEROGENEITY.dem_overrides(0.3) == {"bond_strength_cov": 0.3}
