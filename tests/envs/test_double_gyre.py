"""Oracles for the time-dependent double gyre (Shadden et al. 2005) and phased fields in the
batched physics."""

import math

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import auvbench  # noqa: F401
from auvbench.envs import AUVEnv, AUVVectorEnv
from auvbench.envs.current import DoubleGyre, MeanderingJet, PhasedField
from auvbench.envs.splits import family_task

GYRES = [
    DoubleGyre(),
    DoubleGyre(eps=0.1, omega=0.7, phase=1.3, x0=-3.0, y0=2.0, length_scale=15.0, peak_speed=0.6),
]


def _central(field: DoubleGyre, p: np.ndarray, t: float, axis: int, h: float = 1e-5) -> float:
    e = np.zeros(3)
    e[axis] = h
    psi = field.stream_function(np.stack([p + e, p - e]), t)
    return float((psi[0] - psi[1]) / (2 * h))


@pytest.mark.parametrize("gyre", GYRES)
def test_velocity_is_the_analytic_derivative_of_the_stream_function(gyre: DoubleGyre) -> None:
    rng = np.random.default_rng(0)
    lo = np.array([gyre.x0, gyre.y0, -5.0])
    pts = lo + rng.uniform(0, 1, (50, 3)) * np.array([2, 2, 1]) * gyre.length_scale
    ts = rng.uniform(0, 50, 50)
    v = gyre.velocity(pts, ts)
    for p, t, vi in zip(pts, ts, v, strict=True):
        # u = -dpsi/dy, v = dpsi/dx (psi in m^2/s, derivatives in m)
        assert vi[0] == pytest.approx(-_central(gyre, p, t, 1), abs=1e-6)
        assert vi[1] == pytest.approx(_central(gyre, p, t, 0), abs=1e-6)
        assert vi[2] == 0.0


@settings(max_examples=100, deadline=None)
@given(
    x=st.floats(0, 2),
    y=st.floats(0, 1),
    t=st.floats(0, 100),
    phase=st.floats(0, 2 * math.pi),
)
def test_current_is_divergence_free(x: float, y: float, t: float, phase: float) -> None:
    gyre = DoubleGyre(phase=phase, length_scale=10.0, peak_speed=1.2)
    h = 1e-4
    p = np.array([[x + h, y, 0], [x - h, y, 0], [x, y + h, 0], [x, y - h, 0]]) * 10.0
    v = gyre.velocity(p, t)
    div = (v[0, 0] - v[1, 0]) / (20 * h) + (v[2, 1] - v[3, 1]) / (20 * h)
    assert abs(div) < 1e-6


@pytest.mark.parametrize("gyre", GYRES)
def test_periodic_in_time_and_phase_is_a_time_shift(gyre: DoubleGyre) -> None:
    rng = np.random.default_rng(1)
    pts = rng.uniform(-10, 30, (40, 3))
    period = 2 * math.pi / gyre.omega
    v0 = gyre.velocity(pts, 3.0)
    np.testing.assert_allclose(gyre.velocity(pts, 3.0 + period), v0, atol=1e-12)
    shift = 0.4
    shifted = gyre.velocity(pts, 3.0, np.full(40, gyre.phase + shift * gyre.omega))
    np.testing.assert_allclose(shifted, gyre.velocity(pts, 3.0 + shift), atol=1e-12)
    # the oscillation moves the field: half a period later it differs
    assert np.abs(gyre.velocity(pts, 3.0 + 0.25 * period) - v0).max() > 1e-3


def test_steady_double_gyre_values_by_hand() -> None:
    # eps = 0: psi = (U L / pi) sin(pi x') sin(pi y'); u = -U sin(pi x') cos(pi y'),
    # v = U cos(pi x') sin(pi y')
    gyre = DoubleGyre(eps=0.0, length_scale=10.0, peak_speed=2.0)
    pts = np.array([[5.0, 0.0, 0.0], [5.0, 10.0, 3.0], [0.0, 5.0, 0.0], [10.0, 5.0, 0.0]])
    v = gyre.velocity(pts, 7.0)
    np.testing.assert_allclose(v[0], [-2.0, 0.0, 0.0], atol=1e-12)  # bottom edge, westward
    np.testing.assert_allclose(v[1], [2.0, 0.0, 0.0], atol=1e-12)  # top edge, eastward
    np.testing.assert_allclose(v[2], [0.0, 2.0, 0.0], atol=1e-12)  # west wall
    np.testing.assert_allclose(v[3], [0.0, -2.0, 0.0], atol=1e-12)  # the dividing line
    # centre of a gyre: at rest
    np.testing.assert_allclose(gyre.velocity(np.array([[5.0, 5.0, 0.0]]), 0.0), 0.0, atol=1e-12)


def test_dividing_line_sways_by_eps() -> None:
    # The dividing line is f(x', t) = 1: at a = eps sin(omega t) = eps it is the root of
    # eps x'^2 + (1 - 2 eps) x' = 1, off x' = 1; the flow along y' = 0 (u = -U sin(pi f))
    # stops there
    eps = 0.25
    gyre = DoubleGyre(eps=eps, omega=1.0, length_scale=1.0, peak_speed=1.0)
    t = math.pi / 2  # sin(omega t) = 1
    a = eps
    xs = (-(1 - 2 * a) + math.sqrt((1 - 2 * a) ** 2 + 4 * a)) / (2 * a)
    assert xs != pytest.approx(1.0)  # moved off the middle
    u = gyre.velocity(np.array([[xs, 0.0, 0.0]]), t)
    assert abs(u[0, 0]) < 1e-12


def test_same_but_phase_and_protocol() -> None:
    g = DoubleGyre(peak_speed=0.5)
    assert g.same_but_phase(DoubleGyre(peak_speed=0.5, phase=2.0))
    assert not g.same_but_phase(DoubleGyre(peak_speed=0.6))
    assert not g.same_but_phase(MeanderingJet())
    assert isinstance(g, PhasedField) and isinstance(MeanderingJet(), PhasedField)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"length_scale": 0.0}, "length_scale"),
        ({"eps": -0.1}, "eps"),
        ({"peak_speed": 11.0}, "peak_speed"),
        ({"omega": float("nan")}, "omega"),
    ],
)
def test_bad_gyre_parameters_name_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        DoubleGyre(**kwargs)


def _same(a: dict, b: dict) -> bool:
    return all(np.array_equal(a[k], b[k]) for k in b)


def test_vector_slots_with_different_gyre_phases_equal_single_envs() -> None:
    task = family_task("Clutter", "easy", "gyre", "train")
    n, seed = 3, 5
    vec = AUVVectorEnv(task, n)
    singles = [AUVEnv(task) for _ in range(n)]
    vobs, _ = vec.reset(seed=seed)
    for i, env in enumerate(singles):
        obs, _ = env.reset(seed=seed + i)
        assert _same({k: v[i] for k, v in vobs.items()}, obs)
    phases = {env.scene.current.phase for env in singles}
    assert len(phases) == n  # the slots really differ in the phase
    acts = np.random.default_rng(0).uniform(-1, 1, (40, n, 2)).astype(np.float32)
    ended = [False] * n
    for t in range(40):
        vobs, vrew, vterm, vtrunc, _ = vec.step(acts[t])
        for i, env in enumerate(singles):
            if ended[i]:  # the vector slot autoresets; stop comparing it
                continue
            obs, rew, term, trunc, _ = env.step(acts[t, i])
            assert _same({k: v[i] for k, v in vobs.items()}, obs), (t, i)
            assert (vrew[i], vterm[i], vtrunc[i]) == (rew, term, trunc)
            ended[i] = term or trunc
    assert not all(ended)


def test_gyre_regime_env_carries_the_vehicle_with_the_field() -> None:
    env = gym.make("auvbench/GNRONFamily-easy-v0", regime="gyre")
    _, info = env.reset(seed=2)
    scene = env.unwrapped.scene
    np.testing.assert_allclose(
        info["current"], scene.current.velocity(np.array([scene.start]), 0.0)[0], atol=1e-12
    )
