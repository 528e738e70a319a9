"""A record's measurement noise, estimated from the record itself, and the covariance it gives its features: the
noise model of the 90 % intervals (``compare.gap.intervals``; docs/diagnosis.md#how-sure-intervals).

The noise is taken as Gaussian, independent from sample to sample and of one size sigma in the curve's normalised
coordinates (strain / strain at peak, stress / peak): only its part across the curve moves the features, and that
part is what the estimate sees. It is measured by each sample's distance, across the local tangent (a chord over about 1 % of
the record, ``TANGENT_SPAN``), from the straight line through its two neighbours: for a straight stretch that
distance is Gaussian of variance sigma^2 (1 + (1 - w)^2 + w^2), w where the sample lies between its neighbours
along the tangent, however closely the samples lie; the median makes the few samples at kinks and the peak (where
the curve bends) count for nothing. The features' covariance is then a parametric bootstrap: the record with that noise added again,
``DRAWS`` times, its features in the residuals' units (``compare.gap.features.residuals``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from compare.gap.features import BY_NAME, Curve, _compared, _reference, features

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


def feature_covariance(curve: Curve, use: tuple[str, ...], scatter: dict | None = None, draws: int = DRAWS,
                       sigma: float | None = None) -> tuple[np.ndarray, float]:
    """The covariance of the residuals of the features ``use`` of a record that come from its noise, in the units
    of ``compare.gap.features.residuals`` (declared resolution and model scatter in quadrature, times the
    reference), plus the model's own scatter (its variance in those units) on the diagonal.

    A feature the bootstrap does not see (the damage shares, not part of the curve; one missing in more than
    ``1 - MIN_PRESENT`` of the draws) keeps its declared resolution as its noise: variance 1, uncorrelated.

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

    Returns
    -------
    cov : ndarray
        len(use) x len(use) covariance (1).
    sigma : float
        The noise used (1).
    """
    scatter = scatter or {}
    sigma = curve_noise(curve) if sigma is None else sigma
    own = features(curve)
    sx, sy = scales(curve)
    h = np.array([math.hypot(BY_NAME[n].scale, scatter.get(n, 0.0)) for n in use])
    ref = np.array([_reference(BY_NAME[n], own) or math.nan for n in use])
    base = np.array([_value(n, own) for n in use])
    rng = np.random.default_rng(SEED)
    rows = np.full((draws, len(use)), math.nan)
    for i in range(draws):
        drawn = features(Curve(curve.strain + rng.normal(0.0, sigma * sx, len(curve.strain)),
                               curve.stress_Pa + rng.normal(0.0, sigma * sy, len(curve.strain)),
                               curve.failed, curve.post_peak, None))
        rows[i] = [_value(n, drawn) for n in use]
    z = (rows - base) / (h * ref)
    cov = np.diag(np.ones(len(use)))
    seen = np.array([BY_NAME[n].phase != "pattern" and np.isfinite(z[:, j]).mean() >= MIN_PRESENT and
                     np.isfinite(ref[j]) for j, n in enumerate(use)], bool)
    if seen.any():
        rows_ok = np.isfinite(z[:, seen]).all(axis=1)
        if rows_ok.sum() > 2:
            block = np.cov(z[rows_ok][:, seen], rowvar=False).reshape(seen.sum(), seen.sum())
            model = np.array([scatter.get(n, 0.0) for n in np.asarray(use)[seen]]) / h[seen]
            cov[np.ix_(seen, seen)] = block + np.diag(model**2)
    return cov, sigma


def _value(name: str, f: dict) -> float:
    v = f.get(name)
    if v is None:
        return math.nan
    return _compared(name, v, f) if name == "post_peak_slope_Pa" else v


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
