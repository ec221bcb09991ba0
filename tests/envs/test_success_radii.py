"""Success at several goal radii (``info["success_at"]``, ``info["passage_time"]``): the first
passage within each radius of ``SUCCESS_RADII``, judged with the swept success test.

The oracles are hand-built straight flights in still water: the vehicle starts at the origin
heading +x at 1.5 m/s with dt = 0.1 s and no turn, so step k (1-based) is the segment from
x = 0.15 (k - 1) to x = 0.15 k on the x axis, and the goal's distance to it is computed by hand.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvbench import jit
from auvbench.envs.auv_env import AUVEnv
from auvbench.envs.current import NoCurrent
from auvbench.envs.obstacles import Cuboid, Sphere
from auvbench.envs.physics import SUCCESS_RADII, _first_passage
from auvbench.envs.tasks import Scene, Task
from auvbench.envs.vector_env import AUVVectorEnv
from tests.helpers import same

DT, STEP = 0.1, 0.15  # s, and m per step at 1.5 m/s


def _task(**kw) -> Task:
    base = dict(name="Line", current=NoCurrent(), randomize=False, max_rate=None, dt=DT,
                start=(0.0, 0.0, 0.0), goal=(3.05, 0.05, 0.0), time_limit=10.0)  # fmt: skip
    base.update(kw)
    return Task(**base)


def _fly(task: Task, goal: tuple, obstacles: tuple = (), steps: int = 60) -> list[dict]:
    """The infos of a straight flight along +x (reset first), until the episode ends."""
    env = AUVEnv(task)
    scene = Scene((0.0, 0.0, 0.0), goal, 0.0, 0.0, obstacles, NoCurrent())
    _, info = env.reset(seed=0, options={"scene": scene})
    infos = [info]
    for _ in range(steps):
        *_, term, trunc, info = env.step(np.zeros(2, np.float32))
        infos.append(info)
        if term or trunc:
            break
    return infos


def _first(infos: list[dict], k: int) -> int | None:
    """The step at which radius k was first reached (None: never)."""
    return next((n for n, info in enumerate(infos) if info["success_at"][k]), None)


def test_the_radii_are_the_issue_s() -> None:
    assert SUCCESS_RADII == (0.02, 0.1, 0.25, 0.5)


def test_reset_reports_nothing_reached() -> None:
    _, info = AUVEnv(_task()).reset(seed=0)
    assert info["success_at"].dtype == np.bool_ and not info["success_at"].any()
    assert info["passage_time"].shape == (4,) and np.isposinf(info["passage_time"]).all()


def test_first_passage_at_each_radius_of_a_straight_pass() -> None:
    # goal 0.05 m off the line at x = 3.05: within r once the segment's end is within
    # sqrt(r^2 - 0.05^2) of x = 3.05 -> 0.5 m: x >= 2.5525 (step 18, x = 2.70, 0.354 m);
    # 0.25 m: x >= 2.8051 (step 19, 0.206 m); 0.1 m: x >= 2.9634 (step 20, x = 3.00, 0.0707 m);
    # 0.02 m: never (the line stays 0.05 m off). Each closest point is the segment's end (s = 1),
    # so the passage time is the step's end time.
    infos = _fly(_task(), (3.05, 0.05, 0.0), steps=40)
    assert not any(info["success"] or info["collision"] for info in infos)
    assert [_first(infos, k) for k in range(4)] == [None, 20, 19, 18]
    for k, step in ((1, 20), (2, 19), (3, 18)):
        assert infos[step]["passage_time"][k] == infos[step]["time"] == pytest.approx(step * DT)
        assert not infos[step - 1]["success_at"][k]
        assert infos[step - 1]["passage_time"][k] == math.inf
        # kept once reached, with the time of the first passage
        assert all(i["passage_time"][k] == infos[step]["passage_time"][k] for i in infos[step:])
    assert infos[-1]["passage_time"][0] == math.inf
    assert infos[-1]["closest_approach"] == pytest.approx(0.05)  # the line's distance


def test_passage_time_is_at_the_closest_point_inside_a_step() -> None:
    # goal 0.09 m off the line at x = 3.05: within 0.1 m only on step 21 (3.00 -> 3.15, whose
    # end points are 0.103 and 0.134 m away), at its closest point x = 3.05: s = 1/3
    infos = _fly(_task(), (3.05, 0.09, 0.0), steps=30)
    assert _first(infos, 1) == 21
    assert infos[21]["passage_time"][1] == pytest.approx(2.0 + DT / 3, abs=1e-12)
    assert infos[21]["time"] == pytest.approx(2.1)  # the step itself runs to its end


def test_at_the_tolerance_the_record_is_the_success_and_its_time() -> None:
    # goal on the line at x = 3.07: step 21 (3.00 -> 3.15) passes through it at s = 0.07 / 0.15,
    # within 0.02 m; the episode terminates there, so every radius is reached, 0.02 m with the
    # time of success bit for bit. The others: the first segment end within r of x = 3.07
    # (0.1 m: 3.00, step 20; 0.25 m: 2.85, step 19; 0.5 m: 2.70, step 18).
    infos = _fly(_task(), (3.07, 0.0, 0.0), steps=30)
    last = infos[-1]
    assert last["success"] and last["steps"] == 21 and last["success_at"].all()
    assert last["passage_time"][0] == last["time"]
    assert last["time"] == pytest.approx(2.0 + 0.07 / 1.5, abs=1e-12)
    assert [_first(infos, k) for k in range(4)] == [21, 20, 19, 18]


def test_a_radius_below_the_tolerance_needs_the_terminating_step_to_pass_within_it() -> None:
    # tolerance 0.3 m, goal 0.05 m off the line: success on step 19 (its end x = 2.85 is 0.206 m
    # away, the first end within 0.3 m: x >= 3.05 - 0.2958), which is within 0.25 m too but not
    # within 0.1 or 0.02 m: the episode ended before the line came nearer
    infos = _fly(_task(goal_tolerance=0.3), (3.05, 0.05, 0.0))
    last = infos[-1]
    assert last["success"] and last["steps"] == 19
    assert last["success_at"].tolist() == [False, False, True, True]
    assert [_first(infos, k) for k in range(4)] == [None, None, 19, 18]


def test_a_pass_within_r_followed_by_a_collision_is_a_success_at_r() -> None:
    # the goal as in the straight pass, then a sphere on the line at x = 5.2 .. 5.8
    ball = Sphere((5.5, 0.0, 0.0), 0.3)
    infos = _fly(_task(), (3.05, 0.05, 0.0), (ball,))
    last = infos[-1]
    assert last["collision"] and not last["success"]
    assert last["position"][0] == pytest.approx(5.2)
    assert last["success_at"].tolist() == [False, True, True, True]
    assert [_first(infos, k) for k in range(4)] == [None, 20, 19, 18]
    assert last["passage_time"][1:] == pytest.approx([2.0, 1.9, 1.8])


def test_a_pass_within_r_then_a_collision_on_the_same_step_is_a_success_at_r() -> None:
    # goal 0.09 m off the line at x = 3.05 (within 0.1 m only at s = 1/3 of step 21), a wall
    # whose face is at x = 3.10 (s = 2/3 of that step): the pass comes first
    wall = Cuboid((3.11, 0.0, 0.0), (0.01, 1.0, 1.0))
    infos = _fly(_task(), (3.05, 0.09, 0.0), (wall,))
    last = infos[-1]
    assert last["collision"] and last["steps"] == 21
    assert last["success_at"].tolist() == [False, True, True, True]
    assert last["passage_time"][1] == pytest.approx(2.0 + DT / 3, abs=1e-12)
    assert last["time"] == pytest.approx(2.0 + 2 * DT / 3, abs=1e-12)


def test_a_collision_before_the_closest_point_is_no_success_at_r() -> None:
    # goal 0.05 m off the line at x = 3.05; a wall with its face at x = 2.92: step 20
    # (2.85 -> 3.00) would come within 0.1 m at its end, but it hits the wall first (at 0.139 m
    # from the goal). 0.5 and 0.25 m were reached on steps 18 and 19, before.
    wall = Cuboid((2.93, 0.0, 0.0), (0.01, 1.0, 1.0))
    infos = _fly(_task(), (3.05, 0.05, 0.0), (wall,))
    last = infos[-1]
    assert last["collision"] and last["steps"] == 20
    assert last["position"][0] == pytest.approx(2.92)
    assert last["success_at"].tolist() == [False, False, True, True]
    assert np.isposinf(last["passage_time"][:2]).all()
    # the swept closest approach counts the whole segment, past the wall: 0.0707 m
    assert last["closest_approach"] == pytest.approx(math.hypot(0.05, 0.05))


def test_reset_clears_the_record() -> None:
    env = AUVEnv(_task())
    scene = Scene((0.0, 0.0, 0.0), (3.05, 0.05, 0.0), 0.0, 0.0, (), NoCurrent())
    env.reset(seed=0, options={"scene": scene})
    for _ in range(25):
        *_, info = env.step(np.zeros(2, np.float32))
    assert info["success_at"][1:].all()
    _, info = env.reset(seed=0, options={"scene": scene})
    assert not info["success_at"].any() and np.isposinf(info["passage_time"]).all()


def test_vector_slot_i_equals_the_single_env() -> None:
    # still water, a 3 m goal, start and heading jitter: flying straight on, some slots pass
    # within 0.25 m of the goal and some do not
    task = _task(goal=(3.0, 0.0, 0.0), randomize=True, start_jitter=0.2, attitude_jitter=0.15)
    seeds = list(range(8))
    vec = AUVVectorEnv(task, len(seeds), autoreset_mode="Disabled")
    _, infos = vec.reset(seed=seeds)
    singles = [AUVEnv(task) for _ in seeds]
    single_infos = [env.reset(seed=s)[1] for env, s in zip(singles, seeds, strict=True)]
    for _ in range(30):  # 4.5 m: past the goal, no episode ends
        for i, info in enumerate(single_infos):
            assert same(infos["success_at"][i], info["success_at"])
            assert same(infos["passage_time"][i], info["passage_time"])
        _, _, term, trunc, infos = vec.step(np.zeros((len(seeds), 2), np.float32))
        assert not (term | trunc).any()
        single_infos = [env.step(np.zeros(2, np.float32))[-1] for env in singles]
    reached = infos["success_at"][:, 2]
    assert reached.any() and not reached.all()


def test_the_kernel_agrees_between_backends() -> None:
    rng = np.random.default_rng(0)
    n = 200
    goal_dist = rng.uniform(0.0, 0.6, n)
    s = rng.uniform(0.0, 1.0, n)
    seg_len = np.full(n, STEP)
    hit = np.where(rng.uniform(size=n) < 0.5, rng.uniform(0.0, 0.2, n), np.inf)
    time = rng.uniform(0.0, 5.0, n)
    radii = np.asarray(SUCCESS_RADII)
    out = []
    for backend in jit.BACKENDS:
        passage = np.zeros((4, n), dtype=bool)
        passage[:, :10] = True  # reached before: kept, with its time
        when = np.full((4, n), np.inf)
        when[:, :10] = -1.0
        with jit.use_backend(backend):
            _first_passage(goal_dist, s, hit, seg_len, time, DT, radii, passage, when)
        out.append((passage, when))
    (p1, w1), (p2, w2) = out
    assert same(p1, p2) and same(w1, w2)
    ahead = ~(hit < s * seg_len)
    expected = (goal_dist[None] <= radii[:, None]) & ahead
    expected[:, :10] = True
    assert np.array_equal(p1, expected) and (w1[:, :10] == -1.0).all()
    new = expected.copy()
    new[:, :10] = False
    assert np.array_equal(w1[new], np.broadcast_to(time + s * DT, (4, n))[new])
    assert np.isposinf(w1[~expected]).all()
