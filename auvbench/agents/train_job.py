"""A training run as a job: a plain-data spec, the folder it names, its settings and status, and
the function that trains, resumes or skips it (:func:`train_run`; the job that
:mod:`auvbench.runner` runs, with the export, is :func:`auvbench.agents.export.run_train_job`).

A spec (:func:`train_spec`) names one run: task, algorithm, seed, the budget (``quick``,
``timesteps``), a hyperparameter file, overrides of its settings, the env layout and where the
finished agent is exported. Its folder is ``<runs>/<variant>/<task>__<algo>__<seed>/``
(:func:`train_dir`), the variant named from the overrides (:func:`variant_name`; none without
overrides: ``<runs>/<task>__ppo__<seed>/``, the layout of ``auvbench train``), so a rerun of a
sweep finds each of its runs: a finished run is skipped, an interrupted one resumes from its
latest checkpoint, one started without a checkpoint starts again. A folder that holds a run of
other settings is never resumed or replaced: :meth:`TrainingRuns.conflict` names what differs.
:class:`TrainingRuns` is the training kind of the one run-folder protocol
(:class:`~auvbench.records.RunFolder`, :class:`~auvbench.records.RunKind`).
"""

from __future__ import annotations

import hashlib
import inspect
import json
import re
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from auvbench.agents.config import ConfigError, PPOConfig, load_config
from auvbench.agents.run_folder import (
    AGENT_DIR,
    MONITOR_DIR,
    RUN_FILE,
    run_status,
    short_name,
    trained_enough,
)
from auvbench.agents.safe_io import MANIFEST_FILE
from auvbench.agents.training import train
from auvbench.records import TRAINING, RunFolder

#: The algorithm of a spec that names none.
DEFAULT_ALGO = "ppo"
#: Longest variant folder name written out in full (longer ones are named by their digest).
MAX_VARIANT_NAME = 120


class TrainConflictError(ConfigError):
    """A run folder holds a run of other settings (names the folder and the fields)."""


def train_spec(
    task: str,
    seed: int,
    *,
    algo: str = DEFAULT_ALGO,
    quick: bool = False,
    timesteps: int | None = None,
    hyperparams: str | Path | None = None,
    overrides: dict[str, Any] | None = None,
    vec: str = "native",
    export: str | Path | None = None,
) -> dict[str, Any]:
    """The spec of one training run (plain JSON data).

    :param task: task name (``"GNRON"`` or ``"auvbench/GNRON-v0"``).
    :param seed: the run seed.
    :param algo: the learning algorithm (``"ppo"``).
    :param quick: the ``quick`` budget of the hyperparameter file.
    :param timesteps: total training steps (default: the hyperparameter file's).
    :param hyperparams: a hyperparameter YAML file instead of the packaged one.
    :param overrides: settings that replace the file's (``PPOConfig`` field -> value).
    :param vec: the env layout (``dummy``, ``subproc``, ``native``).
    :param export: folder to export the finished agent to (``models/<task>/seed<k>``), or None.
    """
    spec = {
        "kind": "train",
        "task": short_name(task),
        "algo": str(algo),
        "seed": int(seed),
        "quick": bool(quick),
        "timesteps": None if timesteps is None else int(timesteps),
        "hyperparams": None if hyperparams is None else str(hyperparams),
        "overrides": dict(overrides or {}),
        "vec": str(vec),
        "export": None if export is None else str(export),
    }
    json.dumps(spec)  # must be JSON-serialisable
    return spec


def variant_name(overrides: dict[str, Any]) -> str:
    """The folder name of a set of overrides: ``""`` for none, else ``key=value`` pairs in key
    order joined by ``__`` (``learning_rate=0.0001__n_envs=8``), or ``overrides-<digest>`` when
    that is long or not a plain file name (nested values)."""
    if not overrides:
        return ""
    canonical = json.dumps(overrides, sort_keys=True, separators=(",", ":"))
    text = "__".join(
        f"{k}={json.dumps(v, separators=(',', ':'))}" for k, v in sorted(overrides.items())
    )
    if len(text) <= MAX_VARIANT_NAME and re.fullmatch(r"[A-Za-z0-9_.=+\-]+", text):
        return text
    return f"overrides-{hashlib.sha256(canonical.encode()).hexdigest()[:12]}"


def train_dir(runs_dir: str | Path, spec: dict[str, Any]) -> Path:
    """The run folder of a spec: ``<runs>/[<variant>/]<task>__<algo>__<seed>``."""
    parent = Path(runs_dir) / variant_name(spec["overrides"])
    return parent / f"{spec['task']}__{spec['algo']}__{spec['seed']}"


def resolve_config(spec: dict[str, Any]) -> PPOConfig:
    """The settings a spec trains with (the file's, its section, ``quick``, the overrides and
    ``timesteps``, in that order).

    :raises ConfigError: an invalid file, override or value (names the field).
    """
    overrides = dict(spec["overrides"])
    if spec["timesteps"] is not None:
        overrides["total_timesteps"] = spec["timesteps"]
    kwargs: dict[str, Any] = {}
    if spec["algo"] != DEFAULT_ALGO:
        _check_algo(spec["algo"])
        if "algo" in inspect.signature(load_config).parameters:
            kwargs["algo"] = spec["algo"]
    return load_config(
        spec["task"], spec["hyperparams"], quick=spec["quick"], overrides=overrides, **kwargs
    )


def _check_algo(algo: str) -> None:
    """Only what :func:`~auvbench.agents.training.train` trains (PPO until it takes ``algo``)."""
    if "algo" not in inspect.signature(train).parameters:
        raise ConfigError(f"algo: {algo!r}: this version trains only {DEFAULT_ALGO!r}")


class TrainingRuns:
    """The training run's kind of run folder (:class:`~auvbench.records.RunKind`):
    ``<runs>/[<variant>/]<task>__<algo>__<seed>/`` in the :data:`~auvbench.records.TRAINING`
    layout, whose record holds the resolved settings (``config``). A spec's settings are
    resolved from it by :func:`resolve_config`; a caller that has them passes ``cfg``."""

    layout = TRAINING

    def folder(self, runs_dir: str | Path, spec: Mapping[str, Any]) -> RunFolder:
        """The run folder of a training spec (:func:`train_dir`)."""
        return RunFolder(train_dir(runs_dir, dict(spec)), TRAINING)

    def conflict(
        self, run: RunFolder, spec: Mapping[str, Any], cfg: PPOConfig | None = None
    ) -> str | None:
        """How the run in ``run`` differs from the spec's settings (``None``: no run there, or
        the same settings up to ``total_timesteps``, which a resume may raise)."""
        if not run.has_record():
            return None
        if run.record is None:
            return f"{RUN_FILE} unreadable"
        cfg = resolve_config(dict(spec)) if cfg is None else cfg
        saved = run.record.get("config") or {}
        asked = json.loads(json.dumps(cfg.to_dict()))
        diffs = sorted(
            k
            for k in set(saved) | set(asked)
            if k != "total_timesteps" and saved.get(k) != asked.get(k)
        )
        if not diffs:
            return None
        return "; ".join(f"{k}: {saved.get(k)!r} there, {asked.get(k)!r} asked" for k in diffs)

    def unfinished(
        self, run: RunFolder, spec: Mapping[str, Any], cfg: PPOConfig | None = None
    ) -> str | None:
        """Why ``run`` is not the finished run of the spec, exported where it asks (``None``:
        it is)."""
        cfg = resolve_config(dict(spec)) if cfg is None else cfg
        reason = run.unfinished(trained_enough(cfg.total_timesteps))
        if reason is None and spec["export"] is not None:
            if not exported(run.path, Path(spec["export"])):
                reason = f"not exported to {spec['export']}"
        return reason

    def checked_config(self, run: RunFolder, spec: Mapping[str, Any]) -> PPOConfig:
        """The spec's settings, checked against what ``run`` holds.

        :raises ConfigError: invalid settings; :class:`TrainConflictError`: the folder holds a
            run of other settings.
        """
        cfg = resolve_config(dict(spec))
        conflict = self.conflict(run, spec, cfg)
        if conflict is not None:
            raise TrainConflictError(
                f"{run.path} holds a run of other settings ({conflict}); nothing was run: use "
                "another runs folder, or remove that folder to train it again"
            )
        return cfg


#: The one :class:`TrainingRuns`.
TRAININGS = TrainingRuns()


def exported(run_dir: Path, dest: Path) -> bool:
    """``dest`` holds the agent that ``run_dir`` exported (the same manifest)."""
    ours, theirs = run_dir / AGENT_DIR / MANIFEST_FILE, dest / MANIFEST_FILE
    return theirs.is_file() and ours.is_file() and theirs.read_bytes() == ours.read_bytes()


def train_run(spec: dict[str, Any], runs_dir: str | Path, command: Sequence[str]) -> Path:
    """Train, resume or skip (finished) the run of ``spec``; returns its folder. The caller holds
    the run's lock (:meth:`~auvbench.records.RunFolder.lock`); the export is
    :func:`auvbench.agents.export.run_train_job`.

    :param spec: a :func:`train_spec`.
    :param runs_dir: the runs folder.
    :param command: the command line to record in the run folder.
    """
    run = TRAININGS.folder(runs_dir, spec)
    run_dir = run.path
    cfg = TRAININGS.checked_config(run, spec)
    status = run_status(run, cfg.total_timesteps)
    if status == "stale":
        shutil.rmtree(run_dir)  # started, but nothing to resume from: start again
        status = "new"
    session: dict[str, Any] = {
        "out": run_dir.parent,
        "vec": spec["vec"],
        "verbose": 0,
        "progress_bar": False,
        "command": list(command),
    }
    if spec["algo"] != DEFAULT_ALGO:
        session["algo"] = spec["algo"]  # resolve_config checked that train takes it
    if status == "resume":
        train(spec["task"], spec["seed"], timesteps=cfg.total_timesteps, resume=True, **session)
    elif status == "new":
        train(spec["task"], spec["seed"], config=cfg, **session)
    return run_dir


def monitor_steps(run_dir: str | Path) -> int:
    """Environment steps of the finished training episodes in a run folder (its Monitor CSVs,
    every session): what a progress line counts."""
    steps = 0
    for path in (Path(run_dir) / MONITOR_DIR).glob("*.monitor.csv"):
        with open(path) as f:
            lines = f.read().splitlines()[2:]  # the JSON header line, the column names
        for line in lines:
            parts = line.split(",")
            if len(parts) > 1:
                try:
                    steps += int(parts[1])  # r, l, t, ...: l is the episode length
                except ValueError:
                    continue  # a line being written
    return steps
