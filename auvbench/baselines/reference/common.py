"""Shared kernels of the time-optimal reference: velocity synthesis, segment clearance, travel time.

Everything here is batched over rows (N, ...) and calls the world model's own kernels: the
current's ``velocity`` and the obstacles' exact :func:`~auvbench.envs.obstacles.signed_distance`.
Travel times through the project's current fields run in the compiled kernels of
:mod:`auvbench.baselines.reference.kernels`; :func:`segment_march` keeps the generic numpy
form for any other field (and as the oracle the kernels are tested against).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from auvbench.baselines.reference.kernels import field_code, march_rows, synthesis_speed
from auvbench.envs.current import CurrentField
from auvbench.envs.obstacles import PackedObstacles, signed_distance

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

#: Segment clearance tests call a segment blocked when its clearance above the margin may drop
#: below this, m.
TRACE_TOLERANCE = 1e-3


def directional_ground_speed(
    direction: FloatArray, current: FloatArray, speed: float, max_pitch: float | None = None
) -> tuple[FloatArray, BoolArray]:
    """:func:`ground_speed` for (N, 3) unit directions and currents.

    :param direction: (N, 3) unit desired directions of travel over ground.
    :param current: (N, 3) current velocities, m/s.
    :param speed: water speed V, m/s.
    :param max_pitch: pitch limit, rad (``None``: unchecked).
    :return: ``(g (N,), feasible (N,))``.
    """
    d = np.asarray(direction, dtype=float)
    c = np.asarray(current, dtype=float)
    along = np.einsum("ij,ij->i", c, d)
    c2 = np.einsum("ij,ij->i", c, c)
    return ground_speed(along, c2, c[:, 2], d[:, 2], speed, max_pitch)


def ground_speed(
    along: FloatArray,
    current2: FloatArray,
    current_z: FloatArray,
    direction_z: FloatArray,
    speed: float,
    max_pitch: float | None = None,
) -> tuple[FloatArray, BoolArray]:
    """Ground speed of velocity synthesis, eq. (6)-(7): ``g = c.d + sqrt(V^2 - |c_perp|^2)``.

    Velocity synthesis (:func:`auvbench.baselines.velocity_synthesis.velocity_synthesis`) gives
    the water velocity ``v = -c_perp + sqrt(V^2 - |c_perp|^2) d`` whose ground velocity ``v + c``
    is ``g d``; this is its along-track speed in the scalar form the batched edge costs need:
    ``|c_perp|^2 = |c|^2 - (c.d)^2`` for a unit ``d``, and ``v_z = g d_z - c_z``. Infeasible when
    ``|c_perp| >= V``, when ``g <= 0``, or (with ``max_pitch``) when ``|v_z| > V sin(max_pitch)``,
    i.e. the water velocity would need more pitch than the limit (``|v| = V``).

    :param along: along-track current ``c . d``, m/s (any shape).
    :param current2: ``|c|^2``, (m/s)^2.
    :param current_z: vertical current ``c_z``, m/s.
    :param direction_z: vertical component of the unit direction ``d``.
    :param speed: water speed V, m/s.
    :param max_pitch: pitch limit, rad (``None``: unchecked).
    :return: ``(g, feasible)``; ``g = 0`` where infeasible.
    """
    ground, feasible = synthesis_speed(
        np.asarray(along, dtype=float), np.asarray(current2, dtype=float), speed
    )
    if max_pitch is not None:
        feasible &= np.abs(ground * direction_z - current_z) <= pitch_limit(speed, max_pitch)
    return np.where(feasible, ground, 0.0), feasible


def segment_time(
    field: CurrentField,
    p0: FloatArray,
    p1: FloatArray,
    t0: FloatArray,
    speed: float,
    max_pitch: float | None,
    n_sub: int,
) -> FloatArray:
    """Travel time along straight segments at the ground speed of velocity synthesis.

    Integrates ``dt/ds = 1 / g(s, t)`` along each segment with ``n_sub`` equal substeps of the
    explicit midpoint rule (two current evaluations per substep, like the env's integrator); a
    segment is infeasible (time ``inf``) where synthesis is infeasible at any evaluation point.

    :param field: current field.
    :param p0: (N, 3) segment starts, m.
    :param p1: (N, 3) segment ends, m.
    :param t0: (N,) departure times, s.
    :param speed: water speed V, m/s.
    :param max_pitch: pitch limit, rad (``None``: unchecked).
    :param n_sub: substeps per segment (>= 1).
    :return: (N,) travel times, s (``inf`` when infeasible; 0 for zero-length segments).
    """
    tau, excess = segment_march(field, p0, p1, t0, speed, max_pitch, n_sub)
    return np.where(excess > 0.0, np.inf, tau)


def segment_march(
    field: CurrentField,
    p0: FloatArray,
    p1: FloatArray,
    t0: FloatArray,
    speed: float,
    max_pitch: float | None,
    n_sub: int,
) -> tuple[FloatArray, FloatArray]:
    """:func:`segment_time` with the pitch limit reported instead of enforced.

    :return: ``(times (N,), pitch excess (N,))``: the times as if pitch were unlimited (``inf``
        where ``|c_perp| >= V`` or the ground speed is not positive), and the largest
        ``|v_z| - V sin(max_pitch)`` over the evaluation points, m/s (> 0: the pitch limit is
        broken; ``-inf`` when ``max_pitch`` is None).
    """
    p0 = np.ascontiguousarray(p0, dtype=float)
    p1 = np.ascontiguousarray(p1, dtype=float)
    steps = np.full(len(p0), int(n_sub), dtype=np.int64)
    return segment_march_rows(field, p0, p1, np.asarray(t0, dtype=float), speed, max_pitch, steps)


def segment_march_rows(
    field: CurrentField,
    p0: FloatArray,
    p1: FloatArray,
    t0: FloatArray,
    speed: float,
    max_pitch: float | None,
    n_sub: NDArray[np.int64],
) -> tuple[FloatArray, FloatArray]:
    """:func:`segment_march` with substeps per row ``n_sub`` (N,)."""
    code = field_code(field)
    if code is not None:
        limit = march_limit(speed, max_pitch)
        p0, p1 = np.ascontiguousarray(p0, dtype=float), np.ascontiguousarray(p1, dtype=float)
        t = np.ascontiguousarray(t0, dtype=float)
        steps = np.ascontiguousarray(n_sub, dtype=np.int64)
        return march_rows(p0, p1, t, steps, speed, limit, code.kind, code.uniform, code.jet)
    tau, excess = np.empty(len(p0)), np.empty(len(p0))
    for k in np.unique(n_sub):
        rows = np.flatnonzero(n_sub == k)
        tau[rows], excess[rows] = _march_generic(
            field, p0[rows], p1[rows], t0[rows], speed, max_pitch, int(k)
        )
    return tau, excess


def pitch_limit(speed: float, max_pitch: float) -> float:
    """Largest vertical water speed ``V sin(max_pitch)``, m/s, with a round-off allowance."""
    return speed * math.sin(max_pitch) * (1.0 + 1e-12)


def march_limit(speed: float, max_pitch: float | None) -> float:
    """The ``limit`` of the compiled marches: :func:`pitch_limit`, ``inf`` when unchecked."""
    return math.inf if max_pitch is None else pitch_limit(speed, max_pitch)


def _march_generic(
    field: CurrentField,
    p0: FloatArray,
    p1: FloatArray,
    t0: FloatArray,
    speed: float,
    max_pitch: float | None,
    n_sub: int,
) -> tuple[FloatArray, FloatArray]:
    """:func:`segment_march` in numpy for any field with a batched ``velocity``."""
    seg = np.asarray(p1, dtype=float) - p0
    length = np.linalg.norm(seg, axis=1)
    d = seg / np.where(length > 0, length, 1.0)[:, None]
    ds = length / n_sub
    t_start = np.asarray(t0, dtype=float)
    ok = np.isfinite(t_start)  # a path already infeasible upstream stays infeasible
    t = np.where(ok, t_start, 0.0)
    excess = np.full(len(p0), -np.inf)
    limit = -np.inf if max_pitch is None else pitch_limit(speed, max_pitch)

    def ground(points: FloatArray, times: FloatArray) -> tuple[FloatArray, BoolArray]:
        c = field.velocity(points, times)
        along = np.einsum("ij,ij->i", c, d)
        c2 = np.einsum("ij,ij->i", c, c)
        g, feasible = ground_speed(along, c2, c[:, 2], d[:, 2], speed)
        if max_pitch is not None:
            np.maximum(excess, np.abs(g * d[:, 2] - c[:, 2]) - limit, out=excess)
        return g, feasible

    for i in range(n_sub):
        pa = p0 + (i * ds)[:, None] * d
        g0, f0 = ground(pa, t)
        tm = t + 0.5 * ds / np.where(f0, g0, 1.0)
        gm, fm = ground(pa + (0.5 * ds)[:, None] * d, tm)
        ok &= f0 & fm
        t = t + ds / np.where(fm, gm, 1.0)
    out = t - np.where(np.isfinite(t_start), t_start, 0.0)
    out[length == 0] = 0.0
    out[~ok] = np.inf
    return out, np.where(length > 0, excess, -np.inf)


def segments_clear(
    packed: PackedObstacles,
    p0: FloatArray,
    p1: FloatArray,
    margin: float,
    tolerance: float = TRACE_TOLERANCE,
) -> BoolArray:
    """Whether every point of each segment keeps a clearance of at least ``margin``.

    Bisection on the world model's exact signed distance, which is 1-Lipschitz: on a piece of
    length ``L`` whose ends keep ``f_a`` and ``f_b`` above the margin, no point keeps less than
    ``(f_a + f_b - L) / 2``. Every segment starts as one piece; a piece is settled when that
    bound reaches ``tolerance``, and the others are halved (one vectorised distance query per
    round for every open piece of every segment). It is conservative: a segment counts as
    blocked as soon as a point keeps less than ``tolerance`` above the margin, or a piece
    shorter than ``tolerance`` is still open (its clearance cannot be settled to the
    tolerance), as a sphere trace stepping ``d - margin`` would judge it.

    :param packed: the scene's obstacles.
    :param p0: (N, 3) segment starts, m.
    :param p1: (N, 3) segment ends, m.
    :param margin: required clearance, m.
    :param tolerance: numerical tolerance, m.
    :return: (N,) True where the whole segment is clear.
    """
    p0 = np.asarray(p0, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    n = len(p0)
    seg = p1 - p0
    length = np.linalg.norm(seg, axis=1)
    free = signed_distance(packed, np.concatenate([p0, p1])) - margin
    blocked = (free[:n] < tolerance) | (free[n:] < tolerance)
    # Open pieces: segment row, parameters of the ends (0..1) and the ends' free distances.
    row, sa, sb, fa, fb = np.arange(n), np.zeros(n), np.ones(n), free[:n], free[n:]
    while row.size:
        piece = (sb - sa) * length[row]
        open_ = fa + fb - piece < 2.0 * tolerance
        blocked[row[open_ & (piece < tolerance)]] = True
        keep = open_ & ~blocked[row]
        row, sa, sb, fa, fb = row[keep], sa[keep], sb[keep], fa[keep], fb[keep]
        if row.size == 0:
            break
        sm = 0.5 * (sa + sb)
        fm = signed_distance(packed, p0[row] + sm[:, None] * seg[row]) - margin
        blocked[row[fm < tolerance]] = True
        row, sa, sb = np.concatenate([row, row]), np.concatenate([sa, sm]), np.concatenate([sm, sb])
        fa, fb = np.concatenate([fa, fm]), np.concatenate([fm, fb])
    return ~blocked


def path_clear(packed: PackedObstacles, waypoints: FloatArray, margin: float) -> bool:
    """Whether the polyline through ``waypoints`` (W, 3) keeps ``margin`` everywhere."""
    w = np.asarray(waypoints, dtype=float)
    if len(packed.sphere_radii) == 0 and len(packed.box_half_extents) == 0:
        return True
    return bool(np.all(segments_clear(packed, w[:-1], w[1:], margin)))


def current_speed_bound(
    field: CurrentField,
    low: FloatArray,
    high: FloatArray,
    horizon: float,
    spacing: float = 1.0,
    time_step: float = 1.0,
) -> tuple[FloatArray, float]:
    """Largest current speed over ``[0, horizon]`` sampled on a coarse grid of the box.

    A field the kernels know (:func:`~auvbench.baselines.reference.kernels.field_code`) is the
    same at every depth, so one layer of the grid is sampled and repeated in z.

    :param field: current field.
    :param low: (3,) lower corner of the box, m.
    :param high: (3,) upper corner, m.
    :param horizon: last time, s.
    :param spacing: grid spacing, m.
    :param time_step: sampling interval in time, s.
    :return: ``(speeds (nx, ny, nz), largest sampled speed)``; grid node ``(i, j, k)`` sits at
        ``low + spacing * (i, j, k)``.
    """
    low = np.asarray(low, dtype=float)
    shape = tuple(int(math.ceil((h - lo) / spacing)) + 1 for lo, h in zip(low, high, strict=True))
    axes = [low[a] + spacing * np.arange(shape[a]) for a in range(3)]
    code = field_code(field)
    if code is not None:
        axes[2] = axes[2][:1]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    velocity = field.velocity if code is None else code.velocity
    best = np.zeros(len(pts))
    for t in np.arange(0.0, horizon + time_step, time_step):
        v = velocity(pts, np.full(len(pts), t))
        np.maximum(best, np.sqrt(np.einsum("ij,ij->i", v, v)), out=best)
    grid = np.broadcast_to(best.reshape(shape[0], shape[1], -1), shape).copy()
    return grid, float(best.max())
