"""The sonar's cone cull (issue 29): skipping the primitives outside each vehicle's beam cone
changes no range, bit for bit, and a culled primitive is one that no beam of the cone meets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvbench.envs import geometry
from auvbench.envs.families import FAMILIES
from auvbench.envs.kinematics import body_to_earth
from auvbench.envs.obstacles import Cuboid, Sphere, UShape, pack
from auvbench.envs.sonar import Sonar
from auvbench.envs.splits import make_scene
from auvbench.jit import use_backend


def _poses(rng: np.random.Generator, n: int, centre: np.ndarray, spread: float) -> tuple:
    pos = centre + rng.uniform(-spread, spread, (n, 3))
    theta = rng.uniform(-1.2, 1.2, n)
    psi = rng.uniform(-math.pi, math.pi, n)
    return pos, body_to_earth(theta, psi)


def _both(sonar: Sonar, packed, pos: np.ndarray, rot: np.ndarray) -> tuple:
    spheres, boxes = packed.kernel_arrays
    args = (spheres, boxes, pos, rot, sonar._body_t, float(sonar.max_range))
    return geometry.beam_hits(*args), geometry.beam_hits(*args, False)


@pytest.mark.parametrize("family", FAMILIES)
def test_culled_ranges_equal_the_unculled_cast_bit_for_bit(family: str) -> None:
    sonar = Sonar()
    rng = np.random.default_rng(3)
    for seed in range(4):
        scene = make_scene(family, "hard", "still", seed)
        packed = pack(scene.obstacles)
        mid = 0.5 * (np.asarray(scene.start) + np.asarray(scene.goal))
        pos, rot = _poses(rng, 400, mid, 8.0)
        culled, full = _both(sonar, packed, pos, rot)
        assert np.array_equal(culled, full)
        assert (culled < sonar.max_range).mean() > 0.01  # the casts see obstacles


def test_primitives_on_the_edge_of_the_cone_and_a_wide_sonar() -> None:
    # balls and boxes placed just inside, on and just outside the cone of the outermost beams,
    # at every distance, and sonars whose field of view makes the cone wide (or no cone at all)
    rng = np.random.default_rng(7)
    for sonar in (Sonar(), Sonar(n_azimuth=7, n_elevation=3, fov_azimuth=math.radians(170),
                                 fov_elevation=math.radians(100)), Sonar(n_azimuth=1,
                                 n_elevation=1)):  # fmt: skip
        cos_t, sin_t = geometry.beam_cone(sonar._body_t)
        t = math.atan2(sin_t, cos_t)
        obstacles = []
        for k in range(60):
            dist = rng.uniform(0.5, 12.0)
            radius = rng.uniform(0.05, 2.0)
            beta = math.asin(min(radius / dist, 1.0))
            angle = t + beta + rng.choice([-1e-3, -1e-7, 0.0, 1e-7, 1e-3])
            phi = rng.uniform(0, 2 * math.pi)
            d = np.array([math.cos(angle), math.sin(angle) * math.cos(phi),
                          math.sin(angle) * math.sin(phi)])  # fmt: skip
            centre = tuple(d * dist)
            if k % 2:
                obstacles.append(Sphere(centre, radius))
            else:
                h = radius / math.sqrt(3)
                obstacles.append(Cuboid(centre, (h, h, h)))
        packed = pack(obstacles)
        pos = np.zeros((1, 3))
        rot = np.eye(3)[None]
        culled, full = _both(sonar, packed, pos, rot)
        assert np.array_equal(culled, full)
        # turned vehicles see the same as their unculled cast too
        pos, rot = _poses(rng, 200, np.zeros(3), 1.0)
        culled, full = _both(sonar, packed, pos, rot)
        assert np.array_equal(culled, full)


def test_a_culled_ball_is_one_no_direction_of_the_cone_meets() -> None:
    rng = np.random.default_rng(11)
    cos_t, sin_t = geometry.beam_cone(Sonar()._body_t)
    t = math.atan2(sin_t, cos_t)
    cone = np.array([1.0, 0.0, 0.0, cos_t, sin_t])
    # directions filling the cone densely (its rim included)
    u = rng.uniform(0, 1, 20000)
    angle = np.arccos(1 - u * (1 - math.cos(t)))
    angle[:2000] = t
    phi = rng.uniform(0, 2 * math.pi, angle.size)
    dirs = np.stack([np.cos(angle), np.sin(angle) * np.cos(phi), np.sin(angle) * np.sin(phi)], 1)
    culled = kept = 0
    for _ in range(400):
        v = rng.normal(size=3) * rng.uniform(0.5, 10)
        r = rng.uniform(0.1, 3.0)
        d2 = float(v @ v)
        out = geometry._outside_cone(v[0], v[1], v[2], d2, r, cone)
        # the rays through the ball: the perpendicular distance of its centre from the ray is
        # below r, with the closest point ahead
        along = dirs @ v
        perp2 = d2 - along**2
        meets = bool(np.any((perp2 <= r * r) & (along >= 0))) or d2 <= r * r
        assert not (out and meets), (v, r)
        culled += out
        kept += not out
    assert culled > 50 and kept > 50
    # no cone: nothing is culled, whatever lies behind the origin
    assert not geometry._outside_cone(-5.0, 0.0, 0.0, 25.0, 0.5, np.array([1.0, 0, 0, 0.0, 1.0]))
    assert geometry.beam_cone(Sonar(fov_azimuth=math.radians(200))._body_t) == (0.0, 1.0)


def test_both_backends_cull_alike() -> None:
    sonar = Sonar(n_azimuth=8, n_elevation=4)
    scene = make_scene("Clutter", "hard", "still", 1)
    packed = pack((*scene.obstacles, UShape((15.0, 0.0, 10.0), (1.0, 0.0, 0.0))))
    mid = 0.5 * (np.asarray(scene.start) + np.asarray(scene.goal))
    pos, rot = _poses(np.random.default_rng(5), 40, mid, 8.0)
    compiled = _both(sonar, packed, pos, rot)
    with use_backend("numpy"):
        plain = _both(sonar, packed, pos, rot)
    for a, b in zip(compiled, plain, strict=True):
        assert np.array_equal(a, b)
    assert np.array_equal(*compiled)
