"""Scene-level intervals (issue 27): the two-level bootstrap over training seeds and scenes, the
scene bootstrap of a scripted planner, differences paired by scene, and the figures over cells.

Oracles: explicit expansion of the weighted resamples, scipy's trim_mean, hand-counted wins, and
fixed matrices where the right interval is known in shape (zero width, or wide from scenes)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as sps

from auvbench.experiments.stats import (
    NO_INTERVAL,
    OVER_CELLS,
    OVER_SCENES,
    OVER_SEEDS,
    OVER_SEEDS_SCENES,
    Estimate,
    compare_over_cells,
    difference_bootstrap,
    iqm_over_cells,
    paired_difference,
    resample_counts,
    resampled_iqm,
    resampled_mean,
    scene_bootstrap,
    scene_matrix,
    two_level_bootstrap,
    win_tie_loss,
)
from auvbench.experiments.suites.scoring import wilson_floor


def _expanded(m: np.ndarray, seeds: np.ndarray, scenes: np.ndarray) -> list[np.ndarray]:
    """Each resample's drawn entries, written out: entry [r, s] repeated seeds[r] * scenes[s]
    times (NaN left out)."""
    out = []
    for a, b in zip(seeds, scenes, strict=True):
        vals = [m[r, s] for r in range(m.shape[0]) for s in range(m.shape[1])
                for _ in range(int(a[r] * b[s])) if np.isfinite(m[r, s])]  # fmt: skip
        out.append(np.array(vals))
    return out


def test_resample_counts_draw_n_units_per_resample() -> None:
    c = resample_counts(7, 0, 500)
    assert c.shape == (500, 7) and (c.sum(1) == 7).all() and (c >= 0).all()
    assert (resample_counts(1, 0, 5) == 1).all()
    assert np.array_equal(resample_counts(7, 3, 50), resample_counts(7, 3, 50))
    with pytest.raises(ValueError, match="at least one unit"):
        resample_counts(0)


def test_weighted_mean_and_iqm_equal_the_expanded_resamples() -> None:
    rng = np.random.default_rng(1)
    m = rng.uniform(0, 1, (3, 6))
    m[1, 2] = np.nan  # a run without a finite value on one scene (e.g. no success)
    seeds, scenes = resample_counts(3, rng, 40), resample_counts(6, rng, 40)
    means, iqms = resampled_mean(m, seeds, scenes), resampled_iqm(m, seeds, scenes)
    for k, vals in enumerate(_expanded(m, seeds, scenes)):
        if not len(vals):
            assert math.isnan(means[k]) and math.isnan(iqms[k])
            continue
        assert means[k] == pytest.approx(vals.mean(), rel=1e-12)
        assert iqms[k] == pytest.approx(sps.trim_mean(vals, 0.25), rel=1e-9)


def test_scene_disagreement_widens_the_interval() -> None:
    # three seeds that agree on every scene: half the 10 scenes solved by all, half by none.
    # Over the seeds alone nothing differs (zero width); the two-level bootstrap sees the scenes.
    agree = np.tile([1.0, 0.0] * 5, (3, 1))
    est = two_level_bootstrap(agree, rng=0)
    assert est.over == OVER_SEEDS_SCENES and est.value == 0.5
    assert est.low < 0.3 and est.high > 0.7
    seeds_only = two_level_bootstrap(agree.mean(1, keepdims=True), rng=0)  # per-seed rates
    assert seeds_only.over == OVER_SEEDS and seeds_only.low == seeds_only.high == 0.5
    # a constant matrix: nothing differs at either level
    flat = two_level_bootstrap(np.full((3, 10), 0.5), rng=0)
    assert flat.low == flat.high == 0.5
    # scenes that agree and seeds that do not (two solve every scene, one none): the width then
    # comes from the seeds
    split = np.array([[1.0] * 10, [1.0] * 10, [0.0] * 10])
    by_seeds = two_level_bootstrap(split, rng=0)
    assert by_seeds.low <= 1 / 3 and by_seeds.high == 1.0


def test_same_seed_same_interval_and_labels_by_level() -> None:
    m = np.random.default_rng(2).integers(0, 2, (4, 12)).astype(float)
    assert two_level_bootstrap(m, rng=5) == two_level_bootstrap(m, rng=5)
    one = scene_bootstrap(m[0], rng=5)
    assert one.over == OVER_SCENES and one.value == m[0].mean()
    assert two_level_bootstrap(np.ones((1, 1)), rng=0).over == NO_INTERVAL


def test_scene_matrix_averages_the_repeats_of_a_scene() -> None:
    runs = {
        1: [{"seed": 10, "success": 1}, {"seed": 11, "success": 0}, {"seed": 10, "success": 0}],
        0: [{"seed": 11, "success": 1}, {"seed": 10, "success": 1}],
    }
    m, scenes = scene_matrix(runs, "success")
    assert scenes == [10, 11]
    assert np.array_equal(m, [[1.0, 1.0], [0.5, 0.0]])  # rows in run-seed order
    runs[0].append({"seed": 12, "success": 1})
    with pytest.raises(ValueError, match="played scenes"):
        scene_matrix(runs, "success")


def test_pairing_by_scene_removes_the_shared_scene_spread() -> None:
    # two planners on 20 scenes: B solves what A solves, and one scene more. Paired by scene the
    # difference is -1/20 on every resample that draws that scene; unpaired, the scenes' spread
    # swamps it.
    a = np.array([[1.0] * 10 + [0.0] * 10])
    b = a.copy()
    b[0, 10] = 1.0
    paired = paired_difference(b, a, rng=0)
    unpaired = difference_bootstrap(b, a, rng=0, same_scenes=False)
    assert paired.value == unpaired.value == pytest.approx(0.05)
    assert paired.low >= 0.0 and paired.high <= 0.25
    assert unpaired.low < -0.2 and unpaired.high > 0.3
    with pytest.raises(ValueError, match="paired scenes"):
        paired_difference(a, np.ones((1, 5)))


def test_wins_ties_losses_and_the_mean_over_cells() -> None:
    diffs = [Estimate(0.3, 0.1, 0.5, OVER_SCENES), Estimate(-0.2, -0.4, -0.05, OVER_SCENES),
             Estimate(0.1, -0.1, 0.3, OVER_SCENES), Estimate(0.0)]  # fmt: skip
    assert win_tie_loss(diffs) == (1, 2, 1)  # no interval: a tie
    res = compare_over_cells(diffs, rng=0)
    assert (res.wins, res.ties, res.losses) == (1, 2, 1)
    assert res.mean.value == pytest.approx(0.05) and res.mean.over == OVER_CELLS
    assert res.mean.low < 0.05 < res.mean.high
    iqm = iqm_over_cells([0.0, 0.1, 0.2, 0.9, 1.0, 1.0, 1.0, 1.0], rng=0)
    assert iqm.value == pytest.approx(sps.trim_mean([0.0, 0.1, 0.2, 0.9, 1, 1, 1, 1], 0.25))
    assert iqm.over == OVER_CELLS


def test_a_rate_at_the_bound_gets_the_wilson_interval_of_its_scenes() -> None:
    # 10 scenes all solved by 3 seeds: the bootstrap says [100, 100]; 10 scenes bound it only to
    # Wilson's >= 72.2%
    m = np.ones((3, 10))
    rate = two_level_bootstrap(m, rng=0)
    assert rate.low == rate.high == 1.0
    floored = wilson_floor(rate, {"n_scenes": 10})
    assert floored.low == pytest.approx(0.7225, abs=1e-3) and floored.high == 1.0
    inside = Estimate(0.5, 0.3, 0.7, OVER_SEEDS_SCENES)
    assert wilson_floor(inside, {"n_scenes": 10}) == inside
