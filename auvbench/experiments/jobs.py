"""Evaluation jobs: each a pure function of a JSON-serialisable spec, run by
:mod:`auvbench.runner` (in this process, on a local pool or on Ray), the runner that also runs
the training jobs (:func:`auvbench.agents.export.run_train_job`).

A job evaluates one planner (one training seed, for PPO) on one task over a list of episode seeds
and writes ``runs/<task>__<planner>__<seed>/`` atomically. A rerun skips folders that hold the
complete run of the job's spec (checked by content,
:meth:`~auvbench.experiments.runs.EvaluationRuns.unfinished`)
and redoes any other (saying why), so an interrupted job list loses only the jobs in flight.
A folder made from another spec is never replaced silently: :func:`run_jobs` refuses, naming it
(:class:`RunConflictError`), before any work starts; the one exception is a run whose spec
differs only in a pinned digest (:data:`~auvbench.experiments.runs.DIGEST_KEYS`: a retrained
agent, a suite cell whose scenes were regenerated), whose old evaluation is stale and redone.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from auvbench.experiments.runs import (
    EVALUATIONS,
    check_output_dir,
    clean_partial,
    write_run,
)
from auvbench.records import EVALUATION, RunFolder, git_commit, start_record
from auvbench.runner import Job, run_graph

#: Keys every job spec has.
SPEC_KEYS = ("task", "planner", "label", "seed", "params", "episodes", "env", "save_paths")


def job_spec(
    task: str,
    planner: str,
    episodes: Sequence[int],
    seed: int = 0,
    params: dict[str, Any] | None = None,
    env: dict[str, Any] | None = None,
    label: str | None = None,
    save_paths: bool = False,
) -> dict[str, Any]:
    """A job spec (plain JSON data).

    :param task: task name (``"GNRON"``).
    :param planner: registered planner name.
    :param episodes: episode reset seeds.
    :param seed: run seed (the training seed of a PPO agent; 0 for scripted planners).
    :param params: planner parameters (``make_planner(planner, **params)``).
    :param env: env overrides (task fields).
    :param label: name of the run folder's planner part (default: ``planner``).
    :param save_paths: also save each episode's trajectory (for figures).
    """
    spec = {
        "task": task,
        "planner": planner,
        "label": label or planner,
        "seed": int(seed),
        "params": dict(params or {}),
        "episodes": [int(s) for s in episodes],
        "env": dict(env or {}),
        "save_paths": bool(save_paths),
    }
    json.dumps(spec)  # must be JSON-serialisable
    return spec


def job_dir(runs_dir: str | Path, spec: dict[str, Any]) -> Path:
    """Folder of a job's run (:meth:`~auvbench.experiments.runs.EvaluationRuns.folder`)."""
    return EVALUATIONS.folder(runs_dir, spec).path


class RunConflictError(ValueError):
    """A job's folder holds a run of another spec (names the folder and what differs)."""


def check_conflict(folder: str | Path | RunFolder, spec: dict[str, Any]) -> None:
    """Refuse to replace the run in ``folder`` if it is a run of another spec (a training run's
    folder included).

    :raises RunConflictError: naming the folder and what differs
        (:meth:`~auvbench.experiments.runs.EvaluationRuns.conflict`).
    """
    run = folder if isinstance(folder, RunFolder) else RunFolder(folder, EVALUATION)
    conflict = EVALUATIONS.conflict(run, spec)
    if conflict is not None:
        raise RunConflictError(
            f"{run.path} holds a run of another spec ({conflict}); nothing was run: use "
            "another runs folder (not the one the agents trained in), or remove that folder "
            "to replace it"
        )


#: How a job turns its spec and planner into episode rows: ``evaluator(spec, planner, paths,
#: records) -> rows`` (a module-level function, so a worker can import it).
Evaluator = Callable[
    [dict[str, Any], Any, "dict[int, Any] | None", "dict[int, dict[str, Any]]"],
    list[dict[str, Any]],
]


def evaluate_spec(
    spec: dict[str, Any],
    planner: Any,
    paths: dict[int, Any] | None,
    records: dict[int, dict[str, Any]],
) -> list[dict[str, Any]]:
    """The default :data:`Evaluator`: ``evaluate`` of the planner on ``spec["task"]`` with the
    spec's episode seeds and env overrides, :data:`AGENT_NUM_ENVS` vehicles at once for a
    learned agent and :data:`PLANNER_NUM_ENVS` for the others."""
    from auvbench.experiments.evaluate import evaluate

    n = AGENT_NUM_ENVS if spec["planner"] == "ppo" else PLANNER_NUM_ENVS
    return evaluate(
        planner, spec["task"], spec["episodes"], paths=paths, records=records, num_envs=n,
        **spec["env"],
    )  # fmt: skip


#: Vehicles per rollout of an evaluation job. The rows do not depend on it (slot i of a vector
#: env equals the single env, ``tests/envs/test_rollout.py``); the time does, and so does the
#: measured ``compute_us_per_step``, a batched call's time shared by its vehicles. A learned
#: agent's time is mostly per policy call, so 100 at once evaluate 100 episodes about 4x faster
#: than 16 (RecurrentPPO: 9.1 -> 2.2 s, PPO: 1.8 -> 0.4 s on GNRON). The scripted planners keep
#: 16, which their committed timings were measured at.
AGENT_NUM_ENVS = 100
PLANNER_NUM_ENVS = 16


def run_job(
    spec: dict[str, Any],
    runs_dir: str,
    command: Sequence[str] | None = None,
    evaluator: Evaluator = evaluate_spec,
) -> str:
    """Run one job (if not done) and return its folder. Pure function of ``spec``.

    Holds the job's lock while it checks, runs and writes, so a concurrent process running the
    same job waits, then finds it done.

    :param command: the command line to record (default ``sys.argv``; the runner passes the
        driver's, since a worker's is not the command that asked for the job).
    :param evaluator: how the spec's episodes are run (default :func:`evaluate_spec`; the
        benchmark suites play their certified scenes, :mod:`auvbench.experiments.suites`).
    """
    run = EVALUATIONS.folder(runs_dir, spec)
    with run.lock():
        if EVALUATIONS.unfinished(run, spec) is None:
            return str(run.path)
        return _run_locked(spec, runs_dir, run.path, command, evaluator)


def _run_locked(
    spec: dict[str, Any],
    runs_dir: str,
    out: Path,
    command: Sequence[str] | None,
    evaluator: Evaluator,
) -> str:
    import torch

    torch.set_num_threads(1)
    from auvbench.experiments.registry import make_planner

    record = start_record(command, spec=spec)
    start = time.perf_counter()
    planner = make_planner(spec["planner"], **spec["params"])
    paths: dict[int, Any] | None = {} if spec.get("save_paths") else None
    records: dict[int, dict[str, Any]] = {}
    rows = evaluator(spec, planner, paths, records)
    seconds = time.perf_counter() - start
    write_run(Path(runs_dir), out.name, rows, record, paths=paths, records=records, seconds=seconds)
    return str(out)


def _todo(spec: dict[str, Any], runs_dir: Path) -> bool:
    """Whether a job must run (``False``: its folder holds the complete run of this spec).

    :raises RunConflictError: the folder holds a run of another spec.
    """
    run = EVALUATIONS.folder(runs_dir, spec)
    reason = EVALUATIONS.unfinished(run, spec)
    if reason is None:
        return False
    check_conflict(run, spec)
    if run.path.exists():
        print(f"auvbench: redoing {run.path}: {reason}", file=sys.stderr, flush=True)
    return True


def open_runs_dir(runs_dir: str | Path) -> Path:
    """Check a runs folder can be written, record the commit of the code that runs (before any
    file is written) and remove the temporary folders of interrupted jobs.

    :raises OutputPathError: ``runs_dir`` cannot be written.
    """
    runs_dir = check_output_dir(runs_dir, "runs folder")
    git_commit()
    clean_partial(Path(runs_dir))
    return Path(runs_dir)


def eval_jobs(
    specs: Sequence[dict[str, Any]],
    runs_dir: str | Path,
    command: Sequence[str] | None = None,
    evaluator: Evaluator = evaluate_spec,
) -> list[Job]:
    """The runner's jobs of the specs not yet complete in ``runs_dir`` (one line says how many
    finished runs of an earlier invocation are reused).

    :param evaluator: how each job runs its episodes (:func:`run_job`).

    :raises OutputPathError: ``runs_dir`` cannot be written (before any job runs).
    :raises RunConflictError: a job's folder holds a run of another spec (before any job runs).
    """
    runs_dir = open_runs_dir(runs_dir)
    command = list(sys.argv if command is None else command)
    todo = [spec for spec in specs if _todo(spec, runs_dir)]
    reused = len(specs) - len(todo)
    if reused:
        print(
            f"auvbench: {runs_dir}: {reused} of {len(specs)} evaluation runs reused from an "
            "earlier run (same spec, complete; remove a folder to redo it)",
            file=sys.stderr,
            flush=True,
        )
    return [eval_job(spec, runs_dir, command, evaluator) for spec in todo]


def eval_job(
    spec: dict[str, Any],
    runs_dir: str | Path,
    command: Sequence[str],
    evaluator: Evaluator = evaluate_spec,
) -> Job:
    """The runner's job of one evaluation spec (:func:`run_job` in a worker)."""
    key = str(job_dir(Path(runs_dir), spec))
    args = (spec, str(runs_dir), list(command), evaluator)
    return Job(key=key, fn=run_job, args=args, kind="evaluate", cost=job_cost(spec))


#: Rough CPU seconds per evaluation episode, by planner (the runner starts costly jobs first):
#: the reference planner searches a time-optimal path per scene (about 0.9 s), the others fly
#: the episode (about 0.03 s; measured with ``auvbench reproduce``, ``done.json`` seconds).
EPISODE_SECONDS = {"reference": 0.9}
DEFAULT_EPISODE_SECONDS = 0.03


def job_cost(spec: dict[str, Any]) -> float:
    """The expected running time of an evaluation spec, seconds (:attr:`Job.cost`)."""
    per_episode = EPISODE_SECONDS.get(str(spec.get("planner")), DEFAULT_EPISODE_SECONDS)
    return per_episode * len(spec.get("episodes") or ())


def deferred_eval_job(
    make_spec: Callable[[], dict[str, Any]],
    key: str,
    runs_dir: str | Path,
    after: Sequence[str],
    command: Sequence[str] | None = None,
) -> Job:
    """An evaluation job whose spec is known only once the jobs ``after`` have finished (the
    evaluation of an agent pins the digest of the agent its training job exports): the spec is
    made then, and the job is skipped if its folder already holds the run of that spec.

    :param make_spec: makes the spec (called in this process).
    :param key: the job's key (its folder, :func:`job_dir` of the spec to be made).
    """
    command = list(sys.argv if command is None else command)

    def prepare() -> tuple[Any, ...] | None:
        spec = make_spec()
        if not _todo(spec, Path(runs_dir)):
            return None
        return (spec, str(runs_dir), command)

    return Job(key=key, fn=run_job, after=tuple(after), prepare=prepare, kind="evaluate")


def run_jobs(
    specs: Sequence[dict[str, Any]],
    runs_dir: str | Path,
    backend: str = "local",
    jobs: int = 1,
    ray_address: str | None = None,
    progress: bool = True,
    on_done: Callable[[str], None] | None = None,
    label: str = "evaluation",
) -> list[str]:
    """Run every job not yet complete (on :func:`auvbench.runner.run_graph`); returns the
    folders of all jobs.

    :param specs: job specs.
    :param runs_dir: the runs folder.
    :param backend: ``"local"`` (a process pool; ``jobs=1`` runs in this process) or ``"ray"``.
    :param jobs: worker processes for the local backend.
    :param ray_address: Ray cluster address (None: start Ray on this machine).
    :param progress: show the progress line.
    :param on_done: called with each finished folder.
    :param label: what the progress line is called.
    :raises OutputPathError: ``runs_dir`` cannot be written (before any job runs).
    :raises RunConflictError: a job's folder holds a run of another spec (before any job runs).
    """
    todo = eval_jobs(specs, runs_dir)
    done = None if on_done is None else (lambda job, folder: on_done(folder))
    run_graph(todo, backend, jobs, ray_address, progress, label=label, on_done=done)
    return [str(job_dir(Path(runs_dir), s)) for s in specs]
