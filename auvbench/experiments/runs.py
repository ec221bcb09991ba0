"""Runs are data: one folder per (task, planner, seed) with episodes.csv, config.json, done.json.

Every folder is written under a temporary name and renamed when complete, so a folder that
exists under its final name is whole; a rerun skips it.
"""

from __future__ import annotations

import csv
import functools
import json
import math
import os
import shutil
import subprocess
import sys
import uuid
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from auvbench.experiments.evaluate import METRICS

BOOL_COLUMNS = {"success", "collision", "timeout", "out_of_domain", "success_near"}
INT_COLUMNS = {"seed", "steps", "vs_infeasible_steps"}


class RunDataError(ValueError):
    """A run folder or episodes file that cannot be read (names the file)."""


def run_name(task: str, planner: str, seed: int | str) -> str:
    """Folder name of a run: ``<task>__<planner>__<seed>``."""
    return f"{task}__{planner}__{seed}"


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """The git commit of the checkout when first asked in this process (the code that runs), or
    ``"unknown"``."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            cwd=Path(__file__).resolve().parent,
            timeout=10,
        )
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_episodes(path: Path, rows: Iterable[Mapping[str, Any]]) -> None:
    """Write episode rows as CSV with the columns of :data:`METRICS`."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(METRICS), lineterminator="\n")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _fmt(row[k]) for k in METRICS})


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return str(v)


def read_episodes(path: Path) -> list[dict[str, Any]]:
    """Read an episodes.csv; a malformed file raises :class:`RunDataError` naming it."""
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            if reader.fieldnames is None or list(reader.fieldnames) != list(METRICS):
                raise RunDataError(f"{path}: unexpected columns {reader.fieldnames}")
            rows = []
            for line, raw in enumerate(reader, start=2):
                try:
                    rows.append({k: _parse(k, raw[k]) for k in METRICS})
                except (TypeError, ValueError) as exc:
                    raise RunDataError(f"{path}:{line}: {exc}") from None
    except OSError as exc:
        raise RunDataError(f"{path}: {exc.strerror}") from None
    if not rows:
        raise RunDataError(f"{path}: no episodes")
    return rows


def _parse(key: str, value: str | None) -> Any:
    if value is None:
        raise ValueError(f"missing value for {key}")
    if key in BOOL_COLUMNS:
        if value not in ("0", "1"):
            raise ValueError(f"{key} must be 0 or 1, got {value!r}")
        return value == "1"
    if key in INT_COLUMNS:
        return int(value)
    return math.nan if value == "" else float(value)


def write_run(
    runs_dir: Path,
    name: str,
    rows: list[dict[str, Any]],
    config: Mapping[str, Any],
    paths: Mapping[int, Any] | None = None,
    records: Mapping[int, Any] | None = None,
    seconds: float | None = None,
) -> Path:
    """Write a complete run folder atomically (temporary folder, then rename).

    :param paths: optional trajectories by episode seed, saved as ``paths.npz`` (key ``seed_<s>``).
    :param records: optional per-episode planner records by seed, saved as ``records.json``.
    :param seconds: the job's wall-clock seconds, recorded in ``done.json``.
    """
    runs_dir.mkdir(parents=True, exist_ok=True)
    final = runs_dir / name
    tmp = runs_dir / f".tmp-{name}-{uuid.uuid4().hex}"
    tmp.mkdir()
    write_episodes(tmp / "episodes.csv", rows)
    if paths:
        import numpy as np

        np.savez_compressed(tmp / "paths.npz", **{f"seed_{k}": v for k, v in paths.items()})
    if records:
        (tmp / "records.json").write_text(json.dumps({str(k): v for k, v in records.items()}))
    meta = {
        **config,
        "command": sys.argv,
        "git_commit": git_commit(),
    }
    (tmp / "config.json").write_text(json.dumps(meta, indent=2, sort_keys=True, default=str))
    done = {"episodes": len(rows)}
    if seconds is not None:
        done["seconds"] = round(seconds, 3)
    (tmp / "done.json").write_text(json.dumps(done))
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)
    return final


def is_complete(run_dir: Path) -> bool:
    """A run folder is complete when its ``done.json`` exists (it is written last)."""
    return (run_dir / "done.json").is_file()


def clean_partial(runs_dir: Path) -> int:
    """Remove temporary folders left by interrupted jobs; returns how many were removed."""
    if not runs_dir.is_dir():
        return 0
    stale = [p for p in runs_dir.iterdir() if p.name.startswith(".tmp-")]
    for p in stale:
        shutil.rmtree(p, ignore_errors=True)
    return len(stale)
