"""One training run (PPO, SAC, TD3 or RecurrentPPO) on the randomised form of a task, stage by
stage (:class:`Trainer`). What differs between the algorithms is in :mod:`auvbench.agents.algos`
and the config classes; everything here is the same for all, so they train on the same episodes
with the same budget, evaluations, checkpoint choice and early stop.

The run folder and its record are :mod:`auvbench.agents.run_folder`; the public entry point is
:func:`auvbench.agents.train` (:mod:`auvbench.agents.training`).

Seeds. ``seed`` seeds Python, NumPy and torch (``set_random_seed``) and the policy. Training
episodes reset with seeds drawn by :class:`~auvbench.agents.seeding.TrainSeeds` from a
generator keyed on the run seed, the env's rank and the step count at which the (re)started
training began; every one is below :data:`~auvbench.envs.tasks.TRAIN_SEED_LIMIT`, so none is an
evaluation seed. The evaluation env resets with the first ``n_eval_episodes`` of
:data:`~auvbench.envs.tasks.EVAL_SEEDS`, in order, at every evaluation
(:class:`~auvbench.agents.seeding.EvalSeeds`, rewound by
:class:`~auvbench.agents.callbacks.SeededEvalCallback`): that is the learning curve, and nothing
reads it during training. A second evaluation, on the first ``n_eval_episodes`` of
:data:`~auvbench.envs.tasks.VALIDATION_SEEDS`, chooses the exported checkpoint
(``select: best``) and stops early (``stop_success``), so no choice made in training ever sees
an evaluation episode. Neither evaluation touches the training's random streams: the agents are
the same with or without them. A family task (:mod:`auvbench.envs.splits`) trains on its
``train`` split; its learning curve and its validation both play its ``validation`` scenes
(:func:`~auvbench.agents.venvs.held_out_task`; the curve on the evaluation seeds, the choice on
the validation seeds), and no test scene is drawn while a run trains: the whole run is inside
:func:`~auvbench.envs.splits.no_test_scenes`, whose guard raises on a test-split reset.

Curriculum. With ``config.curriculum`` the training envs start at its ``start`` tolerance and
tighten it as the training success rate allows (:mod:`auvbench.agents.curriculum`); the
evaluation env always uses the task's own tolerance. The tolerance in force is logged to
TensorBoard and to each evaluation row (``train_goal_tolerance``), and is restored on resume.

Resume. :meth:`Trainer.resume` continues from the newest complete ``checkpoints/<N>/``, checked
file by file before anything is built
(:func:`~auvbench.agents.checkpoint.read_checkpoint`: tensors, JSON and plain arrays only). The
model is built as a fresh run builds it (:func:`make_model`, seeded with the run seed) and the
checkpoint's state loaded into it, which is what SB3's ``PPO.load`` did with the pickle
checkpoints of earlier versions, random streams included; those pickles
(``checkpoints/ppo_<N>_steps.zip``) are never read.

Sessions. A run is a chain of sessions, one per checkpoint: checkpoints are taken at the first
rollout start at or after every multiple of ``checkpoint_freq`` (nothing collected, nothing
trained on), and each starts a session
(:func:`~auvbench.agents.checkpoint.start_session`): global random streams re-seeded from the
run seed and the step count, training seeds re-keyed on it, every env reset. A run resumed from
the checkpoint at ``N`` starts the same session at ``N`` and evaluates at the same steps, so a
run killed anywhere and resumed gives the agent of the uninterrupted run, bit for bit (PPO and
RecurrentPPO; SAC's and TD3's replay buffer is not in the checkpoint, so their resumed runs
start with an empty one).
"""

from __future__ import annotations

import math
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import torch
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.utils import set_random_seed

from auvbench.agents.algos import build_model
from auvbench.agents.callbacks import CurriculumCallback, SeededEvalCallback
from auvbench.agents.checkpoint import (
    SESSION_PENDING,
    Checkpoint,
    SavedCheckpoint,
    checkpoint_callback_class,
    latest_checkpoint,
    pickle_checkpoints,
    read_checkpoint,
    save_checkpoint,
)
from auvbench.agents.config import (
    DEFAULT_VEC,
    AgentConfig,
    ConfigError,
    from_mapping,
    load_config,
)
from auvbench.agents.curriculum import ToleranceCurriculum
from auvbench.agents.curves import CURVE_FILE
from auvbench.agents.run_folder import (
    AGENT_DIR,
    BEST_DIR,
    CHECKPOINTS_DIR,
    EVAL_DIR,
    LAST_DIR,
    MODEL_ZIP,
    MONITOR_DIR,
    RUN_FILE,
    TB_DIR,
    VALIDATION_DIR,
    VECNORMALIZE_PKL,
    TrainResult,
    latest_best,
    new_run_record,
    read_run_record,
    record_resume,
    rewind_run,
    run_dir_for,
    short_name,
    write_best_score,
    write_run_record,
)
from auvbench.agents.safe_io import ObsNormalizer, SafeFormatError, save_safe
from auvbench.agents.venvs import (
    build_task,
    held_out_task,
    make_eval_venv,
    make_train_venv,
    vec_normalize,
)
from auvbench.envs.splits import no_test_scenes
from auvbench.envs.tasks import EVAL_SEEDS, VALIDATION_SEEDS, Task
from auvbench.records import atomic_folder, finish_record, git_commit, host, versions


def make_model(
    venv: Any,
    cfg: AgentConfig,
    seed: int,
    tensorboard_log: str | None = None,
    verbose: int = 0,
    checkpoint: SavedCheckpoint | None = None,
) -> Any:
    """The SB3 model of a run (``cfg.algo``), built as a fresh run builds it
    (:func:`~auvbench.agents.algos.build_model`: CPU, seeded with ``seed``); with ``checkpoint``
    (a resume), its state loaded into the model and into ``venv``. SB3's ``PPO.load`` (and
    ``SAC.load``, ...) also builds the model and seeds it (``_setup_model``) before loading the
    state dicts, so the resumed model and its random streams are those ``load`` gave.

    :param venv: the training ``VecNormalize`` (new: its statistics come from ``checkpoint``).
    :param cfg: the run's settings.
    :param seed: the run seed.
    :param tensorboard_log: TensorBoard folder, or ``None``.
    :param verbose: SB3 verbosity.
    :param checkpoint: what :func:`~auvbench.agents.checkpoint.read_checkpoint` returned.
    :raises SafeFormatError: the checkpoint does not fit the run (naming the file).
    """
    model = build_model(venv, cfg, seed, tensorboard_log, verbose)
    if checkpoint is not None:
        checkpoint.restore(model, venv)
    return model


def resume_point(run_dir: Path, cfg: AgentConfig) -> Checkpoint:
    """The checkpoint a resume of ``run_dir`` continues from (its newest complete one).

    :raises SafeFormatError: the run has only SB3 pickle checkpoints (never loaded).
    :raises FileNotFoundError: it has no checkpoint.
    :raises ValueError: the checkpoint already has ``cfg.total_timesteps`` steps.
    """
    latest = latest_checkpoint(run_dir)
    if latest is None:
        old = pickle_checkpoints(run_dir)
        if old:
            raise SafeFormatError(
                f"cannot resume {run_dir}: its checkpoints ({', '.join(p.name for p in old)}) "
                "are SB3 pickles, which are never loaded (unpickling can run code); resuming "
                "needs a safe checkpoint (checkpoints/<N>/manifest.json): train the run again"
            )
        raise FileNotFoundError(f"nothing to resume: no checkpoint in {run_dir / CHECKPOINTS_DIR}")
    if latest.steps >= cfg.total_timesteps:
        raise ValueError(
            f"{run_dir} already has {latest.steps} steps >= total_timesteps "
            f"{cfg.total_timesteps}; pass a larger timesteps to extend it"
        )
    return latest


class Trainer:
    """One training run, stage by stage: made by :meth:`new` or :meth:`resume` (settings, record,
    checkpoint; nothing built yet), then :meth:`run`: :meth:`open_run` (envs, run folder,
    record), :meth:`build_model` (model and callbacks), :meth:`learn`, :meth:`export` (final
    checkpoint and the safe agent), :meth:`close` and :meth:`finish` (record, result).

    :param task: the task (name or :class:`Task`), before the config's ``env`` overrides.
    :param seed: the run seed.
    :param cfg: the resolved settings.
    :param run_dir: the run folder.
    :param record: the run's record (``run.json``), new or read from the folder.
    :param command: the command line of this session.
    :param checkpoint: the checkpoint to resume from, or ``None`` (a new run).
    :param vec: the training ``VecEnv`` layout (:data:`~auvbench.agents.config.VecLayout`).
    :param verbose: SB3 verbosity (0: none of SB3's tables and messages).
    :param progress_bar: SB3's progress bar (default: only when stderr is a terminal).
    :param tensorboard_log: TensorBoard folder (default ``<run>/tb``).
    :param log: called with one line per evaluation and one when training ends (why it
        stopped), or ``None``.
    :raises ConfigError: invalid env overrides, or a curriculum that does not end at the task's
        goal tolerance.
    """

    def __init__(
        self,
        task: str | Task,
        seed: int,
        cfg: AgentConfig,
        run_dir: Path,
        record: dict[str, Any],
        *,
        command: Sequence[str],
        checkpoint: SavedCheckpoint | None = None,
        vec: str = DEFAULT_VEC,
        verbose: int = 1,
        progress_bar: bool | None = None,
        tensorboard_log: str | Path | None = None,
        log: Callable[[str], None] | None = None,
    ) -> None:
        self.task_name = short_name(task)
        self.tensorboard_log = str(run_dir / TB_DIR if tensorboard_log is None else tensorboard_log)
        self.log = log
        self.seed, self.cfg, self.run_dir, self.record = seed, cfg, run_dir, record
        self.command, self.checkpoint = list(command), checkpoint
        self.vec, self.verbose = vec, verbose
        self.progress_bar = sys.stderr.isatty() if progress_bar is None else progress_bar
        self.eval_task = build_task(task, cfg)
        self.curriculum = self._curriculum()
        self.train_task = self.eval_task
        if self.curriculum is not None:
            self.train_task = self.eval_task.replace(goal_tolerance=self.curriculum.tolerance)
        self.venv: Any = None
        self.eval_venv: Any = None
        self.val_venv: Any = None
        self.model: Any = None
        self.callbacks: list[BaseCallback] = []
        self.eval_cb: SeededEvalCallback | None = None
        self.val_cb: SeededEvalCallback | None = None
        self.best: tuple[Path, tuple[float, float]] | None = None
        self.learn_start = time.perf_counter()
        self.seconds_before = 0.0
        self.start_steps = self.final_steps = 0
        self.seconds = 0.0

    @classmethod
    def new(
        cls,
        task: str | Task,
        seed: int,
        *,
        out: str | Path,
        command: Sequence[str],
        config: AgentConfig | None = None,
        timesteps: int | None = None,
        quick: bool = False,
        hyperparams: str | Path | None = None,
        algo: str = "ppo",
        params: dict[str, Any] | None = None,
        **session: Any,
    ) -> Trainer:
        """A new run in ``<out>/<task>__<algo>__<seed>`` (the arguments of
        :func:`~auvbench.agents.training.train`; ``session``: the class's keyword arguments,
        ``vec`` by default :data:`~auvbench.agents.config.DEFAULT_VEC`).

        :raises FileExistsError: the run folder already holds a run.
        :raises ConfigError: ``config`` of another algorithm than ``algo``, or invalid
            ``params`` (naming the key).
        """
        name = short_name(task)
        if config is not None and config.algo != algo:
            raise ConfigError(f"algo: {algo!r}, but the config is a {type(config).__name__}")
        run_dir = run_dir_for(out, name, seed, algo)
        if (run_dir / RUN_FILE).exists():
            raise FileExistsError(f"{run_dir} already holds a run; resume it or choose another out")
        overrides = dict(params or {})
        if timesteps is not None:
            overrides["total_timesteps"] = timesteps
        if config is None:
            cfg = load_config(name, hyperparams, quick=quick, overrides=overrides, algo=algo)
        else:
            cfg = config.replace(**overrides) if overrides else config
        session.setdefault("vec", DEFAULT_VEC)
        record = new_run_record(name, seed, cfg, session["vec"], command)
        return cls(task, seed, cfg, run_dir, record, command=command, **session)

    @classmethod
    def resume(
        cls,
        task: str | Task,
        seed: int,
        *,
        out: str | Path,
        command: Sequence[str],
        timesteps: int | None = None,
        algo: str = "ppo",
        **session: Any,
    ) -> Trainer:
        """The run in ``<out>/<task>__<algo>__<seed>``, continued from its newest checkpoint
        with its saved config (``timesteps`` may raise the total); every file of the checkpoint
        is checked (and nothing unpickled) before an env or a model is built. ``session``: the
        class's keyword arguments, ``vec`` by default the run's recorded layout.

        :raises FileNotFoundError: nothing to resume.
        :raises SafeFormatError: the record or the checkpoint is refused (see
            :func:`~auvbench.agents.checkpoint.read_checkpoint`, :func:`resume_point`).
        :raises ValueError: nothing left to train.
        """
        run_dir = run_dir_for(out, short_name(task), seed, algo)
        run_file = run_dir / RUN_FILE
        if not run_file.is_file():
            raise FileNotFoundError(f"nothing to resume: {run_file} does not exist")
        record = read_run_record(run_dir)
        if record.get("algo", "ppo") != algo:
            raise SafeFormatError(f"{run_file}: algo: {record.get('algo')!r}, expected {algo!r}")
        cfg = from_mapping(record.get("config"), where=f"{run_file}: config", algo=algo)
        if timesteps is not None:
            cfg = cfg.replace(total_timesteps=timesteps)
        checkpoint = read_checkpoint(resume_point(run_dir, cfg).folder, seed, cfg.curriculum, algo)
        session.setdefault("vec", record.get("vec", DEFAULT_VEC))
        return cls(task, seed, cfg, run_dir, record, command=command, checkpoint=checkpoint,
                   **session)  # fmt: skip

    def _curriculum(self) -> ToleranceCurriculum | None:
        spec = self.cfg.curriculum
        if spec is None:
            return None
        if spec.end != self.eval_task.goal_tolerance:
            raise ConfigError(
                f"curriculum.end: must equal the task's goal_tolerance "
                f"{self.eval_task.goal_tolerance} (the evaluation tolerance), got {spec.end}"
            )
        return ToleranceCurriculum(spec) if self.checkpoint is None else self.checkpoint.curriculum

    # ----------------------------------------------------------------------- stages

    def run(self) -> TrainResult:
        """Every stage, in order; the envs are closed however it ends."""
        try:
            with no_test_scenes("training"):  # the curves and the checkpoint choice included
                self.open_run()
                self.build_model()
                self.learn()
                self.export()
        finally:
            self.close()
        return self.finish()

    def open_run(self) -> None:
        """Seed, make the run folder and the training envs, enter a resumed session in the
        record (and forget what came after its checkpoint), write the record, and make the two
        evaluation envs."""
        cfg, run_dir, checkpoint = self.cfg, self.run_dir, self.checkpoint
        torch.set_num_threads(1)
        set_random_seed(self.seed)
        for folder in (MONITOR_DIR, CHECKPOINTS_DIR):
            (run_dir / folder).mkdir(parents=True, exist_ok=True)
        salt = 0 if checkpoint is None else checkpoint.steps
        raw = make_train_venv(
            self.train_task, cfg, self.seed, self.vec, salt, run_dir / MONITOR_DIR
        )
        self.venv = vec_normalize(raw, cfg, training=True)
        if checkpoint is not None:
            record_resume(self.record, run_dir, checkpoint.steps, cfg, self.command)
            rewind_run(run_dir, checkpoint.steps)
        self.record["finished"] = False
        write_run_record(run_dir, self.record)
        curve_task = val_task = held_out_task(self.eval_task, "validation")
        self.eval_venv = make_eval_venv(curve_task, cfg, self.vec, EVAL_SEEDS)
        self.val_venv = make_eval_venv(val_task, cfg, self.vec, VALIDATION_SEEDS)

    def build_model(self) -> None:
        """The PPO model (a resume's state loaded into it) and the callbacks of ``learn``."""
        self.model = make_model(
            self.venv, self.cfg, self.seed, self.tensorboard_log, self.verbose,
            self.checkpoint,
        )  # fmt: skip
        callbacks: list[BaseCallback] = []
        if self.curriculum is not None:
            callbacks.append(CurriculumCallback(self.curriculum, verbose=self.verbose))
        callbacks.append(
            checkpoint_callback_class()(
                self.run_dir / CHECKPOINTS_DIR,
                checkpoint_freq=self.cfg.checkpoint_freq,
                seed=self.seed,
                start=0 if self.checkpoint is None else self.checkpoint.steps,
                curriculum=self.curriculum,
            )
        )
        if self.cfg.eval_freq > 0 and self.cfg.n_eval_episodes > 0:
            self.eval_cb, self.val_cb = self._eval_callbacks()
            callbacks += [self.eval_cb, self.val_cb]
        self.callbacks = callbacks

    def _eval_callbacks(self) -> tuple[SeededEvalCallback, SeededEvalCallback]:
        """The learning curve on the evaluation seeds (monitoring only; it runs first, so the
        step at which the validation stops training has its row too) and the validation that
        chooses the checkpoint and stops."""
        cfg, run_dir = self.cfg, self.run_dir
        best = latest_best(run_dir)
        common: dict[str, Any] = {
            "train_tolerance": self._train_tolerance,
            "n_eval_episodes": cfg.n_eval_episodes,
            "eval_freq": max(cfg.eval_freq // cfg.n_envs, 1),
            "best_model_save_path": None,
            "deterministic": True,
            "verbose": self.verbose,
        }
        eval_cb = SeededEvalCallback(
            self.eval_venv, curve_path=run_dir / EVAL_DIR / CURVE_FILE,
            log_path=str(run_dir / EVAL_DIR), **common,
        )  # fmt: skip
        val_cb = SeededEvalCallback(
            self.val_venv,
            curve_path=run_dir / VALIDATION_DIR / CURVE_FILE,
            log_path=str(run_dir / VALIDATION_DIR),
            log_prefix="validation",
            on_new_best=self.save_best if cfg.select == "best" else None,
            on_row=self.report,
            best_score=None if best is None else best[1],
            stop_success=cfg.stop_success,
            stop_patience=cfg.stop_patience,
            **common,
        )
        return eval_cb, val_cb

    def _train_tolerance(self) -> float:
        """The goal tolerance of the training episodes now."""
        return (
            self.eval_task.goal_tolerance if self.curriculum is None else self.curriculum.tolerance
        )

    def learn(self) -> None:
        """``model.learn`` up to the config's total steps (timed)."""
        self.start_steps = self.model.num_timesteps
        self.seconds_before = self.record.get("seconds", 0.0)
        self.learn_start = time.perf_counter()
        if self.checkpoint is not None:
            self.model._last_obs = SESSION_PENDING  # the session callback resets the envs
        self.model.learn(
            total_timesteps=self.cfg.total_timesteps - self.start_steps,
            callback=CallbackList(self.callbacks),
            progress_bar=self.progress_bar,
            tb_log_name=self.cfg.algo.upper(),
            reset_num_timesteps=self.checkpoint is None,
        )
        self.seconds = time.perf_counter() - self.learn_start
        self.final_steps = self.model.num_timesteps

    def export(self) -> None:
        """The final state as a checkpoint (so a later resume can extend a finished run), the
        SB3 files, and the safe agent: the final policy, or with ``select: best`` the best
        validated one (``agent/`` replaced whole)."""
        run_dir, model, venv = self.run_dir, self.model, self.venv
        save_checkpoint(run_dir / CHECKPOINTS_DIR, model, venv, self.curriculum)
        model.save(run_dir / MODEL_ZIP)
        venv.save(str(run_dir / VECNORMALIZE_PKL))
        select_best = self.cfg.select == "best"
        last = self._save_agent(
            run_dir / (LAST_DIR if select_best else AGENT_DIR), self.final_steps, self.seconds
        )
        if not select_best:
            return
        self.best = latest_best(run_dir)
        # no evaluation ever ran (a tiny budget): the final policy is the only candidate
        source = last if self.best is None else self.best[0]
        with atomic_folder(run_dir / AGENT_DIR) as tmp:
            shutil.copytree(source, tmp, dirs_exist_ok=True)

    def close(self) -> None:
        """Close every env made so far."""
        for venv in (self.venv, self.eval_venv, self.val_venv):
            if venv is not None:
                venv.close()

    def finish(self) -> TrainResult:
        """Mark the record finished (totals, throughput, selection, curriculum) and return the
        result."""
        seconds = self.seconds
        steps_per_second = (
            (self.final_steps - self.start_steps) / seconds if seconds > 0 else math.nan
        )
        finish_record(
            self.record,
            round(seconds + self.record.get("seconds", 0.0), 2),
            finished=True,
            stopped_early=bool(self.val_cb is not None and self.val_cb.stopped_early),
            selected_timesteps=None if self.best is None else int(self.best[0].name),
            num_timesteps=self.final_steps,
            steps_per_second_last_session=round(steps_per_second, 1),
            curriculum=None if self.curriculum is None else self.curriculum.state(),
        )
        write_run_record(self.run_dir, self.record)
        if self.log is not None:
            self.log(self.end_line())
        return TrainResult(
            run_dir=self.run_dir,
            agent_dir=self.run_dir / AGENT_DIR,
            model=self.model,
            vec_normalize=self.venv,
            config=self.cfg,
            num_timesteps=self.final_steps,
            seconds=seconds,
            steps_per_second=steps_per_second,
            eval_curve=[] if self.eval_cb is None else list(self.eval_cb.rows),
            validation_curve=[] if self.val_cb is None else list(self.val_cb.rows),
        )

    # ----------------------------------------------------------------------- console

    def report(self, row: dict[str, Any]) -> None:
        """One line per evaluation (called by the validation callback with its row): steps,
        success on the evaluation and validation seeds, the best validation so far, the
        training goal tolerance and the throughput so far."""
        if self.log is None:
            return
        steps = row["timesteps"]
        done = steps - self.start_steps
        rate = done / max(time.perf_counter() - self.learn_start, 1e-9)
        learning = "" if self.eval_cb is None or not self.eval_cb.rows else (
            f"eval {self.eval_cb.rows[-1]['success_rate']:4.0%}  "
        )  # fmt: skip
        best = "" if self.val_cb is None or self.val_cb.best_score is None else (
            f" (best {self.val_cb.best_score[0]:.0%})"
        )  # fmt: skip
        self.log(
            f"{self.cfg.algo} {self.task_name} seed {self.seed}: {steps:>9,d} steps  {learning}"
            f"validation {row['success_rate']:4.0%}{best}  training tolerance "
            f"{row['train_goal_tolerance']:g} m  {rate:,.0f} steps/s"
        )

    def end_line(self) -> str:
        """Why training ended, in one line (an early stop names its rule)."""
        cfg, steps = self.cfg, self.final_steps
        if self.val_cb is not None and self.val_cb.stopped_early:
            return (
                f"stopped early at {steps:,d} of {cfg.total_timesteps:,d} steps: validation "
                f"success >= {cfg.stop_success:.0%} in {cfg.stop_patience} evaluations in a row "
                "(stop_success, stop_patience)"
            )
        return f"trained the full budget: {steps:,d} steps (total_timesteps)"

    # ----------------------------------------------------------------------- agents

    def save_best(self, score: tuple[float, float]) -> None:
        """Save the policy now as ``best/<N>/`` with its validation ``score`` (called by the
        validation callback on a new best)."""
        steps = self.model.num_timesteps
        seconds = time.perf_counter() - self.learn_start
        folder = self._save_agent(self.run_dir / BEST_DIR / str(steps), steps, seconds)
        write_best_score(folder, steps, score)

    def _save_agent(self, folder: Path, steps: int, seconds: float) -> Path:
        """The policy and the training statistics now, in the safe format, at ``folder``."""
        return save_safe(
            folder,
            self.model.policy,
            self.cfg.policy_kwargs(),
            ObsNormalizer.from_vec_normalize(self.venv),
            metadata=self._agent_metadata(steps, seconds),
            algo=self.cfg.algo,
        )

    def _agent_metadata(self, steps: int, seconds: float) -> dict[str, Any]:
        """The ``training`` block of a saved agent (``seconds``: of this session)."""
        return {
            "task": self.task_name,
            "algo": self.cfg.algo,
            "seed": self.seed,
            "timesteps": steps,
            "seconds": round(seconds + self.seconds_before, 2),
            "curriculum": None if self.curriculum is None else self.curriculum.state(),
            "config": self.cfg.to_dict(),
            "env_overrides": self.cfg.env,
            "git_commit": git_commit(),
            "versions": versions(),
            "host": host(),
        }
