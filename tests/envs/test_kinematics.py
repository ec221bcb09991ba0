"""Oracles for the kinematics of paper eq. (1) and the integrator."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auvbench.envs.current import NoCurrent, UniformCurrent
from auvbench.envs.kinematics import (
    Vehicle,
    body_to_earth,
    body_velocity_to_earth,
    integrate,
    segment_point_distance,
)

angle = st.floats(-1.0, 1.0)


@settings(max_examples=50, deadline=None)
@given(theta=angle, psi=st.floats(-math.pi, math.pi), u=st.floats(0.1, 3), w=st.floats(-1, 1))
def test_rotation_matches_eq1(theta: float, psi: float, u: float, w: float) -> None:
    rot = body_to_earth(np.array([theta]), np.array([psi]))[0]
    assert np.allclose(rot @ rot.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(rot) == pytest.approx(1.0)
    v = body_velocity_to_earth(np.array([theta]), np.array([psi]), u, w)[0]
    assert np.allclose(rot @ np.array([u, 0.0, w]), v, atol=1e-12)
    # Row 3 of eq. (1) with the typo fixed: z' = -u sin theta + w cos theta.
    assert v[2] == pytest.approx(-u * math.sin(theta) + w * math.cos(theta))


def test_nose_up_is_shallower() -> None:
    v = body_velocity_to_earth(np.array([0.3]), np.array([0.0]), 1.0, 0.0)[0]
    assert v[2] < 0 and v[0] > 0 and v[1] == pytest.approx(0.0)


def test_still_water_constant_heading_moves_speed_times_t() -> None:
    veh = Vehicle(speed=1.5)
    state = np.array([[1.0, 2.0, 3.0, -0.4, 2.0]])
    t = np.zeros(1)
    for _ in range(100):
        state = integrate(state, np.zeros((1, 2)), NoCurrent(), t, 0.1, veh)
        t = t + 0.1
    direction = body_velocity_to_earth(np.array([-0.4]), np.array([2.0]), 1.0, 0.0)[0]
    assert np.allclose(state[0, :3], np.array([1.0, 2.0, 3.0]) + 1.5 * 10.0 * direction, atol=1e-9)


def test_uniform_current_drift_is_c_times_t() -> None:
    veh = Vehicle(speed=1.0)
    c = np.array([0.3, -0.2, 0.05])
    state0 = np.array([[0.0, 0.0, 0.0, 0.2, 0.7]])
    state, t = state0.copy(), np.zeros(1)
    for _ in range(250):
        state = integrate(state, np.zeros((1, 2)), UniformCurrent(tuple(c)), t, 0.04, veh)
        t = t + 0.04
    still, t = state0.copy(), np.zeros(1)
    for _ in range(250):
        still = integrate(still, np.zeros((1, 2)), NoCurrent(), t, 0.04, veh)
        t = t + 0.04
    assert np.allclose(state[0, :3] - still[0, :3], c * 10.0, atol=1e-9)


@settings(max_examples=50, deadline=None)
@given(actions=st.lists(st.tuples(angle, angle), min_size=1, max_size=60))
def test_pitch_never_exceeds_limit_and_rates_are_bounded(actions: list) -> None:
    veh = Vehicle(max_rate=1.0)
    state, t = np.zeros((1, 5)), np.zeros(1)
    for a in actions:
        new = integrate(state, np.array([a]), NoCurrent(), t, 0.25, veh)
        assert abs(new[0, 3]) <= veh.max_pitch + 1e-12
        assert abs(new[0, 3] - state[0, 3]) <= 0.25 + 1e-12
        dpsi = (new[0, 4] - state[0, 4] + math.pi) % (2 * math.pi) - math.pi
        assert abs(dpsi) <= 0.25 + 1e-12
        state = new


def test_point_mass_sets_direction_instantly() -> None:
    veh = Vehicle(max_rate=None)
    state = np.zeros((1, 5))
    new = integrate(state, np.array([[0.0, 0.5]]), NoCurrent(), np.zeros(1), 0.1, veh)
    assert new[0, 4] == pytest.approx(math.pi / 2)
    new = integrate(state, np.array([[1.0, 0.0]]), NoCurrent(), np.zeros(1), 0.1, veh)
    assert new[0, 3] == pytest.approx(veh.max_pitch)


def test_swept_goal_distance() -> None:
    p0, p1 = np.array([[0.0, 0.0, 0.0]]), np.array([[2.0, 0.0, 0.0]])
    d, s = segment_point_distance(p0, p1, np.array([1.0, 0.01, 0.0]))
    assert d[0] == pytest.approx(0.01) and s[0] == pytest.approx(0.5)
    d, s = segment_point_distance(p0, p1, np.array([3.0, 0.0, 0.0]))
    assert d[0] == pytest.approx(1.0) and s[0] == 1.0
    d, s = segment_point_distance(p0, p0, np.array([0.0, 3.0, 4.0]))
    assert d[0] == pytest.approx(5.0) and s[0] == 0.0


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"speed": 0.0}, "speed"),
        ({"max_rate": -1.0}, "max_rate"),
        ({"max_pitch": 2.0}, "max_pitch"),
        ({"heave": float("nan")}, "heave"),
    ],
)
def test_bad_vehicle_names_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        Vehicle(**kwargs)
