"""Helpers shared by several test modules (plain functions and constants; the shared fixtures
are in ``conftest.py``): the tiny still-water task and its success rate, the learning oracles'
majority over training seeds, and the vector-env comparisons."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

import auvbench
from auvbench.agents import PPOConfig, load_config
from auvbench.envs import NoCurrent, Sonar, Task
from auvbench.envs.rollout import rollout

# Short episodes (time limit 3 s = 30 steps) so every slot goes through several autoresets;
# range noise and beam dropout on, so the order in which each slot's generator is used counts.
SHORT = {"time_limit": 3.0}
NOISY = {"sonar": auvbench.envs.Sonar(noise_std=0.05, dropout=0.1)}


def bits(a: np.ndarray) -> bytes:
    return np.ascontiguousarray(a).tobytes()


def same(a: Any, b: Any) -> bool:
    """Bit-for-bit equality of observations / info values (arrays, scalars, dicts)."""
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and a.dtype == b.dtype and bits(a) == bits(b)
    return type(a) is type(b) and (a == b or (a != a and b != b))


def sonar_points(task_sonar: Any, info: dict[str, Any]) -> np.ndarray:
    """The single env's sonar hit points, from its fixed-shape ``sonar_ranges``."""
    from auvbench.envs.kinematics import body_to_earth

    st = info["state"]
    rot = body_to_earth(st[3:4], st[4:5])[0]
    return task_sonar.hit_points(st[:3], rot, info["sonar_ranges"])


def assert_info_matches(vec: dict[str, Any], single: dict[str, Any]) -> None:
    for key, value in single.items():
        if key in ("sonar_points", "terminal_observation"):  # compared by the callers
            continue
        got = vec[key]
        if isinstance(value, dict):
            assert same({k: float(v) for k, v in got.items()}, value), key
        elif isinstance(value, np.ndarray):
            assert same(got, value), key
        else:
            assert same(type(value)(got), value) and np.asarray(got).dtype.kind == (
                np.asarray(value).dtype.kind
            ), key


def random_actions(seed: int, steps: int, n: int) -> np.ndarray:
    # out-of-range actions too, so the clipping counter is compared
    return np.random.default_rng(seed).uniform(-1.3, 1.3, (steps, n, 2)).astype(np.float32)


def tiny_task() -> Task:
    """Still water, no obstacles, goal 6 m away, 0.5 m tolerance, 12 s, random initial heading.

    The initial heading is uniform in (-pi, pi) (pitch up to +-60 deg), so flying straight on
    (what an untrained policy's near-zero mean action does) almost never reaches the goal; a
    policy must learn to turn towards it.
    """
    return Task(
        name="Tiny",
        start=(0.0, 0.0, 0.0),
        goal=(6.0, 0.0, 0.0),
        current=NoCurrent(),
        goal_tolerance=0.5,
        time_limit=12.0,
        attitude_jitter=math.pi,
        start_jitter=0.5,
        domain_low=(-10.0, -10.0, -10.0),
        domain_high=(16.0, 10.0, 10.0),
        sonar=Sonar(n_azimuth=3, n_elevation=2),
    )


def success_rate(planner, task: Task, seeds) -> float:
    """Deterministic evaluation on ``seeds`` through the one rollout, on N vehicles at once."""
    episodes = rollout(planner, task, seeds, deterministic=True)
    return sum(ep.info["success"] for ep in episodes) / len(seeds)


def quick_config(**overrides) -> PPOConfig:
    """The quick budget on the tiny task (no curriculum unless given: its 0.5 m is the end)."""
    return load_config("Tiny", quick=True, overrides={"curriculum": None, **overrides})


def majority_of_three(check) -> list:  # noqa: ANN001
    """A learning oracle with margin over training seeds: ``check(seed)`` (a training run of
    that seed, judged) returns ``(passed, what)``; seeds 0, 1 and 2 are tried in turn until two
    pass (the oracle holds) or two fail (it fails, showing every seed's ``what``). One seed's
    bytes differ from host to host (torch's and the BLAS's kernels), so no single seed decides.

    :return: the ``(seed, passed, what)`` of the seeds tried.
    """
    tried = []
    for seed in range(3):
        passed, what = check(seed)
        tried.append((seed, bool(passed), what))
        wins = sum(p for _, p, _ in tried)
        if wins >= 2:
            return tried
        if len(tried) - wins >= 2:
            break
    raise AssertionError(f"fewer than 2 of 3 training seeds passed: {tried}")
