"""Task families: seeded generators of whole scenes, one family per paper task, with levels.

A family draws start, goal, initial heading and obstacles over the whole area
(:data:`~auvbench.envs.current_regimes.AREA_LOW` to ``AREA_HIGH``, 30 x 30 x 20 m) from one
scene seed; the parameters of each family and level are data (a frozen dataclass). Levels are
defined by these parameters only, never by any method's outcome. ``ood`` is a fourth parameter
set per family whose ranges lie outside the union of the three training levels (its scenes form
the out-of-distribution test split, :mod:`auvbench.envs.splits`).

Every route crosses the line ``y = 0`` (start and goal lie on opposite sides of it, at least
:data:`CROSSING` m away), where the jets of the current regimes flow; the geometry of a seed is
the same in every current regime (the current's phase is drawn after it).

Every scene is valid: start and goal inside the area and at least :data:`START_CLEARANCE` m from
every obstacle (the goal of a GNRON scene at its stated clearance from the target obstacle and
at least that far from every other one), obstacles inside the domain box, and the obstacles
pairwise apart by a positive gap (bounding spheres; the walls of a cup form one obstacle), so
the free space, the complement of disjoint convex bodies and open cups, is connected: the goal
is reachable by a path in principle (the tests check it on a grid).

GNRON family (goal next to an obstacle):

| level | clearance of the goal, m | target size, m | side angle, deg | other obstacles |
|---|---|---|---|---|
| easy | 0.6-1.0 | 0.5-1.0 | 0-90 | 0 |
| medium | 0.3-0.6 | 0.8-1.5 | 150-180 | 0-3 |
| hard | 0.1-0.3 | 1.0-2.0 | 150-180 | 2-5 |
| ood | 0.05-0.1 | 2.0-3.0 | 120-180 | 3-6 |

The target is a sphere (radius in the size range) or, with probability 0.4, an oriented cuboid
(largest half extent in the size range); the side angle is between the approach (start to goal)
and the direction from the goal to the target: 0 puts the target beyond the goal, 180 between
start and goal (the paper's GNRON scene: 153 deg, clearance 0.72 m, radius 0.5 m). From
medium up the target lies behind the goal as seen from the start (150-180 deg, target larger
than the clearance), so the straight route runs into it: an obstacle-blind goal-seeker fails.

U-trap family (cups of the paper's size 4 x 4 x 4 m, wall 0.3 m, scaled):

| level | cups | scale | mouth angle, deg | steep routes | cavity along the route |
|---|---|---|---|---|---|
| easy | 1 | 0.75-1.0 | 0-15 | 0 | 60-80% |
| medium | 1 | 1.0-2.0 | 0-40 | 25% | 50-80% |
| hard | 2 | 1.0-2.0 | 0-45 | 25% | 20-40%, 60-80% |
| ood | 1 | 2.5-3.0 | 45-60 | 50% | 30-70% |

The mouth angle is between the cup's opening direction and the direction back along the route
(0: the mouth faces the approach); the cavity's centre lies on the straight route at the fraction of
its length as the table says (a cup near the start leaves the vehicle less room to turn
after its random initial heading). A steep route descends or climbs at
40-55 deg (the pitch limit is 60 deg): the vertical approach.

Clutter family (spheres and cuboids in a cylinder of radius 8 m round the route):

| level | density, per 1000 m^3 | smallest gap, m | cuboid share | on the route | cups |
|---|---|---|---|---|---|
| easy | 0.4-0.8 | 6.0 | 0 | 0 | 0 |
| medium | 1.2-1.8 | 4.5 | 0.3 | 2-3 | 0 |
| hard | 1.6-2.2 | 3.0 | 0.5 | 2-4 | 1 |
| ood | 3.0-3.5 | 2.5 | 0.5 | 3-5 | 0 |

The count is the density times the cylinder's volume, rounded; the gap between any two
obstacles' bounding spheres (a cup's outer box) is at least the level's smallest gap (3 m is
the vehicle's turning diameter, 2 speed / max_rate). Spheres have radii 0.5-1.5 m, cuboids
half extents 0.3-1.0 m. "On the route": that many of the obstacles are centred on the straight
start-goal line (at 15-85% of its length), so from medium up the straight route is blocked. At
hard one of the obstacles is a cup of 1.2-1.8x the paper's size, its cavity on the route at
30-70% of its length and its mouth within 45 deg of the approach (:func:`draw_cup`, as the
U-trap family's): a cluttered field with a trap in it. (Without the cup, at densities up to 2.8
per 1000 m^3 and 3 m gaps, every scripted planner solved every hard scene, and with a cup of
0.6-0.9x the family agents did; docs/paper-notes.md has the calibrations.)
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from auvbench.envs._validate import check_fields
from auvbench.envs.current_regimes import AREA_HIGH, AREA_LOW, CurrentRegime
from auvbench.envs.exact import dot3, norm3
from auvbench.envs.obstacles import (
    Cuboid,
    Obstacle,
    Sphere,
    UShape,
    euler_to_rotation,
    half_diagonal,
)
from auvbench.envs.tasks import Scene, heading_towards

FloatArray = np.ndarray

#: Family names (each crossed with :data:`LEVELS` and the current regimes).
FAMILIES: tuple[str, ...] = ("GNRON", "UTrap", "Clutter")
#: Difficulty levels of the training, validation and test splits.
LEVELS: tuple[str, ...] = ("easy", "medium", "hard")
#: The out-of-distribution parameter set of each family (test split only).
OOD_LEVEL = "ood"
#: Half-width of the band round ``y = 0`` that start and goal stay out of, m (routes cross it).
CROSSING = 5.0
#: Smallest distance from start (and, except the GNRON goal, goal) to any obstacle, m: the
#: vehicle's turning diameter, so a start heading away from the goal can still turn.
START_CLEARANCE = 3.0
#: Margin of start and goal from the faces of the area, m.
AREA_MARGIN = 1.0
#: Half-width of the initial heading's draw round the bearing of the goal, rad.
HEADING_SPREAD = math.pi / 2
#: Half-width of the initial pitch's draw round the elevation of the goal, rad.
PITCH_SPREAD = 0.25
#: Largest initial pitch, rad (below the vehicle's 60 deg limit).
MAX_START_PITCH = math.radians(55.0)
#: Draws of a scene's layout before a generator gives up (never reached for the shipped levels).
MAX_DRAWS = 2000
#: The paper's cup: inner width, height and depth, m (tasks.utrap), and wall thickness, m.
PAPER_CUP = 4.0
PAPER_WALL = 0.3


def _check_range(owner: str, name: str, value: tuple[float, float], low: float = 0.0) -> None:
    """Raise ``ValueError`` naming ``owner.name`` unless ``low <= value[0] <= value[1]``."""
    if not low <= value[0] <= value[1]:
        raise ValueError(f"{owner}.{name} must be a range {low} <= low <= high, got {value}")


@dataclass(frozen=True)
class GNRONParams:
    """Parameters of the GNRON family at one level."""

    clearance: tuple[float, float]
    """Range of the goal's distance from the target obstacle's surface, m."""
    target_size: tuple[float, float]
    """Range of the target's radius (sphere) or largest half extent (cuboid), m."""
    side_angle: tuple[float, float]
    """Range of the angle between the approach and the goal-to-target direction, deg."""
    others: tuple[int, int]
    """Range [low, high] (inclusive) of the number of other obstacles."""
    cuboid_probability: float = 0.4
    """Probability that the target (and each other obstacle) is a cuboid."""
    other_gap: float = 3.0
    """Smallest gap between the bounding spheres of any two obstacles, m."""
    min_distance: float = 15.0
    """Smallest start-goal distance, m."""

    def __post_init__(self) -> None:
        check_fields(self)
        for name in ("clearance", "target_size", "side_angle", "others"):
            _check_range("GNRONParams", name, getattr(self, name))
        if self.side_angle[1] > 180.0:
            raise ValueError(f"GNRONParams.side_angle must lie in [0, 180], {self.side_angle}")


@dataclass(frozen=True)
class UTrapParams:
    """Parameters of the U-trap family at one level."""

    cups: int
    """Number of cups (1 or 2)."""
    scale: tuple[float, float]
    """Range of the cup's size as a multiple of the paper's 4 m cavity."""
    mouth_angle: tuple[float, float]
    """Range of the angle between the opening and the direction back along the route, deg."""
    steep_probability: float
    """Probability of a steep route (40-55 deg elevation, the vertical approach)."""
    min_distance: float = 18.0
    """Smallest start-goal distance, m."""
    position: tuple[float, float] = (0.3, 0.7)
    """Range of the cavity centre's place along the straight route, as a fraction of its
    length from the start (one cup; two cups take 0.2-0.4 and 0.6-0.8)."""

    def __post_init__(self) -> None:
        check_fields(self)
        _check_range("UTrapParams", "position", self.position)
        if self.position[1] > 1.0:
            raise ValueError(f"UTrapParams.position must lie in [0, 1], got {self.position}")
        if self.cups not in (1, 2):
            raise ValueError(f"UTrapParams.cups must be 1 or 2, got {self.cups!r}")
        _check_range("UTrapParams", "scale", self.scale, 0.1)
        _check_range("UTrapParams", "mouth_angle", self.mouth_angle)
        if not 0.0 <= self.steep_probability <= 1.0:
            raise ValueError("UTrapParams.steep_probability must be in [0, 1]")


@dataclass(frozen=True)
class ClutterParams:
    """Parameters of the Clutter family at one level."""

    density: tuple[float, float]
    """Range of obstacles per 1000 m^3 of the cylinder round the route."""
    min_gap: float
    """Smallest gap between the bounding spheres of any two obstacles, m."""
    cuboid_fraction: float
    """Probability that an obstacle is a cuboid."""
    corridor_radius: float = 8.0
    """Radius of the cylinder round the straight route that holds the obstacles, m."""
    sphere_radius: tuple[float, float] = (0.5, 1.5)
    """Range of sphere radii, m."""
    half_extent: tuple[float, float] = (0.3, 1.0)
    """Range of cuboid half extents, m."""
    min_distance: float = 25.0
    """Smallest start-goal distance, m."""
    on_route: tuple[int, int] = (0, 0)
    """Range [low, high] (inclusive) of the obstacles (of the count) centred on the straight
    route, at 15-85% of its length: the route is blocked there."""
    cups: tuple[int, int] = (0, 0)
    """Range [low, high] (inclusive) of cups among the obstacles (of the count), each with its
    cavity on the straight route at 30-70% of its length (:func:`draw_cup`)."""
    cup_scale: tuple[float, float] = (0.6, 0.9)
    """Range of a cup's size as a multiple of the paper's 4 m cavity."""
    cup_mouth_angle: tuple[float, float] = (0.0, 45.0)
    """Range of the angle between a cup's opening and the direction back along the route, deg."""

    def __post_init__(self) -> None:
        check_fields(self)
        for name in ("density", "sphere_radius", "half_extent", "on_route", "cups"):
            _check_range("ClutterParams", name, getattr(self, name))
        _check_range("ClutterParams", "cup_scale", self.cup_scale, 0.1)
        _check_range("ClutterParams", "cup_mouth_angle", self.cup_mouth_angle)
        if not self.min_gap > 0.0:
            raise ValueError(f"ClutterParams.min_gap must be > 0, got {self.min_gap!r}")

    def count(self, density: float, length: float) -> int:
        """Obstacles of a scene: ``density`` per 1000 m^3 of the cylinder of ``length`` m."""
        return round(density * math.pi * self.corridor_radius**2 * length / 1000.0)


FamilyParams = GNRONParams | UTrapParams | ClutterParams

#: Parameters by family and level (the three levels and :data:`OOD_LEVEL`).
PARAMS: dict[str, dict[str, Any]] = {
    "GNRON": {
        "easy": GNRONParams((0.6, 1.0), (0.5, 1.0), (0.0, 90.0), (0, 0)),
        "medium": GNRONParams((0.3, 0.6), (0.8, 1.5), (150.0, 180.0), (0, 3)),
        "hard": GNRONParams((0.1, 0.3), (1.0, 2.0), (150.0, 180.0), (2, 5)),
        "ood": GNRONParams((0.05, 0.1), (2.0, 3.0), (120.0, 180.0), (3, 6)),
    },
    "UTrap": {
        "easy": UTrapParams(1, (0.75, 1.0), (0.0, 15.0), 0.0, position=(0.6, 0.8)),
        "medium": UTrapParams(1, (1.0, 2.0), (0.0, 40.0), 0.25, position=(0.5, 0.8)),
        "hard": UTrapParams(2, (1.0, 2.0), (0.0, 45.0), 0.25, min_distance=26.0),
        "ood": UTrapParams(1, (2.5, 3.0), (45.0, 60.0), 0.5),
    },
    "Clutter": {
        "easy": ClutterParams((0.4, 0.8), 6.0, 0.0),
        "medium": ClutterParams((1.2, 1.8), 4.5, 0.3, on_route=(2, 3)),
        "hard": ClutterParams(
            (1.6, 2.2), 3.0, 0.5, on_route=(2, 4), cups=(1, 1), cup_scale=(1.2, 1.8)
        ),
        "ood": ClutterParams((3.0, 3.5), 2.5, 0.5, on_route=(3, 5)),
    },
}


def family_params(family: str, level: str) -> FamilyParams:
    """The parameters of ``family`` at ``level``.

    :raises ValueError: an unknown family or level (naming it).
    """
    if family not in PARAMS:
        raise ValueError(f"family: unknown task family {family!r}; known: {list(FAMILIES)}")
    if level not in PARAMS[family]:
        raise ValueError(f"level: unknown level {level!r}; known: {[*LEVELS, OOD_LEVEL]}")
    return PARAMS[family][level]


# --------------------------------------------------------------------------------------------
# Shared draws
# --------------------------------------------------------------------------------------------


def _unit(v: FloatArray) -> FloatArray:
    return v / norm3(v)


def rotate_away(axis: FloatArray, angle: float, rng: np.random.Generator) -> FloatArray:
    """A unit vector at ``angle`` (rad) from the unit vector ``axis``, about a random
    perpendicular direction."""
    helper = rng.normal(size=3)
    perp = _unit(helper - dot3(helper, axis) * axis)
    return math.cos(angle) * axis + math.sin(angle) * perp


def draw_angle(rng: np.random.Generator, degrees: tuple[float, float]) -> float:
    """An angle (rad) in ``degrees`` drawn uniformly on the sphere (uniform in its cosine)."""
    lo, hi = (math.cos(math.radians(d)) for d in degrees)
    return math.acos(float(np.clip(rng.uniform(hi, lo), -1.0, 1.0)))


def draw_route(
    rng: np.random.Generator, min_distance: float, steep: bool = False
) -> tuple[FloatArray, FloatArray]:
    """Start and goal over the area, on opposite sides of ``y = 0`` (at least
    :data:`CROSSING` m from it), ``min_distance`` m apart or more; a steep route descends or
    climbs at 40-55 deg.

    :param rng: the scene's generator.
    :param min_distance: smallest start-goal distance, m.
    :param steep: draw a steep route.
    """
    lo = np.asarray(AREA_LOW) + AREA_MARGIN
    hi = np.asarray(AREA_HIGH) - AREA_MARGIN
    for _ in range(MAX_DRAWS):
        a, b = rng.uniform(lo, hi), rng.uniform(lo, hi)
        a[1] = rng.uniform(lo[1], -CROSSING)
        b[1] = rng.uniform(CROSSING, hi[1])
        if rng.random() < 0.5:
            a, b = b, a
        if steep:
            a[2], b[2] = rng.uniform(lo[2], lo[2] + 3.0), rng.uniform(hi[2] - 3.0, hi[2])
            if rng.random() < 0.5:
                a[2], b[2] = b[2], a[2]
        d = b - a
        elevation = math.degrees(math.atan2(abs(d[2]), math.hypot(d[0], d[1])))
        if norm3(d) >= min_distance and (not steep or 40.0 <= elevation <= 55.0):
            return a, b
    raise RuntimeError(f"no route {min_distance} m long (steep={steep}) in {MAX_DRAWS} draws")


def draw_attitude(rng: np.random.Generator, start: FloatArray, goal: FloatArray) -> tuple:
    """Initial pitch and heading (rad): round the goal's elevation (+-:data:`PITCH_SPREAD`,
    clipped to :data:`MAX_START_PITCH`) and bearing (+-:data:`HEADING_SPREAD`)."""
    theta, psi = heading_towards(start, goal)
    theta = float(
        np.clip(theta + rng.uniform(-1, 1) * PITCH_SPREAD, -MAX_START_PITCH, MAX_START_PITCH)
    )
    psi = float(psi + rng.uniform(-1, 1) * HEADING_SPREAD)
    return theta, psi


def draw_primitive(
    rng: np.random.Generator,
    center: FloatArray,
    cuboid: bool,
    size: tuple[float, float],
    cube_size: tuple[float, float] | None = None,
) -> Sphere | Cuboid:
    """A sphere of radius in ``size`` or an oriented cuboid with half extents in ``cube_size``
    (default: up to ``size``; the largest half extent in ``size``), centred at ``center``."""
    return build_primitive(center, *primitive_draws(rng, cuboid, size, cube_size))


def primitive_draws(
    rng: np.random.Generator,
    cuboid: bool,
    size: tuple[float, float],
    cube_size: tuple[float, float] | None = None,
) -> tuple[float, FloatArray | None, FloatArray | None]:
    """The random draws of :func:`draw_primitive`, in its order: ``(radius, None, None)`` for a
    sphere, ``(bounding radius, half extents, Euler angles)`` for a cuboid (the rotation is
    built only for a draw that is kept, :func:`build_primitive`: most are rejected)."""
    if not cuboid:
        return float(rng.uniform(*size)), None, None
    if cube_size is None:
        largest = float(rng.uniform(*size))
        halves = np.array([largest, *rng.uniform(min(0.3, largest), largest, 2)])
    else:
        halves = rng.uniform(*cube_size, 3)
    angles = rng.uniform(-math.pi, math.pi, 3)
    return half_diagonal(tuple(halves)), halves, angles


def build_primitive(
    center: FloatArray, radius: float, halves: FloatArray | None, angles: FloatArray | None
) -> Sphere | Cuboid:
    """The obstacle of :func:`primitive_draws`' values, centred at ``center``."""
    if halves is None:
        return Sphere(tuple(center), radius)
    rot = euler_to_rotation(*angles)
    return Cuboid(tuple(center), tuple(halves), tuple(map(tuple, rot)))


def _sphere_gap(center: FloatArray, radius: float, other: Obstacle) -> float:
    """Gap between the sphere (``center``, ``radius``) and ``other``'s bounding sphere, m."""
    dist = norm3(center - np.asarray(other.centroid))
    return dist - radius - other.bounding_radius


def _sphere_inside(center: FloatArray, radius: float, low: FloatArray, high: FloatArray) -> bool:
    """Whether the sphere (``center``, ``radius``) lies inside the box ``low``-``high`` (the
    comparisons of ``np.all(center - radius > low)``, in Python floats: a generator makes this
    test for every draw)."""
    return all(
        float(c) - radius > float(lo) and float(c) + radius < float(hi)
        for c, lo, hi in zip(center, low, high, strict=True)
    )


def _box_gap(center: FloatArray, radius: float, cup: UShape) -> float:
    """Gap between the sphere (``center``, ``radius``) and the cup's outer box (a lower bound
    of its distance from the cup's walls; negative when the centre is in the box), m."""
    offset = np.asarray(center) - np.asarray(cup.center)
    local = np.array([dot3(offset, cup.frame[:, k]) for k in range(3)])
    outside = np.maximum(np.abs(local) - cup.outer_half_extents, 0.0)
    return norm3(outside) - radius


def bounding_gap(a: Obstacle, b: Obstacle) -> float:
    """Gap between the bounding spheres of two obstacles, m (a lower bound of their distance)."""
    return _sphere_gap(np.asarray(a.centroid), a.bounding_radius, b)


def inside_domain(ob: Obstacle, low: FloatArray, high: FloatArray) -> bool:
    """Whether the obstacle's bounding sphere lies inside the box ``low``-``high``."""
    return _sphere_inside(np.asarray(ob.centroid), ob.bounding_radius, low, high)


def clearance(ob: Obstacle, point: FloatArray) -> float:
    """Signed distance from ``point`` to the obstacle's surface, m."""
    return float(ob.signed_distance(np.asarray(point, dtype=float)[None])[0])


def may_fit(
    center: FloatArray, radius: float, placed: list[Obstacle], gap: float, room: tuple
) -> bool:
    """The bounding-sphere tests of :func:`fits` (inside the box ``room``, ``gap`` from every
    placed obstacle) for an obstacle of bounding sphere (``center``, ``radius``), which need
    not be built yet: building an obstacle validates its fields, most of a generator's time
    when most draws are rejected."""
    c = np.asarray(center, dtype=float)
    return _sphere_inside(c, radius, *room) and all(
        _sphere_gap(c, radius, other) >= gap for other in placed
    )


def fits(ob: Obstacle, placed: list[Obstacle], gap: float, points: tuple, room: tuple) -> bool:
    """Whether ``ob`` keeps ``gap`` from every placed obstacle (bounding spheres),
    :data:`START_CLEARANCE` from every point and lies inside the box ``room``."""
    return may_fit(ob.centroid, ob.bounding_radius, placed, gap, room) and all(
        clearance(ob, p) >= START_CLEARANCE for p in points
    )


# --------------------------------------------------------------------------------------------
# The generators
# --------------------------------------------------------------------------------------------


def _gnron(p: GNRONParams, rng: np.random.Generator, room: tuple) -> tuple:
    """Start, goal and obstacles of a GNRON-family scene."""
    for _ in range(MAX_DRAWS):
        start, goal = draw_route(rng, p.min_distance)
        approach = _unit(goal - start)
        gap = float(rng.uniform(*p.clearance))
        side = rotate_away(approach, draw_angle(rng, p.side_angle), rng)
        target = draw_primitive(rng, goal, rng.random() < p.cuboid_probability, p.target_size)
        target = _at_clearance(target, goal, side, gap)
        if not (inside_domain(target, *room) and clearance(target, start) >= START_CLEARANCE):
            continue
        placed: list[Obstacle] = [target]
        n_others = int(rng.integers(p.others[0], p.others[1] + 1))
        for _ in range(50 * n_others):
            if len(placed) > n_others:
                break
            center = start + rng.uniform(0.15, 0.85) * (goal - start) + rng.normal(0, 3.0, 3)
            ob = draw_primitive(rng, center, rng.random() < p.cuboid_probability, (0.5, 2.0))
            if fits(ob, placed, p.other_gap, (start, goal), room):
                placed.append(ob)
        if len(placed) == n_others + 1:
            return start, goal, tuple(placed)
    raise RuntimeError(f"GNRON family: no scene in {MAX_DRAWS} draws of {p}")


def _at_clearance(target: Sphere | Cuboid, goal: FloatArray, side: FloatArray, gap: float):
    """``target`` moved along ``side`` from the goal until the goal is ``gap`` m from its
    surface (exact for a sphere; bisection for a cuboid, whose distance from the goal grows
    monotonically along the ray once the goal is outside)."""
    if isinstance(target, Sphere):
        return Sphere(tuple(goal + side * (target.radius + gap)), target.radius)
    lo, hi = 0.0, target.bounding_radius + gap + 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        moved = Cuboid(tuple(goal + side * mid), target.half_extents, target.rotation)
        lo, hi = (mid, hi) if clearance(moved, goal) < gap else (lo, mid)
    return Cuboid(tuple(goal + side * hi), target.half_extents, target.rotation)


def draw_cup(
    rng: np.random.Generator,
    start: FloatArray,
    goal: FloatArray,
    back: FloatArray,
    spot: tuple[float, float],
    scale: tuple[float, float],
    mouth_angle: tuple[float, float],
) -> UShape:
    """A cup of the paper's shape scaled by a factor in ``scale`` (each inner dimension within
    +-10% of it), its opening ``mouth_angle`` deg from ``back`` (the direction back along the
    route), its cavity centred on the straight route at a fraction in ``spot`` of its length."""
    size = float(rng.uniform(*scale))
    dims = PAPER_CUP * size * rng.uniform(0.9, 1.1, 3)
    opening = rotate_away(back, draw_angle(rng, mouth_angle), rng)
    cavity = start + rng.uniform(*spot) * (goal - start)
    # the cavity's centre is wall/2 behind the outer box's centre along the opening
    return UShape(
        center=tuple(cavity - 0.5 * PAPER_WALL * opening),
        opening=tuple(opening),
        inner_width=float(dims[0]),
        inner_height=float(dims[1]),
        inner_depth=float(dims[2]),
        wall=PAPER_WALL,
    )


def _utrap(p: UTrapParams, rng: np.random.Generator, room: tuple) -> tuple:
    """Start, goal and cups of a U-trap-family scene."""
    spots = [p.position] if p.cups == 1 else [(0.2, 0.4), (0.6, 0.8)]
    for _ in range(MAX_DRAWS):
        start, goal = draw_route(rng, p.min_distance, steep=rng.random() < p.steep_probability)
        back = _unit(start - goal)
        placed: list[Obstacle] = []
        for spot in spots:
            cup = draw_cup(rng, start, goal, back, spot, p.scale, p.mouth_angle)
            if not fits(cup, placed, 1.0, (start, goal), room):
                break
            placed.append(cup)
        if len(placed) == p.cups:
            return start, goal, tuple(placed)
    raise RuntimeError(f"U-trap family: no scene in {MAX_DRAWS} draws of {p}")


def _clutter(p: ClutterParams, rng: np.random.Generator, room: tuple) -> tuple:
    """Start, goal and obstacles of a Clutter-family scene."""
    for _ in range(MAX_DRAWS):
        start, goal = draw_route(rng, p.min_distance)
        line = goal - start
        axis = _unit(line)
        n = p.count(float(rng.uniform(*p.density)), norm3(line))
        u = _unit(np.cross(axis, rotate_away(axis, math.pi / 2, rng)))
        v = np.cross(axis, u)
        blocking = min(n, int(rng.integers(p.on_route[0], p.on_route[1] + 1)))
        placed: list[Obstacle] = []
        n_cups = 0
        if p.cups[1] > 0:  # (no draw at levels without cups: their scenes stay as they were)
            back = _unit(start - goal)
            cups = min(n, int(rng.integers(p.cups[0], p.cups[1] + 1)))
            for _ in range(200 * cups):
                if len(placed) == cups:
                    break
                cup = draw_cup(rng, start, goal, back, (0.3, 0.7), p.cup_scale,
                               p.cup_mouth_angle)  # fmt: skip
                if fits(cup, placed, p.min_gap, (start, goal), room):
                    placed.append(cup)
            if len(placed) < cups:
                continue  # another route
            blocking += cups
            n_cups = cups
        for _ in range(200 * n):
            if len(placed) == n:
                break
            if len(placed) < blocking:  # first the obstacles on the route
                center = start + rng.uniform(0.15, 0.85) * line
            else:
                r = p.corridor_radius * math.sqrt(rng.random())
                phi = rng.uniform(0.0, 2.0 * math.pi)
                center = start + rng.random() * line + r * (math.cos(phi) * u + math.sin(phi) * v)
            cuboid = rng.random() < p.cuboid_fraction
            radius, halves, angles = primitive_draws(rng, cuboid, p.sphere_radius, p.half_extent)
            # the gap to a cup is to its outer box, not its bounding sphere, so the clutter
            # comes as close round the cup as round the rest (the same tests without cups)
            prims = placed[n_cups:]
            if not may_fit(center, radius, prims, p.min_gap, room) or any(
                _box_gap(center, radius, cup) < p.min_gap for cup in placed[:n_cups]
            ):
                continue
            ob = build_primitive(center, radius, halves, angles)
            if fits(ob, prims, p.min_gap, (start, goal), room):
                placed.append(ob)
        if len(placed) == n:
            return start, goal, tuple(placed)
    raise RuntimeError(f"Clutter family: no scene in {MAX_DRAWS} draws of {p}")


_GENERATORS = {"GNRON": _gnron, "UTrap": _utrap, "Clutter": _clutter}


def generate_scene(
    family: str,
    level: str,
    current: CurrentRegime,
    scene_seed: int,
    domain: tuple[tuple[float, float, float], tuple[float, float, float]],
    rng: np.random.Generator | None = None,
) -> Scene:
    """The scene of ``scene_seed`` in ``family`` at ``level`` under the current regime.

    The geometry is drawn first, from ``np.random.default_rng(scene_seed)``, then the initial
    attitude and the current's phase: the same seed gives the same geometry in every regime.
    Every value derived from the draws is computed without the BLAS
    (:mod:`auvbench.envs.exact`), so a seed gives the same scene on every CPU.

    :param family: one of :data:`FAMILIES`.
    :param level: one of :data:`LEVELS` or :data:`OOD_LEVEL`.
    :param current: the current regime.
    :param scene_seed: seed of the scene (>= 0).
    :param domain: the task's domain box (obstacles stay inside it).
    :param rng: draw from this generator instead of the seed's (the tests perturb the draws).
    :return: a validated scene.
    """
    params = family_params(family, level)
    if rng is None:
        box = (tuple(map(float, domain[0])), tuple(map(float, domain[1])))
        start, goal, obstacles, theta0, psi0, state = _seed_geometry(
            family, params, int(scene_seed), box
        )
        rng = np.random.Generator(np.random.PCG64())
        rng.bit_generator.state = state  # where the seed's draws stood after the geometry
    else:
        start, goal, obstacles, theta0, psi0 = _geometry(family, params, rng, domain)
    field = current.scene_field(rng, start, goal)
    return Scene(start, goal, theta0, psi0, obstacles, field)


def _geometry(family: str, params: FamilyParams, rng: np.random.Generator, domain: tuple) -> tuple:
    """Start, goal, obstacles and initial attitude of a scene, drawn from ``rng`` (the draws
    before the current's)."""
    room = (np.asarray(domain[0], dtype=float), np.asarray(domain[1], dtype=float))
    start, goal, obstacles = _GENERATORS[family](params, rng, room)
    theta0, psi0 = draw_attitude(rng, start, goal)
    return tuple(start), tuple(goal), obstacles, theta0, psi0


@functools.lru_cache(maxsize=4096)
def _seed_geometry(family: str, params: FamilyParams, scene_seed: int, domain: tuple) -> tuple:
    """:func:`_geometry` of a scene seed and the generator's state after it, cached per
    process: the geometry is the same in every current regime (only the current's draws follow
    it), so a suite that plays a scene set in several regimes draws each geometry once (a
    Clutter hard scene takes 0.3-1 s; ``params`` is part of the key, so changed parameters draw
    anew)."""
    rng = np.random.default_rng(scene_seed)
    geometry = _geometry(family, params, rng, domain)
    return (*geometry, rng.bit_generator.state)
