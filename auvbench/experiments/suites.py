"""Benchmark suites: which cells and methods, reference certification, evaluation jobs, tables.

A **cell** is a task family at a level in a current regime, with a sensing and a vehicle regime
(:class:`SuiteCell`); a **suite** is cells x methods as data (:class:`Suite`). The full cross
(3 families x 4 levels x 6 current regimes x 4 sensing x 5 vehicle regimes) is far more than a
2-core machine evaluates in minutes, so the default suite (:func:`default_suite`) takes four
axes through one centre cell per family (level ``medium``, regime ``paper-jet``, exact sonar,
the paper's vehicle):

| axis | cells per family | varies |
|---|---|---|
| levels | 4 | easy, medium, hard, ood at ``paper-jet`` (a mild moving current) |
| current regimes | 5 more | still, jet-0.3, jet-0.7, jet-1.1, gyre at level medium |
| sensing | 2 more | sonar ``noisy``, ``degraded`` (medium, paper-jet) |
| vehicle | 2 more | turn rate 0.5 and 2 rad/s (medium, paper-jet) |

The level axis sits in the mild paper jet so that the levels measure geometry: in the strong
jets MPF-VS often ends circling the goal (its approach guard against drift with the 0.02 m goal
tolerance), a method result that the current-regime axis shows, but that on the level axis
would mix a second difficulty into every level.

that is 13 cells per family, 39 in all. Methods: APF, APF-VS, MPF-VS (map and sonar perception),
MPF without velocity synthesis, MPF-VS with the paper's memoryless B(X) (``mpf-paper-b``), the
obstacle-blind goal-seeker (a probe: a level it solves does not test perception), and, where
agents exist under ``models/suites/<family>/seed<k>/`` (one per family, trained on its train
split) or ``models/suites/all/seed<k>/`` (the generalist), the PPO agents with the sonar blanked
as a second probe, and on train scenes for the generalisation gap.

**Certification** (:func:`certify`): every validation and test scene a suite uses is run by the
time-optimal reference; certified means it reached the goal. One CSV per scene set
(family, level, current regime) under ``suites/certified/``, one line per scene (family, level,
regime, split, scene seed, scene hash, solved, reference time, still-water straight-line time,
stated remaining error), rewritten atomically every few scenes, so an interrupted certification
resumes where it stopped; a line whose scene hash no longer matches the generator is redone.
Sensing and turn-rate regimes do not change a scene or its reference (the point-mass time), so
their cells use the certification of their scene set. Evaluation plays the certified scenes only
(the first ``test_scenes`` of the test split, less the uncertified ones, which the tables count
as dropped), one job per method x cell through :mod:`auvbench.runner` (``--jobs``, resume, Ray),
each writing a run folder with ``episodes.csv`` like every other job; the episode seed is the
scene seed.

**Tables** (:func:`build_suite_results`): from those run folders only, with the statistics of
:mod:`auvbench.experiments.stats` (a scripted planner is one run: its interval is over its
scenes, marked ``†``; agents' intervals are over training seeds), aggregate IQM and optimality
gap over cells, a performance profile, the calibration of the levels, the probes and the
strong-current check.
"""

from __future__ import annotations

import csv
import hashlib
import io
import math
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from auvbench.envs.current_regimes import REGIMES
from auvbench.envs.families import FAMILIES, LEVELS, OOD_LEVEL
from auvbench.envs.regimes import SENSING_REGIMES, VEHICLE_REGIMES, with_regimes
from auvbench.envs.splits import (
    SPLIT_SIZES,
    family_task,
    make_scene,
    scene_hash,
    split_seeds,
    train_scene,
)
from auvbench.envs.tasks import Scene, Task
from auvbench.records import write_atomic, write_block
from auvbench.runner import Job

#: Folder of the committed certification data (one CSV per family, level and regime).
CERTIFIED_DIR = Path("suites") / "certified"
#: Folder of the suite agents: ``<family>/seed<k>/`` and the generalist's ``all/seed<k>/``.
SUITE_MODELS = Path("models") / "suites"
#: The generalist's folder name under :data:`SUITE_MODELS`.
GENERALIST_DIR = "all"
#: Folder under a family's agents of the algorithm comparison's suite agents:
#: ``<family>/algorithms/<algo>/seed<k>/`` (``sweeps/suites-algorithms.yaml``).
ALGORITHMS_SUBDIR = "algorithms"
#: The comparison's one budget (environment steps), named in its row labels (``sac-200k``): the
#: family PPO agents (row ``ppo``) trained up to 1,000,000 steps, so PPO is trained again at
#: the comparison's budget (row ``ppo-200k``) beside the other algorithms.
ALGORITHM_BUDGET = 200_000
#: The centre of the axes: level, current regime.
CENTRE_LEVEL = "medium"
CENTRE_REGIME = "paper-jet"
#: Columns of a certification file, in order.
CERT_COLUMNS = (
    "family",
    "level",
    "regime",
    "split",
    "scene_seed",
    "scene_hash",
    "solved",
    "reference_time",
    "straight_time",
    "remaining_error",
)
#: Scenes certified between two atomic rewrites of a certification file.
CERT_CHUNK = 5


#: Key of a suite job's ``env`` that pins the digest of its scenes (:meth:`CellScenes.digest`).
SCENES_KEY = "scenes_sha256"


class SuiteError(ValueError):
    """An invalid suite definition or certification file (names the field or the file)."""


@dataclass(frozen=True)
class SuiteCell:
    """One cell of a suite: a family at a level in a current, sensing and vehicle regime."""

    family: str
    """Task family (:data:`~auvbench.envs.families.FAMILIES`)."""
    level: str
    """``easy``, ``medium``, ``hard`` or ``ood``."""
    regime: str
    """Current regime (:data:`~auvbench.envs.current_regimes.REGIMES`)."""
    sensing: str = "exact"
    """Sensing regime (:data:`~auvbench.envs.regimes.SENSING_REGIMES`)."""
    vehicle: str = "paper"
    """Vehicle regime (:data:`~auvbench.envs.regimes.VEHICLE_REGIMES`)."""

    def __post_init__(self) -> None:
        known = {
            "family": FAMILIES,
            "level": (*LEVELS, OOD_LEVEL),
            "regime": tuple(REGIMES),
            "sensing": tuple(SENSING_REGIMES),
            "vehicle": tuple(VEHICLE_REGIMES),
        }
        for name, values in known.items():
            if getattr(self, name) not in values:
                raise SuiteError(
                    f"SuiteCell.{name}: unknown {name} {getattr(self, name)!r}; known: "
                    f"{list(values)}"
                )

    @property
    def name(self) -> str:
        """Name of the cell in run folders and tables, e.g. ``UTrap-hard-jet-0.7`` (the sensing
        and vehicle regimes are added when they are not ``exact`` / ``paper``)."""
        parts = [self.family, self.level, self.regime]
        parts += [self.sensing] if self.sensing != "exact" else []
        parts += [self.vehicle] if self.vehicle != "paper" else []
        return "-".join(parts)

    @property
    def scene_set(self) -> tuple[str, str, str]:
        """``(family, level, regime)``: what fixes the scenes and their certification."""
        return (self.family, self.level, self.regime)

    def task(self, split: str = "test", sensing: str | None = None) -> Task:
        """The cell's task drawing scenes of ``split`` (``sensing`` overrides the cell's, e.g.
        ``blanked`` for the probe)."""
        base = family_task(self.family, self.level, self.regime, split)
        return with_regimes(base, sensing=sensing or self.sensing, vehicle=self.vehicle)

    def to_dict(self) -> dict[str, str]:
        """The cell as plain data (a job spec's ``env``)."""
        return {k: getattr(self, k) for k in ("family", "level", "regime", "sensing", "vehicle")}


@dataclass(frozen=True)
class SuiteMethod:
    """A row of the suite tables: a registered planner with parameters, under a label."""

    label: str
    """Row name (a run folder part: no ``__``)."""
    planner: str
    """Registered planner name (:func:`~auvbench.experiments.registry.make_planner`)."""
    params: tuple[tuple[str, Any], ...] = ()
    """Planner parameters, as ``(name, value)`` pairs of plain data."""
    probe: bool = False
    """A probe row (the goal-seeker), not a method to rank."""


#: The scripted rows of the default suite.
SCRIPTED_METHODS = (
    SuiteMethod("apf", "apf"),
    SuiteMethod("apf-vs", "apf-vs"),
    SuiteMethod("mpf-vs", "mpf-vs"),
    SuiteMethod("mpf-vs-sonar", "mpf-vs", (("obstacles", "sonar"),)),
    SuiteMethod("mpf-no-vs", "mpf-no-vs"),
    SuiteMethod("mpf-paper-b", "mpf-paper-b"),
    SuiteMethod("goal-seeker", "goal-seeker", probe=True),
)
#: Labels of the agent rows: a family's agents, the generalist, and each with its sonar blanked.
AGENT_LABELS = ("ppo", "ppo-generalist")
BLANKED_SUFFIX = "-blanked"


@dataclass(frozen=True)
class Suite:
    """A benchmark suite as data: cells, methods and how many scenes each split contributes."""

    name: str
    """Suite name (``full`` or ``quick``)."""
    cells: tuple[SuiteCell, ...]
    """The cells, in table order."""
    methods: tuple[SuiteMethod, ...] = SCRIPTED_METHODS
    """The scripted rows (agent rows are added where agents exist)."""
    test_scenes: int = 10
    """Test scenes per cell (the first of the split; uncertified ones are dropped)."""
    validation_scenes: int = 50
    """Validation scenes certified per scene set the suite agents validate on (levels easy,
    medium and hard in :data:`~auvbench.envs.splits.MIXED_REGIME`: their checkpoint choice
    draws from all 50)."""
    train_scenes: int = 20
    """Train scenes per cell for the agents' generalisation gap (not certified)."""

    def __post_init__(self) -> None:
        if not self.cells:
            raise SuiteError("Suite.cells: a suite needs at least one cell")
        names = [c.name for c in self.cells]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise SuiteError(f"Suite.cells: cell {dup[0]!r} appears twice")
        labels = [m.label for m in self.methods]
        if len(set(labels)) != len(labels) or any("__" in x for x in labels):
            raise SuiteError(f"Suite.methods: labels must be unique and free of '__': {labels}")
        clash = sorted(set(labels) & {a + s for a in AGENT_LABELS for s in ("", BLANKED_SUFFIX)})
        if clash:
            raise SuiteError(f"Suite.methods: {clash[0]!r} is an agent row's label")
        for name, split in (("test_scenes", "test"), ("validation_scenes", "validation")):
            n = getattr(self, name)
            if isinstance(n, bool) or not isinstance(n, int) or not 0 <= n <= SPLIT_SIZES[split]:
                raise SuiteError(
                    f"Suite.{name}: must be an integer in 0..{SPLIT_SIZES[split]}, got {n!r}"
                )
        if self.test_scenes < 1:
            raise SuiteError("Suite.test_scenes: at least one test scene per cell")
        n = self.train_scenes
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise SuiteError(f"Suite.train_scenes: must be an integer >= 0, got {n!r}")

    def scene_sets(self) -> list[tuple[str, str, str]]:
        """The distinct ``(family, level, regime)`` of the cells, in order."""
        return list(dict.fromkeys(c.scene_set for c in self.cells))

    def certified_splits(
        self, family: str, level: str, regime: str | None = None
    ) -> dict[str, tuple[int, ...]]:
        """The scene seeds certified for a scene set, per split: its test scenes, and the
        validation scenes where the suite agents validate (``regime`` the agents' training
        regime, not ``ood``)."""
        from auvbench.envs.splits import MIXED_REGIME

        out = {"test": split_seeds(family, level, "test")[: self.test_scenes]}
        if level != OOD_LEVEL and regime == MIXED_REGIME and self.validation_scenes:
            val = split_seeds(family, level, "validation")
            out["validation"] = val[: self.validation_scenes]
        return out


def axis_cells(
    families: Sequence[str] = FAMILIES,
    levels: Sequence[str] = (*LEVELS, OOD_LEVEL),
    regimes: Sequence[str] = ("still", "jet-0.3", "jet-0.7", "jet-1.1", "gyre"),
    sensing: Sequence[str] = ("noisy", "degraded"),
    vehicles: Sequence[str] = ("rate-0.5", "rate-2"),
) -> tuple[SuiteCell, ...]:
    """The cells of the four axes through each family's centre cell (module docstring)."""
    cells: list[SuiteCell] = []
    for fam in families:
        cells += [SuiteCell(fam, lv, CENTRE_REGIME) for lv in levels]
        cells += [SuiteCell(fam, CENTRE_LEVEL, r) for r in regimes if r != CENTRE_REGIME]
        cells += [SuiteCell(fam, CENTRE_LEVEL, CENTRE_REGIME, sensing=s) for s in sensing]
        cells += [SuiteCell(fam, CENTRE_LEVEL, CENTRE_REGIME, vehicle=v) for v in vehicles]
    return tuple(cells)


def default_suite(quick: bool = False) -> Suite:
    """The suite of ``auvbench reproduce``: the four axes of every family (39 cells), 10 test
    scenes per cell; ``quick``: the same cells on their first 3 test scenes."""
    if quick:
        return Suite("quick", axis_cells(), test_scenes=3, validation_scenes=0, train_scenes=3)
    return Suite("full", axis_cells())


# --- Certification --------------------------------------------------------------------------------


def cert_path(root: Path, family: str, level: str, regime: str) -> Path:
    """The certification file of a scene set."""
    return Path(root) / f"{family}__{level}__{regime}.csv"


def read_certification(path: Path) -> dict[tuple[str, int], dict[str, Any]]:
    """The rows of a certification file by ``(split, scene_seed)`` (none if it does not exist).

    :raises SuiteError: unexpected columns or a malformed value (names the file and line).
    """
    path = Path(path)
    if not path.is_file():
        return {}
    out: dict[tuple[str, int], dict[str, Any]] = {}
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        if tuple(reader.fieldnames or ()) != CERT_COLUMNS:
            raise SuiteError(f"{path}: unexpected columns {reader.fieldnames}")
        for line, raw in enumerate(reader, start=2):
            try:
                row = _parse_cert(raw)
            except (TypeError, ValueError) as exc:
                raise SuiteError(f"{path}:{line}: {exc}") from None
            out[(row["split"], row["scene_seed"])] = row
    return out


def _parse_cert(raw: dict[str, str]) -> dict[str, Any]:
    if raw["solved"] not in ("0", "1"):
        raise ValueError(f"solved must be 0 or 1, got {raw['solved']!r}")
    ref = math.inf if raw["reference_time"] == "" else float(raw["reference_time"])
    row: dict[str, Any] = {k: raw[k] for k in ("family", "level", "regime", "split", "scene_hash")}
    row.update(
        scene_seed=int(raw["scene_seed"]),
        solved=raw["solved"] == "1",
        reference_time=ref,
        straight_time=float(raw["straight_time"]),
        remaining_error=float(raw["remaining_error"]),
    )
    if row["solved"] != math.isfinite(ref):
        raise ValueError("a solved scene needs a finite reference time, an unsolved one none")
    return row


def write_certification(path: Path, rows: Iterable[dict[str, Any]]) -> None:
    """Write certification rows atomically, sorted by split and scene seed."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(CERT_COLUMNS), lineterminator="\n")
    writer.writeheader()
    for row in sorted(rows, key=lambda r: (r["split"], r["scene_seed"])):
        out = dict(row)
        out["solved"] = "1" if row["solved"] else "0"
        out["reference_time"] = repr(row["reference_time"]) if row["solved"] else ""
        out["straight_time"] = repr(float(row["straight_time"]))
        out["remaining_error"] = repr(float(row["remaining_error"]))
        writer.writerow({k: out[k] for k in CERT_COLUMNS})
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_atomic(Path(path), buf.getvalue())


def scene_of(family: str, level: str, regime: str, split: str, seed: int) -> Scene:
    """The scene of ``seed`` in a split (a train seed whose scene is a held-out one raises).

    :raises SuiteError: a seed outside the split, or a held-out train draw.
    """
    if split == "train":
        scene = train_scene(family, level, regime, seed)
        if scene is None:
            raise SuiteError(f"scene seed {seed}: its scene is held out, not a train scene")
        return scene
    seeds = split_seeds(family, level, split)
    if not seeds[0] <= seed <= seeds[-1]:
        raise SuiteError(f"scene seed {seed} is not a {split} seed ({seeds[0]}..{seeds[-1]})")
    return make_scene(family, level, regime, seed)


def certify_scene(family: str, level: str, regime: str, split: str, seed: int) -> dict[str, Any]:
    """Run the reference on one scene: its certification row."""
    from auvbench.baselines.reference import reference_time

    task = family_task(family, level, regime, split)
    scene = scene_of(family, level, regime, split, seed)
    try:
        result = reference_time(task, scene)
    except RuntimeError as err:  # the reference's own failure: the scene stays uncertified
        print(
            f"auvbench: reference failed on {family}-{level}-{regime} {split} scene {seed} "
            f"({err}); not certified",
            file=sys.stderr,
            flush=True,
        )
        result = None
    solved = bool(result is not None and result.success and math.isfinite(result.time))
    return {
        "family": family,
        "level": level,
        "regime": regime,
        "split": split,
        "scene_seed": int(seed),
        "scene_hash": scene_hash(scene),
        "solved": solved,
        "reference_time": float(result.time) if solved else math.inf,
        "straight_time": float(scene.straight_line / task.speed),
        "remaining_error": float(result.remaining_error) if result is not None else math.inf,
    }


def certify(
    family: str,
    level: str,
    regime: str,
    splits: dict[str, Sequence[int]],
    root: str,
    chunk: int = CERT_CHUNK,
) -> str:
    """Certify the scenes of a scene set (a job: module-level, plain arguments), resumable.

    Scenes already in the file with the generator's present hash are kept; the others are run
    and the file is rewritten atomically every ``chunk`` scenes.

    :param splits: scene seeds per split.
    :param root: folder of the certification files.
    :return: the file.
    """
    path = cert_path(Path(root), family, level, regime)
    rows = read_certification(path)
    todo = outdated_certification(Path(root), (family, level, regime), splits)
    for k, (split, seed) in enumerate(todo, start=1):
        rows[(split, seed)] = certify_scene(family, level, regime, split, seed)
        if k % chunk == 0 or k == len(todo):
            write_certification(path, rows.values())
    return str(path)


def stale_certification(
    root: Path, scene_set: tuple[str, str, str], splits: dict[str, Sequence[int]]
) -> list[tuple[dict[str, Any], str]]:
    """The certified rows of ``splits`` whose scene hash is not the one the generator gives
    here, each with the present hash (scenes without a row are not listed)."""
    rows = read_certification(cert_path(root, *scene_set))
    out = []
    for split, seeds in splits.items():
        for seed in seeds:
            row = rows.get((split, int(seed)))
            if row is not None:
                present = scene_hash(scene_of(*scene_set, split, int(seed)))
                if row["scene_hash"] != present:
                    out.append((row, present))
    return out


def outdated_certification(
    root: Path, scene_set: tuple[str, str, str], splits: dict[str, Sequence[int]]
) -> list[tuple[str, int]]:
    """The ``(split, seed)`` of ``splits`` without a certification row or whose row's scene
    hash is not the generator's present one (:func:`stale_certification`)."""
    stale = {
        (row["split"], row["scene_seed"]) for row, _ in stale_certification(root, scene_set, splits)
    }
    todo = stale | set(missing_certification(root, scene_set, splits))
    return [(s, int(x)) for s, seeds in splits.items() for x in seeds if (s, int(x)) in todo]


def hash_mismatch(path: Path, row: dict[str, Any], present: str) -> SuiteError:
    """The one-line error for a certified scene whose generator now gives another hash: it names
    the scene set, the split and seed, both hashes and what to do."""
    where = f"{row['family']}/{row['level']}/{row['regime']}"
    return SuiteError(
        f"{path}: {where} {row['split']} scene {row['scene_seed']} hashes {present} here but "
        f"{row['scene_hash']} in the certification (another generator, or a host that draws "
        "another scene); certify again: auvbench suites certify --recertify"
    )


def check_certified_hashes(
    root: Path, scene_set: tuple[str, str, str], splits: dict[str, Sequence[int]]
) -> None:
    """Raise :func:`hash_mismatch` for the first certified scene of ``splits`` whose present
    hash is not the certified one (:func:`stale_certification`).

    :raises SuiteError: a certified scene hashes otherwise here.
    """
    stale = stale_certification(root, scene_set, splits)
    if stale:
        raise hash_mismatch(cert_path(root, *scene_set), *stale[0])


def certification_jobs(suite: Suite, root: Path, recertify: bool = False) -> list[Job]:
    """One runner job per scene set of ``suite`` whose certification is incomplete (scenes
    without a row) or, with ``recertify``, stale (a scene hash that the generator no longer
    gives).

    :raises SuiteError: without ``recertify``, a certified scene that hashes otherwise here
        (:func:`hash_mismatch`): a certification is never silently redone.
    """
    jobs = []
    for family, level, regime in suite.scene_sets():
        splits = suite.certified_splits(family, level, regime)
        if not recertify:
            check_certified_hashes(root, (family, level, regime), splits)
        if not outdated_certification(root, (family, level, regime), splits):
            continue
        args = (family, level, regime, {k: list(v) for k, v in splits.items()}, str(root))
        key = str(cert_path(root, family, level, regime))
        jobs.append(Job(key=key, fn=certify, args=args, kind="certify"))
    return jobs


def missing_certification(
    root: Path, scene_set: tuple[str, str, str], splits: dict[str, Sequence[int]]
) -> list[tuple[str, int]]:
    """The ``(split, seed)`` of ``splits`` without a certification row (hashes not checked;
    :func:`certify` checks them)."""
    rows = read_certification(cert_path(root, *scene_set))
    return [(s, int(x)) for s, seeds in splits.items() for x in seeds if (s, int(x)) not in rows]


@dataclass
class CellScenes:
    """The certified test scenes of one cell."""

    seeds: list[int]
    """Certified test scene seeds, in order."""
    dropped: list[int]
    """Test scene seeds the reference did not solve (left out of the evaluation)."""
    reference_time: dict[int, float] = field(default_factory=dict)
    straight_time: dict[int, float] = field(default_factory=dict)
    scene_hash: dict[int, str] = field(default_factory=dict)

    def digest(self) -> str:
        """SHA-256 of the played scenes' seeds and hashes: a job spec pins it, so a changed
        generator or certification redoes the cell's evaluation (as a retrained agent does)."""
        text = ",".join(f"{s}:{self.scene_hash[s]}" for s in self.seeds)
        return hashlib.sha256(text.encode()).hexdigest()


def cell_scenes(suite: Suite, cell: SuiteCell, root: Path) -> CellScenes:
    """The certified test scenes of ``cell``.

    :raises SuiteError: a scene of the suite is not certified yet (run :func:`certify`), or a
        certified scene hashes otherwise here (:func:`hash_mismatch`): it is never played
        against another scene's reference time.
    """
    splits = {"test": suite.certified_splits(cell.family, cell.level)["test"]}
    missing = missing_certification(root, cell.scene_set, splits)
    if missing:
        raise SuiteError(
            f"{cert_path(root, *cell.scene_set)}: {len(missing)} test scenes of {cell.name} not "
            "certified yet; run `auvbench suites certify`"
        )
    check_certified_hashes(root, cell.scene_set, splits)
    rows = read_certification(cert_path(root, *cell.scene_set))
    out = CellScenes([], [])
    for seed in splits["test"]:
        row = rows[("test", int(seed))]
        (out.seeds if row["solved"] else out.dropped).append(int(seed))
        out.reference_time[int(seed)] = row["reference_time"]
        out.straight_time[int(seed)] = row["straight_time"]
        out.scene_hash[int(seed)] = row["scene_hash"]
    return out


def train_digest(cell: SuiteCell, seeds: Sequence[int]) -> str:
    """:meth:`CellScenes.digest` of the train scenes of ``seeds`` in ``cell``'s scene set (the
    scenes as drawn: a held-out draw among them is refused when it is played)."""
    hashes = {int(s): scene_hash(make_scene(*cell.scene_set, int(s))) for s in seeds}
    return CellScenes(list(hashes), [], scene_hash=hashes).digest()


def certified_cells(suite: Suite, root: Path, warn: bool = False) -> list[SuiteCell]:
    """The cells of ``suite`` whose test scenes are all certified (``warn``: name the others on
    stderr)."""
    done, missing = [], []
    for cell in suite.cells:
        splits = {"test": suite.certified_splits(cell.family, cell.level)["test"]}
        (missing if missing_certification(root, cell.scene_set, splits) else done).append(cell)
    if warn and missing:
        names = ", ".join(c.name for c in missing)
        print(
            f"auvbench: {len(missing)} suite cells not certified yet, left out ({names}); run "
            "`auvbench suites certify`",
            file=sys.stderr,
            flush=True,
        )
    return done


# --- Evaluation jobs ------------------------------------------------------------------------------


def play_cell(
    spec: dict[str, Any],
    planner: Any,
    paths: dict[int, Any] | None,
    records: dict[int, dict[str, Any]],
) -> list[dict[str, Any]]:
    """The evaluator of a suite job (:data:`~auvbench.experiments.jobs.Evaluator`): the scenes
    of ``spec["episodes"]`` (scene seeds of the spec's split) in the cell of ``spec["env"]``,
    each episode seeded with its scene seed."""
    from auvbench.experiments.evaluate import evaluate

    env = dict(spec["env"])
    split = env.pop("split")
    pinned = env.pop(SCENES_KEY, None)
    cell = SuiteCell(**env)
    seeds = [int(s) for s in spec["episodes"]]
    scenes = [scene_of(*cell.scene_set, split, s) for s in seeds]
    hashes = {s: scene_hash(sc) for s, sc in zip(seeds, scenes, strict=True)}
    present = CellScenes(seeds, [], scene_hash=hashes).digest()
    if pinned is not None and pinned != present:
        raise SuiteError(
            f"{cell.name} {split}: the scenes hash to {present} here but the job pins {pinned} "
            "(another generator, or a host that draws other scenes); certify again: auvbench "
            "suites certify --recertify"
        )
    return evaluate(planner, cell.task(split), seeds, paths=paths, records=records, scenes=scenes)


def suite_agents(models: Path, family: str) -> dict[str, dict[int, Path]]:
    """The suite agents that act in ``family``'s cells, by row label and training seed."""

    out: dict[str, dict[int, Path]] = {}
    for label, sub in (("ppo", family), ("ppo-generalist", GENERALIST_DIR)):
        found = _seed_folders(Path(models) / sub)
        if found:
            out[label] = found
    return out


def _seed_folders(folder: Path) -> dict[int, Path]:
    """The exported agents ``folder/seed<k>/`` (with a manifest), by training seed."""
    from auvbench.agents.safe_io import MANIFEST_FILE

    return {
        int(d.name[4:]): d
        for d in (sorted(folder.glob("seed*")) if folder.is_dir() else [])
        if (d / MANIFEST_FILE).is_file() and d.name[4:].isdigit()
    }


def algorithm_label(algo: str) -> str:
    """The row label of an algorithm's suite agents at :data:`ALGORITHM_BUDGET` (``sac-200k``)."""
    return f"{algo}-{ALGORITHM_BUDGET // 1000}k"


def suite_algorithm_agents(models: Path, family: str) -> dict[str, dict[int, Path]]:
    """The algorithm comparison's agents of ``family`` (``<models>/<family>/algorithms/<algo>/
    seed<k>/``), by row label (:func:`algorithm_label`) and training seed."""
    out: dict[str, dict[int, Path]] = {}
    root = Path(models) / family / ALGORITHMS_SUBDIR
    for folder in sorted(root.iterdir()) if root.is_dir() else []:
        found = _seed_folders(folder)
        if found:
            out[algorithm_label(folder.name)] = found
    return out


def export_suite_algorithm_agents(
    runs_dir: str | Path, specs: Sequence[dict[str, Any]], models: str | Path = SUITE_MODELS
) -> list[Path]:
    """Export each finished run of the suite algorithm sweep (``sweep.read_sweep`` of
    ``sweeps/suites-algorithms.yaml``, trained in ``runs_dir``) to
    ``<models>/<family>/algorithms/<algo>/seed<k>/``; unfinished runs are skipped.

    :raises SuiteError: a run not of a family's mixed task, or of another budget than
        :data:`ALGORITHM_BUDGET` (its row label would misname it).
    """
    from auvbench.agents.export import export_finished_runs

    for s in specs:
        family = suite_agent_dir(s["task"])
        if family == GENERALIST_DIR or s.get("timesteps") != ALGORITHM_BUDGET:
            raise SuiteError(
                f"timesteps/task: the suite algorithm agents train {ALGORITHM_BUDGET} steps on a "
                f"family's mixed task; got {s.get('timesteps')} steps on {s['task']!r}"
            )
    return export_finished_runs(
        runs_dir,
        specs,
        lambda s: (
            Path(models)
            / suite_agent_dir(s["task"])
            / ALGORITHMS_SUBDIR
            / s["algo"]
            / f"seed{s['seed']}"
        ),
    )


#: Files of the suite algorithm comparison's learning side under ``results/``; its figures are
#: ``figures/sample_efficiency_<family>-suite.png``.
SUITE_LEARNING_MD = "suites_learning.md"
SUITE_LEARNING_CSV = "suites_learning.csv"


def suite_learning_figure(family: str) -> str:
    """The file name of a family's sample-efficiency figure under ``results/figures/``."""
    return f"sample_efficiency_{family}-suite.png"


def build_suite_learning(models: Path, out: Path, seed: int = 0) -> tuple[str, list[Path]]:
    """The learning side of the suite algorithm comparison: for each family, the validation
    curves of its algorithm agents (:func:`suite_algorithm_agents`; success on the family's
    validation scenes against environment steps) as a sample-efficiency figure and as a table of
    the validation success at the budget and the steps to 90%, both IQM over the training seeds
    with 95% bootstrap intervals over seeds
    (:func:`~auvbench.experiments.learning.sample_efficiency`,
    :func:`~auvbench.experiments.learning.steps_estimate`). Writes :data:`SUITE_LEARNING_MD`,
    :data:`SUITE_LEARNING_CSV` and the figures in ``out``; removes the figure of a family with
    no agents, and the tables when there is no agent at all (nothing stale is left).

    :param seed: table seed of every bootstrap (same seed, same tables).
    :return: ``(markdown, figures)``; ``("", [])`` without agents.
    """
    from auvbench.experiments import learning
    from auvbench.experiments.stats import OVER_RUNS

    out = Path(out)
    family_of: dict[str, str] = {}
    runs = []
    for family in FAMILIES:
        for agents in suite_algorithm_agents(models, family).values():
            for path in agents.values():
                run = learning.read_learning_run(path)
                family_of[run.task] = family
                runs.append(run)
    for family in set(FAMILIES) - set(family_of.values()):  # no agents: no stale figure
        (out / "figures" / suite_learning_figure(family)).unlink(missing_ok=True)
    if not runs:
        for name in (SUITE_LEARNING_MD, SUITE_LEARNING_CSV):
            (out / name).unlink(missing_ok=True)
        return "", []
    curves = learning.sample_efficiency(runs, seed)
    rows = learning.algorithm_rows(runs, None, seed)
    budgets = sorted({r["budget"] for r in rows})
    hours = sum(r["seconds"] or 0.0 for r in rows) / 3600
    md = [
        "### Sample efficiency on the suites (learning algorithms at equal budgets)",
        "",
        f"Budget {' / '.join(f'{b:,}' for b in budgets)} environment steps per run, the same for "
        "every algorithm, each trained on its family's mixed task (every level of the family's "
        f"train split); {hours:.1f} hours of training in all. Validation success: on the "
        "family's validation scenes (the curve each run chose its checkpoint on), at the "
        "budget, IQM over training seeds with a 95% bootstrap interval over seeds. Steps to "
        "90%: as in the algorithm table of the paper tasks (a seed that never reaches 90% counts "
        'as later than the budget; "> budget": not reached). Test-scene success: the '
        "`<algo>-200k` rows above.",
        "",
        "| family | algorithm | seeds | validation success at the budget | steps to 90% | "
        "seeds at 90% |",
        "|---|---|---|---|---|---|",
    ]
    table = _learning_rows(rows, curves, family_of)
    for t, final, steps in table:
        md.append(
            f"| {t['family']} | {t['algo']} | {t['n_seeds']} | {_pct(final, OVER_RUNS)} | "
            f"{learning.format_steps(steps)} | {t['seeds_at_90']}/{t['n_seeds']} |"
        )
    figures = []
    for task, family in family_of.items():
        fig = learning.sample_efficiency_figure(
            curves, task, out / "figures" / suite_learning_figure(family)
        )
        if fig is not None:
            figures.append(fig)
            md += ["", f"![{fig.stem}](figures/{fig.name})"]
    text = "\n".join(md) + "\n"
    buf = io.StringIO()
    csv_rows = [t for t, _, _ in table]
    writer = csv.DictWriter(buf, fieldnames=list(csv_rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(csv_rows)
    write_atomic(out / SUITE_LEARNING_MD, text)
    write_atomic(out / SUITE_LEARNING_CSV, buf.getvalue())
    return text, figures


def _learning_rows(
    rows: Sequence[dict[str, Any]], curves: dict[tuple[str, str], Any], family_of: dict[str, str]
) -> list[tuple[dict[str, Any], Any, Any]]:
    """One row per (family, algorithm) of :func:`build_suite_learning`: ``(CSV columns,
    validation success at the budget, steps to 90%)``, the last two as estimates
    (:class:`~auvbench.experiments.stats.Estimate`, ``learning.StepsEstimate``)."""
    from auvbench.experiments.stats import OVER_RUNS, Estimate

    table = []
    for r in rows:
        c = curves[r["task"], r["algo"]]
        steps = r["steps_to_90"]
        final = Estimate(float(c.iqm[-1]), float(c.low[-1]), float(c.high[-1]), OVER_RUNS)
        e = steps.estimate
        table.append((
            {"family": family_of[r["task"]], "task": r["task"], "algo": r["algo"],
             "n_seeds": r["n_seeds"], "budget": r["budget"],
             "validation_success": round(final.value, 6),
             "validation_success_low": "" if math.isnan(final.low) else round(final.low, 6),
             "validation_success_high": "" if math.isnan(final.high) else round(final.high, 6),
             **{f"steps_to_90{k}": int(v) if steps.reached(v) else ""
                for k, v in (("", e.value), ("_low", e.low), ("_high", e.high))},
             "seeds_at_90": steps.n_reached, "steps_trained": r["trained"],
             "seconds": "" if r["seconds"] is None else round(r["seconds"], 2)},
            final, steps,
        ))  # fmt: skip
    return table


def suite_agent_dir(task: str) -> str:
    """The folder under :data:`SUITE_MODELS` of the agents trained on a mixed task: the family
    of ``<Family>Family-mixed``, :data:`GENERALIST_DIR` for ``AllFamilies-mixed``.

    :raises SuiteError: not a suite agent's training task.
    """
    from auvbench.envs.splits import ALL_FAMILIES, MIXED_TASKS

    short = task.removeprefix("auvbench/").removesuffix("-v0")
    if short not in MIXED_TASKS:
        raise SuiteError(
            f"task: {task!r} is not a suite agent's task; known: {sorted(MIXED_TASKS)}"
        )
    return GENERALIST_DIR if short == ALL_FAMILIES else short.removesuffix("Family-mixed")


def export_suite_agents(
    runs_dir: str | Path, specs: Sequence[dict[str, Any]], models: str | Path = SUITE_MODELS
) -> list[Path]:
    """Export each finished run of the suite agents' sweep (``sweep.read_sweep`` of
    ``sweeps/suites.yaml``, trained in ``runs_dir``) to ``<models>/<family>/seed<k>/`` or
    ``<models>/all/seed<k>/`` (:func:`~auvbench.agents.export.export_agent`); unfinished runs
    are skipped. Returns the folders written."""
    from auvbench.agents.export import export_finished_runs

    return export_finished_runs(
        runs_dir, specs, lambda s: Path(models) / suite_agent_dir(s["task"]) / f"seed{s['seed']}"
    )


def suite_specs(
    suite: Suite, root: Path = CERTIFIED_DIR, models: Path = SUITE_MODELS
) -> list[dict[str, Any]]:
    """The job specs of a suite: every method on every cell's certified test scenes; each suite
    agent likewise, and on the level cells (:func:`is_level_cell`: every family and level, the
    centre regimes) also with its sonar blanked (the perception probe) and on ``train_scenes``
    train scenes of the cell's scene set (the generalisation gap; not at level ``ood``, which
    has no train split). The algorithm comparison's agents (:func:`suite_algorithm_agents`)
    play the test scenes of their family's cells only.

    Cells whose certification is incomplete are left out (one line on stderr names them; the
    tables list them), so a partial certification still gives tables of the certified cells.
    """
    from auvbench.agents.safe_io import MANIFEST_FILE, sha256_file
    from auvbench.experiments.jobs import job_spec

    specs = []
    for cell in certified_cells(suite, root, warn=True):
        played = cell_scenes(suite, cell, root)
        seeds = played.seeds
        if not seeds:
            continue
        env = {**cell.to_dict(), "split": "test", SCENES_KEY: played.digest()}
        for m in suite.methods:
            specs.append(job_spec(cell.name, m.planner, seeds, params=dict(m.params), env=env,
                                  label=m.label))  # fmt: skip
        probe = is_level_cell(cell)
        agents = suite_agents(models, cell.family)
        train = list(range(suite.train_scenes)) if probe and cell.level != OOD_LEVEL else []
        # the train scenes are not certified, but pinned too: a changed generator redoes them
        train_env = (
            {**env, "split": "train", SCENES_KEY: train_digest(cell, train)}
            if train and agents
            else None
        )
        for label, runs in agents.items():
            for seed, path in runs.items():
                params = {"model": str(path), "manifest_sha256": sha256_file(path / MANIFEST_FILE)}
                variants = [(cell.name, label, env, seeds)]
                if probe:
                    variants.append((cell.name, label + BLANKED_SUFFIX,
                                     {**env, "sensing": "blanked"}, seeds))  # fmt: skip
                if train_env is not None:
                    variants.append((f"{cell.name}-train", label, train_env, train))
                for task, lab, e, eps in variants:
                    specs.append(job_spec(task, "ppo", eps, seed=seed, params=params, env=e,
                                          label=lab))  # fmt: skip
        # the algorithm comparison's agents: the test scenes only (no probe or gap rows)
        for label, runs in suite_algorithm_agents(models, cell.family).items():
            for seed, path in runs.items():
                params = {"model": str(path), "manifest_sha256": sha256_file(path / MANIFEST_FILE)}
                specs.append(job_spec(cell.name, "ppo", seeds, seed=seed, params=params, env=env,
                                      label=label))  # fmt: skip
    return specs


def is_level_cell(cell: SuiteCell) -> bool:
    """Whether a cell is on the level axis: a family at a level in :data:`CENTRE_REGIME`, exact
    sensing, the paper's vehicle (where the blind probes and the generalisation gap are run)."""
    return cell.regime == CENTRE_REGIME and cell.sensing == "exact" and cell.vehicle == "paper"


def suite_jobs(
    specs: Sequence[dict[str, Any]], runs_dir: Path, command: Sequence[str] | None = None
) -> list[Job]:
    """The runner's jobs of the suite specs not yet complete in ``runs_dir``."""
    from auvbench.experiments.jobs import eval_jobs

    return eval_jobs(specs, runs_dir, command, evaluator=play_cell)


# --- Tables ---------------------------------------------------------------------------------------

#: The markers of the README's generated suites block.
SUITE_README_START = "<!-- suites:start -->"
SUITE_README_END = "<!-- suites:end -->"
#: A level "tests perception" from medium up when the blind goal-seeker solves at most this share.
PROBE_LIMIT = 0.5
#: The strong-current check: the reference differs from the still-water straight-line time by at
#: least this fraction.
STRONG_CURRENT_DIFFERENCE = 0.20


def _pct(est: Any, kind: str) -> str:
    """A success estimate as ``63% [41, 80]†`` (interval marks as in the other tables)."""
    from auvbench.experiments.tables import MARKS

    if math.isnan(est.value):
        return "-"
    text = f"{100 * est.value:.0f}%"
    if est.has_interval:
        text += f" [{100 * est.low:.0f}, {100 * est.high:.0f}]"
    return text + MARKS[kind]


def _num(est: Any, digits: int) -> str:
    if math.isnan(est.value):
        return "-"
    text = f"{est.value:.{digits}f}"
    return text + (f" [{est.low:.{digits}f}, {est.high:.{digits}f}]" if est.has_interval else "")


@dataclass
class SuiteResults:
    """What :func:`build_suite_results` wrote and measured."""

    markdown: str
    csv_text: str
    readme_block: str
    figure: Path | None
    stats: dict[tuple[str, str], dict[str, Any]]


def build_suite_results(
    suite: Suite,
    runs_dir: Path,
    specs: Sequence[dict[str, Any]],
    out: Path,
    root: Path = CERTIFIED_DIR,
    readme: Path | None = None,
    seed: int = 0,
    learning_md: str = "",
) -> SuiteResults:
    """Build ``suites.md``, ``suites.csv`` and ``figures/suites_profile.png`` in ``out`` from the
    run folders of ``specs`` (only those) and the certification files.

    :param readme: a README whose suites block (between :data:`SUITE_README_START` and
        :data:`SUITE_README_END`) is regenerated.
    :param seed: table seed of every bootstrap (same seed, same tables).
    :param learning_md: the sample-efficiency section of :func:`build_suite_learning`, added to
        ``suites.md`` and (without its figure links, with the figures' paths) to the README
        block.
    """
    from auvbench.experiments.jobs import job_dir
    from auvbench.experiments.tables import load_cells, run_scores, summarise

    cells = load_cells(Path(runs_dir), [job_dir(Path(runs_dir), s) for s in specs])
    present = certified_cells(suite, root)
    scenes = {c.name: cell_scenes(suite, c, root) for c in present}
    for (task, _), cell in cells.items():
        ref = scenes[task].reference_time if task in scenes else {}
        for e in cell.episodes:
            if e["success"] and e["seed"] in ref:
                e["time_ratio"] = e["travel_time"] / ref[e["seed"]]
    stats = {key: summarise(cell, seed) for key, cell in cells.items()}
    for key, cell in cells.items():
        stats[key]["run_scores"] = run_scores(cell)
    labels = [m.label for m in suite.methods]
    labels += [a + s for a in AGENT_LABELS for s in ("", BLANKED_SUFFIX)]
    known = set(labels)
    labels += sorted({k[1] for k in stats if k[1] not in known})  # the algorithm rows
    labels = [m for m in labels if any(k[1] == m for k in stats)]
    figure = _profile(suite, cells, labels, out, seed)
    md = _report(suite, stats, scenes, labels, figure)
    missing = [c.name for c in suite.cells if c.name not in scenes]
    if missing:
        md += (
            f"\nNot certified yet, so not in these tables ({len(missing)} cells): "
            + ", ".join(missing)
            + ".\n"
        )
    block = _readme_block(suite, stats, labels)
    if learning_md:
        md += "\n" + learning_md
        kept = [ln for ln in learning_md.strip().splitlines() if not ln.startswith("![")]
        block += "\n" + "\n".join(kept).strip().replace("### ", "#### ", 1) + "\n"
        block += f"\nFigures: `results/figures/{suite_learning_figure('<family>')}`.\n"
    csv_text = _csv(suite, stats, scenes, labels)
    write_atomic(Path(out) / "suites.md", md)
    write_atomic(Path(out) / "suites.csv", csv_text)
    if readme is not None and Path(readme).is_file():
        update_readme(Path(readme), block)
    return SuiteResults(md, csv_text, block, figure, stats)


def _ranked(suite: Suite, labels: Sequence[str]) -> list[str]:
    probes = {m.label for m in suite.methods if m.probe}
    return [m for m in labels if m not in probes and not m.endswith(BLANKED_SUFFIX)]


def _profile(suite: Suite, cells: dict, labels: Sequence[str], out: Path, seed: int) -> Path | None:
    """The performance profile of the ranked methods' success over every cell they ran."""
    from auvbench.experiments.profile_figure import plot_performance_profiles
    from auvbench.experiments.tables import run_scores

    names = [c.name for c in suite.cells]
    scores = {}
    for m in _ranked(suite, labels):
        cols = [run_scores(cells[(t, m)]) for t in names if (t, m) in cells]
        if cols:
            scores[m] = cols
    if not scores:
        return None
    path = Path(out) / "figures" / "suites_profile.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = plot_performance_profiles(
        scores, out=path, rng=np.random.default_rng(seed),
        title=f"Suite '{suite.name}': success over {len(names)} cells",
    )  # fmt: skip
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


def _pivot(
    stats: dict, labels: Sequence[str], columns: Sequence[tuple[str, SuiteCell]]
) -> list[str]:
    head = "| method | " + " | ".join(h for h, _ in columns) + " |"
    lines = [head, "|---|" + "---|" * len(columns)]
    for m in labels:
        if not any((c.name, m) in stats for _, c in columns):
            continue  # e.g. a blanked probe outside the level cells
        cols = []
        for _, c in columns:
            s = stats.get((c.name, m))
            cols.append("-" if s is None else _pct(s["success"], s["interval"]))
        lines.append(f"| {m} | " + " | ".join(cols) + " |")
    return lines


def _axis_tables(suite: Suite, stats: dict, labels: Sequence[str]) -> list[str]:
    """Success pivots: levels (:data:`CENTRE_REGIME`), current regimes (medium), sensing and
    vehicle."""
    by = {c.name: c for c in suite.cells}
    centre = [c for c in suite.cells if c.sensing == "exact" and c.vehicle == "paper"]
    levels = [(f"{c.family} {c.level}", c) for c in centre if c.regime == CENTRE_REGIME]
    regimes = [(f"{c.family} {c.regime}", c) for c in centre if c.level == CENTRE_LEVEL]
    other = [
        (f"{c.family} {c.sensing if c.sensing != 'exact' else c.vehicle}", c)
        for c in suite.cells
        if (c.sensing != "exact" or c.vehicle != "paper")
    ]
    md: list[str] = []
    for title, cols in (
        (f"Success by level (current regime {CENTRE_REGIME})", levels),
        (f"Success by current regime (level {CENTRE_LEVEL})", regimes),
        (f"Success by sensing and vehicle regime (level {CENTRE_LEVEL}, {CENTRE_REGIME})", other),
    ):
        if cols and all(c.name in by for _, c in cols):
            md += ["", f"### {title}", "", *_pivot(stats, labels, cols)]
    return md


def _aggregates(suite: Suite, stats: dict, labels: Sequence[str], seed: int = 0) -> list[str]:
    """IQM, mean and optimality gap of success over cells x runs for each ranked method."""
    from auvbench.experiments.stats import aggregate_estimates

    names = [c.name for c in suite.cells]
    lines = [
        "| method | cells | IQM | mean | optimality gap |",
        "|---|---|---|---|---|",
    ]
    for m in _ranked(suite, labels):
        cols = [stats[(t, m)]["run_scores"] for t in names if (t, m) in stats]
        if not cols:
            continue
        agg = aggregate_estimates(cols, np.random.default_rng(seed), n_resamples=2000)
        lines.append(
            f"| {m} | {len(cols)} | {_num(agg['iqm'], 2)} | {_num(agg['mean'], 2)} | "
            f"{_num(agg['optimality_gap'], 2)} |"
        )
    return lines


def _improvement(suite: Suite, stats: dict, labels: Sequence[str], seed: int = 0) -> list[str]:
    """Probability of improvement of each agent row over each other ranked method (success,
    run level, over the cells both ran; rliable's stratified independent bootstrap)."""
    from auvbench.experiments.stats import probability_of_improvement_runs

    names = [c.name for c in suite.cells]
    ranked = _ranked(suite, labels)
    agents = [m for m in ranked if m in AGENT_LABELS]
    lines = ["| method X | method Y | cells | P(X > Y) |", "|---|---|---|---|"]
    for x in agents:
        for y in ranked:
            if y == x:
                continue
            both = [t for t in names if (t, x) in stats and (t, y) in stats]
            if not both:
                continue
            est = probability_of_improvement_runs(
                [stats[(t, x)]["run_scores"] for t in both],
                [stats[(t, y)]["run_scores"] for t in both],
                np.random.default_rng(seed),
                n_resamples=2000,
            )
            lines.append(f"| {x} | {y} | {len(both)} | {_num(est, 2)} |")
    return lines if len(lines) > 2 else []


def _calibration(suite: Suite, stats: dict, labels: Sequence[str]) -> list[str]:
    """Success per method per level (mean over families) and the blind probe's verdicts."""
    levels = [lv for lv in (*LEVELS, OOD_LEVEL)]
    centre = {
        (c.family, c.level): c.name
        for c in suite.cells
        if c.regime == CENTRE_REGIME and c.sensing == "exact" and c.vehicle == "paper"
    }
    lines = ["| method | " + " | ".join(levels) + " |", "|---|" + "---|" * len(levels)]
    for m in labels:
        cols = []
        for lv in levels:
            vals = [stats[(n, m)]["success"].value for (f, level), n in centre.items()
                    if level == lv and (n, m) in stats]  # fmt: skip
            cols.append(f"{100 * np.mean(vals):.0f}%" if vals else "-")
        lines.append(f"| {m} | " + " | ".join(cols) + " |")
    probes = [m.label for m in suite.methods if m.probe]
    verdicts = []
    for p in probes:
        for (f, lv), n in centre.items():
            if lv == "easy" or (n, p) not in stats:
                continue
            v = stats[(n, p)]["success"].value
            verdict = "tests perception" if v <= PROBE_LIMIT else "does NOT test perception"
            verdicts.append(f"{f} {lv}: {100 * v:.0f}% ({verdict})")
    text = ["", *lines]
    if verdicts:
        text += [
            "",
            f"Blind probe ({', '.join(probes)}) from medium up, at {CENTRE_REGIME} (a level tests "
            f"perception when the probe solves at most {100 * PROBE_LIMIT:.0f}% of its scenes): "
            + "; ".join(verdicts)
            + ".",
        ]
    return text


def _strong_current(suite: Suite, stats: dict, scenes: dict) -> list[str]:
    """Per current regime (level medium, exact sensing, paper vehicle): how far the reference is
    from the still-water straight-line time, and MPF-VS against MPF without velocity synthesis."""
    lines = [
        "| cell | scenes | median abs(ref / straight - 1) | scenes >= 20% | mpf-vs success | "
        "mpf-no-vs success | mpf-vs time / ref | mpf-no-vs time / ref |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in suite.cells:
        if c.level != CENTRE_LEVEL or c.sensing != "exact" or c.vehicle != "paper":
            continue
        if c.name not in scenes:
            continue
        sc = scenes[c.name]
        d = np.array([abs(sc.reference_time[s] / sc.straight_time[s] - 1.0) for s in sc.seeds])
        if not len(d):
            continue
        row = [c.name, str(len(d)), f"{100 * np.median(d):.0f}%",
               f"{100 * np.mean(d >= STRONG_CURRENT_DIFFERENCE):.0f}%"]  # fmt: skip
        for m in ("mpf-vs", "mpf-no-vs"):
            s = stats.get((c.name, m))
            row.append("-" if s is None else _pct(s["success"], s["interval"]))
        for m in ("mpf-vs", "mpf-no-vs"):
            s = stats.get((c.name, m))
            row.append("-" if s is None else _num(s["time_ratio"], 3))
        lines.append("| " + " | ".join(row) + " |")
    return lines


def _gap(suite: Suite, stats: dict) -> list[str]:
    """Train-vs-test success of the agent rows (train success minus test success)."""
    lines = ["| method | cell | train success | test success | gap |", "|---|---|---|---|---|"]
    for c in suite.cells:
        for m in AGENT_LABELS:
            tr, te = stats.get((f"{c.name}-train", m)), stats.get((c.name, m))
            if tr is None or te is None:
                continue
            gap = tr["success"].value - te["success"].value
            lines.append(
                f"| {m} | {c.name} | {_pct(tr['success'], tr['interval'])} | "
                f"{_pct(te['success'], te['interval'])} | {100 * gap:+.0f} points |"
            )
    return lines if len(lines) > 2 else []


def _long_table(suite: Suite, stats: dict, scenes: dict, labels: Sequence[str]) -> list[str]:
    from auvbench.experiments.tables import KIND_LABELS

    head = ["cell", "method", "n_runs", "scenes (dropped)", "interval", "success", "collision",
            "time / ref", "min clear (m)"]  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in suite.cells:
        for m in labels:
            s = stats.get((c.name, m))
            if s is None:
                continue
            sc = scenes[c.name]
            lines.append(
                f"| {c.name} | {m} | {s['n_seeds']} | {len(sc.seeds)} ({len(sc.dropped)}) | "
                f"{KIND_LABELS[s['interval']]} | {_pct(s['success'], s['interval'])} | "
                f"{100 * s['collision']:.0f}% | {_num(s['time_ratio'], 3)} | "
                f"{_num(s['min_clearance'], 2)} |"
            )
    return lines


def _legend(suite: Suite, scenes: dict) -> str:
    kept = sum(len(s.seeds) for s in scenes.values())
    dropped = sum(len(s.dropped) for s in scenes.values())
    return (
        f"Suite `{suite.name}`: {len(suite.cells)} cells (family x level x current regime x "
        f"sensing x vehicle), the first {suite.test_scenes} test scenes of each, of which "
        f"{kept} are certified by the time-optimal reference and played; {dropped} uncertified "
        "(the reference found no path) are dropped. Success is the mean of the runs' success "
        "rates; a scripted planner is one run, so its interval (†) is a Wilson interval over its "
        "scenes (scene sampling only); agents' [a, b] are 95% bootstrap intervals over training "
        "seeds. time / ref: IQM over successful episodes of travel time / the reference time of "
        "the same scene; min clear: IQM of the smallest clearance over all episodes."
    )


def _report(
    suite: Suite, stats: dict, scenes: dict, labels: Sequence[str], figure: Path | None
) -> str:
    md = ["# Benchmark suites", "", _legend(suite, scenes)]
    md += _axis_tables(suite, stats, labels)
    md += ["", "### Aggregates over all cells (success)", "", *_aggregates(suite, stats, labels)]
    improvement = _improvement(suite, stats, labels)
    if improvement:
        md += ["", "### Probability of improvement (success, run level)", "",
               "P(X > Y): the probability that a run of X scores higher than a run of Y on a "
               "cell (ties count half), averaged over the cells both ran; [a, b] a 95% "
               "bootstrap over the runs of each, within each cell.", "", *improvement]  # fmt: skip
    md += ["", f"### Calibration of the levels (success at {CENTRE_REGIME}, mean of the families)"]
    md += _calibration(suite, stats, labels)
    md += ["", "### Strong currents: reference vs still-water straight line, MPF-VS vs MPF-no-VS"]
    md += ["", *_strong_current(suite, stats, scenes)]
    gap = _gap(suite, stats)
    if gap:
        md += ["", "### Generalisation gap of the agents (train scenes vs test scenes)", "", *gap]
    else:
        md += ["", f"No suite agents under `{SUITE_MODELS}/` yet: no PPO, blanked-sonar or "
               "generalisation-gap rows."]  # fmt: skip
    if figure is not None:
        md += ["", f"![suites_profile](figures/{figure.name})"]
    md += ["", "### Every cell", "", *_long_table(suite, stats, scenes, labels)]
    return "\n".join(md) + "\n"


def _readme_block(suite: Suite, stats: dict, labels: Sequence[str]) -> str:
    md = [f"#### Suite `{suite.name}`: success by level ({CENTRE_REGIME}), aggregates"]
    centre = [c for c in suite.cells if c.sensing == "exact" and c.vehicle == "paper"]
    levels = [(f"{c.family} {c.level}", c) for c in centre if c.regime == CENTRE_REGIME]
    md += ["", *_pivot(stats, labels, levels)]
    md += ["", *_aggregates(suite, stats, labels)]
    md += _calibration(suite, stats, labels)[-1:]
    return "\n".join(md).strip() + "\n"


def _csv(suite: Suite, stats: dict, scenes: dict, labels: Sequence[str]) -> str:
    rows = []
    for c in suite.cells:
        for task in (c.name, f"{c.name}-train"):
            for m in labels:
                s = stats.get((task, m))
                if s is None:
                    continue
                row = {"suite": suite.name, "cell": c.name, **c.to_dict()}
                row["split"] = "train" if task.endswith("-train") else "test"
                row["dropped"] = len(scenes[c.name].dropped)
                row.update(method=m, n_runs=s["n_seeds"], n_episodes=s["n_episodes"],
                           interval=s["interval"], collision=round(s["collision"], 6))  # fmt: skip
                for key in ("success", "time_ratio", "min_clearance"):
                    est = s[key]
                    for part in ("value", "low", "high"):
                        v = getattr(est, part)
                        row[f"{key}_{part}"] = "" if math.isnan(v) else round(v, 6)
                rows.append(row)
    buf = io.StringIO()
    if rows:
        writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    return buf.getvalue()


def update_readme(readme: Path, block: str) -> None:
    """Replace the README's suites block (left alone if the markers are missing)."""
    write_block(readme, SUITE_README_START, SUITE_README_END, block)
