"""The approach guard's ablation (``approach_guard=False``, the suites' ``-no-guard`` rows): the
guard is the only thing it removes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from auvbench.baselines.potential_field import MPF
from auvbench.envs.auv_env import AUVEnv
from auvbench.envs.splits import split_scenes
from auvbench.envs.tasks import Task
from auvbench.experiments.evaluate import evaluate
from auvbench.experiments.registry import make_planner
from auvbench.experiments.suites import SuiteCell

CELL = SuiteCell("GNRON", "medium", "paper-jet")
SEEDS = list(range(1_000_000, 1_000_006))


def _holds(task: Task, name: str, **params) -> list[bool]:
    """Per scene, whether the planner's guard held on any step (one single-env episode each)."""
    env = AUVEnv(task)
    out = []
    for seed, scene in zip(SEEDS, split_scenes(*CELL.scene_set, "test"), strict=False):
        obs, _ = env.reset(seed=seed, options={"scene": scene})
        planner = make_planner(name, **params)
        planner.reset(task, seed=seed, scene=scene)
        held, done = False, False
        while not done:
            action = planner.act(obs, env.truth().slot(0))
            held |= bool(planner.last["holding"])
            obs, _, term, trunc, _ = env.step(action)
            done = term or trunc
        out.append(held)
    return out


def _rows(task: Task, name: str, **params) -> list[dict]:
    scenes = split_scenes(*CELL.scene_set, "test")[: len(SEEDS)]
    rows = evaluate(make_planner(name, **params), task, SEEDS, scenes=scenes)
    return [{k: v for k, v in r.items() if "compute" not in k} for r in rows]


@pytest.mark.expensive
@pytest.mark.parametrize("name", ["mpf-vs", "mpf-no-vs"])
def test_without_the_guard_it_never_holds_and_is_named_so(name: str) -> None:
    task = CELL.task()
    assert task.max_rate is not None  # the suites' vehicle: a turn-rate limit, so a guard
    guarded, bare = _holds(task, name), _holds(task, name, approach_guard=False)
    assert not any(bare)
    assert any(guarded)  # the guard acts on some of these scenes
    # make_planner names it by its registry name; the class says what it is
    assert "approach_guard=False" in repr(make_planner(name, approach_guard=False))
    vs = name == "mpf-vs"
    assert MPF(velocity_synthesis=vs, approach_guard=False).name == f"{name}-no-guard"
    # where the guard held the episodes differ; where it never held they are the same
    a, b = _rows(task, name), _rows(task, name, approach_guard=False)
    for held, x, y in zip(guarded, a, b, strict=True):
        assert (x == y) is not held


def test_without_a_turn_rate_limit_the_ablation_changes_nothing() -> None:
    task = dataclasses.replace(CELL.task(), max_rate=None)  # no turning circle: no guard
    assert _rows(task, "mpf-vs") == _rows(task, "mpf-vs", approach_guard=False)
    assert not any(_holds(task, "mpf-vs"))


def test_the_ablation_is_a_parameter_of_every_field_planner() -> None:
    for name in ("apf", "apf-vs", "mpf-vs", "mpf-no-vs"):
        assert make_planner(name, approach_guard=False).approach_guard is False
    assert np.isnan(make_planner("mpf-vs", approach_guard=False)._slot_row(CELL.task())["radius"])
