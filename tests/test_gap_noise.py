"""A record's noise estimated from the record itself (compare.gap.noise): a curve with known Gaussian noise gives that
noise back, however densely or unevenly it is sampled; the bootstrap covariance of its features is the one found by
re-noising the clean curve many times at the same samples, and with it the noise a model takes from replaying the
record's stress history; about a model's curve the peak's bias is the expected largest of the noisy samples at
the top, and that curve is placed at the record's sampling; the whitener whitens."""

import numpy as np
import pytest
from scipy import integrate, stats

from compare.gap.features import BY_NAME, Curve, features, reference_value, residuals
from compare.gap.noise import curve_noise, feature_noise, on_record_sampling, scales, smooth, whitener

USE = ("toe_strain", "E_tan50_Pa", "E_sec50_Pa", "strain_at_peak")


def _clean(m, seed):
    """A rising branch (strain 0 to 2e-3, a parabola to a 40 MPa peak at 2e-3) at m uneven samples."""
    t = np.sort(np.concatenate([[0.0, 1.0], np.random.default_rng(seed).uniform(0, 1, m - 2)]))
    strain = 2e-3 * t
    return strain, 40e6 * (2 * t - t * t)


def _noisy(strain, stress, sigma, rng):
    k = int(np.argmax(stress))
    e = strain + rng.normal(0, sigma * strain[k], len(strain))
    return Curve(e - e[0], stress + rng.normal(0, sigma * stress[k], len(strain)), failed=True, post_peak=False)


@pytest.mark.parametrize("m", [200, 2000, 8000])
def test_noise_of_a_curve_with_known_gaussian_noise(m):
    """sigma = 0.2 % (as the twins) and 1 % of the peak and strain at peak, sparse to denser than the noise."""
    for sigma in (0.002, 0.01):
        strain, stress = _clean(m, m)
        got = [curve_noise(_noisy(strain, stress, sigma, np.random.default_rng([m, r]))) for r in range(10)]
        assert np.mean(got) == pytest.approx(sigma, rel=0.06 if m >= 2000 else 0.12)


def test_noise_of_a_clean_curve_is_small():
    strain, stress = _clean(2000, 1)
    assert curve_noise(Curve(strain, stress)) < 1e-5


def test_feature_covariance_is_the_renoised_one():
    """The bootstrap about one noisy record against 400 re-noisings of its clean curve at the same samples (an
    independent answer): the standard deviations of the features within 20 % (bootstrap 200 draws: 5 %; the
    record's own noise shifts the features' slopes a little), the rising branch's bias within a quarter of their
    scatter (its standard error over 400 re-noisings: a twentieth), the correlations of the linear branch's features
    (toe, Etan50, Esec50) within 0.15. Those with the strain at peak are not held to it: near the peak the
    bootstrap adds noise to samples that already have it, so which ones reach 98 % of the peak differs (measured:
    -0.16 against -0.33 with Esec50)."""
    strain, stress = _clean(400, 7)
    sigma = 0.002
    record = _noisy(strain, stress, sigma, np.random.default_rng(0))
    got = feature_noise(record, USE)
    cov, got_sigma = got.cov, got.sigma
    assert got_sigma == pytest.approx(sigma, rel=0.15)
    clean_f = features(Curve(strain, stress, failed=True, post_peak=False))
    z = []
    for r in range(400):
        res = residuals(features(_noisy(strain, stress, sigma, np.random.default_rng([1, r]))), clean_f, USE)
        z.append([res[n] for n in USE])
    true = np.cov(np.array(z), rowvar=False)
    sd, sd_true = np.sqrt(np.diag(cov)), np.sqrt(np.diag(true))
    assert sd == pytest.approx(sd_true, rel=0.2)
    bias_true = np.array(z).mean(axis=0)  # the noise's mean shift of the features (1, in resolutions)
    linear = slice(0, 3)  # the rising branch's: within a quarter of their scatter; the strain at peak's is not given
    assert np.all(np.abs(got.bias[linear] - bias_true[linear]) <= 0.25 * sd_true[linear])
    assert got.bias[3] == 0.0
    assert (cov / np.outer(sd, sd))[linear, linear] == pytest.approx(
        (true / np.outer(sd_true, sd_true))[linear, linear], abs=0.15)


def test_a_model_replaying_the_records_stress_takes_its_noise_with_it():
    """A linear-elastic model that replays the noisy stress of a straight record (as the lab-series models do):
    the residual's covariance against 400 re-noisings of the clean record, each against the model on its own stress
    (an independent answer), the standard deviations within 20 %. The model's toe strain is exactly minus the first
    reading's stress noise over E (both are zeroed there), sigma / 1 % = 0.2 declared resolutions: the replay adds
    its variance, 0.04, to the record's own (bootstrap of 1000 draws: +- 0.006)."""
    t = np.sort(np.concatenate([[0.0, 1.0], np.random.default_rng(11).uniform(0, 1, 398)]))
    E, sigma = 2e10, 0.002
    strain, stress = 2e-3 * t, 40e6 * t

    def replay(s):
        return Curve(s / E, s, failed=True, post_peak=False)

    record = _noisy(strain, stress, sigma, np.random.default_rng(0))
    got = feature_noise(record, USE, draws=1000, sigma=sigma, replay=replay)
    alone = feature_noise(record, USE, draws=1000, sigma=sigma)
    z = []
    for r in range(400):
        drawn = _noisy(strain, stress, sigma, np.random.default_rng([2, r]))
        res = residuals(features(replay(drawn.stress_Pa)), features(drawn), USE)
        z.append([res[n] for n in USE])
    sd_true = np.sqrt(np.diag(np.cov(np.array(z), rowvar=False)))
    assert np.sqrt(np.diag(got.cov)) == pytest.approx(sd_true, rel=0.2)
    assert got.cov[0, 0] - alone.cov[0, 0] == pytest.approx((sigma / 0.01) ** 2, abs=0.015)
    assert np.array_equal(got.bias, alone.bias)  # the bias stays the record's


def test_features_outside_the_curve_keep_their_declared_resolution():
    strain, stress = _clean(400, 3)
    record = Curve(strain, stress, pattern={"cones": 0.5, "skins": 0.3, "core": 0.2})
    got = feature_noise(record, ("E_tan50_Pa", "damage_cones"), sigma=0.002)
    cov = got.total()
    assert got.bias[1] == 0.0
    assert cov[1, 1] == 1.0 and cov[0, 1] == 0.0 and cov[1, 0] == 0.0
    assert 0.5 < cov[0, 0] < 2.0 and cov[0, 0] != 1.0  # measured, about one resolution at 400 samples


def test_model_scatter_is_added_on_the_diagonal():
    """A model scatter s beside the resolution r: the noise part shrinks by r^2 / (r^2 + s^2), the scatter adds
    s^2 / (r^2 + s^2) (both in the residuals' units)."""
    strain, stress = _clean(400, 3)
    record = _noisy(strain, stress, 0.002, np.random.default_rng(5))
    alone = feature_noise(record, USE, sigma=0.002).total()
    s = 0.02  # twice the declared resolution of 1 %
    with_scatter = feature_noise(record, USE, {"E_tan50_Pa": s}, sigma=0.002).total()
    f = 0.01**2 / (0.01**2 + s * s)
    assert with_scatter[1, 1] == pytest.approx(alone[1, 1] * f + s * s / (0.01**2 + s * s), rel=1e-9)
    assert with_scatter[0, 0] == pytest.approx(alone[0, 0], rel=1e-9)


def test_whitener_whitens():
    a = np.random.default_rng(0).normal(size=(5, 5))
    cov = a @ a.T + 0.1 * np.eye(5)
    W = whitener(cov)
    assert W @ cov @ W.T == pytest.approx(np.eye(5), abs=1e-6)


def _expected_largest(m: int) -> float:
    """E[max of m standard normals] (0, 1/sqrt(pi), 1.163 for m = 1, 2, 5), by quadrature."""
    return integrate.quad(lambda x: x * m * stats.norm.pdf(x) * stats.norm.cdf(x) ** (m - 1), -12, 12)[0]


@pytest.mark.parametrize("m", [1, 2, 5])
def test_peak_bias_about_a_model_is_the_expected_largest_of_its_top_samples(m):
    """A ramp to 90 % of a 40 MPa peak, then m samples on a flat top (the ramp 50 noise sizes below it): about the
    curve itself the peak's bias is E[max of m normals] x sigma; about a smooth it is given none."""
    e = np.concatenate([np.linspace(0, 0.9e-3, 60), 1e-3 + 1e-5 * np.arange(m)])
    curve = Curve(e, np.concatenate([np.linspace(0, 36e6, 60), np.full(m, 40e6)]), failed=True, post_peak=False)
    sigma, use = 0.002, ("peak_stress_Pa", "E_sec50_Pa")
    in_noise = sigma * 40e6 / (BY_NAME["peak_stress_Pa"].scale * reference_value(BY_NAME["peak_stress_Pa"], features(curve)))
    about = feature_noise(curve, use, sigma=sigma, centre=curve, draws=2000)
    assert about.bias[0] / in_noise == pytest.approx(_expected_largest(m), abs=0.06)
    assert feature_noise(curve, use, sigma=sigma, draws=50).bias[0] == 0.0


def test_a_model_at_the_records_sampling_lies_on_the_model_where_the_smooth_lies_along_it():
    """A straight model and an unevenly sampled noisy record of a bent curve: one sample per record sample, each
    on the model's line, the ends at the model's ends and the shares of arc length those of the record's smooth."""
    strain, stress = _clean(700, 3)
    record = _noisy(strain, stress, 0.002, np.random.default_rng(4))
    model = Curve(np.linspace(0, 2.2e-3, 50), np.linspace(0, 44e6, 50), failed=True, post_peak=False)
    at = on_record_sampling(model, record)
    assert len(at.strain) == len(record.strain)
    assert at.stress_Pa == pytest.approx(at.strain * 2e10, rel=1e-9, abs=1e-3)
    assert (at.strain[0], at.strain[-1]) == pytest.approx((0.0, 2.2e-3), abs=1e-12)
    sx, sy = scales(record)

    def shares(c):
        d = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(c.strain) / sx, np.diff(c.stress_Pa) / sy))])
        return d / d[-1]
    assert shares(at) == pytest.approx(shares(smooth(record)), abs=1e-9)
