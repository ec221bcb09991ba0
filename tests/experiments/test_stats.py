"""Oracles for the statistics of the tables."""

import math

import numpy as np
import pytest
from scipy import stats as sps

from auvbench.experiments.stats import (
    iqm,
    mean,
    probability_of_improvement,
    probability_of_improvement_ci,
    stratified_bootstrap,
    wilson_interval,
)


def test_wilson_interval_hand_values() -> None:
    # Wilson (1927): 8/10 at 95% -> [0.4902, 0.9433]
    lo, hi = wilson_interval(8, 10)
    assert lo == pytest.approx(0.4902, abs=1e-4) and hi == pytest.approx(0.9433, abs=1e-4)
    lo, hi = wilson_interval(0, 20)
    assert lo == 0.0 and hi == pytest.approx(0.1611, abs=1e-4)
    lo, hi = wilson_interval(20, 20)
    assert hi == 1.0 and lo == pytest.approx(0.8389, abs=1e-4)
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


def test_iqm_is_mean_of_middle_half() -> None:
    x = np.array([100.0, 1, 2, 3, 4, 5, 6, -50])  # sorted: -50 1 2 3 4 5 6 100; middle: 2 3 4 5
    assert float(iqm(x)) == pytest.approx(3.5)
    assert float(mean(x)) == pytest.approx(x.mean())


def test_bootstrap_interval_covers_and_is_seeded() -> None:
    rng = np.random.default_rng(0)
    runs = [rng.normal(2.0, 1.0, 200) for _ in range(3)]
    est, lo, hi = stratified_bootstrap(runs, mean, seed=1)
    assert lo < est < hi and lo < 2.0 < hi
    # The standard error of the pooled mean of 600 draws is 1/sqrt(600); the 95% interval has
    # width about 2 * 1.96 / sqrt(600).
    assert hi - lo == pytest.approx(2 * 1.96 / math.sqrt(600), rel=0.15)
    assert stratified_bootstrap(runs, mean, seed=1) == (est, lo, hi)


def test_bootstrap_is_stratified() -> None:
    # Two strata with very different means: stratified resampling keeps 50 of each, so the
    # interval of the mean is much narrower than an unstratified one of the pooled data.
    a, b = np.zeros(50), np.full(50, 10.0)
    est, lo, hi = stratified_bootstrap([a, b], mean, seed=0)
    assert est == 5.0 and hi - lo < 1e-9
    pooled = sps.bootstrap((np.concatenate([a, b]),), np.mean, rng=np.random.default_rng(0),
                           method="percentile")  # fmt: skip
    assert pooled.confidence_interval.high - pooled.confidence_interval.low > 1.0


def test_bootstrap_with_single_value_strata() -> None:
    """A stratum of one value is constant under resampling within strata: it shifts the pooled
    mean exactly as a fixed value would, and strata of one value only give a point interval
    (the paper condition: one episode per training seed)."""
    rng = np.random.default_rng(3)
    big = rng.normal(0.0, 1.0, 400)
    est, lo, hi = stratified_bootstrap([np.array([100.0]), big], mean, seed=2)
    assert est == pytest.approx((100.0 + big.sum()) / 401)
    # the spread comes from `big` alone: its mean's interval, scaled by 400/401 and shifted
    _, blo, bhi = stratified_bootstrap([big], mean, seed=2)
    assert lo == pytest.approx(100.0 / 401 + blo * 400 / 401, abs=1e-12)
    assert hi == pytest.approx(100.0 / 401 + bhi * 400 / 401, abs=1e-12)
    assert stratified_bootstrap([np.array([1.0]), np.array([3.0])], mean) == (2.0, 2.0, 2.0)


def test_probability_of_improvement() -> None:
    assert probability_of_improvement(np.array([1.0, 1.0]), np.array([0.0, 0.0])) == 1.0
    assert probability_of_improvement(np.array([1.0, 0.0]), np.array([1.0, 0.0])) == 0.5
    x, y = np.array([3.0, 1.0]), np.array([2.0])
    assert probability_of_improvement(x, y) == 0.5
    est, lo, hi = probability_of_improvement_ci([np.ones(20)], [np.zeros(20)])
    assert est == lo == hi == 1.0


def test_rliable_gives_the_same_interval() -> None:
    rly = pytest.importorskip("rliable.library", reason="rliable is an optional extra")
    rng = np.random.default_rng(0)
    scores = rng.uniform(0, 1, (5, 1))  # 5 runs x 1 task
    ours = stratified_bootstrap([scores[:, 0]], mean, seed=0, n_resamples=5000)
    agg, cis = rly.get_interval_estimates(
        {"m": scores}, lambda s: np.array([np.mean(s)]), reps=5000
    )
    assert agg["m"][0] == pytest.approx(ours[0])
    assert cis["m"][0, 0] == pytest.approx(ours[1], abs=0.03)
    assert cis["m"][1, 0] == pytest.approx(ours[2], abs=0.03)
