"""The reward function against values computed by hand, each weight read by its name, and the
two backends in agreement."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from auvbench import jit
from auvbench.envs.reward import REWARD_TERMS, WEIGHTS_DTYPE, reward_weights, step_reward
from auvbench.envs.tasks import RewardWeights

#: Which term each weight enters.
TERM_OF = {"progress": "progress", "progress_log": "progress", "progress_log_eps": "progress",
           "success": "success", "collision": "collision", "clearance": "clearance",
           "clearance_distance": "clearance", "time": "time"}  # fmt: skip

# four slots: approaching in open water; at 0.25 m clearance; reaching the goal after 40% of
# the step; colliding while moving away
D_PREV = np.array([2.0, 1.0, 0.3, 0.5])
D = np.array([1.5, 1.2, 0.01, 0.6])
CLEARANCE = np.array([3.0, 0.25, 1.0, 0.0])
SUCCESS = np.array([False, False, True, False])
COLLISION = np.array([False, False, False, True])
FRAC = np.array([1.0, 1.0, 0.4, 0.7])
DT = 0.1


def _reward(weights: RewardWeights) -> tuple[np.ndarray, np.ndarray]:
    terms = np.full((5, 4), np.nan)
    reward = step_reward(
        reward_weights(weights), D_PREV, D, CLEARANCE, SUCCESS, COLLISION, FRAC, DT, terms
    )
    return reward, terms


def test_default_reward_by_hand() -> None:
    reward, terms = _reward(RewardWeights())
    log_gain = [math.log(p + 0.05) - math.log(d + 0.05) for p, d in zip(D_PREV, D, strict=True)]
    expected = {
        "progress": [0.5 + log_gain[0], -0.2 + log_gain[1], 0.29 + log_gain[2],
                     -0.1 + log_gain[3]],
        "success": [0.0, 0.0, 50.0, 0.0],
        "collision": [0.0, 0.0, 0.0, -50.0],
        "clearance": [0.0, -0.05, 0.0, -0.1],  # -0.1 * (1 - c / 0.5), c = 0.25 and 0
        "time": [-0.01, -0.01, -0.004, -0.007],  # -0.1 per s of frac * dt
    }  # fmt: skip
    for k, name in enumerate(REWARD_TERMS):
        assert terms[k] == pytest.approx(expected[name], rel=1e-12, abs=1e-15), name
    assert reward == pytest.approx(np.sum([expected[t] for t in REWARD_TERMS], axis=0), rel=1e-12)
    # the reward is the terms' sum, in the order of REWARD_TERMS, to the bit
    assert np.array_equal(reward, (((terms[0] + terms[1]) + terms[2]) + terms[3]) + terms[4])


@pytest.mark.parametrize("name", list(TERM_OF))
def test_each_weight_is_read_by_its_name(name: str) -> None:
    base = RewardWeights()
    _, before = _reward(base)
    value = getattr(base, name)
    _, after = _reward(dataclasses.replace(base, **{name: value * 1.5 + 0.1}))
    changed = {t for k, t in enumerate(REWARD_TERMS) if not np.array_equal(before[k], after[k])}
    assert changed == {TERM_OF[name]}


def test_weights_record_has_every_reward_weight() -> None:
    assert WEIGHTS_DTYPE.names == tuple(f.name for f in dataclasses.fields(RewardWeights))
    assert set(TERM_OF) == set(WEIGHTS_DTYPE.names)
    row = reward_weights(RewardWeights(time=-2.0))
    assert row.shape == (1,) and row[0]["time"] == -2.0 and row[0]["success"] == 50.0


def test_numba_and_numpy_agree() -> None:
    with jit.use_backend("numba"):
        r1, t1 = _reward(RewardWeights())
    with jit.use_backend("numpy"):
        r2, t2 = _reward(RewardWeights())
    # the same operations; only numpy's SIMD log may differ from libm's in the last bit
    assert np.allclose(t1, t2, rtol=1e-14, atol=0) and np.allclose(r1, r2, rtol=1e-14, atol=0)
    assert np.array_equal(t1[1:], t2[1:])
