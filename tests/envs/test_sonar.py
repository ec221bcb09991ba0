"""Oracles for the forward-looking sonar."""

import math

import numpy as np
import pytest

from auvbench.envs.kinematics import body_to_earth
from auvbench.envs.obstacles import Sphere, pack
from auvbench.envs.sonar import Sonar


def test_default_layout_is_240_beams_covering_the_field_of_view() -> None:
    sonar = Sonar()
    assert sonar.n_beams == 240 and sonar.shape == (10, 24)
    d = sonar.body_directions
    assert d.shape == (240, 3) and np.allclose(np.linalg.norm(d, axis=1), 1.0)
    az = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
    el = np.degrees(np.arcsin(-d[:, 2]))
    assert az.min() == pytest.approx(-60.0) and az.max() == pytest.approx(60.0)
    assert el.min() == pytest.approx(-15.0) and el.max() == pytest.approx(15.0)
    grid = d.reshape(10, 24, 3)
    assert np.all(np.diff(np.arctan2(grid[..., 1], grid[..., 0]), axis=1) > 0)  # port->starboard
    assert np.all(np.diff(-grid[..., 2], axis=0) < 0)  # top row first
    assert len(np.unique(np.round(d, 12), axis=0)) == 240


def test_sphere_dead_ahead_and_empty_water() -> None:
    sonar = Sonar(n_azimuth=3, n_elevation=3, fov_azimuth=math.radians(20), fov_elevation=0.2)
    obstacles = pack([Sphere((6.0, 0.0, 0.0), 2.0)])
    rot = body_to_earth(np.zeros(1), np.zeros(1))
    ranges, true = sonar.scan(obstacles, np.zeros((1, 3)), rot)
    assert ranges[0, 1, 1] == pytest.approx(4.0)  # centre beam: 6 - 2
    # the beam at azimuth 10 deg (starboard): near root of |t u - c| = r
    a = math.radians(10.0)
    disc = 4.0 - 36.0 * math.sin(a) ** 2
    assert ranges[0, 1, 2] == pytest.approx(6 * math.cos(a) - math.sqrt(disc))
    empty, _ = sonar.scan(pack([]), np.zeros((1, 3)), rot)
    assert np.all(empty == sonar.max_range)


def test_sonar_turns_with_the_body() -> None:
    sonar = Sonar()
    obstacles = pack([Sphere((0.0, 5.0, 0.0), 1.0)])  # due east
    ahead = body_to_earth(np.zeros(1), np.array([math.pi / 2]))
    away = body_to_earth(np.zeros(1), np.array([-math.pi / 2]))
    r_ahead, _ = sonar.scan(obstacles, np.zeros((1, 3)), ahead)
    r_away, _ = sonar.scan(obstacles, np.zeros((1, 3)), away)
    assert r_ahead.min() == pytest.approx(4.0, abs=0.05) and np.all(r_away == sonar.max_range)
    pts = sonar.hit_points(np.zeros(3), ahead[0], r_ahead[0])
    assert len(pts) == np.sum(r_ahead < sonar.max_range) > 0
    assert np.allclose(np.linalg.norm(pts - [0.0, 5.0, 0.0], axis=-1), 1.0)


def test_beams_and_hit_points_turn_with_the_body() -> None:
    # beams at azimuth -45, 0, +45 deg (port to starboard); yawed 90 deg, forward is east (+y)
    sonar = Sonar(n_azimuth=3, n_elevation=1, fov_azimuth=math.pi / 2, fov_elevation=0.1)
    rot = body_to_earth(np.zeros(1), np.array([math.pi / 2]))
    c = math.sqrt(0.5)
    east = np.array([[c, c, 0.0], [0.0, 1.0, 0.0], [-c, c, 0.0]])
    assert sonar.directions(rot)[0] == pytest.approx(east, abs=1e-12)
    pitched = body_to_earth(np.array([0.3]), np.zeros(1))  # nose up: the centre beam climbs
    assert sonar.directions(pitched)[0, 1] == pytest.approx([math.cos(0.3), 0, -math.sin(0.3)])
    p = np.array([1.0, 2.0, 3.0])
    pts = sonar.hit_points(p, rot[0], np.array([[2.0, sonar.max_range, 3.0]]))
    assert pts == pytest.approx(np.array([p + 2.0 * east[0], p + 3.0 * east[2]]), abs=1e-12)


def test_noise_and_dropout_are_seeded() -> None:
    sonar = Sonar(noise_std=0.1, dropout=0.2)
    obstacles = pack([Sphere((5.0, 0.0, 0.0), 3.0)])
    rot = body_to_earth(np.zeros(1), np.zeros(1))
    a, true = sonar.scan(obstacles, np.zeros((1, 3)), rot, [np.random.default_rng(3)])
    b, _ = sonar.scan(obstacles, np.zeros((1, 3)), rot, [np.random.default_rng(3)])
    c, _ = sonar.scan(obstacles, np.zeros((1, 3)), rot, [np.random.default_rng(4)])
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    hit = true < sonar.max_range
    dropped = (a == sonar.max_range) & hit
    assert 0.1 < dropped.sum() / hit.sum() < 0.3
    kept = hit & ~dropped
    assert 0.05 < np.std(a[kept] - true[kept]) < 0.15
    assert np.all((a >= 0) & (a <= sonar.max_range))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"n_azimuth": 0}, "n_azimuth"),
        ({"max_range": -1.0}, "max_range"),
        ({"dropout": 1.5}, "dropout"),
        ({"noise_std": float("nan")}, "noise_std"),
    ],
)
def test_bad_sonar_names_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        Sonar(**kwargs)
