"""``mpf-paper-b``: MPF-VS with the paper's memoryless B(X) = exp(-H(X)^m), eq. (13) as printed."""

from __future__ import annotations

import math

import gymnasium as gym
import pytest

import auvbench  # noqa: F401
from auvbench.baselines.potential_field import field_force
from auvbench.envs.rollout import rollout
from auvbench.envs.tasks import EVAL_SEEDS, make_task
from auvbench.experiments.registry import make_planner


@pytest.mark.expensive
def test_b_is_exp_of_minus_the_force_at_x_to_the_m_with_no_memory() -> None:
    # At every step: H is |F(X)| of the unrotated field at the vehicle (field_force), and
    # B = exp(-H^m) exactly, whatever B was the step before (no hold, no look-ahead).
    env = gym.make("auvbench/UTrap-v0", randomize=False, max_rate=None)
    obs, _ = env.reset(seed=0)
    planner = make_planner("mpf-paper-b")
    planner.reset(env.unwrapped.task, seed=0, scene=env.unwrapped.scene)
    m = planner.params.m
    field = planner.field
    smallest = math.inf
    for _ in range(400):
        truth = env.unwrapped.truth().slot(0)
        action = planner.act(obs, truth)
        x = truth.state[:3]
        f = field_force(*x, field, 1.0, 0.0)
        h = math.sqrt(f[0] ** 2 + f[1] ** 2 + f[2] ** 2)
        assert planner.last["stagnation"] == h
        assert planner.last["attenuation"] == math.exp(-(h**m))
        smallest = min(smallest, h)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    # Trapped in the cup, the vehicle never sits at the equilibrium: the force at X stays large
    # (a two-step cycle of opposite forces), so the printed B never turns it away.
    print(f"smallest |F(X)| {smallest:.3f}")
    assert not terminated and smallest > 3.0 and math.exp(-(smallest**m)) < 1e-3


def test_the_printed_b_does_not_escape_the_u_trap_and_matches_mpf_vs_elsewhere() -> None:
    # What the paper's mechanism does as printed, in discrete time: the vehicle never sits at
    # the trap's equilibrium (a two-step cycle of large opposite forces), so exp(-|F|^m) stays
    # ~0 and the rotation never turns it out: no U-trap episode succeeds, while the
    # discrete-time MPF-VS succeeds on all. On GNRON both succeed in the same time (the printed
    # B acts only where |F| is small, near the goal, and bends the last metre by up to ~0.6 m).
    seeds = EVAL_SEEDS[:8]
    for kw in ({"randomize": False, "max_rate": None}, {}):
        task = make_task("UTrap", **kw)
        s = [0] if kw else seeds
        paper = rollout(make_planner("mpf-paper-b"), task, s, num_envs=len(s))
        ours = rollout(make_planner("mpf-vs"), task, s, num_envs=len(s))
        assert not any(e.info["success"] for e in paper), kw
        assert all(e.info["success"] for e in ours), kw
    a = rollout(make_planner("mpf-paper-b"), "GNRON", seeds, num_envs=4)
    b = rollout(make_planner("mpf-vs"), "GNRON", seeds, num_envs=4)
    for x, y in zip(a, b, strict=True):
        assert x.info["success"] and y.info["success"] and x.steps == y.steps
