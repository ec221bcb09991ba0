"""The paper's three results (Sec. 4, Figs. 6-11) with its parameters and current, paper-exact
scenes, in the point-mass setting (``max_rate=None``) and in the default vehicle setting."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import auvbench  # noqa: F401
from auvbench.envs.rollout import rollout
from auvbench.experiments.registry import make_planner

SETTINGS = {"point mass": {"max_rate": None}, "vehicle": {}}


def episode(task: str, planner: str, **env_kw) -> tuple[dict, np.ndarray, gym.Env]:
    """One paper-exact episode; the final info, the path and the env."""
    env = gym.make(f"auvbench/{task}-v0", randomize=False, **env_kw)
    (ep,) = rollout(make_planner(planner), env, [0])
    info = dict(ep.info, terminated=ep.terminated, truncated=ep.truncated)
    return info, ep.positions, env


def timed_out(info: dict, env: gym.Env) -> bool:
    limit = env.unwrapped.task.episode_time_limit(env.unwrapped.scene)
    return info["truncated"] and not info["out_of_domain"] and info["time"] >= limit - 1e-6


def reached(info: dict) -> bool:
    return info["success"] and not info["collision"]


@pytest.mark.parametrize("setting", SETTINGS)
def test_gnron_apf_oscillates_near_the_goal_and_mpf_vs_reaches_it(setting: str) -> None:
    info, path, env = episode("GNRON", "apf", **SETTINGS[setting])
    tol = env.unwrapped.task.goal_tolerance
    assert not info["success"] and not info["collision"] and timed_out(info, env)
    assert tol < info["closest_approach"] and info["distance_to_goal"] < 3.0  # near, not at, G
    info, _, _ = episode("GNRON", "mpf-vs", **SETTINGS[setting])
    assert reached(info)


def test_utrap_apf_ends_trapped_inside_the_cup_as_a_point_mass() -> None:
    info, path, env = episode("UTrap", "apf", max_rate=None)
    (cup,) = env.unwrapped.scene.obstacles
    assert not info["success"] and not info["collision"] and timed_out(info, env)
    assert cup.contains_in_envelope(info["position"][None])[0]
    # trapped for good: the last half of the episode never leaves the cup
    assert cup.contains_in_envelope(path[len(path) // 2 :]).all()


def test_utrap_apf_collides_inside_the_cup_as_a_vehicle() -> None:
    # With a 1.5 m turning radius the vehicle cannot stop at the trap's equilibrium: it enters
    # the cup and hits a wall (the vehicle-setting outcome of the paper's Fig. 8).
    info, path, env = episode("UTrap", "apf")
    (cup,) = env.unwrapped.scene.obstacles
    assert info["collision"] and not info["success"]
    assert cup.contains_in_envelope(path).any()


@pytest.mark.parametrize("setting", SETTINGS)
def test_utrap_mpf_vs_escapes_and_reaches_without_rotation_it_does_not(setting: str) -> None:
    info, path, env = episode("UTrap", "mpf-vs", **SETTINGS[setting])
    (cup,) = env.unwrapped.scene.obstacles
    assert reached(info)
    assert not cup.contains_in_envelope(path).any()  # it turns away before the cup (Fig. 9)
    info, path, env = episode("UTrap", "mpf-no-rotation", **SETTINGS[setting])
    assert not info["success"]
    if setting == "point mass":
        assert not info["collision"] and cup.contains_in_envelope(info["position"][None])[0]


def _winding(path: np.ndarray, goal: np.ndarray) -> float:
    """Total horizontal angle (rad) that the path sweeps around the goal."""
    rel = path[:, :2] - goal[:2]
    ang = np.unwrap(np.arctan2(rel[:, 1], rel[:, 0]))
    return float(np.abs(np.diff(ang)).sum())


@pytest.mark.parametrize("setting", SETTINGS)
def test_clutter_mpf_without_m_circles_the_goal_and_mpf_vs_reaches_it(setting: str) -> None:
    info, path, env = episode("Clutter", "mpf-no-m", **SETTINGS[setting])
    goal = np.asarray(env.unwrapped.scene.goal)
    assert not info["success"] and not info["collision"] and timed_out(info, env)
    assert info["closest_approach"] > 1.0
    near = path[np.linalg.norm(path - goal, axis=1) < 12.0]
    assert _winding(near, goal) > 4 * np.pi  # at least two turns around G
    info, _, _ = episode("Clutter", "mpf-vs", **SETTINGS[setting])
    assert reached(info)
