"""The SB3 adapter (:class:`~auvbench.agents.sb3_vec_env.AUVSB3VecEnv`): env i equals a
``DummyVecEnv`` of single envs bit for bit, SB3's ``VecEnv`` contract, PPO trains on it, and it
reaches the vector env through its public API only."""

from __future__ import annotations

import ast
import inspect
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import auvbench  # noqa: F401
from auvbench.agents import sb3_vec_env
from auvbench.agents.sb3_vec_env import AUVSB3VecEnv
from auvbench.envs.auv_env import AUVEnv
from tests.helpers import NOISY, SHORT, assert_info_matches, random_actions, same, sonar_points


def _dummy(task: str, n: int, seed: int, **kw: Any):
    from stable_baselines3.common.vec_env import DummyVecEnv

    venv = DummyVecEnv([lambda: AUVEnv(task, **kw) for _ in range(n)])
    venv.seed(seed)
    return venv


@pytest.mark.expensive
def test_sb3_adapter_equals_dummy_vec_env(backend: str) -> None:
    n, steps, seed = 3, 100, 7
    kw = {**SHORT, **NOISY}
    native = AUVSB3VecEnv("Random", n, seed, step_infos="all", sonar_points=True, **kw)
    dummy = _dummy("Random", n, seed, **kw)
    acts = random_actions(3, steps, n)
    assert same(native.reset(), dummy.reset())
    for a, b in zip(native.reset_infos, dummy.reset_infos, strict=True):
        assert_info_matches(a, b)
    ends = 0
    for t in range(steps):
        o1, r1, d1, i1 = native.step(acts[t])
        o2, r2, d2, i2 = dummy.step(acts[t])
        assert same(o1, o2) and same(r1, r2) and same(d1, d2)
        assert all(v.flags.c_contiguous for v in o1.values())
        for a, b in zip(i1, i2, strict=True):
            assert a.keys() - {"sonar_points"} == b.keys()
            assert_info_matches(a, b)
            assert same(a["sonar_points"], sonar_points(native.task.sonar, b))
            assert a["TimeLimit.truncated"] == b["TimeLimit.truncated"]
            if "terminal_observation" in b:
                ends += 1
                assert same(a["terminal_observation"], b["terminal_observation"])
        for a, b in zip(native.reset_infos, dummy.reset_infos, strict=True):
            assert_info_matches(a, b)
    assert ends >= 6


def test_sb3_adapter_contract() -> None:
    from stable_baselines3.common.vec_env import VecEnv, VecMonitor, VecNormalize

    venv = AUVSB3VecEnv("auvbench/GNRON-v0", 2, seed=0, time_limit=1.5)
    assert isinstance(venv, VecEnv) and venv.num_envs == 2 and venv.render_mode is None
    assert venv.observation_space == AUVEnv("GNRON").observation_space
    assert venv.get_attr("task") == [venv.task, venv.task]
    assert venv.get_attr("num_envs", indices=[1]) == [2]
    assert venv.env_is_wrapped(gym.Wrapper) == [False, False]
    assert not venv.has_attr("no_such_attribute")
    with pytest.raises(ValueError, match="all at once"):
        venv.set_attr("sonar_points", True, indices=[0])
    venv.set_attr("sonar_points", False)
    obs = venv.reset()
    assert venv.seed(5) == [5, 6]
    again = venv.reset()
    assert not same(obs, again)  # seeds 5, 6 differ from 0, 1 ...
    assert same(again, AUVSB3VecEnv("GNRON", 2, seed=5, time_limit=1.5).reset())  # ... once
    monitor = VecMonitor(venv, info_keywords=("is_success", "collision"))
    monitor.reset()
    for t in range(16):
        _, rew, done, infos = monitor.step(np.zeros((2, 2), np.float32))
        assert rew.dtype == np.float32 and done.dtype == np.bool_
        if t < 14:
            assert not done.any() and infos[0] == {"TimeLimit.truncated": False}
        if t == 14:  # 1.5 s: the 15th step truncates both episodes
            assert done.all()
            for info in infos:
                assert info["TimeLimit.truncated"] and info["is_success"] is False
                assert info["episode"]["l"] == 15 and "terminal_observation" in info
                assert set(info["terminal_observation"]) == set(obs)
    with pytest.raises(ValueError, match="step_infos"):
        AUVSB3VecEnv("GNRON", 1, step_infos="some")
    norm = VecNormalize(AUVSB3VecEnv("GNRON", 2, seed=1), norm_obs_keys=["goal", "current"])
    norm.reset()
    norm.step(np.zeros((2, 2), np.float32))


def test_ppo_trains_on_the_native_vec_env() -> None:
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    venv = AUVSB3VecEnv("GNRON", 4, seed=0, time_limit=2.0)
    model = PPO("MultiInputPolicy", venv, n_steps=16, batch_size=32, n_epochs=1, seed=0,
                device="cpu", policy_kwargs={"net_arch": [16]})  # fmt: skip
    model.learn(total_timesteps=128)
    assert model.num_timesteps == 128 and len(model.ep_info_buffer) == 0
    assert len(model.ep_success_buffer) == 4  # the 20-step episodes of the 4 envs ended once


def test_the_adapter_uses_no_private_name_of_another_object() -> None:
    # only its own (and SB3's VecEnv base's) private members: the vector env's public API
    tree = ast.parse(inspect.getsource(sb3_vec_env))
    private = [
        ast.unparse(node)
        for node in ast.walk(tree)
        if isinstance(node, ast.Attribute)
        and node.attr.startswith("_")
        and not node.attr.startswith("__")
        and not (isinstance(node.value, ast.Name) and node.value.id == "self")
    ]
    assert private == []
