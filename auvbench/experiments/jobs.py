"""Jobs: each a pure function of a JSON-serialisable spec, run by a local pool or by Ray.

A job evaluates one planner (one training seed, for PPO) on one task over a list of episode seeds
and writes ``runs/<task>__<planner>__<seed>/`` atomically. A rerun skips folders that hold the
complete run of the job's spec (checked by content, :func:`~auvbench.experiments.runs.check_run`)
and redoes any other (saying why), so an interrupted job list loses only the jobs in flight.
A folder made from another spec is never replaced silently: :func:`run_jobs` refuses, naming it
(:class:`RunConflictError`), before any work starts; the one exception is an agent that was
retrained (only its pinned manifest digest changed), whose old evaluation is redone.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

from auvbench.experiments.runs import (
    check_output_dir,
    check_run,
    clean_partial,
    job_lock,
    read_spec,
    run_name,
    write_run,
)
from auvbench.records import git_commit, start_record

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


def job_dir(runs_dir: Path, spec: dict[str, Any]) -> Path:
    """Folder of a job's run."""
    return Path(runs_dir) / run_name(spec["task"], spec["label"], spec["seed"])


class RunConflictError(ValueError):
    """A job's folder holds a run of another spec (names the folder and what differs)."""


def job_done(runs_dir: Path, spec: dict[str, Any]) -> bool:
    """A job is done when its folder holds the complete run of this very spec, by content (a
    retrained agent pins a new manifest SHA-256, so its old evaluation is redone)."""
    return check_run(job_dir(runs_dir, spec), spec) is None


def _without_digest(spec: dict[str, Any]) -> dict[str, Any]:
    params = spec.get("params")
    params = params if isinstance(params, dict) else {}
    return {**spec, "params": {k: v for k, v in params.items() if k != "manifest_sha256"}}


def spec_conflict(folder: Path, spec: dict[str, Any]) -> str | None:
    """How the run in ``folder`` differs from ``spec`` in a way that makes replacing it lose a
    result (``None``: no run there, the same spec, or only the pinned agent digest changed, i.e.
    the agent was retrained and its old evaluation is stale)."""
    saved = read_spec(folder)
    if saved is None:
        return None
    strip, strip_new = _without_digest(saved), _without_digest(json.loads(json.dumps(spec)))
    if strip == strip_new:
        return None
    diffs = sorted(k for k in set(strip) | set(strip_new) if strip.get(k) != strip_new.get(k))
    parts = []
    for k in diffs:
        if k == "episodes":
            parts.append(
                f"episodes: {len(saved.get('episodes', []))} there, {len(spec['episodes'])} asked"
            )
        else:
            parts.append(f"{k}: {strip.get(k)!r} there, {strip_new.get(k)!r} asked")
    return "; ".join(parts)


def run_job(spec: dict[str, Any], runs_dir: str) -> str:
    """Run one job (if not done) and return its folder. Pure function of ``spec``.

    Holds the job's lock while it checks, runs and writes, so a concurrent process running the
    same job waits, then finds it done.
    """
    out = job_dir(Path(runs_dir), spec)
    with job_lock(runs_dir, out.name):
        if job_done(Path(runs_dir), spec):
            return str(out)
        return _run_locked(spec, runs_dir, out)


def _run_locked(spec: dict[str, Any], runs_dir: str, out: Path) -> str:
    import torch

    torch.set_num_threads(1)
    from auvbench.experiments.evaluate import evaluate
    from auvbench.experiments.registry import make_planner

    record = start_record(spec=spec)
    start = time.perf_counter()
    planner = make_planner(spec["planner"], **spec["params"])
    paths: dict[int, Any] | None = {} if spec.get("save_paths") else None
    records: dict[int, dict[str, Any]] = {}
    rows = evaluate(
        planner, spec["task"], spec["episodes"], paths=paths, records=records, **spec["env"]
    )
    seconds = time.perf_counter() - start
    write_run(
        Path(runs_dir), out.name, rows, record, paths=paths, records=records, seconds=seconds
    )
    return str(out)


def run_jobs(
    specs: Sequence[dict[str, Any]],
    runs_dir: str | Path,
    backend: str = "local",
    jobs: int = 1,
    ray_address: str | None = None,
    progress: bool = True,
    on_done: Callable[[str], None] | None = None,
) -> list[str]:
    """Run every job not yet complete; returns the folders of all jobs.

    :param specs: job specs.
    :param runs_dir: the runs folder.
    :param backend: ``"local"`` (a process pool; ``jobs=1`` runs in this process) or ``"ray"``.
    :param jobs: worker processes for the local backend.
    :param ray_address: Ray cluster address (None: start Ray on this machine).
    :param progress: show a progress bar.
    :param on_done: called with each finished folder.
    :raises OutputPathError: ``runs_dir`` cannot be written (before any job runs).
    :raises RunConflictError: a job's folder holds a run of another spec (before any job runs).
    """
    check_output_dir(runs_dir, "runs folder")
    runs_dir = str(runs_dir)
    git_commit()  # record the commit of the code that runs, before any file is written
    clean_partial(Path(runs_dir))
    todo = []
    for spec in specs:
        folder = job_dir(Path(runs_dir), spec)
        reason = check_run(folder, spec)
        if reason is None:
            continue
        conflict = spec_conflict(folder, spec)
        if conflict is not None:
            raise RunConflictError(
                f"{folder} holds a run of another spec ({conflict}); nothing was run: use "
                "another runs folder, or remove that folder to replace it"
            )
        if folder.exists():
            print(f"auvbench: redoing {folder}: {reason}", file=sys.stderr, flush=True)
        todo.append(spec)
    bar = _progress(len(todo), progress)
    done: list[str] = []

    def finish(path: str) -> None:
        done.append(path)
        bar.update(1)
        if on_done:
            on_done(path)

    if backend == "ray":
        _run_ray(todo, runs_dir, ray_address, finish)
    elif backend != "local":
        raise ValueError(f"backend must be 'local' or 'ray', got {backend!r}")
    elif jobs <= 1:
        for spec in todo:
            finish(run_job(spec, runs_dir))
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = [pool.submit(run_job, spec, runs_dir) for spec in todo]
            for fut in as_completed(futures):
                finish(fut.result())
    bar.close()
    return [str(job_dir(Path(runs_dir), s)) for s in specs]


def _run_ray(
    todo: Sequence[dict[str, Any]], runs_dir: str, address: str | None, finish: Callable
) -> None:
    try:
        import ray
    except ImportError:
        raise RuntimeError("the Ray backend needs the extra: pip install 'auvbench[ray]'") from None
    started = False
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
        started = True
    try:
        remote = ray.remote(num_cpus=1)(run_job)
        pending = [remote.remote(spec, runs_dir) for spec in todo]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            finish(ray.get(ready[0]))
    finally:
        if started:
            ray.shutdown()


class _NullBar:
    def update(self, n: int) -> None:
        return None

    def close(self) -> None:
        return None


def _progress(total: int, enabled: bool) -> Any:
    if not enabled or total == 0 or os.environ.get("CI"):
        return _NullBar()
    from tqdm import tqdm

    return tqdm(total=total, desc="jobs", unit="job")
