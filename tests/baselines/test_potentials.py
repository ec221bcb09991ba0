"""The paper's formulas, eq. (2)-(5) and (8)-(16): every force is the gradient of its potential,
the typos are fixed, and the kernel assembles them over obstacles as the formulas say."""

import math

import numpy as np
import pytest

from auvbench.baselines import potentials as pt
from auvbench.baselines.potential_field.field import (
    APF_MODEL,
    MPF_MODEL,
    Field,
    FieldObstacles,
    Gains,
    box_frame,
    box_gap,
    box_offset,
    field_force,
    group_repulsion,
    nearest_box_group,
    sphere_repulsion,
)
from auvbench.baselines.potential_field.path import cycle_force, first_steps, predict_path
from auvbench.envs.obstacles import Cuboid, Sphere, UShape

RNG = np.random.default_rng(20240501)
#: Gains of the kernels' tests after the model: lambda_1, lambda_2, a, use_m, U_repmax.
GAINS = (2.0, 3.0, 0.5, True, 30.0)


def _grad(f, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central finite-difference gradient of a scalar function of a 3-vector."""
    g = np.zeros(3)
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        g[k] = (f(x + e) - f(x - e)) / (2 * h)
    return g


def _sphere_geometry(centre: np.ndarray, radius: float):
    def d_xo(x: np.ndarray) -> float:
        return float(np.linalg.norm(x - centre) - radius)

    def n_ox(x: np.ndarray) -> np.ndarray:
        return (x - centre) / np.linalg.norm(x - centre)

    return d_xo, n_ox


GOAL = np.array([20.0, 20.0, 15.0])
CENTRE = np.array([19.5, 19.5, 14.0])


def _points_near_obstacle(n: int, low: float, high: float) -> list[np.ndarray]:
    """Points whose distance to the GNRON sphere's surface is in [low, high] m."""
    out = []
    while len(out) < n:
        u = RNG.normal(size=3)
        x = CENTRE + (0.5 + RNG.uniform(low, high)) * u / np.linalg.norm(u)
        if np.linalg.norm(x - GOAL) > 0.05:
            out.append(x)
    return out


def test_apf_forces_are_gradients_of_eq3_and_eq4() -> None:
    d_xo, n_ox = _sphere_geometry(CENTRE, 0.5)
    for x in _points_near_obstacle(20, 0.1, 2.9):
        r = np.linalg.norm(GOAL - x)
        grad_att = _grad(lambda p: pt.attractive_potential(np.linalg.norm(GOAL - p), 2.0), x)
        assert np.allclose(-grad_att, pt.attractive_force(r, 2.0) * (GOAL - x) / r, rtol=1e-6)
        grad_rep = _grad(lambda p: pt.repulsive_potential(d_xo(p), 3.0, 3.0), x)
        assert np.allclose(-grad_rep, pt.repulsive_force(d_xo(x), 3.0, 3.0) * n_ox(x), rtol=1e-5)
    assert pt.repulsive_potential(3.0, 3.0, 3.0) == 0.0 == pt.repulsive_force(3.5, 3.0, 3.0)
    assert pt.total_potential(1.5, 2.0) == 3.5


def test_modified_repulsion_eq10_is_the_gradient_of_eq8_with_a_over_2() -> None:
    d_xo, n_ox = _sphere_geometry(CENTRE, 0.5)
    l2, d_o, a = 3.0, 3.0, 0.5
    for x in _points_near_obstacle(20, 0.1, 2.9):
        r = np.linalg.norm(GOAL - x)

        def u(p: np.ndarray) -> float:
            return pt.modified_repulsive_potential(d_xo(p), np.linalg.norm(GOAL - p), l2, d_o, a)

        c_ox, c_xg = pt.modified_repulsive_force(d_xo(x), r, l2, d_o, a)
        force = c_ox * n_ox(x) + c_xg * (GOAL - x) / r
        assert np.allclose(-_grad(u, x), force, rtol=1e-5, atol=1e-9)
    # The paper's printed coefficient n/2 (read as n = 1) is not the gradient unless a = 1.
    c_ox, c_xg = pt.modified_repulsive_force(1.0, 2.0, l2, d_o, a)
    w = 1.0 - 1.0 / d_o
    assert c_xg == pytest.approx(a / 2 * l2 * w * w * 2.0 ** (a - 1))
    assert c_xg != pytest.approx(1 / 2 * l2 * w * w * 2.0 ** (a - 1))


def test_modified_repulsion_vanishes_at_the_goal_and_pulls_towards_it() -> None:
    # GNRON: at G the repulsion along n_OX vanishes (|d_XG|^a -> 0) and F_rep2 points to G.
    c_ox, c_xg = pt.modified_repulsive_force(0.72, 1e-8, 3.0, 3.0, 0.5)
    assert abs(c_ox) < 1e-3 and c_xg > 0
    assert pt.modified_repulsive_force(3.0, 1.0, 3.0, 3.0, 0.5) == (0.0, 0.0)


def test_max_repulsion_eq10_uses_one_plus_d_squared() -> None:
    d_xo, n_ox = _sphere_geometry(CENTRE, 0.5)
    for x in _points_near_obstacle(10, 0.05, 2.0):
        grad = _grad(lambda p: pt.max_repulsive_potential(d_xo(p), 40.0), x)
        force = pt.max_repulsive_force(d_xo(x), 40.0) * n_ox(x)
        assert np.allclose(-grad, force, rtol=1e-5)
    d = 0.8
    printed = d * 40.0 / (1.0 + d) ** 2  # the paper's (1 + |d_in|)^-2
    assert pt.max_repulsive_force(d, 40.0) != pytest.approx(printed)
    assert pt.max_repulsive_potential(0.0, 40.0) == 20.0  # U_repmax / 2 at the surface


def test_attenuation_eq13() -> None:
    assert pt.attenuation(0.0, 2.0) == 1.0
    assert pt.attenuation(1.5, 2.0) == pytest.approx(math.exp(-2.25))
    hs = np.linspace(0, 5, 50)
    bs = [pt.attenuation(h, 2.0) for h in hs]
    assert all(b1 > b2 for b1, b2 in zip(bs, bs[1:], strict=False))


def _rz(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("b", [0.0, 0.3, 1.0])
def test_rotation_eq12_is_rz_of_b_theta(b: float) -> None:
    theta = 2.4
    c, s = math.cos(theta), math.sin(theta)
    cb, sb = math.cos(b * theta), math.sin(b * theta)
    # The three matrices exactly as printed in eq. (12).
    first = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1.0]])
    middle = np.array([[cb, -sb, 0], [sb, cb, 0], [0, 0, 1.0]])
    last = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    printed = first @ middle @ last
    rc, rs = pt.rotation(b, theta)
    assert np.allclose(printed, _rz(math.atan2(rs, rc)), atol=1e-12)
    if b == 0.0:
        assert np.allclose(printed, np.eye(3))
    if b == 1.0:
        assert np.allclose(printed, last)


def test_distance_factor_keeps_the_attraction_from_decaying() -> None:
    assert pt.distance_factor(100.0) == pytest.approx(1.0, abs=1e-3)
    d = np.linspace(0.01, 10, 2000)
    f = np.array([pt.modified_attractive_force(x, 2.8, pt.distance_factor(x)) for x in d])
    # |F_att| = lambda_1 (d + 1/d) >= 2 lambda_1, with the minimum at d = 1 ...
    assert f.min() == pytest.approx(2 * 2.8, rel=1e-4) and d[f.argmin()] == pytest.approx(1, 0.01)
    # ... and it is conservative: the gradient of lambda_1 (d^2/2 + ln d).
    u = lambda x: 2.8 * (0.5 * x * x + math.log(x))  # noqa: E731
    for x in (0.05, 0.5, 3.0):
        num = (u(x + 1e-6) - u(x - 1e-6)) / 2e-6
        assert num == pytest.approx(pt.modified_attractive_force(x, 2.8, pt.distance_factor(x)))
    assert pt.modified_attractive_force(2.0, 2.0, 1.0) == pt.attractive_force(2.0, 2.0)


def test_cycle_force() -> None:
    a, b = (5.0, 1.0, 0.0), (-23.0, 1.0, 0.0)
    assert cycle_force(a, b) == pytest.approx(1.0)  # opposed along x: the y part remains
    assert cycle_force((3.0, 0, 0), (4.0, 0, 0)) == pytest.approx(3.0)  # same way: the smaller
    assert cycle_force((0, 0, 0), (0, 0, 0)) == 0.0


def test_nearest_box_group_matches_the_world_model() -> None:
    cup = UShape(center=(1.0, 2.0, 3.0), opening=(-1.0, -0.5, -0.3))
    box = Cuboid.from_euler((-3.0, 0.0, 1.0), (0.5, 1.0, 0.3), yaw=0.7, pitch=0.2)
    arrays = FieldObstacles.from_obstacles((cup, box), None, 1.0)
    pts = RNG.uniform(-6, 6, (300, 3))
    boxes = (arrays.box_centers, arrays.box_rotations, arrays.box_halves)
    for ob, (first, end) in zip((cup, box), arrays.groups[:, :2].astype(int), strict=True):
        sd = ob.signed_distance(pts)
        cp = ob.closest_point(pts)
        for p, dist, q in zip(pts, sd, cp, strict=True):
            if dist <= 1e-6:
                continue
            d, nx, ny, nz = nearest_box_group(*p, *boxes, first, end)
            assert d == pytest.approx(dist, abs=1e-12)
            assert np.allclose([nx, ny, nz], (p - q) / dist, atol=1e-9)


def _scene_total(model: int, use_m: bool):
    """A sphere and a rotated box (influence 3) and a goal, with the potential of eq. (2)."""
    sphere = Sphere((1.0, 0.5, 0.0), 0.7, influence=3.0)
    box = Cuboid.from_euler((-1.5, -0.5, 0.5), (0.4, 0.8, 0.5), yaw=0.4, influence=3.0)
    arrays = FieldObstacles.from_obstacles((sphere, box), None, 0.0)
    goal = np.array([0.2, 3.0, -0.8])
    l1, l2, a = 2.0, 3.0, 0.5
    field = Field(goal, arrays, Gains(model, l1, l2, a, use_m, 30.0))

    def potential(x: np.ndarray) -> float:
        r = float(np.linalg.norm(goal - x))
        if model == APF_MODEL:
            u = pt.attractive_potential(r, l1)
        else:
            u = l1 * (0.5 * r * r + (math.log(r) if use_m else 0.0))
        for ob in (sphere, box):
            d = float(ob.signed_distance(x[None])[0])
            if model == APF_MODEL:
                u += pt.repulsive_potential(d, l2, 3.0)
            else:
                u += pt.modified_repulsive_potential(d, r, l2, 3.0, a)
        return pt.total_potential(u, 0.0)

    def force(x: np.ndarray) -> np.ndarray:
        return np.array(field_force(*x, field, 1.0, 0.0))

    return sphere, box, goal, potential, force


@pytest.mark.parametrize(
    ("model", "use_m"), [(APF_MODEL, False), (MPF_MODEL, False), (MPF_MODEL, True)]
)
def test_field_force_is_minus_the_gradient_of_the_total_potential(model: int, use_m: bool) -> None:
    sphere, box, goal, potential, force = _scene_total(model, use_m)
    checked = 0
    while checked < 40:
        x = RNG.uniform(-4, 4, 3)
        d = min(sphere.signed_distance(x[None])[0], box.signed_distance(x[None])[0])
        if d < 0.1 or np.linalg.norm(goal - x) < 0.1:
            continue
        assert np.allclose(force(x), -_grad(potential, x), rtol=1e-5, atol=1e-6)
        checked += 1


def test_rotation_turns_only_the_attraction_about_z() -> None:
    _, _, goal, _, _ = _scene_total(MPF_MODEL, True)
    field = Field(goal, FieldObstacles.from_obstacles((), None, 0.0), Gains(MPF_MODEL, *GAINS))
    x = np.array([5.0, -5.0, 2.0])
    plain = np.array(field_force(*x, field, 1.0, 0.0))
    c, s = pt.rotation(0.6, 2.5)
    turned = np.array(field_force(*x, field, c, s))
    assert np.allclose(turned, _rz(0.6 * 2.5) @ plain, atol=1e-12)


def test_compiled_and_python_kernels_agree() -> None:
    sphere, box, goal, _, _ = _scene_total(MPF_MODEL, True)
    arrays = FieldObstacles.from_obstacles((sphere, box), None, 0.0)
    field = Field(goal, arrays, Gains(MPF_MODEL, *GAINS))
    for x in RNG.uniform(-4, 4, (50, 3)):
        args = (*x, field, math.cos(1.0), math.sin(1.0))
        assert np.allclose(field_force(*args), field_force.py_func(*args), rtol=1e-12, atol=0)


def test_inner_regime_of_an_open_obstacle_uses_the_maximum_repulsion() -> None:
    # Eq. (8), third case: within R of the cup's centroid the repulsion is F_rep3 of the nearest
    # wall; outside it, eq. (10). Solid obstacles never have the regime.
    cup = UShape(center=(0.0, 0.0, 0.0), opening=(-1.0, 0.0, 0.0), influence=3.0)
    arrays = FieldObstacles.from_obstacles((cup,), None, 1.0)
    assert FieldObstacles.from_obstacles((Sphere((0, 0, 0), 1.0),), None, 1.0).spheres[0, 5] == 0
    goal = np.array([30.0, 0.0, 0.0])
    field = Field(goal, arrays, Gains(MPF_MODEL, *GAINS))
    for x, inner in ((np.array([0.3, 0.4, -0.2]), True), (np.array([0.3, 1.2, -0.2]), False)):
        total = np.array(field_force(*x, field, 1.0, 0.0))
        r = np.linalg.norm(goal - x)
        n_xg = (goal - x) / r
        att = pt.modified_attractive_force(r, 2.0, pt.distance_factor(r)) * n_xg
        d = float(cup.signed_distance(x[None])[0])
        n_ox = (x - cup.closest_point(x[None])[0]) / d
        if inner:
            rep = pt.max_repulsive_force(d, 30.0) * n_ox
        else:
            c_ox, c_xg = pt.modified_repulsive_force(d, r, 3.0, 3.0, 0.5)
            rep = c_ox * n_ox + c_xg * n_xg
        assert np.allclose(total, att + rep, atol=1e-9)


def _clutter() -> tuple[FieldObstacles, np.ndarray]:
    """Balls, a rotated box and an open cup (each its own influence, inner radius 1) and a
    goal: every kind of term of the field."""
    obstacles = (
        Sphere((2.0, 1.0, 0.0), 0.8, influence=3.0),
        Sphere((-2.5, 2.0, 1.0), 1.2, influence=2.0),
        Sphere((0.5, -3.0, -1.0), 0.5, influence=4.0),
        Cuboid.from_euler((-1.0, -1.0, 2.5), (0.6, 1.0, 0.4), yaw=0.5, pitch=0.3, influence=2.5),
        UShape(center=(4.0, -2.0, 1.0), opening=(-1.0, 0.3, 0.2), influence=3.0),
    )
    return FieldObstacles.from_obstacles(obstacles, None, 1.0), np.array([6.0, 5.0, -2.0])


@pytest.mark.parametrize(
    ("model", "use_m", "angle"),
    [(APF_MODEL, True, 0.0), (MPF_MODEL, True, 0.0), (MPF_MODEL, False, 2.4)],
)
def test_predict_path_steps_along_field_force_bit_for_bit(
    model: int, use_m: bool, angle: float
) -> None:
    # predict_path writes field_force's sum out (and skips obstacles that cannot reach the
    # path yet, first_steps): each point must be the last one plus a step along field_force
    # there, to the bit, and H the smallest cycle_force.
    arrays, goal = _clutter()
    c, s = math.cos(angle), math.sin(angle)
    field = Field(goal, arrays, Gains(model, 2.0, 3.0, 0.5, use_m, 30.0))
    step, reached_goal = 0.15, 0
    for _ in range(60):
        path = np.zeros((61, 3))
        path[0] = RNG.uniform(-9, 9, 3)
        n, reached, h = predict_path(path, 60, step, 60, field, c, s)
        assert n == 61 or reached
        reached_goal += reached
        forces = [field_force(*path[k], field, c, s) for k in range(n - 1)]  # one per step
        for k in range(n - 1):
            fx, fy, fz = forces[k]
            if reached and k == n - 2:
                assert np.array_equal(path[k + 1], goal)
                continue
            fn = math.sqrt(fx * fx + fy * fy + fz * fz)
            px, py, pz = path[k]
            expected = (px + step * fx / fn, py + step * fy / fn, pz + step * fz / fn)
            assert tuple(path[k + 1]) == expected, k
        cycles = [math.sqrt(sum(v * v for v in forces[0]))]
        cycles += [cycle_force(forces[k - 1], forces[k]) for k in range(1, len(forces))]
        assert h == min(cycles)
    assert reached_goal > 0 or angle != 0.0  # some paths end on the goal


def test_first_steps_bounds_where_an_obstacle_can_act() -> None:
    # Obstacle i cannot act at a point within first * step of X (any point, not only the path's):
    # the bound predict_path relies on to skip it there.
    arrays, goal = _clutter()
    gains = Gains(MPF_MODEL, *GAINS)
    boxes = (arrays.box_centers, arrays.box_rotations, arrays.box_halves)
    step, n_steps = 0.15, 50
    first_s = np.empty(len(arrays.spheres), dtype=np.int64)
    first_g = np.empty(len(arrays.groups), dtype=np.int64)
    skipped = 0
    for _ in range(200):
        x = RNG.uniform(-15, 15, 3)
        first_steps(*x, n_steps, step, arrays, MPF_MODEL, first_s, first_g)
        assert ((0 <= first_s) & (first_s <= n_steps)).all()
        assert ((0 <= first_g) & (first_g <= n_steps)).all()
        skipped += int(first_s.sum() + first_g.sum())
        for _ in range(10):
            u = RNG.normal(size=3)
            p = x + u / np.linalg.norm(u) * RNG.uniform(0, 1) * step * n_steps
            k = np.linalg.norm(p - x) / step  # p could be path point ceil(k) or later
            r = float(np.linalg.norm(goal - p))
            for i in np.flatnonzero(first_s > k):
                assert not sphere_repulsion(*p, arrays.spheres, i, r, gains)[0]
            for g in range(len(arrays.groups)):
                first, end = arrays.groups[g, :2].astype(int)
                nearest = nearest_box_group(*p, *boxes, first, end)
                hit = group_repulsion(*p, arrays.groups, g, nearest, r, gains)
                inner = np.linalg.norm(p - arrays.groups[g, 2:5]) < arrays.groups[g, 6]
                assert not (first_g[g] > k and (hit[0] or inner))
    # the slab bound of box_gap is a lower bound of box_offset's distance
    for x in RNG.uniform(-8, 8, (500, 3)):
        for j in range(len(arrays.box_centers)):
            gap = box_gap(box_frame(*x, arrays.box_centers, arrays.box_rotations, j), boxes[2], j)
            assert gap <= box_offset(*x, *boxes, j)[0] + 1e-12
    assert skipped > 0
