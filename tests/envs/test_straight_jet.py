"""Oracles for the straight jet and the ``tail-jet`` regime that sets its direction per route."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auvbench.envs.current import MeanderingJet, PhasedField, StraightJet
from auvbench.envs.current_regimes import REGIMES, CurrentRegime
from auvbench.envs.families import FAMILIES
from auvbench.envs.splits import make_scene


def test_values_by_hand() -> None:
    # axis through (1, 2) along +y (phase pi/2): the distance from it is -(x - 1)
    jet = StraightJet(phase=math.pi / 2, x0=1.0, y0=2.0, length_scale=2.0, peak_speed=1.5)
    pts = np.array([[1.0, -7.0, 3.0], [3.0, 0.0, 0.0], [-1.0, 5.0, 9.0], [101.0, 0.0, 0.0]])
    v = jet.velocity(pts, 4.0)
    sech2 = 1.0 / math.cosh(1.0) ** 2  # two metres off the axis, L = 2 m
    np.testing.assert_allclose(v[0], [0.0, 1.5, 0.0], atol=1e-12)  # on the axis: U along it
    np.testing.assert_allclose(v[1], [0.0, 1.5 * sech2, 0.0], atol=1e-12)
    np.testing.assert_allclose(v[2], [0.0, 1.5 * sech2, 0.0], atol=1e-12)  # symmetric profile
    np.testing.assert_allclose(v[3], 0.0, atol=1e-12)  # far off the axis: still water
    assert np.all(v[:, 2] == 0.0)


@settings(max_examples=100, deadline=None)
@given(
    x=st.floats(-20, 20),
    y=st.floats(-20, 20),
    t=st.floats(0, 100),
    phase=st.floats(0, 2 * math.pi),
)
def test_flow_is_along_the_axis_divergence_free_and_steady(
    x: float, y: float, t: float, phase: float
) -> None:
    jet = StraightJet(phase=phase, x0=2.0, y0=-1.0, length_scale=3.0, peak_speed=1.2)
    p = np.array([[x, y, 0.0]])
    v = jet.velocity(p, t)[0]
    # parallel to the direction ``phase``, never against it, and at most U
    assert abs(v[0] * math.sin(phase) - v[1] * math.cos(phase)) < 1e-12
    assert v[0] * math.cos(phase) + v[1] * math.sin(phase) >= 0.0
    assert float(np.hypot(v[0], v[1])) <= 1.2 + 1e-12
    np.testing.assert_array_equal(jet.velocity(p, t + 17.0), jet.velocity(p, t))  # steady
    h = 1e-4
    q = np.array([[x + h, y, 0], [x - h, y, 0], [x, y + h, 0], [x, y - h, 0]])
    w = jet.velocity(q, t)
    assert abs((w[0, 0] - w[1, 0]) / (2 * h) + (w[2, 1] - w[3, 1]) / (2 * h)) < 1e-6


def test_per_point_phase_overrides_the_direction() -> None:
    jet = StraightJet(phase=0.0, x0=0.0, y0=0.0, length_scale=5.0, peak_speed=1.0)
    pts = np.zeros((2, 3))
    v = jet.velocity(pts, 0.0, np.array([0.0, math.pi]))
    np.testing.assert_allclose(v, [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]], atol=1e-12)


def test_same_but_phase_protocol_and_bad_parameters() -> None:
    jet = StraightJet(peak_speed=0.5)
    assert isinstance(jet, PhasedField)
    assert jet.same_but_phase(StraightJet(peak_speed=0.5, phase=2.0))
    assert not jet.same_but_phase(StraightJet(peak_speed=0.6))
    assert not jet.same_but_phase(MeanderingJet())
    for kwargs, name in (({"length_scale": 0.0}, "length_scale"), ({"peak_speed": 11.0},
                         "peak_speed"), ({"x0": float("nan")}, "x0")):  # fmt: skip
        with pytest.raises(ValueError, match=name):
            StraightJet(**kwargs)


@pytest.mark.parametrize("family", FAMILIES)
def test_tail_jet_flows_along_every_route(family: str) -> None:
    regime = REGIMES["tail-jet"]
    assert regime.along_route
    for seed in range(6):
        scene = make_scene(family, "medium", "tail-jet", seed)
        a, b = np.asarray(scene.start), np.asarray(scene.goal)
        heading = math.atan2(b[1] - a[1], b[0] - a[0])
        assert scene.current.phase == heading
        # the flow at every point of the straight route has no component against the route
        pts = a + np.linspace(0.0, 1.0, 101)[:, None] * (b - a)
        assert np.all(scene.current.velocity(pts, 0.0) @ (b - a) >= 0.0)
        # the phase is not drawn: the other regimes' draws after it are unchanged
        still = make_scene(family, "medium", "still", seed)
        assert (still.start, still.goal, still.obstacles) == (scene.start, scene.goal,
                                                              scene.obstacles)  # fmt: skip


def test_along_route_regime_needs_the_route() -> None:
    regime = CurrentRegime("x", StraightJet(), (0.0, 1.0), "x", along_route=True)
    with pytest.raises(ValueError, match="start and goal"):
        regime.scene_field(np.random.default_rng(0))
    field = regime.scene_field(np.random.default_rng(0), (0.0, 0.0, 0.0), (-1.0, 1.0, 5.0))
    assert field.phase == pytest.approx(3 * math.pi / 4)
