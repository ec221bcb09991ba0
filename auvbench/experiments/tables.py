"""Comparison tables built only from run folders (episodes.csv files), as CSV and Markdown.

Uncertainty follows :mod:`auvbench.experiments.stats` (rliable's run-level statistics). What a
cell's interval resamples depends on how many runs it has (:func:`interval_kind`):

- **two or more runs** (the training seeds of an agent): ``[a, b]`` is the 95% percentile
  bootstrap over runs. Success is the mean of the runs' success rates, resampled run by run; a
  per-episode metric (an IQM of travel times, clearances, ...) is the IQM of the cell's pooled
  episodes, and each resample draws whole runs (a run's episodes stay together). So a seed that
  fails shows: three runs at 100%, 100% and 7% give 69% [7, 100].
- **one run on several scenes** (a scripted planner: its random parts are drawn from each
  episode's seed, so the planner has one run): there is no run-level interval. The table shows
  the interval over that run's episodes instead, marked ``†`` (Wilson for rates, a percentile
  bootstrap for IQMs): it measures scene sampling only and is narrower than a run-level interval
  of the same method would be.
- **one run of one episode** (a paper-exact scripted cell): deterministic, printed without an
  interval and labelled ``det.``.

Each cell's bootstrap draws from its own generator, seeded from the table seed and the cell's
(task, method) names, so a cell's interval does not depend on which other cells the table holds.
"""

from __future__ import annotations

import csv
import io
import json
import math
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from auvbench.experiments.evaluate import RADIUS_COLUMNS
from auvbench.experiments.runs import RunDataError, is_complete, read_episodes
from auvbench.experiments.stats import (
    NO_INTERVAL,
    OVER_EPISODES,
    OVER_RUNS,
    Estimate,
    aggregate_mean,
    bootstrap_runs,
    episode_bootstrap,
    iqm,
    pooled_statistic_over_runs,
    probability_of_improvement_runs,
    wilson_interval,
)

#: Continuous metrics of the tables: (column, episodes used, label, digits).
CONTINUOUS = (
    ("travel_time", "success", "time (s)", 2),
    ("time_ratio", "success", "time / ref", 3),
    ("path_ratio", "success", "path / line", 3),
    ("min_clearance", "all", "min clear (m)", 2),
    ("turn_sign_changes_per_m", "all", "turn flips / m", 2),
    ("compute_us_per_step", "all", "us / step", 1),
)


#: The goal radii whose success rates the tables add beside ``success`` (the headline: the task's
#: tolerance, the paper's 0.02 m), m, and their episode columns and labels.
TABLE_RADII = (0.1, 0.25, 0.5)
RADIUS_RATES: tuple[tuple[str, str], ...] = tuple(
    (column, f"≤ {r:g} m") for r, column, _ in RADIUS_COLUMNS if r in TABLE_RADII
)


@dataclass
class Cell:
    """All episodes of one (task, method), grouped by run seed."""

    task: str
    method: str
    runs: dict[int, list[dict[str, Any]]]
    records: dict[int, dict[str, Any]] = field(default_factory=dict)
    """Per-episode planner records by episode seed (``records.json``; the reference's times)."""

    @property
    def episodes(self) -> list[dict[str, Any]]:
        return [e for seed in sorted(self.runs) for e in self.runs[seed]]


def load_cells(
    runs_dir: Path, folders: Sequence[str | Path] | None = None
) -> dict[tuple[str, str], Cell]:
    """Read run folders ``<task>__<method>__<seed>`` into cells.

    :param runs_dir: the runs folder.
    :param folders: exactly the run folders to read (the job list of one invocation, so stale
        folders of earlier invocations never leak into its tables); ``None``: every complete run
        folder under ``runs_dir``.
    :raises RunDataError: a missing folder, a malformed name or an unreadable file (names it).
    """
    cells: dict[tuple[str, str], Cell] = {}
    if not Path(runs_dir).is_dir():
        raise RunDataError(f"{runs_dir}: no such runs folder")
    if folders is None:
        dirs = [
            d
            for d in sorted(Path(runs_dir).iterdir())
            if d.is_dir() and not d.name.startswith(".") and is_complete(d)
        ]
    else:
        dirs = [Path(f) for f in folders]
        missing = [d for d in dirs if not is_complete(d)]
        if missing:
            raise RunDataError(f"{missing[0]}: not a complete run folder")
    for d in dirs:
        parts = d.name.split("__")
        if len(parts) != 3:
            raise RunDataError(f"{d}: run folder name is not <task>__<method>__<seed>")
        task, method, seed = parts
        cell = cells.setdefault((task, method), Cell(task, method, {}))
        cell.runs[int(seed)] = read_episodes(d / "episodes.csv")
        if (d / "records.json").is_file():
            try:
                records = json.loads((d / "records.json").read_text())
            except ValueError as exc:
                raise RunDataError(f"{d / 'records.json'}: {exc}") from None
            cell.records.update({int(k): v for k, v in records.items()})
    return cells


def attach_reference(cells: dict[tuple[str, str], Cell], reference: str = "reference") -> None:
    """Fill each episode's ``time_ratio``: travel time / the reference time of the same seed.

    The reference time is the time-optimal reference's own (its refined point-mass path, from
    its ``records.json``: Zermelo's constant-speed vehicle, the physical limit); where no record
    exists, the travel time of its replay in the env. Only successful episodes get a ratio.
    """
    for (task, _), cell in cells.items():
        ref_cell = cells.get((task, reference))
        if ref_cell is None:
            continue
        ref = {
            seed: rec["time"]
            for seed, rec in ref_cell.records.items()
            if rec.get("success") and rec.get("time")
        }
        for e in ref_cell.episodes:
            if e["success"] and e["seed"] not in ref:
                ref[e["seed"]] = e["travel_time"]
        for e in cell.episodes:
            if math.isnan(e["time_ratio"]) and e["success"] and e["seed"] in ref:
                e["time_ratio"] = e["travel_time"] / ref[e["seed"]]


def _values(cell: Cell, column: str, which: str) -> list[np.ndarray]:
    """The finite values of ``column`` per run (``which``: "all" episodes or "success" only)."""
    out = []
    for seed in sorted(cell.runs):
        eps = [e for e in cell.runs[seed] if which == "all" or e["success"]]
        v = np.array([e[column] for e in eps], dtype=float)
        out.append(v[np.isfinite(v)])
    return out


def run_scores(cell: Cell, column: str = "success") -> np.ndarray:
    """Each run's score: its mean of ``column`` over its episodes (rliable's run score), in run
    seed order."""
    return np.array(
        [np.mean([float(e[column]) for e in cell.runs[s]]) for s in sorted(cell.runs)], dtype=float
    )


def score_columns(
    cells: dict[tuple[str, str], Cell], method: str, tasks: Sequence[str], column: str = "success"
) -> list[np.ndarray]:
    """A method's run scores per task (the input of the aggregates in
    :mod:`auvbench.experiments.stats`, e.g. ``aggregate_estimates(score_columns(...))``).

    :raises KeyError: a task without runs of ``method`` (named).
    """
    missing = [t for t in tasks if (t, method) not in cells]
    if missing:
        raise KeyError(f"no runs of {method!r} on task {missing[0]!r}")
    return [run_scores(cells[(t, method)], column) for t in tasks]


def interval_kind(cell: Cell) -> str:
    """What a cell's intervals resample: ``"runs"`` (two or more runs), ``"episodes"`` (one run
    on several scenes: scene sampling) or ``"none"`` (one run of one episode: deterministic)."""
    if len(cell.runs) >= 2:
        return OVER_RUNS
    return OVER_EPISODES if len(cell.episodes) >= 2 else NO_INTERVAL


def cell_generator(seed: int, *names: str) -> np.random.Generator:
    """The generator of one cell's bootstraps: from the table seed and the cell's names (a stable
    CRC-32 each), so a cell's intervals never depend on the other cells of the table."""
    return np.random.default_rng([seed, *(zlib.crc32(n.encode()) for n in names)])


def _rate(cell: Cell, column: str, kind: str, rng: np.random.Generator) -> Estimate:
    """A rate (mean of a 0/1 column) with the interval of ``kind``."""
    scores = run_scores(cell, column)
    if kind == OVER_RUNS:
        return bootstrap_runs([scores], aggregate_mean, rng)
    eps = cell.episodes
    k = sum(bool(e[column]) for e in eps)
    if kind == OVER_EPISODES:
        return Estimate(float(scores.mean()), *wilson_interval(k, len(eps)), OVER_EPISODES)
    return Estimate(float(scores.mean()))


def _continuous(values: list[np.ndarray], kind: str, rng: np.random.Generator) -> Estimate:
    """IQM of the pooled episodes with the interval of ``kind``."""
    if kind == OVER_RUNS:
        return pooled_statistic_over_runs(values, iqm, rng)
    pooled = np.concatenate(values) if values else np.empty(0)
    if kind == OVER_EPISODES:
        return episode_bootstrap(pooled, iqm, rng)
    return Estimate(float(iqm(pooled)) if len(pooled) else math.nan)


def summarise(cell: Cell, seed: int = 0) -> dict[str, Any]:
    """Statistics of one cell (see the module docstring for what the intervals resample).

    :param seed: the table seed; the cell's generator is :func:`cell_generator` of it.
    :return: rates and IQMs as :class:`~auvbench.experiments.stats.Estimate`, plus counts.
    """
    eps = cell.episodes
    n = len(eps)
    kind = interval_kind(cell)
    rng = cell_generator(seed, cell.task, cell.method)
    ratios = [e["time_ratio"] for e in eps if not math.isnan(e["time_ratio"])]
    row: dict[str, Any] = {
        "time_ratio_min": min(ratios) if ratios else math.nan,
        "task": cell.task,
        "method": cell.method,
        "n_seeds": len(cell.runs),
        "n_episodes": n,
        "interval": kind,
        "success": _rate(cell, "success", kind, rng),
        "success_near": _rate(cell, "success_near", kind, rng),
        "collision": sum(e["collision"] for e in eps) / n,
    }
    for column, which, _, _ in CONTINUOUS:
        row[column] = _continuous(_values(cell, column, which), kind, rng)
    # drawn after the others, so adding them left every earlier interval as it was
    for column, _ in RADIUS_RATES:
        row[column] = _rate(cell, column, kind, rng)
    return row


#: Marks of the interval kinds in the Markdown tables.
MARKS = {OVER_RUNS: "", OVER_EPISODES: "†", NO_INTERVAL: " det."}
#: The per-task tables' "interval" column.
KIND_LABELS = {OVER_RUNS: "runs", OVER_EPISODES: "episodes†", NO_INTERVAL: "det."}


def format_estimate(est: Estimate, digits: int, percent: bool = False) -> str:
    """``value [low, high]``, or ``value`` alone without an interval; ``-`` for no value."""
    if math.isnan(est.value):
        return "-"
    scale, unit, digits = (100.0, "%", 0) if percent else (1.0, "", digits)
    text = f"{scale * est.value:.{digits}f}{unit}"
    if est.has_interval:
        text += f" [{scale * est.low:.{digits}f}, {scale * est.high:.{digits}f}]"
    return text


def format_percent(est: Estimate, kind: str) -> str:
    """A success estimate as ``63% [41, 80]†``, marked by its interval kind (:data:`MARKS`)."""
    text = format_estimate(est, 0, percent=True)
    return text if text == "-" else text + MARKS[kind]


def _legend(stats: dict[tuple[str, str], dict[str, Any]]) -> str:
    ns = sorted({(s["n_seeds"], s["n_episodes"]) for s in stats.values()})
    kinds = {s["interval"] for s in stats.values()}
    text = (
        "Cells: n_runs x n_episodes per run = "
        + ", ".join(f"{a} x {b // a}" for a, b in ns)
        + ". A run is one training seed of an agent; a scripted planner is one run (its random"
        " parts are drawn from each episode's seed). Success (at the task tolerance) is the mean"
        " of the runs' success rates; other figures are IQMs of the cell's episodes (successful"
        " ones for times and ratios). ≤ r: the share of episodes whose swept path came within r"
        " of the goal before any collision (the env's first-passage record, the success test at"
        " radius r); within 0.5 m: the closest approach came within 0.5 m (after the fact, also"
        " past a collision on the step)."
    )
    if OVER_RUNS in kinds:
        text += (
            " [a, b]: 95% percentile bootstrap over runs (whole runs resampled, as rliable does;"
            " never the episodes inside a run)."
        )
    if OVER_EPISODES in kinds:
        text += (
            " [a, b]†: a single run on many scenes has no run-level interval; its 95% interval"
            " is over its episodes (Wilson for rates, a percentile bootstrap for IQMs), scene"
            " sampling only."
        )
    if NO_INTERVAL in kinds:
        text += " det.: a deterministic cell (one run, one episode), no interval."
    return text


def _improvement_line(
    cells: dict[tuple[str, str], Cell], task: str, learned: str, present: Sequence[str], seed: int
) -> str:
    """The probability that a run of ``learned`` beats a run of each other method on success."""
    x = [run_scores(cells[(task, learned)])]
    parts = []
    for m in present:
        if m == learned:
            continue
        rng = cell_generator(seed, task, learned, m)
        est = probability_of_improvement_runs(x, [run_scores(cells[(task, m)])], rng)
        interval = f" [{est.low:.2f}, {est.high:.2f}]" if est.has_interval else ""
        parts.append(f"{m}: {est.value:.2f}{interval}")
    if not parts:
        return ""
    return (
        f"P(improvement) of {learned} over, run against run on success rate (95% interval over"
        " runs where a method has two or more): " + "; ".join(parts)
    )


def build_tables(
    cells: dict[tuple[str, str], Cell],
    tasks: Sequence[str],
    methods: Sequence[str],
    title: str,
    learned: str = "ppo",
    seed: int = 0,
) -> tuple[str, str]:
    """The Markdown report and the CSV table of ``cells``.

    :param cells: from :func:`load_cells`.
    :param tasks: task order (columns of the summary table).
    :param methods: method order (rows); methods without runs are left out.
    :param title: heading of the report.
    :param learned: method whose probability of improvement over the others is reported.
    :param seed: table seed of every bootstrap (same seed, same intervals).
    :return: ``(markdown, csv_text)``.
    """
    methods = [m for m in methods if any((t, m) in cells for t in tasks)]
    attach_reference(cells)
    stats = {key: summarise(cell, seed) for key, cell in cells.items()}
    md = [f"## {title}", "", _legend(stats) if stats else "Cells: none."]
    md += ["", "| method | " + " | ".join(f"{t} success" for t in tasks) + " |"]
    md.append("|---|" + "---|" * len(tasks))
    for m in methods:
        cols = [
            format_estimate(stats[(t, m)]["success"], 0, True) + MARKS[stats[(t, m)]["interval"]]
            if (t, m) in stats
            else "-"
            for t in tasks
        ]
        md.append(f"| {m} | " + " | ".join(cols) + " |")
    rows_csv = []
    for t in tasks:
        present = [m for m in methods if (t, m) in stats]
        if not present:
            continue
        md += ["", f"### {t}", ""]
        header = ["method", "n_runs", "n_episodes", "interval", "success"]
        header += [label for _, label in RADIUS_RATES] + ["within 0.5 m", "collision"]
        header += [label for _, _, label, _ in CONTINUOUS]
        md.append("| " + " | ".join(header) + " |")
        md.append("|" + "---|" * len(header))
        for m in present:
            s = stats[(t, m)]
            cols = [m, str(s["n_seeds"]), str(s["n_episodes"]), KIND_LABELS[s["interval"]]]
            rates = ("success", *(c for c, _ in RADIUS_RATES), "success_near")
            cols += [format_estimate(s[k], 0, True) for k in rates]
            cols.append(f"{100 * s['collision']:.0f}%")
            cols += [format_estimate(s[c], d) for c, _, _, d in CONTINUOUS]
            md.append("| " + " | ".join(cols) + " |")
            rows_csv.append(_csv_row(s))
        if (t, learned) in cells:
            line = _improvement_line(cells, t, learned, present, seed)
            if line:
                md += ["", line]
    buf = io.StringIO()
    if rows_csv:
        writer = csv.DictWriter(buf, fieldnames=list(rows_csv[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows_csv)
    return "\n".join(md) + "\n", buf.getvalue()


def _csv_row(s: dict[str, Any]) -> dict[str, Any]:
    """One CSV row: counts, the interval kind, and value/low/high of each estimate (empty where
    there is no value or no interval)."""

    def num(v: float) -> Any:
        return "" if math.isnan(v) else round(v, 6)

    row = {k: s[k] for k in ("task", "method", "n_seeds", "n_episodes", "interval")}
    for key in ("success", "success_near"):
        est = s[key]
        row[key], row[f"{key}_low"], row[f"{key}_high"] = map(num, (est.value, est.low, est.high))
    row["collision"] = round(s["collision"], 6)
    row["time_ratio_min"] = num(s["time_ratio_min"])
    for column, _, _, _ in CONTINUOUS:
        est = s[column]
        row[f"{column}_iqm"], row[f"{column}_low"], row[f"{column}_high"] = map(
            num, (est.value, est.low, est.high)
        )
    for key, _ in RADIUS_RATES:  # after the columns of earlier tables, which keep their order
        est = s[key]
        row[key], row[f"{key}_low"], row[f"{key}_high"] = map(num, (est.value, est.low, est.high))
    return row
