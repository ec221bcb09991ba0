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

**Scene-level intervals** (the suite tables; the second half of this module). A learned agent
varies across training seeds *and* across scenes, and every seed of a cell plays the same scenes,
so a cell is a ``(n_runs, n_scenes)`` matrix (:func:`scene_matrix`: one entry per run and scene,
repeats of one scene averaged into it, so the scene is the resampling unit and its repeats are
never resampled on their own). Each function says which level it resamples:

- :func:`two_level_bootstrap`: seeds with replacement and, independently, scenes with
  replacement (one scene draw for every seed); the statistic is over the drawn cells
  (``over="seeds*scenes"``); with one run (a scripted planner) it is :func:`scene_bootstrap`
  (``over="scenes"``);
- :func:`paired_difference`: two methods on one cell, both resampled with the *same* scene draw
  (paired by scene), each method's seeds on their own; :func:`difference_bootstrap` also pairs
  seeds (the same runs on other scenes: a train/test gap) or unpairs scenes;
- :func:`cells_bootstrap`, :func:`iqm_over_cells`, :func:`compare_over_cells`: across cells,
  resampling the cells (``over="cells"``) with each cell's point estimate as its value (the
  within-cell uncertainty is in the cell values' spread, so it is not drawn again).

All draw from a generator passed down (or a seed; never the global one): fixed seeds give the
same intervals. The percentile interval is NumPy's linear-interpolated quantile of the
replicates (the percentile method of ``scipy.stats.bootstrap``)::

    m, scenes = scene_matrix(cell.runs, "success")        # (n_runs, n_scenes) of 0/1
    two_level_bootstrap(m, rng)                            # Estimate(..., over="seeds*scenes")
    paired_difference(m_ppo, m_mpf, rng)                   # mean success difference, per cell
    compare_over_cells([...one paired_difference per cell...], rng)  # wins, ties, losses, mean
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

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
#: Interval over training seeds and scenes: the two-level bootstrap of several runs.
OVER_SEEDS_SCENES = "seeds*scenes"
#: Interval over scenes: the bootstrap of one run's scenes (a scripted planner).
OVER_SCENES = "scenes"
#: Interval over training seeds only: several runs of one scene.
OVER_SEEDS = "seeds"
#: Interval over cells: a bootstrap of per-cell point estimates.
OVER_CELLS = "cells"

RandomLike = np.random.Generator | int | None
#: Scores of one method: a ``(n_runs, n_tasks)`` matrix, or one 1-D array of run scores per task
#: (tasks may then have different numbers of runs).
Scores = np.ndarray | Sequence[np.ndarray]


@dataclass(frozen=True)
class Estimate:
    """A point estimate and its 95% interval.

    ``over`` says what the interval resamples: :data:`OVER_RUNS`, :data:`OVER_EPISODES`,
    :data:`OVER_SEEDS_SCENES`, :data:`OVER_SCENES`, :data:`OVER_SEEDS`, :data:`OVER_CELLS`, or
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


def wilson_interval(
    successes: float, n: int, confidence: float = CONFIDENCE
) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (episodes of one run: scene sampling).

    :param successes: number of successes (a sum of per-scene rates may be fractional).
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


# --- Scene-level intervals: seeds x scenes, paired by scene, across cells ------------------------

#: A statistic of a ``(n_runs, n_scenes)`` matrix under bootstrap weights: ``f(matrix,
#: seed_counts (B, n_runs), scene_counts (B, n_scenes)) -> (B,)``, an entry counting
#: ``seed_counts[b, r] * scene_counts[b, s]`` times in resample ``b``.
WeightedStatistic = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def scene_matrix(
    runs: Mapping[int, Sequence[Mapping[str, Any]]],
    value: str | Callable[[Mapping[str, Any]], float] = "success",
    scene_key: str = "seed",
) -> tuple[np.ndarray, list[int]]:
    """One cell's ``(n_runs, n_scenes)`` matrix from its episode rows (``tables.Cell.runs``: run
    seed -> rows), and its scene seeds.

    Rows are the runs in seed order, columns the scenes (``scene_key``) in seed order. Entry
    ``[r, s]`` is the mean of ``value`` over run ``r``'s episodes of scene ``s`` (NaN values left
    out; NaN where none is finite): the repeats of one scene form one entry, so a bootstrap over
    the columns resamples the scene, never its repeats on their own.

    :param value: a column name, or ``f(row) -> float`` (e.g. a time where the episode succeeded
        and NaN elsewhere).
    :raises ValueError: no runs or scenes, or runs that did not play the same scenes (named).
    """
    get = (lambda e: float(e[value])) if isinstance(value, str) else value
    per_run: dict[int, dict[int, list[float]]] = {}
    for seed in sorted(runs):
        by_scene = per_run.setdefault(seed, {})
        for e in runs[seed]:
            by_scene.setdefault(int(e[scene_key]), []).append(get(e))
    scenes = sorted(next(iter(per_run.values()), {}))
    if not scenes:
        raise ValueError("scene_matrix: no runs or no scenes")
    for seed, by_scene in per_run.items():
        if sorted(by_scene) != scenes:
            raise ValueError(
                f"scene_matrix: run {seed} played scenes {sorted(by_scene)}, run "
                f"{min(per_run)} played {scenes}"
            )
    m = np.full((len(per_run), len(scenes)), np.nan)
    for i, by_scene in enumerate(per_run.values()):
        for j, scene in enumerate(scenes):
            v = [x for x in by_scene[scene] if math.isfinite(x)]
            if v:
                m[i, j] = math.fsum(v) / len(v)
    return m, scenes


def resample_counts(n: int, rng: RandomLike = None, n_resamples: int = N_RESAMPLES) -> np.ndarray:
    """How often each of ``n`` units (seeds, scenes or cells) is drawn in each bootstrap resample
    of ``n`` draws with replacement: a ``(n_resamples, n)`` integer array whose rows sum to ``n``.
    A single unit is drawn every time (the generator is then not used)."""
    if n < 1:
        raise ValueError(f"resample_counts: n = {n}, expected at least one unit")
    if n == 1:
        return np.ones((n_resamples, 1), dtype=np.int64)
    idx = _generator(rng).integers(0, n, size=(n_resamples, n))
    flat = (idx + n * np.arange(n_resamples)[:, None]).reshape(-1)
    return np.bincount(flat, minlength=n_resamples * n).reshape(n_resamples, n)


def resampled_mean(
    matrix: np.ndarray, seed_counts: np.ndarray, scene_counts: np.ndarray
) -> np.ndarray:
    """The mean over the drawn cells of ``matrix``, one per resample: run ``r`` drawn ``a`` times
    and scene ``s`` drawn ``b`` times count entry ``[r, s]`` ``a b`` times. NaN entries are left
    out (NaN where no finite entry is drawn)."""
    m = np.asarray(matrix, dtype=float)
    finite = np.isfinite(m)
    seeds, scenes = np.asarray(seed_counts, float), np.asarray(scene_counts, float)
    total = ((seeds @ np.where(finite, m, 0.0)) * scenes).sum(-1)
    count = ((seeds @ finite.astype(float)) * scenes).sum(-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.where(count > 0, count, 1.0), np.nan)


def resampled_iqm(
    matrix: np.ndarray, seed_counts: np.ndarray, scene_counts: np.ndarray
) -> np.ndarray:
    """The IQM of the drawn cells of ``matrix``, one per resample: ``trim_mean(.., 0.25)`` of the
    multiset in which entry ``[r, s]`` counts ``seed_counts[b, r] * scene_counts[b, s]`` times
    (NaN entries left out; NaN where none is drawn), from the weights without expanding them."""
    m = np.asarray(matrix, dtype=float)
    rows, cols = np.nonzero(np.isfinite(m))
    order = np.argsort(m[rows, cols], kind="stable")
    rows, cols = rows[order], cols[order]
    values = m[rows, cols]
    # float32 holds the counts exactly (products of two counts, far below 2**24) at half the cost
    w = np.asarray(seed_counts, np.float32)[:, rows] * np.asarray(scene_counts, np.float32)[:, cols]
    n = w.sum(-1, dtype=np.float64)
    cut = np.floor(0.25 * n)  # scipy's int(0.25 * n) from each end
    upper = np.cumsum(w, axis=-1)
    lower = upper - w  # each entry's copies span the sorted positions [lower, upper)
    np.maximum(lower, cut[:, None].astype(np.float32), out=lower)
    np.minimum(upper, (n - cut)[:, None].astype(np.float32), out=upper)
    upper -= lower
    np.maximum(upper, 0.0, out=upper)  # the copies inside [cut, n - cut)
    with np.errstate(invalid="ignore", divide="ignore"):
        return (upper @ values) / (n - 2 * cut)


def percentile_interval(
    replicates: np.ndarray, confidence: float = CONFIDENCE
) -> tuple[float, float]:
    """The percentile interval of bootstrap replicates (linear-interpolated quantiles). NaN
    replicates (resamples where the statistic has no value, e.g. no successful episode drawn) are
    left out; NaN bounds when none is left."""
    r = np.asarray(replicates, dtype=float)
    r = r[np.isfinite(r)]
    if not len(r):
        return (math.nan, math.nan)
    low, high = np.quantile(r, [(1 - confidence) / 2, (1 + confidence) / 2])
    return (float(low), float(high))


def interval_over(n_runs: int, n_scenes: int) -> str:
    """What a bootstrap of a ``(n_runs, n_scenes)`` matrix resamples: :data:`OVER_SEEDS_SCENES`,
    :data:`OVER_SCENES` (one run), :data:`OVER_SEEDS` (one scene) or :data:`NO_INTERVAL`."""
    if n_runs >= 2:
        return OVER_SEEDS_SCENES if n_scenes >= 2 else OVER_SEEDS
    return OVER_SCENES if n_scenes >= 2 else NO_INTERVAL


def _matrix(matrix: np.ndarray, name: str = "matrix") -> np.ndarray:
    m = np.asarray(matrix, dtype=float)
    if m.ndim != 2 or m.size == 0:
        raise ValueError(f"{name}: expected a non-empty (n_runs, n_scenes) matrix, got {m.shape}")
    return m


def point_value(matrix: np.ndarray, statistic: WeightedStatistic = resampled_mean) -> float:
    """``statistic`` of the matrix itself (every run and scene once): the point estimate."""
    m = _matrix(matrix)
    return float(statistic(m, np.ones((1, m.shape[0])), np.ones((1, m.shape[1])))[0])


def estimate_from_replicates(
    point: float, replicates: np.ndarray, over: str, confidence: float = CONFIDENCE
) -> Estimate:
    """An :class:`Estimate` from a point value and its bootstrap replicates (percentile
    interval), labelled with what the replicates resampled; no interval for ``over="none"``."""
    if over == NO_INTERVAL or math.isnan(point):
        return Estimate(point)
    low, high = percentile_interval(replicates, confidence)
    return Estimate(point, low, high, over) if not math.isnan(low) else Estimate(point)


def bootstrap_matrix(
    matrix: np.ndarray,
    seed_counts: np.ndarray,
    scene_counts: np.ndarray,
    statistic: WeightedStatistic = resampled_mean,
    confidence: float = CONFIDENCE,
) -> tuple[Estimate, np.ndarray]:
    """The two-level bootstrap of :func:`two_level_bootstrap` on given draws (resamples **seeds**
    as ``seed_counts`` and **scenes** as ``scene_counts`` say; a table shares one scene draw among
    the methods of a cell so that their replicates pair by scene).

    :return: the estimate (no interval with fewer than two finite entries) and the replicates.
    """
    m = _matrix(matrix)
    reps = statistic(m, seed_counts, scene_counts)
    over = interval_over(*m.shape) if np.isfinite(m).sum() >= 2 else NO_INTERVAL
    return estimate_from_replicates(point_value(m, statistic), reps, over, confidence), reps


def two_level_bootstrap(
    matrix: np.ndarray,
    rng: RandomLike = None,
    statistic: WeightedStatistic = resampled_mean,
    n_resamples: int = N_RESAMPLES,
    confidence: float = CONFIDENCE,
) -> Estimate:
    """A method's score on one cell with the two-level bootstrap: resamples **training seeds and
    scenes**.

    Each resample draws ``n_runs`` seeds with replacement and, independently, ``n_scenes`` scenes
    with replacement, the same scene draw for every drawn seed (every seed plays the same
    scenes), and takes ``statistic`` over the drawn cells (seed, scene); the interval is the
    percentile one. So seed-to-seed and scene-to-scene spread both show: seeds that agree on
    scenes that disagree still give a wide interval. A constant matrix gives a zero-width one
    (nothing to resample differs).

    :param matrix: ``(n_runs, n_scenes)`` from :func:`scene_matrix`; one run (a scripted planner)
        resamples scenes only (:func:`scene_bootstrap`), one scene seeds only.
    :param rng: generator (or seed) of the draws: scenes first, then seeds.
    :param statistic: :func:`resampled_mean` (a rate) or :func:`resampled_iqm`.
    :return: labelled ``over="seeds*scenes"`` (``"scenes"``, ``"seeds"`` or ``"none"`` where a
        level has one unit).
    """
    m = _matrix(matrix)
    rng = _generator(rng)
    scenes = resample_counts(m.shape[1], rng, n_resamples)
    seeds = resample_counts(m.shape[0], rng, n_resamples)
    return bootstrap_matrix(m, seeds, scenes, statistic, confidence)[0]


def scene_bootstrap(
    values: np.ndarray,
    rng: RandomLike = None,
    statistic: WeightedStatistic = resampled_mean,
    n_resamples: int = N_RESAMPLES,
    confidence: float = CONFIDENCE,
) -> Estimate:
    """One run's per-scene values (a scripted planner: one run) with a bootstrap that resamples
    **scenes** with replacement (``over="scenes"``): :func:`two_level_bootstrap` of the
    ``1 x n_scenes`` matrix, whose seed level has nothing to draw."""
    row = np.asarray(values, dtype=float).reshape(1, -1)
    return two_level_bootstrap(row, rng, statistic, n_resamples, confidence)


def difference_bootstrap(
    a: np.ndarray,
    b: np.ndarray,
    rng: RandomLike = None,
    statistic: WeightedStatistic = resampled_mean,
    same_scenes: bool = True,
    same_seeds: bool = False,
    n_resamples: int = N_RESAMPLES,
    confidence: float = CONFIDENCE,
) -> Estimate:
    """``statistic(a) - statistic(b)`` with a two-level bootstrap of both: resamples **scenes and
    seeds**, pairing each level where told.

    :param a: ``(n_runs, n_scenes)`` of method A; ``b`` of method B.
    :param same_scenes: one scene draw for both (paired by scene: the columns of ``a`` and ``b``
        are the same scenes in the same order), else a draw each.
    :param same_seeds: one seed draw for both (the rows are the same runs in the same order, e.g.
        one agent's seeds on its train and its test scenes), else each method's own runs drawn
        on their own (two methods' training seeds are independent).
    :return: labelled by the levels drawn (``"seeds*scenes"``, ``"scenes"``, ...).
    """
    a, b = _matrix(a, "a"), _matrix(b, "b")
    if same_scenes and a.shape[1] != b.shape[1]:
        raise ValueError(f"difference_bootstrap: {a.shape[1]} vs {b.shape[1]} paired scenes")
    if same_seeds and a.shape[0] != b.shape[0]:
        raise ValueError(f"difference_bootstrap: {a.shape[0]} vs {b.shape[0]} paired seeds")
    rng = _generator(rng)
    scenes_a = resample_counts(a.shape[1], rng, n_resamples)
    scenes_b = scenes_a if same_scenes else resample_counts(b.shape[1], rng, n_resamples)
    seeds_a = resample_counts(a.shape[0], rng, n_resamples)
    seeds_b = seeds_a if same_seeds else resample_counts(b.shape[0], rng, n_resamples)
    reps = statistic(a, seeds_a, scenes_a) - statistic(b, seeds_b, scenes_b)
    point = point_value(a, statistic) - point_value(b, statistic)
    over = interval_over(max(a.shape[0], b.shape[0]), max(a.shape[1], b.shape[1]))
    return estimate_from_replicates(point, reps, over, confidence)


def paired_difference(
    a: np.ndarray,
    b: np.ndarray,
    rng: RandomLike = None,
    n_resamples: int = N_RESAMPLES,
    confidence: float = CONFIDENCE,
) -> Estimate:
    """Mean score of method A minus method B on one cell, **paired by scene**: both resampled
    with the same scene draw, and each method's training seeds on their own (for agents; a
    scripted planner's one run stays). :func:`difference_bootstrap` with ``same_scenes=True``."""
    return difference_bootstrap(a, b, rng, resampled_mean, True, False, n_resamples, confidence)


def cells_bootstrap(
    values: Sequence[float] | np.ndarray,
    statistic: Callable[..., np.ndarray] = iqm,
    rng: RandomLike = None,
    n_resamples: int = N_RESAMPLES,
    confidence: float = CONFIDENCE,
) -> Estimate:
    """``statistic`` of per-cell values with a percentile bootstrap that resamples **cells** with
    replacement (``over="cells"``). Each cell enters with its point estimate: the within-cell
    uncertainty (seeds, scenes) already spreads the cell values, so it is not drawn again.

    :param statistic: ``f(x, axis=-1)``, e.g. :func:`iqm` or ``np.mean``.
    :return: no interval with fewer than two cells.
    """
    v = np.asarray(values, dtype=float).reshape(-1)
    if not len(v) or not np.isfinite(v).all():
        raise ValueError("cells_bootstrap: expected one finite value per cell")
    point = float(statistic(v, axis=-1))
    if len(v) < 2:
        return Estimate(point)
    idx = _generator(rng).integers(0, len(v), size=(n_resamples, len(v)))
    return estimate_from_replicates(point, statistic(v[idx], axis=-1), OVER_CELLS, confidence)


def iqm_over_cells(
    values: Sequence[float] | np.ndarray, rng: RandomLike = None, n_resamples: int = N_RESAMPLES
) -> Estimate:
    """The IQM over cells of per-cell scores (their point estimates), with a bootstrap that
    resamples **cells** (:func:`cells_bootstrap`)."""
    return cells_bootstrap(values, iqm, rng, n_resamples)


def win_tie_loss(differences: Sequence[Estimate]) -> tuple[int, int, int]:
    """Cells won, tied and lost by X against Y, from the per-cell paired differences X - Y (e.g.
    :func:`paired_difference`); resamples nothing itself. A **win** when the difference's
    interval lies above 0 (``low > 0``), a **loss** when it lies below (``high < 0``), a **tie**
    otherwise: the interval holds 0, or the cell has no interval (no evidence either way)."""
    wins = sum(d.has_interval and d.low > 0 for d in differences)
    losses = sum(d.has_interval and d.high < 0 for d in differences)
    return wins, len(differences) - wins - losses, losses


@dataclass(frozen=True)
class Comparison:
    """Method X against method Y over cells: :func:`win_tie_loss` counts and the mean per-cell
    difference X - Y with its interval over cells."""

    wins: int
    ties: int
    losses: int
    mean: Estimate


def compare_over_cells(
    differences: Sequence[Estimate], rng: RandomLike = None, n_resamples: int = N_RESAMPLES
) -> Comparison:
    """Wins, ties and losses of the per-cell paired differences (each one's interval resamples
    its cell's scenes and seeds), and their mean over cells with a bootstrap that resamples
    **cells** (each cell's point difference, :func:`cells_bootstrap`)."""
    mean = cells_bootstrap([d.value for d in differences], np.mean, rng, n_resamples)
    return Comparison(*win_tie_loss(differences), mean)
