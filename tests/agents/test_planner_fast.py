"""The agent planner's direct deterministic path equals SB3's own ``predict``, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from auvbench.agents.planner import BLOCK_ROWS, AgentPlanner

AGENTS = {
    "ppo": "models/suites/GNRON/seed0",
    "sac": "models/suites/GNRON/algorithms/sac/seed0",
    "td3": "models/suites/GNRON/algorithms/td3/seed0",
    "recurrentppo": "models/suites/GNRON/algorithms/recurrentppo/seed0",
}


def _observations(planner: AgentPlanner, n: int, seed: int) -> dict[str, np.ndarray]:
    """``n`` observations spread over (and beyond) the space, so that clipping and the
    squashing's ends are reached."""
    rng = np.random.default_rng(seed)
    space = planner.policy.observation_space
    return {
        k: rng.uniform(-3.0, 3.0, (n, *sub.shape)).astype(sub.dtype) * rng.uniform(0.1, 5.0)
        for k, sub in space.spaces.items()
    }


def _sb3_blocks(planner: AgentPlanner, obs, state, starts):
    """What SB3's own ``predict`` gives for the planner's padded blocks of ``obs``."""
    norm, n = planner.normalize(obs), len(obs["sonar"])
    actions, states = [], []
    for lo in range(0, n, BLOCK_ROWS):
        k = min(BLOCK_ROWS, n - lo)

        def pad(v, axis=0, lo=lo, k=k):
            part = np.take(v, range(lo, lo + k), axis=axis)
            first = np.take(part, [0], axis=axis)
            return np.concatenate([part, np.repeat(first, BLOCK_ROWS - k, axis)], axis=axis)

        block = {key: pad(v) for key, v in norm.items()}
        sub = None if state is None else tuple(pad(x, 1) for x in state)
        begin = None if starts is None else pad(starts)
        action, out = planner.policy.predict(block, sub, begin, deterministic=True)
        actions.append(np.asarray(action)[:k])
        if out is not None:
            states.append(tuple(x[:, :k] for x in out))
    if not states:
        return np.concatenate(actions).astype(np.float32), None
    state = tuple(np.concatenate(p, axis=1) for p in zip(*states, strict=True))
    return np.concatenate(actions).astype(np.float32), state


@pytest.mark.parametrize("algo", sorted(AGENTS))
def test_direct_path_equals_sb3_predict(algo: str) -> None:
    planner = AgentPlanner(AGENTS[algo])
    assert planner.name == algo
    for n, seed in ((1, 0), (10, 1), (BLOCK_ROWS + 7, 2)):
        state = expect_state = None
        starts = np.ones(n, dtype=bool)
        for step in range(3):  # a recurrent state carried over steps, one slot restarting
            obs = _observations(planner, n, 10 * seed + step)
            fast, state = planner.predict(obs, state, starts)
            expect, expect_state = _sb3_blocks(planner, obs, expect_state, starts)
            assert fast.dtype == np.float32 and fast.shape == (n, 2)
            np.testing.assert_array_equal(fast, expect)
            if algo == "recurrentppo":
                for got, want in zip(state, expect_state, strict=True):
                    np.testing.assert_array_equal(got, want)
            else:
                assert state is None and expect_state is None
            space = planner.policy.action_space
            assert np.all(fast >= space.low) and np.all(fast <= space.high)
            starts = np.arange(n) == step % n
    # the bounds are reached (PPO's clip, the squashing's ends), so their handling is compared
    wide = planner.predict(_observations(planner, 200, 3))[0]
    assert (np.abs(wide) == 1.0).any()


def test_direct_path_restores_eval_mode() -> None:
    """A policy put back in training mode (training continued) is evaluated in eval mode."""
    planner = AgentPlanner(AGENTS["ppo"])
    obs = _observations(planner, 5, 4)
    before = planner.predict(obs)[0]
    planner.policy.set_training_mode(True)
    np.testing.assert_array_equal(planner.predict(obs)[0], before)
    assert not planner.policy.training
