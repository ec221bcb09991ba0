"""PPO settings: the packaged YAML, strict validation naming the field, schedules as data."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from auvbench.agents.config import (
    DEFAULT_HYPERPARAMS,
    ConfigError,
    PPOConfig,
    Schedule,
    from_mapping,
    load_config,
    read_yaml,
)
from auvbench.agents.venvs import build_task
from auvbench.envs.tasks import TASKS, RewardWeights


def _yaml(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "hp.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("task", sorted(TASKS))
@pytest.mark.parametrize("quick", [False, True])
def test_packaged_file_resolves_for_every_task(task: str, quick: bool) -> None:
    cfg = load_config(task, quick=quick)
    # Every minibatch is full: the batch size divides the rollout buffer (SB3 warns of a
    # truncated last minibatch otherwise; that it fits at all, PPOConfig checks itself).
    assert (cfg.n_steps * cfg.n_envs) % cfg.batch_size == 0
    # The run evaluates (its curve and checkpoint choice have a point), also in the quick budget.
    assert 0 < cfg.eval_freq <= cfg.total_timesteps
    if quick:
        assert cfg.total_timesteps <= 10_000


def test_packaged_default_section_sets_every_field() -> None:
    """The file documents every setting; a field added to PPOConfig must be added there too."""
    default = read_yaml(DEFAULT_HYPERPARAMS)["default"]
    assert sorted(default) == sorted(f.name for f in dataclasses.fields(PPOConfig))


def test_layers_apply_in_order(tmp_path: Path) -> None:
    path = _yaml(
        tmp_path,
        "default: {n_epochs: 3, gamma: 0.9}\nUTrap: {n_epochs: 5}\nquick: {gamma: 0.8}\n",
    )
    assert load_config("GNRON", path).n_epochs == 3
    assert load_config("auvbench/UTrap-v0", path).n_epochs == 5
    cfg = load_config("UTrap", path, quick=True, overrides={"n_epochs": 7})
    assert (cfg.n_epochs, cfg.gamma) == (7, 0.8)


@pytest.mark.parametrize(
    ("text", "named"),
    [
        ("GNRON: {learning_rte: 0.001}\n", "GNRON.learning_rte: unknown field"),
        ("default: {n_steps: '256'}\n", "default.n_steps: expected an integer"),
        ("default: {n_envs: true}\n", "default.n_envs: expected an integer"),
        ("default: {n_steps: 256.0}\n", "default.n_steps: expected an integer"),
        ("default: {gamma: fast}\n", "default.gamma: expected a real number, got 'fast'"),
        ("default: {ortho_init: 1}\n", "default.ortho_init: expected a bool, got 1"),
        ("default: {activation: sigmoid}\n", "default.activation: expected one of"),
        ("default: {net_arch: {pi: [64, x], vf: [64]}}\n", "default.net_arch.pi[1]"),
        ("default: {norm_obs_keys: goal}\n", "default.norm_obs_keys: expected"),
        (
            "default: {learning_rate: {schedule: cosine, start: 0.001}}\n",
            "default.learning_rate.schedule: expected one of 'linear', 'constant'",
        ),
        (
            "default: {clip_range: {schedule: linear, start: 0.2, stop: 0.0}}\n",
            "default.clip_range.stop: unknown field",
        ),
        ("Pong: {n_epochs: 3}\n", "Pong: unknown section"),
        ("[1, 2]\n", "expected a mapping of sections"),
    ],
)
def test_bad_yaml_is_refused_naming_the_field(tmp_path: Path, text: str, named: str) -> None:
    with pytest.raises(ConfigError, match=named.replace("[", r"\[").replace("]", r"\]")):
        load_config("GNRON", _yaml(tmp_path, text))


@pytest.mark.parametrize(
    ("overrides", "named"),
    [
        ({"gamma": 1.5}, "gamma: must be in"),
        ({"n_steps": 0}, "n_steps: must be > 0"),
        ({"learning_rate": -1e-3}, "learning_rate: must be > 0"),
        (
            {"learning_rate": {"schedule": "linear", "start": 1e-3, "end": -1.0}},
            "learning_rate.end",
        ),
        ({"batch_size": 10_000, "n_steps": 64, "n_envs": 2}, "batch_size: 10000 exceeds"),
        ({"net_arch": {"pi": [64]}}, "net_arch: needs exactly"),
        ({"norm_obs_keys": ["sonar", "speed"]}, r"norm_obs_keys\[1\]: unknown observation key"),
        ({"env": {"randomize": False}}, "env.randomize"),
        ({"target_kl": float("nan")}, "target_kl: must be finite"),
        ({"n_eval_episodes": 101}, "n_eval_episodes: at most 100"),
    ],
)
def test_out_of_range_values_are_refused(overrides: dict, named: str) -> None:
    with pytest.raises(ConfigError, match=named):
        load_config("GNRON", overrides=overrides)


def test_yaml_tags_never_build_objects(tmp_path: Path) -> None:
    """Only literals: a Python tag is a YAML error (safe_load), never a call."""
    marker = tmp_path / "ran"
    text = f"default: {{learning_rate: !!python/object/apply:pathlib.Path.touch [{marker}]}}\n"
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config("GNRON", _yaml(tmp_path, text))
    assert not marker.exists()


def test_schedule_is_data_and_callable() -> None:
    cfg = load_config(
        "GNRON",
        overrides={
            "learning_rate": {"schedule": "linear", "start": 3e-4, "end": 1e-4},
            "clip_range": {"schedule": "constant", "start": 0.1},
        },
    )
    lr = cfg.learning_rate
    assert isinstance(lr, Schedule)
    # SB3 passes the remaining progress: 1 at the start, 0 at the end.
    assert lr(1.0) == pytest.approx(3e-4) and lr(0.0) == pytest.approx(1e-4)
    assert lr(0.5) == pytest.approx(2e-4)
    assert cfg.clip_range(0.3) == 0.1
    assert cfg.to_dict()["learning_rate"] == {"schedule": "linear", "start": 3e-4, "end": 1e-4}


def test_round_trip_through_plain_data() -> None:
    cfg = load_config("UTrap").replace(
        learning_rate={"schedule": "linear", "start": 1e-3, "end": 0.0},
        env={"goal_tolerance": 0.05, "reward": {"success": 100.0}},
    )
    assert from_mapping(cfg.to_dict()) == cfg


def test_env_overrides_reach_the_task_and_bad_ones_name_the_field() -> None:
    cfg = load_config(
        "GNRON",
        overrides={"env": {"goal_tolerance": 0.1, "reward": {"success": 80.0}, "start": [1, 1, 1]}},
    )
    task = build_task("GNRON", cfg)
    assert task.goal_tolerance == 0.1
    assert task.reward == RewardWeights(success=80.0)
    assert task.start == (1.0, 1.0, 1.0)
    with pytest.raises(ConfigError, match="goal_tolerence"):
        build_task("GNRON", cfg.replace(env={"goal_tolerence": 0.1}))
    with pytest.raises(ConfigError, match="env.reward.sucess"):
        build_task("GNRON", cfg.replace(env={"reward": {"sucess": 1.0}}))
    with pytest.raises(ConfigError, match="goal_tolerance"):
        build_task("GNRON", cfg.replace(env={"goal_tolerance": -1.0}))
