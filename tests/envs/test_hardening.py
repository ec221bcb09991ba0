"""Bad input is rejected at the door, with the exception type of its kind and a message that
names the field: wrong types (TypeError), values outside the stated bounds (ValueError), bad
reset options, bad action shapes, and steps after the end of an episode (ResetNeeded)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import auvbench  # noqa: F401  (registers the ids)
from auvbench.agents.sb3_vec_env import AUVSB3VecEnv
from auvbench.envs import (
    AUVEnv,
    AUVVectorEnv,
    Cuboid,
    MeanderingJet,
    NoCurrent,
    RandomTask,
    RewardWeights,
    Scene,
    Sonar,
    Sphere,
    Task,
    UniformCurrent,
    UShape,
    Vehicle,
    current,
    kinematics,
    make_task,
    sonar,
    tasks,
)
from auvbench.envs._validate import (
    MAX_MAGNITUDE,
    FieldTypeError,
    Interval,
    TypeChecker,
    check_type,
    field_types,
)
from auvbench.envs.tasks import MAX_EPISODE_STEPS

IDS = ["auvbench/GNRON-v0", "auvbench/UTrap-v0", "auvbench/Clutter-v0", "auvbench/Random-v0"]
#: The real-number fields of every task (Task and RandomTask alike).
NUMERIC_FIELDS = [
    "speed",
    "heave",
    "max_rate",
    "max_pitch",
    "dt",
    "goal_tolerance",
    "time_limit",
    "time_margin",
    "start_jitter",
    "attitude_jitter",
    "obstacle_jitter",
]
PROPS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _named(field: str) -> str:
    """A regex that finds ``field`` as a field name in a message (``GNRON.speed``, ``speed:``)."""
    return rf"\b{re.escape(field)}\b"


def _still(**kw: Any) -> Task:
    """A small still-water task, paper-exact form (no draws)."""
    base: dict[str, Any] = dict(
        name="Still", current=NoCurrent(), randomize=False, max_rate=None, goal=(3.0, 0.0, 0.0)
    )
    return Task(**{**base, **kw})


# ---------------------------------------------------------------------------------- types


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"speed": "1.5"}, "speed"),
        ({"dt": "0.1"}, "dt"),
        ({"goal_tolerance": "0.02"}, "goal_tolerance"),
        ({"max_rate": "1.0"}, "max_rate"),
        ({"time_limit": "60"}, "time_limit"),
        ({"heave": None}, "heave"),
        ({"speed": True}, "speed"),
        ({"start_jitter": [0.5]}, "start_jitter"),
        ({"randomize": "False"}, "randomize"),
        ({"randomize": 0}, "randomize"),
        ({"start": "0,0,0"}, "start"),
        ({"start": ("0", "0", "0")}, "start"),
        ({"goal": 20.0}, "goal"),
        ({"domain_high": (30.0, "30", 25.0)}, "domain_high"),
        ({"obstacles": Sphere((5.0, 5.0, 5.0), 1.0)}, "obstacles"),
        ({"sonar": "default"}, "sonar"),
        ({"reward": {"success": 50.0}}, "reward"),
        ({"current": "jet"}, "current"),
    ],
)
def test_wrong_types_fail_at_make_with_a_type_error_naming_the_field(
    overrides: dict[str, Any], field: str
) -> None:
    with pytest.raises(TypeError, match=_named(field)):
        gym.make("auvbench/GNRON-v0", **overrides)
    with pytest.raises(TypeError, match=_named(field)):
        AUVVectorEnv("GNRON", 2, **overrides)


def test_type_error_message_names_the_field_type_and_value() -> None:
    with pytest.raises(
        TypeError, match=re.escape("GNRON.speed: must be a real number, got str '1.5'")
    ):
        make_task("GNRON", speed="1.5")
    with pytest.raises(TypeError, match=re.escape("Clutter.randomize: must be a bool, got str")):
        make_task("Clutter", randomize="False")
    # also a ValueError, as the checks raised before for some of these inputs
    with pytest.raises(ValueError, match="obstacles"):
        Task(obstacles=("rock",))
    assert issubclass(FieldTypeError, TypeError) and issubclass(FieldTypeError, ValueError)


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: Vehicle(speed="1.5"), "Vehicle.speed"),
        (lambda: Vehicle(max_rate="fast"), "Vehicle.max_rate"),
        (lambda: Sonar(n_azimuth=24.0), "Sonar.n_azimuth"),
        (lambda: Sonar(n_elevation=True), "Sonar.n_elevation"),
        (lambda: Sonar(max_range="10"), "Sonar.max_range"),
        (lambda: RewardWeights(success="50"), "RewardWeights.success"),
        (lambda: MeanderingJet(phase="0"), "MeanderingJet.phase"),
        (lambda: MeanderingJet(gamma="k"), "MeanderingJet.gamma"),
        (lambda: UniformCurrent(("0.5", 0.0, 0.0)), "UniformCurrent.vector"),
        (lambda: Sphere((0.0, 0.0, 0.0), "1"), "Sphere.radius"),
        (lambda: Sphere("origin", 1.0), "Sphere.center"),
        (lambda: Cuboid((0.0, 0.0, 0.0), (1.0, 1.0, "1")), "Cuboid.half_extents"),
        (lambda: UShape((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), wall="thin"), "UShape.wall"),
        (lambda: RandomTask(scene_seed=1.5), "Random.scene_seed"),
        (lambda: RandomTask(n_spheres=(3.0, 9)), "Random.n_spheres"),
        (lambda: RandomTask(area_low="0"), "Random.area_low"),
        (lambda: RandomTask(min_distance="15"), "Random.min_distance"),
        (lambda: Scene((0, 0, 0), (1, 0, 0), "0", 0.0, (), NoCurrent()), "Scene.theta0"),
        (lambda: Task(name=3), "Task.name"),
    ],
)
def test_nested_dataclasses_check_their_field_types(make, field: str) -> None:
    with pytest.raises(TypeError, match=re.escape(field)):
        make()


@PROPS
@given(
    field=st.sampled_from(NUMERIC_FIELDS),
    value=st.one_of(st.text(max_size=8), st.booleans(), st.lists(st.floats(), max_size=3)),
)
def test_any_non_number_in_a_numeric_field_is_a_type_error(field: str, value: Any) -> None:
    with pytest.raises(TypeError, match=_named(field)):
        make_task("GNRON", **{field: value})


@PROPS
@given(value=st.one_of(st.text(max_size=8), st.integers(), st.floats(), st.none()))
def test_any_non_bool_randomize_is_a_type_error(value: Any) -> None:
    with pytest.raises(TypeError, match=_named("randomize")):
        make_task("UTrap", randomize=value)


def test_numpy_and_python_numbers_are_accepted() -> None:
    task = make_task(
        "GNRON",
        speed=np.float32(1.5),
        dt=np.float64(0.1),
        time_limit=60,  # an int is a real number
        randomize=np.bool_(False),
        start=np.zeros(3),
        goal=[20, 20, 15],
    )
    assert task.start == (0.0, 0.0, 0.0) and task.goal == (20.0, 20.0, 15.0)
    assert RandomTask(scene_seed=np.int64(3), n_spheres=[2, 4]).scene_seed == 3
    env = AUVEnv(task)
    env.reset(seed=0)
    _, reward, *_ = env.step(np.zeros(2, np.float32))
    assert math.isfinite(reward)


@dataclass(frozen=True)
class _Pair:
    """A nested section for the checker tests."""

    low: float
    high: float = 1.0


def _build(cls: type, mapping: Any, name: str) -> Any:
    hints = dict(field_types(cls))
    return cls(**{k: SETTINGS.check(f"{name}.{k}", v, hints[k]) for k, v in mapping.items()})


#: The checker with a settings file's rules (as auvbench.agents.config uses it).
SETTINGS = TypeChecker(bounded=False, build=_build)


@pytest.mark.parametrize(
    ("value", "hint", "expected"),
    [
        (3, float, 3.0),
        (np.int64(3), int, 3),
        (np.bool_(True), bool, True),
        ("relu", Literal["tanh", "relu"], "relu"),
        ((1, 2), list[int], [1, 2]),
        ({"pi": (64,)}, dict[str, list[int]], {"pi": [64]}),
        ("auto", float | Literal["auto"], "auto"),
        (2, float | Literal["auto"], 2.0),
        (None, list[str] | None, None),
        ({"low": 0}, _Pair | None, _Pair(0.0)),
        ({"low": 0, "high": 2}, float | _Pair, _Pair(0.0, 2.0)),
        (1e300, float, 1e300),  # unbounded: any finite number
    ],
)
def test_the_checker_returns_the_value_in_its_annotated_form(
    value: Any, hint: Any, expected: Any
) -> None:
    got = SETTINGS.check("x", value, hint)
    assert got == expected and type(got) is type(expected)


@pytest.mark.parametrize(
    ("value", "hint", "error", "message"),
    [
        (
            "sigmoid",
            Literal["tanh", "relu"],
            FieldTypeError,
            "f: must be one of 'tanh', 'relu', got str 'sigmoid'",
        ),
        (1, Literal["1"], FieldTypeError, "f: must be one of '1', got int 1"),
        ((1, "x"), list[int], FieldTypeError, "f[1]: must be an integer, got str 'x'"),
        ("ab", list[str], FieldTypeError, "f: must be a list of strs, got str 'ab'"),
        ({1: [2]}, dict[str, list[int]], FieldTypeError, "f key 1: must be a str, got int 1"),
        (
            {"pi": [True]},
            dict[str, list[int]],
            FieldTypeError,
            "f.pi[0]: must be an integer, got bool True",
        ),
        (
            "fast",
            float | Literal["auto"],
            FieldTypeError,
            "f: must be a real number or one of 'auto', got str 'fast'",
        ),
        # a value of a right type but refused: that error, not the list of types
        (math.nan, float | Literal["auto"], ValueError, "f: must be finite, got nan"),
        ({"low": "x"}, float | _Pair, FieldTypeError, "f.low: must be a real number, got str"),
        (0.5, _Pair | None, FieldTypeError, "f: must be a _pair {low, high}, got float 0.5"),
        (math.inf, float, ValueError, "f: must be finite, got inf"),
    ],
)
def test_the_checker_names_the_field_of_a_refused_value(
    value: Any, hint: Any, error: type, message: str
) -> None:
    with pytest.raises(error, match=re.escape(message)) as info:
        SETTINGS.check("f", value, hint)
    if error is FieldTypeError:  # the parts a caller words its own message from
        assert message.startswith(f"{info.value.field}: must be {info.value.expected}, got")


def test_the_world_model_rules_bound_numbers_and_take_no_mapping_for_a_dataclass() -> None:
    with pytest.raises(ValueError, match="MAX_MAGNITUDE"):
        check_type("f", 1e300, float)
    with pytest.raises(ValueError, match="MAX_MAGNITUDE"):
        check_type("f", 10**400, float)
    with pytest.raises(ValueError, match="f: must be finite"):
        SETTINGS.check("f", 10**400, float)
    with pytest.raises(FieldTypeError, match=re.escape("f: must be a _Pair, got dict")):
        check_type("f", {"low": 0.0}, _Pair | None)
    assert check_type("f", _Pair(0.0), _Pair | None) == _Pair(0.0)


# --------------------------------------------------------------------------------- bounds


@pytest.mark.parametrize(
    ("overrides", "field", "bound"),
    [
        ({"speed": 1e300}, "speed", "MAX_MAGNITUDE"),
        ({"speed": 100.0}, "speed", "SPEED_BOUNDS"),
        ({"speed": 0.0}, "speed", "SPEED_BOUNDS"),
        ({"speed": 1e-9, "current": NoCurrent()}, "speed", "MAX_EPISODE_STEPS"),
        ({"heave": -60.0}, "heave", "HEAVE_BOUNDS"),
        ({"max_rate": 100.0}, "max_rate", "MAX_RATE_BOUNDS"),
        ({"max_pitch": math.pi / 2}, "max_pitch", "MAX_PITCH_BOUNDS"),
        ({"dt": 20.0}, "dt", "DT_BOUNDS"),
        ({"dt": 1e-9}, "dt", "MAX_EPISODE_STEPS"),
        ({"goal_tolerance": 1e-9}, "goal_tolerance", "GOAL_TOLERANCE_BOUNDS"),
        ({"goal_tolerance": 1e3}, "goal_tolerance", "GOAL_TOLERANCE_BOUNDS"),
        ({"time_limit": 1e6}, "time_limit", "MAX_EPISODE_STEPS"),
        ({"time_margin": 1e5}, "time_margin", "MAX_EPISODE_STEPS"),
        ({"attitude_jitter": 4.0}, "attitude_jitter", "ATTITUDE_JITTER_BOUNDS"),
        ({"start_jitter": 10.0}, "start_jitter", "domain box"),
        ({"start_jitter": 1e300}, "start_jitter", "MAX_MAGNITUDE"),
        ({"domain_high": (2e6, 30.0, 25.0)}, "domain_high", "MAX_MAGNITUDE"),
        ({"obstacle_jitter": math.inf}, "obstacle_jitter", "finite"),
    ],
)
def test_values_outside_the_bounds_are_value_errors_naming_field_and_bound(
    overrides: dict[str, Any], field: str, bound: str
) -> None:
    with pytest.raises(ValueError, match=_named(field)) as err:
        make_task("GNRON", **overrides)
    assert bound in str(err.value)
    assert not isinstance(err.value, TypeError)


@pytest.mark.parametrize(
    ("make", "field", "bound"),
    [
        (lambda: UniformCurrent((30.0, 0.0, 0.0)), "UniformCurrent.vector", "CURRENT_SPEED"),
        (lambda: MeanderingJet(peak_speed=1e3), "MeanderingJet.peak_speed", "CURRENT_SPEED"),
        (lambda: Sonar(max_range=1e5), "Sonar.max_range", "MAX_RANGE_BOUNDS"),
        (lambda: Sonar(n_azimuth=1000, n_elevation=1000), "n_azimuth", "MAX_BEAMS"),
        (lambda: RewardWeights(success=1e300), "RewardWeights.success", "MAX_MAGNITUDE"),
        (lambda: Sphere((0.0, 0.0, 0.0), 1e300), "Sphere.radius", "MAX_MAGNITUDE"),
        (lambda: RandomTask(min_distance=1000.0), "Random.min_distance", "cannot be met"),
        (lambda: RandomTask(min_distance=44.0), "Random.min_distance", "MIN_DISTANCE_ACCEPTANCE"),
        (lambda: RandomTask(area_high=(50.0, 30.0, 20.0)), "Random.area_high", "domain box"),
        (lambda: RandomTask(area_low=(-10.0, 0.0, 0.0)), "Random.area_low", "domain box"),
        (lambda: RandomTask(n_spheres=(0, 10**9)), "Random.n_spheres", "MAX_RANDOM_OBSTACLES"),
        (lambda: RandomTask(scene_seed=-1), "Random.scene_seed", ">= 0"),
        (lambda: RandomTask(speed=1e-3), "Random.speed", "MAX_EPISODE_STEPS"),
        (lambda: Vehicle(speed=10**400), "Vehicle.speed", "MAX_MAGNITUDE"),
    ],
)
def test_nested_and_random_task_bounds(make, field: str, bound: str) -> None:
    with pytest.raises(ValueError, match=re.escape(field)) as err:
        make()
    assert bound in str(err.value)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    field=st.sampled_from(NUMERIC_FIELDS),
    value=st.one_of(st.floats(), st.floats(-100.0, 100.0), st.floats(0.0, 2.0)),
)
def test_any_float_either_fails_naming_the_field_or_runs_finite(field: str, value: float) -> None:
    try:
        env = gym.make("auvbench/Clutter-v0", **{field: value})
    except ValueError as err:
        assert re.search(_named(field), str(err)), str(err)
        assert not isinstance(err, TypeError)
        return
    obs, _ = env.reset(seed=0)
    for _ in range(3):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert math.isfinite(reward) and math.isfinite(info["time"])
        assert env.observation_space.contains(obs)
        if terminated or truncated:
            break
    task = env.unwrapped.task
    assert env.unwrapped._core.time_limit[0] / task.dt <= MAX_EPISODE_STEPS


@PROPS
@given(start_jitter=st.floats(0.0, 40.0), seed=st.integers(0, 2**32 - 1))
def test_accepted_start_jitter_keeps_the_start_in_the_domain(
    start_jitter: float, seed: int
) -> None:
    try:
        task = make_task("GNRON", start_jitter=start_jitter)
    except ValueError as err:
        assert "start_jitter" in str(err)
        return
    scene = task.sample(np.random.default_rng(seed))
    assert np.all(np.asarray(scene.start) > task.domain_low)
    assert np.all(np.asarray(scene.start) < task.domain_high)


_fraction = st.floats(-0.05, 1.05)  # of the domain box per axis: mostly inside, some outside


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    corners=st.tuples(*[st.tuples(_fraction, _fraction)] * 3),
    share=st.floats(0.05, 1.2),
    seed=st.integers(0, 99),
)
def test_accepted_random_tasks_give_scenes_inside_the_domain_that_meet_min_distance(
    corners: tuple, share: float, seed: int
) -> None:
    lo, hi = np.asarray(RandomTask.domain_low), np.asarray(RandomTask.domain_high)
    low = tuple(lo + np.min(corners, axis=1) * (hi - lo))
    high = tuple(lo + np.max(corners, axis=1) * (hi - lo))
    min_distance = share * math.dist(low, high)  # up to 1.2x the area's diagonal
    try:
        task = RandomTask(area_low=low, area_high=high, min_distance=min_distance)
    except ValueError as err:
        assert re.search(r"area_low|area_high|min_distance", str(err)), str(err)
        return
    for _ in range(3):
        scene = task.sample(np.random.default_rng(seed))
        for p in (scene.start, scene.goal):
            assert np.all(np.asarray(p) > task.domain_low)
            assert np.all(np.asarray(p) < task.domain_high)
        assert scene.straight_line >= min_distance
        seed += 1


def test_values_at_the_bounds_are_accepted() -> None:
    for kw in (
        {"speed": 50.0},
        {"dt": 10.0},
        {"goal_tolerance": 1e-6},
        {"goal_tolerance": 100.0},
        {"max_rate": 10.0},
        {"attitude_jitter": math.pi},
        {"heave": -50.0},
        {"current": MeanderingJet(peak_speed=10.0)},
        {"sonar": Sonar(max_range=1000.0)},
    ):
        env = AUVEnv("GNRON", **kw)
        env.reset(seed=0)
        _, reward, *_ = env.step(np.zeros(2, np.float32))
        assert math.isfinite(reward), kw


# -------------------------------------------------------------------------------- options


@pytest.mark.parametrize("make", [lambda: gym.make("auvbench/GNRON-v0"), lambda: AUVEnv("GNRON")])
def test_reset_options_are_validated(make) -> None:
    env = make()
    with pytest.raises(TypeError, match=re.escape("options['scene']: must be a Scene, got str")):
        env.reset(options={"scene": "garbage"})
    with pytest.raises(ValueError, match="sceen"):
        env.reset(options={"sceen": None})
    with pytest.raises(TypeError, match="options"):
        env.reset(options="scene")
    far = Scene((100.0, 0.0, 0.0), (20.0, 20.0, 15.0), 0.0, 0.0, (), MeanderingJet())
    with pytest.raises(ValueError, match=re.escape("options['scene'].start")):
        env.reset(options={"scene": far})
    # valid: a scene replays, None draws one
    scene = env.unwrapped.task.sample(np.random.default_rng(4))
    obs, info = env.reset(seed=0, options={"scene": scene})
    assert np.array_equal(info["position"], scene.start)
    env.reset(seed=0, options={"scene": None})


def test_vector_reset_options_are_validated() -> None:
    vec = AUVVectorEnv("GNRON", 2)
    with pytest.raises(TypeError, match=re.escape("options['scene']")):
        vec.reset(options={"scene": 3})
    with pytest.raises(ValueError, match="reset_msk"):
        vec.reset(options={"reset_msk": np.ones(2, bool)})
    vec.reset(seed=0, options={"reset_mask": np.ones(2, bool)})


def test_bad_env_arguments_are_type_errors() -> None:
    with pytest.raises(TypeError, match="task"):
        AUVEnv(3)
    with pytest.raises(TypeError, match="num_envs"):
        AUVVectorEnv("GNRON", 2.0)
    with pytest.raises(TypeError, match="sonar_points"):
        AUVVectorEnv("GNRON", 2, sonar_points="False")
    with pytest.raises(TypeError, match="set_task"):
        AUVEnv("GNRON").set_task("GNRON")
    with pytest.raises(TypeError, match="tolerance"):
        AUVVectorEnv("GNRON", 2).set_goal_tolerance("0.5")


# -------------------------------------------------------------------------------- actions


@pytest.mark.parametrize("shape", [(3,), (1, 2), (2, 1), (), (4,)])
def test_single_env_action_must_have_shape_2(shape: tuple[int, ...]) -> None:
    env = AUVEnv("GNRON")
    env.reset(seed=0)
    message = f"action: expected shape (2,), got {shape}"
    with pytest.raises(ValueError, match=re.escape(message)):
        env.step(np.zeros(shape, np.float32))


def test_action_of_strings_is_a_type_error() -> None:
    env = AUVEnv("GNRON")
    env.reset(seed=0)
    with pytest.raises(TypeError, match="action"):
        env.step(["0.1", "0.2"])
    with pytest.raises(TypeError, match="action"):
        env.step([None, 0.0])


@pytest.mark.parametrize(
    ("action", "shown"),
    [
        ([math.inf, 0.0], "[inf, 0.0]"),
        ([0.5, -math.inf], "[0.5, -inf]"),
        ([math.nan, 2.0], "[nan, 2.0]"),
    ],
)
def test_non_finite_action_message_prints_the_value_given(action: list, shown: str) -> None:
    env = AUVEnv("GNRON")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=re.escape(f"action must be finite, got {shown}")):
        env.step(np.asarray(action))


def test_vector_non_finite_action_names_the_slot_and_its_value() -> None:
    vec = AUVVectorEnv("GNRON", 3)
    vec.reset(seed=0)
    actions = np.zeros((3, 2))
    actions[1] = (math.inf, 0.25)
    with pytest.raises(ValueError, match=re.escape("slots [1] got [[inf, 0.25]]")):
        vec.step(actions)


@pytest.mark.parametrize("shape", [(2, 3), (6,), (3, 2, 1), (3,), (1, 2)])
def test_vector_actions_must_have_shape_num_envs_by_2(shape: tuple[int, ...]) -> None:
    vec = AUVVectorEnv("GNRON", 3)
    vec.reset(seed=0)
    message = f"actions: expected shape (3, 2), got {shape}"
    with pytest.raises(ValueError, match=re.escape(message)):
        vec.step(np.zeros(shape, np.float32))
    vec.step(np.zeros((3, 2), np.float32))  # the right shape still steps


def test_sb3_adapter_checks_the_action_shape() -> None:
    venv = AUVSB3VecEnv("GNRON", 3, seed=0)
    venv.reset()
    with pytest.raises(ValueError, match=re.escape("actions: expected shape (3, 2), got (2, 3)")):
        venv.step(np.zeros((2, 3), np.float32))
    _, reward, _, _ = venv.step(np.zeros((3, 2), np.float32))
    assert reward.shape == (3,)


# ----------------------------------------------------------------------- episode order


def _run_to_end(env: gym.Env, action: np.ndarray) -> tuple[bool, bool, dict]:
    for _ in range(1000):
        _, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return terminated, truncated, info
    raise AssertionError("the episode did not end")


@pytest.mark.parametrize("wrapped", [False, True])
@pytest.mark.parametrize(
    ("task", "ended"),
    [(_still(goal_tolerance=0.5), "terminated"), (_still(time_limit=0.3), "truncated")],
)
def test_step_after_the_episode_ended_needs_a_reset(task: Task, ended: str, wrapped: bool) -> None:
    gym.register("auvbench-test/Still-v0", entry_point=AUVEnv, disable_env_checker=False)
    try:
        env = gym.make("auvbench-test/Still-v0", task=task) if wrapped else AUVEnv(task)
        with pytest.raises(ResetNeeded, match="reset"):
            env.step(np.zeros(2, np.float32))
        env.reset(seed=0)
        zero = np.zeros(2, np.float32)
        terminated, truncated, info = _run_to_end(env, zero)
        assert (terminated, truncated) == (ended == "terminated", ended == "truncated")
        message = f"step() called after the episode ended ({ended}); call reset() first"
        for _ in range(2):  # never pays the success bonus again, never runs on
            with pytest.raises(ResetNeeded, match=re.escape(message)):
                env.step(zero)
        env.reset(seed=1)
        assert _run_to_end(env, zero)[:2] == (terminated, truncated)
    finally:
        del gym.registry["auvbench-test/Still-v0"]


def test_reset_needed_is_still_a_runtime_error_for_the_unwrapped_env() -> None:
    with pytest.raises(RuntimeError, match="reset"):
        AUVEnv("GNRON").step(np.zeros(2, np.float32))


def test_vector_disabled_autoreset_needs_a_reset_of_ended_slots() -> None:
    vec = AUVVectorEnv(_still(time_limit=0.3), 2, autoreset_mode=AutoresetMode.DISABLED)
    with pytest.raises(ResetNeeded, match="reset"):
        vec.step(np.zeros((2, 2)))
    vec.reset(seed=0)
    for _ in range(3):
        *_, truncated, _ = vec.step(np.zeros((2, 2)))
    assert truncated.all()
    with pytest.raises(ResetNeeded, match="reset_mask"):
        vec.step(np.zeros((2, 2)))
    vec.reset(options={"reset_mask": np.array([True, True])})
    vec.step(np.zeros((2, 2)))
    # NEXT_STEP autoresets instead
    auto = AUVVectorEnv(_still(time_limit=0.3), 2)
    auto.reset(seed=0)
    for _ in range(10):
        auto.step(np.zeros((2, 2)))


def test_sb3_monitor_and_dummy_vec_env_never_step_an_ended_episode() -> None:
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    venv = DummyVecEnv([lambda: Monitor(AUVEnv(_still(time_limit=0.3))) for _ in range(2)])
    venv.seed(0)
    venv.reset()
    for _ in range(12):  # four episodes of 3 steps each, reset by DummyVecEnv on done
        venv.step(np.zeros((2, 2), np.float32))
    assert [len(m.get_episode_lengths()) for m in venv.envs] == [4, 4]


# ------------------------------------------------------------------------- valid inputs


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("randomize", [True, False])
def test_paper_tasks_build_and_step(env_id: str, randomize: bool) -> None:
    env = gym.make(env_id, randomize=randomize)
    env.action_space.seed(0)
    obs, info = env.reset(seed=0)
    task = env.unwrapped.task
    assert np.all(info["position"] > task.domain_low) and np.all(
        info["position"] < task.domain_high
    )
    for _ in range(20):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs) and math.isfinite(reward)
        if terminated or truncated:
            break


@pytest.mark.parametrize(
    "bound",
    [
        kinematics.SPEED_BOUNDS,
        kinematics.HEAVE_BOUNDS,
        kinematics.MAX_RATE_BOUNDS,
        kinematics.MAX_PITCH_BOUNDS,
        current.CURRENT_SPEED_BOUNDS,
        sonar.MAX_RANGE_BOUNDS,
        tasks.DT_BOUNDS,
        tasks.GOAL_TOLERANCE_BOUNDS,
        tasks.ATTITUDE_JITTER_BOUNDS,
    ],
    ids=lambda b: b.constant,
)
def test_every_bound_is_documented_in_paper_notes(bound: Interval) -> None:
    notes = (Path(__file__).parents[2] / "docs" / "paper-notes.md").read_text()
    section = notes[notes.index("### Input bounds") :]
    row = next((line for line in section.splitlines() if bound.constant in line), None)
    assert row is not None, bound.constant
    assert str(bound) in row, (str(bound), row)


def test_count_bounds_are_documented_in_paper_notes() -> None:
    notes = (Path(__file__).parents[2] / "docs" / "paper-notes.md").read_text()
    section = notes[notes.index("### Input bounds") :]
    for name, value in [
        ("MAX_MAGNITUDE", MAX_MAGNITUDE),
        ("MAX_EPISODE_STEPS", tasks.MAX_EPISODE_STEPS),
        ("MAX_BEAMS", sonar.MAX_BEAMS),
        ("MAX_RANDOM_OBSTACLES", tasks.MAX_RANDOM_OBSTACLES),
        ("MIN_DISTANCE_ACCEPTANCE", tasks.MIN_DISTANCE_ACCEPTANCE),
    ]:
        row = next(line for line in section.splitlines() if name in line)
        assert f"{value:g}" in row.replace(",", "").replace(" ", ""), (name, row)
