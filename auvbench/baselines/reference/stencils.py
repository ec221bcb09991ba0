"""The lattices' stencils: their integer edge offsets and their bias.

The 26-direction stencil is every offset with ``|i|, |j|, |k| <= 1``; the 98-direction one every
offset with ``|i|, |j|, |k| <= 2`` that is not a multiple of a shorter one. A path of stencil
edges is longer than the straight line: :func:`stencil_time` is the lattice's travel time in a
uniform current as the cell size goes to zero (the limit that a finer cell does not remove), and
:func:`stencil_bias` its worst and mean excess over :func:`straight_time`.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy.optimize import linprog

from auvbench.baselines.reference.common import FloatArray, IntArray, directional_ground_speed


@lru_cache(maxsize=8)
def stencil(size: int) -> IntArray:
    """Integer edge offsets of a stencil: 26 (``|i|,|j|,|k| <= 1``) or 98 (``<= 2``, primitive).

    The 98-direction stencil keeps the offsets with ``max(|i|, |j|, |k|) <= 2`` whose
    components have no common divisor (so no offset is a multiple of a shorter one).

    :param size: 26 or 98.
    :return: (size, 3) int offsets.
    """
    reach = {26: 1, 98: 2}.get(size)
    if reach is None:
        raise ValueError(f"stencil must be 26 or 98, got {size}")
    r = np.arange(-reach, reach + 1)
    off = np.stack(np.meshgrid(r, r, r, indexing="ij"), axis=-1).reshape(-1, 3)
    off = off[np.any(off != 0, axis=1)]
    off = off[np.gcd.reduce(np.abs(off), axis=1) == 1]
    assert len(off) == size
    out = off.astype(np.int64)
    out.setflags(write=False)
    return out


def stencil_time(
    size: int,
    displacement: FloatArray,
    speed: float,
    current: FloatArray,
    max_pitch: float | None = None,
) -> float:
    """Least time of a conic combination of stencil edges that sums to ``displacement``.

    This is the lattice's travel time in a uniform current ``current`` when the cell size goes
    to zero (a linear programme over the edge counts): the limit that a finer cell does not
    remove. Each edge direction ``e`` costs ``|e| / g(e)`` per unit count, ``g`` the ground speed
    of velocity synthesis; directions where synthesis is infeasible are left out.

    :param size: 26 or 98.
    :param displacement: (3,) vector, m.
    :param speed: water speed V, m/s.
    :param current: (3,) uniform current, m/s.
    :param max_pitch: pitch limit, rad (``None``: unchecked).
    :return: time, s (``inf`` if no combination is feasible).
    """
    off = stencil(size).astype(float)
    length = np.linalg.norm(off, axis=1)
    cur = np.tile(np.asarray(current, dtype=float), (len(off), 1))
    g, ok = directional_ground_speed(off / length[:, None], cur, speed, max_pitch)
    cost = np.where(ok, length / np.where(ok, g, 1.0), 0.0)
    res = linprog(cost[ok], A_eq=off[ok].T, b_eq=np.asarray(displacement, float), bounds=(0, None))
    return float(res.fun) if res.status == 0 else math.inf


def straight_time(
    displacement: FloatArray, speed: float, current: FloatArray, max_pitch: float | None = None
) -> float:
    """Zermelo time of the straight line in a uniform current: distance / ground speed."""
    x = np.asarray(displacement, dtype=float)
    dist = float(np.linalg.norm(x))
    cur = np.asarray(current, dtype=float)[None]
    g, ok = directional_ground_speed((x / dist)[None], cur, speed, max_pitch)
    return dist / float(g[0]) if ok[0] else math.inf


def stencil_bias(
    size: int,
    speed: float = 1.0,
    current: FloatArray = (0.0, 0.0, 0.0),
    n_directions: int = 4000,
    max_pitch: float | None = None,
) -> tuple[float, float]:
    """Worst-case and mean relative excess of the stencil's time over the straight-line time.

    Evaluated over ``n_directions`` directions spread evenly on the sphere (a Fibonacci
    lattice), in a uniform current; in still water this is the stencil's excess of path length
    (26: 12.8% worst, 8.8% mean; 98: 4.9% worst, 2.4% mean).

    :param size: 26 or 98.
    :param speed: water speed V, m/s.
    :param current: (3,) uniform current, m/s.
    :param n_directions: number of directions.
    :param max_pitch: pitch limit, rad (``None``: unchecked).
    :return: ``(worst, mean)`` relative excess over the feasible directions.
    """
    i = np.arange(n_directions) + 0.5
    z = 1.0 - 2.0 * i / n_directions
    phi = math.pi * (1.0 + math.sqrt(5.0)) * i
    r = np.sqrt(1.0 - z * z)
    dirs = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    excess = []
    for d in dirs:
        ts = straight_time(d, speed, current, max_pitch)
        if math.isfinite(ts):
            excess.append(stencil_time(size, d, speed, current, max_pitch) / ts - 1.0)
    arr = np.asarray(excess)
    return float(arr.max()), float(arr.mean())
