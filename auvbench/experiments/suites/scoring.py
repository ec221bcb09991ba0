"""The statistics of one suite cell (task, method) at every goal radius, and the paired
differences between cells' rows: what the suite tables of :mod:`.results` print.

Every interval is a 95% percentile bootstrap of :mod:`auvbench.experiments.stats`' scene level:
an agent's cell resamples its training seeds and its scenes (the two-level bootstrap), a scripted
planner's its scenes (one run). One cell's draws are shared (:func:`summarise_cell`): every method
on a task uses the task's one scene draw, so two methods' replicates pair by scene; a method's
train and test rows of a cell use one seed draw, so the generalisation gap pairs by training seed.
"""

from __future__ import annotations

import math
from typing import Any

from auvbench.experiments.evaluate import RADIUS_COLUMNS
from auvbench.experiments.stats import (
    Estimate,
    bootstrap_matrix,
    estimate_from_replicates,
    interval_over,
    resample_counts,
    resampled_iqm,
    scene_matrix,
    wilson_interval,
)
from auvbench.experiments.tables import Cell, cell_generator, run_scores

#: Bootstrap resamples of every suite interval (as the earlier suite tables; vectorised, so the
#: 42-cell suite takes seconds).
SUITE_RESAMPLES = 2000
#: The suffix of a cell's train-scene task (the generalisation gap).
TRAIN_SUFFIX = "-train"
#: The suites' headline goal radius, m: every success figure of the suite tables, aggregates,
#: comparisons, profile, verdicts and README block is success within it (the episode column
#: ``success_25cm``: the swept path's first passage within 0.25 m of G before any collision; see
#: ``docs/paper-notes.md``, "Suite headline radius"). The paper's 0.02 m stands beside it.
HEADLINE_RADIUS = 0.25
#: The paper's goal radius, m, reported beside the headline.
PAPER_RADIUS = 0.02
#: ``radius -> episode column`` of every recorded radius (``success_2cm`` ... ``success_50cm``).
RADIUS_SUCCESS = {r: column for r, column, _ in RADIUS_COLUMNS}
#: The episode column of the headline.
HEADLINE = RADIUS_SUCCESS[HEADLINE_RADIUS]


def _time_ratio(e: dict[str, Any]) -> float:
    """An episode's time / ref where it succeeded (NaN otherwise: times of successes only)."""
    return float(e["time_ratio"]) if e["success"] else math.nan


def summarise_cell(cell: Cell, seed: int = 0, n_resamples: int = SUITE_RESAMPLES) -> dict[str, Any]:
    """Statistics of one suite cell (task, method), every interval the two-level bootstrap of its
    ``(n_runs, n_scenes)`` matrices (:func:`~auvbench.experiments.stats.bootstrap_matrix`):
    training seeds and scenes resampled (``"seeds*scenes"``), a scripted planner's one run its
    scenes only (``"scenes"``).

    The draws: the scenes from the task's generator (``cell_generator(seed, task, "scenes")``, the
    same for every method on the task: their replicates pair by scene), the seeds from the
    method's (``cell_generator(seed, cell, method, "runs <seeds>")``, the same for its train and
    test rows of one cell when they hold the same runs: the gap pairs by seed). Success is the
    mean over runs x scenes; where its interval reaches 0% or 100% it is widened to hold the
    Wilson interval of the scenes (:func:`wilson_floor`: 10 scenes all solved bound the rate only
    to at least 72%, where the bootstrap alone gives [100, 100]). time / ref (successful
    episodes) and min clear are IQMs of the drawn episodes.

    :return: counts, ``interval`` (what success resamples), the estimates, ``success_bootstrap``
        (success's interval before the floor), ``scenes`` (the scene seeds, in the matrices'
        column order), ``success_draws`` (success's replicates) and ``run_scores`` (each run's
        success rate).
    """
    success, scenes = scene_matrix(cell.runs, HEADLINE)
    n_runs, n_scenes = success.shape
    runs = ",".join(str(k) for k in sorted(cell.runs))
    base = cell.task.removesuffix(TRAIN_SUFFIX)
    scene_w = resample_counts(n_scenes, cell_generator(seed, cell.task, "scenes"), n_resamples)
    seed_w = resample_counts(n_runs, cell_generator(seed, base, cell.method, f"runs {runs}"),
                             n_resamples)  # fmt: skip
    rate, draws = bootstrap_matrix(success, seed_w, scene_w)
    eps = cell.episodes
    row = {
        "task": cell.task,
        "method": cell.method,
        "n_seeds": n_runs,
        "n_scenes": n_scenes,
        "n_episodes": len(eps),
        "interval": interval_over(n_runs, n_scenes),
        "success": rate,
        "radii": {},
        "radius_draws": {},
        "collision": sum(e["collision"] for e in eps) / len(eps),
        "time_ratio": bootstrap_matrix(
            scene_matrix(cell.runs, _time_ratio)[0], seed_w, scene_w, resampled_iqm
        )[0],
        "min_clearance": bootstrap_matrix(
            scene_matrix(cell.runs, "min_clearance")[0], seed_w, scene_w, resampled_iqm
        )[0],
        "scenes": scenes,
        "success_draws": draws,
        "run_scores": run_scores(cell),
    }
    row["success"], row["success_bootstrap"] = wilson_floor(rate, row), rate
    for radius, column in RADIUS_SUCCESS.items():  # the same draws: pairs with the headline's
        at, reps = (rate, draws) if column == HEADLINE else bootstrap_matrix(
            scene_matrix(cell.runs, column)[0], seed_w, scene_w
        )  # fmt: skip
        row["radii"][radius], row["radius_draws"][radius] = wilson_floor(at, row), reps
    return row


def _scene_wilson(row: dict[str, Any], rate: Estimate | None = None) -> tuple[float, float]:
    """The Wilson interval of a row's scenes: successes = the sum over scenes of the runs' mean
    success on each (``n_scenes`` trials), of ``rate`` (default: the row's success)."""
    value = (row["success"] if rate is None else rate).value
    return wilson_interval(value * row["n_scenes"], row["n_scenes"])


def _at_bound(rate: Estimate) -> bool:
    """Whether a rate's bootstrap interval reaches 0% or 100% (where resamples pile up)."""
    return rate.has_interval and (rate.low <= 0.0 or rate.high >= 1.0)


def wilson_floor(rate: Estimate, row: dict[str, Any]) -> Estimate:
    """A success rate's bootstrap interval that reaches 0% or 100%, widened to hold the Wilson
    interval of its scenes (an interval inside (0, 1) is left as it is).

    At the bounds a percentile bootstrap over n scenes sees only the rates its resamples show: 10
    scenes all solved give [100, 100], one success in 5 seeds x 10 scenes [0, 12]. The Wilson
    interval is what n scenes support there (10 solved bound the rate only to at least 72%).
    """
    if not _at_bound(rate) or row["n_scenes"] < 2:
        return rate
    lo, hi = _scene_wilson(row, rate)
    return Estimate(rate.value, min(rate.low, lo), max(rate.high, hi), rate.over)


def newcombe_floor(diff: Estimate, x: dict[str, Any], y: dict[str, Any]) -> Estimate:
    """A difference of two rows' success on different scenes (a train/test gap) where either
    rate's bootstrap reaches 0% or 100% (:func:`wilson_floor`), widened to hold Newcombe's hybrid
    score interval of their two Wilson intervals (Newcombe 1998, method 10): train at 100% of 20
    scenes and test at 100% of 10 give +0 [-16, +28], not [+0, +0]."""
    raw = (x["success_bootstrap"], y["success_bootstrap"])
    if (
        not diff.has_interval
        or min(x["n_scenes"], y["n_scenes"]) < 2
        or not any(map(_at_bound, raw))
    ):
        return diff
    (lx, ux), (ly, uy) = _scene_wilson(x), _scene_wilson(y)
    px, py = x["success"].value, y["success"].value
    low = diff.value - math.hypot(px - lx, uy - py)
    high = diff.value + math.hypot(ux - px, py - ly)
    return Estimate(diff.value, min(diff.low, low), max(diff.high, high), diff.over)


def success_difference(
    x: dict[str, Any], y: dict[str, Any], radius: float = HEADLINE_RADIUS
) -> Estimate:
    """Success within ``radius`` of one cell's row ``x`` minus row ``y`` (:func:`summarise_cell`),
    from their replicates: paired by scene on one task (the shared scene draw; each method's
    seeds on their own), or paired by seed across a cell's train and test tasks (the scenes
    drawn on their own).

    :raises ValueError: two rows of one task that played other scenes (nothing to pair).
    """
    if x["task"] == y["task"] and x["scenes"] != y["scenes"]:
        raise ValueError(f"{x['task']}: {x['method']} and {y['method']} played other scenes")
    over = interval_over(max(x["n_seeds"], y["n_seeds"]), max(x["n_scenes"], y["n_scenes"]))
    point = x["radii"][radius].value - y["radii"][radius].value
    reps = x["radius_draws"][radius] - y["radius_draws"][radius]
    return estimate_from_replicates(point, reps, over)
