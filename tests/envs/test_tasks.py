"""Task geometry, validation and seeding."""

import math

import numpy as np
import pytest

from auvbench.envs.current import MeanderingJet
from auvbench.envs.obstacles import Sphere, UShape
from auvbench.envs.tasks import (
    CLUTTER_SPHERES,
    EVAL_SEEDS,
    TRAIN_SEED_LIMIT,
    TRAIN_SEEDS,
    RandomTask,
    Task,
    make_task,
)


def test_paper_geometry() -> None:
    for name in ("GNRON", "UTrap", "Clutter"):
        task = make_task(name)
        assert task.start == (0.0, 0.0, 0.0) and task.goal == (20.0, 20.0, 15.0)
        assert isinstance(task.current, MeanderingJet) and task.goal_tolerance == 0.02
    (sphere,) = make_task("GNRON").obstacles
    assert sphere == Sphere((19.5, 19.5, 14.0), 0.5, influence=3.0)
    clutter = make_task("Clutter").obstacles
    assert len(clutter) == 11 and len(CLUTTER_SPHERES) == 11
    centres = [ob.center for ob in clutter]
    assert len(set(centres)) == 11 and (6.0, 2.0, 5.0) in centres


def test_cup_faces_the_start_and_the_straight_line_meets_its_back_wall() -> None:
    task = make_task("UTrap")
    (cup,) = task.obstacles
    assert isinstance(cup, UShape)
    line = np.linspace(task.start, task.goal, 20001)
    inside = cup.contains_in_envelope(line)
    sd = cup.signed_distance(line)
    first_inside = np.argmax(inside)
    first_wall = np.argmax(sd <= 0)
    assert inside.any() and first_inside < first_wall  # enters the opening, then hits the back
    # the wall hit is the back wall: beyond the cup's centre along the line
    assert np.linalg.norm(line[first_wall]) > np.linalg.norm(np.asarray(cup.center))
    opening = np.asarray(cup.opening)
    to_start = -np.asarray(cup.center) / np.linalg.norm(cup.center)
    assert np.allclose(opening, to_start)


def test_seeds_are_disjoint_and_fixed() -> None:
    assert len(EVAL_SEEDS) == 100 and min(EVAL_SEEDS) >= TRAIN_SEED_LIMIT
    assert all(s < TRAIN_SEED_LIMIT for s in TRAIN_SEEDS)


def test_paper_exact_form_is_fixed_and_randomised_form_varies() -> None:
    exact = make_task("UTrap", randomize=False)
    a = exact.sample(np.random.default_rng(1))
    b = exact.sample(np.random.default_rng(2))
    assert a == b and a.start == exact.start
    assert a.current.phase == pytest.approx(math.pi / 2)
    rand = make_task("UTrap")
    c = rand.sample(np.random.default_rng(1))
    d = rand.sample(np.random.default_rng(1))
    e = rand.sample(np.random.default_rng(2))
    assert c == d and c != e
    assert np.all(np.abs(np.subtract(c.start, rand.start)) <= rand.start_jitter)


def test_random_scenes_are_valid_and_seeded() -> None:
    task = RandomTask()
    scenes = [task.sample(np.random.default_rng(s)) for s in range(30)]
    assert len({s.start for s in scenes}) == 30
    kinds = {type(ob).__name__ for s in scenes for ob in s.obstacles}
    assert kinds == {"Sphere", "Cuboid", "UShape"}
    for s in scenes:
        assert s.straight_line >= task.min_distance
        for ob in s.obstacles:
            assert np.all(ob.signed_distance(np.array([s.start, s.goal])) > task.clearance)
    fixed = RandomTask(randomize=False)
    assert fixed.sample(np.random.default_rng(0)) == fixed.sample(np.random.default_rng(9))


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"start": (19.5, 19.5, 14.0)}, "start"),
        ({"goal": (19.6, 19.5, 14.0)}, "goal"),
        ({"start": (0.0, float("nan"), 0.0)}, "start"),
        ({"goal": (0.0, float("inf"), 0.0)}, "goal"),
        ({"dt": 0.0}, "dt"),
        ({"dt": -0.1}, "dt"),
        ({"speed": -1.0}, "speed"),
        ({"goal_tolerance": 0.0}, "goal_tolerance"),
        ({"time_limit": float("nan")}, "time_limit"),
        ({"start": (100.0, 0.0, 0.0)}, "start"),
        ({"start_jitter": -1.0}, "start_jitter"),
    ],
)
def test_bad_task_fields_raise_value_error_naming_the_field(overrides: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        make_task("GNRON", **overrides)


def test_bad_obstacle_in_task() -> None:
    with pytest.raises(ValueError, match="radius"):
        Task(obstacles=(Sphere((5.0, 5.0, 5.0), -1.0),))
    with pytest.raises(ValueError, match="obstacles"):
        Task(obstacles=("rock",))


def test_unknown_override_is_a_type_error_naming_the_key() -> None:
    with pytest.raises(TypeError, match="max_rat"):
        make_task("GNRON", max_rat=1.0)
    with pytest.raises(KeyError, match="Nope"):
        make_task("Nope")


def test_default_time_limit_is_three_times_straight_line_plus_margin() -> None:
    task = make_task("GNRON", randomize=False)
    scene = task.sample(np.random.default_rng(0))
    assert task.episode_time_limit(scene) == pytest.approx(3 * math.sqrt(1025) / 1.5 + 20.0)
