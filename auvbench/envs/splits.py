"""Splits of the task families and the family tasks (registered Gymnasium ids).

A scene is identified by its hash (:func:`scene_hash`: SHA-256 of its canonical JSON, which
holds start, goal, initial attitude, obstacles and the current with its parameters and phase),
not by its seed. Per family, level and current regime:

| split | scene seeds | size |
|---|---|---|
| ``train`` | ``[0, TRAIN_SCENE_LIMIT)`` less held-out hashes (validation, test) | unbounded |
| ``validation`` | ``VALIDATION_SCENE_BASE + k`` | :data:`SPLIT_SIZES` |
| ``test`` | ``TEST_SCENE_BASE + k`` | :data:`SPLIT_SIZES` |

The out-of-distribution test split is the ``test`` split of level ``ood``
(:data:`~auvbench.envs.families.OOD_LEVEL`), whose parameters lie outside every training
level's ranges (larger cups at wider mouth angles, tighter goal clearance, denser clutter);
level ``ood`` has no train or validation split. Validation and test scenes are disjoint from
each other by hash (checked when the split is built) and from training by construction (a
training draw that hashes to a held-out scene is skipped).

Family tasks are named ``<Family>Family-<level>`` (Gymnasium id
``auvbench/<Family>Family-<level>-v0``, e.g. ``auvbench/UTrapFamily-hard-v0``), with the
current regime and the split as task fields: ``gymnasium.make("auvbench/UTrapFamily-hard-v0",
regime="jet-0.7", split="test")``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import json
import os
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from auvbench.envs.current import MeanderingJet
from auvbench.envs.current_regimes import AREA_HIGH, AREA_LOW, REGIMES, CurrentRegime, regime
from auvbench.envs.exact import quantize
from auvbench.envs.families import (
    FAMILIES,
    LEVELS,
    OOD_LEVEL,
    FamilyParams,
    family_params,
    generate_scene,
)
from auvbench.envs.tasks import EXTRA_TASKS, Scene, Task

#: Split names.
SPLITS: tuple[str, ...] = ("train", "validation", "test")
#: Training scene seeds are drawn below this bound.
TRAIN_SCENE_LIMIT = 1_000_000
#: First scene seed of the test splits (the repository's evaluation seeds start here too).
TEST_SCENE_BASE = 1_000_000
#: First scene seed of the validation splits.
VALIDATION_SCENE_BASE = 2_000_000
#: Scenes in each held-out split.
SPLIT_SIZES: dict[str, int] = {"validation": 50, "test": 50}
#: Margin of the domain box round the area, m (obstacles stay inside the box).
DOMAIN_MARGIN = 10.0
#: Domain box of every family task, m.
DOMAIN_LOW: tuple[float, float, float] = tuple(v - DOMAIN_MARGIN for v in AREA_LOW)
DOMAIN_HIGH: tuple[float, float, float] = tuple(v + DOMAIN_MARGIN for v in AREA_HIGH)


def _canonical(value: Any) -> Any:
    """Plain JSON data of a scene's parts: dataclasses as ``{"type": ..., fields}``, tuples as
    lists, floats on the hash grid (:func:`~auvbench.envs.exact.quantize`: integer counts of
    :data:`~auvbench.envs.exact.HASH_QUANTUM`), so that the last bits a host's libm or BLAS
    rounds its own way do not change the hash."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        out = {"type": type(value).__name__}
        for f in dataclasses.fields(value):
            out[f.name] = _canonical(getattr(value, f.name))
        return out
    if isinstance(value, tuple | list | np.ndarray):
        return [_canonical(v) for v in value]
    if isinstance(value, bool | int | str) or value is None:
        return value
    return quantize(value)


def scene_json(scene: Scene) -> str:
    """The canonical JSON of a scene (sorted keys, no spaces): start, goal, theta0, psi0,
    obstacles (type and fields) and current (type, parameters and phase), every float as its
    count of :data:`~auvbench.envs.exact.HASH_QUANTUM` (1e-7 m or rad)."""
    return json.dumps(_canonical(scene), sort_keys=True, separators=(",", ":"), allow_nan=False)


def scene_hash(scene: Scene) -> str:
    """SHA-256 (hex) of :func:`scene_json`: scenes equal on the hash grid, and only they, share
    it (the same on every CPU: :mod:`auvbench.envs.exact`)."""
    return hashlib.sha256(scene_json(scene).encode()).hexdigest()


#: Environment variable set while a training run (or any tuning) runs: its value names what
#: runs. A family task that would then play a test-split scene raises :class:`SplitGuardError`.
#: An environment variable, so the envs of a ``SubprocVecEnv`` inherit it.
TEST_GUARD = "AUVBENCH_NO_TEST_SCENES"


class SplitGuardError(RuntimeError):
    """A test-split scene drawn inside :func:`no_test_scenes` (training, calibration or
    checkpoint choice): test scenes are for the final evaluation only."""


@contextlib.contextmanager
def no_test_scenes(what: str) -> Iterator[None]:
    """While the block runs, a reset of a family task on its ``test`` split raises
    :class:`SplitGuardError` (in this process and in the processes it starts): the guard that
    training, level calibration and checkpoint selection never see a test scene.

    :param what: what runs (named in the error), e.g. ``"training"``.
    """
    before = os.environ.get(TEST_GUARD)
    os.environ[TEST_GUARD] = what
    try:
        yield
    finally:
        if before is None:
            os.environ.pop(TEST_GUARD, None)
        else:
            os.environ[TEST_GUARD] = before


def check_test_guard(name: str, split: str) -> None:
    """Refuse to hand a test-split scene to an episode inside :func:`no_test_scenes`.

    :raises SplitGuardError: naming the task and what runs.
    """
    what = os.environ.get(TEST_GUARD)
    if split == "test" and what:
        raise SplitGuardError(
            f"{name}: a test-split scene was drawn during {what}; test scenes are never trained "
            "on, tuned on or used to choose a checkpoint (use split='validation')"
        )


def _check_split(level: str, split: str) -> None:
    if split not in SPLITS:
        raise ValueError(f"split: unknown split {split!r}; known: {list(SPLITS)}")
    if level == OOD_LEVEL and split != "test":
        raise ValueError(f"split: level {OOD_LEVEL!r} has only the 'test' split, got {split!r}")


def split_seeds(family: str, level: str, split: str) -> tuple[int, ...]:
    """Scene seeds of a held-out split (``validation``, ``test``), in order; ``train`` gives
    ``range(TRAIN_SCENE_LIMIT)`` (of which :func:`train_scene` skips held-out hashes).

    :raises ValueError: an unknown family, level or split, or a split level ``ood`` lacks.
    """
    family_params(family, level)
    _check_split(level, split)
    if split == "train":
        return tuple(range(TRAIN_SCENE_LIMIT))
    base = TEST_SCENE_BASE if split == "test" else VALIDATION_SCENE_BASE
    return tuple(range(base, base + SPLIT_SIZES[split]))


def make_scene(family: str, level: str, current: str, scene_seed: int) -> Scene:
    """The scene of ``scene_seed`` (any seed) of a family and level in a current regime.

    Cached per process (the last :data:`SCENE_CACHE` scenes; a scene and its packed arrays are
    immutable): a suite plays each cell's scenes with every method, agent and probe, and a
    Clutter hard scene takes 0.1-0.7 s to draw. The key holds the level's parameters and the
    regime themselves, so changed parameters draw anew.
    """
    return _scene(family, level, family_params(family, level), regime(current), int(scene_seed))


#: Scenes :func:`make_scene` keeps per process.
SCENE_CACHE = 2048


@functools.lru_cache(maxsize=SCENE_CACHE)
def _scene(
    family: str, level: str, params: FamilyParams, current: CurrentRegime, scene_seed: int
) -> Scene:
    """:func:`make_scene` of the level's ``params`` (part of the cache key only: the generator
    looks them up itself)."""
    return generate_scene(family, level, current, scene_seed, (DOMAIN_LOW, DOMAIN_HIGH))


@functools.lru_cache(maxsize=64)
def split_scenes(family: str, level: str, current: str, split: str) -> tuple[Scene, ...]:
    """The scenes of a held-out split, in the order of :func:`split_seeds` (cached).

    :raises ValueError: ``split`` is ``train`` (unbounded), or as :func:`split_seeds`.
    :raises RuntimeError: two held-out scenes share a hash.
    """
    if split == "train":
        raise ValueError("split: the train split is unbounded; draw scenes with train_scene")
    return tuple(make_scene(family, level, current, s) for s in split_seeds(family, level, split))


@functools.lru_cache(maxsize=64)
def held_out_hashes(family: str, level: str, current: str) -> frozenset[str]:
    """Hashes of the validation and test scenes of a family, level and regime.

    :raises RuntimeError: a hash occurs twice (a validation scene equal to a test scene).
    """
    hashes: list[str] = []
    for split in SPLITS[1:]:
        if level == OOD_LEVEL and split != "test":
            continue
        hashes += [scene_hash(s) for s in split_scenes(family, level, current, split)]
    if len(set(hashes)) != len(hashes):
        raise RuntimeError(f"{family}/{level}/{current}: held-out scenes share a hash")
    return frozenset(hashes)


def train_scene(family: str, level: str, current: str, scene_seed: int) -> Scene | None:
    """The training scene of ``scene_seed``, or ``None`` when its hash is a held-out scene's
    (dropped from training)."""
    scene = make_scene(family, level, current, scene_seed)
    return None if scene_hash(scene) in held_out_hashes(family, level, current) else scene


def area_diagonal() -> float:
    """The diagonal of the families' area, m: the longest start-goal distance of any scene."""
    return float(np.linalg.norm(np.subtract(AREA_HIGH, AREA_LOW)))


def _set_regime_current(task: Task, name: str) -> None:
    """Set a family task's ``current`` to its regime's field (in ``__post_init__``); a current
    passed directly, other than a regime's field (what ``replace`` carries over), is refused.

    :raises ValueError: a direct current, or an unknown regime (naming the field).
    """
    field = regime(task.regime).field if isinstance(task.regime, str) else None
    if field is None:
        return
    if task.current != MeanderingJet() and task.current != field:
        if not any(task.current == r.field for r in REGIMES.values()):
            raise ValueError(
                f"{name}.current: a family task's current is set by its regime "
                f"({sorted(REGIMES)}), not directly"
            )
    object.__setattr__(task, "current", field)


@dataclass(frozen=True)
class FamilyTask(Task):
    """A task family at one level, in one current regime, drawing the scenes of one split.

    Each reset draws a scene of the split from the env's generator: a training scene seed
    uniformly in ``[0, TRAIN_SCENE_LIMIT)`` (skipping held-out hashes), or a held-out scene
    uniformly among the split's; ``scene_seed`` fixes the scene instead. ``start``, ``goal``,
    ``obstacles``, the jitters and ``randomize`` of :class:`Task` are not used; ``current``
    follows ``regime`` (passing another field raises). Scripted planners use their default
    gains on family tasks (their per-task gains are keyed by the paper tasks' names).
    """

    name: str = "GNRONFamily-easy"
    domain_low: tuple[float, float, float] = DOMAIN_LOW
    domain_high: tuple[float, float, float] = DOMAIN_HIGH
    family: str = "GNRON"
    """Task family: ``GNRON``, ``UTrap`` or ``Clutter``."""
    level: str = "easy"
    """Level: ``easy``, ``medium``, ``hard`` or ``ood`` (test split only)."""
    regime: str = "paper-jet"
    """Current regime (:data:`~auvbench.envs.current_regimes.REGIMES`)."""
    split: str = "train"
    """Split whose scenes the resets draw: ``train``, ``validation`` or ``test``."""
    scene_seed: int | None = None
    """If set, every reset builds this scene seed's scene (it must belong to the split)."""

    def __post_init__(self) -> None:
        n = self.name if isinstance(self.name, str) else "FamilyTask"
        _set_regime_current(self, n)
        super().__post_init__()
        family_params(self.family, self.level)
        _check_split(self.level, self.split)
        if self.scene_seed is not None:
            seeds = split_seeds(self.family, self.level, self.split)
            if not seeds[0] <= self.scene_seed <= seeds[-1]:
                raise ValueError(
                    f"{n}.scene_seed: {self.scene_seed!r} is not a {self.split} scene seed "
                    f"({seeds[0]}..{seeds[-1]})"
                )

    def longest_straight_line(self) -> float:
        """The longest start-goal distance of a scene: the diagonal of the area, m."""
        return area_diagonal()

    def sample(self, rng: np.random.Generator) -> Scene:
        """A scene of the split, drawn from ``rng`` (or the scene of ``scene_seed``).

        :param rng: the env's generator (``env.np_random``).
        """
        check_test_guard(self.name, self.split)
        args = (self.family, self.level, self.regime)
        if self.scene_seed is None:
            return draw_scene(*args, self.split, rng)
        if self.split == "train":
            scene = train_scene(*args, self.scene_seed)
            if scene is None:
                raise ValueError(f"{self.name}.scene_seed: a held-out scene's hash")
            return scene
        return make_scene(*args, self.scene_seed)


def draw_scene(
    family: str, level: str, current: str, split: str, rng: np.random.Generator
) -> Scene:
    """A scene of a split drawn from ``rng``: a training scene seed uniformly in
    ``[0, TRAIN_SCENE_LIMIT)`` (skipping held-out hashes), or a held-out scene uniformly among
    the split's."""
    if split == "train":
        while True:  # a held-out hash is all but impossible, so this ends at once
            scene = train_scene(family, level, current, int(rng.integers(TRAIN_SCENE_LIMIT)))
            if scene is not None:
                return scene
    scenes = split_scenes(family, level, current, split)
    return scenes[int(rng.integers(len(scenes)))]


#: The current regime the suite agents train in (the centre of the suites' axes): a native
#: vector env steps one current field for all its envs, so one regime, not a mix; the other
#: regimes are conditions the agents never trained in.
MIXED_REGIME = "paper-jet"


@dataclass(frozen=True)
class MixedFamilyTask(Task):
    """The scenes of one or more families with every level mixed (what the suite agents train
    on): each reset draws a family and a level uniformly, then a scene of the split in
    ``regime`` (:func:`draw_scene`). ``split="validation"`` or ``"test"`` draws held-out
    scenes the same way (the agents' checkpoint choice and learning curve). Fields as in
    :class:`FamilyTask`.
    """

    name: str = "GNRONFamily-mixed"
    domain_low: tuple[float, float, float] = DOMAIN_LOW
    domain_high: tuple[float, float, float] = DOMAIN_HIGH
    families: tuple[str, ...] = ("GNRON",)
    """Task families mixed."""
    levels: tuple[str, ...] = LEVELS
    """Levels mixed (``ood`` has test scenes only, so it is never one)."""
    regime: str = MIXED_REGIME
    """Current regime (:data:`~auvbench.envs.current_regimes.REGIMES`)."""
    split: str = "train"
    """Split whose scenes the resets draw: ``train``, ``validation`` or ``test``."""

    def __post_init__(self) -> None:
        n = self.name if isinstance(self.name, str) else "MixedFamilyTask"
        for name in ("families", "levels"):
            value = getattr(self, name)
            if not isinstance(value, tuple | list) or not value:
                raise ValueError(f"{n}.{name}: expected a non-empty tuple, got {value!r}")
            object.__setattr__(self, name, tuple(value))
        if OOD_LEVEL in self.levels:
            raise ValueError(f"{n}.levels: {OOD_LEVEL!r} has test scenes only")
        for fam in self.families:
            for lv in self.levels:
                family_params(fam, lv)
        if self.split not in SPLITS:
            raise ValueError(f"{n}.split: unknown split {self.split!r}; known: {list(SPLITS)}")
        _set_regime_current(self, n)
        super().__post_init__()

    def longest_straight_line(self) -> float:
        """The longest start-goal distance of a scene: the diagonal of the area, m."""
        return area_diagonal()

    def sample(self, rng: np.random.Generator) -> Scene:
        """A scene of the split: family, level, then the scene, each drawn from ``rng``."""
        check_test_guard(self.name, self.split)
        family = self.families[int(rng.integers(len(self.families)))]
        level = self.levels[int(rng.integers(len(self.levels)))]
        return draw_scene(family, level, self.regime, self.split, rng)


def family_name(family: str, level: str) -> str:
    """Task name of a family at a level, e.g. ``UTrapFamily-hard``."""
    return f"{family}Family-{level}"


def family_task(
    family: str,
    level: str,
    regime: str = "paper-jet",
    split: str | None = None,
    **overrides: Any,
) -> FamilyTask:
    """The task of ``family`` at ``level`` in a current regime, drawing scenes of ``split``.

    :param family: ``GNRON``, ``UTrap`` or ``Clutter``.
    :param level: ``easy``, ``medium``, ``hard`` or ``ood``.
    :param regime: a current regime name.
    :param split: ``train``, ``validation`` or ``test`` (default: ``train``; ``test`` for
        level ``ood``).
    :param overrides: other task fields.
    :raises ValueError: an unknown family, level, regime or split, naming it.
    """
    name = family_name(family, level) if isinstance(family, str) and isinstance(level, str) else ""
    if split is None:
        split = "test" if level == OOD_LEVEL else "train"
    return FamilyTask(
        name=name, family=family, level=level, regime=regime, split=split, **overrides
    )


#: Family task factories by name (``<Family>Family-<level>``), each registered as a Gymnasium
#: id ``auvbench/<name>-v0`` and known to :func:`auvbench.envs.tasks.make_task`.
FAMILY_TASKS = {
    family_name(f, lv): functools.partial(family_task, f, lv)
    for f in FAMILIES
    for lv in (*LEVELS, OOD_LEVEL)
}
EXTRA_TASKS.update(FAMILY_TASKS)

#: Name of the task that mixes every family (the suite generalist's).
ALL_FAMILIES = "AllFamilies-mixed"
#: The suite agents' training tasks by name: ``<Family>Family-mixed`` (one family, every level)
#: and ``AllFamilies-mixed`` (every family and level), registered like the family tasks.
MIXED_TASKS = {
    **{
        f"{f}Family-mixed": functools.partial(
            MixedFamilyTask, name=f"{f}Family-mixed", families=(f,)
        )
        for f in FAMILIES
    },
    ALL_FAMILIES: functools.partial(MixedFamilyTask, name=ALL_FAMILIES, families=FAMILIES),
}
EXTRA_TASKS.update(MIXED_TASKS)
