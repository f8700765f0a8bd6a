"""The statistics against published and hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from research.analysis.stats import (bootstrap_mean, bootstrap_median, generator, holm, mcnemar,
                                     paired_bootstrap_median, sign_test, wilson)


@pytest.mark.parametrize("k, n, low, high", [
    # Newcombe (1998), "Two-sided confidence intervals for the single proportion", Table I, method 3
    (81, 263, 0.2553, 0.3662),
    (15, 148, 0.0624, 0.1605),
    (0, 20, 0.0, 0.1611),
    (1, 29, 0.0061, 0.1718),
])
def test_wilson_interval_matches_newcombes_table(k, n, low, high):
    lo, hi = wilson(k, n)
    assert lo == pytest.approx(low, abs=5e-5) and hi == pytest.approx(high, abs=5e-5)


def test_wilson_interval_by_hand_and_at_the_edges():
    # 18 of 20 (the "90 % of 20 seeds"): p = 0.9, z^2/n = 0.19207
    z2n = 1.959963984540054**2 / 20
    centre = (0.9 + z2n / 2) / (1 + z2n)
    half = 1.959963984540054 / (1 + z2n) * math.sqrt(0.9 * 0.1 / 20 + z2n / 80)
    assert wilson(18, 20) == pytest.approx((centre - half, centre + half))
    assert wilson(18, 20) == pytest.approx((0.6990, 0.9721), abs=5e-5)
    lo, hi = wilson(20, 20)
    assert hi == 1.0 and lo == pytest.approx(1 - wilson(0, 20)[1])  # symmetric in k <-> n - k
    assert all(math.isnan(x) for x in wilson(0, 0))
    with pytest.raises(ValueError):
        wilson(5, 4)


def test_mcnemar_is_the_exact_binomial_tail_of_the_discordant_pairs():
    assert mcnemar(1, 9) == pytest.approx(2 * (1 + 10) / 2**10)  # P[X <= 1], X ~ B(10, 1/2), doubled
    assert mcnemar(0, 5) == pytest.approx(2 / 2**5)
    assert mcnemar(9, 1) == mcnemar(1, 9)
    assert mcnemar(3, 3) == 1.0 and mcnemar(0, 0) == 1.0
    assert sign_test(0, 1) == 1.0  # one pair can never be significant


def test_holm_adjusts_step_down_and_keeps_the_order():
    # sorted 0.005, 0.01, 0.03, 0.04 -> x4, x3, x2, x1 = 0.02, 0.03, 0.06, 0.04 -> monotone: 0.06
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.5, 0.9]) == [1.0, 1.0]
    assert holm([]) == []


def test_bootstrap_is_reproduced_from_its_seed_and_key_alone():
    x = np.random.default_rng(1).exponential(size=40)
    a = bootstrap_median(x, 7, "crowd", "iapf")
    bootstrap_median(x, 7, "other", "group")  # computing something else in between changes nothing
    assert bootstrap_median(x, 7, "crowd", "iapf") == a
    assert bootstrap_median(x, 8, "crowd", "iapf") != a
    assert bootstrap_median(x, 7, "crowd", "orca") != a
    assert a[0] <= np.median(x) <= a[1]
    assert generator(3, "a").random() == generator(3, "a").random()


def test_bootstrap_of_a_constant_and_of_nothing():
    assert bootstrap_median([2.5] * 9, 0, "k") == (2.5, 2.5)
    assert bootstrap_mean([1.0], 0, "k") == (1.0, 1.0)
    assert all(math.isnan(v) for v in bootstrap_median([], 0, "k"))


def test_bootstrap_interval_covers_the_true_median_about_95_percent_of_the_time():
    """Coverage over many samples of a known distribution (the median of
    Exp(1) is ln 2): the percentile interval's coverage is near its level."""
    rng = np.random.default_rng(0)
    hits = 0
    trials = 200
    for t in range(trials):
        lo, hi = bootstrap_median(rng.exponential(size=60), t, "coverage", resamples=500)
        hits += lo <= math.log(2) <= hi
    assert 0.88 <= hits / trials <= 0.99


def test_paired_bootstrap_median_of_the_differences():
    a = np.array([10.0, 12.0, 11.0, 15.0, 9.0])
    b = a + np.array([1.0, 2.0, 3.0, 2.0, 2.0])  # b is slower by 1-3 s on every pair
    med, lo, hi = paired_bootstrap_median(a, b, 0, "pair")
    assert med == -2.0 and -3.0 <= lo <= med <= hi <= -1.0
