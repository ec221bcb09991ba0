"""A benchmark suite as data: its cells, methods and scene counts, and the default suite."""

from __future__ import annotations

import csv
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from auvbench.envs.current_regimes import REGIMES
from auvbench.envs.families import FAMILIES, LEVELS, OOD_LEVEL
from auvbench.envs.regimes import SENSING_REGIMES, VEHICLE_REGIMES, with_regimes
from auvbench.envs.splits import (
    MIXED_REGIME,
    SPLIT_SIZES,
    family_task,
    split_seeds,
)
from auvbench.envs.tasks import Task

#: Folder of the committed certification data (one CSV per family, level and regime).
CERTIFIED_DIR = Path("suites") / "certified"
#: Folder of the suite agents: ``<family>/seed<k>/`` and the generalist's ``all/seed<k>/``.
SUITE_MODELS = Path("models") / "suites"
#: The generalist's folder name under :data:`SUITE_MODELS`.
GENERALIST_DIR = "all"
#: Folder under a family's agents of the algorithm comparison's suite agents:
#: ``<family>/algorithms/<algo>/seed<k>/`` (``sweeps/suites-algorithms.yaml``).
ALGORITHMS_SUBDIR = "algorithms"
#: The centre of the axes: level, current regime.
CENTRE_LEVEL = "medium"
CENTRE_REGIME = "paper-jet"


class SuiteError(ValueError):
    """An invalid suite definition or certification file (names the field or the file)."""


def read_checked_csv(
    path: Path, columns: tuple[str, ...], parse: Callable[[dict[str, Any]], dict[str, Any]]
) -> list[tuple[int, dict[str, Any]]]:
    """The rows of a committed CSV file (a certification or a blind-detour file), each parsed by
    ``parse`` and paired with its line number; none if the file does not exist.

    :raises SuiteError: columns other than ``columns``, or a row that ``parse`` refuses with a
        ``TypeError`` or ``ValueError`` (names the file and the line).
    """
    path = Path(path)
    if not path.is_file():
        return []
    out = []
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        if tuple(reader.fieldnames or ()) != columns:
            raise SuiteError(f"{path}: unexpected columns {reader.fieldnames}")
        for line, raw in enumerate(reader, start=2):
            try:
                out.append((line, parse(raw)))
            except (TypeError, ValueError) as exc:
                raise SuiteError(f"{path}:{line}: {exc}") from None
    return out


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
    """A probe row (the goal-seeker, the blind detour), not a method to rank."""

    @property
    def senses(self) -> bool:
        """Whether the row reads the sonar (``obstacles="sonar"``): a map-mode planner or a blind
        probe has the same input in every sensing regime, so its episodes there are its centre
        cell's (the tables show ``= centre`` and count them once)."""
        return dict(self.params).get("obstacles") == "sonar"


#: The scripted rows of the default suite.
SCRIPTED_METHODS = (
    SuiteMethod("apf", "apf"),
    SuiteMethod("apf-vs", "apf-vs"),
    SuiteMethod("mpf-vs", "mpf-vs"),
    SuiteMethod("mpf-vs-sonar", "mpf-vs", (("obstacles", "sonar"),)),
    SuiteMethod("mpf-no-vs", "mpf-no-vs"),
    SuiteMethod("mpf-paper-b", "mpf-paper-b"),
    # the approach guard's ablation (not in the paper; docs/paper-notes.md), with and without
    # velocity synthesis: why MPF-no-VS matches MPF-VS in current
    SuiteMethod("mpf-vs-no-guard", "mpf-vs", (("approach_guard", False),)),
    SuiteMethod("mpf-no-vs-no-guard", "mpf-no-vs", (("approach_guard", False),)),
    SuiteMethod("goal-seeker", "goal-seeker", probe=True),
    # the best fixed obstacle-blind route, chosen per cell on its train scenes (its offset and
    # angle come from suites/blind_detours.csv: auvbench.experiments.suites.blind)
    SuiteMethod("blind-detour", "blind-detour", probe=True),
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
    test_scenes: int = 50
    """Test scenes per cell (the first of the split, the whole of it by default; uncertified
    ones are dropped)."""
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
        out = {"test": split_seeds(family, level, "test")[: self.test_scenes]}
        if level != OOD_LEVEL and regime == MIXED_REGIME and self.validation_scenes:
            val = split_seeds(family, level, "validation")
            out["validation"] = val[: self.validation_scenes]
        return out


def axis_cells(
    families: Sequence[str] = FAMILIES,
    levels: Sequence[str] = (*LEVELS, OOD_LEVEL),
    regimes: Sequence[str] = ("still", "jet-0.3", "jet-0.7", "jet-1.1", "gyre", "tail-jet"),
    sensing: Sequence[str] = ("noisy", "degraded"),
    vehicles: Sequence[str] = ("rate-0.5", "rate-2"),
    crossed: Sequence[tuple[str, str]] = (("hard", "noisy"),),
    crossed_currents: Sequence[tuple[str, str]] = (("hard", "tail-jet"), ("hard", "still")),
) -> tuple[SuiteCell, ...]:
    """The cells of the four axes through each family's centre cell (module docstring), then
    the ``crossed`` cells: ``(level, sensing)`` off the axes, in :data:`CENTRE_REGIME` (the
    hard level under the noisy sonar: does a method's hard-level score survive its sensing?),
    and the ``crossed_currents`` cells: ``(level, regime)`` off the axes (the hard level where
    the current helps, and in still water, which its reference time is paired with)."""
    cells: list[SuiteCell] = []
    for fam in families:
        cells += [SuiteCell(fam, lv, CENTRE_REGIME) for lv in levels]
        cells += [SuiteCell(fam, CENTRE_LEVEL, r) for r in regimes if r != CENTRE_REGIME]
        cells += [SuiteCell(fam, CENTRE_LEVEL, CENTRE_REGIME, sensing=s) for s in sensing]
        cells += [SuiteCell(fam, CENTRE_LEVEL, CENTRE_REGIME, vehicle=v) for v in vehicles]
        cells += [SuiteCell(fam, lv, CENTRE_REGIME, sensing=s) for lv, s in crossed]
        cells += [SuiteCell(fam, lv, r) for lv, r in crossed_currents]
    return tuple(cells)


def default_suite(quick: bool = False) -> Suite:
    """The suite of ``auvbench reproduce``: the four axes and the crossed cells of every family
    (51 cells), all 50 test scenes of each; ``quick``: the same cells on their first 3 test
    scenes."""
    if quick:
        return Suite("quick", axis_cells(), test_scenes=3, validation_scenes=0, train_scenes=3)
    return Suite("full", axis_cells())
