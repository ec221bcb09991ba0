"""Custom scenes from a dict or YAML file, and the task behind a user's registered env id."""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import auvbench  # noqa: F401  (registers the ids)
from auvbench.envs import (
    EVAL_SEEDS,
    Cuboid,
    Sphere,
    Task,
    UniformCurrent,
    UShape,
    env_task,
    task_from_dict,
    task_from_yaml,
    task_to_dict,
    task_to_yaml,
)
from auvbench.envs._validate import FieldTypeError
from auvbench.envs.obstacles import euler_to_rotation
from auvbench.envs.rollout import rollout
from auvbench.envs.tasks import TASKS, make_task

SCENE_YAML = """\
name: MyScene
start: [0, 0, 0]
goal: [18, 16, 10]
randomize: false
max_rate: null
obstacles:
  - {type: Sphere, center: [9, 8, 5], radius: 1.5, influence: 4}
  - {type: cuboid, center: [4, 10, 4], half_extents: [1, 2, 1], yaw: 0.5}
  - {type: UShape, center: [14, 2, 8], opening: [0, 1, 0], inner_width: 3}
current: {type: UniformCurrent, vector: [0.2, -0.1, 0]}
planner_params:
  apf: {l1: 1.5, l2: 2.5, d_o: 2.0}
  mpf: {l1: 2.0, l2: 3.0, a: 0.5, d_o: 3.0}
sonar: {max_range: 12}
"""


def test_yaml_scene_builds_the_task_it_describes(tmp_path: Path) -> None:
    path = tmp_path / "scene.yaml"
    path.write_text(SCENE_YAML)
    task = task_from_yaml(path)
    expected = Task(
        name="MyScene",
        start=(0.0, 0.0, 0.0),
        goal=(18.0, 16.0, 10.0),
        randomize=False,
        max_rate=None,
        obstacles=(
            Sphere((9.0, 8.0, 5.0), 1.5, influence=4.0),
            Cuboid((4.0, 10.0, 4.0), (1.0, 2.0, 1.0), euler_to_rotation(0.5, 0.0, 0.0)),
            UShape((14.0, 2.0, 8.0), (0.0, 1.0, 0.0), inner_width=3.0),
        ),
        current=UniformCurrent((0.2, -0.1, 0.0)),
        planner_params={
            "apf": {"l1": 1.5, "l2": 2.5, "d_o": 2.0},
            "mpf": {"l1": 2.0, "l2": 3.0, "a": 0.5, "d_o": 3.0},
        },
        sonar=task_from_dict({}).sonar.__class__(max_range=12.0),
    )
    assert task == expected and hash(task) == hash(expected)


@pytest.mark.parametrize("name", sorted(TASKS))
def test_round_trip_of_every_registered_task(name: str, tmp_path: Path) -> None:
    task = make_task(name)
    assert task_from_dict(task_to_dict(task)) == task
    again = task_from_yaml(task_to_yaml(task, tmp_path / f"{name}.yaml"))
    assert again == task and type(again) is type(task) and hash(again) == hash(task)


def test_round_trip_of_a_custom_scene(tmp_path: Path) -> None:
    path = tmp_path / "scene.yaml"
    path.write_text(SCENE_YAML)
    task = task_from_yaml(path)
    assert task_from_yaml(task_to_yaml(task, tmp_path / "copy.yaml")) == task


def test_base_gives_the_defaults_of_a_registered_task() -> None:
    task = task_from_dict({"base": "UTrap", "name": "MyTrap", "goal": [20, 20, 14]})
    utrap = make_task("UTrap")
    assert task == utrap.replace(name="MyTrap", goal=(20.0, 20.0, 14.0))
    assert task_from_dict({}).name == "Custom" and task_from_dict({}).obstacles == ()


def test_a_planner_runs_on_the_scene_with_the_file_s_parameters(tmp_path: Path) -> None:
    path = tmp_path / "scene.yaml"
    path.write_text(SCENE_YAML)
    task = task_from_yaml(path)
    apf = auvbench.make_planner("apf")
    apf.reset(task, seed=0)
    assert (apf.params.l1, apf.params.l2, apf.params.d_o) == (1.5, 2.5, 2.0)
    (ep,) = rollout(auvbench.make_planner("mpf-vs"), task, [0])
    assert ep.info["success"] and not ep.info["collision"]
    assert np.allclose(ep.positions[0], task.start)
    assert np.linalg.norm(ep.positions[-1] - np.array(task.goal)) < 0.1


@pytest.mark.parametrize(
    ("data", "error", "named"),
    [
        ({"goal": [1, 2]}, ValueError, "scene: Custom.goal: must have 3 components"),
        ({"speeed": 1.0}, TypeError, "scene: unknown key(s) ['speeed']"),
        ({"base": "Nope"}, ValueError, "scene.base"),
        ({"obstacles": [{"type": "cone"}]}, ValueError, "scene.obstacles[0].type"),
        (
            {"obstacles": [{"type": "sphere", "center": [5, 5, 5], "radius": -1}]},
            ValueError,
            "scene.obstacles[0]: Sphere.radius",
        ),
        (
            {"obstacles": [{"type": "sphere", "center": [5, 5, 5], "raduis": 1}]},
            TypeError,
            "scene.obstacles[0]: unknown key(s) ['raduis']",
        ),
        (
            {
                "obstacles": [
                    {
                        "type": "cuboid",
                        "center": [5, 5, 5],
                        "half_extents": [1, 1, 1],
                        "yaw": 0.1,
                        "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
                    }
                ]
            },
            ValueError,
            "scene.obstacles[0]: give rotation or yaw/pitch/roll",
        ),  # fmt: skip
        ({"obstacles": {"type": "sphere"}}, FieldTypeError, "scene.obstacles: must be a list"),
        ({"current": {"type": "UniformCurrent", "speed": 1}}, TypeError, "scene.current"),
        ({"sonar": {"max_range": "far"}}, FieldTypeError, "scene.sonar: Sonar.max_range"),
        ({"planner_params": {"mpf": {"l1": math.inf}}}, ValueError, "['mpf']['l1']"),
        ({"start": [19.5, 19.5, 14], "base": "GNRON"}, ValueError, "GNRON.start"),
        ([1, 2], FieldTypeError, "scene: must be a mapping"),
    ],
)
def test_errors_name_the_field(data: object, error: type, named: str) -> None:
    with pytest.raises(error) as exc:
        task_from_dict(data)  # type: ignore[arg-type]
    assert named in str(exc.value)


def test_yaml_errors_name_the_file(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text("obstacles: [{type: sphere, center: [5, 5, 5], radius: 0}]\n")
    with pytest.raises(ValueError, match=r"bad\.yaml\.obstacles\[0\]: Sphere\.radius"):
        task_from_yaml(path)
    path.write_text("goal: [1, 2\n")
    with pytest.raises(ValueError, match=r"bad\.yaml: not valid YAML"):
        task_from_yaml(path)


def test_env_task_of_a_user_registered_id() -> None:
    task = task_from_dict({"name": "Mine", "obstacles": [
        {"type": "sphere", "center": [10, 10, 7], "radius": 1.0}]})  # fmt: skip
    gym.register(id="test_scenes/Mine-v0", entry_point="auvbench.envs:AUVEnv",
                 kwargs={"task": task}, max_episode_steps=30)  # fmt: skip
    gym.register(id="test_scenes/Kw-v0", entry_point="auvbench.envs.auv_env:AUVEnv",
                 kwargs={"task": "UTrap", "speed": 2.0})  # fmt: skip
    gym.register(id="test_scenes/Fn-v0", entry_point=lambda: gym.make("auvbench/Clutter-v0"))
    try:
        assert env_task("test_scenes/Mine-v0") == (task, 30)
        assert env_task("test_scenes/Mine-v0", dt=0.2)[0] == task.replace(dt=0.2)
        assert env_task("test_scenes/Kw-v0") == (make_task("UTrap", speed=2.0), None)
        assert env_task("test_scenes/Fn-v0")[0] == make_task("Clutter")
        assert env_task("auvbench/GNRON-v0", randomize=False)[0] == make_task(
            "GNRON", randomize=False
        )
        with pytest.raises(FieldTypeError, match="not an auvbench env.*CartPoleEnv"):
            env_task("CartPole-v1")
        with pytest.raises(KeyError, match="unknown task 'test_scenes/None-v0'"):
            env_task("test_scenes/None-v0")
        with pytest.raises(FieldTypeError, match="task_id"):
            env_task(3)  # type: ignore[arg-type]
    finally:
        for env_id in ("test_scenes/Mine-v0", "test_scenes/Kw-v0", "test_scenes/Fn-v0"):
            gym.registry.pop(env_id, None)


def test_evaluate_accepts_a_user_registered_id() -> None:
    task = make_task("GNRON", randomize=True).replace(name="Mine")
    gym.register(id="test_scenes/Eval-v0", entry_point="auvbench.envs:AUVEnv",
                 kwargs={"task": task}, max_episode_steps=40)  # fmt: skip
    try:
        seeds = EVAL_SEEDS[:3]
        rows = auvbench.evaluate("mpf-vs", "test_scenes/Eval-v0", seeds)
        # the same episodes as the task itself, cut at the registration's 40 steps
        cut = rollout(auvbench.make_planner("mpf-vs"), task, seeds, max_steps=40)
        assert [r["steps"] for r in rows] == [e.steps for e in cut] == [40, 40, 40]
        assert [r["path_length"] for r in rows] == [e.info["path_length"] for e in cut]
        full = auvbench.evaluate("mpf-vs", task, seeds)
        assert [r["success"] for r in full] == [True] * 3
        with pytest.raises(TypeError, match="not an auvbench env"):
            auvbench.evaluate("apf", "CartPole-v1", seeds)
    finally:
        gym.registry.pop("test_scenes/Eval-v0", None)
