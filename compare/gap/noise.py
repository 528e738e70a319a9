"""A record's measurement noise, estimated from the record itself, and the covariance it gives its features: the
noise model of the 90 % intervals (``compare.gap.intervals``; docs/diagnosis.md#how-sure-90-intervals).

The noise is taken as Gaussian, independent from sample to sample and of one size sigma in the curve's normalised
coordinates (strain / strain at peak, stress / peak): only its part across the curve moves the features, and that
part is what the estimate sees. It is measured by each sample's distance, across the local tangent (a chord over about 1 % of
the record, ``TANGENT_SPAN``), from the straight line through its two neighbours: for a straight stretch that
distance is Gaussian of variance sigma^2 (1 + (1 - w)^2 + w^2), w where the sample lies between its neighbours
along the tangent, however closely the samples lie; the median makes the few samples at kinks and the peak (where
the curve bends) count for nothing. The features' covariance and bias are then a parametric bootstrap about a smooth of the record
(``smooth``): that noise added to it ``DRAWS`` times, their features in the residuals' units
(``compare.gap.features.residuals``). About the smooth, not the record itself: the peak, the strain at peak (the
first sample at 98 % of it) and what follows from them are extremes of the noisy samples, and noise added to a
record that already has its noise moves them further (on a DEM compliance twin of 3487 samples their standard
deviations came out 20-50 % above those from re-noising its clean curve; about the smooth within 25 %). The bias of
the rising branch's features matters too: the noise shifts them non-linearly (a tangent fitted to noisy strains
is flatter), by up to about one standard deviation on the twins (Etan50 of a DEM seating twin: -0.26 resolutions
at a scatter of 0.3), so a model compared with the record without it sits off the centre of the record's scatter
(``BIAS_PHASES``: not the peak's, which the smooth does not give). A model that replays the record's stress history
(``compare.gap.basemodels.ElasticBase``) takes that history's noise with it, most of all its first reading's, where
model and record are both zeroed: the model's strains shift by that noise over its modulus. On the series seating
twins that is 0.18 declared resolutions in the toe strain and the strain at peak and 0.33 in Esec50, against
0.37-0.53 from the record's own noise; left out, the residuals at the true values whitened to a chi-square of 8.7 and
9.2 for 6 features. Such a model replays each draw's stress (``replay``), and the covariance is that of the
residual, model less record.

The intervals of a model that is a curve of its parameters (the FEM) take the bootstrap about the fitted model
instead, at the record's sampling (``on_record_sampling``, ``compare.gap.intervals.fit_noise``): the smooth rounds
the seating toe's kink, so the toe's features came out with the wrong covariance and bias (the FEM seating twins'
seating stress inside its interval in 79 % of 125 re-noisings, 90 % with the covariance and bias of re-noising the
clean twin, 89 % about the fit), and the fitted model's corner at the peak gives the peak's bias the smooth cannot.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import stats
from scipy.signal import savgol_filter

from compare.gap.features import BY_NAME, Curve, compared_value, features, reference_value

DRAWS = 200
"""Bootstrap draws of a record's features (0.5 ms each on this machine): a standard deviation to 5 %."""
MEDIAN_CHI2_1 = float(stats.chi2.ppf(0.5, 1))
"""Median of chi-square with one degree of freedom (0.455): median of (d / sd(d))^2 for Gaussian d."""
MIN_PRESENT = 0.9
"""A feature present in fewer of the draws than this share gets its declared resolution as its noise."""
TANGENT_SPAN = 3
"""The tangent at sample i is the chord from sample i - k to i + k, k at least this (a chord of neighbours that lie
closer than the noise points anywhere: the estimate would fall short, by 23 % at 2000 samples of a line)."""
TANGENT_SHARE = 200
"""... and at least the samples / this (the chord spans about 1 % of the record)."""
SMOOTH_ORDER = 2
"""Polynomial order of the Savitzky-Golay smooth (in sample index, strain and stress alike: a straight stretch stays
on its line however unevenly it is sampled)."""
SMOOTH_SHARE = 25
"""The smooth's window is the samples / this (odd, at least ``SMOOTH_MIN``): about 4 % of the record, its noise
left at 0.15 to 0.6 of itself."""
SMOOTH_MIN = 7
BIAS_PHASES = ("toe", "linear")
"""Phases whose features get the bootstrap's bias: those of the rising branch, smooth functionals of many samples.
The peak and what is measured from it are extremes of the samples, whose bias about a smooth is not theirs about
the curve (a DEM twin's peak: 0.19 resolutions about its smooth, 0.035 from re-noising its clean curve)."""
SEED = 20260
"""Seed of the bootstrap draws (a record's covariance is the same every run)."""


def scales(curve: Curve) -> tuple[float, float]:
    """The normalisation of the curve's coordinates: its strain at peak (1) and its peak stress (Pa).

    Parameters
    ----------
    curve : Curve
        The record.

    Returns
    -------
    strain_scale : float
        Strain at the largest stress less the first strain, or the strain span where that is not positive (1).
    stress_scale : float
        The largest stress (Pa).
    """
    k = curve.peak_index
    span = float(curve.strain[k] - curve.strain[0])
    return (span if span > 0 else max(float(np.ptp(curve.strain)), 1e-300)), float(curve.stress_Pa[k])


def curve_noise(curve: Curve) -> float:
    """The noise sigma of a record in its normalised coordinates (``scales``), from the distance of each sample
    to the chord of its neighbours (module docstring).

    Parameters
    ----------
    curve : Curve
        The record in time order (strain 1, stress Pa).

    Returns
    -------
    float
        sigma (1): the standard deviation of strain / strain scale and of stress / stress scale per sample; 0 for
        a curve of fewer than 3 distinct samples.
    """
    sx, sy = scales(curve)
    x, y = curve.strain / sx, curve.stress_Pa / sy
    keep = np.concatenate([[True], (np.diff(x) != 0) | (np.diff(y) != 0)])
    x, y = x[keep], y[keep]
    n = len(x)
    if n < 3:
        return 0.0
    i = np.arange(1, n - 1)
    k = max(TANGENT_SPAN, n // TANGENT_SHARE)
    tx, ty = x[np.minimum(i + k, n - 1)] - x[np.maximum(i - k, 0)], y[np.minimum(i + k, n - 1)] - y[np.maximum(i - k, 0)]
    length = np.hypot(tx, ty)
    tx, ty = tx / np.where(length > 0, length, 1.0), ty / np.where(length > 0, length, 1.0)
    along = [x[j] * tx + y[j] * ty for j in (i - 1, i, i + 1)]
    across = [y[j] * tx - x[j] * ty for j in (i - 1, i, i + 1)]
    span = along[2] - along[0]
    ok = (length > 0) & (span != 0)
    w = (along[1] - along[0])[ok] / span[ok]  # where the sample lies between its neighbours along the tangent
    d = across[1][ok] - ((1 - w) * across[0][ok] + w * across[2][ok])
    g = 1.0 + (1.0 - w) ** 2 + w**2
    return math.sqrt(float(np.median(d * d / g)) / MEDIAN_CHI2_1) if len(d) else 0.0


def smooth(curve: Curve) -> Curve:
    """The record smoothed (Savitzky-Golay of order ``SMOOTH_ORDER`` over a window of ``SMOOTH_SHARE``-th of its
    samples, strain and stress alike): the curve the bootstrap adds its noise to.

    Parameters
    ----------
    curve : Curve
        The record (strain 1, stress Pa).

    Returns
    -------
    Curve
        The smooth, one sample per sample (the record itself where it has fewer than ``SMOOTH_MIN`` samples).
    """
    n = len(curve.strain)
    window = max(SMOOTH_MIN, n // SMOOTH_SHARE) // 2 * 2 + 1
    if n < window:
        return curve
    return Curve(savgol_filter(curve.strain, window, SMOOTH_ORDER), savgol_filter(curve.stress_Pa, window, SMOOTH_ORDER),
                 curve.failed, curve.post_peak, None)


@dataclass(frozen=True)
class FeatureNoise:
    """What a record's noise does to its features' residuals (in the units of ``compare.gap.features.residuals``).

    ``cov``: their covariance from the noise; ``model``: the model's scatter per feature, its variance in the same
    units (added on the diagonal by ``total``); ``bias``: the mean shift of the record's rising-branch features
    (``BIAS_PHASES``) that the noise makes (a tangent fitted to noisy strains is flatter), as the mean of the
    draws' features less the smooth's, 0 for the others; ``sigma``: the noise (1)."""

    cov: np.ndarray
    model: np.ndarray
    bias: np.ndarray
    sigma: float

    def total(self) -> np.ndarray:
        """The covariance (1), the model's scatter on its diagonal."""
        return self.cov + np.diag(self.model)


def on_record_sampling(model: Curve, record: Curve) -> Curve:
    """A model's curve at a record's sampling: each sample of the record's smooth (``smooth``) placed at the same
    share of the arc length, in the record's normalised coordinates (``scales``), along the model's curve. The
    centre of the bootstrap about a fit (``feature_noise``'s ``centre``): the model's shape (its toe's kink, its
    peak's corner, which the smooth rounds) where the record has its samples.

    Parameters
    ----------
    model : Curve
        The model's curve (strain 1, stress Pa), in loading order.
    record : Curve
        The record (strain 1, stress Pa).

    Returns
    -------
    Curve
        One sample per sample of the record, on the model's curve (the record's ``failed`` and ``post_peak``).
    """
    sx, sy = scales(record)

    def arc(c: Curve) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x, y = c.strain / sx, c.stress_Pa / sy
        return np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))]), x, y

    along_record = arc(smooth(record))[0]
    along_model, x, y = arc(model)
    at = along_record / max(along_record[-1], 1e-300) * along_model[-1]
    return Curve(np.interp(at, along_model, x) * sx, np.interp(at, along_model, y) * sy, record.failed,
                 record.post_peak, None)


def feature_noise(curve: Curve, use: tuple[str, ...], scatter: dict | None = None, draws: int = DRAWS,
                  sigma: float | None = None, replay: Callable[[np.ndarray], Curve] | None = None,
                  centre: Curve | None = None) -> FeatureNoise:
    """The covariance and the bias of the residuals of the features ``use`` of a record that come from its noise,
    in the units of ``compare.gap.features.residuals`` (declared resolution and model scatter in quadrature, times
    the reference), and the model's own scatter (its variance in those units).

    A feature the bootstrap does not see (the damage shares, not part of the curve; one missing in more than
    ``1 - MIN_PRESENT`` of the draws) keeps its declared resolution and the model's scatter as its noise: variance
    1, uncorrelated, no bias.

    Parameters
    ----------
    curve : Curve
        The record (strain 1, stress Pa).
    use : tuple of str
        The features compared, in the order of the residual vector.
    scatter : dict or None
        The model's scatter per feature (1, ``CurveBase.scatter``).
    draws : int
        Bootstrap draws.
    sigma : float or None
        The noise (1, ``curve_noise``); None to estimate it.
    replay : callable or None
        For a model that replays the record's stress history: stress history (Pa) -> the model's curve on it; each
        draw's residual is then the model on the draw's stress less the draw (module docstring). None: the
        record's features alone.
    centre : Curve or None
        The curve the noise is added to: a fitted model's at the record's sampling (``on_record_sampling``), whose
        features' bias is then given to every feature the bootstrap sees, the peak's too, as the mean residual,
        record less model, less its value at no noise; None: the record's smooth (``smooth``), the bias given to
        the rising branch's (``BIAS_PHASES``) alone.

    Returns
    -------
    FeatureNoise
        len(use) x len(use) covariance (1), the model's scatter (1, variance per feature), bias of the record's
        features (1, per feature) and the noise (1).
    """
    scatter = scatter or {}
    sigma = curve_noise(curve) if sigma is None else sigma
    own = features(curve)
    sx, sy = scales(curve)
    h = np.array([math.hypot(BY_NAME[n].scale, scatter.get(n, 0.0)) for n in use])
    ref = np.array([reference_value(BY_NAME[n], own) or math.nan for n in use])
    about_model = centre is not None
    centre = smooth(curve) if centre is None else centre
    at_centre = features(centre)
    rng = np.random.default_rng(SEED)
    rows = np.full((draws, len(use)), math.nan)
    replayed = np.zeros((draws, len(use)))
    for i in range(draws):
        strain = centre.strain + rng.normal(0.0, sigma * sx, len(curve.strain))
        stress = centre.stress_Pa + rng.normal(0.0, sigma * sy, len(curve.strain))
        drawn = features(Curve(strain, stress, curve.failed, curve.post_peak, None))
        rows[i] = [_value(n, drawn) for n in use]
        if replay is not None:
            model = features(replay(stress))
            replayed[i] = [_value(n, model) for n in use]
    z = rows / (h * ref)
    spread = z - replayed / (h * ref)  # record less model: the residual with its sign turned, the same covariance
    z0 = np.array([_value(n, at_centre) for n in use]) / (h * ref)
    cov, bias, model = np.diag(np.ones(len(use))), np.zeros(len(use)), np.zeros(len(use))
    seen = np.array([BY_NAME[n].phase != "pattern" and np.isfinite(spread[:, j]).mean() >= MIN_PRESENT and
                     np.isfinite(ref[j]) and np.isfinite(z0[j]) for j, n in enumerate(use)], bool)
    if seen.any():
        rows_ok = np.isfinite(spread[:, seen]).all(axis=1)
        if rows_ok.sum() > 2:
            block = np.cov(spread[rows_ok][:, seen], rowvar=False).reshape(seen.sum(), seen.sum())
            cov[np.ix_(seen, seen)] = block
            model[seen] = (np.array([scatter.get(n, 0.0) for n in np.asarray(use)[seen]]) / h[seen]) ** 2
            if about_model:  # record less model, less what it is at no noise (the model's own misfit)
                at_rest = z0 - (np.array([_value(n, features(replay(centre.stress_Pa))) for n in use]) / (h * ref)
                                if replay is not None else 0.0)
                bias[seen] = spread[rows_ok][:, seen].mean(axis=0) - at_rest[seen]
            else:
                shifted = seen & np.array([BY_NAME[n].phase in BIAS_PHASES for n in use])
                bias[shifted] = z[rows_ok][:, shifted].mean(axis=0) - z0[shifted]
    return FeatureNoise(cov, model, bias, sigma)


def _value(name: str, f: dict) -> float:
    v = f.get(name)
    if v is None:
        return math.nan
    return compared_value(name, v, f) if name == "post_peak_slope_Pa" else v


def whitener(cov: np.ndarray) -> np.ndarray:
    """W with W cov W' = I (the inverse of the lower Cholesky factor; a near-singular covariance is regularised by
    1e-9 of its trace).

    Parameters
    ----------
    cov : ndarray
        A covariance (1).

    Returns
    -------
    ndarray
        The whitening matrix (1).
    """
    n = len(cov)
    if n == 0:
        return np.zeros((0, 0))
    reg = cov + np.eye(n) * 1e-9 * max(float(np.trace(cov)) / n, 1e-300)
    return np.linalg.inv(np.linalg.cholesky(reg))
