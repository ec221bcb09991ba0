"""The blind-detour probe row: the best fixed obstacle-blind route per cell, chosen on train scenes.

The goal-seeker shows whether a cell's scenes fall to the straight line; the blind detour
(:class:`~auvbench.baselines.blind_detour.BlindDetour`) whether they fall to one fixed route
shape that never looks at the scene: a waypoint ``offset`` m beside the route's midpoint at
``angle`` round it. The candidate route family is :data:`DETOUR_CANDIDATES` (the straight line,
and offsets 3, 5, 7 and 10 m at 8 angles, 33 in all). Per cell, :func:`choose_detours` plays
every candidate on the cell's first ``train_scenes`` train scenes (scene seeds from 0, a
held-out hash skipped, each episode seeded with its scene seed, as the suite plays its test
scenes) and keeps the one with the highest success within 0.25 m (``success_25cm``); ties go to
the lower mean time to that radius (``time_to_25cm``, the first passage within 0.25 m: what the
success is judged on, not the time to the task's 0.02 m stop) over those successful episodes,
then the smaller offset, then the smaller angle, so with no success at all the choice is the
straight line (the goal-seeker).
The choice runs inside :func:`~auvbench.envs.splits.no_test_scenes`: no test scene is ever
played, and the suite's test scenes then judge the chosen route (:mod:`.jobs`).

Which cells choose: the exact-sensing ones. A blind planner reads no sonar, so a sensing cell
plays its centre cell's route (same family, level, current and vehicle, sensing ``exact``;
:func:`detour_for`). Level ``ood`` has no train split (its scenes are test scenes only), so an
``ood`` cell chooses on the train scenes of level ``hard`` of its family, current and vehicle:
the hardest geometry the train split holds, as an agent that trained on the levels meets ``ood``.

The choices are committed in :data:`BLIND_DETOURS` (``suites/blind_detours.csv``, one line per
cell: :data:`DETOUR_COLUMNS`), rewritten atomically after each cell, so an interrupted selection
resumes: a cell already in the file with the same family, level, current, vehicle and number of
train scenes, whose route is one of the candidates, is kept. ``auvbench suites blind-detours``
rebuilds the file.
"""

from __future__ import annotations

import csv
import io
import math
import sys
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from auvbench.envs.families import OOD_LEVEL
from auvbench.envs.splits import check_test_guard, no_test_scenes, split_seeds, train_scene
from auvbench.envs.tasks import Scene, Task
from auvbench.experiments.evaluate import evaluate
from auvbench.experiments.registry import make_planner
from auvbench.experiments.suites.spec import Suite, SuiteCell, SuiteError, read_checked_csv
from auvbench.records import write_atomic

#: The committed choices of the default suite.
BLIND_DETOURS = Path("suites") / "blind_detours.csv"
#: Columns of :data:`BLIND_DETOURS`, in order.
DETOUR_COLUMNS = (
    "cell",
    "family",
    "level",
    "regime",
    "vehicle",
    "offset",
    "angle",
    "n_train",
    "train_success_25cm",
    "train_success_2cm",
)
#: Waypoint offsets of the candidate routes, m.
DETOUR_OFFSETS = (3.0, 5.0, 7.0, 10.0)
#: Waypoint angles of the candidate routes round the start-goal line, rad (k pi / 4).
DETOUR_ANGLES = tuple(k * math.pi / 4 for k in range(8))
#: The candidate routes ``(offset m, angle rad)``: the straight line, then every offset x angle.
DETOUR_CANDIDATES: tuple[tuple[float, float], ...] = ((0.0, 0.0),) + tuple(
    (offset, angle) for offset in DETOUR_OFFSETS for angle in DETOUR_ANGLES
)
#: Train scenes per cell that the selection plays each candidate on.
DETOUR_TRAIN_SCENES = 20
#: The level whose train scenes an ``ood`` cell chooses on (``ood`` has no train split).
OOD_TRAIN_LEVEL = "hard"
#: What :func:`choose_detours` runs (named by a test-split draw inside it).
SELECTION = "blind-detour selection"


def centre_of(cell: SuiteCell) -> SuiteCell:
    """The exact-sensing cell whose blind route ``cell`` plays (``cell`` itself if exact)."""
    return replace(cell, sensing="exact")


def selection_cells(suite: Suite) -> list[SuiteCell]:
    """The cells that choose a route: the exact-sensing form of each cell of ``suite``, once
    each, in the suite's order."""
    return list(dict.fromkeys(centre_of(c) for c in suite.cells))


def train_cell(cell: SuiteCell) -> SuiteCell:
    """The cell whose train scenes ``cell`` chooses on: itself, or at level ``ood`` its family
    at :data:`OOD_TRAIN_LEVEL` (same current, vehicle and sensing)."""
    return replace(cell, level=OOD_TRAIN_LEVEL) if cell.level == OOD_LEVEL else cell


def train_scenes(cell: SuiteCell, n: int) -> tuple[list[int], list[Scene]]:
    """The first ``n`` train scenes of ``cell``'s scene set (:func:`train_cell`): their scene
    seeds from 0 up, a seed whose scene is a held-out one skipped, and the scenes.

    :raises SuiteError: ``n`` below 1 or above the train split's size.
    """
    cell = train_cell(cell)
    limit = len(split_seeds(cell.family, cell.level, "train"))
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= limit:
        raise SuiteError(f"train_scenes: must be an integer in 1..{limit}, got {n!r}")
    seeds: list[int] = []
    scenes: list[Scene] = []
    for seed in range(limit):
        scene = train_scene(*cell.scene_set, seed)
        if scene is not None:
            seeds.append(seed)
            scenes.append(scene)
            if len(seeds) == n:
                break
    return seeds, scenes


def candidate_rows(
    task: Task, offset: float, angle: float, seeds: Sequence[int], scenes: Sequence[Scene]
) -> list[dict[str, Any]]:
    """The episodes of one candidate route on ``scenes`` of ``task`` (each seeded with its scene
    seed), refused on a test-split task inside :func:`~auvbench.envs.splits.no_test_scenes`.

    :raises SplitGuardError: ``task`` draws test scenes and a selection runs.
    """
    check_test_guard(task.name, getattr(task, "split", "train"))
    # the task's own scene draws (a vector env's first reset) fixed to one cached scene: the
    # played scenes are ``scenes`` either way, but a random draw would generate a fresh scene
    pinned = task.replace(scene_seed=int(seeds[0])) if hasattr(task, "scene_seed") else task
    planner = make_planner("blind-detour", offset=float(offset), angle=float(angle))
    n = min(len(seeds), 64)  # the rows do not depend on it, only the time does
    return evaluate(planner, pinned, list(seeds), scenes=list(scenes), num_envs=n)


def candidate_score(
    rows: Sequence[dict[str, Any]], offset: float, angle: float
) -> tuple[float, float, float, float]:
    """The sort key of a candidate (smallest is best): higher ``success_25cm`` first, then the
    lower mean ``time_to_25cm`` of the successful episodes (none: infinite), then the smaller
    offset and angle."""
    success = [r for r in rows if r["success_25cm"]]
    travel = float(np.mean([r["time_to_25cm"] for r in success])) if success else math.inf
    return (-len(success) / len(rows), travel, float(offset), float(angle))


def choose_cell(
    cell: SuiteCell,
    n: int = DETOUR_TRAIN_SCENES,
    candidates: Sequence[tuple[float, float]] = DETOUR_CANDIDATES,
) -> dict[str, Any]:
    """Play every candidate on ``cell``'s first ``n`` train scenes and return the best one's
    row of :data:`BLIND_DETOURS` (module docstring; call it inside
    :func:`~auvbench.envs.splits.no_test_scenes`, as :func:`choose_detours` does).

    :raises SuiteError: no candidates, or ``n`` out of range.
    """
    if not candidates:
        raise SuiteError("candidates: no candidate route to choose from")
    seeds, scenes = train_scenes(cell, n)
    task = train_cell(cell).task("train")
    best: tuple[tuple[float, ...], list[dict[str, Any]]] | None = None
    for offset, angle in candidates:
        rows = candidate_rows(task, offset, angle, seeds, scenes)
        key = candidate_score(rows, offset, angle)
        if best is None or key < best[0]:
            best = (key, rows)
    assert best is not None
    key, rows = best
    return {
        "cell": cell.name,
        "family": cell.family,
        "level": cell.level,
        "regime": cell.regime,
        "vehicle": cell.vehicle,
        "offset": key[2],
        "angle": key[3],
        "n_train": len(rows),
        "train_success_25cm": float(np.mean([r["success_25cm"] for r in rows])),
        "train_success_2cm": float(np.mean([r["success_2cm"] for r in rows])),
    }


def _is_current(row: dict[str, Any] | None, cell: SuiteCell, n: int, candidates: set) -> bool:
    """Whether a row of the file is ``cell``'s choice with these settings (kept on resume)."""
    return (
        row is not None
        and all(row[k] == getattr(cell, k) for k in ("family", "level", "regime", "vehicle"))
        and row["n_train"] == n
        and (row["offset"], row["angle"]) in candidates
    )


def choose_detours(
    suite: Suite,
    path: Path = BLIND_DETOURS,
    train_scenes: int = DETOUR_TRAIN_SCENES,
    candidates: Sequence[tuple[float, float]] = DETOUR_CANDIDATES,
    progress: bool = False,
) -> dict[str, dict[str, Any]]:
    """Choose the blind route of every exact-sensing cell of ``suite`` (:func:`selection_cells`)
    on its train scenes and write them to ``path`` (module docstring), resumably: a cell
    already there with these settings is not played again; the file is rewritten atomically
    after each cell. Rows of other cells in the file are kept. The whole selection runs inside
    :func:`~auvbench.envs.splits.no_test_scenes`.

    :param train_scenes: train scenes per cell.
    :param candidates: the candidate routes ``(offset, angle)``.
    :param progress: one line per chosen cell on stderr.
    :return: the file's rows by cell name.
    :raises SuiteError: a malformed file (names it), no candidates, or ``train_scenes`` out of
        range.
    """
    path = Path(path)
    rows = read_detour_rows(path)
    known = {(float(o), float(a)) for o, a in candidates}
    by_train: dict[SuiteCell, dict[str, Any]] = {}  # an ood cell plays its hard cell's scenes
    with no_test_scenes(SELECTION):
        for cell in selection_cells(suite):
            if _is_current(rows.get(cell.name), cell, train_scenes, known):
                continue
            same = by_train.get(train_cell(cell))
            if same is None:
                same = by_train[train_cell(cell)] = choose_cell(cell, train_scenes, candidates)
            rows[cell.name] = {**same, "cell": cell.name, "level": cell.level}
            write_detours(path, rows.values())
            if progress:
                r = rows[cell.name]
                print(f"blind-detours: {cell.name}: offset {r['offset']:g} m, angle "
                      f"{r['angle']:.4f} rad, train success {r['train_success_25cm']:.0%}",
                      file=sys.stderr, flush=True)  # fmt: skip
    return rows


def write_detours(path: Path, rows: Sequence[dict[str, Any]] | Any) -> None:
    """Write rows of :data:`BLIND_DETOURS` atomically, sorted by cell name (floats as
    ``repr``, so a read gives them back exactly)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(DETOUR_COLUMNS), lineterminator="\n")
    writer.writeheader()
    for row in sorted(rows, key=lambda r: r["cell"]):
        out = dict(row)
        for k in ("offset", "angle", "train_success_25cm", "train_success_2cm"):
            out[k] = repr(float(row[k]))
        out["n_train"] = str(int(row["n_train"]))
        writer.writerow({k: out[k] for k in DETOUR_COLUMNS})
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_atomic(Path(path), buf.getvalue())


def read_detour_rows(path: Path) -> dict[str, dict[str, Any]]:
    """The rows of a blind-detour file by cell name (none if it does not exist).

    :raises SuiteError: unexpected columns, a malformed value or a cell twice (names the file
        and line).
    """
    out: dict[str, dict[str, Any]] = {}
    for line, row in read_checked_csv(path, DETOUR_COLUMNS, _parse_detour):
        if row["cell"] in out:
            raise SuiteError(f"{path}:{line}: cell {row['cell']!r} appears twice")
        out[row["cell"]] = row
    return out


def _parse_detour(raw: dict[str, str | None]) -> dict[str, Any]:
    """One line of a blind-detour file, checked (the cell's name is its fields' name)."""
    if any(v is None for v in raw.values()) or None in raw:
        raise ValueError("wrong number of fields")
    cell = SuiteCell(raw["family"], raw["level"], raw["regime"], vehicle=raw["vehicle"])
    if raw["cell"] != cell.name:
        raise ValueError(f"cell {raw['cell']!r} is not the name of its fields ({cell.name!r})")
    row: dict[str, Any] = {k: raw[k] for k in ("cell", "family", "level", "regime", "vehicle")}
    for k in ("offset", "angle", "train_success_25cm", "train_success_2cm"):
        row[k] = float(raw[k])
        if not math.isfinite(row[k]):
            raise ValueError(f"{k} must be finite, got {raw[k]!r}")
    row["n_train"] = int(raw["n_train"])
    if row["offset"] < 0 or row["n_train"] < 1:
        raise ValueError("offset must be >= 0 and n_train >= 1")
    return row


def read_detours(path: Path = BLIND_DETOURS) -> dict[str, tuple[float, float]]:
    """The chosen route ``(offset m, angle rad)`` of each cell in a blind-detour file (none if it
    does not exist).

    :raises SuiteError: a malformed file (names it and the line).
    """
    return {name: (r["offset"], r["angle"]) for name, r in read_detour_rows(path).items()}


def detour_for(
    cell: SuiteCell, detours: dict[str, tuple[float, float]]
) -> tuple[float, float] | None:
    """The route ``cell`` plays: its own choice, or a sensing cell's centre cell's
    (:func:`centre_of`); ``None`` where ``detours`` has none."""
    return detours.get(centre_of(cell).name)
