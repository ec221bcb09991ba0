"""The blind detour: its waypoint's geometry, its flight round it, offset 0 = the goal-seeker.

The geometry oracles are worked by hand: for a route along +x, u = (1, 0, 0), e1 = u x z =
(0, -1, 0) and e2 = u x e1 = (0, 0, -1); for a vertical route, u = z and e1 = u x x = (0, 1, 0).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvbench.baselines.blind_detour import WAYPOINT_RADIUS, BlindDetour, detour_waypoint
from auvbench.baselines.goal_seeker import GoalSeeker
from auvbench.envs.current import NoCurrent
from auvbench.envs.rollout import rollout
from auvbench.envs.splits import make_scene
from auvbench.envs.tasks import Scene, Task
from auvbench.experiments.evaluate import evaluate
from auvbench.experiments.registry import make_planner
from auvbench.experiments.suites import SuiteCell

GOAL = (20.0, 0.0, 0.0)


def _line(**kw) -> tuple[Task, Scene]:
    """Still water, no obstacles, start at the origin heading +x, goal 20 m along +x."""
    task = Task(name="Line", current=NoCurrent(), randomize=False, start=(0.0, 0.0, 0.0),
                goal=GOAL, **kw)  # fmt: skip
    return task, Scene((0.0, 0.0, 0.0), GOAL, 0.0, 0.0, (), NoCurrent())


@pytest.mark.parametrize(
    ("goal", "offset", "angle", "expected"),
    [
        ((10.0, 0.0, 0.0), 3.0, 0.0, (5.0, -3.0, 0.0)),  # along e1
        ((10.0, 0.0, 0.0), 3.0, math.pi / 2, (5.0, 0.0, -3.0)),  # along e2
        ((10.0, 0.0, 0.0), 2.0, math.pi, (5.0, 2.0, 0.0)),  # along -e1
        ((0.0, 0.0, 10.0), 2.0, 0.0, (0.0, 2.0, 5.0)),  # vertical route: e1 = u x x
    ],
)
def test_waypoint_by_hand(goal: tuple, offset: float, angle: float, expected: tuple) -> None:
    w = detour_waypoint(np.zeros(3), np.array(goal), offset, angle)
    assert w == pytest.approx(expected, abs=1e-12)


def test_waypoint_is_beside_the_midpoint_perpendicular_at_the_offset() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        s, g = rng.uniform(-10, 10, 3), rng.uniform(-10, 10, 3)
        u = (g - s) / np.linalg.norm(g - s)
        points = []
        for k in range(8):
            w = detour_waypoint(s, g, 7.0, k * math.pi / 4)
            r = w - (s + g) / 2
            assert np.dot(r, u) == pytest.approx(0.0, abs=1e-9)  # perpendicular to the route
            assert np.linalg.norm(r) == pytest.approx(7.0)  # at the offset
            assert r[2] == pytest.approx(0.0, abs=1e-9) if k in (0, 4) else True  # e1: level
            points.append(w)
        # the 8 angles are 8 points round the route, 45 degrees apart
        gaps = [np.linalg.norm(points[k] - points[(k + 1) % 8]) for k in range(8)]
        assert gaps == pytest.approx([2 * 7.0 * math.sin(math.pi / 8)] * 8)
    assert detour_waypoint(np.zeros(3), np.ones(3), 0.0, 1.0) is None
    assert detour_waypoint(np.ones(3), np.ones(3), 5.0, 1.0) is None


def test_target_turns_for_the_goal_once_and_for_good() -> None:
    task, scene = _line()
    p = BlindDetour(offset=5.0, angle=0.0)
    p.reset(task, 0, scene)
    w = np.array([10.0, -5.0, 0.0])
    assert p.target(np.zeros(3)) == pytest.approx(w)
    assert p.target(np.array([8.5, -4.5, 0.0])) == pytest.approx(w)  # 1.58 m from W, not past
    p.reset(task, 0, scene)
    assert p.target(np.array([9.5, -5.0, 0.0])) == pytest.approx(GOAL)  # 0.5 m from W
    assert p.target(np.zeros(3)) == pytest.approx(GOAL)  # never back to the waypoint
    p.reset(task, 0, scene)
    assert p.target(np.array([10.0, 8.0, 0.0])) == pytest.approx(GOAL)  # far, but past W
    p.reset(task, 0, scene)
    assert p.target(np.array([9.99, 8.0, 0.0])) == pytest.approx(w)  # far and not past W
    assert p.waypoint == pytest.approx(w)


def test_point_mass_flies_straight_at_the_waypoint_then_straight_at_the_goal() -> None:
    # the paper's point mass (no rate limit: each step flies the heading its action sets) in
    # still water: the track is the segment from the start to the first point within
    # WAYPOINT_RADIUS of W, then the segment from there to G
    task, scene = _line(max_rate=None)
    w = np.array([10.0, -5.0, 0.0])
    (ep,) = rollout(BlindDetour(offset=5.0, angle=0.0), task, [0], scenes=[scene])
    pos = ep.positions
    dist = np.linalg.norm(pos - w, axis=1)
    k = int(np.argmax(dist <= WAYPOINT_RADIUS))
    assert dist[k] <= WAYPOINT_RADIUS and (dist[:k] > WAYPOINT_RADIUS).all()
    step = task.speed * task.dt
    assert dist[k] > WAYPOINT_RADIUS - step - 1e-9  # within one step of the switch radius
    to_w = w / np.linalg.norm(w)
    for p in pos[: k + 1]:  # on the start-W line, towards W
        assert np.linalg.norm(p - np.dot(p, to_w) * to_w) < 1e-5 and np.dot(p, to_w) >= 0
    to_g = (np.array(GOAL) - pos[k]) / np.linalg.norm(np.array(GOAL) - pos[k])
    for p in pos[k:]:  # on the line from the switch point to G
        r = p - pos[k]
        assert np.linalg.norm(r - np.dot(r, to_g) * to_g) < 1e-5  # float32 actions
    assert ep.info["success"] and not ep.info["collision"]


def test_the_rate_limited_vehicle_goes_round_the_waypoint_and_reaches_the_goal() -> None:
    task, scene = _line()
    w = np.array([10.0, -5.0, 0.0])
    (ep,) = rollout(BlindDetour(offset=5.0, angle=0.0), task, [0], scenes=[scene])
    (straight,) = rollout(GoalSeeker(), task, [0], scenes=[scene])
    step = task.speed * task.dt
    assert np.linalg.norm(ep.positions - w, axis=1).min() <= WAYPOINT_RADIUS + step
    assert ep.positions[:, 1].min() < -4.0 and ep.positions[:, 1].max() < 1e-9  # e1's side
    assert np.abs(straight.positions[:, 1]).max() < 1e-9  # the goal-seeker keeps to the line
    assert ep.info["success"] and ep.info["path_length"] > straight.info["path_length"] + 1.0


@pytest.mark.parametrize(
    "cell",
    [
        SuiteCell("GNRON", "easy", "paper-jet"),
        SuiteCell("UTrap", "medium", "jet-1.1"),
        pytest.param(
            SuiteCell("Clutter", "medium", "gyre", vehicle="rate-0.5"),
            marks=pytest.mark.expensive,
        ),
    ],
    ids=lambda c: c.name,
)
def test_offset_zero_is_the_goal_seeker_bit_for_bit(cell: SuiteCell) -> None:
    seeds = [0, 1, 2]
    scenes = [make_scene(*cell.scene_set, s) for s in seeds]
    # the task's own draws (a vector env's first reset) pinned to a cached scene: the played
    # scenes are ``scenes`` either way, a random draw would only generate a scene for nothing
    task = cell.task("train").replace(scene_seed=0)
    ref = rollout(GoalSeeker(), task, seeds, scenes=scenes)
    for angle in (0.0, 2.5):
        got = rollout(BlindDetour(offset=0.0, angle=angle), task, seeds, scenes=scenes)
        for a, b in zip(ref, got, strict=True):
            assert a.positions.tobytes() == b.positions.tobytes()
            assert a.attitudes.tobytes() == b.attitudes.tobytes()
            assert a.info["time"] == b.info["time"] and a.record == b.record
    rows = [evaluate(p, task, seeds, scenes=scenes) for p in ("goal-seeker", "blind-detour")]
    strip = [[{k: v for k, v in r.items() if "compute" not in k} for r in rs] for rs in rows]
    assert repr(strip[0]) == repr(strip[1])
    # and a real detour is not the goal-seeker
    moved = rollout(BlindDetour(offset=5.0), task, seeds[:1], scenes=scenes[:1])
    assert moved[0].positions.tobytes() != ref[0].positions.tobytes()


@pytest.mark.parametrize(
    ("params", "field"),
    [
        ({"offset": -1.0}, "offset"),
        ({"offset": math.nan}, "offset"),
        ({"offset": math.inf}, "offset"),
        ({"offset": "3"}, "offset"),
        ({"offset": True}, "offset"),
        ({"angle": math.nan}, "angle"),
        ({"angle": None}, "angle"),
    ],
)
def test_invalid_parameters_name_the_field(params: dict, field: str) -> None:
    with pytest.raises(ValueError, match=f"BlindDetour.{field}"):
        BlindDetour(**params)
    with pytest.raises(ValueError, match=f"BlindDetour.{field}"):
        make_planner("blind-detour", **params)


def test_registered_with_its_parameters() -> None:
    p = make_planner("blind-detour", offset=3, angle=1)
    assert isinstance(p, BlindDetour) and p.name == "blind-detour"
    assert (p.offset, p.angle) == (3.0, 1.0) and type(p.offset) is float
    assert make_planner("blind-detour").offset == 0.0  # the default is the goal-seeker
    with pytest.raises(TypeError):
        make_planner("blind-detour", radius=2.0)
