"""The envs of a training run: the task a config trains on, the training and evaluation envs, and
their ``VecEnv`` layouts (``dummy``, ``subproc``, ``native``) and normalisation.

A training env is ``AUVEnv`` -> :class:`~auvbench.agents.curriculum.GoalTolerance` ->
:class:`~auvbench.agents.seeding.TrainSeeds` -> SB3 ``Monitor``; an evaluation env is
``AUVEnv`` -> :class:`~auvbench.agents.seeding.EvalSeeds` -> ``Monitor``, its episodes the
first ``n_eval_episodes`` of a fixed seed list, spread over at most :data:`MAX_EVAL_ENVS` envs
the way SB3's ``evaluate_policy`` counts them, so they do not depend on the number of envs.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor, VecNormalize

from auvbench.agents.config import AgentConfig, ConfigError
from auvbench.agents.curriculum import GoalTolerance
from auvbench.agents.sb3_vec_env import AUVSB3VecEnv
from auvbench.agents.seeding import EvalSeeds, NativeEvalSeeds, NativeTrainSeeds, TrainSeeds
from auvbench.envs.auv_env import AUVEnv
from auvbench.envs.splits import FamilyTask, MixedFamilyTask
from auvbench.envs.tasks import VALIDATION_SEEDS, RewardWeights, Task, make_task


def env_overrides(env: dict[str, Any]) -> dict[str, Any]:
    """Task overrides from the config's literal ``env`` mapping (lists -> tuples, ``reward``
    mapping -> :class:`RewardWeights`)."""
    out: dict[str, Any] = {}
    for key, value in env.items():
        if key == "reward" and isinstance(value, dict):
            names = {f.name for f in dataclasses.fields(RewardWeights)}
            unknown = sorted(set(value) - names)
            if unknown:
                raise ConfigError(f"env.reward.{unknown[0]}: unknown field; valid: {sorted(names)}")
            value = RewardWeights(**value)
        elif isinstance(value, list):
            value = tuple(value)
        out[key] = value
    return out


def build_task(task: str | Task, cfg: AgentConfig) -> Task:
    """The training task: ``task`` with the config's ``env`` overrides, in the randomised form.

    :raises ConfigError: an unknown or invalid override (naming it), or a non-randomised task.
    """
    overrides = env_overrides(cfg.env)
    try:
        if isinstance(task, str):
            built = make_task(task, **overrides)
        else:
            built = task.replace(**overrides) if overrides else task
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"env: {exc}") from None
    if not built.randomize:
        raise ConfigError(f"env.randomize: {built.name} must be trained in the randomised form")
    return built


def held_out_task(task: Task, split: str) -> Task:
    """The task an evaluation during training plays: a family task's scenes of ``split``
    (``validation``, for the learning curve and the checkpoint choice: a training run never
    draws a test scene), or any other task itself (its evaluation and validation seeds keep
    those episodes apart)."""
    if isinstance(task, FamilyTask | MixedFamilyTask):
        return task.replace(split=split)
    return task


#: Step-info keys that the Monitor writes into the per-episode CSV.
MONITOR_KEYS = ("episode_seed", "is_success", "collision", "closest_approach", "goal_tolerance")


def make_train_env(task: Task, entropy: Sequence[int], monitor_file: str | None = None) -> gym.Env:
    """One training env: ``AUVEnv`` -> :class:`~auvbench.agents.curriculum.GoalTolerance` ->
    :class:`TrainSeeds` -> SB3 ``Monitor`` (module-level, so a ``functools.partial`` of it
    pickles for ``SubprocVecEnv``)."""
    env = TrainSeeds(GoalTolerance(AUVEnv(task)), entropy)
    return Monitor(env, monitor_file, info_keywords=MONITOR_KEYS)


def make_eval_env(task: Task, seeds: Sequence[int], monitor: bool = True) -> gym.Env:
    """One evaluation env: ``AUVEnv`` -> :class:`EvalSeeds` -> ``Monitor`` (unless
    ``monitor=False``: a ``VecMonitor`` outside does its work)."""
    env = EvalSeeds(AUVEnv(task), seeds)
    return Monitor(env) if monitor else env


def vec_normalize(venv: Any, cfg: AgentConfig, training: bool) -> Any:
    """``venv`` normalised as the config says (``training=False``: statistics frozen, rewards
    not normalised; an evaluation env gets its statistics from training)."""
    return VecNormalize(
        venv,
        training=training,
        norm_obs=cfg.norm_obs,
        norm_reward=cfg.norm_reward and training,
        norm_obs_keys=None if cfg.norm_obs_keys is None else list(cfg.norm_obs_keys),
        clip_obs=cfg.clip_obs,
        clip_reward=cfg.clip_reward,
        gamma=cfg.gamma,
    )


def make_train_venv(
    task: Task,
    cfg: AgentConfig,
    seed: int,
    vec: str = "dummy",
    salt: int = 0,
    monitor_dir: Path | None = None,
) -> Any:
    """The raw training ``VecEnv`` (``n_envs`` envs; no normalisation yet).

    :param vec: ``"dummy"`` (one process), ``"subproc"`` (one process per env) or ``"native"``
        (one :class:`~auvbench.agents.sb3_vec_env.AUVSB3VecEnv` stepping every env in one batch,
        with the same training seeds as the others, a ``VecMonitor`` writing the episode CSV,
        and curriculum tolerance changes that apply to running episodes at once).
    :param salt: mixed into each env's seed generator (the step count a resumed run starts at).
    """
    if vec == "native":
        draws = NativeTrainSeeds(seed, cfg.n_envs, salt)
        native = AUVSB3VecEnv(task, cfg.n_envs, episode_seeds=draws)
        monitor = None if monitor_dir is None else str(monitor_dir / f"train_{salt}_native")
        return VecMonitor(native, monitor, info_keywords=MONITOR_KEYS)
    fns = []
    for rank in range(cfg.n_envs):
        monitor = None
        if monitor_dir is not None:
            monitor = str(monitor_dir / f"train_{salt}_{rank}")
        fns.append(functools.partial(make_train_env, task, (seed, rank, salt), monitor))
    if vec == "dummy":
        return DummyVecEnv(fns)
    if vec == "subproc":
        return SubprocVecEnv(fns)
    raise ValueError(f"vec must be 'dummy', 'subproc' or 'native', got {vec!r}")


#: Most envs of the evaluation VecEnv (one batched policy call steps them all).
MAX_EVAL_ENVS = 10


def eval_seed_chunks(seeds: Sequence[int], n_envs: int) -> list[tuple[int, ...]]:
    """Split ``seeds`` over ``n_envs`` envs as SB3's ``evaluate_policy`` counts episodes (env
    ``i`` runs ``(n + i) // n_envs`` of them), in order; an env with none gets ``seeds[0]``
    (it steps, but ``evaluate_policy`` does not count it)."""
    n, chunks, at = len(seeds), [], 0
    for i in range(n_envs):
        k = (n + i) // n_envs
        chunks.append(tuple(seeds[at : at + k]) or (seeds[0],))
        at += k
    return chunks


def make_eval_venv(
    task: Task, cfg: AgentConfig, vec: str = "dummy", seeds: Sequence[int] = VALIDATION_SEEDS
) -> Any:
    """An evaluation ``VecEnv`` over ``seeds[:n_eval_episodes]``: up to
    :data:`MAX_EVAL_ENVS` envs, each running its share of the seeds in order (so the episodes do
    not depend on the number of envs), normalised with statistics that
    :class:`~auvbench.agents.callbacks.SeededEvalCallback` copies from training (never
    updated). With ``vec="native"`` the envs are one batched
    :class:`~auvbench.agents.sb3_vec_env.AUVSB3VecEnv` (slot ``i`` running chunk ``i`` by
    :class:`~auvbench.agents.seeding.NativeEvalSeeds`: the same episodes, faster), wrapped like
    the training envs (a ``VecMonitor``), as SB3's statistics sync requires."""
    seeds = tuple(seeds[: max(cfg.n_eval_episodes, 1)])
    chunks = eval_seed_chunks(seeds, min(len(seeds), MAX_EVAL_ENVS))
    if vec == "native":
        native = AUVSB3VecEnv(task, len(chunks), episode_seeds=NativeEvalSeeds(chunks))
        return vec_normalize(VecMonitor(native), cfg, training=False)
    venv = DummyVecEnv([functools.partial(make_eval_env, task, c) for c in chunks])
    return vec_normalize(venv, cfg, training=False)


def _unwrapped(venv: Any) -> Any:
    """The ``VecEnv`` inside the ``VecNormalize`` and ``VecMonitor`` wrappers of ``venv``."""
    while isinstance(venv, (VecNormalize, VecMonitor)):
        venv = venv.venv
    return venv


def rewind_eval_venv(venv: Any) -> None:
    """Start every env of an evaluation ``VecEnv`` (:func:`make_eval_venv`) over at its first
    seed."""
    raw = _unwrapped(venv)
    if isinstance(raw, AUVSB3VecEnv):
        raw.vector_env.episode_seeds.rewind()
    else:
        raw.env_method("rewind")


def rekey_train_venv(venv: Any, seed: int, salt: int) -> None:
    """Re-key the training seeds of a training ``VecEnv`` (any layout of
    :func:`make_train_venv`, normalised or not) as if it had been made with ``salt``: the envs'
    next episodes are those of a resumed run that starts at step ``salt``.

    :param venv: the training ``VecEnv`` (``VecNormalize`` and ``VecMonitor`` unwrapped here).
    :param seed: the run seed.
    :param salt: the step count the session starts at.
    """
    raw = _unwrapped(venv)
    if isinstance(raw, AUVSB3VecEnv):
        raw.vector_env.episode_seeds = NativeTrainSeeds(seed, raw.num_envs, salt)
    else:
        raw.env_method("set_salt", salt)
