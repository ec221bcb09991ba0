"""Hardening of the experiments layer: one-line CLI errors before any work, run folders trusted by
content, stale folders kept out of tables, nothing deleted silently, concurrent invocations."""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from auvbench.envs.auv_env import AUVEnv
from auvbench.experiments import jobs as jobs_mod
from auvbench.experiments.cli import main
from auvbench.experiments.evaluate import episode_seeds
from auvbench.experiments.jobs import (
    RunConflictError,
    job_dir,
    job_spec,
    run_jobs,
)
from auvbench.experiments.reproduce import ReproduceConfig
from auvbench.experiments.runs import (
    EVALUATIONS,
    OutputPathError,
    check_output_dir,
    check_run,
    clean_partial,
    read_episodes,
)
from auvbench.experiments.tables import load_cells
from auvbench.records import EVALUATION, RunFolder

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "models"


@pytest.fixture
def no_work(monkeypatch: pytest.MonkeyPatch) -> None:
    """Any env step fails the test: bad input must be refused before the work starts."""

    def step(self: AUVEnv, action: object) -> None:
        raise AssertionError("an episode started before the input was checked")

    monkeypatch.setattr(AUVEnv, "step", step)


def _one_line_error(capsys: pytest.CaptureFixture, argv: list[str]) -> str:
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse's own errors exit
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def _bad_cases(tmp: Path) -> list[tuple[list[str], str]]:
    a_file = tmp / "a_file"
    a_file.write_text("x")
    folder = tmp / "a_folder"
    folder.mkdir()
    zip_model = tmp / "model.zip"
    zip_model.write_bytes(b"PK")
    ev = ["evaluate", "--task", "GNRON", "--planner", "apf", "--episodes", "2"]
    rep = ["reproduce", "--quick", "--tasks", "GNRON", "--planners", "apf"]
    plan = ["plan", "--task", "GNRON", "--planner", "apf"]
    return [
        ([*ev, "--runs", str(a_file)], f"--runs {a_file} is a file"),
        ([*ev, "--runs", str(a_file / "sub")], f"is under {a_file}"),
        ([*ev, "--seed", "-1"], "--seed: must be >= 0, got -1"),
        ([*ev[:-1], "0"], "--episodes: must be >= 1"),
        ([*ev[:-1], "101"], "--episodes must be in 1..100"),
        ([*ev[:-1], "ten"], "--episodes: invalid positive integer value: 'ten'"),
        ([*ev[:4], "ppo", "--model", str(zip_model)], "SB3 zip"),
        ([*rep, "--out", str(a_file)], f"--out {a_file} is a file"),
        ([*rep, "--runs", str(a_file / "x")], f"is under {a_file}"),
        ([*rep, "--episodes", "-1"], "--episodes: must be >= 1, got -1"),
        ([*rep, "--episodes", "1000"], "--episodes must be in 1..100, got 1000"),
        ([*rep, "--jobs", "0"], "--jobs: must be >= 1"),
        ([*rep, "--readme", str(tmp / "nope.md")], "--readme"),
        ([*plan, "--seed", "-1"], "--seed: must be >= 0, got -1"),
        ([*plan, "--plot", str(folder)], f"--plot {folder} is a folder"),
        ([*plan, "--plot", str(tmp / "x.tmp")], "unsupported figure format '.tmp'"),
        ([*plan, "--plot", str(a_file / "x.png")], f"is under {a_file}"),
        ([*plan[:4], "ppo", "--model", str(tmp / "none")], "no such file or folder"),
        (["demo", "--seed", "-3"], "--seed: must be >= 0"),
        (["demo", "--out", str(folder)], f"--out {folder} is a folder"),
        (["plot", str(tmp / "missing")], "no such folder"),
        (["plot", str(folder), "--out", str(a_file)], f"--out {a_file} is a file"),
        (["train", "--task", "GNRON", "--seed", "-1"], "--seed: must be >= 0"),
        (["train", "--task", "GNRON", "--timesteps", "0"], "--timesteps: must be >= 1"),
        (["train", "--task", "GNRON", "--out", str(a_file)], f"--out {a_file} is a file"),
        (["train", "--task", "GNRON", "--hyperparams", str(tmp / "no.yaml")], "no such file"),
        (["train", "--task", "Pong"], "Pong"),
        (["bogus"], "invalid choice: 'bogus'"),
    ]


def test_every_bad_cli_input_is_one_line_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture, no_work: None
) -> None:
    for argv, needle in _bad_cases(tmp_path):
        line = _one_line_error(capsys, argv)
        assert needle in line, (argv, line)
        assert line.startswith("auvbench"), line


def test_unwritable_runs_folder_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch, no_work: None
) -> None:
    # as root, a read-only mode does not stop writing; simulate the OS refusal instead
    locked = tmp_path / "locked"
    real_touch = Path.touch

    def touch(self: Path, *args: object, **kwargs: object) -> None:
        if self.parent == locked:
            raise PermissionError(13, "Permission denied", str(self))
        real_touch(self, *args, **kwargs)

    monkeypatch.setattr(Path, "touch", touch)
    line = _one_line_error(
        capsys, ["evaluate", "--task", "GNRON", "--planner", "apf", "--runs", str(locked)]
    )
    assert f"--runs {locked}: cannot write there (Permission denied)" in line
    with pytest.raises(OutputPathError, match="cannot write there"):
        check_output_dir(locked, "runs folder")


def test_corrupt_run_files_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    run = tmp_path / "runs" / "GNRON__apf__0"
    run_jobs([job_spec("GNRON", "apf", [0], env={"randomize": False}, save_paths=True)],
             tmp_path / "runs", progress=False)  # fmt: skip
    (run / "paths.npz").write_bytes(b"PK\x03\x04 not a zip")
    line = _one_line_error(capsys, ["plot", str(run), "--out", str(tmp_path / "fig")])
    assert "paths.npz: unreadable" in line
    # an evaluate folder saves no trajectories: plot says so instead of exiting 0 silently
    (run / "paths.npz").unlink()
    line = _one_line_error(capsys, ["plot", str(run)])
    assert "saved no trajectories" in line


def test_the_console_script_prints_no_traceback(tmp_path: Path) -> None:
    (tmp_path / "f").write_text("x")
    for argv, needle in (
        (["plan", "--seed", "-1"], "--seed: must be >= 0"),
        (["evaluate", "--task", "GNRON", "--planner", "apf", "--runs", "f"], "--runs f is a file"),
    ):
        res = subprocess.run(
            [sys.executable, "-m", "auvbench.experiments.cli", *argv],
            cwd=tmp_path, capture_output=True, text=True, timeout=300,
        )  # fmt: skip
        assert res.returncode == 2
        assert len(res.stderr.strip().splitlines()) == 1 and needle in res.stderr, res.stderr
        assert "Traceback" not in res.stderr


# --------------------------------------------------------------------------- API inputs


@pytest.mark.parametrize(
    ("seeds", "exc", "needle"),
    [
        ("12", TypeError, "seeds: must be an iterable of integers"),
        (b"12", TypeError, "seeds: must be an iterable"),
        (5, TypeError, "seeds: must be an iterable"),
        ([1, 2.5], TypeError, r"seeds\[1\]: must be an integer, got float"),
        ([True], TypeError, r"seeds\[0\]: must be an integer, got bool"),
        ([3, -1], ValueError, r"seeds\[1\]: must be >= 0"),
        ([], ValueError, "no episode seeds"),
    ],
)
def test_evaluate_seeds_are_checked(seeds: object, exc: type, needle: str) -> None:
    with pytest.raises(exc, match=needle):
        episode_seeds(seeds)  # type: ignore[arg-type]


def test_evaluate_rejects_a_string_of_seeds() -> None:
    import auvbench

    with pytest.raises(TypeError, match="seeds: must be an iterable"):
        auvbench.evaluate("apf", "auvbench/GNRON-v0", seeds="12")
    assert episode_seeds(np.arange(3)) == [0, 1, 2]


@pytest.mark.parametrize("episodes", [0, -1, 101, 1000, True, 2.0])
def test_reproduce_config_bounds_the_episodes(episodes: object) -> None:
    with pytest.raises(ValueError, match="episodes: must be an integer in 1..100"):
        ReproduceConfig(episodes=episodes)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- run folders

SPEC = job_spec("GNRON", "apf", [1_000_000, 1_000_001, 1_000_002])


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A runs folder holding the finished run of :data:`SPEC`."""
    runs = tmp_path_factory.mktemp("runs")
    run_jobs([SPEC], runs, progress=False)
    return runs


def _copy(finished: Path, tmp: Path) -> tuple[Path, Path]:
    runs = tmp / "runs"
    shutil.copytree(finished, runs)
    return runs, job_dir(runs, SPEC)


def _rows(text: str, tmp: Path) -> list[dict]:
    (tmp / "good.csv").write_text(text)
    return read_episodes(tmp / "good.csv")


def _results(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "compute_us_per_step"} for r in rows]


def _cut_at_row(text: str) -> str:
    return "".join(text.splitlines(keepends=True)[:-1])  # the last episode's row is gone


def _cut_mid_row(text: str) -> str:
    return text[: len(text) - 40]


def _float_column(header: str) -> int:
    """The index of a float column (``travel_time``), by name: the columns move as metrics are
    added."""
    return header.rstrip("\n").split(",").index("travel_time")


def _garbage(text: str) -> str:
    lines = text.splitlines(keepends=True)
    cells = lines[2].split(",")
    cells[_float_column(lines[0])] = "garbage"
    return "".join([*lines[:2], ",".join(cells), *lines[3:]])


def _infinite(text: str) -> str:
    lines = text.splitlines(keepends=True)
    cells = lines[1].split(",")
    cells[_float_column(lines[0])] = "inf"
    return "".join([lines[0], ",".join(cells), *lines[2:]])


@pytest.mark.parametrize(
    ("damage", "reason"),
    [
        (_cut_at_row, "episodes.csv holds 2 episodes, the spec asks for 3"),
        (_cut_mid_row, "missing value"),
        (lambda _: "", "unexpected columns"),
        (_garbage, "could not convert string to float: 'garbage'"),
        (_infinite, "must be a finite number or empty"),
    ],
)  # fmt: skip
def test_a_damaged_episodes_file_is_redone(
    finished: Path, tmp_path: Path, capsys: pytest.CaptureFixture, damage: object, reason: str
) -> None:
    runs, run = _copy(finished, tmp_path)
    good = (run / "episodes.csv").read_text()
    (run / "episodes.csv").write_text(damage(good))  # type: ignore[operator]
    assert reason in (check_run(run, SPEC) or "")
    run_jobs([SPEC], runs, progress=False)
    err = capsys.readouterr().err
    assert f"redoing {run}" in err and reason in err
    assert check_run(run, SPEC) is None
    # redone: the same episodes with the same results (compute time is a measurement)
    assert _results(read_episodes(run / "episodes.csv")) == _results(_rows(good, tmp_path))


def test_a_run_without_done_json_is_redone(finished: Path, tmp_path: Path) -> None:
    runs, run = _copy(finished, tmp_path)
    (run / "done.json").unlink()
    assert check_run(run, SPEC) == "no done.json (the job did not finish)"
    run_jobs([SPEC], runs, progress=False)
    assert check_run(run, SPEC) is None


def test_a_complete_run_is_not_redone(finished: Path, tmp_path: Path) -> None:
    runs, run = _copy(finished, tmp_path)
    before = (run / "done.json").stat().st_mtime_ns
    run_jobs([SPEC], runs, progress=False)
    assert (run / "done.json").stat().st_mtime_ns == before


def test_another_spec_is_refused_and_nothing_is_lost(
    finished: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    runs, run = _copy(finished, tmp_path)
    before = (run / "episodes.csv").read_text()
    fewer = job_spec("GNRON", "apf", SPEC["episodes"][:2])
    with pytest.raises(RunConflictError, match="episodes: 3 there, 2 asked"):
        run_jobs([fewer], runs, progress=False)
    assert (run / "episodes.csv").read_text() == before
    # the CLI says so in one line, naming the folder
    line = _one_line_error(
        capsys,
        ["evaluate", "--task", "GNRON", "--planner", "apf", "--episodes", "2", "--runs", str(runs)],
    )
    assert str(run) in line and "another spec" in line
    assert (run / "episodes.csv").read_text() == before
    # a different label gets its own folder
    assert main([*["evaluate", "--task", "GNRON", "--planner", "apf", "--episodes", "2"],
                 "--runs", str(runs), "--label", "apf-short"]) == 0  # fmt: skip
    assert len(read_episodes(runs / "GNRON__apf-short__0" / "episodes.csv")) == 2


def _conflict(run: Path, spec: dict) -> str | None:
    return EVALUATIONS.conflict(RunFolder(run, EVALUATION), spec)


def test_only_a_retrained_agent_replaces_its_evaluation(tmp_path: Path) -> None:
    old = job_spec("GNRON", "ppo", [1], params={"model": "m", "manifest_sha256": "a" * 64})
    run = tmp_path / "GNRON__ppo__0"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"spec": old}))
    retrained = job_spec("GNRON", "ppo", [1], params={"model": "m", "manifest_sha256": "b" * 64})
    assert _conflict(run, retrained) is None
    other_model = job_spec("GNRON", "ppo", [1], params={"model": "n", "manifest_sha256": "a" * 64})
    assert "params" in (_conflict(run, other_model) or "")


def test_an_evaluation_never_replaces_a_training_run(tmp_path: Path) -> None:
    # a training sweep's run folder has the same name pattern as an evaluation job's
    from auvbench.agents.run_folder import RUN_FILE
    from auvbench.experiments.jobs import RunConflictError, check_conflict

    run = tmp_path / "GNRON__ppo__0"
    run.mkdir()
    (run / RUN_FILE).write_text("{}")
    with pytest.raises(RunConflictError, match="training run"):
        check_conflict(run, job_spec("GNRON", "ppo", [1], params={"model": "m"}))
    assert (run / RUN_FILE).is_file()


def test_regenerated_suite_scenes_replace_the_cell_evaluation(tmp_path: Path) -> None:
    # a suite job pins its scenes' digest in env: new scenes with the same seeds are a stale
    # run (redone), another cell is another spec (refused)
    env = {"family": "GNRON", "level": "easy", "regime": "still", "split": "test"}
    old = job_spec("GNRON-easy-still", "mpf-vs", [1], env={**env, "scenes_sha256": "a" * 64})
    run = tmp_path / "GNRON-easy-still__mpf-vs__0"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"spec": old}))
    regenerated = job_spec("GNRON-easy-still", "mpf-vs", [1],
                           env={**env, "scenes_sha256": "b" * 64})  # fmt: skip
    assert _conflict(run, regenerated) is None
    assert check_run(run, regenerated) is not None  # not complete for the new spec: redone
    other = job_spec("GNRON-easy-still", "mpf-vs", [1],
                     env={**env, "level": "hard", "scenes_sha256": "a" * 64})  # fmt: skip
    assert "env" in (_conflict(run, other) or "")


def test_tables_read_only_this_job_list(finished: Path, tmp_path: Path) -> None:
    runs, run = _copy(finished, tmp_path)
    stale = runs / "GNRON__apf__7"  # e.g. an agent seed no longer in --models
    shutil.copytree(run, stale)
    assert set(load_cells(runs)[("GNRON", "apf")].runs) == {0, 7}
    assert set(load_cells(runs, [run])[("GNRON", "apf")].runs) == {0}


def test_stale_agent_seeds_do_not_leak_into_reproduce_tables(tmp_path: Path) -> None:
    models = tmp_path / "models"
    for seed in (0, 1):
        shutil.copytree(MODELS / "GNRON" / f"seed{seed}", models / "GNRON" / f"seed{seed}")
    cfg = dict(runs=tmp_path / "runs", tasks=["GNRON"], planners=["ppo"], episodes=1,
               progress=False)  # fmt: skip

    def n_seeds(out: Path) -> list[str]:
        with open(out / "eval.csv") as f:
            return [row["n_seeds"] for row in csv.DictReader(f) if row["method"] == "ppo"]

    from auvbench.experiments.reproduce import reproduce

    reproduce(ReproduceConfig(out=tmp_path / "o1", models=models, **cfg))
    assert n_seeds(tmp_path / "o1") == ["2"]
    shutil.rmtree(models / "GNRON" / "seed1")
    reproduce(ReproduceConfig(out=tmp_path / "o2", models=models, **cfg))
    assert n_seeds(tmp_path / "o2") == ["1"]
    reproduce(ReproduceConfig(out=tmp_path / "o3", models=tmp_path / "nonexistent", **cfg))
    assert n_seeds(tmp_path / "o3") == []


# --------------------------------------------------------------------------- concurrency


def test_cleanup_leaves_a_live_jobs_temporaries_alone(tmp_path: Path) -> None:
    name = "GNRON__apf__0"
    tmp = tmp_path / f".tmp-{name}-{'0' * 32}"
    tmp.mkdir()
    with RunFolder(tmp_path / name, EVALUATION).lock():  # a live process is writing this job
        assert clean_partial(tmp_path) == 0
        assert tmp.is_dir()
    assert clean_partial(tmp_path) == 1  # its owner is gone: the leftover goes
    assert not tmp.exists()


@pytest.mark.expensive
def test_two_reproduce_runs_on_one_folder_both_finish_with_correct_tables(tmp_path: Path) -> None:
    from tests.experiments.test_reproduce import SMALL, _cli, _no_partial_files, _tables

    runs = tmp_path / "runs"
    cmd = [sys.executable, "-m", "auvbench.experiments.cli", "reproduce", *SMALL,
           "--runs", str(runs)]  # fmt: skip
    procs = [
        subprocess.Popen([*cmd, "--out", str(tmp_path / f"out{i}")], cwd=tmp_path,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for i in (1, 2)
    ]  # fmt: skip
    results = [p.communicate(timeout=600) for p in procs]
    for p, (_, err) in zip(procs, results, strict=True):
        assert p.returncode == 0, err
    single = _cli("reproduce", *SMALL, "--runs", str(tmp_path / "r"), "--out",
                  str(tmp_path / "single"), cwd=tmp_path)  # fmt: skip
    assert single.returncode == 0, single.stderr
    assert _tables(tmp_path / "out1") == _tables(tmp_path / "single")
    assert _tables(tmp_path / "out2") == _tables(tmp_path / "single")
    _no_partial_files(runs)
    # each job ran once: both invocations' tables come from the same folders
    assert all("redoing" not in err for _, err in results)


def test_run_job_waits_for_the_lock_then_finds_the_job_done(finished: Path, tmp_path: Path) -> None:
    import threading

    runs, run = _copy(finished, tmp_path)
    (run / "done.json").unlink()  # not done: whoever holds the lock redoes it
    result: list[str] = []
    with RunFolder(run, EVALUATION).lock():
        worker = threading.Thread(target=lambda: result.append(jobs_mod.run_job(SPEC, str(runs))))
        worker.start()
        worker.join(timeout=1.0)
        assert worker.is_alive() and not result  # waits while another process holds the job
        write = run / "done.json"
        write.write_text(json.dumps({"episodes": 3}))  # the holder finishes the job
    worker.join(timeout=60)
    assert result == [str(run)]
    assert json.loads((run / "done.json").read_text()) == {"episodes": 3}  # not run again
