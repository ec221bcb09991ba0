"""Statistics for table cells: IQM and mean with stratified-bootstrap intervals, Wilson intervals
for success rates, and the probability of improvement.

A cell pools the episodes of several runs (training seeds). The bootstrap is stratified by run:
``scipy.stats.bootstrap`` is handed each run's episodes as its own sample and resamples within
each, which is the stratified bootstrap of rliable (Agarwal et al., 2021).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from scipy import stats

#: Bootstrap resamples per interval.
N_RESAMPLES = 2000
#: Confidence level of every interval.
CONFIDENCE = 0.95


def iqm(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """Interquartile mean along ``axis``: the mean of the middle 50% (``trim_mean(x, 0.25)``)."""
    return stats.trim_mean(np.asarray(x, dtype=float), 0.25, axis=axis)


def mean(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """Mean along ``axis``."""
    return np.mean(np.asarray(x, dtype=float), axis=axis)


def wilson_interval(successes: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion.

    :param successes: number of successes.
    :param n: number of trials (> 0).
    :return: ``(low, high)``.
    """
    if n <= 0:
        return (math.nan, math.nan)
    z = stats.norm.ppf(0.5 + confidence / 2.0)
    p = successes / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


def stratified_bootstrap(
    samples: Sequence[np.ndarray],
    statistic: Callable[..., np.ndarray],
    seed: int = 0,
    n_resamples: int = N_RESAMPLES,
    confidence: float = CONFIDENCE,
) -> tuple[float, float, float]:
    """Point estimate and percentile interval of ``statistic`` over the pooled ``samples``.

    :param samples: one array per stratum (a run); each is resampled with replacement within
        itself (a stratum of one value is therefore constant: it joins every resample as it is,
        and with no stratum of two or more values the interval is the point itself).
    :param statistic: ``f(x, axis)`` of the pooled values, e.g. :func:`iqm` or :func:`mean`.
    :param seed: seed of the resampling generator.
    :return: ``(estimate, low, high)``.
    """
    samples = [np.asarray(s, dtype=float) for s in samples if len(s)]
    if not samples:
        return (math.nan, math.nan, math.nan)
    pooled = np.concatenate(samples)
    estimate = float(statistic(pooled, axis=-1))
    if len(pooled) < 2 or np.all(pooled == pooled[0]):
        return (estimate, estimate, estimate)

    varying = [x for x in samples if len(x) >= 2]
    fixed = np.concatenate([x for x in samples if len(x) < 2] or [np.empty(0)])
    if not varying:
        return (estimate, estimate, estimate)

    def stat(*xs: np.ndarray, axis: int = -1) -> np.ndarray:
        const = np.broadcast_to(fixed, (*xs[0].shape[:-1], len(fixed)))
        return statistic(np.concatenate((*xs, const), axis=axis), axis=axis)

    res = stats.bootstrap(
        tuple(varying),
        stat,
        n_resamples=n_resamples,
        confidence_level=confidence,
        method="percentile",
        vectorized=True,
        rng=np.random.default_rng(seed),
    )
    return (estimate, float(res.confidence_interval.low), float(res.confidence_interval.high))


def probability_of_improvement(x: np.ndarray, y: np.ndarray) -> float:
    """P(X > Y) + P(X = Y) / 2 for one draw of each (the Mann-Whitney U statistic / (n m)).

    "Improvement" means larger: pass negated values for a lower-is-better metric.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if len(x) == 0 or len(y) == 0:
        return math.nan
    greater = (x[:, None] > y[None, :]).mean()
    ties = (x[:, None] == y[None, :]).mean()
    return float(greater + 0.5 * ties)


def probability_of_improvement_ci(
    x_runs: Sequence[np.ndarray],
    y_runs: Sequence[np.ndarray],
    seed: int = 0,
    n_resamples: int = N_RESAMPLES,
    confidence: float = CONFIDENCE,
) -> tuple[float, float, float]:
    """Probability of improvement of X over Y with a stratified-bootstrap percentile interval."""
    xs = [np.asarray(r, dtype=float) for r in x_runs if len(r)]
    ys = [np.asarray(r, dtype=float) for r in y_runs if len(r)]
    if not xs or not ys:
        return (math.nan, math.nan, math.nan)
    estimate = probability_of_improvement(np.concatenate(xs), np.concatenate(ys))
    rng = np.random.default_rng(seed)
    draws = np.empty(n_resamples)
    for b in range(n_resamples):
        rx = np.concatenate([r[rng.integers(0, len(r), len(r))] for r in xs])
        ry = np.concatenate([r[rng.integers(0, len(r), len(r))] for r in ys])
        draws[b] = probability_of_improvement(rx, ry)
    alpha = (1.0 - confidence) / 2.0
    return (estimate, float(np.quantile(draws, alpha)), float(np.quantile(draws, 1.0 - alpha)))
