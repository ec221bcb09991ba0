"""The one JIT switch and the kernels it runs.

- The geometry kernels (:mod:`auvbench.envs.geometry`), compiled, against independent numpy
  oracles (``_oracle_geometry``): the same numbers to 1e-12.
- Compiled against interpreted (the numba and the numpy backend run one source): bit for bit,
  the meandering jet to 1e-15 (numpy's SIMD ``tanh`` and libm's differ in the last bit).
- The switch: ``AUVBENCH_NUMBA=0``, ``NUMBA_DISABLE_JIT=1`` and ``set_backend`` select the
  interpreted execution for the whole package, the environment and the baselines alike.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import auvbench  # noqa: F401
from auvbench import jit
from auvbench.baselines import potential_field as pf
from auvbench.baselines import potentials as pt
from auvbench.envs.current import MeanderingJet, NoCurrent, UniformCurrent
from auvbench.envs.kinematics import (
    Vehicle,
    body_to_earth,
    body_velocity_to_earth,
    integrate,
    segment_point_distance,
    wrap_angle,
)
from auvbench.envs.obstacles import (
    Cuboid,
    Sphere,
    UShape,
    closest_point,
    pack,
    raycast,
    segment_hits,
    signed_distance,
    stack_packed,
)
from auvbench.envs.sonar import Sonar
from tests.envs import _oracle_geometry as oracle

#: Agreement of a kernel with its oracle (round-off of a few operations on numbers of ~10 m).
TOL = 1e-12


def both(fn, *args, **kwargs):
    """``fn(*args, **kwargs)`` under the numba and the numpy backend."""
    with jit.use_backend("numba"):
        a = fn(*args, **kwargs)
    with jit.use_backend("numpy"):
        b = fn(*args, **kwargs)
    return a, b


def assert_bits(a, b) -> None:
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape and a.dtype == b.dtype
    # bit patterns, so that -0.0 vs 0.0 or one NaN payload vs another would show
    assert np.ascontiguousarray(a).tobytes() == np.ascontiguousarray(b).tobytes(), np.max(
        np.abs(a - b)
    )


def assert_close(a, b) -> None:
    """Agreement to :data:`TOL` (inf equals inf, NaN equals NaN), same shape and dtype."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape and a.dtype == b.dtype
    if a.dtype == bool:
        assert np.array_equal(a, b)
    else:
        np.testing.assert_allclose(a, b, rtol=0, atol=TOL)


def random_obstacles(rng: np.random.Generator) -> list:
    obs: list = []
    for _ in range(rng.integers(0, 6)):
        obs.append(Sphere(tuple(rng.uniform(-5, 5, 3)), float(rng.uniform(0.3, 2.0))))
    for _ in range(rng.integers(0, 4)):
        obs.append(
            Cuboid.from_euler(
                tuple(rng.uniform(-5, 5, 3)),
                tuple(rng.uniform(0.2, 2.0, 3)),
                *rng.uniform(-math.pi, math.pi, 3),
            )
        )
    if rng.random() < 0.5:
        obs.append(UShape(tuple(rng.uniform(-4, 4, 3)), tuple(rng.normal(size=3))))
    return obs


def rays(rng: np.random.Generator, obstacles: list, n: int, b: int) -> tuple:
    """Origins (some inside obstacles, some on box planes) and unit directions (some with
    exact +-0 components)."""
    o = rng.uniform(-7, 7, (n, 3))
    for i, ob in enumerate(obstacles[: n // 3]):
        o[i] = ob.centroid if isinstance(ob, Sphere) else ob.primitives()[0].center
    d = rng.normal(size=(n, b, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    axes = np.concatenate([np.eye(3), -np.eye(3), np.where(np.eye(3) == 1, 1.0, -0.0)])
    d[:, : len(axes)] = axes[: min(b, len(axes))]
    boxes = [p for ob in obstacles for p in ob.primitives() if isinstance(p, Cuboid)]
    if boxes and n > 2:  # on a face plane of an axis-aligned-ish box frame
        box = boxes[0]
        o[-1] = np.asarray(box.center) + box.rotation_matrix @ np.array(box.half_extents)
    return o, d


# ---------------------------------------------------------------------------------------------
# Kernels against the numpy oracles
# ---------------------------------------------------------------------------------------------


def _check_queries(packed, o, d, p1) -> None:
    """Every query of the compiled kernels against its oracle."""
    with jit.use_backend("numba"):
        for limit in (3.0, 12.0, np.inf):
            got = raycast(packed, o, d, limit)
            assert_close(got, oracle.raycast(packed, o, d, limit))
            assert np.all(got <= limit)
        assert_close(signed_distance(packed, o), oracle.signed_distance(packed, o))
        assert_close(closest_point(packed, o), oracle.closest_point(packed, o))
        assert_close(segment_hits(packed, o, p1), oracle.segment_hits(packed, o, p1))
        assert_close(segment_hits(packed, o, o), oracle.segment_hits(packed, o, o))  # length 0


@pytest.mark.parametrize("seed", range(12))
def test_kernels_agree_with_the_numpy_oracles(seed: int) -> None:
    rng = np.random.default_rng(seed)
    obstacles = random_obstacles(rng)
    o, d = rays(rng, obstacles, 9, 40)
    _check_queries(pack(obstacles), o, d, o + rng.normal(scale=4.0, size=o.shape))


def test_oracles_see_what_the_kernels_see() -> None:
    # the comparison above is not vacuous: hits, misses, insides, both signs of the distance
    rng = np.random.default_rng(0)
    obstacles = random_obstacles(rng) + [Sphere((0.0, 0.0, 0.0), 2.0)]
    o, d = rays(rng, obstacles, 30, 40)
    packed = pack(obstacles)
    r = oracle.raycast(packed, o, d, 12.0)
    assert (r == 0).any() and (r == 12.0).any() and ((r > 0) & (r < 12.0)).any()
    sdf = oracle.signed_distance(packed, o)
    assert (sdf < 0).any() and (sdf > 0).any()
    hits = oracle.segment_hits(packed, o, o + 3.0)
    assert hits.any() and not hits.all()


@pytest.mark.parametrize("seed", range(4))
def test_compiled_and_interpreted_kernels_agree_bit_for_bit(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    obstacles = random_obstacles(rng)
    packed = pack(obstacles)
    o, d = rays(rng, obstacles, 9, 20)
    for limit in (3.0, np.inf):
        assert_bits(*both(raycast, packed, o, d, limit))
    assert_bits(*both(signed_distance, packed, o))
    assert_bits(*both(closest_point, packed, o))
    p1 = o + rng.normal(scale=4.0, size=o.shape)
    assert_bits(*both(segment_hits, packed, o, p1))
    assert_bits(*both(segment_hits, packed, o, o))


def test_misses_and_origins_inside() -> None:
    packed = pack([Sphere((5.0, 0.0, 0.0), 1.0), Cuboid((0.0, 5.0, 0.0), (1.0, 1.0, 1.0))])
    o = np.array([[-20.0, 0.0, 0.0], [5.0, 0.2, 0.0], [0.0, 5.5, 0.5], [0.0, 0.0, 0.0]])
    d = np.array([[[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]] * 4)
    with jit.use_backend("numba"):
        r = raycast(packed, o, d, 7.5)
    assert np.all(r[0] == 7.5) and np.all(r[1:3] == 0.0)  # behind / beside; inside -> 0
    assert r[3, 1] == 4.0  # straight at the box face
    assert_bits(r, both(raycast, packed, o, d, 7.5)[1])
    assert_close(r, oracle.raycast(packed, o, d, 7.5))


def test_per_slot_scenes_with_padding_agree_and_match_each_scene_alone() -> None:
    rng = np.random.default_rng(7)
    scenes = [random_obstacles(rng) for _ in range(6)] + [[]]  # the last slot is empty
    packs = [pack(s) for s in scenes]
    stacked = stack_packed(packs)
    assert stacked.has_inactive
    o, d = rays(rng, scenes[0], len(scenes), 30)
    _check_queries(stacked, o, d, o + 3.0)
    for fn, args in (
        (raycast, (o, d, 9.0)),
        (raycast, (o, d, np.inf)),
        (signed_distance, (o,)),
        (closest_point, (o,)),
        (segment_hits, (o, o + 3.0)),
    ):
        a, b = both(fn, stacked, *args)
        assert_bits(a, b)
        for i, p in enumerate(packs):  # slot i alone, shared form, same bits
            rows = tuple(x[i : i + 1] for x in args if isinstance(x, np.ndarray))
            rest = tuple(x for x in args if not isinstance(x, np.ndarray))
            for backend in jit.BACKENDS:
                with jit.use_backend(backend):
                    assert_bits(fn(p, *rows, *rest)[0], a[i])
    with jit.use_backend("numba"):
        assert signed_distance(stacked, o)[-1] == np.inf  # empty slot: never near
        assert np.all(np.isnan(closest_point(stacked, o)[-1]))
        assert np.all(raycast(stacked, o, d, np.inf)[-1] == np.inf)
    # replacing slots (a vector env's autoreset) equals stacking anew, padding grown as needed
    bigger = pack(random_obstacles(np.random.default_rng(99)) + [Sphere((9.0, 9, 9), 1.0)] * 6)
    swapped = stacked.with_slots([1, 6], [bigger, packs[0]])
    restacked = stack_packed([packs[0], bigger, *packs[2:6], packs[0]])
    for backend in jit.BACKENDS:
        with jit.use_backend(backend):
            assert_bits(raycast(swapped, o, d, 9.0), raycast(restacked, o, d, 9.0))
            assert_bits(signed_distance(swapped, o), signed_distance(restacked, o))


@pytest.mark.parametrize("seed", range(3))
def test_sonar_scan_agrees_with_the_oracle_and_between_backends(seed: int) -> None:
    rng = np.random.default_rng(seed)
    sonar = Sonar()
    packs = [pack(random_obstacles(rng)) for _ in range(4)]
    pos = rng.uniform(-6, 6, (4, 3))
    rot = body_to_earth(rng.uniform(-1, 1, 4), rng.uniform(-4, 4, 4))
    dirs = oracle.rotate_to_earth(rot, sonar.body_directions)
    for scene in (packs[0], stack_packed(packs)):
        (a, ta), (b, tb) = both(sonar.scan, scene, pos, rot)
        assert_bits(a, b) and assert_bits(ta, tb)
        # the sonar turns its beams itself: the rays of the beam rotation's oracle
        assert_close(a.reshape(4, -1), oracle.raycast(scene, pos, dirs, sonar.max_range))
    assert_close(sonar.directions(rot), dirs)
    assert_bits(*both(sonar.directions, rot))
    with jit.use_backend("numba"):
        # one beam rotation: the cast equals a ray-cast of Sonar.directions, bit for bit
        ranges = sonar.cast(packs[0], pos, rot)
        assert_bits(ranges.reshape(4, -1), raycast(packs[0], pos, sonar.directions(rot), 10.0))
    i = int(np.argmax((ranges < sonar.max_range).sum(axis=(1, 2))))  # the most echoes
    r = ranges[i].reshape(-1)
    hit = r < sonar.max_range
    assert hit.any()
    pts, pts_py = both(sonar.hit_points, pos[i], rot[i], ranges[i])
    assert_bits(pts, pts_py)
    assert_close(pts, pos[i] + r[hit, None] * dirs[i, hit])
    with jit.use_backend("numba"):
        assert_bits(pts, pos[i] + r[hit, None] * sonar.directions(rot[i : i + 1])[0, hit])


def test_kinematics_agree_bit_for_bit() -> None:
    rng = np.random.default_rng(3)
    theta, psi = rng.uniform(-1, 1, 50), rng.uniform(-9, 9, 50)
    assert_bits(*both(body_to_earth, theta, psi))
    assert_bits(*both(body_velocity_to_earth, theta, psi, 1.5, 0.2))
    assert_bits(*both(wrap_angle, rng.uniform(-50, 50, 200)))
    p0, p1, g = rng.normal(size=(3, 50, 3))
    for a, b in zip(*both(segment_point_distance, p0, p1, g), strict=True):
        assert_bits(a, b)
    state = np.column_stack([rng.normal(size=(50, 3)), theta, psi])
    action = rng.uniform(-1, 1, (50, 2))
    for field in (NoCurrent(), UniformCurrent((0.3, -0.2, 0.0))):
        for vehicle in (Vehicle(), Vehicle(max_rate=None)):
            args = (state, action, field, np.zeros(50), 0.1, vehicle)
            assert_bits(*both(integrate, *args))
    # non-array arguments fall back to numpy under either backend
    assert_bits(*both(body_to_earth, [0.1, 0.2], [0.3, 0.4]))


def test_meandering_jet_agrees_to_the_last_bit_of_tanh() -> None:
    rng = np.random.default_rng(4)
    jet = MeanderingJet(length_scale=2.0, peak_speed=1.3, y0=1.0)
    p, t, ph = rng.uniform(-6, 6, (500, 3)), rng.uniform(0, 60, 500), rng.uniform(0, 7, 500)
    a, b = both(jet.velocity, p, t, ph)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-15)
    assert np.all(a[:, 2] == 0) and np.abs(a).max() > 0.5
    a, b = both(jet.velocity, p, 3.0)  # scalar time, the field's own phase
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-15)


def _rollout(env_id: str, steps: int, **kw) -> tuple[np.ndarray, np.ndarray]:
    env = gym.make(env_id, **kw)
    env.reset(seed=1)
    acts = np.random.default_rng(0).uniform(-1, 1, (steps, 2))
    states, obs_rows = [], []
    for a in acts:
        obs, _, term, trunc, info = env.step(a.astype(np.float32))
        states.append(info["state"])
        obs_rows.append(np.concatenate([v.ravel() for v in obs.values()]))
        if term or trunc:
            env.reset()
    return np.array(states), np.array(obs_rows)


def test_episodes_agree_between_backends() -> None:
    # still water: every operation is in both backends' common IEEE subset -> identical
    still = {"current": NoCurrent()}
    (s1, o1), (s2, o2) = both(_rollout, "auvbench/Random-v0", 150, **still)
    assert_bits(s1, s2) and assert_bits(o1, o2)
    # in the jet, tanh's last bit makes states drift apart by round-off only
    (s1, _), (s2, _) = both(_rollout, "auvbench/Clutter-v0", 150)
    np.testing.assert_allclose(s1, s2, rtol=0, atol=1e-12)


# ---------------------------------------------------------------------------------------------
# The switch
# ---------------------------------------------------------------------------------------------


def test_backend_switch() -> None:
    assert jit.get_backend() in jit.BACKENDS
    before = jit.get_backend()
    with jit.use_backend("numpy"):
        assert jit.get_backend() == "numpy" and not jit.numba_enabled()
    assert jit.get_backend() == before
    with pytest.raises(ValueError, match="backend"):
        jit.set_backend("cuda")


def test_the_switch_reaches_the_baselines_and_python_errors_stay_python_errors() -> None:
    # a potential-field kernel under either backend: the same force
    ob = pf.FieldObstacles.from_obstacles((Sphere((1.0, 1.0, 0.0), 1.0),), 3.0, 0.0)
    gains = pf.Gains(pf.MPF_MODEL, 2.0, 3.0, 0.5, True, 30.0)
    field = pf.Field(np.array([5.0, 5.0, 0.0]), ob, gains)
    args = (0.5, -1.0, 0.2, field, 1.0, 0.0)
    a, b = both(pf.field_force, *args)
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=0)
    # ``jit`` code keeps Python's error model compiled as interpreted: d_xo = 0 divides by 0
    for backend in jit.BACKENDS:
        with jit.use_backend(backend), pytest.raises(ZeroDivisionError):
            pt.repulsive_force(0.0, 1.0, 1.0)


def _run(code: str, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env={**os.environ, **env},
        timeout=300,
    )


#: Steps an env and an MPF planner, then prints the backend and whether any of the kernels
#: (environment and baselines) was compiled.
PROBE = (
    "import numpy as np, gymnasium as gym, auvbench\n"
    "from auvbench import jit\nfrom auvbench.envs import geometry\n"
    "from auvbench.baselines import potential_field as pf\n"
    "from auvbench.envs.rollout import rollout\n"
    "e = gym.make('auvbench/UTrap-v0'); e.reset(seed=0)\n"
    "[e.step(np.zeros(2, np.float32)) for _ in range(3)]\n"
    "rollout(auvbench.make_planner('mpf-vs'), 'UTrap', [1000000], max_steps=2)\n"
    "from auvbench.baselines.reference import lattice as lat\n"
    "h = np.array([-np.inf, np.inf, np.inf, np.inf, -np.inf])  # a chain of 3 free nodes\n"
    "lat._static_backward(h, np.ones(5), np.zeros(5), np.array([1, -1]), np.ones(2), 0.5,\n"
    "                     np.array([1]), np.zeros(1), 10.0)\n"
    "assert h[1:4].tolist() == [-1.0, -2.0, -3.0], h  # settled at 0, 1, 2 s\n"
    "kernels = [geometry.beam_hits, geometry.first_hits, geometry.signed_distances,\n"
    "           pf.plan_slots, lat._static_backward]\n"
    "print(jit.get_backend(), [bool(k.compiled) for k in kernels])\n"
)


def test_one_switch_for_the_whole_package() -> None:
    default = _run(PROBE)
    first = default.stdout.split("\n")[0]
    assert first == "numba [True, True, True, True, True]", default.stderr
    for env in ({"AUVBENCH_NUMBA": "0"}, {"NUMBA_DISABLE_JIT": "1"}):
        out = _run(PROBE, **env)
        assert out.stdout.split("\n")[0] == "numpy [False, False, False, False, False]", (
            env,
            out.stderr,
        )
    # numba compiles nothing while NUMBA_DISABLE_JIT is set: the numba backend says so
    out = _run("from auvbench import jit; jit.set_backend('numba')", NUMBA_DISABLE_JIT="1")
    assert out.returncode != 0 and "NUMBA_DISABLE_JIT" in out.stderr
