"""The evaluation logs of a training run: our ``eval_curve.csv`` and SB3's ``evaluations.npz``.

Each evaluation folder of a run (``eval/``: the learning curve on the evaluation seeds,
``validation/``: the checkpoint choice) holds both. ``eval_curve.csv`` has one row per
evaluation (:data:`CURVE_FIELDS`), appended as training goes, so a resumed run extends it; a
resume first drops the rows made after its checkpoint (:func:`rewind_eval_logs`).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from auvbench.records import atomic_file

#: The curve file of an evaluation folder.
CURVE_FILE = "eval_curve.csv"
#: SB3 ``EvalCallback``'s log of an evaluation folder.
EVALUATIONS_FILE = "evaluations.npz"
#: An evaluation episode whose closest approach is within this distance of G counts as "near"
#: (``near_rate``), m: progress that the 0.02 m success rate does not show yet.
NEAR_RADIUS = 0.5
#: Columns of ``eval_curve.csv``.
CURVE_FIELDS = (
    "timesteps",
    "success_rate",
    "near_rate",
    "train_goal_tolerance",
    "collision_rate",
    "mean_reward",
    "mean_ep_length",
    "mean_closest_approach",
    "median_closest_approach",
    "eval_seconds",
    "seeds",
)


def read_curve(path: str | Path) -> list[dict[str, Any]]:
    """Rows of an ``eval_curve.csv`` (numbers parsed, a missing value as ``nan``; ``seeds`` as a
    list of ints)."""
    rows = []
    with open(path, newline="") as f:
        for raw in csv.DictReader(f):
            row: dict[str, Any] = {
                k: float(v) if v not in ("", None) else math.nan
                for k, v in raw.items()
                if k != "seeds"
            }
            row["timesteps"] = int(row["timesteps"])
            row["seeds"] = [int(s) for s in raw["seeds"].split()]
            rows.append(row)
    return rows


def append_curve_row(path: str | Path, row: Mapping[str, Any]) -> None:
    """Append one evaluation ``row`` (:data:`CURVE_FIELDS`; ``seeds`` a list) to the curve file
    at ``path``, with the header if the file is new."""
    path = Path(path)
    new = not path.is_file()
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=CURVE_FIELDS)
        if new:
            writer.writeheader()
        writer.writerow({**row, "seeds": " ".join(str(x) for x in row["seeds"])})


def curve_json(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Curve rows as JSON data: ``seeds`` left out, a missing (``nan``) value as ``None``."""
    return [{k: _json_number(v) for k, v in row.items() if k != "seeds"} for row in rows]


def _json_number(value: Any) -> Any:
    return None if isinstance(value, float) and not math.isfinite(value) else value


def rewind_eval_logs(folder: str | Path, steps: int) -> None:
    """Drop the evaluations of ``folder`` made after ``steps`` (after the checkpoint a run
    resumes from), so the resumed run's logs have no duplicate or out-of-order rows."""
    curve = Path(folder) / CURVE_FILE
    if curve.is_file():
        with open(curve, newline="") as f:
            rows = [r for r in csv.DictReader(f) if int(r["timesteps"]) <= steps]
        with atomic_file(curve) as tmp, open(tmp, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=CURVE_FIELDS)
            writer.writeheader()
            writer.writerows(rows)
    npz = Path(folder) / EVALUATIONS_FILE
    if npz.is_file():
        with np.load(npz, allow_pickle=False) as old:
            keep = old["timesteps"] <= steps
            arrays = {k: old[k][keep] for k in old.files}
        with atomic_file(npz) as tmp:
            np.savez(tmp, **arrays)
