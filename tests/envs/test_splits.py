"""Splits of the task families (disjoint by scene hash), the family tasks and their ids."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import auvbench  # noqa: F401
from auvbench import make_planner
from auvbench.envs.current import MeanderingJet, UniformCurrent
from auvbench.envs.current_regimes import REGIMES
from auvbench.envs.families import FAMILIES, LEVELS, OOD_LEVEL
from auvbench.envs.obstacles import Sphere
from auvbench.envs.rollout import rollout
from auvbench.envs.splits import (
    FAMILY_TASKS,
    MIXED_REGIME,
    MIXED_TASKS,
    SPLIT_SIZES,
    FamilyTask,
    MixedFamilyTask,
    family_task,
    held_out_hashes,
    scene_hash,
    scene_json,
    split_scenes,
    split_seeds,
    train_scene,
)
from auvbench.envs.tasks import Scene, make_task


def test_scene_hash_sees_every_part_of_a_scene() -> None:
    base = Scene((0, 0, 0), (10, 0, 0), 0.0, 0.0, (Sphere((5, 3, 0), 1.0),), MeanderingJet())
    h = scene_hash(base)
    assert h == scene_hash(dataclasses.replace(base))  # equal scenes, equal hashes
    assert len(h) == 64 and int(h, 16) >= 0
    variants = [  # every part counts down to the hash grid (HASH_QUANTUM = 1e-7)
        dataclasses.replace(base, start=(0, 0, 2e-7)),
        dataclasses.replace(base, goal=(10, 0, 0.5)),
        dataclasses.replace(base, psi0=0.1),
        dataclasses.replace(base, obstacles=(Sphere((5, 3, 0), 1.0 + 2e-7),)),
        dataclasses.replace(base, obstacles=(Sphere((5, 3, 0), 1.0, influence=4.0),)),
        dataclasses.replace(base, current=MeanderingJet(phase=0.3)),
        dataclasses.replace(base, current=UniformCurrent((0.0, 0.0, 0.0))),
    ]
    assert len({h, *(scene_hash(v) for v in variants)}) == len(variants) + 1
    # below the grid, the last bits a host's arithmetic rounds its own way: the same hash
    assert scene_hash(dataclasses.replace(base, start=(0, 0, 1e-9))) == h
    assert scene_hash(dataclasses.replace(base, obstacles=(Sphere((5, 3, 0), 1.0 + 1e-12),))) == h
    assert '"type":"Sphere"' in scene_json(base) and '"type":"MeanderingJet"' in scene_json(base)


#: The scene sets that take long to draw (a Clutter hard scene takes ~0.5 s, a UTrap hard one
#: ~0.04 s): their tests are ``expensive``, and the tests that draw the same geometry (a seed's
#: geometry is the same in every current regime, cached per process) share an ``xdist_group``
#: so that one worker draws it once.
SLOW_SCENES = {("UTrap", "hard"), ("Clutter", "hard")}


def scene_cases(levels: tuple[str, ...]) -> list:
    """``(level, family)`` cases, the slow scene sets marked (ids ``level-family``)."""
    return [
        pytest.param(
            level, family, id=f"{level}-{family}",
            marks=[pytest.mark.expensive, pytest.mark.xdist_group(f"scenes-{family}-{level}")]
            if (family, level) in SLOW_SCENES else [],
        )
        for level in levels
        for family in FAMILIES
    ]  # fmt: skip


@pytest.mark.parametrize(("level", "family"), scene_cases(LEVELS))
def test_splits_are_disjoint_by_scene_hash(family: str, level: str) -> None:
    regime = "jet-0.7"
    val = [scene_hash(s) for s in split_scenes(family, level, regime, "validation")]
    test = [scene_hash(s) for s in split_scenes(family, level, regime, "test")]
    assert len(val) == SPLIT_SIZES["validation"] == len(set(val))
    assert len(test) == SPLIT_SIZES["test"] == len(set(test))
    assert not set(val) & set(test)
    train = [train_scene(family, level, regime, s) for s in range(200)]
    train_h = [scene_hash(s) for s in train if s is not None]
    assert len(train_h) == 200 and len(set(train_h)) == 200
    assert not set(train_h) & (set(val) | set(test))
    assert held_out_hashes(family, level, regime) == frozenset(val) | frozenset(test)


def test_a_training_draw_equal_to_a_held_out_scene_is_dropped() -> None:
    # seed TEST_SCENE_BASE's scene is a test scene; asked for as a training seed it hashes
    # to a held-out scene, so the train split drops it
    seed = split_seeds("Clutter", "easy", "test")[0]
    assert train_scene("Clutter", "easy", "still", seed) is None
    assert train_scene("Clutter", "easy", "still", 0) is not None


def test_family_task_draws_from_its_split() -> None:
    test = family_task("UTrap", "medium", "jet-0.3", "test")
    held = {scene_hash(s) for s in split_scenes("UTrap", "medium", "jet-0.3", "test")}
    val = {scene_hash(s) for s in split_scenes("UTrap", "medium", "jet-0.3", "validation")}
    rng = np.random.default_rng(0)
    drawn = {scene_hash(test.sample(rng)) for _ in range(30)}
    assert drawn <= held and len(drawn) > 10
    train = family_task("UTrap", "medium", "jet-0.3")
    drawn = {scene_hash(train.sample(rng)) for _ in range(30)}
    assert len(drawn) == 30 and not drawn & (held | val)
    fixed = family_task("UTrap", "medium", "jet-0.3", "test", scene_seed=1_000_003)
    assert fixed.sample(rng) == fixed.sample(np.random.default_rng(9))
    assert fixed.sample(rng) == split_scenes("UTrap", "medium", "jet-0.3", "test")[3]


def test_ood_level_is_a_test_split() -> None:
    task = family_task("Clutter", OOD_LEVEL)
    assert task.split == "test" and task.name == "ClutterFamily-ood"
    with pytest.raises(ValueError, match="split"):
        family_task("Clutter", OOD_LEVEL, split="train")
    assert len(split_seeds("Clutter", OOD_LEVEL, "test")) == SPLIT_SIZES["test"]


@pytest.mark.parametrize(
    ("kwargs", "named"),
    [
        ({"family": "Maze"}, "family"),
        ({"level": "brutal"}, "level"),
        ({"regime": "storm"}, "regime"),
        ({"split": "dev"}, "split"),
        ({"split": "test", "scene_seed": 5}, "scene_seed"),
    ],
)
def test_bad_family_task_arguments_name_the_field(kwargs: dict, named: str) -> None:
    args = {"family": "GNRON", "level": "easy", **kwargs}
    with pytest.raises(ValueError, match=named):
        family_task(**args)


def test_current_follows_the_regime_and_a_direct_current_is_refused() -> None:
    task = family_task("GNRON", "hard", "jet-1.1")
    assert task.current == REGIMES["jet-1.1"].field
    assert task.replace(regime="still").current == REGIMES["still"].field
    with pytest.raises(ValueError, match="current"):
        task.replace(current=UniformCurrent((0.3, 0.0, 0.0)))


def test_gymnasium_ids_and_make_task_know_every_family_and_level() -> None:
    names = {f"{f}Family-{lv}" for f in FAMILIES for lv in (*LEVELS, OOD_LEVEL)}
    assert set(FAMILY_TASKS) == names
    for name in names:
        assert f"auvbench/{name}-v0" in gym.registry
    task = make_task("auvbench/UTrapFamily-hard-v0", regime="gyre", split="validation")
    assert isinstance(task, FamilyTask) and (task.family, task.level) == ("UTrap", "hard")
    env = gym.make("auvbench/ClutterFamily-medium-v0", regime="jet-0.3", split="test")
    env.reset(seed=4)
    held = {scene_hash(s) for s in split_scenes("Clutter", "medium", "jet-0.3", "test")}
    assert scene_hash(env.unwrapped.scene) in held


def test_same_reset_seed_same_scene() -> None:
    a = gym.make("auvbench/GNRONFamily-medium-v0")
    b = gym.make("auvbench/GNRONFamily-medium-v0")
    oa, _ = a.reset(seed=123)
    ob, _ = b.reset(seed=123)
    assert a.unwrapped.scene == b.unwrapped.scene
    assert all(np.array_equal(oa[k], ob[k]) for k in oa)
    a.reset(seed=124)
    assert a.unwrapped.scene != b.unwrapped.scene


@pytest.mark.parametrize(("level", "family"), scene_cases((*LEVELS, OOD_LEVEL)))
def test_apf_runs_on_every_family_and_level(family: str, level: str) -> None:
    regime = ["still", "paper-jet", "jet-1.1", "gyre"][(LEVELS + (OOD_LEVEL,)).index(level)]
    task = family_task(family, level, regime)
    episodes = rollout(make_planner("apf"), task, [0, 1], num_envs=2, max_steps=60)
    assert len(episodes) == 2
    for ep in episodes:
        assert ep.steps >= 1 and np.all(np.isfinite(ep.positions))
        held = scene_hash(ep.scene) in held_out_hashes(family, level, regime)
        assert held == (level == OOD_LEVEL)  # ood draws its test split, the others train


# --------------------------------------------------------------------------- mixed tasks


@pytest.mark.expensive
@pytest.mark.xdist_group("scenes-Clutter-hard")  # every family and level's held-out hashes
def test_mixed_tasks_draw_every_family_and_level_and_never_a_held_out_scene() -> None:
    task = make_task("AllFamilies-mixed")
    assert isinstance(task, MixedFamilyTask) and task.regime == MIXED_REGIME
    assert task.current == REGIMES[MIXED_REGIME].field and task.randomize
    held = {(f, lv): held_out_hashes(f, lv, MIXED_REGIME) for f in FAMILIES for lv in LEVELS}
    rng = np.random.default_rng(1)
    seen = set()
    for _ in range(60):
        scene = task.sample(rng)
        h = scene_hash(scene)
        assert not any(h in hs for hs in held.values())
        seen.add(len(scene.obstacles))
    assert len(seen) > 3  # scenes of several families and levels (1 obstacle to dense clutter)
    one = make_task("UTrapFamily-mixed")
    assert one.families == ("UTrap",) and one.levels == LEVELS
    # the held-out splits: only that split's scenes, of the task's families
    val = one.replace(split="validation")
    pool = {scene_hash(s) for lv in LEVELS for s in split_scenes("UTrap", lv, MIXED_REGIME,
                                                                 "validation")}  # fmt: skip
    drawn = {scene_hash(val.sample(rng)) for _ in range(40)}
    assert drawn <= pool and len(drawn) > 20
    # the same generator state gives the same scene
    assert task.sample(np.random.default_rng(5)) == task.sample(np.random.default_rng(5))


def test_mixed_task_ids_and_bad_fields() -> None:
    assert set(MIXED_TASKS) == {"GNRONFamily-mixed", "UTrapFamily-mixed", "ClutterFamily-mixed",
                                "AllFamilies-mixed"}  # fmt: skip
    for name in MIXED_TASKS:
        assert f"auvbench/{name}-v0" in gym.registry
    env = gym.make("auvbench/ClutterFamily-mixed-v0")
    env.reset(seed=2)
    with pytest.raises(ValueError, match="levels"):
        MixedFamilyTask(levels=("easy", OOD_LEVEL))
    with pytest.raises(ValueError, match="level"):
        MixedFamilyTask(levels=("brutal",))
    with pytest.raises(ValueError, match="family"):
        MixedFamilyTask(families=("Maze",))
    with pytest.raises(ValueError, match="split"):
        MixedFamilyTask(split="dev")
    with pytest.raises(ValueError, match="families"):
        MixedFamilyTask(families=())
    with pytest.raises(ValueError, match="current"):
        MixedFamilyTask(current=UniformCurrent((0.3, 0.0, 0.0)))
    assert make_task("GNRONFamily-mixed", regime="still").current == REGIMES["still"].field


def test_training_evaluates_a_family_task_on_its_held_out_splits() -> None:
    from auvbench.agents.venvs import held_out_task

    mixed = make_task("GNRONFamily-mixed")
    assert held_out_task(mixed, "validation").split == "validation"
    assert held_out_task(mixed, "test").split == "test"
    fam = family_task("Clutter", "hard", "still")
    assert held_out_task(fam, "validation") == fam.replace(split="validation")
    paper = make_task("GNRON")
    assert held_out_task(paper, "validation") is paper  # seeds keep a paper task's apart


def test_make_scene_is_cached_and_equals_a_fresh_draw() -> None:
    from auvbench.envs.current_regimes import regime
    from auvbench.envs.families import generate_scene
    from auvbench.envs.splits import DOMAIN_HIGH, DOMAIN_LOW, make_scene, scene_hash

    first = make_scene("Clutter", "hard", "gyre", 7)
    assert make_scene("Clutter", "hard", "gyre", 7) is first
    fresh = generate_scene("Clutter", "hard", regime("gyre"), 7, (DOMAIN_LOW, DOMAIN_HIGH))
    assert fresh is not first and scene_hash(fresh) == scene_hash(first)
    assert scene_hash(make_scene("Clutter", "hard", "still", 7)) != scene_hash(first)
