"""The same scenes and the same hashes on every CPU: scene generation does not depend on the
host's SIMD dispatch, BLAS kernels or JIT, and last-bit changes of the draws leave the hashes
alone (:mod:`auvbench.envs.exact`)."""

from __future__ import annotations

import dataclasses
import json
import os
import platform
import subprocess
import sys

import numpy as np
import pytest

from auvbench.envs.current_regimes import regime
from auvbench.envs.exact import HASH_SCALE, dot3, matmul3, norm3, quantize
from auvbench.envs.families import FAMILIES, LEVELS, OOD_LEVEL, generate_scene
from auvbench.envs.splits import (
    DOMAIN_HIGH,
    DOMAIN_LOW,
    TEST_SCENE_BASE,
    make_scene,
    scene_hash,
    split_seeds,
)

#: Scenes per held-out split that the cross-process test hashes.
FIRST = 10
#: numpy's dispatch groups of the widest SIMD, old and new names (numpy 2.4: ``X86_V4`` for
#: AVX-512, ``X86_V3`` for AVX2/FMA3; before it ``AVX512F``, ``AVX512_SKX`` ...).
WIDE_SIMD = (
    "X86_V4", "X86_V3", "AVX512_ICL", "AVX512_SPR", "AVX512F", "AVX512CD", "AVX512_SKX",
    "AVX512_CLX", "AVX512_CNL", "AVX512_KNL", "AVX512_KNM", "AVX2", "FMA3",
)  # fmt: skip

#: OpenBLAS with another x86 CPU's kernels (an x86 core type name means nothing elsewhere).
BLAS_SWITCH = {"OPENBLAS_CORETYPE": "Haswell"} if platform.machine() in ("x86_64", "AMD64") else {}

_HASHES = """
import json
from auvbench.jit import get_backend
from auvbench.records import cpu_features
from auvbench.envs.splits import make_scene, scene_hash, split_seeds
out = {"features": [k for k, v in cpu_features().items() if v], "backend": get_backend()}
for key in KEYS:
    family, level, split = key.split("/")
    seeds = split_seeds(family, level, split)[:FIRST]
    out[key] = [scene_hash(make_scene(family, level, "paper-jet", s)) for s in seeds]
print(json.dumps(out))
"""


def held_out_keys() -> list[str]:
    """``family/level/split`` of every held-out split (``ood`` has the test split only)."""
    return [
        f"{f}/{lv}/{split}"
        for f in FAMILIES
        for lv in (*LEVELS, OOD_LEVEL)
        for split in ("validation", "test")
        if lv != OOD_LEVEL or split == "test"
    ]


def subprocess_hashes(env: dict[str, str]) -> dict:
    code = f"KEYS = {held_out_keys()!r}\nFIRST = {FIRST}\n" + _HASHES
    out = subprocess.run(
        [sys.executable, "-c", code],
        env={**os.environ, **env},
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def wide_groups_here() -> list[str]:
    """The dispatch targets of the widest SIMD that this host's numpy uses: the groups of
    numpy >= 2.4 (``X86_V4`` ...; the single features such as ``AVX512F`` stay listed as the
    CPU's when their group is disabled), or the features of older numpy."""
    from auvbench.records import cpu_features

    features = cpu_features()
    groups = [k for k in WIDE_SIMD[:4] if k in features] or list(WIDE_SIMD[4:])
    return [k for k in groups if features.get(k)]


@pytest.mark.expensive
@pytest.mark.parametrize(
    "switch",
    [
        # numpy's widest SIMD off, and OpenBLAS's kernels of another CPU (Haswell: AVX2, no
        # AVX-512), the source that moved the last bits here before auvbench.envs.exact
        {"NPY_DISABLE_CPU_FEATURES": " ".join(WIDE_SIMD), **BLAS_SWITCH},
        {"AUVBENCH_NUMBA": "0"},
    ],
    ids=["numpy-and-blas-dispatch", "no-numba"],
)
def test_held_out_scenes_hash_the_same_whatever_the_dispatch(switch: dict[str, str]) -> None:
    """The first 10 scenes of every held-out split of every family and level hash exactly as in
    this process when numpy's widest SIMD dispatch is disabled and OpenBLAS runs another CPU's
    kernels, or when the geometry kernels run interpreted instead of compiled. (It failed
    before the generator left the BLAS: 81 of the 210 hashes moved with the BLAS switch.)"""
    got = subprocess_hashes(switch)
    if "NPY_DISABLE_CPU_FEATURES" in switch:  # the switch took effect (unknown names are
        # ignored silently, so look at what numpy dispatches to)
        assert not set(wide_groups_here()) & set(got["features"])
    else:
        assert got["backend"] == "numpy"
    for key in held_out_keys():
        family, level, split = key.split("/")
        seeds = split_seeds(family, level, split)[:FIRST]
        here = [scene_hash(make_scene(family, level, "paper-jet", s)) for s in seeds]
        assert got[key] == here, key


class NudgedGenerator:
    """A ``numpy.random.Generator`` whose float draws are each moved by one ulp (up or down,
    alternately): what a host whose arithmetic rounds the last bit otherwise would give."""

    def __init__(self, seed: int) -> None:
        self._rng = np.random.default_rng(seed)
        self._up = True

    def _nudge(self, x):  # noqa: ANN001, ANN202
        self._up = not self._up
        return np.nextafter(x, np.inf if self._up else -np.inf)

    def uniform(self, *args, **kwargs):  # noqa: ANN002, ANN003, ANN201
        return self._nudge(self._rng.uniform(*args, **kwargs))

    def normal(self, *args, **kwargs):  # noqa: ANN002, ANN003, ANN201
        return self._nudge(self._rng.normal(*args, **kwargs))

    def random(self, *args, **kwargs):  # noqa: ANN002, ANN003, ANN201
        return self._nudge(self._rng.random(*args, **kwargs))

    def integers(self, *args, **kwargs):  # noqa: ANN002, ANN003, ANN201
        return self._rng.integers(*args, **kwargs)


def flat_values(value) -> list:  # noqa: ANN001
    """Every value of a scene in the order of its canonical form (structure as markers)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        out: list = [type(value).__name__]
        for f in dataclasses.fields(value):
            out += flat_values(getattr(value, f.name))
        return out
    if isinstance(value, tuple | list | np.ndarray):
        return [len(value), *(v for x in value for v in flat_values(x))]
    if isinstance(value, bool | int | str) or value is None:
        return [value]
    return [float(value)]


def test_one_ulp_in_every_draw_leaves_the_hash_alone_except_on_grid_boundaries() -> None:
    """Each float draw of a scene moved by one ulp gives the same scene up to round-off, and
    the same hash, unless a value lies within a few ulps of a rounding boundary of the hash
    grid: such cases are counted (about 1e-7 per value, so at most one is allowed in the
    ~3,000 values drawn here) and each must be a value that sits on a boundary."""
    current = regime("paper-jet")
    scenes = values = boundary = 0
    for family in FAMILIES:
        for level in (*LEVELS, OOD_LEVEL):
            for seed in range(TEST_SCENE_BASE, TEST_SCENE_BASE + 4):
                args = (family, level, current, seed, (DOMAIN_LOW, DOMAIN_HIGH))
                base = generate_scene(*args)
                nudged = generate_scene(*args, rng=NudgedGenerator(seed))
                a, b = flat_values(base), flat_values(nudged)
                assert [x for x in a if not isinstance(x, float)] == [
                    x for x in b if not isinstance(x, float)
                ], (family, level, seed)  # the same structure: no decision flipped
                floats = [(x, y) for x, y in zip(a, b, strict=True) if isinstance(x, float)]
                assert max(abs(x - y) for x, y in floats) < 1e-9, (family, level, seed)
                scenes += 1
                values += len(floats)
                crossed = [(x, y) for x, y in floats if quantize(x) != quantize(y)]
                for x, _ in crossed:  # only a value next to a boundary may cross it
                    frac = abs(x * HASH_SCALE) % 1.0
                    assert abs(frac - 0.5) < 1e-2, (family, level, seed, x)
                boundary += bool(crossed)
                assert (scene_hash(base) == scene_hash(nudged)) == (not crossed)
    print(f"{scenes} scenes, {values} values, {boundary} on a grid boundary")
    assert scenes == 48 and values > 3000
    assert boundary <= 1, boundary


def test_exact_arithmetic_is_plain_ieee() -> None:
    """The helpers give the textbook values (and numpy's, up to round-off)."""
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=3), rng.normal(size=3)
    assert dot3(a, b) == (a[0] * b[0] + a[1] * b[1]) + a[2] * b[2]
    assert norm3([3.0, 4.0, 12.0]) == 13.0
    m, n = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
    np.testing.assert_allclose(matmul3(m, n), m @ n, rtol=0, atol=1e-14)
    assert quantize(0.12345674) == 1234567 and quantize(-2.6e-7) == -3
