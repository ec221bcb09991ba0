"""The job runner: dependency order, arguments made once dependencies finish, reuse, failures that
keep the running jobs' results, the backends, the progress line."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from auvbench.runner import Job, Progress, available_cores, run_graph


def mark(path: str, needs: list[str], delay: float = 0.0) -> str:
    """A job: fails unless every file in ``needs`` exists (its dependencies ran), then writes
    ``path`` (with this process's id) after ``delay`` seconds."""
    missing = [n for n in needs if not Path(n).is_file()]
    if missing:
        raise RuntimeError(f"ran before its dependencies: {missing}")
    time.sleep(delay)
    Path(path).write_text(str(os.getpid()))
    return path


def fail(message: str) -> None:
    """A job that fails."""
    raise ValueError(message)


def _mark_job(tmp: Path, name: str, after: tuple[str, ...] = (), delay: float = 0.0) -> Job:
    needs = [str(tmp / a) for a in after]
    return Job(key=name, fn=mark, args=(str(tmp / name), needs, delay), after=after)


@pytest.mark.parametrize("n_jobs", [1, 2])
def test_a_job_runs_only_after_the_jobs_it_waits_for(tmp_path: Path, n_jobs: int) -> None:
    # b and c wait for a slow a; d waits for b and c; e is free (listed last, may run first)
    jobs = [
        _mark_job(tmp_path, "d", ("b", "c")),
        _mark_job(tmp_path, "b", ("a",)),
        _mark_job(tmp_path, "c", ("a",)),
        _mark_job(tmp_path, "a", delay=0.3),
        _mark_job(tmp_path, "e"),
    ]
    results = run_graph(jobs, n_jobs=n_jobs, progress=False)
    assert results == {k: str(tmp_path / k) for k in "abcde"}
    pids = {int((tmp_path / k).read_text()) for k in "abcde"}
    # one process runs every job in this process; a pool runs them in its workers
    assert (pids == {os.getpid()}) if n_jobs == 1 else (os.getpid() not in pids)


def test_the_costliest_ready_job_starts_first(tmp_path: Path) -> None:
    # Longest first, equal costs in list order, a job only once it may run: b and c cost the
    # most (b listed first), e (the costliest) waits for b, d waits for the cheap a.
    costs = {"a": 1.0, "b": 5.0, "c": 5.0, "d": 3.0, "e": 9.0}
    after = {"d": ("a",), "e": ("b",)}
    jobs = [
        Job(k, mark, args=(str(tmp_path / k), [str(tmp_path / a) for a in after.get(k, ())]),
            after=after.get(k, ()), cost=c)
        for k, c in costs.items()
    ]  # fmt: skip
    order: list[str] = []
    run_graph(jobs, n_jobs=1, progress=False, on_done=lambda job, _: order.append(job.key))
    assert order == ["b", "e", "c", "a", "d"]


def test_evaluation_jobs_cost_by_planner_and_episodes() -> None:
    from auvbench.experiments.jobs import job_cost

    apf = {"planner": "apf", "episodes": list(range(100))}
    assert job_cost({**apf, "planner": "reference"}) > 10 * job_cost(apf)  # a search per scene
    assert job_cost({**apf, "episodes": list(range(50))}) == pytest.approx(job_cost(apf) / 2)


def test_prepare_makes_the_arguments_once_the_dependencies_have_finished(tmp_path: Path) -> None:
    seen = []

    def prepare() -> tuple | None:
        seen.append((tmp_path / "a").read_text())  # a has written its file by now
        return (str(tmp_path / "b"), [str(tmp_path / "a")])

    def nothing_to_do() -> None:
        return None

    jobs = [
        Job("b", mark, after=("a",), prepare=prepare),
        _mark_job(tmp_path, "a"),
        Job("c", mark, args=(str(tmp_path / "c"), []), after=("b",), prepare=nothing_to_do),
    ]
    results = run_graph(jobs, n_jobs=2, progress=False)
    assert seen == [(tmp_path / "a").read_text()]
    assert results["c"] is None and not (tmp_path / "c").exists()  # reused: never run
    assert (tmp_path / "b").is_file()


@pytest.mark.parametrize("n_jobs", [1, 2])
def test_a_failure_stops_new_jobs_keeps_running_ones_and_is_raised(
    tmp_path: Path, n_jobs: int
) -> None:
    jobs = [
        Job("bad", fail, args=("boom",)),
        _mark_job(tmp_path, "slow", delay=0.5),  # running beside "bad" with two workers
        _mark_job(tmp_path, "after-bad", ("bad",)),
        _mark_job(tmp_path, "later", ("slow",)),
    ]
    with pytest.raises(ValueError, match="boom"):
        run_graph(jobs, n_jobs=n_jobs, progress=False)
    assert not (tmp_path / "after-bad").exists()  # its dependency failed
    assert not (tmp_path / "later").exists()  # nothing new is handed out after a failure
    # with two workers the job running beside the failed one finished and kept its result
    assert (tmp_path / "slow").is_file() is (n_jobs == 2)


def test_bad_job_lists_and_arguments_are_refused_before_anything_runs(tmp_path: Path) -> None:
    a = _mark_job(tmp_path, "a")
    with pytest.raises(ValueError, match="repeated"):
        run_graph([a, a], progress=False)
    with pytest.raises(ValueError, match="not in the list.*'x'"):
        run_graph([_mark_job(tmp_path, "b", ("x",))], progress=False)
    with pytest.raises(ValueError, match="backend"):
        run_graph([a], backend="dask", progress=False)
    with pytest.raises(ValueError, match="jobs must be"):
        run_graph([a], n_jobs=0, progress=False)
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_progress_counts_done_running_left_and_the_steps_of_this_call() -> None:
    counters = {"a": 1000, "b": 0}  # "a" had 1000 steps before this call: not counted
    jobs = {k: Job(k, mark, steps=lambda k=k: counters[k]) for k in counters}
    bar = Progress("test", total=4, enabled=False)
    bar.started(jobs["a"])
    bar.started(jobs["b"])
    bar.skipped()
    assert bar.postfix().startswith("running 2, left 1, ")
    counters["a"], counters["b"] = 1300, 200
    bar.finished(jobs["a"])
    assert bar.finished_steps == 300
    start = bar.start
    text = bar.postfix()
    rate = 500 / (time.perf_counter() - start)
    shown = float(text.split(", ")[-1].removesuffix(" steps/s").replace(",", ""))
    assert text.startswith("running 1, left 1, ") and shown == pytest.approx(rate, rel=0.5)


def test_available_cores_is_the_affinity_mask() -> None:
    assert available_cores() == len(os.sched_getaffinity(0))
