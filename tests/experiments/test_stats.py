"""Oracles for the run-level statistics: rliable's formulas value for value, the bootstrap against a
hand-written percentile bootstrap on the same generator, rliable's own (global-RNG) bootstrap
within Monte Carlo error, and exact bootstrap distributions of small cases."""

import itertools
import math
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pytest
from scipy import stats as sps

from auvbench.experiments.stats import (
    NO_INTERVAL,
    OVER_EPISODES,
    OVER_RUNS,
    aggregate_estimates,
    aggregate_iqm,
    aggregate_mean,
    aggregate_optimality_gap,
    bootstrap_runs,
    episode_bootstrap,
    iqm,
    performance_profiles,
    pooled_statistic_over_runs,
    probability_of_improvement,
    probability_of_improvement_runs,
    score_distribution,
    task_columns,
    wilson_interval,
)


def _cols(m: np.ndarray) -> list[np.ndarray]:
    return [m[..., :, j] for j in range(m.shape[-1])]


@contextmanager
def _global_seed(seed: int) -> Iterator[None]:
    """rliable resamples with np.random.choice (the global generator): seed it, then restore."""
    state = np.random.get_state()  # noqa: NPY002 (rliable draws from the global generator)
    np.random.seed(seed)  # noqa: NPY002
    try:
        yield
    finally:
        np.random.set_state(state)  # noqa: NPY002


def _hand_bootstrap(cols, statistic, seed, reps, alpha=0.025):
    """The percentile stratified bootstrap written out: each task column resampled on its own
    (rliable's StratifiedBootstrap draws the same way), linear-interpolated percentiles (arch's)."""
    rng = np.random.default_rng(seed)
    resampled = [c[rng.integers(0, len(c), (reps, len(c)))] for c in cols]
    values = np.array([statistic([r[b] for r in resampled]) for b in range(reps)])
    return np.percentile(values, [100 * alpha, 100 * (1 - alpha)], axis=0)


# --- rliable's formulas --------------------------------------------------------------------------


@pytest.mark.parametrize("shape", [(5, 3), (4, 1), (7, 2), (3, 4)])
def test_aggregates_equal_rliable_metrics(shape: tuple[int, int]) -> None:
    rlm = pytest.importorskip("rliable.metrics", reason="rliable is an optional extra")
    rng = np.random.default_rng(sum(shape))
    m = np.round(rng.uniform(0, 1.2, shape), 1)  # rounded: ties, and scores above gamma = 1
    cols = _cols(m)
    assert float(aggregate_iqm(cols)) == pytest.approx(rlm.aggregate_iqm(m), abs=1e-12)
    assert float(aggregate_mean(cols)) == pytest.approx(rlm.aggregate_mean(m), abs=1e-12)
    gap = rlm.aggregate_optimality_gap(m, gamma=1)
    assert float(aggregate_optimality_gap(cols, 1.0)) == pytest.approx(gap, abs=1e-12)
    y = np.round(rng.uniform(0, 1.2, (shape[0] + 1, shape[1])), 1)
    poi = rlm.probability_of_improvement(m, y)
    assert float(probability_of_improvement(cols, _cols(y))) == pytest.approx(poi, abs=1e-12)
    assert float(probability_of_improvement(cols, cols)) == pytest.approx(
        rlm.probability_of_improvement(m, m), abs=1e-12
    )


def test_batched_aggregates_equal_rliable_per_resample() -> None:
    """The vectorised aggregates score a stack of resamples exactly as rliable scores each one."""
    rlm = pytest.importorskip("rliable.metrics", reason="rliable is an optional extra")
    rng = np.random.default_rng(7)
    stack = np.round(rng.uniform(0, 1, (6, 5, 3)), 2)  # 6 resamples of 5 runs x 3 tasks
    other = np.round(rng.uniform(0, 1, (6, 4, 3)), 2)
    cols, ocols = _cols(stack), _cols(other)
    np.testing.assert_allclose(aggregate_iqm(cols), [rlm.aggregate_iqm(s) for s in stack])
    np.testing.assert_allclose(aggregate_mean(cols), [rlm.aggregate_mean(s) for s in stack])
    np.testing.assert_allclose(
        aggregate_optimality_gap(cols), [rlm.aggregate_optimality_gap(s) for s in stack]
    )
    np.testing.assert_allclose(
        probability_of_improvement(cols, ocols),
        [rlm.probability_of_improvement(a, b) for a, b in zip(stack, other, strict=True)],
    )


def test_score_distribution_equals_rliable_and_hand_values() -> None:
    rll = pytest.importorskip("rliable.library", reason="rliable is an optional extra")
    m = np.array([[0.1, 0.5], [0.9, 0.3]])
    taus = np.array([0.0, 0.2, 0.6, 1.0])
    np.testing.assert_array_equal(score_distribution(_cols(m), taus), [1.0, 0.75, 0.25, 0.0])
    np.testing.assert_array_equal(
        score_distribution(_cols(m), taus), rll.score_distributions(m, taus)
    )


def test_probability_of_improvement_hand_values() -> None:
    one = lambda *v: [np.array(v, dtype=float)]  # noqa: E731
    assert probability_of_improvement(one(1, 1), one(0, 0)) == 1.0
    assert probability_of_improvement(one(1, 0), one(1, 0)) == 0.5
    assert probability_of_improvement(one(3, 1), one(2)) == 0.5
    # two tasks: 1.0 on the first, 0.0 on the second -> 0.5
    assert probability_of_improvement([np.ones(2), np.zeros(2)], [np.zeros(2), np.ones(2)]) == 0.5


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


# --- The bootstrap -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "statistic", [aggregate_iqm, aggregate_mean, aggregate_optimality_gap], ids=lambda f: f.__name__
)
def test_bootstrap_runs_is_the_hand_percentile_bootstrap(statistic) -> None:
    """Same generator seed -> the same interval as the stratified bootstrap written out."""
    m = np.random.default_rng(1).uniform(0, 1, (5, 3))
    est = bootstrap_runs(m, statistic, rng=11, n_resamples=3000)
    lo, hi = _hand_bootstrap(_cols(m), statistic, seed=11, reps=3000)
    assert est.over == OVER_RUNS and est.value == pytest.approx(float(statistic(_cols(m))))
    assert est.low == pytest.approx(lo, abs=1e-12) and est.high == pytest.approx(hi, abs=1e-12)


def test_bootstrap_intervals_agree_with_rliable() -> None:
    """rliable's get_interval_estimates (its own bootstrap, global RNG) within Monte Carlo error."""
    rll = pytest.importorskip("rliable.library", reason="rliable is an optional extra")
    rlm = pytest.importorskip("rliable.metrics")
    m = np.random.default_rng(2).uniform(0, 1, (5, 3))
    reps = 10_000
    funcs = {
        "iqm": lambda s: np.array([rlm.aggregate_iqm(s)]),
        "mean": lambda s: np.array([rlm.aggregate_mean(s)]),
        "optimality_gap": lambda s: np.array([rlm.aggregate_optimality_gap(s)]),
    }
    ours = aggregate_estimates(m, rng=3, n_resamples=reps)
    for name, func in funcs.items():
        with _global_seed(0):
            point, ci = rll.get_interval_estimates({"m": m}, func, reps=reps)
        est = ours[name]
        assert est.value == pytest.approx(point["m"][0], abs=1e-12), name
        # 95% bounds of a spread of ~0.25 from 10k resamples each: Monte Carlo error ~0.004
        assert est.low == pytest.approx(ci["m"][0, 0], abs=0.015), name
        assert est.high == pytest.approx(ci["m"][1, 0], abs=0.015), name


def test_probability_of_improvement_interval_agrees_with_rliable() -> None:
    rll = pytest.importorskip("rliable.library", reason="rliable is an optional extra")
    rlm = pytest.importorskip("rliable.metrics")
    rng = np.random.default_rng(4)
    x, y = rng.uniform(0.2, 1.0, (5, 2)), rng.uniform(0.0, 0.8, (4, 2))
    reps = 2000  # rliable calls scipy's mannwhitneyu per task and resample: slow
    ours = probability_of_improvement_runs(x, y, rng=5, n_resamples=reps)
    with _global_seed(1):
        point, ci = rll.get_interval_estimates(
            {"xy": (x, y)}, lambda a, b: np.array([rlm.probability_of_improvement(a, b)]), reps=reps
        )
    assert ours.value == pytest.approx(point["xy"][0], abs=1e-12)
    # the statistic moves in steps of 1/40 (tasks x pairs): two steps plus Monte Carlo error
    assert ours.low == pytest.approx(ci["xy"][0, 0], abs=0.06)
    assert ours.high == pytest.approx(ci["xy"][1, 0], abs=0.06)
    lo, hi = _hand_bootstrap(
        [*_cols(x), *_cols(y)], lambda c: probability_of_improvement(c[:2], c[2:]), 5, reps
    )
    assert (ours.low, ours.high) == pytest.approx((lo, hi), abs=1e-12)


def test_performance_profile_agrees_with_rliable() -> None:
    rll = pytest.importorskip("rliable.library", reason="rliable is an optional extra")
    m = np.random.default_rng(6).uniform(0, 1, (5, 4))
    taus = np.linspace(0, 1, 11)
    ours = performance_profiles({"m": m}, taus, rng=7, n_resamples=4000)["m"]
    with _global_seed(2):
        prof, cis = rll.create_performance_profile({"m": m}, taus, reps=4000)
    np.testing.assert_allclose(ours.fraction, prof["m"], atol=1e-12)
    # fractions move in steps of 1/20: bounds agree to one step
    np.testing.assert_allclose(ours.low, cis["m"][0], atol=0.05 + 1e-9)
    np.testing.assert_allclose(ours.high, cis["m"][1], atol=0.05 + 1e-9)
    lo, hi = _hand_bootstrap(_cols(m), lambda c: score_distribution(c, taus), 7, 4000)
    np.testing.assert_allclose(ours.low, lo, atol=1e-12)
    np.testing.assert_allclose(ours.high, hi, atol=1e-12)


def test_seed_disagreement_widens_the_interval() -> None:
    """The 100/100/7 case: three runs' success rates give an interval from the failing seed to
    the good ones. Exactly: the resample of three copies of 0.07 has probability 1/27 > 2.5%,
    three of 1.0 has 8/27, so the 2.5% and 97.5% points are 0.07 and 1.0. Runs that agree give a
    zero-width interval."""
    split = bootstrap_runs([np.array([1.0, 1.0, 0.07])], aggregate_mean, rng=0)
    assert split.value == pytest.approx(0.69)
    assert split.low == pytest.approx(0.07, abs=1e-12) and split.high == 1.0
    agree = bootstrap_runs([np.full(3, 0.69)], aggregate_mean, rng=0)
    assert agree.low == agree.value == agree.high == pytest.approx(0.69)


def test_exact_distribution_of_two_runs() -> None:
    # runs 0 and 1: resampled means 0 (1/4), 0.5 (1/2), 1 (1/4): 2.5% and 97.5% points 0 and 1;
    # an 80% interval (10% and 90% points) is 0 and 1 too, a 40% one (30%, 70%) is 0.5, 0.5
    assert bootstrap_runs([np.array([0.0, 1.0])], aggregate_mean, 0).low == 0.0
    wide = bootstrap_runs([np.array([0.0, 1.0])], aggregate_mean, 0, confidence=0.8)
    narrow = bootstrap_runs([np.array([0.0, 1.0])], aggregate_mean, 0, confidence=0.4)
    assert (wide.low, wide.high) == (0.0, 1.0) and (narrow.low, narrow.high) == (0.5, 0.5)


def test_stratified_by_task() -> None:
    """Each task column is resampled on its own: a task where every run agrees adds no width, and
    the interval is that of the varying task scaled by its share of the mean."""
    varying = np.array([0.0, 0.2, 0.9, 1.0])
    m = np.stack([varying, np.full(4, 0.5)], axis=1)
    both = bootstrap_runs(m, aggregate_mean, rng=8)
    alone = bootstrap_runs([varying], aggregate_mean, rng=8)
    assert both.low == pytest.approx((alone.low + 0.5) / 2, abs=1e-12)
    assert both.high == pytest.approx((alone.high + 0.5) / 2, abs=1e-12)


def test_one_generator_passed_down_and_fixed_seeds() -> None:
    m = np.random.default_rng(9).uniform(0, 1, (5, 3))
    assert aggregate_estimates(m, rng=1) == aggregate_estimates(m, rng=1)
    assert aggregate_estimates(m, rng=1) != aggregate_estimates(m, rng=2)
    # a generator passed down is consumed in turn: the same as drawing from it explicitly
    g = np.random.default_rng(1)
    first = bootstrap_runs(m, aggregate_iqm, g)
    second = bootstrap_runs(m, aggregate_mean, g)
    out = aggregate_estimates(m, rng=np.random.default_rng(1))
    assert out["iqm"] == first and out["mean"] == second


def test_single_run_has_no_run_level_interval() -> None:
    m = np.array([[0.3, 0.8]])
    for est in aggregate_estimates(m).values():
        assert est.over == NO_INTERVAL and math.isnan(est.low) and not est.has_interval
    assert aggregate_estimates(m)["mean"].value == pytest.approx(0.55)
    poi = probability_of_improvement_runs(np.array([[1.0]]), np.array([[0.0]]))
    assert poi.value == 1.0 and not poi.has_interval
    # one method with one run is fixed in every resample; the other's runs give the interval
    poi = probability_of_improvement_runs([np.array([1.0, 1.0, 0.07])], [np.array([0.5])], 0)
    assert poi.value == pytest.approx(2 / 3) and (poi.low, poi.high) == (0.0, 1.0)


def test_invalid_scores_name_the_field() -> None:
    for bad in (np.zeros((2, 2, 2)), np.array([[np.nan, 1.0]]), [np.array([])], []):
        with pytest.raises(ValueError, match="scores"):
            task_columns(bad)
    with pytest.raises(ValueError, match="tasks"):
        probability_of_improvement_runs(np.zeros((2, 2)), np.zeros((2, 3)))


# --- Pooled-episode statistics over runs, and one run's episodes --------------------------------


def test_pooled_statistic_over_runs_exact_case() -> None:
    """Runs of constant values 1, 2, 3 (10 episodes each): a resample of three copies of one run
    has probability 1/27 > 2.5%, so the interval is [1, 3], while the episode noise is zero."""
    runs = [np.full(10, v) for v in (1.0, 2.0, 3.0)]
    est = pooled_statistic_over_runs(runs, iqm, rng=0)
    assert est.value == 2.0 and (est.low, est.high) == (1.0, 3.0) and est.over == OVER_RUNS
    same = pooled_statistic_over_runs([np.arange(10.0)] * 3, iqm, rng=0)
    assert same.low == same.value == same.high


def test_pooled_statistic_over_runs_is_the_hand_cluster_bootstrap() -> None:
    rng = np.random.default_rng(10)
    runs = [rng.normal(m, 1.0, n) for m, n in ((0.0, 30), (1.0, 12), (3.0, 25), (0.5, 40))]
    est = pooled_statistic_over_runs(runs, iqm, rng=12, n_resamples=2000)
    g = np.random.default_rng(12)
    idx = g.integers(0, 4, (2000, 4))
    values = [float(iqm(np.concatenate([runs[i] for i in row]))) for row in idx]
    lo, hi = np.percentile(values, [2.5, 97.5])
    assert est.value == pytest.approx(float(iqm(np.concatenate(runs))))
    assert (est.low, est.high) == pytest.approx((lo, hi), abs=1e-12)
    # runs without values are left out
    with_empty = pooled_statistic_over_runs([*runs, np.empty(0)], iqm, rng=12, n_resamples=2000)
    assert with_empty == est


def test_episode_bootstrap_is_scipy_over_the_episodes() -> None:
    x = np.random.default_rng(13).exponential(1.0, 80)
    est = episode_bootstrap(x, iqm, rng=14, n_resamples=3000)
    ref = sps.bootstrap(
        (x,), iqm, n_resamples=3000, method="percentile", rng=np.random.default_rng(14)
    )
    assert est.over == OVER_EPISODES
    assert (est.low, est.high) == pytest.approx(
        (ref.confidence_interval.low, ref.confidence_interval.high), abs=1e-12
    )
    assert not episode_bootstrap(np.array([2.0]), iqm).has_interval


def test_bootstrap_percentiles_are_those_of_the_exact_distribution() -> None:
    """The Monte Carlo percentiles approach the quantiles of the exact bootstrap distribution
    (all 4^4 equally likely resamples of four runs; inverse CDF)."""
    scores = np.array([0.0, 0.1, 0.5, 1.0])
    means = np.sort([np.mean(c) for c in itertools.product(scores, repeat=4)])
    cdf = np.arange(1, len(means) + 1) / len(means)
    lo, hi = means[np.searchsorted(cdf, 0.025)], means[np.searchsorted(cdf, 0.975)]
    est = bootstrap_runs([scores], aggregate_mean, rng=15, n_resamples=20_000)
    # neighbouring atoms lie 0.025 apart
    assert est.low == pytest.approx(lo, abs=0.03) and est.high == pytest.approx(hi, abs=0.03)
    assert 0.0 < est.low < est.value < est.high < 1.0
