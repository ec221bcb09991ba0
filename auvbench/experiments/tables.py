"""Comparison tables built only from run folders (episodes.csv files), as CSV and Markdown."""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from auvbench.experiments.runs import RunDataError, is_complete, read_episodes
from auvbench.experiments.stats import (
    iqm,
    probability_of_improvement_ci,
    stratified_bootstrap,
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
    out = []
    for seed in sorted(cell.runs):
        eps = [e for e in cell.runs[seed] if which == "all" or e["success"]]
        v = np.array([e[column] for e in eps], dtype=float)
        out.append(v[np.isfinite(v)])
    return out


def _ci(est: float, lo: float, hi: float, digits: int) -> str:
    if math.isnan(est):
        return "-"
    return f"{est:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def summarise(cell: Cell, seed: int = 0) -> dict[str, Any]:
    """Statistics of one cell: success rates with Wilson intervals, IQMs with bootstrap CIs."""
    eps = cell.episodes
    n = len(eps)
    k = sum(e["success"] for e in eps)
    k_near = sum(e["success_near"] for e in eps)
    ratios = [e["time_ratio"] for e in eps if not math.isnan(e["time_ratio"])]
    row: dict[str, Any] = {
        "time_ratio_min": min(ratios) if ratios else math.nan,
        "task": cell.task,
        "method": cell.method,
        "n_seeds": len(cell.runs),
        "n_episodes": n,
        "success": k / n,
        "success_ci": wilson_interval(k, n),
        "success_near": k_near / n,
        "success_near_ci": wilson_interval(k_near, n),
        "collision": sum(e["collision"] for e in eps) / n,
    }
    for column, which, _, _ in CONTINUOUS:
        row[column] = stratified_bootstrap(_values(cell, column, which), iqm, seed=seed)
    return row


def _pct(p: float, ci: tuple[float, float]) -> str:
    return f"{100 * p:.0f}% [{100 * ci[0]:.0f}, {100 * ci[1]:.0f}]"


def build_tables(
    cells: dict[tuple[str, str], Cell],
    tasks: Sequence[str],
    methods: Sequence[str],
    title: str,
    learned: str = "ppo",
) -> tuple[str, str]:
    """The Markdown report and the CSV table of ``cells``.

    :param cells: from :func:`load_cells`.
    :param tasks: task order (columns of the summary table).
    :param methods: method order (rows); methods without runs are left out.
    :param title: heading of the report.
    :param learned: method whose probability of improvement over the others is reported.
    :return: ``(markdown, csv_text)``.
    """
    methods = [m for m in methods if any((t, m) in cells for t in tasks)]
    attach_reference(cells)
    stats = {key: summarise(cell) for key, cell in cells.items()}
    md = [f"## {title}", ""]
    ns = sorted({(s["n_seeds"], s["n_episodes"]) for s in stats.values()})
    md.append(
        "Cells: n_seeds x n_episodes per cell = "
        + ", ".join(f"{a} x {b // a}" for a, b in ns)
        + ". Success at the task tolerance with 95% Wilson intervals; other figures are IQMs"
        " with 95% stratified-bootstrap intervals (successful episodes for times and ratios)."
    )
    md += ["", "| method | " + " | ".join(f"{t} success" for t in tasks) + " |"]
    md.append("|---|" + "---|" * len(tasks))
    for m in methods:
        cols = [
            _pct(stats[(t, m)]["success"], stats[(t, m)]["success_ci"]) if (t, m) in stats else "-"
            for t in tasks
        ]
        md.append(f"| {m} | " + " | ".join(cols) + " |")
    rows_csv = []
    for t in tasks:
        present = [m for m in methods if (t, m) in stats]
        if not present:
            continue
        md += ["", f"### {t}", ""]
        header = ["method", "n_seeds", "n_episodes", "success", "within 0.5 m", "collision"]
        header += [label for _, _, label, _ in CONTINUOUS]
        md.append("| " + " | ".join(header) + " |")
        md.append("|" + "---|" * len(header))
        for m in present:
            s = stats[(t, m)]
            cols = [
                m,
                str(s["n_seeds"]),
                str(s["n_episodes"]),
                _pct(s["success"], s["success_ci"]),
                _pct(s["success_near"], s["success_near_ci"]),
                f"{100 * s['collision']:.0f}%",
            ]
            cols += [_ci(*s[c], d) for c, _, _, d in CONTINUOUS]
            md.append("| " + " | ".join(cols) + " |")
            rows_csv.append(_csv_row(s))
        if (t, learned) in cells:
            x = [
                np.array([e["success"] for e in r], float)
                for _, r in sorted(cells[(t, learned)].runs.items())
            ]
            lines = []
            for m in present:
                if m == learned:
                    continue
                y = [
                    np.array([e["success"] for e in r], float)
                    for _, r in sorted(cells[(t, m)].runs.items())
                ]
                est, lo, hi = probability_of_improvement_ci(x, y)
                lines.append(f"{m}: {est:.2f} [{lo:.2f}, {hi:.2f}]")
            if lines:
                md += ["", f"P(improvement) of {learned} over (success): " + "; ".join(lines)]
    buf = io.StringIO()
    if rows_csv:
        writer = csv.DictWriter(buf, fieldnames=list(rows_csv[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows_csv)
    return "\n".join(md) + "\n", buf.getvalue()


def _csv_row(s: dict[str, Any]) -> dict[str, Any]:
    row = {k: s[k] for k in ("task", "method", "n_seeds", "n_episodes")}
    for key in ("success", "success_near"):
        row[key] = round(s[key], 6)
        row[f"{key}_low"], row[f"{key}_high"] = (round(v, 6) for v in s[f"{key}_ci"])
    row["collision"] = round(s["collision"], 6)
    row["time_ratio_min"] = "" if math.isnan(s["time_ratio_min"]) else round(s["time_ratio_min"], 6)
    for column, _, _, _ in CONTINUOUS:
        est, lo, hi = s[column]
        row[f"{column}_iqm"], row[f"{column}_low"], row[f"{column}_high"] = (
            "" if math.isnan(v) else round(v, 6) for v in (est, lo, hi)
        )
    return row
