"""Oracles for the obstacle geometry: hand-computed ranges and distances, and SDF/ray properties."""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auvbench.envs.obstacles import (
    Cuboid,
    PackedObstacles,
    Sphere,
    UShape,
    closest_point,
    euler_to_rotation,
    pack,
    raycast,
    segment_hits,
    signed_distance,
    stack_packed,
)

SQ2 = math.sqrt(2.0)
PROPS = settings(max_examples=100, deadline=None)


def ray(ob, origin, direction, max_range: float = 100.0) -> float:
    """Range of one ray against one obstacle."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    return float(ob.raycast(np.array([origin], float), d[None, None, :], max_range)[0, 0])


def sdf1(ob, p) -> float:
    return float(ob.signed_distance(np.array([p], float))[0])


def cup_x() -> UShape:
    """Default cup at the origin, open towards -x: cavity x in [-2.15, 1.85], |y|, |z| < 2."""
    return UShape(center=(0.0, 0.0, 0.0), opening=(-1.0, 0.0, 0.0))


# ---------------------------------------------------------------------------------------------
# Ray casts against hand-computed ranges
# ---------------------------------------------------------------------------------------------


def test_ray_hits_sphere_head_on_and_off_axis() -> None:
    s = Sphere((5.0, 0.0, 0.0), 1.0)
    assert ray(s, (0, 0, 0), (1, 0, 0)) == pytest.approx(4.0, abs=1e-12)
    # Offset 0.6 from the centre line: half chord sqrt(1 - 0.36) = 0.8.
    assert ray(s, (0, 0.6, 0), (1, 0, 0)) == pytest.approx(4.2, abs=1e-12)


def test_ray_hits_sphere_oblique() -> None:
    # Direction (0.6, 0.8, 0); the centre is 10 m along it, offset 0.6 m sideways.
    centre = np.array([6.0, 8.0, 0.0]) + 0.6 * np.array([-0.8, 0.6, 0.0])
    s = Sphere(tuple(centre), 1.0)
    assert ray(s, (0, 0, 0), (0.6, 0.8, 0)) == pytest.approx(10.0 - 0.8, abs=1e-12)


def test_ray_hits_axis_aligned_box() -> None:
    b = Cuboid((5.0, 0.0, 0.0), (1.0, 2.0, 3.0))
    assert ray(b, (0, 0, 0), (1, 0, 0)) == pytest.approx(4.0)
    assert ray(b, (5, -10, 0), (0, 1, 0)) == pytest.approx(8.0)
    assert ray(b, (5, 0, 10), (0, 0, -1)) == pytest.approx(7.0)
    # 3-4-5 ray from (1, -4, 0) to the face x = 4 at y = 0: length 5.
    assert ray(b, (1, -4, 0), (3, 4, 0)) == pytest.approx(5.0)


def test_ray_hits_box_rotated_45_degrees_about_z() -> None:
    b = Cuboid.from_euler((5.0, 0.0, 0.0), (1.0, 1.0, 1.0), yaw=math.pi / 4)
    # A vertical edge now points at the origin, sqrt(2) in front of the centre.
    assert ray(b, (0, 0, 0), (1, 0, 0)) == pytest.approx(5.0 - SQ2)
    # At y = 0.5 the ray meets the face |y - (x - 5)| = sqrt(2): x = 5.5 - sqrt(2).
    assert ray(b, (0, 0.5, 0), (1, 0, 0)) == pytest.approx(5.5 - SQ2)
    # Beyond the diamond's half width sqrt(2) it misses.
    assert ray(b, (0, 1.5, 0), (1, 0, 0), 50.0) == 50.0


def test_ray_down_the_cup_axis_hits_the_back_wall_inner_face() -> None:
    cup = cup_x()
    assert ray(cup, (-10, 0, 0), (1, 0, 0)) == pytest.approx(10.0 + 1.85)
    # From the far side the back wall's outer face x = 2.15 is hit first.
    assert ray(cup, (10, 0, 0), (-1, 0, 0)) == pytest.approx(10.0 - 2.15)


def test_ray_at_the_cup_side_walls() -> None:
    cup = cup_x()
    cavity_centre = (-0.15, 0.0, 0.0)
    assert ray(cup, cavity_centre, (0, 1, 0)) == pytest.approx(2.0)  # inner face y = 2
    assert ray(cup, cavity_centre, (0, 0, 1)) == pytest.approx(2.0)  # bottom inner face z = 2
    assert ray(cup, (0, 10, 0), (0, -1, 0)) == pytest.approx(10.0 - 2.3)  # outer face y = 2.3
    # The side walls run the full depth: from the open face x = -2.15 to the back wall.
    assert ray(cup, (-2.14, -10, 0), (0, 1, 0)) == pytest.approx(10.0 - 2.3)
    assert ray(cup, (-2.16, -10, 0), (0, 1, 0), 50.0) == 50.0
    # Out through the open face: nothing.
    assert ray(cup, cavity_centre, (-1, 0, 0), 50.0) == 50.0


def test_ray_into_a_diagonal_cup() -> None:
    # Open towards the origin: the ray along the diagonal enters the opening and meets the back
    # wall's inner face 1.85 m beyond the centre.
    cup = UShape(center=(10.0, 10.0, 0.0), opening=(-1.0, -1.0, 0.0))
    assert cup.opening == pytest.approx((-1 / SQ2, -1 / SQ2, 0.0))
    assert ray(cup, (0, 0, 0), (1, 1, 0)) == pytest.approx(10 * SQ2 + 1.85)


def test_misses_return_max_range() -> None:
    s = Sphere((5.0, 0.0, 0.0), 1.0)
    b = Cuboid((5.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    for ob in (s, b, cup_x()):
        assert ray(ob, (-20, 0, 0), (-1, 0, 0), 7.5) == 7.5  # obstacle behind
        assert ray(ob, (-20, 0, 0), (0, 1, 0), 7.5) == 7.5  # beside
    assert ray(s, (0, 0, 0), (1, 0, 0), 3.0) == 3.0  # beyond max_range
    assert ray(s, (0, 1.0001, 0), (1, 0, 0), 50.0) == 50.0  # just clear of the sphere


def test_origin_inside_returns_zero() -> None:
    d = np.array([[[1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]]])
    cases = [
        (Sphere((0.0, 0.0, 0.0), 1.0), (0.2, 0.1, 0.0)),
        (Cuboid.from_euler((0.0, 0.0, 0.0), (1.0, 2.0, 3.0), yaw=0.3), (0.1, 0.5, -2.0)),
        (cup_x(), (2.0, 0.0, 0.0)),  # inside the back wall
    ]
    for ob, p in cases:
        assert np.all(ob.raycast(np.array([p]), d, 10.0) == 0.0)
    # Inside the cavity is not inside the obstacle.
    assert np.all(cup_x().raycast(np.array([[-0.15, 0, 0]]), d, 10.0) > 1.0)


def test_ray_grazing_a_face_with_zero_direction_components_warns_nothing() -> None:
    b = Cuboid((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    with warnings.catch_warnings(), np.errstate(all="raise"):
        warnings.simplefilter("error")
        # Origin on the plane y = 1, ray along it: the closed box is touched at x = -1.
        assert ray(b, (-5, 1, 0), (1, 0, 0)) == pytest.approx(4.0)
        assert ray(b, (-5, 1, 1), (1, 0, 0)) == pytest.approx(4.0)  # along an edge
        d = np.array([[[1.0, -0.0, 0.0]]])
        assert b.raycast(np.array([[-5.0, -1.0, 0.0]]), d, 10.0)[0, 0] == pytest.approx(4.0)
        assert ray(b, (-5, 1 + 1e-9, 0), (1, 0, 0), 10.0) == 10.0
        # Every axis-aligned beam from points on and off the box planes.
        axes = np.concatenate([np.eye(3), -np.eye(3), np.where(np.eye(3) == 1, 1.0, -0.0)])
        grid = np.array([[x, y, z] for x in (-2, -1, 0) for y in (-1, 0.5) for z in (1, 3)])
        out = b.raycast(grid, np.broadcast_to(axes, (len(grid), 9, 3)), 10.0)
        assert np.all(np.isfinite(out))
        segment_hits(b.packed, grid, grid + 1.0)
        signed_distance(b.packed, grid)


# ---------------------------------------------------------------------------------------------
# Signed distance and closest point
# ---------------------------------------------------------------------------------------------


def test_sphere_signed_distance_and_closest_point() -> None:
    s = Sphere((1.0, 2.0, 3.0), 2.0)
    assert sdf1(s, (1, 2, 8)) == pytest.approx(3.0)
    assert sdf1(s, (1, 2, 3)) == pytest.approx(-2.0)
    assert sdf1(s, (2, 2, 3)) == pytest.approx(-1.0)
    cp = s.closest_point(np.array([[1.0, 2.0, 8.0], [1.0, 2.0, 3.0]]))
    assert cp[0] == pytest.approx([1.0, 2.0, 5.0])
    assert np.linalg.norm(cp[1] - [1, 2, 3]) == pytest.approx(2.0)  # centre: any surface point


def test_box_signed_distance_face_edge_corner_inside() -> None:
    b = Cuboid((0.0, 0.0, 0.0), (1.0, 2.0, 3.0))
    assert sdf1(b, (3, 0, 0)) == pytest.approx(2.0)  # face
    assert sdf1(b, (3, 4, 0)) == pytest.approx(2 * SQ2)  # edge
    assert sdf1(b, (3, 4, 5)) == pytest.approx(2 * math.sqrt(3.0))  # corner
    assert sdf1(b, (0.5, 0, 0)) == pytest.approx(-0.5)  # inside, nearest face x = 1
    assert sdf1(b, (0, 0, 0)) == pytest.approx(-1.0)
    assert sdf1(b, (0, 1.5, 0.2)) == pytest.approx(-0.5)  # nearest face y = 2
    cp = b.closest_point(np.array([[3.0, 4.0, 5.0], [0.5, 0.0, 0.0], [0.0, -1.5, 0.2]]))
    assert cp == pytest.approx(np.array([[1.0, 2.0, 3.0], [1.0, 0.0, 0.0], [0.0, -2.0, 0.2]]))


def test_rotated_box_signed_distance() -> None:
    b = Cuboid.from_euler((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), yaw=math.pi / 4)
    assert sdf1(b, (3, 0, 0)) == pytest.approx(3.0 - SQ2)  # a vertical edge at x = sqrt(2)
    assert sdf1(b, (0, 0, 3)) == pytest.approx(2.0)  # the top face is unchanged


def test_cup_signed_distance() -> None:
    cup = cup_x()
    assert sdf1(cup, (-0.15, 0, 0)) == pytest.approx(2.0)  # cavity centre: 2 m to four walls
    assert sdf1(cup, (5, 0, 0)) == pytest.approx(5 - 2.15)
    assert sdf1(cup, (2.0, 0, 0)) == pytest.approx(-0.15)  # middle of the back wall


def test_closest_point_of_a_scene_is_that_of_its_nearest_obstacle() -> None:
    packed = pack([Sphere((5.0, 0.0, 0.0), 1.0), Cuboid((0.0, 5.0, 0.0), (1.0, 1.0, 1.0)), cup_x()])
    p = np.array(
        [
            [8.0, 0.0, 0.0],  # beyond the sphere: its far pole
            [0.0, 9.0, 0.5],  # beyond the box's +y face
            [0.0, 5.0, 0.2],  # inside the box: the nearest face is z = +1 (0.8 m away)
            [-0.15, 0.0, 1.9],  # in the cup's cavity, under its top wall's inner face z = 2
            [-0.15, 0.0, 0.0],  # the cavity centre: the back wall's inner face comes first
        ]
    )
    cp = closest_point(packed, p)
    expected = [[6, 0, 0], [0, 6, 0.5], [0, 5, 1], [-0.15, 0, 2], [1.85, 0, 0]]
    assert cp == pytest.approx(np.array(expected, dtype=float), abs=1e-12)
    assert np.linalg.norm(cp - p, axis=1) == pytest.approx(np.abs(signed_distance(packed, p)))


def test_empty_scene() -> None:
    empty = pack([])
    p = np.zeros((2, 3))
    assert np.all(raycast(empty, p, np.ones((2, 5, 3)) / math.sqrt(3), 7.0) == 7.0)
    assert np.all(signed_distance(empty, p) == np.inf)
    assert np.all(np.isnan(closest_point(empty, p)))
    assert not segment_hits(empty, p, p + 1).any()


# ---------------------------------------------------------------------------------------------
# Property tests
# ---------------------------------------------------------------------------------------------

coord = st.floats(-8.0, 8.0, allow_nan=False, allow_infinity=False)
vec3 = st.tuples(coord, coord, coord)
size = st.floats(0.2, 4.0)
angle = st.floats(-math.pi, math.pi)
elevation = st.floats(-math.pi / 2, math.pi / 2)


def _unit(az: float, el: float) -> tuple[float, float, float]:
    return (math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el))


unit = st.builds(_unit, angle, elevation)
spheres = st.builds(Sphere, vec3, size)
cuboids = st.builds(Cuboid.from_euler, vec3, st.tuples(size, size, size), angle, angle, angle)
cups = st.builds(
    UShape,
    vec3,
    unit,
    inner_width=size,
    inner_height=size,
    inner_depth=size,
    wall=st.floats(0.05, 1.0),
    up=unit,
)
obstacles = st.one_of(spheres, cuboids, cups)
points = st.lists(vec3, min_size=1, max_size=8).map(lambda p: np.array(p, dtype=float))


def _surface_samples(ob: Sphere | Cuboid, rng: np.random.Generator, n: int = 64) -> np.ndarray:
    if isinstance(ob, Sphere):
        v = rng.normal(size=(n, 3))
        return np.asarray(ob.center) + ob.radius * v / np.linalg.norm(v, axis=1, keepdims=True)
    half = np.asarray(ob.half_extents)
    q = rng.uniform(-1, 1, size=(n, 3)) * half
    axis = rng.integers(0, 3, size=n)
    q[np.arange(n), axis] = np.sign(rng.uniform(-1, 1, size=n)) * half[axis]
    return np.asarray(ob.center) + q @ ob.rotation_matrix.T


@PROPS
@given(ob=st.one_of(spheres, cuboids), p=points, seed=st.integers(0, 2**32 - 1))
def test_primitive_sdf_is_the_distance_to_its_closest_point(ob, p, seed) -> None:
    sdf = ob.signed_distance(p)
    cp = ob.closest_point(p)
    assert np.abs(sdf) == pytest.approx(np.linalg.norm(p - cp, axis=1), abs=1e-9)
    assert np.abs(ob.signed_distance(cp)) == pytest.approx(0.0, abs=1e-9)
    # No surface point is nearer than the closest point (inside or outside).
    s = _surface_samples(ob, np.random.default_rng(seed))
    dist = np.linalg.norm(p[:, None, :] - s[None], axis=-1).min(axis=1)
    assert np.all(dist >= np.abs(sdf) - 1e-9)
    # Sign: negative exactly when the point is inside (away from round-off at the surface).
    if isinstance(ob, Sphere):
        inside = np.linalg.norm(p - ob.center, axis=1) < ob.radius
    else:
        local = (p - ob.center) @ ob.rotation_matrix
        inside = np.all(np.abs(local) < ob.half_extents, axis=1)
    clear = np.abs(sdf) > 1e-9
    assert np.array_equal((sdf < 0)[clear], inside[clear])


@PROPS
@given(cup=cups, p=points)
def test_cup_sdf_outside_is_the_distance_to_its_closest_point(cup, p) -> None:
    sdf = cup.signed_distance(p)
    walls = np.stack([w.signed_distance(p) for w in cup.walls])
    assert sdf == pytest.approx(walls.min(axis=0))
    out = sdf > 0
    cp = cup.closest_point(p[out])
    assert sdf[out] == pytest.approx(np.linalg.norm(p[out] - cp, axis=1), abs=1e-9)
    assert np.abs(cup.signed_distance(cp)) == pytest.approx(0.0, abs=1e-9)


@PROPS
@given(
    scene=st.lists(obstacles, min_size=1, max_size=3),
    origin=vec3,
    dirs=st.lists(unit, min_size=1, max_size=6),
)
def test_raycast_stops_at_the_first_surface(scene, origin, dirs) -> None:
    packed = pack(scene)
    o = np.array([origin])
    d = np.array([dirs])
    max_range = 30.0
    t = raycast(packed, o, d, max_range)[0]
    assert np.all((t >= 0) & (t <= max_range))
    for ti, di in zip(t, d[0], strict=True):
        if ti == 0.0:
            assert signed_distance(packed, o)[0] <= 1e-9
            continue
        if ti < max_range:
            hit = o + ti * di
            assert abs(signed_distance(packed, hit)[0]) < 1e-8
        before = o + np.linspace(0.0, ti, 65)[:-1, None] * di
        assert np.all(signed_distance(packed, before) > -1e-9)


@PROPS
@given(
    center=vec3,
    angles=st.tuples(angle, angle, angle),
    side=st.lists(
        st.tuples(
            st.floats(0.011, 1e4), st.floats(0.011, 1e4), st.tuples(coord, coord, coord, coord)
        ),
        min_size=1,
        max_size=8,
    ),
)
def test_segments_across_a_thin_wall_never_tunnel(center, angles, side) -> None:
    wall = Cuboid.from_euler(center, (0.01, 5.0, 5.0), *angles)
    rot, c = wall.rotation_matrix, np.asarray(center)
    a = np.array([(-x0, yz[0] * 0.6, yz[1] * 0.6) for x0, _, yz in side])
    b = np.array([(x1, yz[2] * 0.6, yz[3] * 0.6) for _, x1, yz in side])
    p0, p1 = c + a @ rot.T, c + b @ rot.T  # opposite sides, crossing the face |y|, |z| < 4.8
    assert wall.segment_hits(p0, p1).all()
    assert wall.segment_hits(p1, p0).all()
    # Both ends on one side (a half-space is convex): no hit.
    b_same = b * np.array([-1.0, 1.0, 1.0])
    assert not wall.segment_hits(p0, c + b_same @ rot.T).any()
    # Beside the wall (y > 5 at both ends, so all along): no hit.
    a[:, 1] = 5.2 + np.abs(a[:, 1])
    b[:, 1] = 5.2 + np.abs(b[:, 1])
    assert not wall.segment_hits(c + a @ rot.T, c + b @ rot.T).any()


@PROPS
@given(ob=obstacles, p=points, seed=st.integers(0, 2**32 - 1))
def test_segment_hits_agrees_with_a_dense_sdf_scan(ob, p, seed) -> None:
    q = p + np.random.default_rng(seed).normal(scale=4.0, size=p.shape)
    hits = ob.segment_hits(p, q)
    s = np.linspace(0.0, 1.0, 201)
    along = p[:, None, :] + s[None, :, None] * (q - p)[:, None, :]
    sdf = ob.signed_distance(along.reshape(-1, 3)).reshape(len(p), -1)
    assert np.all(hits[sdf.min(axis=1) < -1e-9])  # a sampled point inside means a hit
    assert not np.any(hits[sdf.min(axis=1) > 1e-6 + 0.5 * np.linalg.norm(q - p, axis=1) / 200])


def test_segment_hits_special_cases() -> None:
    s = Sphere((0.0, 0.0, 0.0), 1.0)
    pts = np.array([[0.5, 0.0, 0.0], [1.0, 0.0, 0.0], [1.5, 0.0, 0.0]])
    assert s.segment_hits(pts, pts).tolist() == [True, True, False]  # zero length
    far = np.array([[10.0, 0.0, 0.0]])
    assert s.segment_hits(far, np.array([[0.2, 0.0, 0.0]]))[0]  # ends inside
    assert s.segment_hits(np.array([[0.2, 0.0, 0.0]]), far)[0]  # starts inside
    assert s.segment_hits(np.array([[-5.0, 0.0, 0.0]]), np.array([[-1.0, 0.0, 0.0]]))[0]
    assert not s.segment_hits(np.array([[-5.0, 0.0, 0.0]]), np.array([[-1.01, 0, 0]]))[0]
    b = Cuboid((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    on_face = np.array([[1.0, 0.3, -0.2]])
    assert b.segment_hits(on_face, on_face)[0]
    # The cup: a path into the cavity through the opening touches nothing; into a wall does.
    cup = cup_x()
    assert not cup.segment_hits(np.array([[-10.0, 0, 0]]), np.array([[1.8, 0, 0]]))[0]
    assert cup.segment_hits(np.array([[-10.0, 0, 0]]), np.array([[1.9, 0, 0]]))[0]


# ---------------------------------------------------------------------------------------------
# Packing
# ---------------------------------------------------------------------------------------------


def _rays(rng: np.random.Generator, n: int, b: int) -> tuple[np.ndarray, np.ndarray]:
    o = rng.uniform(-6, 6, size=(n, 3))
    d = rng.normal(size=(n, b, 3))
    return o, d / np.linalg.norm(d, axis=-1, keepdims=True)


SCENES = [
    [Sphere((3.0, 0.0, 0.0), 1.0)],
    [cup_x(), Sphere((0.0, 5.0, 0.0), 1.5), Sphere((0.0, -5.0, 1.0), 0.5)],
    [Cuboid.from_euler((1.0, 2.0, 3.0), (1.0, 0.5, 2.0), 0.3, 0.2, 0.1)],
    [Sphere((-2.0, -2.0, 0.0), 2.0), Cuboid((2.0, 2.0, 0.0), (0.5, 0.5, 0.5))],
]


def test_stack_packed_padding_matches_each_scene_alone() -> None:
    rng = np.random.default_rng(1)
    packs = [pack(s) for s in SCENES]
    stacked = stack_packed(packs)
    n = len(SCENES)
    assert stacked.per_slot and stacked.num_spheres == 2 and stacked.num_boxes == 5
    assert stacked.sphere_centers.shape == (n, 2, 3) and stacked.box_rotations.shape == (n, 5, 3, 3)
    # Slot 0 holds one sphere and no box: the rest is the documented inactive padding.
    assert stacked.sphere_radii[0, 1] == 0.0 and np.all(stacked.sphere_centers[0, 1] == 1e9)
    assert np.all(stacked.box_half_extents[0] == 0.0) and np.all(stacked.box_centers[0] == 1e9)
    o, d = _rays(rng, n, 50)
    p1 = o + rng.normal(scale=5.0, size=o.shape)
    ranges = raycast(stacked, o, d, 12.0)
    sdf = signed_distance(stacked, o)
    hits = segment_hits(stacked, o, p1)
    for i, p in enumerate(packs):
        assert ranges[i] == pytest.approx(raycast(p, o[i : i + 1], d[i : i + 1], 12.0)[0])
        assert sdf[i] == pytest.approx(signed_distance(p, o[i : i + 1])[0])
        assert hits[i] == segment_hits(p, o[i : i + 1], p1[i : i + 1])[0]
    # A slot with no obstacles at all is padding only: never hit, never near.
    lonely = stack_packed([pack([]), packs[1]])
    assert np.all(raycast(lonely, o[:2], d[:2], 1e6)[0] == 1e6)
    assert signed_distance(lonely, o[:2])[0] > 1e9
    assert not segment_hits(lonely, o[:2], o[:2] + 1e3)[0]


def test_shared_scene_rows_match_one_row_at_a_time() -> None:
    rng = np.random.default_rng(2)
    packed = pack(SCENES[1] + SCENES[3])
    o, d = _rays(rng, 7, 30)
    ranges = raycast(packed, o, d, 9.0)
    for i in range(7):
        assert ranges[i] == pytest.approx(raycast(packed, o[i : i + 1], d[i : i + 1], 9.0)[0])
    # Per-slot form with the same scene in every slot gives the same answer.
    same = stack_packed([packed] * 7)
    assert raycast(same, o, d, 9.0) == pytest.approx(ranges)
    assert signed_distance(same, o) == pytest.approx(signed_distance(packed, o))


def test_pack_flattens_primitives() -> None:
    packed = pack(SCENES[1])
    assert not packed.per_slot and packed.num_spheres == 2 and packed.num_boxes == 5
    assert packed.sphere_radii.tolist() == [1.5, 0.5]
    assert not packed.box_centers.flags.writeable
    empty = pack([])
    assert empty.sphere_centers.shape == (0, 3) and empty.sphere_radii.shape == (0,)
    assert empty.box_centers.shape == (0, 3) and empty.box_rotations.shape == (0, 3, 3)
    assert empty.box_half_extents.shape == (0, 3)
    with pytest.raises(TypeError):
        pack([(0.0, 0.0, 0.0)])  # type: ignore[list-item]
    with pytest.raises(ValueError, match="stack_packed"):
        stack_packed([stack_packed([packed])])
    with pytest.raises(ValueError, match="slots"):
        raycast(stack_packed([packed] * 3), np.zeros((2, 3)), np.ones((2, 4, 3)), 5.0)
    with pytest.raises(ValueError, match="slots"):
        signed_distance(stack_packed([packed] * 3), np.zeros((1, 3)))
    with pytest.raises(ValueError, match="directions"):
        raycast(packed, np.zeros((2, 3)), np.ones((2, 3)), 5.0)
    with pytest.raises(ValueError, match="box_rotations"):
        PackedObstacles(np.zeros((0, 3)), np.zeros(0), np.zeros((1, 3)), np.eye(3), np.ones((1, 3)))


# ---------------------------------------------------------------------------------------------
# Construction, validation and descriptors
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: Sphere((0, 0, 0), -1.0), "Sphere.radius"),
        (lambda: Sphere((0, 0, 0), 0.0), "Sphere.radius"),
        (lambda: Sphere((0, math.nan, 0), 1.0), "Sphere.center"),
        (lambda: Sphere((0, 0), 1.0), "Sphere.center"),
        (lambda: Sphere((0, 0, 0), 1.0, influence=-1.0), "Sphere.influence"),
        (lambda: Cuboid((0, 0, 0), (1, math.inf, 1)), "Cuboid.half_extents"),
        (lambda: Cuboid((0, 0, 0), (1, 0, 1)), "Cuboid.half_extents"),
        (
            lambda: Cuboid((0, 0, 0), (1, 1, 1), ((1, 0, 0), (0, 2, 0), (0, 0, 1))),
            "Cuboid.rotation",
        ),
        (lambda: Cuboid((0, 0, 0), (1, 1, 1), np.diag([1.0, 1.0, -1.0])), "Cuboid.rotation"),
        (
            lambda: Cuboid((0, 0, 0), (1, 1, 1), [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]),
            "Cuboid.rotation",
        ),
        (lambda: Cuboid((0, 0, 0), (1, 1, 1), np.eye(3) + 1e-6), "Cuboid.rotation"),
        (lambda: Cuboid((0, 0, 0), (1, 1, 1), influence=math.nan), "Cuboid.influence"),
        (lambda: UShape((0, 0, 0), (0, 0, 0)), "UShape.opening"),
        (lambda: UShape((0, 0, 0), (1, 0, 0), wall=0.0), "UShape.wall"),
        (lambda: UShape((0, 0, 0), (1, 0, 0), inner_depth=-2.0), "UShape.inner_depth"),
        (lambda: UShape((0, 0, math.inf), (1, 0, 0)), "UShape.center"),
        (lambda: UShape((0, 0, 0), (1, 0, 0), up=(0, 0, 0)), "UShape.up"),
    ],
)
def test_invalid_obstacles_raise_naming_the_field(make, field) -> None:
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        make()


def test_obstacles_are_hashable_values() -> None:
    s = Sphere([1, 2, 3], 1)  # type: ignore[arg-type]
    assert s.center == (1.0, 2.0, 3.0) and isinstance(s.center[0], float)
    assert s == Sphere((1.0, 2.0, 3.0), 1.0) and hash(s) == hash(Sphere((1.0, 2.0, 3.0), 1.0))
    b = Cuboid(np.array([0.0, 0.0, 0.0]), np.ones(3), np.eye(3))
    assert isinstance(b.rotation, tuple) and len({b, Cuboid((0, 0, 0), (1, 1, 1))}) == 1
    cup = cup_x()
    moved = dataclasses.replace(cup, center=(1.0, 0.0, 0.0))
    assert moved.walls[0].center == pytest.approx((3.0, 0.0, 0.0))  # back wall: 2 m along the axis
    assert moved != cup and moved.opening == cup.opening


def test_from_euler_rotation_convention() -> None:
    r = euler_to_rotation(yaw=math.pi / 2)
    assert r @ [1, 0, 0] == pytest.approx([0, 1, 0])  # yaw turns north to east
    r = euler_to_rotation(pitch=math.pi / 2)
    assert r @ [1, 0, 0] == pytest.approx([0, 0, -1])  # pitch up: towards -z (up)
    r = euler_to_rotation(roll=math.pi / 2)
    assert r @ [0, 1, 0] == pytest.approx([0, 0, 1])
    yaw, pitch, roll = 0.3, -0.4, 1.1
    b = Cuboid.from_euler((0, 0, 0), (1, 2, 3), yaw, pitch, roll)
    expected = (
        euler_to_rotation(yaw=yaw) @ euler_to_rotation(pitch=pitch) @ euler_to_rotation(roll=roll)
    )
    assert b.rotation_matrix == pytest.approx(expected)


def test_descriptors() -> None:
    s = Sphere((1.0, 2.0, 3.0), 1.5, influence=2.0)
    assert s.centroid == pytest.approx([1, 2, 3]) and s.bounding_radius == 1.5
    assert s.influence == 2.0
    b = Cuboid.from_euler((4.0, 5.0, 6.0), (1.0, 2.0, 2.0), yaw=0.7)
    assert b.centroid == pytest.approx([4, 5, 6]) and b.bounding_radius == pytest.approx(3.0)
    assert b.influence == 3.0
    cup = UShape((10.0, 10.0, 7.5), (-1.0, 0.0, 0.0))
    assert cup.centroid == pytest.approx([10, 10, 7.5])
    assert cup.bounding_radius == pytest.approx(0.5 * math.sqrt(4.3**2 + 4.6**2 + 4.6**2))
    # R is attained: the farthest wall corner is at the bounding radius.
    corners = np.array(
        [
            np.asarray(w.center) + w.rotation_matrix @ ((2 * np.array(sg) - 1) * w.half_extents)
            for w in cup.walls
            for sg in np.ndindex(2, 2, 2)
        ]
    )
    assert np.linalg.norm(corners - cup.centroid, axis=1).max() == pytest.approx(
        cup.bounding_radius
    )
    assert s.primitives() == (s,) and b.primitives() == (b,) and cup.primitives() == cup.walls


def test_cup_walls_and_frame() -> None:
    cup = cup_x()
    assert len(cup.walls) == 5
    assert cup.frame[:, 0] == pytest.approx([1, 0, 0])  # axis = -opening
    assert cup.frame[:, 2] == pytest.approx([0, 0, -1])  # height axis = up
    # Wall volumes add up to the outer box minus the cavity (the walls do not overlap).
    volume = sum(8 * np.prod(w.half_extents) for w in cup.walls)
    assert volume == pytest.approx(4.3 * 4.6 * 4.6 - 4.0 * 4.0 * 4.0)
    # ... and fill exactly the outer box [-2.15, 2.15] x [-2.3, 2.3] x [-2.3, 2.3].
    lo = np.min([np.asarray(w.center) - w.half_extents for w in cup.walls], axis=0)
    hi = np.max([np.asarray(w.center) + w.half_extents for w in cup.walls], axis=0)
    assert lo == pytest.approx([-2.15, -2.3, -2.3]) and hi == pytest.approx([2.15, 2.3, 2.3])
    # An opening along `up` still builds a proper frame.
    vertical = UShape((0.0, 0.0, 0.0), (0.0, 0.0, -1.0))
    f = vertical.frame
    assert f.T @ f == pytest.approx(np.eye(3)) and np.linalg.det(f) == pytest.approx(1.0)
    assert f[:, 0] == pytest.approx([0, 0, 1])
    assert ray(vertical, (0, 0, -10), (0, 0, 1)) == pytest.approx(10.0 + 1.85)
    # `up` within round-off of the axis, or nearly so, still gives valid walls.
    for tilt in (1e-15, 1e-9, 1e-7, 1e-5):
        nearly = UShape((0.0, 0.0, 0.0), (tilt, 0.0, 1.0))
        assert len(nearly.walls) == 5
        assert nearly.frame.T @ nearly.frame == pytest.approx(np.eye(3), abs=1e-12)


def test_cup_contains_in_envelope() -> None:
    cup = cup_x()
    p = np.array(
        [
            [-0.15, 0.0, 0.0],  # cavity centre
            [-2.1, 1.9, -1.9],  # just inside the opening, near a corner
            [5.0, 0.0, 0.0],  # outside, behind the cup
            [-3.0, 0.0, 0.0],  # outside, in front of the opening
            [2.0, 0.0, 0.0],  # inside the back wall
            [0.0, 2.15, 0.0],  # inside a side wall
            [0.0, 0.0, -2.15],  # inside the top wall
        ]
    )
    assert cup.contains_in_envelope(p).tolist() == [True, True, False, False, False, False, False]
    # A rotated cup: the cavity centre sits 0.15 m from the centre towards the opening.
    tilted = UShape((3.0, -2.0, 5.0), (0.3, -0.5, 0.8), up=(1.0, 0.0, 0.0))
    inside = np.asarray(tilted.center) + 0.15 * np.asarray(tilted.opening)
    assert tilted.contains_in_envelope(inside[None])[0]
    assert sdf1(tilted, inside) == pytest.approx(2.0)
