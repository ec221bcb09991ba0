"""The committed agents: a finished run exported to ``models/<task>/seed<k>/``
(:func:`export_agent`), the training job that trains, resumes or skips a run and exports it
(:func:`run_train_job`, run by :mod:`auvbench.runner` on a local pool or Ray), and every
committed agent trained, resumed or kept (:func:`committed_agent_jobs`,
:func:`train_committed_agents`).

An exported agent folder holds the run's safe agent (:data:`AGENT_FILES`), ``curve.json`` (the
learning curve, evaluation seeds), ``validation_curve.json`` (the checkpoint choice) and
``training.json`` (the run's totals, :data:`TRAINING_KEYS` of its record and the config's
``n_envs``). The committed folders were written this way; their files are read as they are.
"""

from __future__ import annotations

import functools
import shutil
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from auvbench.agents.curves import CURVE_FILE, curve_json, read_curve
from auvbench.agents.run_folder import (
    AGENT_DIR,
    EVAL_DIR,
    RUN_FILE,
    VALIDATION_DIR,
    run_status,
    short_name,
)
from auvbench.agents.safe_io import MANIFEST_FILE, read_json, verify
from auvbench.agents.train_job import (
    TRAININGS,
    exported,
    monitor_steps,
    train_dir,
    train_run,
    train_spec,
)
from auvbench.envs.tasks import TRAIN_SEEDS
from auvbench.records import write_json_atomic
from auvbench.runner import Job, run_graph

#: Safe-format files copied from a run's ``agent/`` folder into ``models/<task>/seed<k>/``.
AGENT_FILES = ("policy.pt", "agent.json", "vecnormalize.npz", MANIFEST_FILE)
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


def export_agent(run_dir: str | Path, dest: str | Path) -> Path:
    """Copy a finished run's safe agent and its evaluation curve into ``dest``.

    ``dest`` gets the files of ``run_dir/agent`` (checked against their manifest before and
    after the copy), ``curve.json``: the evaluation rows (evaluation seeds), in order, as a list of
    ``{"timesteps": int, "success_rate": float, "near_rate": ..., "train_goal_tolerance": ...,
    ...}`` (the ``seeds`` column left out; a missing value as ``null``),
    ``validation_curve.json``: the validation rows alike, and ``training.json``:
    the run's totals from ``run.json`` (:data:`TRAINING_KEYS`, and the config's ``n_envs``).

    :param run_dir: a run folder written by :func:`~auvbench.agents.training.train`.
    :param dest: the agent folder to (re)write, e.g. ``models/GNRON/seed0``.
    :return: ``dest``.
    :raises FileNotFoundError: the run has no exported agent.
    """
    run_dir, dest = Path(run_dir), Path(dest)
    agent = run_dir / AGENT_DIR
    if not (agent / MANIFEST_FILE).is_file():
        raise FileNotFoundError(f"{run_dir} has no exported agent ({agent / MANIFEST_FILE})")
    manifest = verify(agent)
    dest.mkdir(parents=True, exist_ok=True)
    (dest / MANIFEST_FILE).unlink(missing_ok=True)  # invalid until the copy is complete
    for name in AGENT_FILES:
        if name != MANIFEST_FILE and name in manifest["sha256"]:
            shutil.copyfile(agent / name, dest / name)
        elif name != MANIFEST_FILE:
            (dest / name).unlink(missing_ok=True)
    for folder, name in ((EVAL_DIR, CURVE_JSON), (VALIDATION_DIR, VALIDATION_JSON)):
        curve_csv = run_dir / folder / CURVE_FILE
        rows = read_curve(curve_csv) if curve_csv.is_file() else []
        write_json_atomic(dest / name, curve_json(rows), indent=1)
    run_file = run_dir / RUN_FILE
    record = read_json(run_file) if run_file.is_file() else {}
    totals = {k: record.get(k) for k in TRAINING_KEYS}
    totals["n_envs"] = record.get("config", {}).get("n_envs")
    write_json_atomic(dest / TRAINING_JSON, totals, indent=1)
    shutil.copyfile(agent / MANIFEST_FILE, dest / MANIFEST_FILE)
    verify(dest)
    return dest


def export_finished_runs(
    runs_dir: str | Path,
    specs: Sequence[Mapping[str, Any]],
    dest_of: Callable[[Mapping[str, Any]], Path],
) -> list[Path]:
    """Export each finished run of a sweep (``sweep.read_sweep`` specs, trained in
    ``runs_dir``) to ``dest_of(spec)`` (:func:`export_agent`: the safe agent, its curves and
    totals); unfinished runs are skipped. Returns the folders written."""
    done = []
    for spec in specs:
        run = TRAININGS.folder(runs_dir, spec)
        if run.record is not None and run.record.get("finished"):
            done.append(export_agent(run.path, dest_of(spec)))
    return done


def run_train_job(spec: dict[str, Any], runs_dir: str, command: Sequence[str]) -> str:
    """The training job: train, resume or skip the run of ``spec``
    (:func:`~auvbench.agents.train_job.train_run`), then export it where the spec asks; returns
    its folder. Holds the run's lock throughout, so a second process with the same job waits,
    then finds it done. Pure function of the spec: the same spec trains the same agent, bit for
    bit, in any process.

    :param spec: a :func:`~auvbench.agents.train_job.train_spec`.
    :param runs_dir: the runs folder.
    :param command: the command line to record in the run folder.
    """
    with TRAININGS.folder(runs_dir, spec).lock():
        run_dir = train_run(spec, runs_dir, command)
        if spec["export"] is not None and not exported(run_dir, Path(spec["export"])):
            export_agent(run_dir, spec["export"])
    return str(run_dir)


#: :attr:`Job.cost` of a training run: minutes, longer than any evaluation, so it starts first
#: (and the evaluations of its agent, which wait for it, are not held up behind others).
TRAIN_COST = 3600.0


def train_job(spec: dict[str, Any], runs_dir: str | Path, command: Sequence[str]) -> Job:
    """The runner's job of a training spec (:func:`run_train_job` in a worker; its progress
    counts the steps of the run's finished training episodes)."""
    run_dir = train_dir(runs_dir, spec)
    return Job(
        key=str(run_dir),
        fn=run_train_job,
        args=(spec, str(runs_dir), list(command)),
        steps=functools.partial(monitor_steps, run_dir),
        kind="train",
        cost=TRAIN_COST,
    )


def committed_agent_jobs(
    models: Path,
    tasks: Sequence[str],
    quick: bool = False,
    *,
    runs: str | Path | None = None,
    seeds: Sequence[int] = TRAIN_SEEDS,
    hyperparams: str | Path | None = None,
    vec: str = "native",
    retrain: bool = False,
    command: Sequence[str] | None = None,
) -> tuple[dict[tuple[str, int], Job], dict[str, dict[int, Path]]]:
    """The training jobs of the committed agents (the arguments of
    :func:`train_committed_agents`), for :func:`auvbench.runner.run_graph`.

    Every (task, seed) gets a job that trains, resumes or re-exports it, except a committed agent
    with no run folder (kept without ``retrain``; its checksums are verified) and a finished run
    already exported (reused). Each decision is printed, one line per agent.

    :return: ``(jobs, agents)``: the jobs by ``(task, seed)``, and task -> seed -> the agent
        folder that every agent will be in once the jobs have run.
    :raises ConfigError: invalid settings; :class:`~auvbench.agents.train_job.TrainConflictError`:
        a run folder holds a run of other settings (before any job runs).
    """
    if runs is None:
        runs = Path("runs") / ("agents-quick" if quick else "agents")
    runs, models = Path(runs), Path(models)
    command = list(sys.argv if command is None else command)
    jobs: dict[tuple[str, int], Job] = {}
    agents: dict[str, dict[int, Path]] = {}
    for name in tasks:
        short = short_name(name)
        for seed in seeds:
            dest = models / short / f"seed{seed}"
            spec = train_spec(
                short, seed, quick=quick, hyperparams=hyperparams, vec=vec, export=dest
            )
            run = TRAININGS.folder(runs, spec)  # its record is read once, for all three
            run_dir = run.path
            cfg = TRAININGS.checked_config(run, spec)
            status = run_status(run, cfg.total_timesteps)
            agents.setdefault(short, {})[seed] = dest
            if status == "new" and not retrain and (dest / MANIFEST_FILE).is_file():
                verify(dest)  # a committed agent: keep it (its checksums must hold)
                print(f"{short} seed {seed}: committed agent kept ({dest})", flush=True)
            elif TRAININGS.unfinished(run, spec, cfg) is None:
                print(f"{short} seed {seed}: reused, finished earlier ({run_dir})", flush=True)
            else:
                print(f"{short} seed {seed}: {STATUS_WORDS[status]} ({run_dir})", flush=True)
                jobs[short, seed] = train_job(spec, runs, command)
    return jobs, agents


#: How :func:`committed_agent_jobs` says what a job will do, by run status.
STATUS_WORDS = {
    "new": "to train",
    "resume": "to resume from its latest checkpoint",
    "stale": "to train again (interrupted before its first checkpoint)",
    "finished": "to export",
}


def train_committed_agents(
    models: Path,
    tasks: Sequence[str],
    quick: bool = False,
    *,
    runs: str | Path | None = None,
    seeds: Sequence[int] = TRAIN_SEEDS,
    hyperparams: str | Path | None = None,
    vec: str = "native",
    verbose: int = 0,
    retrain: bool = False,
    jobs: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    progress: bool = True,
) -> dict[str, dict[int, Path]]:
    """Train the committed agents (every seed of ``TRAIN_SEEDS`` for each task) and export them.

    Each run trains in ``<runs>/<task>__ppo__<seed>/`` with the task's settings from the
    hyperparameter file; a finished run is skipped, an interrupted one resumes from its latest
    checkpoint (one started but without a checkpoint starts again). Every agent is then exported
    by :func:`export_agent` to ``models/<task>/seed<k>/`` (safe format + ``curve.json``). The
    runs are jobs of :mod:`auvbench.runner`: ``jobs`` worker processes side by side (or a Ray
    cluster), one torch thread each; the same seed gives the same agent whichever backend.

    :param models: folder of the committed agents.
    :param tasks: task names (``"GNRON"`` or ``"auvbench/GNRON-v0"``).
    :param quick: the ``quick`` budget (smoke runs); its runs go to their own folder.
    :param runs: folder of the run folders (default ``runs/agents``, ``runs/agents-quick`` with
        ``quick``).
    :param seeds: training seeds (default :data:`~auvbench.envs.tasks.TRAIN_SEEDS`).
    :param hyperparams: a hyperparameter YAML file instead of the packaged one.
    :param vec: ``"dummy"``, ``"subproc"`` or ``"native"`` (see
        :func:`~auvbench.agents.training.train`).
    :param verbose: unused (the runs train silently; the progress line shows them); kept for
        callers of the earlier signature.
    :param retrain: train even where ``models/<task>/seed<k>/`` already holds an agent (by
        default a committed agent with no run folder beside it is kept as it is).
    :param jobs: worker processes of the local backend (1: one run after the other, here).
    :param backend: ``"local"`` or ``"ray"``.
    :param ray_address: Ray cluster address (None: a Ray started on this machine).
    :param progress: show the progress line.
    :return: task -> seed -> exported agent folder.
    """
    del verbose
    todo, agents = committed_agent_jobs(
        models, tasks, quick, runs=runs, seeds=seeds, hyperparams=hyperparams, vec=vec,
        retrain=retrain,
    )  # fmt: skip
    run_graph(list(todo.values()), backend, jobs, ray_address, progress, label="training")
    return agents
