"""Statistics of the tables, as rliable computes them (Agarwal et al., 2021, "Deep reinforcement
learning at the edge of the statistical precipice").

The unit of uncertainty is the **run**: one training seed of an agent, or one planner seed of a
scripted planner with random parts. A run's score on a task is its mean over the episodes of a
split; a method's scores form a ``(n_runs, n_tasks)`` matrix. Intervals are 95% percentile
bootstraps, **stratified by task**: each task's column of runs is resampled with replacement on
its own (rliable's ``StratifiedBootstrap`` without ``task_bootstrap``), never the episodes inside
one run, so seed-to-seed variance shows in every interval.

Formulas, and where they come from:

- the aggregates (:func:`aggregate_iqm`, :func:`aggregate_mean`, :func:`aggregate_optimality_gap`,
  :func:`probability_of_improvement`, :func:`score_distribution`) are rliable's
  ``metrics.aggregate_iqm`` / ``aggregate_mean`` / ``aggregate_optimality_gap`` /
  ``probability_of_improvement`` and ``library.run_score_deviation``, written over leading batch
  axes so one call scores every bootstrap resample (IQM is ``scipy.stats.trim_mean(.., 0.25)``;
  probability of improvement is the Mann-Whitney U statistic over ``n m``, ties counting half);
  ``tests/experiments/test_stats.py`` checks them against rliable value for value;
- the resampling and the percentile interval are ``scipy.stats.bootstrap`` (``method=
  "percentile"``, one sample per task column, unpaired): it draws each column's indices as
  rliable does (``n_runs`` draws with replacement per column and resample) and takes the same
  linearly interpolated percentiles as rliable's ``arch`` back end. rliable's own bootstrap is not
  called because it draws from NumPy's global generator (``np.random.choice``) whatever
  ``random_state`` it is given; here every bootstrap takes a generator (or a seed) passed down by
  the caller, so fixed seeds give the same intervals.

A column of one run is constant under resampling; it enters every resample as it is (exactly what
the bootstrap does with it). With no column of two or more runs there is no run-level interval:
:func:`bootstrap_runs` then returns NaN bounds (see :class:`Estimate`).

For a suite table (methods x tasks), with ``cells`` from ``tables.load_cells``::

    rng = np.random.default_rng(0)                       # one generator, passed down
    scores = {m: tables.score_columns(cells, m, tasks) for m in methods}
    aggregate_estimates(scores["ppo"], rng)              # {"iqm", "mean", "optimality_gap"}
    probability_of_improvement_runs(scores["ppo"], scores["mpf-vs"], rng)
    profile_figure.plot_performance_profiles(scores, out="profile.png", rng=rng)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

#: Bootstrap resamples per interval.
N_RESAMPLES = 5_000
#: Confidence level of every interval.
CONFIDENCE = 0.95

#: Interval over runs: stratified bootstrap of the runs (two or more runs).
OVER_RUNS = "runs"
#: Interval over the episodes of a single run (scene sampling only; not comparable to a run one).
OVER_EPISODES = "episodes"
#: No interval: one run of one episode (a deterministic cell), or nothing to resample.
NO_INTERVAL = "none"

RandomLike = np.random.Generator | int | None
#: Scores of one method: a ``(n_runs, n_tasks)`` matrix, or one 1-D array of run scores per task
#: (tasks may then have different numbers of runs).
Scores = np.ndarray | Sequence[np.ndarray]


@dataclass(frozen=True)
class Estimate:
    """A point estimate and its 95% interval.

    ``over`` says what the interval resamples: :data:`OVER_RUNS`, :data:`OVER_EPISODES`, or
    :data:`NO_INTERVAL` (then ``low`` and ``high`` are NaN).
    """

    value: float
    low: float = math.nan
    high: float = math.nan
    over: str = NO_INTERVAL

    @property
    def has_interval(self) -> bool:
        """Whether ``low``/``high`` hold an interval."""
        return self.over != NO_INTERVAL and not math.isnan(self.low)


def _generator(rng: RandomLike) -> np.random.Generator:
    """The caller's generator, or a new one from a seed (``None``: seed 0, never the global)."""
    return rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng or 0)


def task_columns(scores: Scores) -> list[np.ndarray]:
    """Run scores per task: the columns of a ``(n_runs, n_tasks)`` matrix, or the given arrays.

    :raises ValueError: an empty method, a task without runs, or a non-finite score.
    """
    if isinstance(scores, np.ndarray):
        if scores.ndim != 2:
            raise ValueError(
                f"scores: expected a (n_runs, n_tasks) matrix, got shape {scores.shape}"
            )
        cols = [np.asarray(scores[:, j], dtype=float) for j in range(scores.shape[1])]
    else:
        cols = [np.asarray(c, dtype=float).reshape(-1) for c in scores]
    if not cols or any(len(c) == 0 for c in cols):
        raise ValueError("scores: every task needs at least one run")
    if not all(np.isfinite(c).all() for c in cols):
        raise ValueError("scores: run scores must be finite")
    return cols


def _pooled(cols: Sequence[np.ndarray]) -> np.ndarray:
    """All run scores of all tasks along the last axis (batch axes kept)."""
    return np.concatenate([np.asarray(c, dtype=float) for c in cols], axis=-1)


# --- Aggregates (rliable.metrics), over leading batch axes ----------------------------------------


def aggregate_iqm(cols: Sequence[np.ndarray]) -> np.ndarray:
    """Interquartile mean over all runs x tasks: ``trim_mean(scores, 0.25)`` (rliable
    ``aggregate_iqm``). Each column may carry leading batch axes (``(..., n_runs)``)."""
    return stats.trim_mean(_pooled(cols), 0.25, axis=-1)


def aggregate_mean(cols: Sequence[np.ndarray]) -> np.ndarray:
    """Mean over tasks of each task's mean over runs (rliable ``aggregate_mean``)."""
    return np.mean([np.mean(c, axis=-1) for c in cols], axis=0)


def aggregate_optimality_gap(cols: Sequence[np.ndarray], gamma: float = 1.0) -> np.ndarray:
    """``gamma - mean(min(score, gamma))`` over all runs x tasks (rliable
    ``aggregate_optimality_gap``): how far the runs fall short of the target ``gamma``."""
    return gamma - np.mean(np.minimum(_pooled(cols), gamma), axis=-1)


def probability_of_improvement(
    x_cols: Sequence[np.ndarray], y_cols: Sequence[np.ndarray]
) -> np.ndarray:
    """P(X > Y) + P(X = Y) / 2 for a random run of each on the same task, averaged over tasks
    (rliable ``probability_of_improvement``: Mann-Whitney U / (n_x n_y) per task).

    "Improvement" means larger: pass negated scores for a lower-is-better metric.
    """
    if len(x_cols) != len(y_cols):
        raise ValueError(f"probability_of_improvement: {len(x_cols)} vs {len(y_cols)} tasks")
    per_task = []
    for x, y in zip(x_cols, y_cols, strict=True):
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        d = x[..., :, None] - y[..., None, :]
        per_task.append(np.mean((d > 0) + 0.5 * (d == 0), axis=(-2, -1)))
    return np.mean(per_task, axis=0)


def score_distribution(cols: Sequence[np.ndarray], taus: np.ndarray) -> np.ndarray:
    """Run-score distribution: the fraction of runs x tasks with score > tau, for each tau
    (rliable ``run_score_deviation``, the performance profile). Shape ``(len(taus), ...)``."""
    pooled = _pooled(cols)
    taus = np.asarray(taus, dtype=float).reshape((-1,) + (1,) * pooled.ndim)
    return np.mean(pooled[None] > taus, axis=-1)


# --- The bootstrap -------------------------------------------------------------------------------


def bootstrap(
    samples: Sequence[np.ndarray],
    statistic: Callable[[list[np.ndarray]], np.ndarray],
    rng: RandomLike = None,
    n_resamples: int = N_RESAMPLES,
    confidence: float = CONFIDENCE,
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Percentile bootstrap of ``statistic`` over independently resampled ``samples``.

    :param samples: 1-D arrays, each resampled with replacement on its own (the strata); a sample
        of one value is held as it is (resampling cannot change it).
    :param statistic: ``f(samples) -> array``; each sample it gets has a leading batch axis
        ``(..., n_i)``, and the result's last axis is that batch axis (any axes before it, e.g.
        one per threshold of a profile, are kept).
    :param rng: generator (or seed) of the resampling.
    :return: ``(estimate, low, high)``, or ``None`` when no sample has two values to resample.
    """
    samples = [np.asarray(s, dtype=float) for s in samples]
    estimate = np.asarray(statistic(samples), dtype=float)
    varying = [i for i, s in enumerate(samples) if len(s) >= 2]
    if not varying:
        return None

    def stat(*resampled: np.ndarray, axis: int = -1) -> np.ndarray:
        batch = resampled[0].shape[:-1]
        full = [np.broadcast_to(s, (*batch, len(s))) for s in samples]
        for i, r in zip(varying, resampled, strict=True):
            full[i] = r
        return statistic(full)

    res = stats.bootstrap(
        tuple(samples[i] for i in varying),
        stat,
        n_resamples=n_resamples,
        confidence_level=confidence,
        method="percentile",
        vectorized=True,
        paired=False,
        rng=_generator(rng),
    )
    low, high = res.confidence_interval
    return estimate, np.asarray(low, dtype=float), np.asarray(high, dtype=float)


def bootstrap_runs(
    scores: Scores,
    statistic: Callable[[list[np.ndarray]], np.ndarray],
    rng: RandomLike = None,
    n_resamples: int = N_RESAMPLES,
    confidence: float = CONFIDENCE,
) -> Estimate:
    """A scalar aggregate of run scores with its stratified-bootstrap interval over runs.

    :param scores: ``(n_runs, n_tasks)`` matrix or run scores per task (:func:`task_columns`).
    :param statistic: e.g. :func:`aggregate_iqm`, :func:`aggregate_mean`,
        :func:`aggregate_optimality_gap`.
    :param rng: generator (or seed) of the resampling.
    :return: the estimate; no interval (NaN bounds, ``over="none"``) when every task has one run.
    """
    cols = task_columns(scores)
    out = bootstrap(cols, statistic, rng, n_resamples, confidence)
    if out is None:
        return Estimate(float(statistic(cols)))
    est, lo, hi = out
    return Estimate(float(est), float(lo), float(hi), OVER_RUNS)


def aggregate_estimates(
    scores: Scores,
    rng: RandomLike = None,
    gamma: float = 1.0,
    n_resamples: int = N_RESAMPLES,
) -> dict[str, Estimate]:
    """IQM, mean and optimality gap of one method's run scores, each with its stratified-bootstrap
    interval over runs (rliable's three headline aggregates).

    :param scores: ``(n_runs, n_tasks)``: entry ``[r, t]`` is run ``r``'s mean score over the
        episodes of task ``t``'s split (e.g. its success rate, or a normalised score).
    :param rng: one generator passed down (the three intervals draw from it in turn) or a seed.
    :param gamma: the optimality-gap target (1 for success rates).
    :return: ``{"iqm": ..., "mean": ..., "optimality_gap": ...}``.
    """
    rng = _generator(rng)
    return {
        "iqm": bootstrap_runs(scores, aggregate_iqm, rng, n_resamples),
        "mean": bootstrap_runs(scores, aggregate_mean, rng, n_resamples),
        "optimality_gap": bootstrap_runs(
            scores, lambda c: aggregate_optimality_gap(c, gamma), rng, n_resamples
        ),
    }


def probability_of_improvement_runs(
    x: Scores,
    y: Scores,
    rng: RandomLike = None,
    n_resamples: int = N_RESAMPLES,
    confidence: float = CONFIDENCE,
) -> Estimate:
    """Probability that a run of method X beats a run of method Y on a task, averaged over tasks,
    with the interval of rliable's ``StratifiedIndependentBootstrap``: X's and Y's runs resampled
    independently within each task.

    :param x: X's run scores (:func:`task_columns`); ``y`` likewise, over the same tasks.
    :return: the estimate; no interval when both methods have one run per task.
    """
    xs, ys = task_columns(x), task_columns(y)
    if len(xs) != len(ys):
        raise ValueError(f"probability_of_improvement_runs: {len(xs)} vs {len(ys)} tasks")
    n = len(xs)
    out = bootstrap(
        [*xs, *ys],
        lambda c: probability_of_improvement(c[:n], c[n:]),
        rng,
        n_resamples,
        confidence,
    )
    if out is None:
        return Estimate(float(probability_of_improvement(xs, ys)))
    est, lo, hi = out
    return Estimate(float(est), float(lo), float(hi), OVER_RUNS)


@dataclass(frozen=True)
class Profile:
    """A performance profile: ``fraction[k]`` of runs x tasks scoring above ``taus[k]``, with
    pointwise 95% stratified-bootstrap bounds (NaN where the method has one run per task)."""

    taus: np.ndarray
    fraction: np.ndarray
    low: np.ndarray
    high: np.ndarray


def performance_profiles(
    score_dict: Mapping[str, Scores],
    taus: np.ndarray,
    rng: RandomLike = None,
    n_resamples: int = N_RESAMPLES,
) -> dict[str, Profile]:
    """Run-score distributions of several methods (rliable ``create_performance_profile`` with
    ``use_score_distribution=True``), each with pointwise intervals over runs.

    :param score_dict: method -> ``(n_runs, n_tasks)`` run scores.
    :param taus: thresholds.
    :param rng: one generator passed down (methods draw in the dict's order) or a seed.
    """
    rng = _generator(rng)
    taus = np.asarray(taus, dtype=float)
    out = {}
    for name, scores in score_dict.items():
        cols = task_columns(scores)
        res = bootstrap(cols, lambda c: score_distribution(c, taus), rng, n_resamples)
        if res is None:
            frac = score_distribution(cols, taus)
            out[name] = Profile(taus, frac, np.full_like(frac, np.nan), np.full_like(frac, np.nan))
        else:
            out[name] = Profile(taus, *res)
    return out


# --- Episode-level intervals of one run ----------------------------------------------------------


def wilson_interval(successes: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (episodes of one run: scene sampling).

    :param successes: number of successes.
    :param n: number of trials (> 0).
    :return: ``(low, high)``; NaN for ``n = 0``.
    """
    if n <= 0:
        return (math.nan, math.nan)
    z = stats.norm.ppf(0.5 + confidence / 2.0)
    p = successes / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


def iqm(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """Interquartile mean along ``axis``: the mean of the middle 50% (``trim_mean(x, 0.25)``)."""
    return stats.trim_mean(np.asarray(x, dtype=float), 0.25, axis=axis)


def pooled_statistic_over_runs(
    runs: Sequence[np.ndarray],
    statistic: Callable[[np.ndarray], float] = iqm,
    rng: RandomLike = None,
    n_resamples: int = N_RESAMPLES,
    confidence: float = CONFIDENCE,
) -> Estimate:
    """A statistic of the pooled episodes of several runs, with an interval over runs.

    For the tables' per-episode metrics (IQM of travel times, clearances): the point estimate is
    ``statistic`` of all episodes pooled, and each bootstrap resample draws whole runs with
    replacement (each run's episodes stay together) and pools theirs, so the interval shows the
    spread between runs, not the episode noise inside one. Runs without values (e.g. no
    successful episode for a time) are left out. With one run left the bound is the point.

    :param runs: the values of each run.
    :param statistic: ``f(values) -> float`` of a 1-D array.
    :return: the estimate, ``over="runs"``; no interval when no run has a value.
    """
    runs = [np.asarray(r, dtype=float) for r in runs if len(r)]
    if not runs:
        return Estimate(math.nan)
    estimate = float(statistic(np.concatenate(runs)))
    if len(runs) == 1:
        return Estimate(estimate, estimate, estimate, OVER_RUNS)
    n = len(runs)

    def stat(idx: np.ndarray) -> np.ndarray:
        # The statistic depends only on which runs a resample holds (a multiset): score each
        # distinct multiset once (at most C(2n-1, n) of them) and map the results back.
        flat = np.sort(idx.reshape(-1, n).astype(np.int64), axis=1)
        keys, inverse = np.unique(flat, axis=0, return_inverse=True)
        values = np.array([statistic(np.concatenate([runs[i] for i in k])) for k in keys])
        return values[inverse.reshape(-1)].reshape(idx.shape[:-1])

    res = bootstrap([np.arange(n, dtype=float)], lambda c: stat(c[0]), rng, n_resamples, confidence)
    assert res is not None  # n >= 2
    _, lo, hi = res
    return Estimate(estimate, float(lo), float(hi), OVER_RUNS)


def episode_bootstrap(
    values: np.ndarray,
    statistic: Callable[..., np.ndarray] = iqm,
    rng: RandomLike = None,
    n_resamples: int = N_RESAMPLES,
    confidence: float = CONFIDENCE,
) -> Estimate:
    """``statistic`` of one run's episodes with a percentile bootstrap over those episodes (scene
    sampling: for a single deterministic policy on i.i.d. scenes, labelled ``over="episodes"``).

    :param statistic: ``f(x, axis)``, e.g. :func:`iqm`.
    """
    values = np.asarray(values, dtype=float)
    if len(values) == 0:
        return Estimate(math.nan)
    out = bootstrap([values], lambda c: statistic(c[0], axis=-1), rng, n_resamples, confidence)
    if out is None:
        return Estimate(float(statistic(values, axis=-1)))
    est, lo, hi = out
    return Estimate(float(est), float(lo), float(hi), OVER_EPISODES)
