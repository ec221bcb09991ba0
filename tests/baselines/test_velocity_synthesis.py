"""Velocity synthesis, eq. (6)-(7) in 3D: the ground velocity points along the desired direction
whenever the current allows it; otherwise the planner says so and does its documented best."""

import math

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import auvbench  # noqa: F401
from auvbench.baselines.velocity_synthesis import synthesize, velocity_synthesis
from auvbench.envs import UniformCurrent
from auvbench.envs.rollout import rollout
from auvbench.experiments.registry import make_planner

unit = st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda v: 0.1 < np.linalg.norm(v))


@settings(max_examples=300, deadline=None)
@given(d=unit, c=unit, frac=st.floats(0.0, 0.999), speed=st.floats(0.2, 5.0))
def test_ground_velocity_is_parallel_to_the_desired_direction(d, c, frac, speed) -> None:
    d = np.asarray(d) / np.linalg.norm(d)
    c = np.asarray(c) / np.linalg.norm(c) * frac * speed  # weaker than the vehicle
    v, ok = velocity_synthesis(d, c, speed)
    ground = v + c
    assert ok
    assert np.linalg.norm(v) == pytest.approx(speed, rel=1e-12)
    assert np.linalg.norm(np.cross(ground, d)) < 1e-9 * speed
    assert ground @ d > 0


def test_batched_form_and_input_checks() -> None:
    rng = np.random.default_rng(3)
    d = rng.normal(size=(20, 3))
    c = rng.normal(size=(20, 3)) * 0.3
    v, ok = velocity_synthesis(d, c, 1.5)
    assert v.shape == (20, 3) and ok.shape == (20,) and ok.all()
    for i in range(20):
        single, _ = velocity_synthesis(d[i], c[i], 1.5)
        assert np.array_equal(single, v[i])
    with pytest.raises(ValueError):
        velocity_synthesis(np.zeros(3), np.zeros(3), 1.5)
    with pytest.raises(ValueError):
        velocity_synthesis(np.ones(3), np.ones(3), 0.0)


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return math.acos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1))


@pytest.mark.parametrize(
    ("d", "c"),
    [
        ((1.0, 0.0, 0.0), (0.0, 2.0, 0.0)),  # cross-current stronger than the vehicle
        ((1.0, 0.0, 0.0), (-2.0, 0.3, 0.0)),  # head current: along-track speed would be < 0
        ((1.0, 0.0, 0.0), (-2.0, 0.0, 0.0)),  # dead against it: every cone edge is as good
        ((0.6, 0.0, -0.8), (0.4, -1.8, 0.0)),
    ],
)
def test_infeasible_current_gives_the_closest_reachable_ground_direction(d, c) -> None:
    d, c, speed = np.asarray(d), np.asarray(c), 1.5
    vx, vy, vz, ok = synthesize(*d, *c, speed)
    v = np.array([vx, vy, vz])
    assert not ok
    assert np.linalg.norm(v) == pytest.approx(speed, rel=1e-12)
    best = _angle(v + c, d)
    # No water velocity of the same speed does better (dense random search).
    rng = np.random.default_rng(0)
    trial = rng.normal(size=(20000, 3))
    trial = speed * trial / np.linalg.norm(trial, axis=1, keepdims=True)
    angles = [_angle(t + c, d) for t in trial]
    assert best <= min(angles) + 1e-9


def test_planner_reports_an_infeasible_current_and_does_not_crash() -> None:
    # A 2 m/s cross-current against a 1.5 m/s vehicle: no heading holds the straight line.
    env = gym.make("auvbench/GNRON-v0", randomize=False, current=UniformCurrent((0.0, -2.0, 0.0)))
    planner = make_planner("mpf-vs")
    obs, info = env.reset(seed=0)
    planner.reset(env.unwrapped.task, seed=0, scene=env.unwrapped.scene)
    reports = []
    for _ in range(30):
        action = planner.act(obs, env.unwrapped.truth().slot(0))
        assert np.all(np.isfinite(action)) and action.shape == (2,)
        reports.append(planner.last["vs_feasible"])
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    assert not any(reports)
    assert planner.last["vs_infeasible_steps"] == len(reports)
    assert planner.record() == {"vs_infeasible_steps": len(reports)}
    # the rollout stores the same count with the episode
    (ep,) = rollout(make_planner("mpf-vs"), env, [0], max_steps=30)
    assert ep.record["vs_infeasible_steps"] == ep.steps == len(reports)


@pytest.mark.parametrize("name", ["mpf-vs", "apf-vs"])
def test_synthesis_holds_the_straight_line_in_a_uniform_cross_current(name: str) -> None:
    # No obstacles, a uniform 0.8 m/s cross-current (integrated exactly by the midpoint rule)
    # and a point mass: the ground track is the start-goal line, and the goal is reached.
    env = gym.make(
        "auvbench/GNRON-v0",
        randomize=False,
        obstacles=(),
        max_rate=None,
        current=UniformCurrent((0.3, -0.8, 0.0)),
    )
    for planner, drifts in ((make_planner(name), False), (make_planner("mpf-no-vs"), True)):
        (ep,) = rollout(planner, env, [0])
        info, pts = ep.info, ep.positions
        line = np.asarray(ep.scene.goal) / np.linalg.norm(ep.scene.goal)
        cross = np.linalg.norm(pts - np.outer(pts @ line, line), axis=1).max()
        assert info["success"]
        if drifts:
            assert cross > 0.1  # without synthesis the current carries it off the line
        else:  # float32 actions resolve the heading to ~1e-7 rad, so ~1e-6 m over the route
            assert cross < 1e-5
