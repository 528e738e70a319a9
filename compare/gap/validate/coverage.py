"""Whether stated 90 % intervals mean what they say: coverage with its Clopper-Pearson interval, the number of
checks that tells 90 % from 80 % or 97 %, and the simulation-based-calibration rank histogram (Talts et al. 2018,
"Validating Bayesian inference algorithms with simulation-based calibration", arXiv:1804.06788)."""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

CONFIDENCE = 0.90
"""Confidence of the binomial interval of a coverage figure."""
TARGET = (0.85, 0.95)
"""The coverage a kind of twin must show (the stated 90 %, give or take)."""
TELL_APART = (0.80, 0.97)
"""Coverages that the count of twins must tell from 90 %: an observed 90 % whose binomial interval excludes both."""
SBC_DRAWS = 19
"""Draws from the stated uncertainty per twin: ranks 0-19, 20 equally likely values when it is right."""
SBC_BINS = 5
"""Bins of the rank histogram (4 ranks each)."""


def clopper_pearson(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The Clopper-Pearson (exact binomial) interval of a share k / n.

    Parameters
    ----------
    k : int
        Successes.
    n : int
        Trials (> 0).
    confidence : float
        Two-sided confidence (1).

    Returns
    -------
    lower, upper : float
        The interval (1).
    """
    a = 1 - confidence
    lo = float(stats.beta.ppf(a / 2, k, n - k + 1)) if k > 0 else 0.0
    hi = float(stats.beta.ppf(1 - a / 2, k + 1, n - k)) if k < n else 1.0
    return lo, hi


def twins_needed(level: float = 0.90, tell: tuple[float, float] = TELL_APART, confidence: float = CONFIDENCE) -> int:
    """The fewest twins n for which an observed coverage of ``level`` (round(level n) inside) has a Clopper-Pearson
    interval that excludes both coverages of ``tell``.

    Parameters
    ----------
    level : float
        The stated level (1).
    tell : tuple of float
        The coverages to tell it from (1).
    confidence : float
        The binomial interval's confidence (1).

    Returns
    -------
    int
        The count.
    """
    for n in range(5, 2000):
        lo, hi = clopper_pearson(round(level * n), n, confidence)
        if lo > tell[0] and hi < tell[1]:
            return n
    raise ValueError(f"no count below 2000 tells {level} from {tell}")


def chance_in_target(n: int, level: float = 0.90, target: tuple[float, float] = TARGET) -> float:
    """The probability that n twins whose intervals each cover exactly ``level`` show a coverage inside ``target``
    (binomial): how often a method that is right meets the target by the count of twins alone.

    Parameters
    ----------
    n : int
        Twins (> 0).
    level : float
        The intervals' true coverage (1).
    target : tuple of float
        The band a kind's coverage must lie in (1).

    Returns
    -------
    float
        The probability (1): 0.68 for 44 twins, 0.77 for 50, in the band 85-95 %.
    """
    lo, hi = math.ceil(target[0] * n - 1e-9), math.floor(target[1] * n + 1e-9)
    return float(stats.binom.cdf(hi, n, level) - stats.binom.cdf(lo - 1, n, level))


def level_p_value(k: int, n: int, level: float = 0.90) -> float:
    """The two-sided exact binomial test of a coverage k / n against ``level``: the probability, for intervals that
    cover exactly ``level``, of a count at least as unlikely as k.

    Parameters
    ----------
    k : int
        Twins inside their interval.
    n : int
        Twins (> 0).
    level : float
        The stated level (1).

    Returns
    -------
    float
        The p-value (1).
    """
    return float(stats.binomtest(k, n, level).pvalue)


def coverage_summary(inside: list[bool]) -> dict:
    """The coverage of a kind, its binomial interval and whether it meets ``TARGET`` and tells ``TELL_APART``.

    Parameters
    ----------
    inside : list of bool
        Per twin: the true value inside the stated 90 % interval.

    Returns
    -------
    dict
        ``n``, ``inside``, ``coverage_pct`` (%), ``clopper_pearson_pct`` (%), ``meets_target`` and
        ``tells_80_from_97`` (the binomial interval excludes both), ``chance_in_target_pct`` (%, ``chance_in_target``:
        how often intervals of exactly 90 % would meet the target with n twins) and ``p_value_90`` (``level_p_value``);
        None figures for no twin.
    """
    n, k = len(inside), int(sum(inside))
    if not n:
        return {"n": 0, "inside": 0, "coverage_pct": None, "clopper_pearson_pct": None, "meets_target": None,
                "tells_apart": None, "chance_in_target_pct": None, "p_value_90": None}
    lo, hi = clopper_pearson(k, n)
    return {"n": n, "inside": k, "coverage_pct": 100 * k / n, "clopper_pearson_pct": [100 * lo, 100 * hi],
            "meets_target": bool(TARGET[0] <= k / n <= TARGET[1]),
            "tells_apart": bool(lo > TELL_APART[0] and hi < TELL_APART[1]),
            "chance_in_target_pct": 100 * chance_in_target(n), "p_value_90": level_p_value(k, n)}


def rank_histogram(ranks: list[int], draws: int = SBC_DRAWS, bins: int = SBC_BINS) -> dict:
    """The SBC histogram of the ranks of the true values among ``draws`` draws each, and its flatness test.

    Parameters
    ----------
    ranks : list of int
        One rank (0 to ``draws``) per twin.
    draws : int
        Draws per twin.
    bins : int
        Bins of the histogram (``draws + 1`` ranks split evenly).

    Returns
    -------
    dict
        ``counts`` per bin, ``edges`` (ranks), ``expected`` per bin and the chi-square test's ``p_value`` of a
        flat histogram (None with fewer than 5 ranks).
    """
    edges = np.linspace(0, draws + 1, bins + 1)
    counts, _ = np.histogram(np.asarray(ranks), bins=edges)
    expected = len(ranks) / bins
    p = float(stats.chisquare(counts).pvalue) if len(ranks) >= 5 else None
    return {"counts": counts.tolist(), "edges": edges.tolist(), "expected": expected, "p_value": p,
            "draws": draws}
