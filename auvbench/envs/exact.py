"""Small-vector arithmetic whose result is the same on every CPU, and the grid scenes are
hashed on.

The scene generators (:mod:`auvbench.envs.families`) derive their values (unit vectors, norms,
rotation matrices) from the generator's draws. numpy's ``@``, ``dot`` and ``linalg.norm`` on
float64 call the BLAS (OpenBLAS), which picks its kernels by CPU (SkylakeX with AVX-512 on one
host, Haswell or Zen on another); the kernels sum and fuse (FMA) in different orders, so the
same draws gave values that differ in their last bits from host to host (measured:
``OPENBLAS_CORETYPE=Haswell`` on an AVX-512 host changed 81 of 210 held-out scene hashes;
numpy's own SIMD dispatch and numba did not; ``docs/paper-notes.md``). The functions here use
Python floats only: every operation is one IEEE-754 operation, correctly rounded, in the order
written, and CPython does not fuse them, so they give the same bits wherever they run.

What still may differ between hosts is libm's transcendental functions (``math.cos``,
``math.acos``, ...: glibc picks FMA variants by CPU, and another C library or architecture
rounds its own way, within an ulp). :func:`quantize` therefore puts every value a scene hash
reads on a fixed grid of :data:`HASH_QUANTUM` (m, rad or unitless), so last-bit differences
do not change a hash unless a value sits within a few ulps of a grid boundary (half a quantum
from a grid point), which the tests count and bound.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

#: The grid a scene's values are hashed on (m for lengths, rad for angles, unitless for
#: directions and rotation entries): ``round(value * HASH_SCALE)``. A tenth of a micrometre,
#: far below every physical scale of the tasks (0.02 m goal tolerance, 0.15 m a step), and far
#: above round-off (1e-14 for values up to 40 m), so the chance that a last-bit difference
#: crosses a boundary is about 1e-7 per value.
HASH_QUANTUM = 1e-7
#: ``1 / HASH_QUANTUM``, exact in binary, so quantizing is one correctly rounded product.
HASH_SCALE = 10_000_000


def quantize(value: float) -> int:
    """``value`` on the hash grid: the nearest multiple of :data:`HASH_QUANTUM`, as an
    integer count of quanta (one correctly rounded product, then round half to even)."""
    return round(float(value) * HASH_SCALE)


def dot3(a: Sequence[float], b: Sequence[float]) -> float:
    """``a . b`` of two 3-vectors, summed left to right."""
    return float(a[0]) * float(b[0]) + float(a[1]) * float(b[1]) + float(a[2]) * float(b[2])


def norm3(v: Sequence[float]) -> float:
    """Euclidean norm of a 3-vector (:func:`dot3` and a correctly rounded square root)."""
    return math.sqrt(dot3(v, v))


def matmul3(a: Sequence[Sequence[float]], b: Sequence[Sequence[float]]) -> list[list[float]]:
    """The product of two 3x3 matrices (each entry :func:`dot3` of a row and a column)."""
    cols = [[float(b[k][j]) for k in range(3)] for j in range(3)]
    return [[dot3(a[i], cols[j]) for j in range(3)] for i in range(3)]
