"""SAC, TD3 and RecurrentPPO beside PPO: equal budgets, sizes counted before building, safe
save/load and checkpoints per algorithm, LSTM state per vehicle, any SB3 model in evaluate."""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

import auvbench
from auvbench.agents import AgentPlanner, load_config, save_safe
from auvbench.agents.algos import ALGORITHMS, build_model, optimizers, parameter_count
from auvbench.agents.checkpoint import read_checkpoint, save_checkpoint
from auvbench.agents.config import ALGOS, ConfigError, hyperparams_file, read_yaml
from auvbench.agents.safe_io import MANIFEST_FILE, ObsNormalizer, SafeFormatError, write_manifest
from auvbench.agents.venvs import make_train_venv, vec_normalize
from auvbench.envs import EVAL_SEEDS, AUVEnv
from auvbench.envs.rollout import rollout
from auvbench.experiments.cli import CliError
from tests.helpers import majority_of_three, success_rate, tiny_task

#: Fields that fix a run's budget and evaluation protocol: the same for every algorithm.
BUDGET = (
    "total_timesteps", "eval_freq", "n_eval_episodes", "select", "stop_success",
    "stop_patience", "checkpoint_freq", "env", "curriculum",
)  # fmt: skip

SMALL_NET = {
    "ppo": {"pi": [16], "vf": [16]},
    "recurrentppo": {"pi": [16], "vf": [16]},
    "sac": {"pi": [16], "qf": [16]},
    "td3": {"pi": [16], "qf": [16]},
}


def small_config(algo: str, **overrides):
    """The quick budget of ``algo`` with a small net (fast to build and to update)."""
    extra = {"lstm_hidden_size": 8} if algo == "recurrentppo" else {}
    return load_config(
        "GNRON", algo=algo, quick=True,
        overrides={"net_arch": SMALL_NET[algo], "curriculum": None, **extra, **overrides},
    )  # fmt: skip


@functools.cache
def trained_model(algo: str, steps: int = 256):
    """A model of ``algo`` after ``steps`` training steps on GNRON (its updates made), with its
    training ``VecNormalize``: trained once per process and shared by the tests that read it
    (none trains it further or changes it; they share an ``xdist_group``, :func:`per_algo`)."""
    cfg = (
        small_config(algo, learning_starts=64)
        if ALGORITHMS[algo].off_policy
        else small_config(algo, n_steps=64, batch_size=64)
    )
    task = auvbench.envs.make_task("GNRON")
    venv = vec_normalize(make_train_venv(task, cfg, 0), cfg, training=True)
    model = build_model(venv, cfg, 0)
    model.learn(steps)
    return model, venv, cfg


def per_algo(algos) -> list:  # noqa: ANN001
    """``algo`` cases of the tests that read :func:`trained_model`, one ``xdist_group`` an
    algorithm, so that one worker trains each model once."""
    return [pytest.param(a, marks=pytest.mark.xdist_group(f"trained_model-{a}")) for a in algos]


def test_every_algorithm_has_the_same_budget_and_evaluation_protocol() -> None:
    """Equal budgets: for every task (and the quick budget) the budget fields of the four
    hyperparameter files resolve to the same values."""
    from auvbench.envs.tasks import TASKS

    for task in TASKS:
        for quick in (False, True):
            budgets = {
                algo: {k: getattr(load_config(task, algo=algo, quick=quick), k) for k in BUDGET}
                for algo in ALGOS
            }
            assert all(b == budgets["ppo"] for b in budgets.values()), (task, quick, budgets)
    for algo in ALGOS:  # every file has every section
        assert set(read_yaml(hyperparams_file(algo))) == set(read_yaml(hyperparams_file("ppo")))


@pytest.mark.parametrize("algo", ALGOS)
def test_parameter_count_is_that_of_the_built_policy(algo: str) -> None:
    env = AUVEnv(auvbench.envs.make_task("GNRON"))
    extra = [{}]
    if algo == "recurrentppo":
        extra += [{"enable_critic_lstm": False, "n_lstm_layers": 2},
                  {"shared_lstm": True, "enable_critic_lstm": False}]  # fmt: skip
    for more in extra:
        cfg = small_config(algo, **more)
        model = build_model(env, cfg, 0)
        built = sum(p.numel() for p in model.policy.state_dict().values())
        kwargs = cfg.policy_kwargs()
        assert parameter_count(algo, env.observation_space, env.action_space, kwargs) == built


def test_config_errors_name_the_field() -> None:
    with pytest.raises(ConfigError, match="net_arch: needs exactly the keys 'pi' and 'qf'"):
        load_config("GNRON", algo="sac", overrides={"net_arch": {"pi": [8], "vf": [8]}})
    with pytest.raises(ConfigError, match=r"override\.n_epochs: unknown field"):
        load_config("GNRON", algo="td3", overrides={"n_epochs": 3})
    with pytest.raises(ConfigError, match="tau: must be in"):
        load_config("GNRON", algo="sac", overrides={"tau": 1.5})
    with pytest.raises(ConfigError, match="shared_lstm"):
        load_config("GNRON", algo="recurrentppo", overrides={"shared_lstm": True})
    with pytest.raises(ConfigError, match="algo: unknown algorithm 'dqn'"):
        load_config("GNRON", algo="dqn")


def test_cli_params_are_yaml_literals_checked_against_the_algorithm() -> None:
    from auvbench.experiments.cli.train import parse_params

    got = parse_params(["learning_rate=1e-3", "net_arch={pi: [32], qf: [32]}"], "sac")
    assert got == {"learning_rate": 1e-3, "net_arch": {"pi": [32], "qf": [32]}}
    with pytest.raises(CliError, match=r"-params\.n_epochs: unknown field"):
        parse_params(["n_epochs=3"], "sac")  # a PPO field
    with pytest.raises(CliError, match=r"-params\.batch_size: expected an integer"):
        parse_params(["batch_size=big"], "ppo")
    with pytest.raises(CliError, match="expected KEY=VALUE"):
        parse_params(["gamma"], "ppo")


def _observations(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    env = AUVEnv(auvbench.envs.make_task("GNRON"))
    env.observation_space.seed(seed)
    rows = [env.observation_space.sample() for _ in range(n)]
    return {k: np.stack([r[k] for r in rows]) for k in rows[0]}


@pytest.mark.parametrize("algo", per_algo(ALGOS))
def test_safe_round_trip_gives_identical_actions(algo: str, tmp_path: Path) -> None:
    """A trained model saved in the safe format and loaded back acts exactly as the model (the
    recurrent one over a sequence, state and episode starts included); tampering is refused."""
    model, venv, cfg = trained_model(algo)
    folder = save_safe(
        tmp_path / "agent", model.policy, cfg.policy_kwargs(),
        ObsNormalizer.from_vec_normalize(venv), algo=algo,
    )  # fmt: skip
    loaded, live = AgentPlanner(folder), AgentPlanner.from_model(model, venv)
    assert loaded.name == live.name == algo
    assert json.loads((folder / "agent.json").read_text())["algo"] == algo
    state_a = state_b = None
    for step in range(4):
        obs = _observations(70, seed=step)  # more rows than one block
        starts = np.arange(70) % (step + 2) == 0
        a, state_a = loaded.predict(obs, state_a, starts, deterministic=True)
        b, state_b = live.predict(obs, state_b, starts, deterministic=True)
        assert a.shape == (70, 2) and np.array_equal(a, b)
        if ALGORITHMS[algo].recurrent:
            assert state_a[0].shape == (1, 70, 8)
            assert all(np.array_equal(x, y) for x, y in zip(state_a, state_b, strict=True))
        else:
            assert state_a is None
    # a modified file is refused, naming it
    policy = folder / "policy.pt"
    data = bytearray(policy.read_bytes())
    data[len(data) // 2] ^= 0xFF
    policy.write_bytes(bytes(data))
    with pytest.raises(SafeFormatError, match="policy.pt: SHA-256 mismatch"):
        AgentPlanner(folder)


@pytest.mark.parametrize("algo", per_algo(["sac", "td3", "recurrentppo"]))
def test_agent_of_another_algorithm_is_refused(algo: str, tmp_path: Path) -> None:
    """An agent.json that claims another algorithm (manifest forged to match) is refused before
    any policy is built: the policy class does not match."""
    model, venv, cfg = trained_model(algo)
    folder = save_safe(tmp_path / "a", model.policy, cfg.policy_kwargs(), algo=algo)
    meta = json.loads((folder / "agent.json").read_text())
    meta["algo"] = "ppo"
    (folder / "agent.json").write_text(json.dumps(meta))
    manifest = json.loads((folder / MANIFEST_FILE).read_text())
    write_manifest(folder, list(manifest["sha256"]))
    with pytest.raises(SafeFormatError, match="unsupported policy class"):
        AgentPlanner(folder)
    with pytest.raises(SafeFormatError, match="a ppo agent has a MultiInputActorCriticPolicy"):
        save_safe(tmp_path / "b", model.policy, cfg.policy_kwargs(), algo="ppo")


@pytest.mark.parametrize("algo", per_algo(ALGOS))
def test_checkpoint_round_trip_restores_every_optimizer(algo: str, tmp_path: Path) -> None:
    """A checkpoint of a trained model restores the policy, every optimizer (SAC: also the
    learned entropy coefficient) and the step counters into a freshly built model; a checkpoint
    of another algorithm is refused."""
    model, venv, cfg = trained_model(algo)
    folder = save_checkpoint(tmp_path, model, venv)
    saved = read_checkpoint(folder, 0, None, algo)
    fresh_venv = vec_normalize(make_train_venv(auvbench.envs.make_task("GNRON"), cfg, 0), cfg, True)
    fresh = build_model(fresh_venv, cfg, 0)
    saved.restore(fresh, fresh_venv)
    a, b = model.policy.state_dict(), fresh.policy.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    mine, theirs = optimizers(model), optimizers(fresh)
    assert set(mine) == set(theirs) == set(saved.optimizer)
    for name in mine:
        x, y = mine[name].state_dict(), theirs[name].state_dict()
        assert x["state"] and x["param_groups"] == y["param_groups"]
        assert all(torch.equal(x["state"][i][k], y["state"][i][k])
                   for i in x["state"] for k in x["state"][i])  # fmt: skip
    assert (fresh.num_timesteps, fresh._n_updates) == (model.num_timesteps, model._n_updates)
    if algo == "sac":
        assert torch.equal(fresh.log_ent_coef, model.log_ent_coef)
    other = "ppo" if algo != "ppo" else "sac"
    with pytest.raises(SafeFormatError, match=f"algo: '{algo}', but the run trains {other}"):
        read_checkpoint(folder, 0, None, other)


@pytest.mark.xdist_group("trained_model-recurrentppo")
def test_recurrent_state_is_carried_per_vehicle_and_reset_at_episode_start() -> None:
    """RecurrentPPO through the one rollout: N vehicles at once give exactly the episodes of one
    vehicle after another (the LSTM state is per slot and reset when a slot's episode starts),
    and each episode equals that seed played alone (a fresh state)."""
    model, venv, _ = trained_model("recurrentppo")
    planner = AgentPlanner.from_model(model, venv)
    task = auvbench.envs.make_task("GNRON")
    seeds = EVAL_SEEDS[:5]
    one = rollout(planner, task, seeds, num_envs=1, max_steps=60)
    many = rollout(planner, task, seeds, num_envs=3, max_steps=60)
    alone = rollout(planner, task, seeds[3:4], num_envs=1, max_steps=60)
    for a, b in zip(one, many, strict=True):
        assert np.array_equal(a.positions, b.positions)
    assert np.array_equal(one[3].positions, alone[0].positions)

    # the memory matters: without episode starts (state never reset) the 4th episode differs
    class NoStarts:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return planner.predict(obs, state, None, deterministic)

    carried = rollout(NoStarts(), task, seeds, num_envs=1, max_steps=60)
    assert not np.array_equal(carried[3].positions, one[3].positions)


class PredictOnly:
    """An object with SB3's ``predict`` and nothing else (no reset, no check_task)."""

    def __init__(self, inner) -> None:
        self.inner = inner

    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        return self.inner.predict(observation, state, episode_start, deterministic)


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_sb3_model_and_predict_only_object_evaluate_like_the_planner(algo: str) -> None:
    """A model trained with SB3's own API on ``gym.make("auvbench/Clutter-v0")`` (raw Dict
    observations, no VecNormalize) goes straight into ``auvbench.evaluate``, and so does an
    object that has only ``predict``: both give the records of the equivalent planner
    (:meth:`AgentPlanner.from_model`), which do not depend on the number of vehicles."""
    from stable_baselines3 import PPO, SAC

    env = gym.make("auvbench/Clutter-v0")
    if algo == "ppo":
        model = PPO("MultiInputPolicy", env, n_steps=64, batch_size=64, seed=0, device="cpu",
                    policy_kwargs={"net_arch": [16]})  # fmt: skip
    else:
        model = SAC("MultiInputPolicy", env, learning_starts=32, seed=0, device="cpu",
                    policy_kwargs={"net_arch": [16]})  # fmt: skip
    model.learn(128)
    seeds = EVAL_SEEDS[:6]
    planner = AgentPlanner.from_model(model)
    expected = auvbench.evaluate(planner, "Clutter", seeds, num_envs=6)

    def same(rows):
        drop = ("compute_us_per_step",)  # measured time
        strip = [{k: v for k, v in r.items() if k not in drop} for r in rows]
        want = [{k: v for k, v in r.items() if k not in drop} for r in expected]
        return all(
            a.keys() == b.keys()
            and all(a[k] == b[k] or (math.isnan(a[k]) and math.isnan(b[k])) for k in a)
            for a, b in zip(strip, want, strict=True)
        )

    assert same(auvbench.evaluate(model, "Clutter", seeds, num_envs=6))
    assert same(auvbench.evaluate(model, "auvbench/Clutter-v0", seeds, num_envs=2))
    assert same(auvbench.evaluate(PredictOnly(planner), "Clutter", seeds, num_envs=6))
    assert any(r["steps"] > 1 for r in expected)  # the episodes were flown


def test_a_zip_of_any_algorithm_loads_with_trust_pickle(tmp_path: Path) -> None:
    """``AgentPlanner`` reads the algorithm from an SB3 zip (a SAC zip once failed in
    ``PPO.load``) and acts as the model."""
    from stable_baselines3 import SAC

    env = gym.make("auvbench/GNRON-v0")
    model = SAC("MultiInputPolicy", env, seed=0, device="cpu", policy_kwargs={"net_arch": [8]})
    model.save(tmp_path / "sac.zip")
    planner = AgentPlanner(tmp_path / "sac.zip", trust_pickle=True, vecnormalize=False)
    assert planner.name == "sac"
    obs = _observations(5)
    assert np.array_equal(planner.predict(obs)[0], AgentPlanner.from_model(model).predict(obs)[0])


# --------------------------------------------------------------------------- learning oracles


def tiny_reach_task():
    """The tiny still-water task of ``test_train`` with the goal 4 m ahead, 8 s, and the start
    heading within +-90 deg: flying straight on (an untrained policy) misses the goal at most
    headings; turning towards it wins."""
    return dataclasses.replace(
        tiny_task(), goal=(4.0, 0.0, 0.0), time_limit=8.0, attitude_jitter=math.pi / 2
    )


#: Settings that learn the tiny reach task in 6,000 steps, chosen so that each training seed
#: passes with margin, since one seed's bytes differ between hosts (measured on this 2-core
#: machine, seeds 0-5, success on the 20 evaluation episodes: SAC 100% on each seed, 25-29 CPU
#: s each (at 4,000 steps 100/75/100/100/100% on seeds 0-4); TD3 with action noise
#: 0.5: 100/100/100/90/100/100%, 18-20 CPU s (at 4,000 steps and noise 0.3, the settings
#: before, 85/90/0/0/85%: a coin toss on another host); untrained 0%).
OFF_POLICY_ORACLE = {
    "curriculum": None, "eval_freq": 0, "checkpoint_freq": 0, "n_envs": 2, "gamma": 0.95,
    "norm_reward": False, "total_timesteps": 6000, "net_arch": {"pi": [64, 64], "qf": [64, 64]},
    "learning_starts": 300, "batch_size": 128, "learning_rate": 1e-3, "buffer_size": 20000,
    "gradient_steps": 2,
}  # fmt: skip
#: RecurrentPPO on the same task: 20,480 steps, a small LSTM (16 units, the critic without its
#: own), a high learning rate and 4 epochs over one 512-step batch per rollout (the update is
#: what costs: the packaged 64-unit LSTMs over 10 epochs run at ~190 steps per CPU second). On
#: the shared 2-core machine, seeds 0-4: 85/100/100/100/80% success, 11-14 CPU s each; untrained
#: 0%. (8,000 steps of the packaged settings: 20%.)
RECURRENT_ORACLE = {
    "curriculum": None, "eval_freq": 0, "checkpoint_freq": 0, "n_envs": 4, "n_steps": 128,
    "batch_size": 512, "n_epochs": 4, "gamma": 0.95, "learning_rate": 3e-3, "norm_reward": False,
    "lstm_hidden_size": 16, "enable_critic_lstm": False, "net_arch": {"pi": [32], "vf": [32]},
    "total_timesteps": 20480,
}  # fmt: skip
ORACLES = {
    "sac": {**OFF_POLICY_ORACLE, "ent_coef": 0.02},
    "td3": {**OFF_POLICY_ORACLE, "action_noise": 0.5},
    "recurrentppo": RECURRENT_ORACLE,
}


@pytest.mark.expensive
@pytest.mark.parametrize("algo", sorted(ORACLES))
def test_short_run_beats_the_untrained_policy(algo: str, tmp_path: Path) -> None:
    """The oracle that each algorithm learns at all through the whole pipeline (envs, replay,
    normalisation, export, safe load, rollout): a short run on the tiny still-water task
    succeeds on >= 70% of 20 evaluation episodes for at least 2 of 3 training seeds
    (:func:`~tests.conftest.majority_of_three`), the untrained policy on <= 10%. (PPO's is
    ``test_train.test_training_reaches_the_goal_and_the_untrained_policy_does_not``.)"""
    from auvbench.agents import train

    torch.set_num_threads(1)
    task = tiny_reach_task()
    cfg = load_config("Tiny", algo=algo, quick=True, overrides=ORACLES[algo])
    seeds = EVAL_SEEDS[:20]
    untrained = AgentPlanner.from_model(build_model(AUVEnv(task), cfg, 0))
    assert success_rate(untrained, task, seeds) <= 0.1

    def trained(seed: int) -> tuple[bool, float]:
        result = train(task, seed, config=cfg, algo=algo, out=tmp_path / str(seed),
                       vec="native", verbose=0, progress_bar=False)  # fmt: skip
        rate = success_rate(AgentPlanner(result.agent_dir), task, seeds)
        return rate >= 0.7, rate

    majority_of_three(trained)
