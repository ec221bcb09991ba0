"""The one rollout: N vehicles equal N single-env episodes bit for bit, for every planner."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import auvbench  # noqa: F401
from auvbench.envs import AUVVectorEnv, Sonar
from auvbench.envs._validate import FieldTypeError
from auvbench.envs.regimes import SENSING_REGIMES
from auvbench.envs.rollout import Episode, Policy, Truth, rollout
from auvbench.envs.tasks import EVAL_SEEDS
from auvbench.experiments.registry import make_planner

MODELS = Path(__file__).resolve().parents[2] / "models"
SEEDS = list(EVAL_SEEDS[:7])
SCRIPTED = ("apf", "apf-vs", "mpf-vs", "mpf-no-m", "mpf-no-rotation", "mpf-no-vs", "goal-seeker")


def _same(a: Episode, b: Episode) -> None:
    assert (a.seed, a.steps, a.terminated, a.truncated) == (b.seed, b.steps, b.terminated,
                                                             b.truncated)  # fmt: skip
    for key in ("positions", "attitudes", "times", "closest"):
        assert np.array_equal(getattr(a, key), getattr(b, key)), key
    assert a.ret == b.ret and a.record == b.record
    assert a.info.keys() == b.info.keys()
    for key, value in a.info.items():
        other = b.info[key]
        if isinstance(value, dict):
            assert value == other, key
        else:
            assert np.array_equal(np.asarray(value), np.asarray(other)), key


def _check_equivalent(
    make: Any, task: str, seeds: list[int] = SEEDS, num_envs: int = 5, **env_kw: Any
) -> None:
    """5 vehicles over 7 seeds (slots replay seeds, two idle at the end) equal one env."""
    batched = rollout(make(), task, seeds, num_envs=num_envs, **env_kw)
    single_env = gym.make(f"auvbench/{task}-v0", **env_kw)
    single = [rollout(make(), single_env, [s])[0] for s in seeds]
    assert [e.seed for e in batched] == seeds
    for a, b in zip(batched, single, strict=True):
        _same(a, b)


@pytest.mark.parametrize("name", SCRIPTED)
def test_scripted_planner_on_n_vehicles_equals_single_episodes(name: str) -> None:
    _check_equivalent(lambda: make_planner(name), "GNRON")


def test_sonar_mode_on_procedural_scenes_equals_single_episodes() -> None:
    _check_equivalent(lambda: make_planner("mpf-vs", obstacles="sonar"), "Random")


def test_ppo_agent_on_n_vehicles_equals_single_episodes() -> None:
    model = MODELS / "UTrap" / "seed0"
    _check_equivalent(lambda: make_planner("ppo", model=str(model)), "UTrap")


def test_noisy_sonar_on_n_vehicles_equals_single_episodes() -> None:
    # each slot draws its sonar noise from its own generator, as the single env does
    noisy = {"sonar": Sonar(**SENSING_REGIMES["noisy"])}
    sonar_mode, model = "mpf-vs", str(MODELS / "Clutter" / "seed0")
    for make, seeds, n, limit in (
        (lambda: make_planner(sonar_mode, obstacles="sonar"), SEEDS[:4], 3, 10.0),
        (lambda: make_planner("ppo", model=model), SEEDS[:3], 2, 8.0),
    ):
        _check_equivalent(make, "Clutter", seeds, n, time_limit=limit, **noisy)


def test_single_env_rollout_equals_the_hand_written_loop() -> None:
    env = gym.make("auvbench/UTrap-v0")
    (ep,) = rollout(make_planner("mpf-vs"), env, [SEEDS[0]])
    planner = make_planner("mpf-vs")
    obs, info = env.reset(seed=SEEDS[0])
    core = env.unwrapped
    planner.reset(core.task, seed=SEEDS[0], scene=core.scene)
    positions, ret = [info["position"]], 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(planner.act(obs, core.truth().slot(0)))
        positions.append(info["position"])
        ret += reward
        if terminated or truncated:
            break
    assert np.array_equal(ep.positions, np.asarray(positions)) and ep.ret == ret
    assert ep.info["success"] == info["success"] and ep.info["time"] == info["time"]


class Counter:
    """A predict-only policy (no subclassing): straight ahead; its recurrent state counts each
    slot's steps and must be reset exactly where episode_start says."""

    def __init__(self) -> None:
        self.starts: list[np.ndarray] = []
        self.states: list[np.ndarray] = []

    def predict(
        self, observation: dict, state: Any = None, episode_start: Any = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]:  # fmt: skip
        n = len(observation["sonar"])
        state = np.zeros(n, dtype=int) if state is None else state.copy()
        state[episode_start] = 0
        state += 1
        self.starts.append(episode_start.copy())
        self.states.append(state)
        return np.zeros((n, 2), dtype=np.float32), state


def test_any_predict_object_is_a_policy_and_gets_episode_starts() -> None:
    policy = Counter()
    assert isinstance(policy, Policy)
    episodes = rollout(policy, "GNRON", SEEDS[:4], num_envs=2, max_steps=30)
    assert [e.steps for e in episodes] == [30] * 4 and all(e.truncated for e in episodes)
    starts = np.stack(policy.starts)
    assert starts[0].all() and starts[30].all()  # both slots start again after 30 steps
    assert starts.sum() == 4 and len(starts) == 60  # 4 episodes, 2 at a time
    assert policy.states[29].tolist() == [30, 30] and policy.states[30].tolist() == [1, 1]


class TruthCounter(Counter):
    """:class:`Counter` that reads the truth too: it keeps each call's ``truth.active``."""

    uses_truth = True

    def __init__(self) -> None:
        super().__init__()
        self.active: list[Any] = []

    def predict(
        self, observation: dict, state: Any = None, episode_start: Any = None,
        deterministic: bool = False, truth: Truth | None = None,
    ) -> tuple[np.ndarray, Any]:  # fmt: skip
        assert truth is not None
        self.active.append(None if truth.active is None else truth.active.copy())
        return super().predict(observation, state, episode_start, deterministic)


def test_rollout_marks_the_idle_slots_inactive() -> None:
    # 3 episodes of 10 steps on 2 slots: slot 0 plays seeds 0 and 2, slot 1 plays seed 1 and
    # then idles (a repeat of seed 0, unrecorded) for the last 10 calls, marked inactive there;
    # a call on which every slot is active passes None.
    policy = TruthCounter()
    episodes = rollout(policy, "GNRON", SEEDS[:3], num_envs=2, max_steps=10)
    assert [e.seed for e in episodes] == SEEDS[:3] and len(policy.active) == 20
    assert policy.active[:10] == [None] * 10
    assert [a.tolist() for a in policy.active[10:]] == [[True, False]] * 10


def test_an_sb3_model_is_a_policy() -> None:
    from stable_baselines3 import PPO

    model = PPO("MultiInputPolicy", gym.make("auvbench/GNRON-v0"), seed=0, device="cpu")
    episodes = rollout(model, "GNRON", SEEDS[:3], num_envs=3, max_steps=20)
    obs, _ = gym.make("auvbench/GNRON-v0").reset(seed=SEEDS[1])
    first, _ = model.predict(obs, deterministic=True)
    assert len(episodes) == 3 and episodes[1].steps == 20
    assert np.isfinite(episodes[1].positions).all() and np.isfinite(first).all()


def test_truth_is_the_true_state() -> None:
    venv = AUVVectorEnv("Random", 3, autoreset_mode=AutoresetMode.DISABLED)
    obs, info = venv.reset(seed=[5, 6, 7])
    truth = venv.truth()
    assert isinstance(truth, Truth) and len(truth) == 3
    assert np.array_equal(truth.state, info["state"]) and truth.seeds.tolist() == [5, 6, 7]
    assert np.array_equal(truth.sonar_ranges, info["sonar_ranges"])
    assert truth.slot(1).scene is venv.batch.scenes[1]
    env = gym.make("auvbench/Random-v0")
    env.reset(seed=6)
    one = env.unwrapped.truth()
    assert np.array_equal(one.state[0], truth.state[1]) and one.seeds.tolist() == [6]


def test_rollout_starts_given_scenes() -> None:
    scene = gym.make("auvbench/Clutter-v0").unwrapped.task.sample(np.random.default_rng(3))
    episodes = rollout(make_planner("goal-seeker"), "Clutter", [1, 2], scenes=[scene, scene],
                       num_envs=2)  # fmt: skip
    assert all(e.scene is scene for e in episodes)
    assert np.array_equal(episodes[0].positions[0], scene.start)


def test_bad_arguments_name_themselves() -> None:
    planner = make_planner("apf")
    with pytest.raises(ValueError, match="autoreset_mode=DISABLED"):
        rollout(planner, AUVVectorEnv("GNRON", 2), SEEDS[:2])
    with pytest.raises(FieldTypeError, match="env: not an auvbench env"):
        rollout(planner, gym.make("CartPole-v1"), SEEDS[:1])
    with pytest.raises(ValueError, match="task overrides"):
        rollout(planner, gym.make("auvbench/GNRON-v0"), SEEDS[:1], speed=1.0)
    with pytest.raises(ValueError, match="seeds: no episode seeds"):
        rollout(planner, "GNRON", [])
    with pytest.raises(ValueError, match="max_steps"):
        rollout(planner, "GNRON", SEEDS[:1], max_steps=0)
