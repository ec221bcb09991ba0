"""reproduce: interrupt-and-resume and backend equivalence (real subprocesses), CLI errors
(``main(argv)`` in this process: the console script's own one-line errors are
``test_hardening.test_the_console_script_prints_no_traceback``)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

SMALL = ["--quick", "--tasks", "GNRON", "--planners", "apf", "mpf-vs", "--episodes", "3"]


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "auvbench.experiments.cli", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
    )


def _main(*args: str, cwd: Path, capsys: pytest.CaptureFixture,
          monkeypatch: pytest.MonkeyPatch) -> tuple[int, str]:  # fmt: skip
    """``auvbench *args`` in this process, in ``cwd``: its exit status and stderr."""
    from auvbench.experiments.cli import main

    monkeypatch.chdir(cwd)
    capsys.readouterr()
    code = main(list(args))
    return code, capsys.readouterr().err


def _tables(out: Path) -> dict[str, str]:
    # compute time per step (the last column of the per-task tables) is a measurement, not a
    # result: drop it before comparing; every other cell must match
    def strip(line: str) -> str:
        cells = line.split("|")
        return "|".join(cells[:-2] + cells[-1:]) if len(cells) > 10 else line

    return {
        f.name: "\n".join(map(strip, f.read_text().split("\n"))) for f in sorted(out.glob("*.md"))
    }


def _no_partial_files(*roots: Path) -> None:
    for root in roots:
        bad = [p for p in root.rglob("*") if ".tmp" in p.name]
        assert bad == [], bad


@pytest.mark.expensive
def test_interrupted_reproduce_resumes_without_redoing_or_losing_anything(tmp_path: Path) -> None:
    runs, out = tmp_path / "runs", tmp_path / "results"
    args = [*SMALL, "--runs", str(runs), "--out", str(out)]
    proc = subprocess.Popen(
        [sys.executable, "-m", "auvbench.experiments.cli", "reproduce", *args],
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.time() + 300
    while time.time() < deadline and not list(runs.glob("*/*/done.json")):
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done_before = {p: p.stat().st_mtime_ns for p in runs.glob("*/*/done.json")}
    assert done_before, "the first job never finished"
    assert not (out / "eval.md").exists()  # killed before the tables: no partial results
    # rerun: finishes the rest, does not redo the finished jobs
    res = _cli("reproduce", *args, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    for p, mtime in done_before.items():
        assert p.stat().st_mtime_ns == mtime, f"{p} was redone"
    _no_partial_files(runs, out)
    # an uninterrupted run with the same seeds gives the same tables
    runs2, out2 = tmp_path / "runs2", tmp_path / "results2"
    res = _cli("reproduce", *SMALL, "--runs", str(runs2), "--out", str(out2), cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert _tables(out) == _tables(out2)
    assert (out / "figures" / "trajectories_GNRON.png").is_file()
    # the build record names the host (what can move last bits between machines)
    from auvbench.records import host, versions

    build = json.loads((out / "build.json").read_text())
    assert build["host"] == json.loads(json.dumps(host())) and build["versions"] == versions()


@pytest.mark.expensive
def test_ray_backend_gives_the_same_tables(tmp_path: Path) -> None:
    pytest.importorskip("ray", reason="the Ray backend is an optional extra (auvbench[ray])")
    base = [*SMALL[:-1], "2"]
    a = _cli("reproduce", *base, "--runs", str(tmp_path / "r1"), "--out", str(tmp_path / "o1"),
             cwd=tmp_path)  # fmt: skip
    b = _cli("reproduce", *base, "--backend", "ray", "--runs", str(tmp_path / "r2"),
             "--out", str(tmp_path / "o2"), cwd=tmp_path)  # fmt: skip
    assert a.returncode == 0 and b.returncode == 0, (a.stderr, b.stderr)
    assert _tables(tmp_path / "o1") == _tables(tmp_path / "o2")


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["evaluate", "--task", "Nope", "--planner", "apf"], "unknown task 'Nope'"),
        (["evaluate", "--task", "GNRON", "--planner", "nope"], "unknown planner 'nope'"),
        (["evaluate", "--task", "GNRON", "--planner", "ppo", "--model", "missing/agent"],
         "model not found"),
        (["reproduce", "--tasks", "GNRON", "--planners", "bogus"], "unknown planner"),
        (["plot", "does/not/exist"], "no such folder"),
    ],
)  # fmt: skip
def test_bad_input_is_one_line_and_nonzero(
    tmp_path: Path, args: list, needle: str, capsys: pytest.CaptureFixture,
    monkeypatch: pytest.MonkeyPatch,
) -> None:  # fmt: skip
    code, err = _main(*args, cwd=tmp_path, capsys=capsys, monkeypatch=monkeypatch)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and lines[0].startswith("auvbench: error:")
    assert not (tmp_path / "results").exists()


def test_corrupt_csv_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    run = tmp_path / "runs" / "GNRON__apf__0"
    run.mkdir(parents=True)
    (run / "episodes.csv").write_text("garbage\n1,2\n")
    (run / "done.json").write_text("{}")
    code, err = _main("plot", str(tmp_path / "runs"), cwd=tmp_path, capsys=capsys,
                      monkeypatch=monkeypatch)  # fmt: skip
    assert code == 2
    assert err.count("\n") == 1 and "unexpected columns" in err
