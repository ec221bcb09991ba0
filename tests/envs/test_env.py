"""The Gymnasium environment: API checks, episode logic, determinism."""

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

import auvbench  # noqa: F401
from auvbench.envs import AUVEnv, Cuboid, NoCurrent, Sphere
from auvbench.envs.reward import REWARD_TERMS

IDS = ["auvbench/GNRON-v0", "auvbench/UTrap-v0", "auvbench/Clutter-v0", "auvbench/Random-v0"]


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env(env_id: str) -> None:
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    assert not [w for w in caught if "auvbench" in str(w.filename) or "precision" in str(w.message)]


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env(env_id: str) -> None:
    from stable_baselines3.common.env_checker import check_env

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(gym.make(env_id).unwrapped, warn=True)
    # The one warning that does not matter: SPEC fixes the sonar as a (10, 24) grid, and SB3's
    # MultiInputPolicy (CombinedExtractor) flattens non-image Boxes, which is what it suggests.
    benign = "Your observation sonar has an unconventional shape"
    messages = [str(w.message) for w in caught if w.category is UserWarning]
    assert [m for m in messages if not m.startswith(benign)] == []


def _rollout(env_id: str, seed: int, steps: int = 200, **kw) -> tuple[np.ndarray, list[float]]:
    env = gym.make(env_id, **kw)
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    frames, rewards = [np.concatenate([v.ravel() for v in obs.values()])], []
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        frames.append(np.concatenate([v.ravel() for v in obs.values()]))
        rewards.append(r)
        if term or trunc:
            obs, _ = env.reset()
    return np.stack(frames), rewards


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_is_bit_identical(env_id: str) -> None:
    a, ra = _rollout(env_id, 7)
    b, rb = _rollout(env_id, 7)
    assert np.array_equal(a, b) and ra == rb


@pytest.mark.parametrize("env_id", IDS)
def test_seeds_differ_only_in_the_randomised_form(env_id: str) -> None:
    env = gym.make(env_id)
    o1, _ = env.reset(seed=1)
    o2, _ = env.reset(seed=2)
    assert not all(np.array_equal(o1[k], o2[k]) for k in o1)
    exact = gym.make(env_id, randomize=False)
    e1, i1 = exact.reset(seed=1)
    e2, i2 = exact.reset(seed=2)
    assert all(np.array_equal(e1[k], e2[k]) for k in e1)
    zero = np.zeros(2, np.float32)

    def last_step(seed: int) -> tuple:  # up to 50 steps, to the episode's end (no step after it)
        exact.reset(seed=seed)
        for _ in range(50):
            step = exact.step(zero)
            if step[2] or step[3]:
                break
        return step

    s1, s2 = last_step(1), last_step(2)
    assert np.array_equal(s1[4]["position"], s2[4]["position"])
    assert s1[4]["steps"] == s2[4]["steps"]


def test_overrides_and_unknown_keys() -> None:
    env = gym.make("auvbench/GNRON-v0", max_rate=None, randomize=False)
    assert env.unwrapped.task.max_rate is None and not env.unwrapped.task.randomize
    with pytest.raises(TypeError, match="bogus"):
        gym.make("auvbench/GNRON-v0", bogus=1)


def test_non_finite_action_raises_and_clipping_is_counted() -> None:
    env = AUVEnv("GNRON")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0], np.float32))
    _, _, _, _, info = env.step(np.array([3.0, 0.0], np.float32))
    _, _, _, _, info = env.step(np.array([0.5, -2.0], np.float32))
    assert info["action_clipped"] == 2


def _still_task(**kw):
    from auvbench.envs.tasks import Task

    base = dict(name="Still", current=NoCurrent(), randomize=False, max_rate=None)
    base.update(kw)
    return Task(**base)


def test_fast_coarse_step_through_thin_wall_is_a_collision() -> None:
    wall = Cuboid((10.0, 0.0, 0.0), (0.01, 5.0, 5.0))
    task = _still_task(start=(0.0, 0.0, 0.0), goal=(20.0, 0.0, 0.0), obstacles=(wall,), speed=30.0)
    env = AUVEnv(task)
    env.reset(seed=0)
    # one step of 3 m: 0->3, 3->6, 6->9, 9->12 jumps over the wall at x = 10 +- 0.01
    for _ in range(4):
        _, r, term, trunc, info = env.step(np.zeros(2, np.float32))
        if term:
            break
    assert term and info["collision"] and not info["success"] and info["steps"] == 4
    assert info["position"][0] == pytest.approx(9.99)
    assert info["reward_terms"]["collision"] == task.reward.collision


def test_step_passing_within_tolerance_is_a_success_though_both_ends_are_far() -> None:
    # 1.5 m/s * 1 s steps; the goal lies 0.01 m off the segment from 4.5 to 6.0
    task = _still_task(start=(0.0, 0.0, 0.0), goal=(5.0, 0.01, 0.0), dt=1.0)
    env = AUVEnv(task)
    env.reset(seed=0)
    first_pose = env.unwrapped._core.state.copy()
    # aim along x exactly (the env starts pointing at the goal, a hair off x)
    env.unwrapped._core.state[0, 3:] = 0.0
    assert first_pose.shape == (1, 5)
    for _ in range(4):
        _, r, term, trunc, info = env.step(np.zeros(2, np.float32))
        if term:
            break
    assert term and info["success"] and info["is_success"] and not info["collision"]
    assert info["closest_approach"] == pytest.approx(0.01)
    assert info["time"] == pytest.approx(5.0 / 1.5)  # the fraction of the last step counts
    assert info["reward_terms"]["success"] == task.reward.success


def test_reward_is_the_sum_of_named_terms_and_progress_is_distance_gain() -> None:
    env = AUVEnv("Clutter")
    _, info = env.reset(seed=3)
    d0 = info["distance_to_goal"]
    for _ in range(30):
        _, r, term, trunc, info = env.step(env.action_space.sample())
        assert set(info["reward_terms"]) == set(REWARD_TERMS)
        assert r == pytest.approx(sum(info["reward_terms"].values()))
        d1 = info["distance_to_goal"]
        log_gain = math.log((d0 + 0.05) / (d1 + 0.05))
        assert info["reward_terms"]["progress"] == pytest.approx(d0 - d1 + log_gain)
        d0 = d1
        if term or trunc:
            break


def test_time_limit_and_domain_truncate() -> None:
    env = AUVEnv(_still_task(time_limit=1.0))
    env.reset(seed=0)
    for _ in range(20):
        _, _, term, trunc, info = env.step(np.array([0.0, 1.0], np.float32))
        if trunc:
            break
    assert trunc and not term and info["steps"] == 10
    env = AUVEnv(_still_task(domain_high=(5.0, 30.0, 25.0), goal=(4.0, 4.0, 0.0)))
    env.reset(seed=0)
    env.unwrapped._core.state[0, 3:] = 0.0  # head north, past the goal and out of the box
    env.unwrapped._core.state[0, :3] = (0.0, -5.0, 0.0)
    for _ in range(50):
        _, _, term, trunc, info = env.step(np.zeros(2, np.float32))
        if trunc:
            break
    assert trunc and info["out_of_domain"]


def test_info_carries_the_true_state() -> None:
    env = gym.make("auvbench/Clutter-v0", randomize=False)
    obs, info = env.reset(seed=0)
    for key in ("success", "collision", "position", "time", "distance_to_goal", "min_clearance",
                "reward_terms", "state", "current", "sonar_ranges"):  # fmt: skip
        assert key in info
    assert info["sonar_ranges"].shape == (10, 24)
    assert np.allclose(info["sonar_ranges"] / 10.0, obs["sonar"], atol=1e-6)  # no noise here
    pos, goal = info["position"], np.array([20.0, 20.0, 15.0])
    assert info["distance_to_goal"] == pytest.approx(np.linalg.norm(goal - pos))
    assert obs["goal"][3] == pytest.approx(
        np.linalg.norm(goal - pos) / math.sqrt(40**2 * 2 + 35**2)
    )
    min_clear = min(ob.signed_distance(pos[None])[0] for ob in env.unwrapped.scene.obstacles)
    assert info["min_clearance"] == pytest.approx(min_clear)


def test_observation_goal_vector_is_in_the_body_frame() -> None:
    task = _still_task(start=(0.0, 0.0, 0.0), goal=(0.0, 10.0, 0.0))
    env = AUVEnv(task)
    env.reset(seed=0)
    env.unwrapped._core.state[0, 3:] = 0.0  # facing north; goal due east = starboard
    obs, *_ = env.step(np.zeros(2, np.float32))
    assert obs["goal"][:3] == pytest.approx([-0.15 / np.hypot(0.15, 10.0), 1.0, 0.0], abs=2e-3)


def test_sphere_ahead_shows_on_sonar() -> None:
    task = _still_task(
        start=(0.0, 0.0, 0.0), goal=(20.0, 0.0, 0.0), obstacles=(Sphere((7.0, 0.0, 0.0), 1.0),)
    )
    env = AUVEnv(task)
    obs, _ = env.reset(seed=0)
    # No beam points dead ahead (24 x 10 beams on the edges of the FOV): the nearest one is at
    # angle a off the axis, cos a = d_x; it meets the sphere at 7 cos a - sqrt(1 - 49 sin^2 a).
    cos_a = env.task.sonar.body_directions[:, 0].max()
    sin2 = 1.0 - cos_a**2
    assert obs["sonar"].min() == pytest.approx((7 * cos_a - np.sqrt(1 - 49 * sin2)) / 10, abs=1e-6)


def test_render_rgb_array() -> None:
    env = gym.make("auvbench/UTrap-v0", render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(5):
        env.step(env.action_space.sample())
    img = env.render()
    assert img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8
    assert img.std() > 5  # not a blank frame
