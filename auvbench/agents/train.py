"""PPO training on the randomised form of a task: seeded, logged, checkpointed and resumable.

One run = one task x one seed, in one folder ``<out>/<task>__ppo__<seed>/``::

    run.json            resolved config, exact command, git commit, versions, timings, resumes
    tb/                 TensorBoard logs (``tensorboard --logdir <run>/tb``)
    monitor/            per-episode training records (SB3 Monitor CSV, with each episode's seed)
    checkpoints/<N>/    the resume points, in a safe format (nothing is unpickled on resume;
                        :mod:`auvbench.agents.checkpoint`): policy.pt and optimizer.pt
                        (state_dicts), vecnormalize.npz (statistics), state.json (step
                        count, update count, ...), curriculum.json with a curriculum,
                        manifest.json (SHA-256 of each); every checkpoint_freq steps and at
                        the end, each written under <N>.tmp and renamed when complete
    eval/               evaluations.npz (SB3 EvalCallback) and eval_curve.csv (ours, see below)
                        on the evaluation seeds: the learning curve, for monitoring only
    validation/         the same on the validation seeds: checkpoint choice and early stop
    model.zip           final SB3 model     } for your own SB3 use: pickles, which nothing
    vecnormalize.pkl    final VecNormalize  } here reads (PPOPlanner only with trust_pickle)
    best/<N>/           with ``select: best``: each new best validated policy (safe format, with
                        best.json), at its step N; the last one is the run's best
    last/               with ``select: best``: the final policy (safe format)
    agent/              the exported agent in the safe format (:mod:`auvbench.agents.safe_io`):
                        the final policy, or with ``select: best`` a copy of ``best/``

Seeds. ``seed`` seeds Python, NumPy and torch (``set_random_seed``) and the policy. Training
episodes reset with seeds drawn by :class:`TrainSeeds` from a generator keyed on the run seed, the
env's rank and the step count at which the (re)started training began; every one is below
:data:`~auvbench.envs.tasks.TRAIN_SEED_LIMIT`, so none is an evaluation seed. The evaluation env
resets with the first ``n_eval_episodes`` of :data:`~auvbench.envs.tasks.EVAL_SEEDS`, in order,
at every evaluation (:class:`EvalSeeds`, rewound by :class:`SeededEvalCallback`): that is the
learning curve, and nothing reads it during training. A second evaluation, on the first
``n_eval_episodes`` of :data:`~auvbench.envs.tasks.VALIDATION_SEEDS`, chooses the exported
checkpoint (``select: best``) and stops early (``stop_success``), so no choice made in training
ever sees an evaluation episode. Neither evaluation touches the training's random streams: the
agents are the same with or without them.

Curriculum. With ``config.curriculum`` the training envs start at its ``start`` tolerance and
tighten it as the training success rate allows (:mod:`auvbench.agents.curriculum`); the
evaluation env always uses the task's own tolerance. The tolerance in force is logged to
TensorBoard and to each evaluation row (``train_goal_tolerance``), and is restored on resume.

Resume. ``train(..., resume=True)`` continues from the newest complete ``checkpoints/<N>/``,
checked file by file before anything is built (:func:`~auvbench.agents.checkpoint.read_checkpoint`:
tensors, JSON and plain arrays only). The model is built as a fresh run builds it
(:func:`make_model`, seeded with the run seed) and the checkpoint's state loaded into it, which is
what SB3's ``PPO.load`` did with the pickle checkpoints of earlier versions, random streams
included; those pickles (``checkpoints/ppo_<N>_steps.zip``) are never read. The resumed session's
envs start new episodes with fresh training seeds (keyed on ``N``).
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import json
import math
import platform
import re
import shlex
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from auvbench.agents.checkpoint import (
    SavedCheckpoint,
    checkpoint_callback_class,
    latest_checkpoint,
    pickle_checkpoints,
    read_checkpoint,
    save_checkpoint,
)
from auvbench.agents.config import (
    ConfigError,
    PPOConfig,
    activation_class,
    from_mapping,
    load_config,
)
from auvbench.agents.curriculum import (
    GoalTolerance,
    ToleranceCurriculum,
    curriculum_callback_class,
)
from auvbench.agents.safe_io import ObsNormalizer, SafeFormatError, read_json, save_safe, verify
from auvbench.envs.auv_env import AUVEnv
from auvbench.envs.tasks import (
    EVAL_SEEDS,
    TRAIN_SEED_LIMIT,
    TRAIN_SEEDS,
    VALIDATION_SEEDS,
    RewardWeights,
    Task,
    make_task,
)

_EVAL_SEED_SET = frozenset(EVAL_SEEDS)
RUN_FILE = "run.json"
CURVE_FILE = "eval_curve.csv"
#: Folder of the validation evaluations in a run folder (beside ``eval/``).
VALIDATION_DIR = "validation"
#: An evaluation episode whose closest approach is within this distance of G counts as "near"
#: (``near_rate``), m: progress that the 0.02 m success rate does not show yet.
NEAR_RADIUS = 0.5
CURVE_FIELDS = (
    "timesteps",
    "success_rate",
    "near_rate",
    "train_goal_tolerance",
    "collision_rate",
    "mean_reward",
    "mean_ep_length",
    "mean_closest_approach",
    "median_closest_approach",
    "eval_seconds",
    "seeds",
)


# --------------------------------------------------------------------------- seeding wrappers


def draw_train_seed(rng: np.random.Generator) -> int:
    """One training episode seed, uniform in ``[0, TRAIN_SEED_LIMIT)`` (so never an evaluation
    or validation seed)."""
    episode_seed = int(rng.integers(0, TRAIN_SEED_LIMIT))
    if episode_seed in _EVAL_SEED_SET:  # impossible with the fixed lists; kept as a guard
        raise RuntimeError(f"training seed {episode_seed} is an evaluation seed")
    return episode_seed


class TrainSeeds(gym.Wrapper):
    """Resets the wrapped env with a fresh training seed every episode.

    Seeds are drawn from this wrapper's own generator, uniformly in ``[0, TRAIN_SEED_LIMIT)``, so a
    training episode is never an evaluation episode. A seed passed to ``reset`` (SB3 passes
    ``run_seed + rank`` once, at the start) re-keys the generator instead of being used directly.
    Each step's ``info["episode_seed"]`` is the seed of the running episode.

    :param env: the env to wrap.
    :param entropy: integers that key the generator (run seed, rank, resume step).
    """

    def __init__(self, env: gym.Env, entropy: Sequence[int]) -> None:
        super().__init__(env)
        self._entropy = tuple(int(e) for e in entropy)
        self._rng = np.random.default_rng(np.random.SeedSequence(self._entropy))
        self.episode_seed: int | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Start an episode with the next training seed."""
        if seed is not None:
            self._rng = np.random.default_rng(np.random.SeedSequence((*self._entropy, int(seed))))
        episode_seed = draw_train_seed(self._rng)
        self.episode_seed = episode_seed
        obs, info = self.env.reset(seed=episode_seed, options=options)
        info["episode_seed"] = episode_seed
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Step the env and tag ``info`` with the episode's seed."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["episode_seed"] = self.episode_seed
        return obs, reward, terminated, truncated, info


class EvalSeeds(gym.Wrapper):
    """Resets the wrapped env with ``seeds`` in order (cycling); :meth:`rewind` starts over.

    SB3's ``evaluate_policy`` resets without seeds, so the episodes of an evaluation are the
    evaluation seeds only if the env supplies them itself.

    :param env: the env to wrap.
    :param seeds: the seeds, e.g. ``EVAL_SEEDS[:n]``.
    """

    def __init__(self, env: gym.Env, seeds: Sequence[int]) -> None:
        super().__init__(env)
        if not seeds:
            raise ValueError("EvalSeeds needs at least one seed")
        self.seeds = tuple(int(s) for s in seeds)
        self._next = 0
        self.episode_seed: int | None = None

    def rewind(self) -> None:
        """The next reset uses ``seeds[0]``."""
        self._next = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Start an episode with the next seed of the list (a passed ``seed`` is ignored)."""
        self.episode_seed = self.seeds[self._next % len(self.seeds)]
        self._next += 1
        obs, info = self.env.reset(seed=self.episode_seed, options=options)
        info["episode_seed"] = self.episode_seed
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Step the env and tag ``info`` with the episode's seed."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["episode_seed"] = self.episode_seed
        return obs, reward, terminated, truncated, info


class NativeTrainSeeds:
    """The training seeds of :class:`TrainSeeds` for a native vector env: ``draw(i)`` is the
    seed of env ``i``'s next episode, from the generator that ``TrainSeeds`` of rank ``i`` uses
    after SB3 seeds the envs (``run_seed + rank`` at the first reset), so ``--vec native`` trains
    on the very episodes of ``--vec dummy``.

    :param seed: the run seed.
    :param n_envs: number of envs.
    :param salt: the step count a resumed run starts at.
    """

    def __init__(self, seed: int, n_envs: int, salt: int = 0) -> None:
        self._rngs = [
            np.random.default_rng(np.random.SeedSequence((seed, rank, salt, seed + rank)))
            for rank in range(n_envs)
        ]

    def __call__(self, i: int) -> int:
        return draw_train_seed(self._rngs[i])


#: Step-info keys that the Monitor writes into the per-episode CSV.
MONITOR_KEYS = ("episode_seed", "is_success", "collision", "closest_approach", "goal_tolerance")


def make_train_env(task: Task, entropy: Sequence[int], monitor_file: str | None = None) -> gym.Env:
    """One training env: ``AUVEnv`` -> :class:`~auvbench.agents.curriculum.GoalTolerance` ->
    :class:`TrainSeeds` -> SB3 ``Monitor`` (module-level, so a ``functools.partial`` of it
    pickles for ``SubprocVecEnv``)."""
    from stable_baselines3.common.monitor import Monitor

    env = TrainSeeds(GoalTolerance(AUVEnv(task)), entropy)
    return Monitor(env, monitor_file, info_keywords=MONITOR_KEYS)


def make_eval_env(task: Task, seeds: Sequence[int], monitor: bool = True) -> gym.Env:
    """One evaluation env: ``AUVEnv`` -> :class:`EvalSeeds` -> ``Monitor`` (unless
    ``monitor=False``: a ``VecMonitor`` outside does its work)."""
    from stable_baselines3.common.monitor import Monitor

    env = EvalSeeds(AUVEnv(task), seeds)
    return Monitor(env) if monitor else env


def _vec_normalize(venv: Any, cfg: PPOConfig, training: bool) -> Any:
    from stable_baselines3.common.vec_env import VecNormalize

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
    cfg: PPOConfig,
    seed: int,
    vec: str = "dummy",
    salt: int = 0,
    monitor_dir: Path | None = None,
) -> Any:
    """The raw training ``VecEnv`` (``n_envs`` envs; no normalisation yet).

    :param vec: ``"dummy"`` (one process), ``"subproc"`` (one process per env) or ``"native"``
        (one :class:`~auvbench.envs.sb3_vec_env.AUVSB3VecEnv` stepping every env in one batch,
        with the same training seeds as the others, a ``VecMonitor`` writing the episode CSV,
        and curriculum tolerance changes that apply to running episodes at once).
    :param salt: mixed into each env's seed generator (the step count a resumed run starts at).
    """
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    if vec == "native":
        from auvbench.envs.sb3_vec_env import AUVSB3VecEnv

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
    task: Task, cfg: PPOConfig, vec: str = "dummy", seeds: Sequence[int] = VALIDATION_SEEDS
) -> Any:
    """An evaluation ``VecEnv`` over ``seeds[:n_eval_episodes]``: up to
    :data:`MAX_EVAL_ENVS` envs, each running its share of the seeds in order (so the episodes do
    not depend on the number of envs), normalised with statistics that
    :class:`SeededEvalCallback` copies from training (never updated). With ``vec="native"``
    the envs are wrapped like the training ones (a ``VecMonitor``), as SB3's statistics sync
    requires."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    seeds = tuple(seeds[: max(cfg.n_eval_episodes, 1)])
    chunks = eval_seed_chunks(seeds, min(len(seeds), MAX_EVAL_ENVS))
    native = vec == "native"
    venv = DummyVecEnv([functools.partial(make_eval_env, task, c, not native) for c in chunks])
    if native:
        venv = VecMonitor(venv)
    return _vec_normalize(venv, cfg, training=False)


# --------------------------------------------------------------------------- eval callback


class _PrefixLogger:
    """An SB3 logger view that records ``eval/<name>`` as ``<prefix>/<name>`` (two evaluation
    callbacks share one logger)."""

    def __init__(self, logger: Any, prefix: str) -> None:
        self._logger, self._prefix = logger, prefix

    def record(self, key: str, value: Any, exclude: Any = None) -> None:
        if key.startswith("eval/"):
            key = f"{self._prefix}/{key.removeprefix('eval/')}"
        self._logger.record(key, value, exclude)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._logger, name)


def _eval_callback_class() -> type:
    from stable_baselines3.common.callbacks import EvalCallback

    class SeededEvalCallback(EvalCallback):
        """``EvalCallback`` whose every evaluation runs the same evaluation seeds, in order, and
        that also records collisions and the closest approach to the goal in ``eval_curve.csv``
        (one row per evaluation, appended, so a resumed run extends it) and TensorBoard.

        With ``on_new_best`` it keeps the best evaluation so far (highest success rate, then
        highest mean reward) and calls ``on_new_best(score)`` when an evaluation beats it; with
        ``stop_success`` it stops training once ``stop_patience`` consecutive evaluations reach
        that success rate (:attr:`stopped_early`).

        :param curve_path: the CSV to append to.
        :param train_tolerance: returns the goal tolerance of the training episodes now (the
            curriculum's), recorded in each row.
        :param on_new_best: called with ``(success_rate, mean_reward)`` of a new best evaluation.
        :param best_score: the best score of the run so far (a resumed run), or ``None``.
        :param stop_success: early-stop success rate, or ``None``.
        :param stop_patience: consecutive evaluations for ``stop_success``.
        :param log_prefix: TensorBoard section of its figures (``eval/`` renamed to it).
        :param kwargs: ``EvalCallback`` arguments.
        """

        @property
        def logger(self) -> Any:
            base = self.model.logger
            return base if self.log_prefix == "eval" else _PrefixLogger(base, self.log_prefix)

        def __init__(
            self,
            eval_env: Any,
            curve_path: Path,
            train_tolerance: Callable[[], float],
            on_new_best: Callable[[tuple[float, float]], None] | None = None,
            best_score: tuple[float, float] | None = None,
            stop_success: float | None = None,
            stop_patience: int = 2,
            log_prefix: str = "eval",
            **kwargs: Any,
        ) -> None:
            super().__init__(eval_env, **kwargs)
            self.log_prefix = log_prefix
            self.curve_path = Path(curve_path)
            self.train_tolerance = train_tolerance
            self.on_new_best = on_new_best
            self.best_score = best_score
            self.stop_success = stop_success
            self.stop_patience = stop_patience
            self.stopped_early = False
            self.rows: list[dict[str, Any]] = []
            # consecutive evaluations at stop_success so far (a resumed run continues its count)
            self._streak = 0
            if stop_success is not None and self.curve_path.is_file():
                for row in read_curve(self.curve_path):
                    ok = row["success_rate"] >= stop_success
                    self._streak = self._streak + 1 if ok else 0
            self._episodes: list[tuple[int, bool, bool, float]] = []
            if self.log_path is not None and Path(self.log_path + ".npz").is_file():
                with np.load(self.log_path + ".npz", allow_pickle=False) as old:
                    self.evaluations_timesteps = old["timesteps"].tolist()
                    self.evaluations_results = old["results"].tolist()
                    self.evaluations_length = old["ep_lengths"].tolist()
                    if "successes" in old:
                        self.evaluations_successes = old["successes"].tolist()

        def _log_success_callback(self, locals_: dict[str, Any], globals_: dict[str, Any]) -> None:
            super()._log_success_callback(locals_, globals_)
            if locals_["done"]:
                info = locals_["info"]
                self._episodes.append(
                    (
                        int(info.get("episode_seed", -1)),
                        bool(info.get("is_success", False)),
                        bool(info.get("collision", False)),
                        float(info.get("closest_approach", math.nan)),
                    )
                )
                if len(self._episodes) == self.n_eval_episodes:
                    closest = np.array([e[3] for e in self._episodes])
                    # Recorded before EvalCallback dumps the logger, so it lands at this step.
                    self.logger.record("eval/mean_closest_approach", float(np.mean(closest)))
                    self.logger.record("eval/near_rate", float(np.mean(closest <= NEAR_RADIUS)))
                    self.logger.record("curriculum/goal_tolerance", self.train_tolerance())
                    self.logger.record(
                        "eval/collision_rate", float(np.mean([e[2] for e in self._episodes]))
                    )

        def _on_step(self) -> bool:
            if not (self.eval_freq > 0 and self.n_calls % self.eval_freq == 0):
                return super()._on_step()
            self.eval_env.env_method("rewind")
            self._episodes = []
            start = time.perf_counter()
            keep_going = super()._on_step()
            episodes = sorted(self._episodes[: self.n_eval_episodes])  # by seed
            closest = np.array([e[3] for e in episodes])
            row = {
                "timesteps": self.num_timesteps,
                "success_rate": float(np.mean([e[1] for e in episodes])),
                "near_rate": float(np.mean(closest <= NEAR_RADIUS)),
                "train_goal_tolerance": float(self.train_tolerance()),
                "collision_rate": float(np.mean([e[2] for e in episodes])),
                "mean_reward": self.last_mean_reward,
                "mean_ep_length": float(np.mean(self.evaluations_length[-1])),
                "mean_closest_approach": float(np.mean(closest)),
                "median_closest_approach": float(np.median(closest)),
                "eval_seconds": round(time.perf_counter() - start, 3),
                "seeds": [e[0] for e in episodes],
            }
            self.rows.append(row)
            new = not self.curve_path.is_file()
            self.curve_path.parent.mkdir(parents=True, exist_ok=True)
            with open(self.curve_path, "a", newline="") as f:
                writer = csv.DictWriter(f, fieldnames=CURVE_FIELDS)
                if new:
                    writer.writeheader()
                writer.writerow({**row, "seeds": " ".join(str(x) for x in row["seeds"])})
            score = (row["success_rate"], float(row["mean_reward"]))
            if self.on_new_best is not None and (
                self.best_score is None or score > self.best_score
            ):
                self.best_score = score
                self.on_new_best(score)
            if self.stop_success is not None:
                self._streak = self._streak + 1 if score[0] >= self.stop_success else 0
                if self._streak >= self.stop_patience:
                    self.stopped_early = True
                    keep_going = False
            return keep_going

    return SeededEvalCallback


def read_curve(path: str | Path) -> list[dict[str, Any]]:
    """Rows of an ``eval_curve.csv`` (numbers parsed, a missing value as ``nan``; ``seeds`` as a
    list of ints)."""
    rows = []
    with open(path, newline="") as f:
        for raw in csv.DictReader(f):
            row: dict[str, Any] = {
                k: float(v) if v not in ("", None) else math.nan
                for k, v in raw.items()
                if k != "seeds"
            }
            row["timesteps"] = int(row["timesteps"])
            row["seeds"] = [int(s) for s in raw["seeds"].split()]
            rows.append(row)
    return rows


# --------------------------------------------------------------------------- run bookkeeping


def git_commit() -> str:
    """``git rev-parse HEAD`` of the source tree, or ``"unknown"``."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    commit = out.stdout.strip()
    return commit if out.returncode == 0 and re.fullmatch(r"[0-9a-f]{40}", commit) else "unknown"


def _versions() -> dict[str, str]:
    import stable_baselines3
    import torch

    import auvbench

    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "torch": torch.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "gymnasium": gym.__version__,
        "auvbench": auvbench.__version__,
    }


def run_dir_for(out: str | Path, task_name: str, seed: int) -> Path:
    """``<out>/<task>__ppo__<seed>`` (the layout of SPEC section 8)."""
    return Path(out) / f"{task_name}__ppo__{seed}"


def monitor_seconds(monitor_dir: Path, salt: int) -> float:
    """Wall seconds of the training session that started at step ``salt``, from its Monitor
    CSVs (``train_<salt>_*.monitor.csv``): the largest episode end time ``t`` among them."""
    seconds = 0.0
    for path in Path(monitor_dir).glob(f"train_{salt}_*.monitor.csv"):
        with open(path) as f:
            next(f, None)  # the Monitor's JSON header line
            for row in csv.DictReader(f):
                seconds = max(seconds, float(row["t"]))
    return seconds


#: Score file of a ``best/<N>/`` folder.
BEST_FILE = "best.json"


def latest_best(run_dir: str | Path) -> tuple[Path, tuple[float, float]] | None:
    """The run's best validated agent so far: ``(folder, (success_rate, mean_reward))``."""
    found = []
    for d in (Path(run_dir) / "best").glob("*"):
        if d.name.isdigit() and (d / BEST_FILE).is_file() and (d / "manifest.json").is_file():
            found.append((int(d.name), d))
    if not found:
        return None
    folder = max(found)[1]
    score = json.loads((folder / BEST_FILE).read_text())
    return folder, (float(score["success_rate"]), float(score["mean_reward"]))


def _truncate_best(folder: Path, steps: int) -> None:
    """Forget the best agents found after ``steps`` (a resume from that checkpoint redoes them)."""
    import shutil

    for d in folder.glob("*"):
        if not d.name.isdigit() or int(d.name) > steps or not (d / BEST_FILE).is_file():
            shutil.rmtree(d, ignore_errors=True)


def _truncate_eval_logs(folder: Path, steps: int) -> None:
    """Drop evaluations after ``steps`` (made after the checkpoint a run resumes from), so the
    resumed run's curve has no duplicate or out-of-order rows."""
    curve = folder / CURVE_FILE
    if curve.is_file():
        with open(curve, newline="") as f:
            rows = [r for r in csv.DictReader(f) if int(r["timesteps"]) <= steps]
        with open(curve, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=CURVE_FIELDS)
            writer.writeheader()
            writer.writerows(rows)
    npz = folder / "evaluations.npz"
    if npz.is_file():
        with np.load(npz, allow_pickle=False) as old:
            keep = old["timesteps"] <= steps
            arrays = {k: old[k][keep] for k in old.files}
        np.savez(npz, **arrays)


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


def build_task(task: str | Task, cfg: PPOConfig) -> Task:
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


@dataclass
class TrainResult:
    """What :func:`train` returns (the envs are closed)."""

    run_dir: Path
    """The run folder."""
    agent_dir: Path
    """The safe agent folder (``run_dir / "agent"``)."""
    model: Any
    """The trained SB3 ``PPO``."""
    vec_normalize: Any
    """The training ``VecNormalize`` (statistics only; its envs are closed)."""
    config: PPOConfig
    """The resolved settings."""
    num_timesteps: int
    """Training steps done in total."""
    seconds: float
    """Wall time of this (possibly resumed) session's ``learn``, s."""
    steps_per_second: float
    """Training throughput of this session (rollouts + updates + evaluations)."""
    eval_curve: list[dict[str, Any]]
    """The evaluation rows of this session (``eval/eval_curve.csv``, evaluation seeds)."""
    validation_curve: list[dict[str, Any]] = dataclasses.field(default_factory=list)
    """The validation rows of this session (``validation/eval_curve.csv``)."""


def _write_json(path: Path, data: Any, indent: int = 2) -> None:
    """Write JSON under a temporary name, then rename."""
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(data, indent=indent) + "\n")
    tmp.replace(path)


def make_model(
    venv: Any,
    cfg: PPOConfig,
    seed: int,
    tensorboard_log: str | None = None,
    verbose: int = 0,
    checkpoint: SavedCheckpoint | None = None,
) -> Any:
    """The PPO model of a run, built as a fresh run builds it (``MultiInputPolicy``, CPU, seeded
    with ``seed``); with ``checkpoint`` (a resume), its state loaded into the model and into
    ``venv``. SB3's ``PPO.load`` also builds the model and seeds it (``_setup_model``) before
    loading the state dicts, so the resumed model and its random streams are those ``PPO.load``
    gave.

    :param venv: the training ``VecNormalize`` (new: its statistics come from ``checkpoint``).
    :param cfg: the run's settings.
    :param seed: the run seed.
    :param tensorboard_log: TensorBoard folder, or ``None``.
    :param verbose: SB3 verbosity.
    :param checkpoint: what :func:`~auvbench.agents.checkpoint.read_checkpoint` returned.
    :raises SafeFormatError: the checkpoint does not fit the run (naming the file).
    """
    from stable_baselines3 import PPO

    policy_kwargs = cfg.policy_kwargs()
    policy_kwargs["activation_fn"] = activation_class(cfg.activation)
    model = PPO(
        "MultiInputPolicy",
        venv,
        policy_kwargs=policy_kwargs,
        seed=seed,
        device="cpu",
        tensorboard_log=tensorboard_log,
        verbose=verbose,
        **cfg.sb3_kwargs(),
    )
    if checkpoint is not None:
        checkpoint.restore(model, venv)
    return model


def train(
    task: str | Task,
    seed: int = 0,
    *,
    config: PPOConfig | None = None,
    timesteps: int | None = None,
    quick: bool = False,
    out: str | Path = "runs",
    vec: str = "dummy",
    resume: bool = False,
    hyperparams: str | Path | None = None,
    command: Sequence[str] | None = None,
    progress_bar: bool | None = None,
    verbose: int = 1,
) -> TrainResult:
    """Train one PPO agent on the randomised form of ``task`` and export it in the safe format.

    :param task: a registered task name (``"UTrap"``, ``"auvbench/UTrap-v0"``) or a :class:`Task`.
    :param seed: run seed, ``0 <= seed < TRAIN_SEED_LIMIT``.
    :param config: the settings (default: :func:`load_config` of the task, ``quick`` and
        ``timesteps``).
    :param timesteps: total training steps (overrides the config's ``total_timesteps``; with
        ``resume``, a larger value extends a finished run).
    :param quick: use the ``quick`` budget of the hyperparameter file.
    :param out: parent folder of the run folder ``<out>/<task>__ppo__<seed>``.
    :param vec: ``"dummy"`` (all envs in this process), ``"subproc"`` (a process per env) or
        ``"native"`` (one batched env, see :func:`make_train_venv`).
    :param resume: continue the run in its folder from its latest checkpoint (the safe
        ``checkpoints/<N>/`` format; nothing is unpickled), with its saved config (``timesteps``
        may raise the total).
    :param hyperparams: a hyperparameter YAML file instead of the packaged one.
    :param command: the command line to record (default ``sys.argv``).
    :param progress_bar: SB3's progress bar (default: only when stderr is a terminal).
    :param verbose: SB3 verbosity (0 silent, 1 rollout tables and evaluations).
    :raises ConfigError: invalid settings; ``FileExistsError``: the run folder is taken (use
        ``resume``); ``FileNotFoundError``: nothing to resume; ``ValueError``: a bad seed or
        nothing left to train; :class:`~auvbench.agents.safe_io.SafeFormatError` (a
        ``ValueError``): the checkpoint to resume from is refused (modified, damaged, out of
        range, of another run, or only SB3 pickles), naming the file and the field.
    """
    import torch
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.utils import set_random_seed

    if not (isinstance(seed, int) and 0 <= seed < TRAIN_SEED_LIMIT):
        raise ValueError(f"seed must be an integer in [0, {TRAIN_SEED_LIMIT}), got {seed!r}")
    name = task if isinstance(task, str) else task.name
    short = name.removeprefix("auvbench/").removesuffix("-v0")
    run_dir = run_dir_for(out, short, seed)
    run_file = run_dir / RUN_FILE
    command = list(sys.argv if command is None else command)
    commit = git_commit()

    checkpoint: SavedCheckpoint | None = None
    if resume:
        if not run_file.is_file():
            raise FileNotFoundError(f"nothing to resume: {run_file} does not exist")
        record = read_json(run_file)
        if not isinstance(record.setdefault("resumes", []), list):
            raise SafeFormatError(f"{run_file}: resumes: expected a list")
        cfg = from_mapping(record.get("config"), where=f"{run_file}: config")
        if timesteps is not None:
            cfg = cfg.replace(total_timesteps=timesteps)
        latest = latest_checkpoint(run_dir)
        if latest is None:
            old = pickle_checkpoints(run_dir)
            if old:
                raise SafeFormatError(
                    f"cannot resume {run_dir}: its checkpoints ({', '.join(p.name for p in old)}) "
                    "are SB3 pickles, which are never loaded (unpickling can run code); resuming "
                    "needs a safe checkpoint (checkpoints/<N>/manifest.json): train the run again"
                )
            raise FileNotFoundError(
                f"nothing to resume: no checkpoint in {run_dir / 'checkpoints'}"
            )
        if latest.steps >= cfg.total_timesteps:
            raise ValueError(
                f"{run_dir} already has {latest.steps} steps >= total_timesteps "
                f"{cfg.total_timesteps}; pass a larger timesteps to extend it"
            )
        # Every file is checked (and nothing unpickled) before an env or a model is built.
        checkpoint = read_checkpoint(latest.folder, seed, cfg.curriculum)
    else:
        if run_file.exists():
            raise FileExistsError(f"{run_dir} already holds a run; resume it or choose another out")
        if config is None:
            overrides = {} if timesteps is None else {"total_timesteps": timesteps}
            cfg = load_config(short, hyperparams, quick=quick, overrides=overrides)
        else:
            cfg = config if timesteps is None else config.replace(total_timesteps=timesteps)
        record = {
            "task": short,
            "seed": seed,
            "config": cfg.to_dict(),
            "command": command,
            "command_line": shlex.join(command),
            "git_commit": commit,
            "versions": _versions(),
            "vec": vec,
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "resumes": [],
            "finished": False,
        }
    eval_task = build_task(task, cfg)
    curriculum = None
    train_task = eval_task
    if cfg.curriculum is not None:
        if cfg.curriculum.end != eval_task.goal_tolerance:
            raise ConfigError(
                f"curriculum.end: must equal the task's goal_tolerance "
                f"{eval_task.goal_tolerance} (the evaluation tolerance), got {cfg.curriculum.end}"
            )
        curriculum = (
            ToleranceCurriculum(cfg.curriculum) if checkpoint is None else checkpoint.curriculum
        )
        train_task = eval_task.replace(goal_tolerance=curriculum.tolerance)

    torch.set_num_threads(1)
    set_random_seed(seed)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "monitor").mkdir(exist_ok=True)
    (run_dir / "checkpoints").mkdir(exist_ok=True)
    salt = 0 if checkpoint is None else checkpoint.steps
    raw = make_train_venv(train_task, cfg, seed, vec, salt, run_dir / "monitor")
    venv = _vec_normalize(raw, cfg, training=True)
    if checkpoint is not None:
        if not record.get("finished"):
            # The interrupted session never wrote its time: take it from its Monitor CSVs (the
            # time since the envs were made, at each env's last finished episode).
            prev = record["resumes"][-1]["from_timesteps"] if record["resumes"] else 0
            lost = monitor_seconds(run_dir / "monitor", prev)
            record["seconds"] = round(record.get("seconds", 0.0) + lost, 2)
            record["interrupted_seconds"] = round(record.get("interrupted_seconds", 0.0) + lost, 2)
        record["resumes"].append(
            {
                "from_timesteps": checkpoint.steps,
                "command": command,
                "git_commit": commit,
                "total_timesteps": cfg.total_timesteps,
                "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            }
        )
        record["config"] = cfg.to_dict()
        _truncate_eval_logs(run_dir / "eval", checkpoint.steps)
        _truncate_eval_logs(run_dir / VALIDATION_DIR, checkpoint.steps)
        _truncate_best(run_dir / "best", checkpoint.steps)
    record["finished"] = False
    _write_json(run_file, record)
    eval_venv = make_eval_venv(eval_task, cfg, vec, EVAL_SEEDS)
    val_venv = make_eval_venv(eval_task, cfg, vec, VALIDATION_SEEDS)

    policy_kwargs_json = cfg.policy_kwargs()
    model = make_model(venv, cfg, seed, str(run_dir / "tb"), verbose, checkpoint)
    callbacks = []
    if curriculum is not None:
        callbacks.append(curriculum_callback_class()(curriculum, verbose=verbose))
    if cfg.checkpoint_freq > 0:
        callbacks.append(
            checkpoint_callback_class()(
                run_dir / "checkpoints",
                save_freq=max(cfg.checkpoint_freq // cfg.n_envs, 1),
                curriculum=curriculum,
            )
        )
    clock = {"start": time.perf_counter(), "before": record.get("seconds", 0.0)}

    def save_best(score: tuple[float, float]) -> None:
        steps = model.num_timesteps
        folder = save_safe(
            run_dir / "best" / str(steps),
            model.policy,
            policy_kwargs_json,
            ObsNormalizer.from_vec_normalize(venv),
            metadata=agent_metadata(steps, time.perf_counter() - clock["start"]),
        )
        _write_json(
            folder / BEST_FILE,
            {"timesteps": steps, "success_rate": score[0], "mean_reward": score[1]},
        )

    def agent_metadata(steps: int, seconds: float) -> dict[str, Any]:
        return {
            "task": short,
            "seed": seed,
            "timesteps": steps,
            "seconds": round(seconds + clock["before"], 2),
            "curriculum": None if curriculum is None else curriculum.state(),
            "config": cfg.to_dict(),
            "env_overrides": cfg.env,
            "git_commit": commit,
            "versions": _versions(),
        }

    eval_cb = val_cb = None
    if cfg.eval_freq > 0 and cfg.n_eval_episodes > 0:
        best = latest_best(run_dir)
        common = {
            "train_tolerance": lambda: (
                eval_task.goal_tolerance if curriculum is None else curriculum.tolerance
            ),
            "n_eval_episodes": cfg.n_eval_episodes,
            "eval_freq": max(cfg.eval_freq // cfg.n_envs, 1),
            "best_model_save_path": None,
            "deterministic": True,
            "verbose": verbose,
        }
        # The learning curve on the evaluation seeds (monitoring only; runs first, so the step
        # at which the validation stops training has its row too) ...
        eval_cb = _eval_callback_class()(
            eval_venv, curve_path=run_dir / "eval" / CURVE_FILE,
            log_path=str(run_dir / "eval"), **common,
        )  # fmt: skip
        # ... and the validation that chooses the checkpoint and stops.
        val_cb = _eval_callback_class()(
            val_venv,
            curve_path=run_dir / VALIDATION_DIR / CURVE_FILE,
            log_path=str(run_dir / VALIDATION_DIR),
            log_prefix="validation",
            on_new_best=save_best if cfg.select == "best" else None,
            best_score=None if best is None else best[1],
            stop_success=cfg.stop_success,
            stop_patience=cfg.stop_patience,
            **common,
        )
        callbacks += [eval_cb, val_cb]
    if progress_bar is None:
        progress_bar = sys.stderr.isatty()
    start_steps = model.num_timesteps
    start = clock["start"] = time.perf_counter()
    try:
        model.learn(
            total_timesteps=cfg.total_timesteps - start_steps,
            callback=CallbackList(callbacks),
            progress_bar=progress_bar,
            tb_log_name="PPO",
            reset_num_timesteps=checkpoint is None,
        )
        seconds = time.perf_counter() - start
        final = model.num_timesteps
        # The final state is also a checkpoint, so a later resume can extend a finished run.
        save_checkpoint(run_dir / "checkpoints", model, venv, curriculum)
        model.save(run_dir / "model.zip")
        venv.save(str(run_dir / "vecnormalize.pkl"))
        last = save_safe(
            run_dir / ("last" if cfg.select == "best" else "agent"),
            model.policy,
            policy_kwargs_json,
            ObsNormalizer.from_vec_normalize(venv),
            metadata=agent_metadata(final, seconds),
        )
        best = latest_best(run_dir) if cfg.select == "best" else None
        agent_dir = run_dir / "agent"
        if cfg.select == "best":
            import shutil

            shutil.rmtree(agent_dir, ignore_errors=True)
            tmp = run_dir / "agent.tmp"
            shutil.rmtree(tmp, ignore_errors=True)
            # no evaluation ever ran (a tiny budget): the final policy is the only candidate
            shutil.copytree(last if best is None else best[0], tmp)
            tmp.replace(agent_dir)
    finally:
        venv.close()
        eval_venv.close()
        val_venv.close()
    steps_per_second = (final - start_steps) / seconds if seconds > 0 else math.nan
    record.update(
        finished=True,
        stopped_early=bool(val_cb is not None and val_cb.stopped_early),
        selected_timesteps=None if best is None else int(best[0].name),
        num_timesteps=final,
        finished_at=time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        seconds=round(seconds + record.get("seconds", 0.0), 2),
        steps_per_second_last_session=round(steps_per_second, 1),
        curriculum=None if curriculum is None else curriculum.state(),
    )
    _write_json(run_file, record)
    return TrainResult(
        run_dir=run_dir,
        agent_dir=agent_dir,
        model=model,
        vec_normalize=venv,
        config=cfg,
        num_timesteps=final,
        seconds=seconds,
        steps_per_second=steps_per_second,
        eval_curve=[] if eval_cb is None else list(eval_cb.rows),
        validation_curve=[] if val_cb is None else list(val_cb.rows),
    )


# --------------------------------------------------------------------------- committed agents

#: Safe-format files copied from a run's ``agent/`` folder into ``models/<task>/seed<k>/``.
AGENT_FILES = ("policy.pt", "agent.json", "vecnormalize.npz", "manifest.json")
#: The learning curve (evaluation seeds) exported beside each committed agent.
CURVE_JSON = "curve.json"
#: The validation curve (the checkpoint choice) exported beside each committed agent.
VALIDATION_JSON = "validation_curve.json"
#: The run's totals exported beside each committed agent (steps, seconds, stop, selection).
TRAINING_JSON = "training.json"
#: Keys of ``run.json`` copied into ``training.json``.
TRAINING_KEYS = (
    "task",
    "seed",
    "num_timesteps",
    "seconds",
    "steps_per_second_last_session",
    "stopped_early",
    "selected_timesteps",
    "vec",
    "command_line",
    "git_commit",
)


def _json_number(value: Any) -> Any:
    return None if isinstance(value, float) and not math.isfinite(value) else value


def export_agent(run_dir: str | Path, dest: str | Path) -> Path:
    """Copy a finished run's safe agent and its evaluation curve into ``dest``.

    ``dest`` gets the files of ``run_dir/agent`` (checked against their manifest before and
    after the copy), ``curve.json``: the evaluation rows (evaluation seeds), in order, as a list of
    ``{"timesteps": int, "success_rate": float, "near_rate": ..., "train_goal_tolerance": ...,
    ...}`` (the ``seeds`` column left out; a missing value as ``null``),
    ``validation_curve.json``: the validation rows alike, and ``training.json``:
    the run's totals from ``run.json`` (:data:`TRAINING_KEYS`, and the config's ``n_envs``).

    :param run_dir: a run folder written by :func:`train`.
    :param dest: the agent folder to (re)write, e.g. ``models/GNRON/seed0``.
    :return: ``dest``.
    :raises FileNotFoundError: the run has no exported agent.
    """
    import shutil

    run_dir, dest = Path(run_dir), Path(dest)
    agent = run_dir / "agent"
    if not (agent / "manifest.json").is_file():
        raise FileNotFoundError(f"{run_dir} has no exported agent ({agent / 'manifest.json'})")
    manifest = verify(agent)
    dest.mkdir(parents=True, exist_ok=True)
    (dest / "manifest.json").unlink(missing_ok=True)  # invalid until the copy is complete
    for name in AGENT_FILES:
        if name != "manifest.json" and name in manifest["sha256"]:
            shutil.copyfile(agent / name, dest / name)
        elif name != "manifest.json":
            (dest / name).unlink(missing_ok=True)
    for folder, name in (("eval", CURVE_JSON), (VALIDATION_DIR, VALIDATION_JSON)):
        curve_csv = run_dir / folder / CURVE_FILE
        rows = read_curve(curve_csv) if curve_csv.is_file() else []
        curve = [{k: _json_number(v) for k, v in row.items() if k != "seeds"} for row in rows]
        _write_json(dest / name, curve, indent=1)
    run_file = run_dir / RUN_FILE
    record = json.loads(run_file.read_text()) if run_file.is_file() else {}
    totals = {k: record.get(k) for k in TRAINING_KEYS}
    totals["n_envs"] = record.get("config", {}).get("n_envs")
    _write_json(dest / TRAINING_JSON, totals, indent=1)
    shutil.copyfile(agent / "manifest.json", dest / "manifest.json")
    verify(dest)
    return dest


def _run_status(run_dir: Path, total_timesteps: int) -> str:
    """``"new"``, ``"finished"`` (at least ``total_timesteps`` trained), ``"resume"`` (has a
    checkpoint to continue from) or ``"stale"`` (started, no checkpoint yet)."""
    run_file = run_dir / RUN_FILE
    if not run_file.is_file():
        return "new"
    record = json.loads(run_file.read_text())
    # The agent is exported before the record says "finished".
    if record.get("finished") and (
        record.get("num_timesteps", 0) >= total_timesteps or record.get("stopped_early")
    ):
        return "finished"
    return "resume" if latest_checkpoint(run_dir) is not None else "stale"


def train_committed_agents(
    models: Path,
    tasks: Sequence[str],
    quick: bool = False,
    *,
    runs: str | Path | None = None,
    seeds: Sequence[int] = TRAIN_SEEDS,
    hyperparams: str | Path | None = None,
    vec: str = "dummy",
    verbose: int = 0,
    retrain: bool = False,
) -> dict[str, dict[int, Path]]:
    """Train the committed agents (every seed of ``TRAIN_SEEDS`` for each task) and export them.

    Each run trains in ``<runs>/<task>__ppo__<seed>/`` with the task's settings from the
    hyperparameter file; a finished run is skipped, an interrupted one resumes from its latest
    checkpoint (one started but without a checkpoint starts again). Every agent is then exported
    by :func:`export_agent` to ``models/<task>/seed<k>/`` (safe format + ``curve.json``). Runs
    are trained one after the other in this process (one torch thread); train different tasks
    in different processes to use more cores.

    :param models: folder of the committed agents.
    :param tasks: task names (``"GNRON"`` or ``"auvbench/GNRON-v0"``).
    :param quick: the ``quick`` budget (smoke runs); its runs go to their own folder.
    :param runs: folder of the run folders (default ``runs/agents``, ``runs/agents-quick`` with
        ``quick``).
    :param seeds: training seeds (default :data:`~auvbench.envs.tasks.TRAIN_SEEDS`).
    :param hyperparams: a hyperparameter YAML file instead of the packaged one.
    :param vec: ``"dummy"``, ``"subproc"`` or ``"native"`` (see :func:`train`).
    :param verbose: SB3 verbosity.
    :param retrain: train even where ``models/<task>/seed<k>/`` already holds an agent (by
        default a committed agent with no run folder beside it is kept as it is).
    :return: task -> seed -> exported agent folder.
    """
    import shutil

    if runs is None:
        runs = Path("runs") / ("agents-quick" if quick else "agents")
    runs, models = Path(runs), Path(models)
    out: dict[str, dict[int, Path]] = {}
    for name in tasks:
        short = name.removeprefix("auvbench/").removesuffix("-v0")
        cfg = load_config(short, hyperparams, quick=quick)
        for seed in seeds:
            run_dir = run_dir_for(runs, short, seed)
            dest = models / short / f"seed{seed}"
            status = _run_status(run_dir, cfg.total_timesteps)
            if status == "new" and not retrain and (dest / "manifest.json").is_file():
                verify(dest)  # a committed agent: keep it (its checksums must hold)
                print(f"{short} seed {seed}: committed ({dest})", flush=True)
                out.setdefault(short, {})[seed] = dest
                continue
            print(f"{short} seed {seed}: {status} ({run_dir})", flush=True)
            if status == "stale":
                shutil.rmtree(run_dir)  # nothing to resume from: start again
                status = "new"
            if status != "finished":
                train(
                    short,
                    seed,
                    config=None if status == "resume" else cfg,
                    timesteps=cfg.total_timesteps if status == "resume" else None,
                    out=runs,
                    vec=vec,
                    resume=status == "resume",
                    verbose=verbose,
                )
            dest = export_agent(run_dir, dest)
            out.setdefault(short, {})[seed] = dest
    return out
