"""A training run folder: its layout, its record (``run.json``), its status, what a run returns.

One run = one task x one algorithm x one seed, in one folder ``<out>/<task>__<algo>__<seed>/``
(:func:`run_dir_for`; ``<algo>`` is ``ppo``, ``sac``, ``td3`` or ``recurrentppo``)::

    run.json            the record (the training layout of :mod:`auvbench.records`): algorithm,
                        resolved config, exact command, git commit, versions, timings, one entry per
                        resumed session; rewritten as the run goes, ``finished`` at the end
    tb/                 TensorBoard logs (``tensorboard --logdir <run>/tb``)
    monitor/            per-episode training records (SB3 Monitor CSV, with each episode's seed)
    checkpoints/<N>/    the resume points, in a safe format (nothing is unpickled on resume;
                        :mod:`auvbench.agents.checkpoint`): policy.pt and optimizer.pt
                        (state_dicts), vecnormalize.npz (statistics), state.json (step
                        count, update count, ...), curriculum.json with a curriculum,
                        manifest.json (SHA-256 of each); at the first rollout start at or
                        after every multiple of checkpoint_freq steps (each starts a training
                        session: :func:`auvbench.agents.checkpoint.start_session`) and at
                        the end, each written under <N>.tmp and renamed when complete
    eval/               evaluations.npz (SB3 EvalCallback) and eval_curve.csv (ours,
                        :mod:`auvbench.agents.curves`) on the evaluation seeds: the learning
                        curve, for monitoring only
    validation/         the same on the validation seeds: checkpoint choice and early stop
    model.zip           final SB3 model     } for your own SB3 use: pickles, which nothing
    vecnormalize.pkl    final VecNormalize  } here reads (PPOPlanner only with trust_pickle)
    best/<N>/           with ``select: best``: each new best validated policy (safe format, with
                        best.json), at its step N; the last one is the run's best
    last/               with ``select: best``: the final policy (safe format)
    agent/              the exported agent in the safe format (:mod:`auvbench.agents.safe_io`):
                        the final policy, or with ``select: best`` a copy of ``best/``
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import json
import shutil
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from auvbench.agents.checkpoint import latest_checkpoint
from auvbench.agents.config import AgentConfig
from auvbench.agents.curves import rewind_eval_logs
from auvbench.agents.safe_io import SafeFormatError, read_json
from auvbench.envs.tasks import Task
from auvbench.records import TRAINING, RunFolder, start_record, write_json_atomic

#: The record of a run (the training layout of :mod:`auvbench.records`).
RUN_FILE = TRAINING.record
TB_DIR = "tb"
MONITOR_DIR = "monitor"
CHECKPOINTS_DIR = "checkpoints"
EVAL_DIR = "eval"
#: Folder of the validation evaluations in a run folder (beside ``eval/``).
VALIDATION_DIR = "validation"
MODEL_ZIP = "model.zip"
VECNORMALIZE_PKL = "vecnormalize.pkl"
BEST_DIR = "best"
LAST_DIR = "last"
AGENT_DIR = "agent"
#: Score file of a ``best/<N>/`` folder.
BEST_FILE = "best.json"


def short_name(task: str | Task) -> str:
    """The name a run folder uses for a task: ``"auvbench/GNRON-v0"`` or a task named
    ``GNRON`` -> ``"GNRON"``."""
    name = task if isinstance(task, str) else task.name
    return name.removeprefix("auvbench/").removesuffix("-v0")


def run_dir_for(out: str | Path, task_name: str, seed: int, algo: str = "ppo") -> Path:
    """``<out>/<task>__<algo>__<seed>`` (the layout of SPEC section 8)."""
    return Path(out) / f"{task_name}__{algo}__{seed}"


# --------------------------------------------------------------------------- the record


def new_run_record(
    task_name: str, seed: int, cfg: AgentConfig, vec: str, command: Sequence[str]
) -> dict[str, Any]:
    """The record of a new run (:func:`~auvbench.records.start_record`: the provenance, and
    the task, seed, algorithm, resolved config and env layout), not yet finished."""
    return start_record(
        command,
        task=task_name,
        seed=seed,
        algo=cfg.algo,
        config=cfg.to_dict(),
        vec=vec,
        resumes=[],
        finished=False,
    )


def read_run_record(run_dir: str | Path) -> dict[str, Any]:
    """The record of the run in ``run_dir``, checked as far as a resume relies on it.

    :raises SafeFormatError: not a JSON object, or its ``resumes`` not a list.
    :raises FileNotFoundError: no record (``OSError`` from reading it).
    """
    run_file = Path(run_dir) / RUN_FILE
    record = read_json(run_file)
    if not isinstance(record.setdefault("resumes", []), list):
        raise SafeFormatError(f"{run_file}: resumes: expected a list")
    return record


def write_run_record(run_dir: str | Path, record: Mapping[str, Any]) -> None:
    """(Re)write ``run.json`` atomically."""
    write_json_atomic(Path(run_dir) / RUN_FILE, record)


def record_resume(
    record: dict[str, Any],
    run_dir: Path,
    from_timesteps: int,
    cfg: AgentConfig,
    command: Sequence[str],
) -> None:
    """Enter a resumed session in ``record`` (in place): the time of an interrupted previous
    session (which never wrote it) from its Monitor CSVs, the new session's provenance under
    ``resumes``, and the config it runs with."""
    if not record.get("finished"):
        # The interrupted session never wrote its time: take it from its Monitor CSVs (the
        # time since the envs were made, at each env's last finished episode).
        prev = record["resumes"][-1]["from_timesteps"] if record["resumes"] else 0
        lost = monitor_seconds(run_dir / MONITOR_DIR, prev)
        record["seconds"] = round(record.get("seconds", 0.0) + lost, 2)
        record["interrupted_seconds"] = round(record.get("interrupted_seconds", 0.0) + lost, 2)
    record["resumes"].append(
        start_record(command, from_timesteps=from_timesteps, total_timesteps=cfg.total_timesteps)
    )
    record["config"] = cfg.to_dict()


def run_status(run: str | Path | RunFolder, total_timesteps: int) -> str:
    """``"new"`` (no record), ``"finished"`` (the record says finished, with at least
    ``total_timesteps`` trained or stopped early), ``"resume"`` (not finished, with a
    checkpoint to continue from) or ``"stale"`` (started, no checkpoint yet).

    :param run: the run folder (a :class:`~auvbench.records.RunFolder` reuses the record it
        has read).
    """
    run = run if isinstance(run, RunFolder) else RunFolder(run, TRAINING)
    if not run.has_record():
        return "new"
    # The agent is exported before the record says "finished".
    if run.unfinished(trained_enough(total_timesteps)) is None:
        return "finished"
    return "resume" if latest_checkpoint(run.path) is not None else "stale"


def trained_enough(total_timesteps: int) -> Callable[[Path, Mapping[str, Any]], str | None]:
    """The content check of a finished training run (a hook of
    :meth:`~auvbench.records.RunFolder.unfinished`): at least ``total_timesteps`` trained, or
    stopped early."""
    return functools.partial(_trained_enough, total_timesteps=total_timesteps)


def _trained_enough(run_dir: Path, record: Mapping[str, Any], total_timesteps: int) -> str | None:
    """:func:`trained_enough`'s check."""
    steps = record.get("num_timesteps", 0)
    if steps >= total_timesteps or record.get("stopped_early"):
        return None
    return f"{steps} of {total_timesteps} steps trained"


def monitor_seconds(monitor_dir: str | Path, salt: int) -> float:
    """Wall seconds of the training session that started at step ``salt``, from its Monitor
    CSVs (``train_<salt>_*.monitor.csv``): the largest episode end time ``t`` among them."""
    seconds = 0.0
    for path in Path(monitor_dir).glob(f"train_{salt}_*.monitor.csv"):
        with open(path) as f:
            next(f, None)  # the Monitor's JSON header line
            for row in csv.DictReader(f):
                seconds = max(seconds, float(row["t"]))
    return seconds


# --------------------------------------------------------------------------- best agents


def latest_best(run_dir: str | Path) -> tuple[Path, tuple[float, float]] | None:
    """The run's best validated agent so far: ``(folder, (success_rate, mean_reward))``."""
    found = []
    for d in (Path(run_dir) / BEST_DIR).glob("*"):
        if d.name.isdigit() and (d / BEST_FILE).is_file() and (d / "manifest.json").is_file():
            found.append((int(d.name), d))
    if not found:
        return None
    folder = max(found)[1]
    score = json.loads((folder / BEST_FILE).read_text())
    return folder, (float(score["success_rate"]), float(score["mean_reward"]))


def write_best_score(folder: Path, steps: int, score: tuple[float, float]) -> None:
    """``best/<N>/best.json``: the validation score of the best agent saved at step ``N``."""
    write_json_atomic(
        folder / BEST_FILE,
        {"timesteps": steps, "success_rate": score[0], "mean_reward": score[1]},
    )


def rewind_run(run_dir: str | Path, steps: int) -> None:
    """Forget what a run did after step ``steps`` (the checkpoint it resumes from, which redoes
    it): the later evaluations and validations, and the best agents found after it."""
    run_dir = Path(run_dir)
    rewind_eval_logs(run_dir / EVAL_DIR, steps)
    rewind_eval_logs(run_dir / VALIDATION_DIR, steps)
    for d in (run_dir / BEST_DIR).glob("*"):
        if not d.name.isdigit() or int(d.name) > steps or not (d / BEST_FILE).is_file():
            shutil.rmtree(d, ignore_errors=True)


# --------------------------------------------------------------------------- the result


@dataclass
class TrainResult:
    """What :func:`~auvbench.agents.training.train` returns (the envs are closed)."""

    run_dir: Path
    """The run folder."""
    agent_dir: Path
    """The safe agent folder (``run_dir / "agent"``)."""
    model: Any
    """The trained SB3 model (``PPO``, ``SAC``, ``TD3`` or ``RecurrentPPO``)."""
    vec_normalize: Any
    """The training ``VecNormalize`` (statistics only; its envs are closed)."""
    config: AgentConfig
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
