"""The run-folder record shared by training and evaluation (auvbench/records.py): atomic writes
never leave a partial file, the record holds config, command, commit and versions, and a folder
counts as done only by its content."""

from __future__ import annotations

import importlib.metadata
import json
import os
import platform
import re
import shlex
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import auvbench
from auvbench import records
from auvbench.records import (
    EVALUATION,
    RECORD_KEYS,
    TRAINING,
    atomic_file,
    atomic_folder,
    check_done,
    finish_record,
    start_record,
    temp_folder,
    temp_folder_owner,
    write_atomic,
    write_json_atomic,
)


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if ".tmp" in p.name)


# --------------------------------------------------------------------------- atomic files


def test_a_write_killed_half_way_leaves_the_old_file_whole(tmp_path: Path) -> None:
    """The process dies after writing half of the new content: the file still holds the old
    content, whole (only a temporary name holds the half)."""
    target = tmp_path / "run.json"
    write_json_atomic(target, {"old": list(range(1000))})
    before = target.read_bytes()
    code = (
        "import os, sys; from auvbench.records import atomic_file\n"
        f"with atomic_file({str(target)!r}) as tmp:\n"
        "    with open(tmp, 'w') as f:\n"
        "        f.write('{\"new\": [1, 2,'); f.flush()\n"
        "    os._exit(1)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 1, res.stderr
    assert target.read_bytes() == before
    assert json.loads(before) == {"old": list(range(1000))}
    half = [p for p in tmp_path.iterdir() if p != target]
    assert len(half) == 1 and half[0].name.startswith(".run.json.") and ".tmp" in half[0].name


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "table.md"
    write_atomic(target, "old\n")
    with pytest.raises(RuntimeError), atomic_file(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("disk full")
    assert target.read_text() == "old\n" and _leftovers(tmp_path) == []
    with pytest.raises(TypeError):
        write_json_atomic(target, {"not json": object()})
    assert target.read_text() == "old\n" and _leftovers(tmp_path) == []


def test_text_bytes_and_json_round_trip(tmp_path: Path) -> None:
    assert write_atomic(tmp_path / "a" / "t.txt", "ü\n").read_text(encoding="utf-8") == "ü\n"
    assert write_atomic(tmp_path / "b.bin", b"\x00\xff").read_bytes() == b"\x00\xff"
    data = {"b": [1, 2.5, None], "a": "x"}
    path = write_json_atomic(tmp_path / "c.json", data, indent=1, sort_keys=True)
    assert path.read_text() == json.dumps(data, indent=1, sort_keys=True) + "\n"
    assert _leftovers(tmp_path) == []


def test_two_writers_at_once_use_their_own_temporaries(tmp_path: Path) -> None:
    """Temporary names are unique per call: two writers of one file never write into each
    other's temporary (the fixed ``<name>.tmp`` of before let a slower writer's rename publish a
    mixture); the file ends as one of them, whole."""
    target = tmp_path / "curve.png"
    with atomic_file(target) as a, atomic_file(target) as b:
        assert a != b and a.suffix == b.suffix == ".png"  # savefig goes by the suffix
        a.write_text("A" * 1000)
        b.write_text("B" * 10)
    assert target.read_text() in ("A" * 1000, "B" * 10)
    assert _leftovers(tmp_path) == []


# --------------------------------------------------------------------------- atomic folders


def test_a_folder_is_replaced_whole_or_not_at_all(tmp_path: Path) -> None:
    final = tmp_path / "GNRON__apf__0"
    with atomic_folder(final) as tmp:
        assert temp_folder_owner(tmp) == final.name and tmp.parent == tmp_path
        (tmp / "episodes.csv").write_text("v1")
    assert (final / "episodes.csv").read_text() == "v1"
    with pytest.raises(RuntimeError), atomic_folder(final) as tmp:
        (tmp / "episodes.csv").write_text("v2, half")
        raise RuntimeError("interrupted")
    assert sorted(p.name for p in final.iterdir()) == ["episodes.csv"]
    assert (final / "episodes.csv").read_text() == "v1"
    with atomic_folder(final) as tmp:
        (tmp / "other.csv").write_text("v3")
    assert sorted(p.name for p in final.iterdir()) == ["other.csv"]  # the old one went whole
    assert sorted(p.name for p in tmp_path.iterdir()) == [final.name]


def test_temporary_folder_names_name_their_owner() -> None:
    tmp = temp_folder(Path("runs") / "GNRON__mpf-vs__0")
    assert tmp.parent == Path("runs") and tmp.name.startswith(".tmp-GNRON__mpf-vs__0-")
    assert temp_folder_owner(tmp) == "GNRON__mpf-vs__0"
    assert temp_folder(Path("x")) != temp_folder(Path("x"))
    for name in ("GNRON__apf__0", ".tmp-x-123", ".tmp-x-" + "g" * 32, "x.json.tmp"):
        assert temp_folder_owner(Path(name)) is None


# --------------------------------------------------------------------------- the record


def test_the_record_holds_config_command_commit_versions_and_times() -> None:
    command = ["auvbench", "evaluate", "--task", "GNRON", "--label", "a b"]
    spec = {"task": "GNRON", "episodes": [1, 2]}
    before = time.time()
    record = start_record(command, spec=spec)
    assert record["spec"] == spec and record["command"] == command
    assert shlex.split(record["command_line"]) == command
    commit = record["git_commit"]
    assert commit == records.git_commit()
    assert commit == "unknown" or re.fullmatch(r"[0-9a-f]{40}", commit)
    versions = record["versions"]
    assert versions["numpy"] == importlib.metadata.version("numpy") == np.__version__
    assert versions["auvbench"] == auvbench.__version__
    assert set(versions) == {"python", *records.VERSIONED, "auvbench"}
    assert versions["numba"] == importlib.metadata.version("numba")
    # the host: what can move a computation's last bits from one machine to another
    here = record["host"]
    assert here["numba"] == versions["numba"] and here["machine"] == platform.machine()
    assert here["numpy_simd"] == sorted(k for k, on in records.cpu_features().items() if on)
    assert "SSE2" in here["numpy_simd"] or platform.machine() != "x86_64"
    assert here["cpu"] and here["cpu"] != "unknown"
    assert here["blas"] is None or {"internal_api", "architecture"} <= set(here["blas"])
    started = time.mktime(time.strptime(record["started"], "%Y-%m-%dT%H:%M:%S%z"))
    assert before - 2 <= started <= time.time() + 1
    assert "finished_at" not in record
    finish_record(record, 1.25, episodes=2)
    assert record["seconds"] == 1.25 and record["episodes"] == 2
    assert set(RECORD_KEYS) <= set(record)
    json.dumps(record)  # JSON data throughout
    assert start_record(None)["command"] == sys.argv


def test_evaluation_and_training_folders_hold_the_same_record(tmp_path: Path) -> None:
    """An evaluation job's ``config.json`` and a training run's ``run.json`` carry every key of
    the record (the training side is checked on a real run in tests/agents/test_train.py)."""
    from auvbench.experiments.jobs import job_spec, run_jobs

    spec = job_spec("GNRON", "apf", [0], env={"randomize": False})
    (run,) = run_jobs([spec], tmp_path, progress=False)
    saved = json.loads((Path(run) / EVALUATION.record).read_text())
    assert set(RECORD_KEYS) <= set(saved)
    assert saved["spec"] == spec and saved["command"] == sys.argv
    done = json.loads((Path(run) / EVALUATION.done).read_text())
    assert done["episodes"] == 1 and done["seconds"] == saved["seconds"] > 0
    assert _leftovers(tmp_path) == []


# --------------------------------------------------------------------------- done by content


def test_done_is_decided_by_the_record_and_the_content_hook(tmp_path: Path) -> None:
    seen = []

    def content(folder: Path, record: dict) -> str | None:
        seen.append((folder, record["n"]))
        return None if record["n"] == 3 else "wrong n"

    run = tmp_path / "run"
    assert check_done(run, TRAINING, content) == "no such folder"
    run.mkdir()
    assert "run.json unreadable" in (check_done(run, TRAINING, content) or "")
    (run / "run.json").write_text("[1, 2]")
    assert "run.json unreadable" in (check_done(run, TRAINING, content) or "")
    write_json_atomic(run / "run.json", {"n": 3, "finished": False})
    assert "does not say finished" in (check_done(run, TRAINING, content) or "")
    assert seen == []  # the content is looked at only once the record says finished
    write_json_atomic(run / "run.json", {"n": 2, "finished": True})
    assert check_done(run, TRAINING, content) == "wrong n"
    write_json_atomic(run / "run.json", {"n": 3, "finished": True})
    assert check_done(run, TRAINING, content) is None and check_done(run, TRAINING) is None
    assert seen == [(run, 2), (run, 3)]

    job = tmp_path / "job"
    job.mkdir()
    write_json_atomic(job / "config.json", {"n": 3})
    assert check_done(job, EVALUATION, content) == "no done.json (the job did not finish)"
    (job / "done.json").write_text("{}")
    assert check_done(job, EVALUATION, content) is None
    os.remove(job / "config.json")
    assert "config.json unreadable" in (check_done(job, EVALUATION, content) or "")


# --------------------------------------------------------------------------- the run folder


def test_a_run_folder_reads_its_record_once(tmp_path: Path, monkeypatch) -> None:
    # a job's decision (conflict, finished, status) asks its record several times; the folder
    # reads it from disk once, and a new RunFolder sees a changed file
    reads = []
    real = records.read_record
    monkeypatch.setattr(records, "read_record", lambda *a: reads.append(a) or real(*a))
    write_json_atomic(tmp_path / "run.json", {"finished": True, "n": 1})
    run = records.RunFolder(tmp_path, TRAINING)
    assert run.unfinished() is None and run.record == {"finished": True, "n": 1}
    assert run.unfinished(lambda folder, record: None) is None
    assert len(reads) == 1
    write_json_atomic(tmp_path / "run.json", {"finished": False})
    assert run.unfinished() is None  # the record it read
    assert "does not say finished" in (records.RunFolder(tmp_path, TRAINING).unfinished() or "")


def test_both_job_kinds_follow_one_run_folder_protocol(tmp_path: Path) -> None:
    from auvbench.agents.train_job import TRAININGS, train_spec
    from auvbench.experiments.jobs import job_spec
    from auvbench.experiments.runs import EVALUATIONS

    evaluation = job_spec("GNRON", "ppo", [1], params={"model": "m"})
    training = train_spec("GNRON", 0)
    for kind, spec in ((EVALUATIONS, evaluation), (TRAININGS, training)):
        assert isinstance(kind, records.RunKind)
        run = kind.folder(tmp_path, spec)
        assert run.path == tmp_path / "GNRON__ppo__0" and run.layout is kind.layout
        assert kind.conflict(run, spec) is None  # nothing there yet
        assert kind.unfinished(run, spec) == "no such folder"
        with run.lock(), kind.folder(tmp_path, spec).lock(blocking=False) as second:
            assert second is False  # one lock per folder, whichever kind holds it
        assert (tmp_path / ".locks" / "GNRON__ppo__0.lock").is_file()
    # the two kinds share the folder name: each refuses the other's run
    run = TRAININGS.folder(tmp_path, training)
    run.path.mkdir()
    (run.path / TRAINING.record).write_text("not json")
    assert TRAININGS.conflict(run, training) == "run.json unreadable"
    assert "training run" in (EVALUATIONS.conflict(EVALUATIONS.folder(tmp_path, evaluation),
                                                   evaluation) or "")  # fmt: skip
