"""The job runner: a list of jobs, some waiting for others, run on a local process pool or on Ray,
with one line of progress for the whole list.

A :class:`Job` is a module-level function and its arguments (plain data), so a worker process
or a Ray worker can run it; it writes its own result (a run folder, atomically) and returns it.
Training and evaluation jobs go through the same runner (:func:`run_graph`), so one pool or one
Ray cluster runs a whole sweep or reproduction: a job whose ``after`` jobs have not finished
waits, and a job may make its arguments only when they have (``prepare``: an evaluation of an
agent needs the digest of the agent that its training job exported).

Backends: ``local`` with ``jobs=1`` runs every job in this process, one after the other;
``local`` with ``jobs=N`` a pool of N worker processes; ``ray`` a Ray cluster (``ray_address``,
or a Ray started on this machine for the call when none is running), one CPU per job. At most as
many jobs are handed out as there are workers (``jobs``; with Ray, the cluster's CPUs), so
"running" means running, and a failure stops the handing out: the jobs already running finish
(their results are kept), then the first error is raised. Each job runs with one torch thread.
Jobs write their results to files, so on a Ray cluster of several machines the runs folder (and
the agents' folder) must be on a filesystem every node sees at the same path; a local Ray's
workers share this process's working directory.

This module is below :mod:`auvbench.agents` and :mod:`auvbench.experiments`, and imports neither.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

#: The backends :func:`run_graph` knows.
BACKENDS = ("local", "ray")
#: What a backend's ``wait`` returns per finished job: its handle, its error or ``None``, its
#: result.
Outcome = tuple[Any, BaseException | None, Any]


@dataclass
class Job:
    """One job of a job list.

    :param key: unique name of the job (its result folder), what ``after`` refers to.
    :param fn: a module-level function (workers import it by name); called as ``fn(*args)``.
    :param args: its arguments (plain, picklable data).
    :param after: keys of the jobs that must finish first.
    :param prepare: called in this process once the ``after`` jobs have finished; returns the
        arguments to run ``fn`` with, or ``None``: nothing to do (the result of an earlier run
        is reused).
    :param steps: called in this process while the job runs: environment steps done so far
        (for the steps/s of the progress line), or ``None`` for a job without steps.
    :param kind: what the job does, as the progress line counts it (``"train"``, ``"evaluate"``).
    :param cost: its expected running time, seconds (a rough estimate is enough): of the jobs
        that may start, the costliest starts first, and equal costs keep list order. Longest
        first keeps every worker busy to the end instead of leaving one long job to run alone.
    """

    key: str
    fn: Callable[..., Any]
    args: tuple[Any, ...] = ()
    after: tuple[str, ...] = ()
    prepare: Callable[[], tuple[Any, ...] | None] | None = None
    steps: Callable[[], int] | None = None
    kind: str = "job"
    cost: float = 1.0


def available_cores() -> int:
    """CPU cores this process may run on (its affinity mask where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def call(fn: Callable[..., Any], args: tuple[Any, ...]) -> Any:
    """Run one job in a worker: one torch thread (jobs run side by side, one per core)."""
    try:
        import torch
    except ImportError:  # pragma: no cover - torch is a dependency
        pass
    else:
        torch.set_num_threads(1)
    return fn(*args)


# --------------------------------------------------------------------------- progress


class Progress:
    """One line for a whole job list: ``<label>: done/total [elapsed<left, running R, left L,
    S steps/s]`` (a ``tqdm`` bar on stderr; nothing with ``enabled=False`` or under ``CI``).

    Steps/s is the environment steps of the running and finished jobs of this call (their
    ``steps`` counters) over the wall time since it started.
    """

    def __init__(self, label: str, total: int, enabled: bool = True) -> None:
        self.label, self.total = label, total
        self.start = time.perf_counter()
        self.running: dict[str, Job] = {}
        self.base: dict[str, int] = {}
        self.finished_steps = 0
        self.done = 0
        self.lock = threading.Lock()
        self.bar: Any = None
        if enabled and total > 0 and not os.environ.get("CI"):
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=label, unit="job", dynamic_ncols=True)

    def _steps(self, job: Job) -> int:
        if job.steps is None:
            return 0
        try:
            now = job.steps()
        except OSError:  # a file the job is rewriting
            return 0
        if now < self.base.get(job.key, 0):  # the job started its folder again
            self.base[job.key] = 0
        return now - self.base.get(job.key, 0)

    def started(self, job: Job) -> None:
        with self.lock:
            self.running[job.key] = job
            self.base[job.key] = 0
            self.base[job.key] = self._steps(job)
        self.refresh()

    def finished(self, job: Job) -> None:
        with self.lock:
            if job.key in self.running:
                self.finished_steps += self._steps(job)
                del self.running[job.key]
            self.done += 1
            if self.bar is not None:
                self.bar.update(1)
        self.refresh()

    def skipped(self) -> None:
        with self.lock:
            self.done += 1
            if self.bar is not None:
                self.bar.update(1)

    def postfix(self) -> str:
        """``running R, left L[, S steps/s]``."""
        with self.lock:
            steps = self.finished_steps + sum(self._steps(j) for j in self.running.values())
            counted = any(j.steps is not None for j in self.running.values())
            running = len(self.running)
            left = self.total - self.done - running
        text = f"running {running}, left {left}"
        if steps or counted:
            text += f", {steps / max(time.perf_counter() - self.start, 1e-9):,.0f} steps/s"
        return text

    def refresh(self) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(self.postfix(), refresh=True)

    def close(self) -> None:
        if self.bar is not None:
            self.refresh()
            self.bar.close()


@contextlib.contextmanager
def _ticker(progress: Progress, every: float = 2.0) -> Iterator[None]:
    """Refresh the line every ``every`` s from a thread (for jobs run in this process)."""
    stop = threading.Event()

    def tick() -> None:
        while not stop.wait(every):
            progress.refresh()

    thread = threading.Thread(target=tick, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


# --------------------------------------------------------------------------- backends


@dataclass(eq=False)
class _Pending:
    """A job handed to the serial backend (hashable by identity, like a future)."""

    fn: Callable[..., Any]
    args: tuple[Any, ...]


class _Serial:
    """Every job in this process, one at a time."""

    slots = 1

    def submit(self, job: Job, args: tuple[Any, ...]) -> Any:
        return _Pending(job.fn, args)

    def wait(self, handles: list[Any], timeout: float) -> list[Outcome]:
        pending = handles[0]
        try:
            return [(pending, None, call(pending.fn, pending.args))]
        except Exception as exc:  # noqa: BLE001 - the runner re-raises it
            return [(handles[0], exc, None)]


class _Pool:
    """A pool of worker processes."""

    def __init__(self, workers: int) -> None:
        from concurrent.futures import ProcessPoolExecutor

        self.slots = workers
        self.pool = ProcessPoolExecutor(max_workers=workers)

    def submit(self, job: Job, args: tuple[Any, ...]) -> Any:
        return self.pool.submit(call, job.fn, args)

    def wait(self, handles: list[Any], timeout: float) -> list[Outcome]:
        from concurrent.futures import FIRST_COMPLETED, wait

        done, _ = wait(handles, timeout=timeout, return_when=FIRST_COMPLETED)
        return [(h, h.exception(), None if h.exception() else h.result()) for h in done]

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


class _Ray:
    """A Ray cluster: the one this process is connected to, the one at ``address``, or one
    started here for this call (stopped at the end)."""

    def __init__(self, address: str | None) -> None:
        try:
            import ray
        except ImportError:
            raise RuntimeError(
                "the Ray backend needs the extra: pip install 'auvbench[ray]'"
            ) from None
        self.ray = ray
        self.started = False
        if not ray.is_initialized():
            ray.init(address=address, include_dashboard=False, log_to_driver=False)
            self.started = True
        self.remote = ray.remote(num_cpus=1)(call)
        self.slots = max(1, int(ray.cluster_resources().get("CPU", 1)))

    def submit(self, job: Job, args: tuple[Any, ...]) -> Any:
        return self.remote.remote(job.fn, args)

    def wait(self, handles: list[Any], timeout: float) -> list[Outcome]:
        ready, _ = self.ray.wait(handles, num_returns=1, timeout=timeout)
        out: list[Outcome] = []
        for h in ready:
            try:
                out.append((h, None, self.ray.get(h)))
            except Exception as exc:  # noqa: BLE001 - the runner re-raises it
                out.append((h, exc, None))
        return out

    def close(self) -> None:
        if self.started:
            self.ray.shutdown()


def _backend(backend: str, jobs: int, ray_address: str | None) -> Any:
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")
    if backend == "ray":
        return _Ray(ray_address)
    return _Serial() if jobs == 1 else _Pool(jobs)


# --------------------------------------------------------------------------- the runner


@dataclass
class _Graph:
    """Which jobs wait, which may start."""

    jobs: Sequence[Job]
    done: set[str] = field(default_factory=set)

    def __post_init__(self) -> None:
        keys = [j.key for j in self.jobs]
        if len(set(keys)) != len(keys):
            dup = sorted({k for k in keys if keys.count(k) > 1})
            raise ValueError(f"job keys must be unique; repeated: {dup}")
        unknown = sorted({a for j in self.jobs for a in j.after} - set(keys))
        if unknown:
            raise ValueError(f"jobs wait for jobs that are not in the list: {unknown}")
        self.waiting = list(self.jobs)

    def ready(self) -> Job | None:
        """The costliest waiting job whose ``after`` jobs are done, the first in list order of
        equally costly ones (taken off the list)."""
        best = -1
        for i, job in enumerate(self.waiting):
            if all(a in self.done for a in job.after):
                if best < 0 or job.cost > self.waiting[best].cost:
                    best = i
        return None if best < 0 else self.waiting.pop(best)


def run_graph(
    jobs: Sequence[Job],
    backend: str = "local",
    n_jobs: int = 1,
    ray_address: str | None = None,
    progress: bool = True,
    label: str = "jobs",
    on_done: Callable[[Job, Any], None] | None = None,
) -> dict[str, Any]:
    """Run a job list in dependency order; returns each job's result by key (``None`` for a job
    whose ``prepare`` found nothing to do).

    :param jobs: the jobs; a job runs after every job in its ``after``.
    :param backend: ``"local"`` or ``"ray"``.
    :param n_jobs: worker processes of the local backend (1: in this process).
    :param ray_address: Ray cluster address (None: the running one, or a local one).
    :param progress: show the progress line.
    :param label: what the progress line is called.
    :param on_done: called in this process with each finished job and its result.
    :raises ValueError: a bad backend or worker count, repeated keys, an unknown ``after``.
    :raises Exception: the first error of a job (after the running jobs have finished).
    """
    graph = _Graph(jobs)
    runner = _backend(backend, n_jobs, ray_address)
    bar = Progress(label, len(jobs), progress)
    results: dict[str, Any] = {}
    running: dict[Any, Job] = {}
    error: BaseException | None = None
    serial = isinstance(runner, _Serial)
    try:
        with _ticker(bar) if serial and bar.bar is not None else contextlib.nullcontext():
            while True:
                while error is None and len(running) < runner.slots:
                    job = graph.ready()
                    if job is None:
                        break
                    args = job.args if job.prepare is None else job.prepare()
                    if args is None:  # reused: nothing to run
                        results[job.key] = None
                        graph.done.add(job.key)
                        bar.skipped()
                        continue
                    running[runner.submit(job, args)] = job
                    bar.started(job)
                if not running:
                    break
                for handle, exc, result in runner.wait(list(running), timeout=1.0):
                    job = running.pop(handle)
                    bar.finished(job)
                    if exc is not None:  # raised once the running jobs have finished
                        if running and error is None:
                            print(
                                f"auvbench: job {job.key} failed ({type(exc).__name__}); "
                                f"waiting for the {len(running)} running jobs to finish",
                                file=sys.stderr,
                                flush=True,
                            )
                        error = error or exc
                        continue
                    results[job.key] = result
                    graph.done.add(job.key)
                    if on_done is not None:
                        on_done(job, result)
                bar.refresh()
            if error is None and graph.waiting:  # pragma: no cover - _Graph checks the keys
                raise RuntimeError(f"jobs never became ready: {[j.key for j in graph.waiting]}")
    finally:
        bar.close()
        if hasattr(runner, "close"):
            runner.close()
    if error is not None:
        raise error
    return results
