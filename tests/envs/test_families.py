"""The task families' generators: every scene meets its family's and level's stated
properties, the same seed gives the same scene, the current regimes are as strong along the
route as stated, and the goal is reachable (free space connected on a grid)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage

from auvbench.envs.current_regimes import AREA_HIGH, AREA_LOW, REGIMES, route_strength
from auvbench.envs.families import (
    AREA_MARGIN,
    CROSSING,
    FAMILIES,
    LEVELS,
    OOD_LEVEL,
    PAPER_CUP,
    PAPER_WALL,
    START_CLEARANCE,
    ClutterParams,
    GNRONParams,
    UTrapParams,
    bounding_gap,
    draw_route,
    family_params,
    generate_scene,
)
from auvbench.envs.obstacles import Cuboid, Sphere, UShape, pack, segment_hits, signed_distance
from auvbench.envs.splits import DOMAIN_HIGH, DOMAIN_LOW, make_scene, scene_hash
from auvbench.envs.tasks import Scene

ALL_LEVELS = (*LEVELS, OOD_LEVEL)
CASES = [(f, lv) for f in FAMILIES for lv in ALL_LEVELS]
N = 25  # scenes per family and level
TOL = 1e-9


def _scenes(family: str, level: str, regime: str = "paper-jet", n: int = N) -> list[Scene]:
    return [make_scene(family, level, regime, seed) for seed in range(n)]


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    c = float(a @ b / np.linalg.norm(a) / np.linalg.norm(b))
    return math.degrees(math.acos(min(1.0, max(-1.0, c))))


def _clearance(ob, p) -> float:
    return float(ob.signed_distance(np.asarray([p], dtype=float))[0])


@pytest.mark.parametrize(("family", "level"), CASES)
def test_every_scene_is_valid(family: str, level: str) -> None:
    lo, hi = np.asarray(AREA_LOW) + AREA_MARGIN, np.asarray(AREA_HIGH) - AREA_MARGIN
    for scene in _scenes(family, level):
        start, goal = np.asarray(scene.start), np.asarray(scene.goal)
        for p in (start, goal):
            assert np.all(p >= lo - TOL) and np.all(p <= hi + TOL)
        # the route crosses y = 0, where the jets flow
        assert start[1] * goal[1] < 0 and min(abs(start[1]), abs(goal[1])) >= CROSSING
        assert all(_clearance(ob, start) >= START_CLEARANCE for ob in scene.obstacles)
        goal_needs = START_CLEARANCE if family != "GNRON" else 0.0
        assert all(_clearance(ob, goal) > goal_needs for ob in scene.obstacles)
        for ob in scene.obstacles:  # inside the domain box (bounding sphere)
            c, r = np.asarray(ob.centroid), ob.bounding_radius
            assert np.all(c - r > DOMAIN_LOW) and np.all(c + r < DOMAIN_HIGH)
        for i, a in enumerate(scene.obstacles):  # pairwise apart: free space connected
            for b in scene.obstacles[i + 1 :]:
                assert bounding_gap(a, b) > 0.0
        assert abs(scene.theta0) <= math.radians(55.0) + TOL


@pytest.mark.parametrize("level", ALL_LEVELS)
def test_gnron_goal_at_the_stated_clearance_and_side(level: str) -> None:
    p = family_params("GNRON", level)
    assert isinstance(p, GNRONParams)
    kinds = set()
    for scene in _scenes("GNRON", level):
        target, others = scene.obstacles[0], scene.obstacles[1:]
        goal, start = np.asarray(scene.goal), np.asarray(scene.start)
        gap = _clearance(target, goal)
        assert p.clearance[0] - 1e-9 <= gap <= p.clearance[1] + 1e-9, gap
        # the target is the goal's nearest obstacle
        assert all(_clearance(ob, goal) >= START_CLEARANCE for ob in others)
        side = _angle(np.asarray(target.centroid) - goal, goal - start)
        assert p.side_angle[0] - 1e-6 <= side <= p.side_angle[1] + 1e-6, side
        if isinstance(target, Sphere):
            size = target.radius
            if p.side_angle[0] >= 150.0 and size > p.clearance[1]:
                # behind the goal as seen from the start: the straight route runs into it
                assert segment_hits(pack((target,)), start[None], goal[None])[0]
        else:
            assert isinstance(target, Cuboid)
            size = max(target.half_extents)
        assert p.target_size[0] - TOL <= size <= p.target_size[1] + TOL
        assert p.others[0] <= len(others) <= p.others[1]
        kinds.add(type(target))
    assert kinds == {Sphere, Cuboid}  # spheres and cuboids of varied size


@pytest.mark.parametrize("level", ALL_LEVELS)
def test_utrap_cups_size_mouth_and_place(level: str) -> None:
    p = family_params("UTrap", level)
    assert isinstance(p, UTrapParams)
    for scene in _scenes("UTrap", level):
        start, goal = np.asarray(scene.start), np.asarray(scene.goal)
        cups = scene.obstacles
        assert len(cups) == p.cups and all(isinstance(c, UShape) for c in cups)
        for cup in cups:
            dims = np.array([cup.inner_width, cup.inner_height, cup.inner_depth]) / PAPER_CUP
            assert p.scale[0] * 0.9 - TOL <= dims.min() and dims.max() <= p.scale[1] * 1.1 + TOL
            mouth = _angle(np.asarray(cup.opening), start - goal)
            assert p.mouth_angle[0] - 1e-6 <= mouth <= p.mouth_angle[1] + 1e-6, mouth
            # the cavity's centre lies on the straight route, between start and goal
            cavity = np.asarray(cup.center) + 0.5 * PAPER_WALL * np.asarray(cup.opening)
            assert cup.contains_in_envelope(cavity[None])[0]
            s = float((cavity - start) @ (goal - start) / np.sum((goal - start) ** 2))
            lo, hi = p.position if p.cups == 1 else (0.2, 0.8)
            assert lo - TOL <= s <= hi + TOL, s
            off_line = np.linalg.norm(cavity - start - s * (goal - start))
            assert off_line < 1e-9


def test_steep_routes_are_steep_and_cross_the_jet() -> None:
    rng = np.random.default_rng(3)
    for _ in range(100):
        a, b = draw_route(rng, 18.0, steep=True)
        d = b - a
        elevation = math.degrees(math.atan2(abs(d[2]), math.hypot(d[0], d[1])))
        assert 40.0 <= elevation <= 55.0 and a[1] * b[1] < 0 and np.linalg.norm(d) >= 18.0


def _segment_distance(c: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    s = float((c - a) @ (b - a) / np.sum((b - a) ** 2))
    return s, float(np.linalg.norm(c - a - s * (b - a)))


@pytest.mark.parametrize("level", ALL_LEVELS)
def test_clutter_density_gaps_and_mixed_shapes(level: str) -> None:
    p = family_params("Clutter", level)
    assert isinstance(p, ClutterParams)
    kinds: set[type] = set()
    rng = np.random.default_rng(0)
    for scene in _scenes("Clutter", level):
        start, goal = np.asarray(scene.start), np.asarray(scene.goal)
        length = float(np.linalg.norm(goal - start))
        n = len(scene.obstacles)
        assert p.count(p.density[0], length) <= n <= p.count(p.density[1], length)
        on_route = 0
        cups = [ob for ob in scene.obstacles if isinstance(ob, UShape)]
        assert p.cups[0] <= len(cups) <= p.cups[1]
        for cup in cups:  # a trap in the field: size, mouth towards the approach, on the route
            dims = np.array([cup.inner_width, cup.inner_height, cup.inner_depth]) / PAPER_CUP
            assert p.cup_scale[0] * 0.9 - TOL <= dims.min() <= dims.max() <= p.cup_scale[1] * 1.1
            mouth = _angle(np.asarray(cup.opening), start - goal)
            assert p.cup_mouth_angle[0] - 1e-6 <= mouth <= p.cup_mouth_angle[1] + 1e-6, mouth
            cavity = np.asarray(cup.center) + 0.5 * PAPER_WALL * np.asarray(cup.opening)
            s, r = _segment_distance(cavity, start, goal)
            assert 0.3 - TOL <= s <= 0.7 + TOL and r < 1e-9
        for ob in scene.obstacles:
            if isinstance(ob, UShape):
                kinds.add(UShape)
                continue
            s, r = _segment_distance(np.asarray(ob.centroid), start, goal)
            assert 0.0 <= s <= 1.0 and r <= p.corridor_radius + TOL
            if r < 1e-9:  # centred on the route (a random centre is never exactly on it)
                assert 0.15 - TOL <= s <= 0.85 + TOL
                on_route += 1
            kinds.add(type(ob))
        assert p.on_route[0] <= on_route <= p.on_route[1], on_route
        if on_route:  # the straight route is blocked
            assert segment_hits(scene.packed, start[None], goal[None])[0]
        # the true gap (surface points of one obstacle against the others' distance)
        for i, ob in enumerate(scene.obstacles):
            others = scene.obstacles[:i] + scene.obstacles[i + 1 :]
            if not others:
                continue
            pts = np.asarray(ob.centroid) + rng.normal(0.0, 3.0, (64, 3))
            surface = ob.closest_point(pts)
            assert signed_distance(pack(others), surface).min() >= p.min_gap - 1e-9
    expected = {Sphere} if p.cuboid_fraction == 0 else {Sphere, Cuboid}
    assert kinds == (expected | {UShape} if p.cups[0] else expected)


def test_levels_grow_harder_and_ood_lies_outside_the_training_ranges() -> None:
    g = {lv: family_params("GNRON", lv) for lv in ALL_LEVELS}
    u = {lv: family_params("UTrap", lv) for lv in ALL_LEVELS}
    c = {lv: family_params("Clutter", lv) for lv in ALL_LEVELS}
    assert [g[lv].clearance[1] for lv in LEVELS] == sorted(
        (g[lv].clearance[1] for lv in LEVELS), reverse=True
    )
    assert g["ood"].clearance[1] <= min(g[lv].clearance[0] for lv in LEVELS)
    assert g["ood"].target_size[0] >= max(g[lv].target_size[1] for lv in LEVELS)
    assert u["ood"].scale[0] >= max(u[lv].scale[1] for lv in LEVELS)
    assert u["ood"].mouth_angle[0] >= max(u[lv].mouth_angle[1] for lv in LEVELS)
    assert u["hard"].cups == 2
    # from medium up the blind straight route meets the obstacles: GNRON's target lies behind
    # the goal, Clutter has obstacles centred on the route
    for lv in ("medium", "hard"):
        assert g[lv].side_angle[0] >= 150.0 and g[lv].target_size[0] > g[lv].clearance[1]
        assert c[lv].on_route[0] >= 2
    assert [c[lv].on_route[1] for lv in LEVELS] == sorted(c[lv].on_route[1] for lv in LEVELS)
    # easy cups are smaller and farther along the route than medium ones
    assert u["easy"].scale[1] <= u["medium"].scale[0]
    assert u["easy"].position[0] > u["medium"].position[0]
    assert [c[lv].density[0] for lv in LEVELS] == sorted(c[lv].density[0] for lv in LEVELS)
    assert c["ood"].density[0] >= max(c[lv].density[1] for lv in LEVELS)
    assert c["ood"].min_gap < min(c[lv].min_gap for lv in LEVELS)
    assert c["hard"].min_gap == 3.0  # the turning diameter 2 * 1.5 m/s / 1 rad/s
    # only the hard level has a cup among its obstacles
    assert [c[lv].cups for lv in ALL_LEVELS] == [(0, 0), (0, 0), (1, 1), (0, 0)]


@pytest.mark.parametrize(("family", "level"), CASES)
def test_same_seed_same_scene_and_geometry_shared_by_regimes(family: str, level: str) -> None:
    a = make_scene(family, level, "jet-0.7", 7)
    assert a == make_scene(family, level, "jet-0.7", 7)
    assert scene_hash(a) == scene_hash(make_scene(family, level, "jet-0.7", 7))
    assert scene_hash(a) != scene_hash(make_scene(family, level, "jet-0.7", 8))
    for regime in REGIMES:
        b = make_scene(family, level, regime, 7)
        assert (b.start, b.goal, b.obstacles) == (a.start, a.goal, a.obstacles)
        assert (b.theta0, b.psi0) == (a.theta0, a.psi0)
        assert b.current.same_but_phase(REGIMES[regime].field) if regime != "still" else True
        assert scene_hash(b) != scene_hash(a) or regime == "jet-0.7"
        # the per-process geometry cache gives what the seed's own generator draws, the
        # current's phase included
        box = (DOMAIN_LOW, DOMAIN_HIGH)
        fresh = generate_scene(family, level, REGIMES[regime], 7, box, np.random.default_rng(7))
        assert fresh == b and scene_hash(fresh) == scene_hash(b)


@pytest.mark.parametrize("regime", sorted(REGIMES))
def test_current_strength_along_the_route_is_as_stated(regime: str) -> None:
    lo, hi = REGIMES[regime].route_strength
    values = []
    for family in FAMILIES:
        for level in ALL_LEVELS:
            for scene in _scenes(family, level, regime, n=10):
                strength = route_strength(scene.current, scene.start, scene.goal)
                assert lo <= strength <= hi, (family, level, strength)
                values.append(strength)
    if regime.startswith("jet-"):  # the peak ratio orders the regimes
        ratio = float(regime.split("-")[1])
        assert max(values) <= ratio + 1e-9


def test_strongest_jet_outruns_the_vehicle_on_every_route() -> None:
    # jet-1.1: somewhere on every route the current is faster than the vehicle (1.5 m/s), so
    # velocity synthesis is infeasible there for some directions; jet-0.7 never is
    for seed in range(10):
        peaks = {}
        for regime in ("jet-1.1", "jet-0.7"):
            scene = make_scene("Clutter", "easy", regime, seed)
            a, b = np.asarray(scene.start), np.asarray(scene.goal)
            pts = a + np.linspace(0, 1, 801)[:, None] * (b - a)
            peaks[regime] = max(
                float(np.linalg.norm(scene.current.velocity(pts, t), axis=1).max())
                for t in np.linspace(0.0, 40.0, 9)
            )
        assert peaks["jet-1.1"] > 1.5 > peaks["jet-0.7"], (seed, peaks)


def _reachable(scene: Scene, cell: float = 0.5) -> bool:
    """Start and goal joined through free grid cells (centre farther than a half-diagonal from
    every obstacle, so the whole cell is free), the goal within 1.5 m of a free cell that it
    sees along a free segment."""
    lo, hi = np.asarray(DOMAIN_LOW) + 1.0, np.asarray(DOMAIN_HIGH) - 1.0
    axes = [np.arange(a, b, cell) for a, b in zip(lo, hi, strict=True)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    pts = grid.reshape(-1, 3)
    packed = pack(scene.obstacles)
    free = (signed_distance(packed, pts) > 0.5 * math.sqrt(3) * cell).reshape(grid.shape[:3])
    labels, _ = ndimage.label(free)
    flat = labels.reshape(-1)

    def component(p: np.ndarray) -> set[int]:
        near = np.linalg.norm(pts - p, axis=1) < 1.5
        ids = set()
        for k in np.flatnonzero(near & (flat > 0)):
            if not segment_hits(scene.packed, p[None], pts[k][None])[0]:
                ids.add(int(flat[k]))
        return ids

    return bool(component(np.asarray(scene.start)) & component(np.asarray(scene.goal)))


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("level", ["hard", OOD_LEVEL])
def test_goal_reachable_in_principle(family: str, level: str) -> None:
    for seed in range(2):
        assert _reachable(make_scene(family, level, "still", seed)), seed


def test_reachability_check_catches_an_enclosed_goal() -> None:
    # the oracle above can fail: a cup closed by a plate over its mouth encloses its cavity
    cup = UShape(center=(15.0, 8.0, 10.0), opening=(-1.0, 0.0, 0.0), inner_width=4.0,
                 inner_height=4.0, inner_depth=4.0, wall=0.5)  # fmt: skip
    plate = Cuboid((12.5, 8.0, 10.0), (0.5, 3.0, 3.0))
    goal = (15.0, 8.0, 10.0)
    start = (5.0, -10.0, 10.0)
    field = REGIMES["still"].field
    assert not _reachable(Scene(start, goal, 0.0, 0.0, (cup, plate), field))
    assert _reachable(Scene(start, goal, 0.0, 0.0, (cup,), field))


def test_clutter_surrounds_its_cup_gap_to_the_outer_box() -> None:
    """At hard the clutter keeps the level's gap from the cup's outer box, not from its
    bounding sphere: obstacles stand inside that sphere (round the cup), none in the box."""
    p = family_params("Clutter", "hard")
    near = 0
    for scene in _scenes("Clutter", "hard"):
        cup = next(ob for ob in scene.obstacles if isinstance(ob, UShape))
        for ob in scene.obstacles:
            if ob is cup:
                continue
            local = (np.asarray(ob.centroid) - np.asarray(cup.center)) @ cup.frame
            outside = np.maximum(np.abs(local) - cup.outer_half_extents, 0.0)
            assert float(np.linalg.norm(outside)) - ob.bounding_radius >= p.min_gap - 1e-9
            near += bounding_gap(ob, cup) < p.min_gap
    assert near > 0
