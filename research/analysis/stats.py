"""The statistics of a sweep's table: intervals on rates and medians, exact
paired tests, and the correction for many comparisons.

Every function is plain arithmetic on counts or arrays, written from the
formula it names so that a test can check it against a hand computation:
- ``wilson``: the Wilson score interval of a binomial proportion (Wilson
  1927), which keeps its coverage for small n and rates near 0 or 1, where
  the normal ("Wald") interval does not (Brown, Cai and DasGupta 2001);
- ``sign_test`` and ``mcnemar``: the exact two-sided binomial test, and
  McNemar's test of paired successes as that test on the discordant pairs;
- ``holm``: Holm's step-down adjustment of p-values (Holm 1979), which keeps
  the probability of any false "significant" below alpha without assuming
  the tests independent;
- ``bootstrap_median``, ``bootstrap_mean`` and ``paired_bootstrap_median``:
  percentile bootstrap intervals (Efron and Tibshirani 1993), every resample drawn from a
  generator seeded by the caller's seed and the group's name, so that an
  interval is reproduced exactly from its seed and never depends on the
  order the groups are computed in.
"""

from __future__ import annotations

import math
import zlib
from typing import Sequence

import numpy as np

Z95 = 1.959963984540054  # the standard normal's 0.975 quantile: a two-sided 95 % interval
BOOTSTRAP_RESAMPLES = 2000  # percentile intervals at 95 % need about 1000-2000 (Efron and Tibshirani 1993, 19.3)


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of k successes in n trials: (low, high).

    centre = (p + z^2 / 2n) / (1 + z^2 / n),
    half   = z / (1 + z^2 / n) * sqrt(p (1 - p) / n + z^2 / 4n^2),  p = k / n.
    (nan, nan) for n = 0."""
    if n == 0:
        return math.nan, math.nan
    if not 0 <= k <= n:
        raise ValueError(f"wilson: need 0 <= k <= n, got k={k}, n={n}")
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def sign_test(wins: int, losses: int) -> float:
    """The exact two-sided sign test: the probability, with each of the
    n = wins + losses pairs going either way with probability 1/2, of a split
    at least as uneven as the one seen: min(1, 2 * P[X <= min(wins, losses)]),
    X ~ Binomial(n, 1/2). Ties are left out by the caller. 1 for n = 0."""
    n = wins + losses
    if n == 0:
        return 1.0
    low = min(wins, losses)
    tail = sum(math.comb(n, i) for i in range(low + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


def mcnemar(a_only: int, b_only: int) -> float:
    """McNemar's exact test of paired binary outcomes (success of A and B on
    the same episodes): the sign test on the discordant pairs, a_only (A
    succeeded, B did not) against b_only. Pairs where both or neither
    succeeded say nothing about which is better and do not enter."""
    return sign_test(a_only, b_only)


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm's adjusted p-values, in the order given: sort ascending, the i-th
    smallest (from 1) becomes max over j <= i of min(1, (m - j + 1) p_(j)).
    A test is significant at level alpha when its adjusted p < alpha."""
    m = len(pvalues)
    order = sorted(range(m), key=lambda i: pvalues[i])
    adjusted = [0.0] * m
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * pvalues[i]))
        adjusted[i] = running
    return adjusted


def generator(seed: int, *key: object) -> np.random.Generator:
    """A generator seeded by ``seed`` and a group's key (its names, joined):
    the same seed and key give the same draws, whatever else was computed."""
    words = [zlib.crc32(str(k).encode()) for k in key]
    return np.random.default_rng(np.random.SeedSequence([int(seed), *words]))


def _bootstrap(statistic, values, seed: int, key: tuple, resamples: int, level: float) -> tuple[float, float]:
    """The percentile bootstrap interval of ``statistic`` (a numpy reduction
    along axis 1) of ``values``: resample n values with replacement
    ``resamples`` times, apply it to each resample, and return the
    (1 - level)/2 and (1 + level)/2 quantiles. (nan, nan) for no values."""
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return math.nan, math.nan
    rng = generator(seed, *key)
    stats = statistic(x[rng.integers(0, x.size, size=(resamples, x.size))], axis=1)
    lo, hi = np.quantile(stats, [(1.0 - level) / 2.0, (1.0 + level) / 2.0])
    return float(lo), float(hi)


def bootstrap_median(values, seed: int, *key: object, resamples: int = BOOTSTRAP_RESAMPLES,
                     level: float = 0.95) -> tuple[float, float]:
    """The percentile bootstrap interval of the median of ``values``, its
    draws from ``generator(seed, *key)``; (x, x) for one value."""
    return _bootstrap(np.median, values, seed, key, resamples, level)


def bootstrap_mean(values, seed: int, *key: object, resamples: int = BOOTSTRAP_RESAMPLES,
                   level: float = 0.95) -> tuple[float, float]:
    """The percentile bootstrap interval of the mean of ``values``, its
    draws from ``generator(seed, *key)``."""
    return _bootstrap(np.mean, values, seed, key, resamples, level)


def paired_bootstrap_median(a, b, seed: int, *key: object, resamples: int = BOOTSTRAP_RESAMPLES,
                            level: float = 0.95) -> tuple[float, float, float]:
    """The median of the paired differences a_i - b_i and its percentile
    bootstrap interval, resampling the pairs: (median, low, high)."""
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    if d.size == 0:
        return math.nan, math.nan, math.nan
    lo, hi = bootstrap_median(d, seed, *key, resamples=resamples, level=level)
    return float(np.median(d)), lo, hi
