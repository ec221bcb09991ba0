"""Planner parameters come from the task's data (``Task.planner_params``), never its name."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import auvbench  # noqa: F401  (registers the ids)
from auvbench.baselines import APF, MPF, FieldParams
from auvbench.baselines.potential_field import MODELS, PAPER_PARAMS
from auvbench.envs import Sphere, Task
from auvbench.envs._validate import FieldTypeError
from auvbench.envs.rollout import rollout
from auvbench.envs.tasks import (
    PAPER_PLANNER_PARAMS,
    PLANNER_MODELS,
    PlannerParams,
    clutter,
    gnron,
    make_task,
    utrap,
)
from auvbench.experiments.registry import make_planner


def params_on(planner: APF | MPF, task: Task) -> FieldParams:
    planner.reset(task, seed=0)
    assert planner.params is not None
    return planner.params


def test_models_agree_with_the_planners() -> None:
    assert PLANNER_MODELS == MODELS


def test_paper_tasks_carry_the_paper_table() -> None:
    # the SPEC section 4 table, typed out again here (not read from the code under test)
    assert gnron().planner_params == {
        "apf": {"l1": 2.0, "l2": 3.0, "d_o": 3.0, "m": 2.0, "R": 0.5},
        "mpf": {"l1": 2.0, "l2": 3.0, "a": 0.5, "d_o": 3.0, "m": 2.0, "R": 0.5},
    }
    assert utrap().planner_params == {
        "apf": {"l1": 0.01, "l2": 5.0, "d_o": 5.0, "m": 2.0, "R": 1.0},
        "mpf": {"l1": 2.0, "l2": 3.0, "a": 0.5, "d_o": 3.0, "m": 2.0, "R": 1.0},
    }
    assert clutter().planner_params["mpf"] == {"l1": 2.8, "l2": 2.8, "a": 1.5, "d_o": 6.0, "m": 2}
    for name in ("GNRON", "UTrap", "Clutter"):
        for model in MODELS:
            assert PAPER_PARAMS[model][name] == PAPER_PLANNER_PARAMS[name][model]
    assert make_task("Random").planner_params == {}


def test_a_custom_scene_under_a_paper_name_gets_its_own_parameters() -> None:
    # a one-sphere scene called "GNRON" but carrying no parameters: the defaults, each
    # obstacle's own d_o (before, the name picked GNRON's gains)
    task = Task(name="GNRON", obstacles=(Sphere((10.0, 10.0, 7.0), 1.0, influence=4.0),))
    assert params_on(make_planner("apf"), task) == FieldParams(d_o=None)
    own = task.replace(planner_params={"apf": {"l1": 0.5, "d_o": 2.5}, "mpf": {"a": 1.0}})
    assert params_on(make_planner("apf"), own) == FieldParams(l1=0.5, d_o=2.5)
    assert params_on(make_planner("mpf-vs"), own) == FieldParams(a=1.0)
    # the planner's own keyword parameters override the task's
    assert params_on(make_planner("apf", l1=0.7), own) == FieldParams(l1=0.7, d_o=2.5)


def test_a_renamed_paper_task_keeps_its_parameters_and_flies_the_same() -> None:
    task = utrap().replace(randomize=False, max_rate=None)
    renamed = task.replace(name="MyTrap")
    assert params_on(make_planner("apf"), renamed).l1 == 0.01
    paths = {}
    for name in ("apf", "mpf-vs"):
        (a,) = rollout(make_planner(name), task, [0])
        (b,) = rollout(make_planner(name), renamed, [0])
        assert np.array_equal(a.positions, b.positions)
        paths[name] = a.positions
    # the same scene with another parameter table flies another path
    table = {"apf": {**PAPER_PLANNER_PARAMS["UTrap"]["apf"], "l1": 2.0}}
    (c,) = rollout(make_planner("apf"), renamed.replace(planner_params=table), [0], max_steps=200)
    assert not np.array_equal(c.positions, paths["apf"][: len(c.positions)])


def test_planner_params_through_gym_make() -> None:
    env = gym.make("auvbench/Clutter-v0", planner_params={"mpf": {"l1": 3.5, "d_o": 5.0}})
    task = env.unwrapped.task
    assert isinstance(task.planner_params, PlannerParams)
    assert params_on(make_planner("mpf-vs"), task) == FieldParams(l1=3.5, d_o=5.0)
    assert "apf" not in task.planner_params  # replace swaps the whole table
    env.close()


def test_planner_params_frozen_and_hashable() -> None:
    a = gnron()
    b = gnron()
    assert a == b and hash(a) == hash(b)
    assert hash(a) != hash(a.replace(planner_params={}))
    with pytest.raises(TypeError):
        a.planner_params["mpf"]["l1"] = 9.0  # type: ignore[index]
    with pytest.raises(TypeError):
        a.planner_params["apf"] = {}  # type: ignore[index]
    assert a.planner_params.to_dict() == PAPER_PLANNER_PARAMS["GNRON"]


@pytest.mark.parametrize(
    ("value", "error", "named"),
    [
        ({"MPF": {"l1": 2.0}}, ValueError, "GNRON.planner_params: unknown model 'MPF'"),
        ({"mpf": {"l1": float("nan")}}, ValueError, "GNRON.planner_params['mpf']['l1']"),
        ({"mpf": {"l1": "2"}}, FieldTypeError, "GNRON.planner_params['mpf']['l1']"),
        ({"mpf": 2.0}, FieldTypeError, "GNRON.planner_params['mpf']"),
        ([("mpf", {})], FieldTypeError, "GNRON.planner_params"),
    ],
)
def test_invalid_planner_params_name_the_field(value: object, error: type, named: str) -> None:
    with pytest.raises(error) as exc:
        gnron().replace(planner_params=value)
    assert named in str(exc.value)


def test_unknown_or_invalid_parameter_in_the_task_is_named_at_reset() -> None:
    task = gnron().replace(planner_params={"mpf": {"lambda1": 2.0}})
    with pytest.raises(TypeError, match=r"GNRON.planner_params\['mpf'\]: unknown .*lambda1"):
        make_planner("mpf-vs").reset(task, seed=0)
    task = gnron().replace(planner_params={"apf": {"l1": -1.0}})
    with pytest.raises(ValueError, match=r"GNRON.planner_params\['apf'\]: FieldParams.l1"):
        make_planner("apf").reset(task, seed=0)


def test_tasks_with_planner_params_pickle_and_copy() -> None:
    import copy
    import pickle

    task = gnron().replace(planner_params={"mpf": {"l1": 4.0, "d_o": None}})
    for again in (pickle.loads(pickle.dumps(task)), copy.deepcopy(task)):
        assert again == task and hash(again) == hash(task)
        assert isinstance(again.planner_params, PlannerParams)
