"""The reference's compiled kernels against their numpy oracles, and the adjoint gradient."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from auvbench.baselines.reference.common import _march_generic, segment_march
from auvbench.baselines.reference.kernels import field_code, synthesize_rows
from auvbench.baselines.reference.optimise import _Objective, path_march
from auvbench.baselines.reference.refine import aim_rows
from auvbench.baselines.velocity_synthesis import velocity_synthesis
from auvbench.envs import MeanderingJet, NoCurrent, Task, UniformCurrent, use_backend
from auvbench.envs.current import CurrentField, DoubleGyre, StraightJet

SPEED = 1.5
FIELDS = {
    "jet": MeanderingJet(),
    "strong jet": MeanderingJet(peak_speed=2.0, phase=0.3, length_scale=1.7, y0=0.4),
    "uniform": UniformCurrent((0.5, 0.3, 0.1)),
    "still": NoCurrent(),
    "gyre": DoubleGyre(phase=0.7, x0=-3.0, y0=-3.0, length_scale=3.0, peak_speed=2.0),
    "straight jet": StraightJet(phase=2.2, x0=0.5, y0=-0.3, length_scale=1.5, peak_speed=2.0),
}


class Opaque:
    """A field the kernels do not know: the generic numpy path runs for it."""

    def __init__(self, field: CurrentField) -> None:
        self.field = field

    def velocity(self, positions: np.ndarray, t: Any, phase: Any = None) -> np.ndarray:
        return self.field.velocity(positions, t)


def segments(n: int = 400) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(1)
    p0 = rng.uniform(-3.0, 3.0, (n, 3))
    p1 = p0 + rng.normal(size=(n, 3)) * 2.0
    p1[0] = p0[0]  # a zero-length segment
    t0 = rng.uniform(0.0, 20.0, n)
    t0[3] = math.inf  # infeasible upstream
    return p0, p1, t0


@pytest.mark.parametrize("name", list(FIELDS))
@pytest.mark.parametrize("max_pitch", [None, 1.0])
def test_march_kernel_matches_the_numpy_march(name: str, max_pitch: float | None) -> None:
    field = FIELDS[name]
    assert field_code(field) is not None and field_code(Opaque(field)) is None
    p0, p1, t0 = segments()
    tau, excess = segment_march(field, p0, p1, t0, SPEED, max_pitch, 3)
    ref_tau, ref_excess = _march_generic(field, p0, p1, t0, SPEED, max_pitch, 3)
    assert np.array_equal(np.isfinite(tau), np.isfinite(ref_tau))
    assert 0 < np.isfinite(tau).sum() < len(tau) and tau[0] == 0.0 and tau[3] == math.inf
    fin = np.isfinite(ref_tau)
    np.testing.assert_allclose(tau[fin], ref_tau[fin], rtol=1e-13, atol=0)
    assert np.array_equal(excess == -np.inf, ref_excess == -np.inf)
    fin = np.isfinite(ref_excess)
    np.testing.assert_allclose(excess[fin], ref_excess[fin], rtol=0, atol=1e-13)
    # The opaque wrapper takes the numpy path: the same numbers.
    opaque = segment_march(Opaque(field), p0, p1, t0, SPEED, max_pitch, 3)
    np.testing.assert_array_equal(opaque[0], ref_tau)


@pytest.mark.parametrize("name", list(FIELDS))
def test_coded_field_velocity_is_the_field_velocity(name: str) -> None:
    field = FIELDS[name]
    rng = np.random.default_rng(2)
    points, times = rng.uniform(-3.0, 3.0, (200, 3)), rng.uniform(0.0, 30.0, 200)
    expected = np.stack([field.velocity(p[None], t)[0] for p, t in zip(points, times, strict=True)])
    np.testing.assert_allclose(field_code(field).velocity(points, times), expected, atol=1e-14)


def test_march_kernel_is_the_same_source_under_the_numpy_backend() -> None:
    p0, p1, t0 = segments(100)
    compiled = segment_march(FIELDS["jet"], p0, p1, t0, SPEED, 1.0, 2)
    with use_backend("numpy"):
        interpreted = segment_march(FIELDS["jet"], p0, p1, t0, SPEED, 1.0, 2)
    for a, b in zip(compiled, interpreted, strict=True):
        fin = np.isfinite(b)
        assert np.array_equal(fin, np.isfinite(a))
        np.testing.assert_allclose(a[fin], b[fin], rtol=1e-12)  # tanh: last bits differ


@pytest.mark.parametrize("name", ["jet", "uniform"])
def test_path_march_matches_a_loop_over_segments(name: str) -> None:
    field = FIELDS[name]
    rng = np.random.default_rng(2)
    wps = np.cumsum(rng.normal(size=(5, 9, 3)), axis=1)
    n_sub = rng.integers(1, 5, 8)
    arrivals, excess = path_march(field, wps, SPEED, 1.0, n_sub)
    slow, slow_excess = path_march(Opaque(field), wps, SPEED, 1.0, n_sub)
    assert np.all(arrivals[:, 0] == 0.0) and np.all(np.diff(arrivals, axis=1) > 0)
    np.testing.assert_allclose(arrivals, slow, rtol=1e-13)
    np.testing.assert_allclose(excess, slow_excess, atol=1e-13)


def test_adjoint_gradient_matches_central_differences() -> None:
    # A polyline across the jet whose middle breaks the pitch limit (so the pitch penalty and
    # its departure-time terms are active), with 0.25 m substeps.
    from auvbench.baselines.reference.optimise import densify

    task = Task(name="Grad", goal=(8.0, 3.0, 3.0), current=MeanderingJet(), randomize=False)
    scene = task.sample(np.random.default_rng(0))
    x0 = densify(np.array([[0.0, 0.0, 0.0], [3.0, -1.0, 8.0], [8.0, 3.0, 3.0]]), 1.5)
    objective = _Objective(scene, x0, SPEED, 1.0, None)
    objective.n_sub = np.full(len(x0) - 1, 4)
    v = x0[1:-1].ravel() + np.random.default_rng(3).normal(size=3 * (len(x0) - 2)) * 0.1
    value, grad = objective(v)
    arrivals, excess = path_march(
        scene.current, objective.full(v)[None], SPEED, 1.0, objective.n_sub
    )
    assert value > arrivals[0, -1] + 1.0  # the pitch penalty is active
    assert np.any(grad != 0)
    h = 1e-5
    numeric = np.array(
        [(objective(v + h * e)[0] - objective(v - h * e)[0]) / (2 * h) for e in np.eye(len(v))]
    )
    np.testing.assert_allclose(grad, numeric, rtol=2e-3, atol=2e-4 * np.abs(numeric).max())


def test_synthesize_rows_is_the_baselines_velocity_synthesis() -> None:
    rng = np.random.default_rng(4)
    d = rng.normal(size=(300, 3))
    c = rng.normal(size=(300, 3)) * 0.9
    v, ok = synthesize_rows(d, c, SPEED)
    ref_v, ref_ok = velocity_synthesis(d, c, SPEED)
    assert np.array_equal(ok, ref_ok) and 0 < ok.sum() < len(ok)
    np.testing.assert_allclose(v, ref_v, rtol=0, atol=1e-15)


def test_aim_rows_passes_waypoints_behind_the_vehicle() -> None:
    wps = np.array([[0.0, 0, 0], [2.0, 0, 0], [4.0, 0, 0], [4.0, 3.0, 0]])
    state = np.array(
        [
            [1.0, 0.5, 0.0, 0.0, 0.0],  # before waypoint 1: aims at it
            [2.5, 0.2, 0.0, 0.0, 0.0],  # past waypoint 1's plane: aims at waypoint 2
            [4.5, 1.0, 0.0, 0.0, 0.0],  # past waypoint 2's plane: aims at the goal
            [4.0, 3.0, 0.0, 0.3, 1.0],  # on the goal: along the last segment
        ]
    )
    d, target = aim_rows(state, np.broadcast_to(wps, (4, 4, 3)).copy(), np.ones(4, np.int64))
    assert target.tolist() == [1, 2, 3, 3]
    expected = wps[target] - state[:, :3]
    expected[3] = wps[3] - wps[2]
    expected /= np.linalg.norm(expected, axis=1)[:, None]
    np.testing.assert_allclose(d, expected, atol=1e-15)
