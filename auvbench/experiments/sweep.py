"""Training sweeps: a grid of tasks x seeds x algorithms x settings, every run a training job of
:mod:`auvbench.runner` (all cores, or a Ray cluster), every run folder named from its spec.

A sweep file (YAML, literal values only)::

    tasks: [GNRON, UTrap]          # task names (Random: the procedural family)
    seeds: 5                       # a count (seeds 0..4) or a list of seeds
    algos: [ppo]                   # learning algorithms (default [ppo])
    quick: false                   # the quick budget of the hyperparameter file
    timesteps: 200000              # steps per run (default: the hyperparameter file's)
    hyperparams: my_ppo.yaml       # a hyperparameter file (relative to this file), or
                                   # algo -> file (default: the packaged one of each algo)
    vec: native                    # env layout: native (the default), dummy or subproc
    overrides: {n_envs: 8}         # settings of every run
    grid:                          # every combination of these settings' values
      learning_rate: [3.0e-4, 1.0e-4]
      ent_coef: [0.0, 0.01]

gives one run per task x seed x algo x combination, in
``<runs>/<variant>/<task>__<algo>__<seed>/`` (:func:`~auvbench.agents.train_job.train_dir`;
the variant is named from the run's overrides, e.g.
``ent_coef=0.01__learning_rate=0.0001__n_envs=8``).
A rerun of the same file finds its runs: finished ones are reused, interrupted ones resume from
their latest checkpoint. Every field is checked before any run starts; an error names the file
and the field (:class:`SweepError`).
"""

from __future__ import annotations

import csv
import io
import itertools
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from auvbench.agents.config import ConfigError
from auvbench.agents.export import train_job
from auvbench.agents.run_folder import run_status
from auvbench.agents.train_job import (
    DEFAULT_ALGO,
    TRAININGS,
    resolve_config,
    train_dir,
    train_spec,
    variant_name,
)
from auvbench.envs.splits import MIXED_TASKS
from auvbench.envs.tasks import TASKS, TRAIN_SEED_LIMIT
from auvbench.records import write_atomic
from auvbench.runner import run_graph

#: The keys of a sweep file.
SWEEP_KEYS = ("tasks", "seeds", "algos", "quick", "timesteps", "hyperparams", "vec", "overrides",
              "grid")  # fmt: skip
#: The env layouts a sweep may name.
VEC_LAYOUTS = ("dummy", "subproc", "native")
#: Columns of ``<runs>/sweep.csv``.
SUMMARY_COLUMNS = ("folder", "task", "algo", "seed", "variant", "status", "num_timesteps",
                   "seconds", "stopped_early", "selected_timesteps")  # fmt: skip


class SweepError(ConfigError):
    """A sweep file is invalid; the message names the file and the field."""


def read_sweep(path: str | Path) -> list[dict[str, Any]]:
    """The training specs of a sweep file, every field checked.

    :raises SweepError: unreadable YAML, an unknown key or an invalid value (names the field).
    """
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise SweepError(f"{path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise SweepError(f"{path}: not valid YAML: {' '.join(str(exc).split())}") from None
    return sweep_specs(data, where=str(path), base=path.parent)


def sweep_specs(data: Any, where: str = "sweep", base: Path = Path(".")) -> list[dict[str, Any]]:
    """The training specs of a sweep (the parsed file), every field checked (see the module).

    :param data: the sweep as a mapping.
    :param where: how errors name the sweep (its file).
    :param base: folder that relative ``hyperparams`` paths are relative to.
    :raises SweepError: names the field.
    """

    def fail(field: str, message: str) -> SweepError:
        return SweepError(f"{where}: {field}: {message}")

    if not isinstance(data, dict):
        raise SweepError(f"{where}: expected a mapping of {list(SWEEP_KEYS)}, got {data!r}")
    for key in data:
        if key not in SWEEP_KEYS:
            raise fail(str(key), f"unknown key; valid: {list(SWEEP_KEYS)}")
    tasks = _names(data.get("tasks"), "tasks", fail, required=True)
    for task in tasks:
        if task.removeprefix("auvbench/").removesuffix("-v0") not in {**TASKS, **MIXED_TASKS}:
            known = sorted(TASKS) + sorted(MIXED_TASKS)
            raise fail("tasks", f"unknown task {task!r}; known: {known}")
    seeds = _seeds(data.get("seeds"), fail)
    algos = _names(data.get("algos", [DEFAULT_ALGO]), "algos", fail, required=True)
    quick = data.get("quick", False)
    if not isinstance(quick, bool):
        raise fail("quick", f"expected true or false, got {quick!r}")
    timesteps = data.get("timesteps")
    if timesteps is not None and (type(timesteps) is not int or timesteps < 1):
        raise fail("timesteps", f"expected an integer >= 1, got {timesteps!r}")
    vec = data.get("vec", "native")
    if vec not in VEC_LAYOUTS:
        raise fail("vec", f"expected one of {list(VEC_LAYOUTS)}, got {vec!r}")
    files = _hyperparams(data.get("hyperparams"), algos, base, fail)
    overrides = data.get("overrides") or {}
    if not isinstance(overrides, dict):
        raise fail("overrides", f"expected a mapping of settings, got {overrides!r}")
    combos = _combinations(data.get("grid") or {}, overrides, fail)
    specs, folders = [], set()
    for algo, variant, task, seed in itertools.product(algos, combos, tasks, seeds):
        spec = train_spec(
            task, seed, algo=algo, quick=quick, timesteps=timesteps, hyperparams=files[algo],
            overrides={**overrides, **variant}, vec=vec,
        )  # fmt: skip
        try:
            resolve_config(spec)
        except ConfigError as exc:
            label = variant_name(spec["overrides"]) or "no overrides"
            raise SweepError(f"{where}: {task} {algo} ({label}): {exc}") from None
        folder = train_dir(".", spec)
        if folder in folders:
            raise fail("grid" if combos != [{}] else "seeds", f"two runs would share {folder}")
        folders.add(folder)
        specs.append(spec)
    return specs


def _names(value: Any, field: str, fail: Any, required: bool) -> list[str]:
    if value is None and not required:
        return []
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise fail(field, f"expected a non-empty list of names, got {value!r}")
    if len(set(value)) != len(value):
        raise fail(field, f"repeated names in {value!r}")
    return value


def _seeds(value: Any, fail: Any) -> list[int]:
    if type(value) is int:
        if not 1 <= value <= TRAIN_SEED_LIMIT:
            raise fail("seeds", f"a count must be in 1..{TRAIN_SEED_LIMIT}, got {value}")
        return list(range(value))
    if not isinstance(value, list) or not value:
        raise fail("seeds", f"expected a count or a non-empty list of seeds, got {value!r}")
    for seed in value:
        if type(seed) is not int or not 0 <= seed < TRAIN_SEED_LIMIT:
            raise fail("seeds", f"each seed must be an integer in [0, {TRAIN_SEED_LIMIT}), "
                                f"got {seed!r}")  # fmt: skip
    if len(set(value)) != len(value):
        raise fail("seeds", f"repeated seeds in {value!r}")
    return list(value)


def _hyperparams(value: Any, algos: list[str], base: Path, fail: Any) -> dict[str, str | None]:
    if value is None:
        return dict.fromkeys(algos)
    if isinstance(value, str):
        value = dict.fromkeys(algos, value)
    if not isinstance(value, dict):
        raise fail("hyperparams", f"expected a file or a mapping algo -> file, got {value!r}")
    files: dict[str, str | None] = {}
    for algo in algos:
        name = value.get(algo)
        if name is not None and not isinstance(name, str):
            raise fail(f"hyperparams.{algo}", f"expected a file name, got {name!r}")
        path = None if name is None else (base / name)
        if path is not None and not path.is_file():
            raise fail(f"hyperparams.{algo}" if len(value) > 1 else "hyperparams",
                       f"{path}: no such file")  # fmt: skip
        files[algo] = None if path is None else str(path)
    unknown = sorted(set(value) - set(algos))
    if unknown:
        raise fail("hyperparams", f"files for algorithms not in algos: {unknown}")
    return files


def _combinations(grid: Any, overrides: dict[str, Any], fail: Any) -> list[dict[str, Any]]:
    if not isinstance(grid, dict):
        raise fail("grid", f"expected a mapping setting -> list of values, got {grid!r}")
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise fail(f"grid.{key}", f"expected a non-empty list of values, got {values!r}")
        if key in overrides:
            raise fail(f"grid.{key}", "also in overrides; give it in one place")
    keys = list(grid)
    return [dict(zip(keys, values, strict=True)) for values in itertools.product(*grid.values())]


def sweep_status(runs_dir: str | Path, specs: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per run of a sweep (:data:`SUMMARY_COLUMNS`): its folder, spec fields, status
    (``new``, ``resume``, ``stale``, ``finished``) and, where it has one, its record's totals.

    :raises TrainConflictError: a folder holds a run of other settings.
    """
    rows = []
    for spec in specs:
        run = TRAININGS.folder(runs_dir, spec)
        cfg = TRAININGS.checked_config(run, spec)
        record = run.record or {}
        rows.append({
            "folder": str(run.path), "task": spec["task"], "algo": spec["algo"],
            "seed": spec["seed"], "variant": variant_name(spec["overrides"]),
            "status": run_status(run, cfg.total_timesteps),
            **{k: record.get(k) for k in SUMMARY_COLUMNS[6:]},
        })  # fmt: skip
    return rows


def summary_csv(rows: Sequence[dict[str, Any]]) -> str:
    """The rows of :func:`sweep_status` as CSV."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=SUMMARY_COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows({k: "" if row[k] is None else row[k] for k in SUMMARY_COLUMNS} for row in rows)
    return buf.getvalue()


def run_sweep(
    specs: Sequence[dict[str, Any]],
    runs_dir: str | Path,
    backend: str = "local",
    jobs: int = 1,
    ray_address: str | None = None,
    progress: bool = True,
    command: Sequence[str] | None = None,
) -> list[dict[str, Any]]:
    """Train every run of a sweep that is not finished (resuming the interrupted ones), as jobs
    of :func:`auvbench.runner.run_graph`; writes ``<runs>/sweep.csv`` and returns its rows.

    :param specs: the runs (:func:`read_sweep`).
    :param runs_dir: the runs folder.
    :param backend: ``"local"`` or ``"ray"``.
    :param jobs: worker processes of the local backend (1: one run after the other, here).
    :param ray_address: Ray cluster address (None: a Ray started on this machine).
    :param progress: show the progress line (runs done / running / left, steps/s).
    :param command: the command line each run records (default ``sys.argv``).
    :raises TrainConflictError: a folder holds a run of other settings (before any run starts).
    """
    runs_dir = Path(runs_dir)
    command = list(sys.argv if command is None else command)
    todo = []
    for spec in specs:
        run = TRAININGS.folder(runs_dir, spec)
        cfg = TRAININGS.checked_config(run, spec)
        if TRAININGS.unfinished(run, spec, cfg) is not None:
            todo.append(train_job(spec, runs_dir, command))
    if len(todo) < len(specs):
        print(
            f"auvbench: {runs_dir}: {len(specs) - len(todo)} of {len(specs)} runs reused "
            "(finished earlier with the same settings; remove a folder to train it again)",
            file=sys.stderr,
            flush=True,
        )
    run_graph(todo, backend, jobs, ray_address, progress, label="sweep")
    rows = sweep_status(runs_dir, specs)
    write_atomic(runs_dir / "sweep.csv", summary_csv(rows))
    return rows
