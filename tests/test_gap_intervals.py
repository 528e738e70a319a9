"""The 90 % profile intervals of the diagnosis (compare.gap.intervals): on a response linear in its parameters with
Gaussian noise the profile interval is the analytic one (z interval where the noise explains the misfit, t interval
with the scatter estimated where it does not); on a twin the interval's ends lie where the whitened misfit,
refitted there, reaches its stated bound, and the whitening makes each record's residual noise white."""

import numpy as np
import pytest
from scipy import stats

from compare.gap import dem_tables
from compare.gap import effects as fx
from compare.gap.basemodels import CurveBase
from compare.gap.cases import Candidate
from compare.gap.features import Curve
from compare.gap.fit import Problem, fit
from compare.gap.intervals import (
    EXPLAINED,
    LEVEL,
    case_covariance,
    case_noise,
    draws_rank,
    fit_noise,
    initial_unit,
    noise_scale,
    profile_end,
    profile_intervals,
    whitening,
)
from compare.gap.validate import twin_makers

LO, HI = -5.0, 5.0  # the slope's range, mapped to [0, 1]


def _line(seed, n=12, sigma=0.3):
    rng = np.random.default_rng(seed)
    x = np.linspace(0.0, 2.0, n)
    y = 1.0 + 0.7 * x + rng.normal(0.0, sigma, n)
    return x, y


def _profile(x, y):
    """P(t) of the slope b = LO + t (HI - LO), the intercept minimised in closed form (chi2 in units of 1)."""
    def prof(t, start):
        b = LO + t * (HI - LO)
        a = np.mean(y - b * x)
        r = y - a - b * x
        return float(r @ r), start
    return prof


def _interval(x, y, dof):
    prof = _profile(x, y)
    X = np.column_stack([np.ones_like(x), x])
    coef = np.linalg.lstsq(X, y, rcond=None)[0]
    u_star = (coef[1] - LO) / (HI - LO)
    chi2_min = prof(u_star, None)[0]
    c, q, _ = noise_scale(chi2_min, dof)
    top = chi2_min + c * q
    ends = [profile_end(prof, u_star, np.zeros(0), chi2_min, top, s)[0] for s in (-1, 1)]
    return coef, np.array([LO + e * (HI - LO) for e in ends]), np.linalg.inv(X.T @ X)[1, 1], chi2_min


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_profile_interval_of_a_line_beyond_its_noise_is_the_t_interval(seed):
    x, y = _line(seed, sigma=3.0)  # residuals in units of a noise 3 x smaller than theirs: the misfit is not explained
    dof = len(x) - 2
    coef, ends, v, rss = _interval(x, y, dof)
    assert rss > stats.chi2.ppf(EXPLAINED, dof)
    half = stats.t.ppf(0.5 + LEVEL / 2, dof) * np.sqrt(rss / dof * v)
    assert ends == pytest.approx([coef[1] - half, coef[1] + half], rel=1e-4)


@pytest.mark.parametrize("dof", [0, 10])
def test_profile_interval_with_known_noise_is_the_z_interval(dof):
    x, y = _line(0, sigma=1.0)  # residuals in units of the known sigma = 1
    coef, ends, v, rss = _interval(x, y, dof)  # the noise explains the misfit (or no dof): q = chi2(1) quantile
    assert rss <= stats.chi2.ppf(EXPLAINED, 10)
    half = stats.norm.ppf(0.5 + LEVEL / 2) * np.sqrt(v)
    assert ends == pytest.approx([coef[1] - half, coef[1] + half], rel=1e-4)


@pytest.mark.parametrize("sigma", [1.0, 3.0])
def test_profile_interval_covers_90_percent_of_lines(sigma):
    """With the noise right (sigma 1: the z interval, the t interval in the 5 % whose misfit exceeds its 95 %
    quantile) and with it 3 x too small (the t interval): 90 % of the lines' slopes inside."""
    inside = 0
    for seed in range(400):
        x, y = _line(100 + seed, n=8, sigma=sigma)
        _, ends, _, _ = _interval(x, y, len(x) - 2)
        inside += ends[0] <= 0.7 <= ends[1]
    assert 0.86 <= inside / 400 <= 0.94  # binomial 99 % band around 0.9 for 400 draws: 0.861-0.939


def test_interval_ends_on_a_twin_lie_on_the_stated_bound():
    maker = twin_makers.TwinMaker(None)
    base, clean, _ = maker.make("compliance", 1, twin_makers.points(["compliance"], 2, 0)["compliance"][1])
    case = twin_makers.twin_case(base, clean, twin_makers.noise_rng(0, "compliance", 1), "c")
    candidate = Candidate((twin_makers.fx.COMPLIANCE,))
    f = fit([case], candidate)
    iv = profile_intervals([case], f)["compliance"]["machine_compliance_m_N"]
    assert iv["lower"] < f.values["compliance"]["machine_compliance_m_N"] < iv["upper"]
    W, bias = whitening([case], noise=[fit_noise(case, Problem([case], candidate, {}, None), initial_unit([case], f))])
    for end in ("lower", "upper"):  # the FEM cube has no nuisance: the residuals at the end, whitened
        r = W @ (Problem([case], candidate, {}, {"compliance": {"machine_compliance_m_N": iv[end]}}).residuals([])
                 + bias)
        assert float(r @ r) == pytest.approx(iv["misfit_bound"], rel=2e-3)


def test_whitening_makes_a_records_residuals_white():
    """W C W' = I for the case's residual covariance C, and the covariance is the record's (the same on a second
    call: computed once)."""
    maker = twin_makers.TwinMaker(None)
    base, clean, _ = maker.make("seating", 1, twin_makers.points(["seating"], 2, 0)["seating"][1])
    case = twin_makers.twin_case(base, clean, twin_makers.noise_rng(0, "seating", 1), "s")
    noise = case_noise(case)
    W, bias = whitening([case])
    assert W @ noise.total() @ W.T == pytest.approx(np.eye(len(case.use)), abs=1e-6)
    assert list(bias) == list(noise.bias)
    assert case_noise(case) is noise
    assert noise.sigma == pytest.approx(twin_makers.NOISE, rel=0.25)


def _peaked(scale: float) -> Curve:
    """A curve with a rounded peak of 30 MPa x ``scale``, its strains fixed (and a crack pattern)."""
    e = np.linspace(0.0, 0.03, 600)
    return Curve(e, 30e6 * scale * (e / 0.01) * np.exp(1 - e / 0.01), pattern={"cones": 0.2, "skins": 0.5, "core": 0.3},
                 meta={"height_m": 0.05, "area_m2": 0.0025})


def test_a_dem_candidate_adds_its_tables_interpolation_error_where_the_table_steps():
    """On a DEM model a candidate fitted through a response table gets that table's interpolation error added to
    the record's covariance: a positive semi-definite matrix on the features its runs step in (here the stress
    scale scatters 2 %: the peak and the moduli), none on those they do not (the strains); a closed-form effect
    and the model alone keep the record's noise and the model's scatter."""
    rng = np.random.default_rng(5)
    v = np.linspace(0.0, 0.6, 9)
    table = dem_tables.CurveTable(v, [_peaked(1.0 - 0.3 * t + 0.02 * rng.standard_normal()) for t in v])
    base = CurveBase(_peaked(1.0), "dem", config=object(), own_packing=True,
                     tables={name: table for name in dem_tables.DEM_GRIDS})
    case = twin_makers.twin_case(base, table(0.33), twin_makers.noise_rng(0, "heterogeneity", 0), "h")
    alone = case_noise(case).total()
    assert np.array_equal(case_covariance(case, None), alone)
    assert np.array_equal(case_covariance(case, Candidate((fx.SEATING,))), alone)
    added = case_covariance(case, Candidate((fx.HETEROGENEITY,)), {"heterogeneity": {"bond_strength_cov": 0.33}}) - alone
    assert np.linalg.eigvalsh(added).min() > -1e-12
    where = dict(zip(case.use, np.diag(added)))
    assert where["peak_stress_Pa"] > 0.05 and where["E_sec50_Pa"] > 0.05
    assert where["strain_at_peak"] < 1e-9 and where.get("toe_strain", 0.0) < 1e-9


def test_rank_of_the_truth_among_draws():
    iv = {"unit_value": 0.5, "unit_lower": 0.4, "unit_upper": 0.7}
    rng = np.random.default_rng(0)
    assert draws_rank(iv, 0.0, rng, 99) == 0
    assert draws_rank(iv, 1.0, rng, 99) == 99
    ranks = [draws_rank(iv, 0.5, rng, 999) for _ in range(20)]
    share_left = np.mean(ranks) / 999  # the split normal puts 0.1 / (0.1 + 0.2) of its mass below the mode
    assert share_left == pytest.approx(1 / 3, abs=0.02)


def test_model_error_variance_makes_the_misfit_its_expectation():
    """Noise covariance a I on every residual: r' ((a + tau^2) I)^-1 r = dof gives tau^2 = r'r / dof - a exactly;
    none where the noise alone leaves the misfit at most dof."""
    from compare.gap.cases import Case
    from compare.gap.features import Curve
    from compare.gap.intervals import model_error_variance
    from compare.gap.noise import FeatureNoise

    use = ("E_tan50_Pa", "peak_stress_Pa", "strain_at_peak")
    a = 0.04
    noise = FeatureNoise(a * np.eye(3), np.zeros(3), np.zeros(3), 0.002)
    case = Case("c", Curve([0.0, 1e-3, 2e-3], [0.0, 20e6, 40e6]), None, use, noise=(use, noise))
    r = np.array([3.0, -2.0, 1.0])
    assert model_error_variance([case], r, 2) == pytest.approx(r @ r / 2 - a, rel=1e-6)
    assert model_error_variance([case], 0.05 * r, 2) == 0.0  # r'r / a = 0.875 < 2
