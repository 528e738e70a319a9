"""Coverage figures of the twins and the E-modulus check (compare.gap.validate.coverage): the Clopper-Pearson
interval against the binomial tails it is defined by, the count of twins that tells 90 % from 80 % and 97 %, the
rank histogram's flatness test, how often intervals of exactly 90 % meet the target by the count of twins (against
simulated counts), the binomial test against 90 %, and the E-modulus check's count of extensometer moduli inside
their intervals."""

import numpy as np
import pytest
from scipy import stats

from compare.gap.validate.coverage import (
    chance_in_target,
    clopper_pearson,
    coverage_summary,
    level_p_value,
    rank_histogram,
    twins_needed,
)
from compare.gap.validate.emod import coverage
from compare.gap.validate.twins import outside_target


@pytest.mark.parametrize("k,n", [(45, 50), (3, 8), (0, 10), (10, 10)])
def test_clopper_pearson_ends_are_the_binomial_tails(k, n):
    lo, hi = clopper_pearson(k, n)
    if k > 0:
        assert stats.binom.sf(k - 1, n, lo) == pytest.approx(0.05, rel=1e-6)  # P(X >= k | lo) = 5 %
    else:
        assert lo == 0.0
    if k < n:
        assert stats.binom.cdf(k, n, hi) == pytest.approx(0.05, rel=1e-6)  # P(X <= k | hi) = 5 %
    else:
        assert hi == 1.0


def test_count_that_tells_90_from_80_and_97():
    n = twins_needed()
    lo, hi = clopper_pearson(round(0.9 * n), n)
    assert lo > 0.80 and hi < 0.97
    lo, hi = clopper_pearson(round(0.9 * (n - 1)), n - 1)
    assert not (lo > 0.80 and hi < 0.97)
    assert clopper_pearson(45, 50)[0] > 0.80 and clopper_pearson(45, 50)[1] < 0.97  # the default count
    s = coverage_summary([True] * 45 + [False] * 5)
    assert s["coverage_pct"] == 90 and s["meets_target"] and s["tells_apart"]
    assert not coverage_summary([True] * 18 + [False] * 2)["tells_apart"]


def test_rank_histogram_flat_and_not():
    rng = np.random.default_rng(0)
    flat = rank_histogram(list(rng.integers(0, 20, 500)))
    assert sum(flat["counts"]) == 500 and flat["p_value"] > 0.01
    too_narrow = rank_histogram([0] * 50 + [19] * 50)  # the truth beyond every draw: a U
    assert too_narrow["p_value"] < 1e-6 and too_narrow["counts"][2] == 0


def test_emod_coverage_counts_runs_inside_their_interval():
    per = {"a": {"inside_interval_90": True}, "b": {"inside_interval_90": False}, "c": {"inside_interval_90": None},
           "d": {"inside_interval_90": True}}
    got = coverage(per)
    assert (got["inside_90_count"], got["with_interval_count"], got["records"]) == (2, 3, 4)
    assert got["inside_90_pct"] == pytest.approx(200 / 3)


@pytest.mark.parametrize("n", [20, 44, 50])
def test_chance_in_target_is_the_share_of_simulated_counts_in_the_band(n):
    """Intervals that each cover exactly 90 %: 200000 simulated counts of n twins, the share inside 85-95 %."""
    inside = np.random.default_rng(n).binomial(n, 0.9, 200_000) / n
    share = np.mean((inside >= 0.85 - 1e-12) & (inside <= 0.95 + 1e-12))
    assert chance_in_target(n) == pytest.approx(share, abs=0.005)


def test_binomial_p_value_sums_the_counts_no_more_likely_than_the_one_seen():
    n = 44
    pmf = stats.binom.pmf(np.arange(n + 1), n, 0.9)
    for k in (37, 40, 44):
        assert level_p_value(k, n) == pytest.approx(pmf[pmf <= pmf[k] * (1 + 1e-7)].sum(), rel=1e-6)
    assert level_p_value(40, n) > 0.5 > level_p_value(33, n)


def test_outside_target_counts_the_kinds_with_a_rank_and_their_expected_misses():
    def kind(k, n, ranked=True):
        return {"primary": "x", "coverage": {"x": coverage_summary([True] * k + [False] * (n - k))},
                "sbc": {"x": {}} if ranked else {}}
    got = outside_target({"a": kind(37, 44), "b": kind(45, 50), "c": kind(50, 50, ranked=False)})
    assert got["kinds"] == ["a", "b"] and got["outside"] == ["a"]
    assert got["expected_if_right"] == pytest.approx((1 - chance_in_target(44)) + (1 - chance_in_target(50)))
