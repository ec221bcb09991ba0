"""The step-output schema: every front end reports exactly the declared keys, with the declared
kinds, dtypes and shapes, and its views agree with each other bit for bit."""

from __future__ import annotations

import re

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import auvbench  # noqa: F401
from auvbench.envs import schema
from auvbench.envs.auv_env import AUVEnv
from auvbench.envs.physics import Batch
from auvbench.envs.reward import REWARD_TERMS
from auvbench.envs.schema import INFO_FIELDS, OPTIONAL_FIELDS, Kind
from auvbench.envs.vector_env import AUVVectorEnv
from tests.helpers import same

SPEC_KEYS = ("success", "collision", "position", "time", "distance_to_goal", "min_clearance",
             "reward_terms")  # fmt: skip
PYTHON = {np.bool_: bool, np.int64: int, np.float64: float}


def _check_slot(info: dict, fields: tuple, task) -> None:
    """``info`` is the single env's form of ``fields``: keys in order, Python numbers, own
    arrays of the declared dtype and shape, a dict of floats for the terms."""
    assert list(info) == [f.name for f in fields]
    for f in fields:
        value = info[f.name]
        if f.kind is Kind.NUMBER:
            assert type(value) is PYTHON[f.dtype], f.name
        elif f.kind is Kind.ARRAY:
            assert isinstance(value, np.ndarray) and value.flags.owndata, f.name
            assert value.dtype == f.dtype and value.shape == f.shape(task), f.name
        elif f.kind is Kind.TERMS:
            assert list(value) == list(f.terms) == list(REWARD_TERMS)
            assert all(type(v) is float for v in value.values())
        else:
            assert isinstance(value, np.ndarray) and value.ndim == 2 and value.shape[1] == 3


def _check_batched(infos: dict, fields: tuple, task, n: int) -> None:
    """``infos`` is the vector-env form of ``fields``: keys in order, then a True mask each."""
    names = [f.name for f in fields]
    assert list(infos) == names + [f"_{k}" for k in names]
    for f in fields:
        value = infos[f.name]
        assert infos[f"_{f.name}"].dtype == np.bool_ and infos[f"_{f.name}"].all()
        if f.kind is Kind.TERMS:
            assert list(value) == list(f.terms) + [f"_{t}" for t in f.terms]
            for t in f.terms:
                assert value[t].dtype == f.dtype and value[t].shape == (n,)
                assert value[f"_{t}"].all()
        else:
            assert value.dtype == f.dtype, f.name
            assert value.shape == (n, *f.shape(task)), f.name


def test_the_spec_keys_are_declared_once() -> None:
    names = [f.name for f in INFO_FIELDS + OPTIONAL_FIELDS]
    assert len(set(names)) == len(names)
    assert set(SPEC_KEYS) <= set(names)
    assert all(f.doc for f in INFO_FIELDS + OPTIONAL_FIELDS)
    doc = " ".join(AUVEnv.__doc__.split())
    assert all(f"``{f.name}``" in doc for f in INFO_FIELDS)  # the class docstring lists them


@pytest.mark.parametrize("env_id", ["auvbench/Clutter-v0", "auvbench/Random-v0"])
def test_single_env_info_follows_the_schema(env_id: str) -> None:
    env = gym.make(env_id, time_limit=2.0)
    _, info = env.reset(seed=0)
    _check_slot(info, INFO_FIELDS, env.unwrapped.task)
    rng = np.random.default_rng(0)
    for _ in range(25):
        *_, term, trunc, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        _check_slot(info, INFO_FIELDS, env.unwrapped.task)
        if term or trunc:
            _, info = env.reset()


def test_vector_env_info_follows_the_schema() -> None:
    n = 3
    seeds = iter(range(100, 200))
    vec = AUVVectorEnv("Random", n, autoreset_mode=AutoresetMode.SAME_STEP, sonar_points=True,
                       episode_seeds=lambda i: next(seeds), time_limit=1.0)  # fmt: skip
    fields = INFO_FIELDS + OPTIONAL_FIELDS
    assert vec.info_fields == fields
    _, infos = vec.reset(seed=0)
    _check_batched(infos, fields, vec.task, n)
    ended = 0
    for _ in range(12):  # the 10th step ends every episode (1 s)
        *_, infos = vec.step(np.zeros((n, 2), np.float32))
        final = {k: v for k, v in infos.items() if "final" in k}
        _check_batched({k: v for k, v in infos.items() if k not in final}, fields, vec.task, n)
        for i, slot in enumerate(vec.slot_infos()):
            _check_slot(slot, fields, vec.task)
            assert same(schema.slot_view(infos, i), slot)
        if final:
            ended += 1
            assert list(final) == ["final_obs", "_final_obs", "final_info", "_final_info"]
            # Gymnasium's _add_info order: each key followed by its mask
            names = [k for f in fields for k in (f.name, f"_{f.name}")]
            assert list(final["final_info"]) == names
            for i in range(n):
                _check_slot(schema.slot_view(final["final_info"], i), fields, vec.task)
    assert ended == 1
    vec.sonar_points = False  # the optional keys follow the env's settings
    assert [f.name for f in vec.info_fields] == [f.name for f in INFO_FIELDS] + ["episode_seed"]


def test_slot_view_of_the_batched_record_is_the_single_env_form() -> None:
    env = AUVEnv("Random")
    scenes = [env.task.sample(np.random.default_rng(s)) for s in range(3)]
    batch = Batch.start(env.task, scenes, [np.random.default_rng(s) for s in range(3)])
    batch.step(np.random.default_rng(1).uniform(-1, 1, (3, 2)))
    values = schema.batched(batch)
    for i in range(3):
        assert same(schema.slot_view(values, i), schema.slot_info(batch, i))
        assert same(schema.slot_info(batch, i), batch.info(i))
    rows = np.array([2, 0])
    part = schema.batched(batch, rows)
    assert all(same(schema.slot_view(part, k), batch.info(int(i))) for k, i in enumerate(rows))
    full = schema.expand(part, rows, 3)
    assert same(schema.slot_view(full, 2), batch.info(2))
    assert not full["steps"][1] and not full["_steps"][1] and full["_reward_terms"][0]
    with pytest.raises(KeyError, match=re.escape("'bogus' is not a key of the step output")):
        schema.slot_view({**values, "bogus": np.zeros(3)}, 0)
    with pytest.raises(KeyError, match="not optional"):
        schema.fields(["success"])
