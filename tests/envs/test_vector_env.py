"""The natively batched env: slot i equals the single env bit for bit (whole episodes, every
autoreset mode), Gymnasium vector-env checks, seeding, and the arrays API that front ends use
(the SB3 adapter's tests: tests/agents/test_sb3_vec_env.py)."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import auvbench  # noqa: F401
from auvbench.envs.auv_env import AUVEnv
from auvbench.envs.schema import slot_view
from auvbench.envs.vector_env import AUVVectorEnv
from tests.helpers import NOISY, SHORT, assert_info_matches, random_actions, same, sonar_points

CASES = [
    ("auvbench/Random-v0", {**SHORT, **NOISY}),  # spheres, boxes, cups; per-slot padding
    ("auvbench/Clutter-v0", SHORT),
    ("auvbench/UTrap-v0", {**SHORT, "randomize": False, "max_rate": None}),
    # the heaviest sensing regime, near the first spheres (many echoes)
    ("auvbench/Clutter-v0", {**SHORT, "sonar": auvbench.envs.Sonar(noise_std=0.5, dropout=0.3)}),
]


def _slot_info(infos: dict[str, Any], i: int) -> dict[str, Any]:
    """Slot i of a batched info, every mask checked True."""
    out = {}
    for key, value in infos.items():
        if key.startswith("_"):
            continue
        assert infos[f"_{key}"][i], key
        out[key] = _slot_info(value, i) if isinstance(value, dict) else value[i]
    return out


@pytest.mark.parametrize(("env_id", "kw"), CASES)
def test_next_step_slots_equal_single_envs_over_episodes(
    env_id: str, kw: dict, backend: str
) -> None:
    n, steps, seed = 3, 120, 11
    acts = random_actions(0, steps, n)
    vec = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)
    assert vec.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    singles = [gym.make(env_id, **kw) for _ in range(n)]
    vobs, vinfo = vec.reset(seed=seed)
    pending = [False] * n
    episodes = [0] * n
    for i, env in enumerate(singles):
        obs, info = env.reset(seed=seed + i)
        assert same({k: v[i] for k, v in vobs.items()}, obs)
        assert_info_matches(_slot_info(vinfo, i), info)
    for t in range(steps):
        if t in (10, 17):  # reset one slot by hand, so the slots' episodes end at different steps
            i = 0 if t == 10 else 2
            vobs, vinfo = vec.reset(options={"reset_mask": np.arange(n) == i})
            obs, info = singles[i].reset()
            pending[i] = False
            assert same({k: v[i] for k, v in vobs.items()}, obs)
            assert_info_matches(_slot_info(vinfo, i), info)
        vobs, vrew, vterm, vtrunc, vinfo = vec.step(acts[t])
        for i, env in enumerate(singles):
            if pending[i]:  # NEXT_STEP: this step resets the slot
                obs, info = env.reset()
                rew, term, trunc = 0.0, False, False
                episodes[i] += 1
            else:
                obs, rew, term, trunc, info = env.step(acts[t, i])
            assert same({k: v[i] for k, v in vobs.items()}, obs), (t, i)
            assert vrew[i] == rew and vterm[i] == term and vtrunc[i] == trunc, (t, i)
            assert_info_matches(_slot_info(vinfo, i), info)
            pending[i] = term or trunc
    assert min(episodes) >= 2, episodes  # the comparison went through autoresets


@pytest.mark.parametrize("mode", [AutoresetMode.SAME_STEP, AutoresetMode.DISABLED])
def test_same_step_and_disabled_modes_equal_single_envs(mode: AutoresetMode) -> None:
    env_id, kw = CASES[0]
    n, steps, seed = 2, 80, 5
    acts = random_actions(1, steps, n)
    vec = AUVVectorEnv("Random", n, autoreset_mode=mode, sonar_points=True, **kw)
    assert vec.metadata["autoreset_mode"] is mode
    singles = [gym.make(env_id, **kw) for _ in range(n)]
    vec.reset(seed=seed)
    for i, env in enumerate(singles):
        env.reset(seed=seed + i)
    ended = 0
    for t in range(steps):
        vobs, vrew, vterm, vtrunc, vinfo = vec.step(acts[t])
        done = vterm | vtrunc
        for i, env in enumerate(singles):
            obs, rew, term, trunc, info = env.step(acts[t, i])
            assert vrew[i] == rew and vterm[i] == term and vtrunc[i] == trunc
            if mode == AutoresetMode.SAME_STEP:
                # as SyncVectorEnv: the final_* keys exist when some slot ended, masked by it
                assert ("final_obs" in vinfo) == done.any()
                if done.any():
                    assert vinfo["_final_obs"][i] == vinfo["_final_info"][i] == done[i]
                if done[i]:
                    ended += 1
                    assert same(vinfo["final_obs"][i], obs)
                    final = _slot_info(vinfo["final_info"], i)
                    assert_info_matches(final, info)
                    assert same(final["sonar_points"], sonar_points(vec.task.sonar, info))
                    obs, info = env.reset()
            assert same({k: v[i] for k, v in vobs.items()}, obs), (t, i)
            assert_info_matches(_slot_info(vinfo, i), info)
            assert same(_slot_info(vinfo, i)["sonar_points"], sonar_points(vec.task.sonar, info))
        if mode == AutoresetMode.SAME_STEP:
            if done.any():  # the slots that did not end hold zeros, as _add_info leaves them
                assert not vinfo["final_info"]["steps"][~done].any()
                assert all(o is None for o in vinfo["final_obs"][~done])
        elif done.any():
            with pytest.raises(RuntimeError, match="reset_mask"):
                vec.step(acts[t])
            vobs, vinfo = vec.reset(options={"reset_mask": done})
            for i in np.flatnonzero(done):
                ended += 1
                obs, info = singles[i].reset()
                assert same({k: v[i] for k, v in vobs.items()}, obs)
                assert_info_matches(_slot_info(vinfo, i), info)
    assert ended >= 3


def test_step_arrays_and_slot_infos_equal_step() -> None:
    # the arrays API (what the SB3 adapter runs on) gives what step() gives, without the dicts
    _, kw = CASES[0]
    n, steps = 3, 60
    acts = random_actions(4, steps, n)
    mode = AutoresetMode.SAME_STEP
    a = AUVVectorEnv("Random", n, autoreset_mode=mode, sonar_points=True, **kw)
    b = AUVVectorEnv("Random", n, autoreset_mode=mode, sonar_points=True, **kw)
    _, info = a.reset(seed=9)
    b.reset(seed=9)
    assert all(same(slot_view(info, i), s) for i, s in enumerate(b.slot_infos()))
    finals = 0
    for t in range(steps):
        obs, rew, term, trunc, info = a.step(acts[t])
        out = b.step_arrays(acts[t])
        assert same(obs, b.observation()) and same(rew, out.reward)
        assert same(term, out.terminated) and same(trunc, out.truncated)
        assert all(same(slot_view(info, i), s) for i, s in enumerate(b.slot_infos()))
        assert same(slot_view(info, 2), b.slot_infos([2])[0])
        assert (out.final is None) == ("final_info" not in info)
        if out.final is not None:
            assert out.final.slots.tolist() == np.flatnonzero(term | trunc).tolist()
            for j, i in enumerate(out.final.slots):
                finals += 1
                assert same(out.final.observation(j), info["final_obs"][i])
                assert same(out.final.slot_info(j), slot_view(info["final_info"], i))
    assert finals >= 3


def test_results_do_not_depend_on_num_envs() -> None:
    acts = random_actions(2, 70, 5)
    runs = []
    for n in (2, 5):
        vec = AUVVectorEnv("Random", n, **SHORT, **NOISY)
        obs, _ = vec.reset(seed=42)
        frames = [obs["sonar"][:2].copy()]
        for t in range(70):
            obs, rew, *_ = vec.step(acts[t, :n])
            frames.append(np.concatenate([obs["sonar"][:2].ravel(), rew[:2]]))
        runs.append(frames)
    assert all(same(a, b) for a, b in zip(*runs, strict=True))
    # different seeds, different slots
    vec = AUVVectorEnv("Random", 2)
    obs, _ = vec.reset(seed=42)
    assert not same(obs["goal"][0], obs["goal"][1])


def test_vector_env_checks() -> None:
    n = 4
    vec = gym.make_vec("auvbench/Clutter-v0", num_envs=n, vectorization_mode="vector_entry_point")
    assert isinstance(vec.unwrapped, AUVVectorEnv) and vec.num_envs == n
    assert vec.spec is not None and vec.spec.id == "auvbench/Clutter-v0"
    single = gym.make("auvbench/Clutter-v0")
    assert vec.single_observation_space == single.observation_space
    assert vec.single_action_space == single.action_space
    assert vec.observation_space == gym.vector.utils.batch_space(single.observation_space, n)
    assert vec.action_space.shape == (n, 2) and vec.action_space.dtype == np.float32
    # reset: same seed, same data; returned arrays are fresh (never reused by later calls)
    obs1, info1 = vec.reset(seed=3)
    assert vec.observation_space.contains(obs1)
    obs2, info2 = vec.reset(seed=3)
    assert same(obs1, obs2) and same(info1, info2) and obs1["sonar"] is not obs2["sonar"]
    vec.action_space.seed(0)
    for _ in range(40):
        action = vec.action_space.sample()
        obs, rew, term, trunc, info = vec.step(action)
        assert vec.observation_space.contains(obs)
        assert rew.shape == (n,) and rew.dtype == np.float64
        assert term.shape == trunc.shape == (n,) and term.dtype == trunc.dtype == np.bool_
        assert info["is_success"].dtype == np.bool_ and info["_is_success"].all()
        assert info["sonar_ranges"].shape == (n, 10, 24) and "sonar_points" not in info
    assert same(obs1, obs2)  # untouched by the steps
    assert vec.unwrapped.np_random_seed == (3, 4, 5, 6)
    # Gymnasium's vector wrappers read the declared autoreset mode
    stats = gym.wrappers.vector.RecordEpisodeStatistics(
        gym.make_vec(
            "auvbench/GNRON-v0", num_envs=2, vectorization_mode="vector_entry_point", time_limit=2.0
        )  # fmt: skip
    )
    stats.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for _ in range(25):
            *_, info = stats.step(np.zeros((2, 2), np.float32))
    assert list(stats.length_queue) == [20, 20]
    with pytest.raises(TypeError, match="bogus"):
        AUVVectorEnv("GNRON", 2, bogus=1)
    with pytest.raises(ValueError, match="num_envs"):
        AUVVectorEnv("GNRON", 0)
    with pytest.raises(RuntimeError, match="reset"):
        AUVVectorEnv("GNRON", 1).step(np.zeros((1, 2)))
    with pytest.raises(ValueError, match="finite"):
        vec.step(np.full((n, 2), np.nan))


def test_episode_seeds_reproduce_reseeded_single_envs() -> None:
    counter = {0: iter(range(100, 200)), 1: iter(range(500, 600))}
    vec = AUVVectorEnv("Clutter", 2, episode_seeds=lambda i: next(counter[i]), time_limit=1.0)
    obs, info = vec.reset()
    assert info["episode_seed"].tolist() == [100, 500]
    for _ in range(11):  # ten steps end the episode, the eleventh resets (NEXT_STEP)
        obs, *_, info = vec.step(np.zeros((2, 2), np.float32))
    assert info["episode_seed"].tolist() == [101, 501]
    ref, _ = AUVEnv("Clutter", time_limit=1.0).reset(seed=501)
    assert same({k: v[1] for k, v in obs.items()}, ref)


def test_gymnasium_sync_vector_env_merges_single_env_infos() -> None:
    # every info value has a fixed shape, so SyncVectorEnv can stack the slots' infos
    env = gym.vector.SyncVectorEnv([lambda: gym.make("auvbench/Clutter-v0") for _ in range(3)])
    env.reset(seed=0)
    for _ in range(5):
        _, _, _, _, infos = env.step(env.action_space.sample())
    assert infos["sonar_ranges"].shape == (3, 10, 24) and infos["position"].shape == (3, 3)


def test_per_slot_scenes_equal_single_envs_on_those_scenes() -> None:
    """``options["scenes"]``: each reset slot starts on its own scene (None: it draws one), as
    the single env reset with ``options["scene"]`` on the same seed; the rest keep running."""
    n, seed = 4, 21
    other = gym.make("auvbench/UTrap-v0").unwrapped
    given = [other.task.sample(np.random.default_rng(s)) for s in (101, 102, 103)]
    per_slot = [given[0], None, given[1], given[2]]
    vec = AUVVectorEnv("UTrap", n)
    vobs, vinfo = vec.reset(seed=seed, options={"scenes": per_slot})
    acts = random_actions(1, 30, n)
    singles = []
    for i in range(n):
        env = gym.make("auvbench/UTrap-v0")
        opts = None if per_slot[i] is None else {"scene": per_slot[i]}
        obs, info = env.reset(seed=seed + i, options=opts)
        assert same({k: v[i] for k, v in vobs.items()}, obs), i
        assert_info_matches(_slot_info(vinfo, i), info)
        singles.append(env)
    assert vec.truth().scenes[0] is given[0] and vec.truth().scenes[3] is given[2]
    for t in range(30):
        if t == 12:  # slot 1 restarts on a scene of its own; the others' entries are ignored
            mask = np.arange(n) == 1
            scenes = [given[2], given[0], None, given[1]]
            vobs, _ = vec.reset(seed=[None, 7, None, None],
                                options={"reset_mask": mask, "scenes": scenes})  # fmt: skip
            obs, _ = singles[1].reset(seed=7, options={"scene": given[0]})
            assert same({k: v[1] for k, v in vobs.items()}, obs)
            assert vec.truth().scenes[3] is given[2]  # untouched
        vobs, vrew, *_ = vec.step(acts[t])
        for i, env in enumerate(singles):
            obs, rew, *_ = env.step(acts[t, i])
            assert same({k: v[i] for k, v in vobs.items()}, obs) and vrew[i] == rew, (t, i)
    with pytest.raises(ValueError, match="not both"):
        vec.reset(options={"scene": given[0], "scenes": per_slot})
    with pytest.raises(ValueError, match=r"options\['scenes'\] must hold 4"):
        vec.reset(options={"scenes": per_slot[:3]})
    with pytest.raises(TypeError, match=r"options\['scenes'\]\[1\]"):
        vec.reset(options={"scenes": [given[0], "scene", None, None]})
