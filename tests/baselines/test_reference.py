"""The time-optimal reference: oracles for the lattice search, the refinement and the replay."""

from __future__ import annotations

import heapq
import json
import math
from typing import Any

import numpy as np
import pytest

from auvbench.baselines.reference import (
    ReferencePlanner,
    ReferenceResult,
    reference_time,
    stencil,
    stencil_bias,
    stencil_time,
    straight_time,
)
from auvbench.baselines.reference import lattice as lat_mod
from auvbench.baselines.reference.common import (
    directional_ground_speed,
    segment_time,
    segments_clear,
)
from auvbench.baselines.reference.planner import STILL_WATER_BIAS
from auvbench.baselines.velocity_synthesis import velocity_synthesis
from auvbench.envs import AUVEnv, MeanderingJet, NoCurrent, Sphere, Task, UniformCurrent
from auvbench.envs.obstacles import pack
from auvbench.envs.rollout import rollout

Vec3 = tuple[float, float, float]

SPEED = 1.5
UNIFORM = (0.5, 0.3, 0.0)


def small_task(**kw: Any) -> Task:
    base = dict(
        name="Small",
        start=(0.0, 0.0, 0.0),
        goal=(6.0, 4.0, 2.0),
        current=UniformCurrent(UNIFORM),
        domain_low=(-2.0, -2.0, -2.0),
        domain_high=(8.0, 6.0, 4.0),
        randomize=False,
        max_rate=None,
    )
    base.update(kw)
    return Task(**base)


def sphere_task(**kw: Any) -> Task:
    return small_task(
        goal=(10.0, 0.0, 0.0),
        obstacles=(Sphere((5.0, 0.4, 0.3), 1.5),),
        current=NoCurrent(),
        domain_low=(-2.0, -4.0, -4.0),
        domain_high=(12.0, 4.0, 4.0),
        **kw,
    )


def around_sphere(start: Vec3, goal: Vec3, center: Vec3, radius: float) -> float:
    """Shortest path from start to goal around a sphere: tangent, great-circle arc, tangent."""
    a, b = np.subtract(start, center), np.subtract(goal, center)
    da, db = np.linalg.norm(a), np.linalg.norm(b)
    gamma = math.acos(float(a @ b) / (da * db))
    arc = gamma - math.acos(radius / da) - math.acos(radius / db)
    assert arc > 0, "the straight line must hit the sphere"
    return math.sqrt(da**2 - radius**2) + math.sqrt(db**2 - radius**2) + radius * arc


@pytest.fixture(scope="module")
def uniform_result() -> ReferenceResult:
    return reference_time(small_task(), cells=(1.0, 0.5), stencils=(26, 98))


@pytest.fixture(scope="module")
def sphere_result() -> ReferenceResult:
    return reference_time(sphere_task(), cells=(0.5,), stencils=(26,), margin=0.1)


# ---------------------------------------------------------------------------------------------
# Building blocks
# ---------------------------------------------------------------------------------------------


def test_stencils() -> None:
    for size in (26, 98):
        off = stencil(size)
        assert off.shape == (size, 3)
        assert len({tuple(o) for o in off}) == size
        assert np.all(np.gcd.reduce(np.abs(off), axis=1) == 1)  # no multiple of a shorter edge
    assert set(map(tuple, stencil(26))) <= set(map(tuple, stencil(98)))


def test_still_water_bias() -> None:
    # 26-neighbour worst case, by hand: in the cone a >= b >= c >= 0 the lattice length is
    # (a - b) + sqrt2 (b - c) + sqrt3 c = w . x, largest on the unit sphere at x = w / |w|.
    w = np.array([1.0, math.sqrt(2) - 1.0, math.sqrt(3) - math.sqrt(2)])
    worst26, mean26 = stencil_bias(26, n_directions=400)
    assert worst26 == pytest.approx(np.linalg.norm(w) - 1.0, abs=2e-3)
    assert 0.085 < mean26 < 0.09
    worst98, _ = stencil_bias(98, n_directions=400)
    assert 0.045 < worst98 < worst26 / 2
    # The constants behind ReferenceResult.lower_estimate (computed over 4000 directions).
    assert STILL_WATER_BIAS[26] == pytest.approx(worst26, abs=1e-3)
    assert STILL_WATER_BIAS[98] == pytest.approx(worst98, abs=1e-3)


def test_ground_speed_is_that_of_velocity_synthesis() -> None:
    rng = np.random.default_rng(0)
    d = rng.normal(size=(200, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    c = rng.normal(size=(200, 3)) * 0.8
    g, ok = directional_ground_speed(d, c, SPEED)
    v, feasible = velocity_synthesis(d, c, SPEED)  # the baselines' eq. (6)-(7)
    assert np.array_equal(ok, feasible) and 0 < ok.sum() < len(ok)
    assert np.allclose(np.linalg.norm(v, axis=1), SPEED)
    assert np.allclose((v + c)[ok], g[ok, None] * d[ok])  # ground velocity along d, speed g
    # Pitch limit: |v_z| <= V sin(max_pitch); a vertical climb in still water needs 90 deg.
    g, ok = directional_ground_speed(d, c, SPEED, max_pitch=1.0)
    assert np.array_equal(ok, feasible & (np.abs(v[:, 2]) <= SPEED * math.sin(1.0)))
    _, ok = directional_ground_speed(np.array([[0.0, 0, -1]]), np.zeros((1, 3)), SPEED, 1.0)
    assert not ok[0]


@pytest.mark.expensive
def test_segment_time_uniform_current() -> None:
    p0 = np.zeros((3, 3))
    p1 = np.array([[6.0, 4.0, 2.0], [-3.0, 1.0, 0.5], [0.0, 5.0, 1.0]])
    tau = segment_time(UniformCurrent(UNIFORM), p0, p1, np.zeros(3), SPEED, None, 3)
    for k in range(3):
        assert tau[k] == pytest.approx(straight_time(p1[k], SPEED, UNIFORM), rel=1e-12)


def test_segments_clear_against_sphere() -> None:
    sphere = pack((Sphere((0.0, 0.0, 0.0), 1.0),))
    # Horizontal segments passing the centre at distance r: clearance r - 1.
    r = np.array([1.05, 1.099, 1.102, 1.2, 0.5])
    p0 = np.stack([-3 * np.ones(5), r, np.zeros(5)], axis=1)
    p1 = np.stack([3 * np.ones(5), r, np.zeros(5)], axis=1)
    clear = segments_clear(sphere, p0, p1, margin=0.1)
    assert clear.tolist() == [False, False, True, True, False]


# ---------------------------------------------------------------------------------------------
# Stage 1: the lattice search
# ---------------------------------------------------------------------------------------------


def brute_force(lattice: lat_mod.Lattice, size: int, horizon: float) -> float:
    """Plain time-dependent Dijkstra (one heap, no heuristic, no batching) on the same graph."""
    offsets = stencil(size)
    scene = lattice.scene
    start = int(lattice.index(np.zeros((1, 3), dtype=np.int64))[0])
    best = {start: 0.0}
    heap = [(0.0, start)]
    done = set()
    shape = np.asarray(lattice.shape)
    while heap:
        t, u = heapq.heappop(heap)
        if u in done:
            continue
        done.add(u)
        if u == lattice.goal_node:
            return t
        ijk = lattice.coords(np.array([u]))[0] - lattice.imin
        nb = ijk + offsets
        inside = np.all((nb >= 0) & (nb < shape), axis=1)
        v = lattice.index(nb[inside] + lattice.imin)
        pu = np.repeat(lattice.positions(np.array([u])), len(v), axis=0)
        pv = lattice.positions(v)
        tau = segment_time(scene.current, pu, pv, np.full(len(v), t), SPEED, 1.0, 1)
        clear = segments_clear(scene.packed, pu, pv, lattice.margin)
        for vi, ti, ci in zip(v, tau, clear, strict=True):
            arrive = t + ti
            if ci and arrive <= horizon and arrive < best.get(int(vi), math.inf):
                best[int(vi)] = arrive
                heapq.heappush(heap, (arrive, int(vi)))
    return math.inf


@pytest.mark.expensive
@pytest.mark.parametrize(
    ("size", "backend"), [(26, "default"), (98, "default"), (26, "numpy")], indirect=["backend"]
)
def test_search_matches_brute_force_in_time_varying_current(size: int, backend: str) -> None:
    # the numpy backend runs the same search (the heuristic's Dijkstra too), interpreted
    # A strong meandering jet across a small box with a sphere in the way.
    task = small_task(
        goal=(4.0, 3.0, 1.0),
        current=MeanderingJet(y0=1.5, length_scale=1.5, peak_speed=1.0),
        obstacles=(Sphere((2.0, 1.5, 0.5), 0.7),),
        domain_low=(-1.0, -1.0, -1.0),
        domain_high=(5.0, 4.0, 2.0),
        max_pitch=1.0,
    )
    scene = task.sample(np.random.default_rng(0))
    horizon = task.episode_time_limit(scene)
    coarse = lat_mod.coarse_grids(scene, task.domain_low, task.domain_high, horizon)
    lattice = lat_mod.Lattice(scene, task.domain_low, task.domain_high, 0.5, 0.1, coarse)
    offsets = stencil(size)
    h = lat_mod.heuristic(lattice, offsets, SPEED, horizon, 0.5 * math.sqrt(12))
    t_goal, idx, times, _ = lat_mod.search(lattice, size, SPEED, 1.0, horizon, h)
    assert t_goal == pytest.approx(brute_force(lattice, size, horizon), rel=1e-9)
    assert idx[-1] == lattice.goal_node and times[-1] == t_goal
    assert np.all(np.diff(times) > 0)


@pytest.mark.expensive
@pytest.mark.xdist_group("reference-uniform")  # the module's uniform_result, built once
def test_lattice_time_within_stencil_bias(uniform_result: ReferenceResult) -> None:
    # Uniform current, no obstacles: the straight line is optimal; every lattice time lies
    # between it and the stencil's worst-case excess in this current, and equals the stencil's
    # linear-programme time (the zero-cell limit) since the goal is a lattice node.
    task = small_task()
    x = np.subtract(task.goal, task.start)
    t_line = straight_time(x, SPEED, UNIFORM, task.max_pitch)
    for r in uniform_result.lattice:
        worst, _ = stencil_bias(
            r.stencil, SPEED, UNIFORM, n_directions=300, max_pitch=task.max_pitch
        )
        assert t_line * (1 - 1e-12) <= r.time <= t_line * (1 + worst)
        assert r.time == pytest.approx(
            stencil_time(r.stencil, x, SPEED, UNIFORM, task.max_pitch), rel=1e-9
        )
    assert uniform_result.fifo


# ---------------------------------------------------------------------------------------------
# Stage 2: refinement and replay
# ---------------------------------------------------------------------------------------------


@pytest.mark.expensive
@pytest.mark.xdist_group("reference-uniform")  # the module's uniform_result, built once
def test_refined_matches_zermelo_straight_line(uniform_result: ReferenceResult) -> None:
    task = small_task()
    t_line = straight_time(np.subtract(task.goal, task.start), SPEED, UNIFORM)
    assert uniform_result.success
    assert uniform_result.time == pytest.approx(t_line, rel=5e-3)
    assert uniform_result.time <= min(r.time for r in uniform_result.lattice)


def test_refined_matches_tangent_arc_tangent(sphere_result: ReferenceResult) -> None:
    task = sphere_task()
    sphere = task.obstacles[0]
    length = around_sphere(task.start, task.goal, sphere.center, sphere.radius + 0.1)
    assert sphere_result.success and sphere_result.min_clearance >= 0.1 - 1e-3
    assert sphere_result.time == pytest.approx(length / SPEED, rel=1e-2)
    # The refined time is feasible, so no shorter than the analytic optimum (up to dt effects).
    assert sphere_result.time >= length / SPEED * (1 - 1e-3)
    assert sphere_result.time < sphere_result.lattice[0].time


def test_descent_steeper_than_the_pitch_limit() -> None:
    # Straight down-and-across at 76 deg: the vehicle must spiral at its 60 deg pitch limit, so
    # the optimum is the depth change / (V sin 60 deg) (the current is horizontal; the goal
    # tolerance can save at most 0.02 m of it). The lattice can only zigzag.
    task = small_task(
        goal=(2.0, 0.0, 8.0), current=NoCurrent(), domain_low=(-6, -6, -2), domain_high=(8, 6, 10)
    )
    result = reference_time(task, cells=(0.5,), stencils=(98,))
    vertical = SPEED * math.sin(task.max_pitch)
    optimum = 8.0 / vertical
    assert result.success
    assert optimum - 0.02 / vertical <= result.time <= 1.01 * optimum
    assert result.time < result.lattice[0].time


def replay(task: Task, result: ReferenceResult) -> dict[str, Any]:
    (ep,) = rollout(ReferencePlanner(result=result), AUVEnv(task), [0])
    return ep.info


@pytest.mark.parametrize("which", ["uniform", "sphere"])
def test_replay_in_env_reaches_goal_in_claimed_time(
    which: str, uniform_result: ReferenceResult, sphere_result: ReferenceResult
) -> None:
    task, result = (
        (small_task(), uniform_result) if which == "uniform" else (sphere_task(), sphere_result)
    )
    info = replay(task, result)
    assert info["success"] and not info["collision"]
    assert info["time"] == pytest.approx(result.time, abs=1e-9)
    assert info["min_clearance"] > 0.09


def test_rate_limited_replay(sphere_result: ReferenceResult) -> None:
    # The default vehicle turns at 1 rad/s: it still reaches the goal around the sphere, a
    # little later than the point mass (it starts pointing at the goal and turns onto the path).
    task = sphere_task(max_rate=1.0)
    info = replay(task, sphere_result)
    assert info["success"] and not info["collision"]
    assert sphere_result.time < info["time"] < 1.05 * sphere_result.time


def test_planner_computes_the_same_reference(sphere_result: ReferenceResult) -> None:
    task = sphere_task()
    planner = ReferencePlanner(cells=(0.5,), stencils=(26,), margin=0.1)
    scene = task.sample(np.random.default_rng(0))
    planner.reset(task, seed=1, scene=scene)
    assert planner.reference.waypoints == sphere_result.waypoints
    assert planner.reference.time == sphere_result.time
    with pytest.raises(TypeError, match="marg"):
        ReferencePlanner(marg=0.1)
    with pytest.raises(ValueError, match="another scene"):
        ReferencePlanner(result=sphere_result).reset(small_task(), scene=small_task().sample(None))


def test_result_json_round_trip(sphere_result: ReferenceResult) -> None:
    text = sphere_result.to_json()
    back = ReferenceResult.from_dict(json.loads(text))
    assert back == sphere_result
    assert back.lattice_time(0.5, 26) == sphere_result.lattice[0].time


def test_unreachable_within_the_time_limit() -> None:
    result = reference_time(small_task(time_limit=1.0), cells=(1.0,), stencils=(26,))
    assert not result.success and result.time == math.inf and result.waypoints == []
    assert ReferenceResult.from_dict(result.to_dict()).time == math.inf


def test_heave_is_rejected() -> None:
    with pytest.raises(ValueError, match="heave"):
        reference_time(small_task(heave=0.1))


def test_follow_action_on_coincident_waypoints_holds_the_heading() -> None:
    """A vehicle on its target waypoint whose segment has zero length (coincident waypoints) used
    to aim along a zero vector (Random-v0 seed 1000002 crashed the reference): it now holds its
    heading, which in still water is the zero action."""
    from auvbench.baselines.reference.refine import follow_action
    from auvbench.envs.tasks import make_task

    task = make_task("GNRON", current=NoCurrent())
    p = np.array([3.0, 4.0, 5.0])
    waypoints = np.stack([p - [6.0, 0.0, 0.0], p, p])  # a goal repeated, as padding makes it
    state = np.array([[*p, 0.2, -0.7]])
    action, target, feasible = follow_action(
        state, np.zeros((1, 3)), waypoints, np.array([2]), task
    )
    assert target.tolist() == [2]
    assert np.all(np.isfinite(action)) and feasible.all()
    np.testing.assert_allclose(action, 0.0, atol=1e-9)


def test_reference_runs_on_the_random_scene_that_crashed_it() -> None:
    from auvbench.experiments.evaluate import evaluate
    from auvbench.experiments.registry import make_planner

    (row,) = evaluate(make_planner("reference"), "auvbench/Random-v0", [1_000_002])
    assert row["seed"] == 1_000_002 and row["steps"] > 0


# ---------------------------------------------------------------------------------------------
# What makes the reference fast, and flyable
# ---------------------------------------------------------------------------------------------


def jet_lattice(cell: float = 0.5) -> tuple[lat_mod.Lattice, float]:
    """The strong-jet lattice of the brute-force test, and its horizon."""
    task = small_task(
        goal=(4.0, 3.0, 1.0),
        current=MeanderingJet(y0=1.5, length_scale=1.5, peak_speed=1.0),
        obstacles=(Sphere((2.0, 1.5, 0.5), 0.7),),
        domain_low=(-1.0, -1.0, -1.0),
        domain_high=(5.0, 4.0, 2.0),
        max_pitch=1.0,
    )
    scene = task.sample(np.random.default_rng(0))
    horizon = task.episode_time_limit(scene)
    coarse = lat_mod.coarse_grids(scene, task.domain_low, task.domain_high, horizon)
    return lat_mod.Lattice(scene, task.domain_low, task.domain_high, cell, 0.1, coarse), horizon


def test_the_98_stencil_heuristic_serves_the_26_stencil_search() -> None:
    # search_lattices computes one heuristic per cell, for the largest stencil: it must stay a
    # lower bound for the 26-stencil lattice, whose search then equals plain Dijkstra.
    lattice, horizon = jet_lattice()
    h = lat_mod.heuristic(lattice, stencil(98), SPEED, horizon, 0.5 * math.sqrt(12))
    t_goal, _, _, _ = lat_mod.search(lattice, 26, SPEED, 1.0, horizon, h)
    assert t_goal == pytest.approx(brute_force(lattice, 26, horizon), rel=1e-9)


@pytest.mark.expensive
def test_tube_lattices_bound_the_full_lattices_and_equal_them_when_wide() -> None:
    task = sphere_task()
    scene = task.sample(np.random.default_rng(0))
    low, high = np.asarray(task.domain_low), np.asarray(task.domain_high)
    horizon = task.episode_time_limit(scene)
    args = (SPEED, 1.0, 0.1, horizon)
    full = lat_mod.search_lattices(scene, low, high, (1.0, 0.5, 0.25), (98,), *args, ())
    narrow = lat_mod.search_lattices(scene, low, high, (1.0,), (98,), *args, (0.6, 0.4)).tubes
    wide = lat_mod.search_lattices(scene, low, high, (1.0,), (98,), *args, (30.0, 30.0)).tubes
    assert [r.cell for r in narrow] == [r.cell for r in wide] == [0.5, 0.25]
    for i, exact in enumerate(full.records[1:]):
        assert exact.time * (1 - 1e-12) <= narrow[i].time < math.inf
        assert narrow[i].nodes < wide[i].nodes == exact.nodes
        assert wide[i].time == pytest.approx(exact.time, rel=1e-12)


def fake_replay(time: list[float], ok: list[bool]) -> Any:
    from auvbench.baselines.reference.refine import Replay

    n = len(time)
    return Replay(
        time=np.asarray(time),
        success=np.asarray(ok),
        collision=~np.asarray(ok),
        min_clearance=np.full(n, 0.1),
        path_length=np.zeros(n),
        trajectories=[],
    )


def test_flights_prefer_a_rate_limited_flyable_path_within_tolerance() -> None:
    from auvbench.baselines.reference.flight import RATE_TOLERANCE, Flights

    flights = Flights(paths=[np.zeros((2, 3))] * 4, zermelo=[0.0] * 4)
    # Point-mass times; the fastest (0) the rate-limited vehicle cannot fly.
    within = 20.0 * (1 + 0.5 * RATE_TOLERANCE)
    flights.point = [fake_replay([20.0, within, 20.0 * (1 + 2 * RATE_TOLERANCE), 19.0],
                                 [True, True, True, False])]  # fmt: skip
    flights.rate = [fake_replay([30.0, 21.0, 21.0, 21.0], [False, True, True, True])]
    assert flights.pick() == 1 and flights.point_time(1) == within
    # Nothing flyable within the tolerance: the fastest point-mass success is kept.
    flights.rate = [fake_replay([30.0, 21.0, 21.0, 21.0], [False, False, True, True])]
    assert not flights.flyable().any() and flights.pick() == 0
    # Without a rate limit the fastest point-mass success wins; a failed one never does.
    flights.rate = []
    assert flights.pick() == 0 and flights.point_time(3) == math.inf


def test_rate_limited_task_gets_a_path_its_vehicle_flies() -> None:
    # The tangent path around the sphere, flown by the default 1 rad/s vehicle: the result
    # records that replay, and the path it hands to the env is one that vehicle flies.
    result = reference_time(sphere_task(max_rate=1.0), cells=(1.0, 0.5), stencils=(26, 98))
    rl = result.rate_limited
    assert rl is not None and rl["success"] and not rl["collision"]
    info = replay(sphere_task(max_rate=1.0), result)
    assert info["success"] and not info["collision"]
    assert info["time"] == pytest.approx(rl["time"], abs=1e-9)


def test_records_of_the_previous_version_still_load(sphere_result: ReferenceResult) -> None:
    old = sphere_result.to_dict()
    old.pop("tubes")
    back = ReferenceResult.from_dict(old)
    assert back.tubes == [] and back.time == sphere_result.time


@pytest.mark.parametrize("seed", [1_000_003, 1_000_011, 7, 123_456])
def test_reference_runs_on_random_scenes(seed: int) -> None:
    # Evaluation seeds (1_000_000 +) and training-range seeds of the procedural task.
    from auvbench.experiments.evaluate import evaluate
    from auvbench.experiments.registry import make_planner

    records: dict[int, dict[str, Any]] = {}
    (row,) = evaluate(make_planner("reference"), "auvbench/Random-v0", [seed], records=records)
    assert row["seed"] == seed and row["steps"] > 0
    ref = ReferenceResult.from_dict(records[seed])
    assert ref.success and math.isfinite(ref.time) and 0.0 <= ref.remaining_error < 0.1


class _CrossBand:
    """A cross-current of 5 m/s (faster than the vehicle) in the band |x - 1| < 0.1 only."""

    def velocity(self, positions: np.ndarray, t: Any, phase: Any = None) -> np.ndarray:
        v = np.zeros((len(positions), 3))
        v[np.abs(positions[:, 0] - 1.0) < 0.1, 1] = 5.0
        return v


def test_shortcut_takes_a_lattice_edge_that_only_the_fine_integration_finds_infeasible() -> None:
    # The search times an edge with one midpoint substep (here at x = 0 and x = 2, both outside
    # the band), the shortcut re-times it in substeps of SUBSTEP (one lands in the band: inf).
    # It used to raise "lattice edge infeasible on re-integration" (UTrap hard validation scene
    # 2000029, UTrap medium gyre test scene 1000002); it now keeps the edge as the search timed
    # it, and the env replay decides.
    from types import SimpleNamespace

    from auvbench.baselines.reference.refine import shortcut

    field = _CrossBand()
    a, b = np.array([[0.0, 0.0, 0.0]]), np.array([[4.0, 0.0, 0.0]])
    assert math.isfinite(segment_time(field, a, b, np.zeros(1), 1.5, None, 1)[0])
    assert not math.isfinite(segment_time(field, a, b, np.zeros(1), 1.5, None, 16)[0])
    scene = SimpleNamespace(current=field, packed=pack(()))
    waypoints, times = shortcut(scene, np.vstack([a, b]), 1.5, math.radians(60.0), 0.1)
    assert np.array_equal(waypoints, np.vstack([a, b]))
    assert times[1] == segment_time(field, a, b, np.zeros(1), 1.5, math.radians(60.0), 1)[0]
