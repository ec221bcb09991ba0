"""Runs are data: one folder per (task, planner, seed) with episodes.csv, config.json, done.json.

The folder is the evaluation layout of :mod:`auvbench.records`: ``config.json`` is the run's
record (the job ``spec``, the command, the git commit, the package versions, start and finish
times), ``done.json`` (episode count, seconds) is written last, and the whole folder is written
under a temporary name and renamed when complete (:func:`~auvbench.records.atomic_folder`), so a
folder that exists under its final name is whole. A folder is trusted by its content, not by its
name or by ``done.json`` alone: :func:`check_run` says why a folder is not a complete run of a job
spec (missing or unreadable files, another spec, episodes missing or out of order, invalid
values), and such a folder is redone.

Concurrency: each job holds an exclusive lock (``<runs>/.locks/<name>.lock``, ``flock``) while it
checks, runs and writes its folder, so two processes on one runs folder never run the same job
twice at once, and a temporary folder is removed only by a process that holds its job's lock
(so a live process's temporaries are never deleted by another's start-up cleanup).
"""

from __future__ import annotations

import csv
import functools
import json
import math
import shutil
import uuid
import zipfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from auvbench.experiments.evaluate import METRICS, RADIUS_COLUMNS
from auvbench.records import (
    EVALUATION,
    TRAINING,
    RunFolder,
    atomic_folder,
    finish_record,
    start_record,
    temp_folder_owner,
    write_json_atomic,
)

#: The files of an evaluation run folder (besides ``config.json`` and ``done.json``).
EPISODES_FILE = "episodes.csv"
PATHS_FILE = "paths.npz"
RECORDS_FILE = "records.json"

BOOL_COLUMNS = {"success", "collision", "timeout", "out_of_domain", "success_near"} | {
    success for _, success, _ in RADIUS_COLUMNS
}
INT_COLUMNS = {"seed", "steps", "vs_infeasible_steps"}


class RunDataError(ValueError):
    """A run folder or episodes file that cannot be read (names the file)."""


class OutputPathError(ValueError):
    """An output location (runs folder, results folder, figure file) that cannot be written
    (names the path); raised before any work starts."""


#: Suffixes a figure can be saved as (matplotlib's raster and vector formats).
FIGURE_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg")


def _no_file_above(path: Path, what: str, include_self: bool) -> None:
    for parent in (path, *path.parents) if include_self else path.parents:
        if parent.exists() and not parent.is_dir():
            where = "is" if parent == path else f"is under {parent}, which is"
            raise OutputPathError(f"{what} {path} {where} a file, not a folder")


def check_output_dir(path: str | Path, what: str = "output folder") -> Path:
    """Make sure ``path`` is (or can be made) a writable folder, before any work is done.

    :param path: the folder.
    :param what: how the error names it (e.g. ``"--runs"``).
    :raises OutputPathError: ``path`` or one of its parents is a file, or the folder cannot be
        created or written (names the path and the reason).
    """
    path = Path(path)
    _no_file_above(path, what, include_self=True)
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / f".write-test-{uuid.uuid4().hex}"
        probe.touch()
        probe.unlink()
    except OSError as exc:
        raise OutputPathError(f"{what} {path}: cannot write there ({exc.strerror})") from None
    return path


def check_output_file(path: str | Path, what: str = "output file") -> Path:
    """Make sure a figure file can be written at ``path`` (its folder writable, a known suffix,
    not a folder), before any work is done.

    :raises OutputPathError: naming the path and the reason.
    """
    path = Path(path)
    if path.is_dir():
        raise OutputPathError(f"{what} {path} is a folder; give a file name such as plot.png")
    if path.suffix.lower() not in FIGURE_SUFFIXES:
        raise OutputPathError(
            f"{what} {path}: unsupported figure format {path.suffix or '(none)'!r}; "
            f"use one of {', '.join(FIGURE_SUFFIXES)}"
        )
    _no_file_above(path, what, include_self=False)
    check_output_dir(path.parent, f"the folder of {what}")
    return path


def run_name(task: str, planner: str, seed: int | str) -> str:
    """Folder name of a run: ``<task>__<planner>__<seed>`` (the ``/`` and ``:`` of a custom
    env id such as ``my_pkg:my/Scene-v0`` become ``-``, so the run is one folder)."""
    task = task.replace("/", "-").replace(":", "-")
    return f"{task}__{planner}__{seed}"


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
    if value == "":
        return math.nan  # how write_episodes writes a missing value
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"{key} must be a finite number or empty, got {value!r}")
    return number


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

    :param config: the run's record: what :func:`~auvbench.records.start_record` returned when
        the job started (``spec=...``), or just its content (``{"spec": ...}``: the provenance
        is then taken now).
    :param paths: optional trajectories by episode seed, saved as ``paths.npz`` (key ``seed_<s>``).
    :param records: optional per-episode planner records by seed, saved as ``records.json``.
    :param seconds: the job's wall-clock seconds, recorded in ``config.json`` and ``done.json``.

    The caller holds the run's lock (:meth:`~auvbench.records.RunFolder.lock`); an existing
    folder of that name (one that :func:`check_run` refused) is moved aside under a temporary
    name and removed after the new one is in place.
    """
    record = {**start_record(), **config}
    done: dict[str, Any] = {"episodes": len(rows)}
    if seconds is not None:
        done["seconds"] = round(seconds, 3)
        finish_record(record, done["seconds"])
    with atomic_folder(Path(runs_dir) / name) as tmp:
        write_episodes(tmp / EPISODES_FILE, rows)
        if paths:
            np.savez_compressed(tmp / PATHS_FILE, **{f"seed_{k}": v for k, v in paths.items()})
        if records:
            write_json_atomic(
                tmp / RECORDS_FILE, {str(k): v for k, v in records.items()}, indent=None
            )
        write_json_atomic(tmp / EVALUATION.record, record, sort_keys=True, default=str)
        write_json_atomic(tmp / EVALUATION.done, done, indent=None)
    return Path(runs_dir) / name


def is_complete(run_dir: Path) -> bool:
    """A run folder is complete when its ``done.json`` exists (it is written last)."""
    return (Path(run_dir) / EVALUATION.done).is_file()


#: Pinned digests of a spec's inputs (an agent's manifest in ``params``, a suite cell's scenes in
#: ``env``): a run that differs only in them is stale, not another spec's, and is redone.
DIGEST_KEYS = ("manifest_sha256", "scenes_sha256")


def _without_digest(spec: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(spec)
    for part in ("params", "env"):
        value = spec.get(part)
        value = value if isinstance(value, dict) else {}
        out[part] = {k: v for k, v in value.items() if k not in DIGEST_KEYS}
    return out


class EvaluationRuns:
    """The evaluation job's kind of run folder (:class:`~auvbench.records.RunKind`):
    ``<runs>/<task>__<label>__<seed>/`` in the :data:`~auvbench.records.EVALUATION` layout,
    whose record's ``spec`` is the job spec."""

    layout = EVALUATION

    def folder(self, runs_dir: str | Path, spec: Mapping[str, Any]) -> RunFolder:
        """The run folder of a job spec."""
        name = run_name(spec["task"], spec["label"], spec["seed"])
        return RunFolder(Path(runs_dir) / name, EVALUATION)

    def spec_of(self, run: RunFolder) -> dict[str, Any] | None:
        """The job spec that ``run``'s record holds (``None``: no record, or no spec in it)."""
        spec = (run.record or {}).get("spec")
        return spec if isinstance(spec, dict) else None

    def conflict(self, run: RunFolder, spec: Mapping[str, Any]) -> str | None:
        """How the run in ``run`` differs from ``spec`` in a way that makes replacing it lose a
        result (``None``: no run there, the same spec, or only a pinned digest changed
        (:data:`DIGEST_KEYS`): the agent was retrained or the scenes were regenerated, so its
        old evaluation is stale). A training run's folder is always a conflict."""
        saved = self.spec_of(run)
        if saved is None:
            if RunFolder(run.path, TRAINING).has_record():
                return f"a training run ({TRAINING.record}), not an evaluation"
            return None
        strip, strip_new = _without_digest(saved), _without_digest(json.loads(json.dumps(spec)))
        if strip == strip_new:
            return None
        diffs = sorted(k for k in set(strip) | set(strip_new) if strip.get(k) != strip_new.get(k))
        parts = []
        for k in diffs:
            if k == "episodes":
                there, asked = len(saved.get("episodes", [])), len(spec["episodes"])
                parts.append(f"episodes: {there} there, {asked} asked")
            else:
                parts.append(f"{k}: {strip.get(k)!r} there, {strip_new.get(k)!r} asked")
        return "; ".join(parts)

    def unfinished(self, run: RunFolder, spec: Mapping[str, Any]) -> str | None:
        """Why ``run`` is not a complete run of ``spec`` (``None`` if it is one).

        A complete run has ``done.json`` (written last), ``config.json`` holding this very
        spec, and an ``episodes.csv`` of valid rows whose seeds are exactly the spec's episodes,
        in order; with ``save_paths``, a readable ``paths.npz`` with one path per episode.
        """
        return run.unfinished(functools.partial(_spec_content, spec=spec))


#: The one :class:`EvaluationRuns`.
EVALUATIONS = EvaluationRuns()


def check_run(run_dir: str | Path, spec: Mapping[str, Any]) -> str | None:
    """Why the folder ``run_dir`` is not a complete run of ``spec`` (``None`` if it is one):
    :meth:`EvaluationRuns.unfinished`."""
    return EVALUATIONS.unfinished(RunFolder(run_dir, EVALUATION), spec)


def _spec_content(run_dir: Path, record: Mapping[str, Any], spec: Mapping[str, Any]) -> str | None:
    """The content check of :meth:`EvaluationRuns.unfinished` (the hook of
    :meth:`~auvbench.records.RunFolder.unfinished`)."""
    if record.get("spec") != json.loads(json.dumps(spec)):
        return "made from another spec"
    try:
        rows = read_episodes(run_dir / EPISODES_FILE)
    except RunDataError as exc:
        return str(exc)
    seeds = [r["seed"] for r in rows]
    if seeds != list(spec["episodes"]):
        return (
            f"episodes.csv holds {len(seeds)} episodes, the spec asks for "
            f"{len(spec['episodes'])} (seeds differ or are missing)"
        )
    if spec.get("save_paths"):
        try:
            with np.load(run_dir / PATHS_FILE, allow_pickle=False) as z:
                keys = set(z.files)
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            return f"paths.npz unreadable ({exc})"
        if keys != {f"seed_{s}" for s in spec["episodes"]}:
            return "paths.npz does not hold one path per episode"
    return None


def clean_partial(runs_dir: Path) -> int:
    """Remove temporary folders left by interrupted jobs; returns how many were removed.

    A temporary folder ``.tmp-<name>-<hex>`` is removed only if its job's lock is free (no live
    process is writing it); another process's work in progress is left alone.
    """
    if not runs_dir.is_dir():
        return 0
    removed = 0
    for p in runs_dir.iterdir():
        owner = temp_folder_owner(p)
        if owner is None:
            continue
        with RunFolder(runs_dir / owner, EVALUATION).lock(blocking=False) as held:
            if held:
                shutil.rmtree(p, ignore_errors=True)
                removed += 1
    return removed
