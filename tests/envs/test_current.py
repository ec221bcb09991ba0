"""Oracles for the current fields (paper eq. 17-18)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auvbench.envs.current import MeanderingJet, NoCurrent, UniformCurrent

coord = st.floats(-20, 20)
time = st.floats(0, 100)


def _central(jet: MeanderingJet, p: np.ndarray, t: float, axis: int, h: float = 1e-5) -> float:
    e = np.zeros(3)
    e[axis] = h
    phi = jet.stream_function(np.stack([p + e, p - e]), t)
    return float((phi[0] - phi[1]) / (2 * h))


@pytest.mark.parametrize(
    "jet",
    [
        MeanderingJet(),
        MeanderingJet(gamma=None),
        MeanderingJet(length_scale=4.0, peak_speed=0.7, x0=3.0, y0=-2.0, phase=0.3),
    ],
)
def test_velocity_is_the_analytic_derivative_of_the_stream_function(jet: MeanderingJet) -> None:
    rng = np.random.default_rng(0)
    pts = rng.uniform(-6, 6, (50, 3))
    ts = rng.uniform(0, 50, 50)
    v = jet.velocity(pts, ts)
    for p, t, vi in zip(pts, ts, v, strict=True):
        # current = U (-d phi/d y', d phi/d x'); d/dy' = L d/dy
        scale = jet.peak_speed * jet.length_scale
        assert vi[0] == pytest.approx(-scale * _central(jet, p, t, 1), abs=1e-6)
        assert vi[1] == pytest.approx(scale * _central(jet, p, t, 0), abs=1e-6)
        assert vi[2] == 0.0


@settings(max_examples=100, deadline=None)
@given(x=coord, y=st.floats(-5, 5), t=time, phase=st.floats(0, 2 * math.pi))
def test_current_is_divergence_free(x: float, y: float, t: float, phase: float) -> None:
    jet = MeanderingJet(phase=phase)
    h = 1e-5
    p = np.array([[x + h, y, 0], [x - h, y, 0], [x, y + h, 0], [x, y - h, 0]])
    v = jet.velocity(p, t)
    div = (v[0, 0] - v[1, 0]) / (2 * h) + (v[2, 1] - v[3, 1]) / (2 * h)
    scale = np.abs(v).max() / h + 1.0
    assert abs(div) < 1e-6 * scale


def test_paper_field_speed_near_axis_and_far_away() -> None:
    jet = MeanderingJet()
    t = np.linspace(0, 40, 81)
    # On the jet axis where the meander is at a crest (sin k(x - ct) = 0) the speed is U = 1.
    x = 0.15 * t  # k (x - c t) = 0
    b = 0.15 + 0.3 * np.cos(0.4 * t + math.pi / 2)
    on_axis = jet.velocity(np.stack([x, b, np.zeros_like(t)], 1), t)
    assert np.allclose(np.linalg.norm(on_axis, axis=1), 1.0, atol=1e-12)
    rng = np.random.default_rng(1)
    near = rng.uniform([-20, -0.1, 0], [20, 0.1, 15], (2000, 3))
    tn = rng.uniform(0, 40, 2000)
    assert np.percentile(np.linalg.norm(jet.velocity(near, tn), axis=1), 90) > 0.6
    far = rng.uniform([-20, 4.0, 0], [20, 30, 15], (2000, 3))
    far[::2, 1] *= -1
    assert np.linalg.norm(jet.velocity(far, tn), axis=1).max() < 0.01


def test_amplitude_changes_sign_over_the_cycle() -> None:
    from auvbench.envs.current import jet_amplitude

    b = jet_amplitude(np.linspace(0, 2 * math.pi / 0.4, 100), 0.15, 0.3, 0.4, math.pi / 2)
    assert b.min() == pytest.approx(-0.15, abs=1e-3) and b.max() == pytest.approx(0.45, abs=1e-3)


def test_current_is_horizontal_and_depth_independent() -> None:
    jet = MeanderingJet()
    p = np.array([[1.0, 0.3, 0.0], [1.0, 0.3, 14.0]])
    v = jet.velocity(p, 3.0)
    assert np.array_equal(v[0], v[1]) and v[0, 2] == 0.0


def test_no_and_uniform_current() -> None:
    p = np.zeros((4, 3))
    assert np.array_equal(NoCurrent().velocity(p, 0.0), np.zeros((4, 3)))
    assert np.array_equal(UniformCurrent((0.1, -0.2, 0.0)).velocity(p, 5.0)[2], [0.1, -0.2, 0.0])


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"length_scale": 0.0}, "length_scale"),
        ({"c": float("nan")}, "MeanderingJet.c"),
        ({"peak_speed": -1.0}, "peak_speed"),
        ({"gamma": float("inf")}, "gamma"),
    ],
)
def test_bad_jet_parameters_name_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        MeanderingJet(**kwargs)


def test_bad_uniform_current() -> None:
    with pytest.raises(ValueError, match="UniformCurrent.vector"):
        UniformCurrent((0.0, float("nan"), 0.0))
