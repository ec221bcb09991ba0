"""Stage 1 of the reference: time-dependent label-setting search on 3D lattices.

Nodes sit at ``start + cell * (i, j, k)`` strictly inside the domain box; edges are the stencil's
integer offsets (26: ``|i|, |j|, |k| <= 1``; 98: ``<= 2`` without multiples of shorter offsets).
An edge's traversal time is integrated along it with the ground speed of velocity synthesis
(:func:`~auvbench.baselines.reference.common.segment_time`, one midpoint substep); an edge is
usable when velocity synthesis is feasible along it (``|c_perp| < V``, ground speed > 0, pitch
within the limit) and its whole segment keeps the clearance margin (exact signed distances,
Lipschitz bisection near obstacles).

The search is A* in label-correcting form: it expands, in batches, the open nodes whose
``f = g + h`` lies within a bucket of the smallest (and whose arrival lies within a few buckets
of the smallest among those), and re-opens any node whose arrival time improves, until no open
node has ``f`` below the goal's label. With an admissible ``h`` (a lower bound of the time to
go; re-opening makes consistency unnecessary) and FIFO edges (an earlier departure never arrives
later) the result is the exact earliest arrival on the lattice graph. Edges are FIFO when the
vehicle is faster than the current everywhere: the ground speed is then at least ``V - |c| > 0``
and travel along an edge is an ODE whose solutions cannot cross. Otherwise (``V <=`` the largest
current speed) an edge can be impassable at some departure times, waiting would help and a
vehicle at constant speed cannot wait: the search then still returns a feasible path (an upper
bound), not necessarily the graph's best, and the result says ``fifo=False``. The pitch limit can
also close an edge at some times only; that is the same caveat.

``h`` is a static shortest-time search backwards from the goal (Dial's bucket queue, compiled
through the package's one JIT switch, :func:`auvbench.jit.dual`; interpreted, the same search) with
every edge costed at its length / (V + a bound of the current speed within the longest edge of
its end nearer the goal, over the whole horizon), which is never more than the edge's true time.
That bound is sampled (a coarse space-time grid, dilated, times a safety factor), so
admissibility rests on the sampling resolving the field; in a uniform current it is exact.

:func:`search_lattices` runs every (cell, stencil) variant of a scene with one heuristic per
cell, then the tube lattices: finer cells limited to a tube around the path of the level before,
whose paths stage 2 refines.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import maximum_filter
from scipy.optimize import linprog

from auvbench.baselines.reference.common import (
    BoolArray,
    FloatArray,
    current_speed_bound,
    directional_ground_speed,
    segment_time,
    segments_clear,
)
from auvbench.envs.obstacles import signed_distance
from auvbench.envs.tasks import Scene
from auvbench.jit import dual

IntArray = NDArray[np.int64]

#: Spacing of the coarse grid used to screen obstacles and bound the current, m.
COARSE_SPACING = 1.0
#: Sampling interval in time of the current bound, s.
BOUND_TIME_STEP = 1.0
#: Safety factor on the sampled current-speed bound of the heuristic.
BOUND_SAFETY = 1.25
#: Width of a batch of the forward search in arrival time, in buckets (see ``_Search``).
G_WINDOW = 4.0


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


class Lattice:
    """A lattice of one cell size over the domain of a scene, with clearance and current bounds.

    :param scene: the episode's scene.
    :param low: (3,) lower corner of the domain box, m.
    :param high: (3,) upper corner, m.
    :param cell: cell size, m.
    :param margin: clearance margin, m.
    :param coarse: coarse screening grid ``(signed distances, current bound)`` shared by every
        lattice of the scene (see :func:`coarse_grids`).
    :param tube: ``(path (P, 3), radius)``: keep only the nodes within ``radius`` of the
        polyline (a tube lattice; the others are blocked), m.
    """

    def __init__(
        self,
        scene: Scene,
        low: FloatArray,
        high: FloatArray,
        cell: float,
        margin: float,
        coarse: CoarseGrids,
        tube: tuple[FloatArray, float] | None = None,
    ) -> None:
        self.scene = scene
        self.cell = float(cell)
        self.margin = float(margin)
        self.coarse = coarse
        self.origin = np.asarray(scene.start, dtype=float)
        low = np.asarray(low, dtype=float)
        high = np.asarray(high, dtype=float)
        eps = 1e-9 * cell
        self.imin = np.ceil((low - self.origin) / cell + eps).astype(np.int64)
        imax = np.floor((high - self.origin) / cell - eps).astype(np.int64)
        self.shape = tuple(int(v) for v in (imax - self.imin + 1))
        self.size = int(np.prod(self.shape))
        self.strides = np.array([self.shape[1] * self.shape[2], self.shape[2], 1], dtype=np.int64)
        goal_ijk = (np.asarray(scene.goal) - self.origin) / cell
        on = np.allclose(goal_ijk, np.round(goal_ijk), rtol=0.0, atol=1e-9)
        self.goal_node = self.index(np.round(goal_ijk).astype(np.int64)[None])[0] if on else -1
        keep = None if tube is None else self._tube_mask(*tube)
        self.sd = self._clearances(keep)

    def _tube_mask(self, path: FloatArray, radius: float) -> BoolArray:
        """Flat mask of the nodes within ``radius`` of the nodes nearest to the polyline's
        points (sampled every cell), so within ``radius`` of the polyline to within a cell."""
        path = np.asarray(path, dtype=float)
        seg = np.diff(path, axis=0)
        n = np.maximum(1, np.ceil(np.linalg.norm(seg, axis=1) / self.cell)).astype(int)
        steps = zip(path[:-1], seg, n, strict=True)
        pieces = [a + (np.arange(1, k + 1) / k)[:, None] * d for a, d, k in steps]
        pts = np.concatenate([path[:1], *pieces])
        centres = np.unique(np.rint((pts - self.origin) / self.cell).astype(np.int64), axis=0)
        r = int(math.floor(radius / self.cell))
        g = np.arange(-r, r + 1)
        ball = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
        ball = ball[np.einsum("ij,ij->i", ball, ball) * self.cell**2 <= radius**2]
        ijk = (centres[:, None, :] + ball[None, :, :]).reshape(-1, 3) - self.imin
        ijk = ijk[np.all((ijk >= 0) & (ijk < np.asarray(self.shape)), axis=1)]
        keep = np.zeros(self.size, dtype=bool)
        keep[ijk @ self.strides] = True
        return keep

    def index(self, ijk: IntArray) -> IntArray:
        """Flat node index of lattice coordinates (N, 3) (relative to the start)."""
        return (np.asarray(ijk) - self.imin) @ self.strides

    def coords(self, idx: IntArray) -> IntArray:
        """Lattice coordinates (N, 3) of flat indices (relative to the start)."""
        idx = np.asarray(idx, dtype=np.int64)
        i = idx // self.strides[0]
        j = (idx // self.strides[1]) % self.shape[1]
        k = idx % self.shape[2]
        return np.stack([i, j, k], axis=-1) + self.imin

    def positions(self, idx: IntArray) -> FloatArray:
        """Positions (N, 3) of flat node indices, m."""
        return self.origin + self.cell * self.coords(idx)

    @property
    def axes(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Node coordinates along x, y and z (the lattice is their outer product), m."""
        return tuple(
            self.origin[a] + self.cell * (self.imin[a] + np.arange(self.shape[a])) for a in range(3)
        )

    def distances(self, point: FloatArray) -> FloatArray:
        """Euclidean distance from every node to ``point`` (3,), flat (nodes,), m."""
        x, y, z = (ax - p for ax, p in zip(self.axes, point, strict=True))
        d2 = (x * x)[:, None, None] + (y * y)[None, :, None] + (z * z)[None, None, :]
        return np.sqrt(d2).ravel()

    def _coarse_lookup(self, grid: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Value of a coarse-grid array at each node's nearest coarse node, and the distance to
        that coarse node; both flat (nodes,)."""
        lo_c, h_c = self.coarse.low, self.coarse.spacing
        q, off2 = [], []
        for a, ax in enumerate(self.axes):
            qa = np.clip(np.rint((ax - lo_c[a]) / h_c).astype(np.int64), 0, grid.shape[a] - 1)
            q.append(qa)
            off2.append((ax - (lo_c[a] + h_c * qa)) ** 2)
        value = grid[np.ix_(*q)].ravel()
        dist = np.sqrt(
            off2[0][:, None, None] + off2[1][None, :, None] + off2[2][None, None, :]
        ).ravel()
        return value, dist

    def _clearances(self, keep: BoolArray | None = None) -> FloatArray:
        """Signed distance at every node: exact near obstacles, a lower bound elsewhere.

        The coarse grid's distance minus the distance to its nearest coarse node bounds the
        distance from below (1-Lipschitz); nodes whose bound is below ``margin`` plus the longest
        98-stencil edge plus a cell get the exact value of the world model. Nodes outside
        ``keep`` get ``-inf`` (blocked).
        """
        value, dist = self._coarse_lookup(self.coarse.sd)
        out = value - dist
        if keep is not None:
            out[~keep] = -np.inf
        limit = self.margin + self.cell * (math.sqrt(12.0) + 1.0)
        near = np.flatnonzero((out < limit) & (out > -np.inf))
        for a in range(0, near.size, 1 << 16):
            idx = near[a : a + (1 << 16)]
            out[idx] = signed_distance(self.scene.packed, self.positions(idx))
        return out

    def current_bound(self, reach: float) -> FloatArray:
        """Per-node bound of the current speed over every point within ``reach`` and all times.

        The coarse samples' largest speed over time, dilated over the coarse nodes within
        ``reach`` plus half a coarse diagonal and multiplied by ``BOUND_SAFETY``. It is a
        sampled bound, not a proof: it holds for fields that vary little within a coarse cell
        and a sampling interval beyond what the dilation and the safety factor absorb.
        """
        h_c = self.coarse.spacing
        radius = int(math.ceil((reach + 0.5 * math.sqrt(3.0) * h_c) / h_c))
        dil = maximum_filter(self.coarse.speed, size=2 * radius + 1, mode="nearest")
        return self._coarse_lookup(dil * BOUND_SAFETY)[0]


@dataclass
class CoarseGrids:
    """Coarse samples over the domain shared by every lattice of a scene."""

    low: FloatArray
    """(3,) position of coarse node (0, 0, 0), m."""
    spacing: float
    """Coarse spacing, m."""
    sd: FloatArray
    """(nx, ny, nz) exact signed distances at the coarse nodes, m."""
    speed: FloatArray
    """(nx, ny, nz) largest sampled current speed at the coarse nodes over the horizon, m/s."""
    max_speed: float
    """Largest sampled current speed anywhere, m/s."""


def coarse_grids(scene: Scene, low: FloatArray, high: FloatArray, horizon: float) -> CoarseGrids:
    """Sample the obstacles' signed distance and the current speed on the coarse grid."""
    speed, vmax = current_speed_bound(
        scene.current, low, high, horizon, COARSE_SPACING, BOUND_TIME_STEP
    )
    low = np.asarray(low, dtype=float)
    axes = [low[a] + COARSE_SPACING * np.arange(speed.shape[a]) for a in range(3)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    sd = np.concatenate(
        [signed_distance(scene.packed, pts[a : a + 65536]) for a in range(0, len(pts), 65536)]
    )
    return CoarseGrids(low, COARSE_SPACING, sd.reshape(speed.shape), speed, vmax)


# --------------------------------------------------------------------------------------------
# Heuristic: static backward search with optimistic edge costs
# --------------------------------------------------------------------------------------------


@dual
def _bucket_push(nodes, links, size, head, bucket, node):
    # One entry of the linked list of a bucket; the pool doubles when full.
    if size == nodes.shape[0]:
        nodes2 = np.empty(2 * size, dtype=np.int64)
        links2 = np.empty(2 * size, dtype=np.int64)
        nodes2[:size] = nodes
        links2[:size] = links
        nodes, links = nodes2, links2
    nodes[size] = node
    links[size] = head[bucket]
    head[bucket] = size
    return nodes, links, size + 1


@dual
def _static_backward(
    h: np.ndarray,
    inv: np.ndarray,
    phi: np.ndarray,
    flat_off: np.ndarray,
    lengths: np.ndarray,
    width: float,
    seeds: np.ndarray,
    seed_values: np.ndarray,
    cap: float,
) -> None:
    # Dial's algorithm: bucket b holds the labels in [b width, (b + 1) width); with width
    # below every edge cost no node can improve another of its own bucket, so each bucket
    # is final when its turn comes and is processed in any order (no heap).
    # One array carries the whole state, so that an edge costs one memory access: h is
    # +inf (unreached), >= 0 (tentative), -1 - value (settled), -inf (blocked or padding;
    # the padding keeps every stencil neighbour of a free node inside the array). A label
    # can only improve if it is >= 0, which settled and blocked nodes never are.
    n_buckets = int(cap / width) + 2
    head = np.full(n_buckets, -1, dtype=np.int64)
    nodes = np.empty(1 << 16, dtype=np.int64)
    links = np.empty(1 << 16, dtype=np.int64)
    size = 0
    for s in range(seeds.shape[0]):
        if seed_values[s] < h[seeds[s]] and seed_values[s] <= cap:
            h[seeds[s]] = seed_values[s]
            b = int(seed_values[s] / width)
            nodes, links, size = _bucket_push(nodes, links, size, head, b, seeds[s])
    for b in range(n_buckets):
        entry = head[b]
        while entry >= 0:
            u = nodes[entry]
            entry = links[entry]
            key = h[u]
            if not key >= 0.0:
                continue  # settled through an earlier entry
            h[u] = -1.0 - key
            if key + phi[u] > cap:
                continue  # settled but irrelevant: no node it leads to can matter
            # u's bound covers every point within the longest edge of it, so it bounds
            # the current along each of its edges.
            iu = inv[u]
            for e in range(flat_off.shape[0]):
                v = u + flat_off[e]
                nk = key + lengths[e] * iu
                if nk < h[v]:
                    h[v] = nk
                    if nk <= cap:
                        bv = max(int(nk / width), b + 1)
                        nodes, links, size = _bucket_push(nodes, links, size, head, bv, v)


def heuristic(
    lat: Lattice, offsets: IntArray, speed: float, cap: float, goal_radius: float
) -> FloatArray:
    """Consistent lower bound of the time to go from every node (see the module docstring).

    Static Dijkstra backwards from the goal over the lattice (Dial's bucket queue), each edge
    costed at its length / (V + the sampled current bound within the longest edge of its end
    nearer the goal), blocked nodes left out, pitch ignored: every cost is
    at most the true traversal time, so the result bounds the time to go from below. Nodes that
    cannot lie on a path arriving by ``cap`` (their bound plus distance from the start /
    (V + max current) exceeds it) are not expanded; every node left unsettled gets
    ``max(cap - that distance term, distance to goal / (V + max current))``, still a lower bound.

    :param lat: the lattice.
    :param offsets: (S, 3) stencil offsets.
    :param speed: water speed V, m/s.
    :param cap: an arrival time at least the optimum's makes the search tightest; any value
        gives a valid bound, s.
    :param goal_radius: nodes within this distance of an off-lattice goal connect to it, m.
    :return: (nodes,) lower bounds, s.
    """
    lengths = lat.cell * np.linalg.norm(offsets, axis=1)
    fast = speed + lat.coarse.max_speed * BOUND_SAFETY
    to_goal = lat.distances(np.asarray(lat.scene.goal, dtype=float)) / fast
    phi = lat.distances(lat.origin) / fast
    bound = lat.current_bound(float(lengths.max()))
    if lat.goal_node >= 0:
        seeds = np.array([lat.goal_node], dtype=np.int64)
        values = np.zeros(1)
    else:
        seeds = goal_neighbours(lat, goal_radius)
        dist = np.linalg.norm(lat.positions(seeds) - np.asarray(lat.scene.goal), axis=1)
        values = dist / (speed + bound[seeds])
    keep = lat.sd[seeds] >= lat.margin
    seeds, values = seeds[keep], values[keep]
    # Pad by the stencil's reach so that no neighbour index leaves the array.
    pad = int(np.abs(offsets).max())
    shape = np.asarray(lat.shape)
    pshape = tuple(int(v) for v in shape + 2 * pad)
    inner = tuple(slice(pad, pad + s) for s in shape)
    state = np.full(pshape, -np.inf)
    state[inner] = np.where(lat.sd >= lat.margin, np.inf, -np.inf).reshape(lat.shape)
    pinv = np.zeros(pshape)
    pinv[inner] = (1.0 / (speed + bound)).reshape(lat.shape)
    pphi = np.zeros(pshape)
    pphi[inner] = phi.reshape(lat.shape)
    pstrides = np.array([pshape[1] * pshape[2], pshape[2], 1], dtype=np.int64)
    ijk = lat.coords(seeds) - lat.imin + pad
    # Bucket width: below the cheapest edge (shortest edge at the fastest bound).
    width = float(lengths.min()) / (speed + float(bound.max(initial=0.0))) * (1.0 - 1e-9)
    flat = state.ravel()
    _static_backward(
        flat,
        pinv.ravel(),
        pphi.ravel(),
        np.ascontiguousarray(offsets @ pstrides, dtype=np.int64),
        lengths,
        width,
        ijk @ pstrides,
        values,
        float(cap),
    )
    coded = flat.reshape(pshape)[inner].ravel()
    settled = (coded < 0.0) & np.isfinite(coded)
    h = np.where(settled, -1.0 - coded, np.maximum(cap - phi, to_goal))
    return h


def goal_neighbours(lat: Lattice, radius: float) -> IntArray:
    """Flat indices of the nodes within ``radius`` of the goal."""
    g = (np.asarray(lat.scene.goal) - lat.origin) / lat.cell
    r = radius / lat.cell
    lo = np.maximum(np.ceil(g - r).astype(np.int64), lat.imin)
    hi = np.minimum(np.floor(g + r).astype(np.int64), lat.imin + np.asarray(lat.shape) - 1)
    axes = [np.arange(lo[a], hi[a] + 1) for a in range(3)]
    ijk = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    ijk = ijk[np.linalg.norm(ijk - g, axis=1) <= r]
    return lat.index(ijk)


# --------------------------------------------------------------------------------------------
# Forward time-dependent search
# --------------------------------------------------------------------------------------------


def search(
    lat: Lattice,
    size: int,
    speed: float,
    max_pitch: float,
    horizon: float,
    h: FloatArray,
    bucket: float | None = None,
) -> tuple[float, IntArray, FloatArray, int]:
    """Earliest arrival from the start node to the goal (see the module docstring).

    :param lat: the lattice.
    :param size: stencil (26 or 98).
    :param speed: water speed V, m/s.
    :param max_pitch: pitch limit, rad.
    :param horizon: arrivals later than this are dropped, s.
    :param h: (nodes,) admissible lower bounds of the time to go, s.
    :param bucket: width of the batch of ``f`` values expanded together, s (default: the
        shortest edge's time at ``V`` + max current).
    :return: ``(time, node path (P,) with -1 for an off-lattice goal, arrival times (P,),
        expansions)``.
    """
    run = _Search(lat, size, speed, max_pitch, horizon, h, bucket)
    while True:
        batch = run.next_batch()
        if batch is None:
            break
        if batch.size:
            run.expand(batch)
    return run.result()


@dual
def candidate_edges(
    batch: IntArray,
    t_u: FloatArray,
    g: FloatArray,
    sd: FloatArray,
    imin: IntArray,
    shape: IntArray,
    origin: FloatArray,
    cell: float,
    offsets: IntArray,
    flat_off: IntArray,
    lengths: FloatArray,
    fast: float,
    margin: float,
) -> tuple[IntArray, IntArray, FloatArray, FloatArray, BoolArray]:
    """The stencil edges out of ``batch`` (departing at ``t_u``) that stay inside the lattice,
    end on a node that keeps the margin and could still improve that node's label ``g`` (at
    the speed bound ``fast``).

    :return: ``(row in batch, end node, start (E, 3), end (E, 3), sure)`` per edge; ``sure``
        where the ends' clearances alone prove the whole edge clear (1-Lipschitz distance:
        ``sd(u) + sd(v) >= 2 margin + length``), the others need the exact test.
    """
    n_b, n_s = batch.shape[0], offsets.shape[0]
    rows = np.empty(n_b * n_s, dtype=np.int64)
    ends = np.empty(n_b * n_s, dtype=np.int64)
    p0 = np.empty((n_b * n_s, 3))
    p1 = np.empty((n_b * n_s, 3))
    sure = np.empty(n_b * n_s, dtype=np.bool_)
    m = 0
    for i in range(n_b):
        u = batch[i]
        a, b, c = u // (shape[1] * shape[2]), (u // shape[2]) % shape[1], u % shape[2]
        for e in range(n_s):
            na, nb, nc = a + offsets[e, 0], b + offsets[e, 1], c + offsets[e, 2]
            if not (0 <= na < shape[0] and 0 <= nb < shape[1] and 0 <= nc < shape[2]):
                continue
            v = u + flat_off[e]
            if not (t_u[i] + lengths[e] / fast < g[v] and sd[v] >= margin):
                continue
            rows[m], ends[m] = i, v
            p0[m, 0] = origin[0] + cell * (a + imin[0])
            p0[m, 1] = origin[1] + cell * (b + imin[1])
            p0[m, 2] = origin[2] + cell * (c + imin[2])
            p1[m, 0] = origin[0] + cell * (na + imin[0])
            p1[m, 1] = origin[1] + cell * (nb + imin[1])
            p1[m, 2] = origin[2] + cell * (nc + imin[2])
            sure[m] = sd[u] + sd[v] >= 2.0 * margin + lengths[e]
            m += 1
    return rows[:m], ends[:m], p0[:m], p1[:m], sure[:m]


class _Search:
    """State of one forward search (:func:`search`): labels, parents and the open list."""

    def __init__(
        self,
        lat: Lattice,
        size: int,
        speed: float,
        max_pitch: float,
        horizon: float,
        h: FloatArray,
        bucket: float | None,
    ) -> None:
        self.lat, self.speed, self.max_pitch, self.horizon, self.h = (
            lat, speed, max_pitch, horizon, h
        )  # fmt: skip
        self.offsets = stencil(size)
        norms = np.linalg.norm(self.offsets, axis=1)
        self.lengths = lat.cell * norms
        self.flat_off = self.offsets @ lat.strides
        self.fast = speed + lat.coarse.max_speed * BOUND_SAFETY
        self.bucket = float(self.lengths.min()) / self.fast if bucket is None else bucket
        self.goal = np.asarray(lat.scene.goal, dtype=float)
        n = lat.size
        self.g = np.full(n, np.inf)
        self.g_exp = np.full(n, np.inf)
        self.parent = np.full(n, -1, dtype=np.int64)
        self.in_open = np.zeros(n, dtype=bool)
        start = int(lat.index(np.zeros((1, 3), dtype=np.int64))[0])
        self.g[start] = 0.0
        self.open_idx = np.array([start], dtype=np.int64)
        self.in_open[start] = True
        self.g_goal, self.goal_parent = math.inf, -1
        self.expanded = 0

    def next_batch(self) -> IntArray | None:
        """Take the open nodes within a bucket of the smallest ``f`` and, among those, within
        ``G_WINDOW`` buckets of the smallest arrival time (``None``: finished); the batch keeps
        only those whose label improved since they were last expanded.

        With a consistent ``h`` only a node of smaller ``f`` can improve a node, and it does so
        by at least an edge's time (a bucket), so within a one-bucket window no node of the
        batch could improve another. Where ``h`` is tight (still water) ``f`` barely varies
        along a path, and the ``f`` bucket alone would hold whole paths and re-expand them edge
        by edge (10 expansions per node on a Random-v0 scene); the window of a few buckets keeps
        that to a few percent at a few times fewer batches than one bucket.
        """
        if not self.open_idx.size:
            return None
        g, open_idx = self.g, self.open_idx
        f_open = g[open_idx] + self.h[open_idx]
        fmin = float(f_open.min())
        if fmin >= self.g_goal:
            return None
        sel = f_open < fmin + self.bucket
        g_sel = g[open_idx[sel]]
        sel[sel] = g_sel < g_sel.min() + G_WINDOW * self.bucket
        batch = open_idx[sel]
        self.open_idx = open_idx[~sel]
        self.in_open[batch] = False
        return batch[g[batch] < self.g_exp[batch]]

    def expand(self, batch: IntArray) -> None:
        """Relax every usable stencil edge out of ``batch`` and the straight edges to the goal.

        An edge's time is :func:`~auvbench.baselines.reference.common.segment_time` with one
        substep: the explicit midpoint rule in time, like the env's integrator (the current at
        the node, then at the edge's midpoint at the predicted midpoint time)."""
        lat = self.lat
        self.expanded += batch.size
        t_u = self.g[batch]
        self.g_exp[batch] = t_u
        rows, v, p0, p1, sure = candidate_edges(
            batch, t_u, self.g, lat.sd, lat.imin, np.asarray(lat.shape, dtype=np.int64),
            lat.origin, lat.cell, self.offsets, self.flat_off, self.lengths, self.fast, lat.margin,
        )  # fmt: skip
        if not sure.all():
            k = np.flatnonzero(~sure)
            sure[k] = segments_clear(lat.scene.packed, p0[k], p1[k], lat.margin)
            rows, v, p0, p1 = rows[sure], v[sure], p0[sure], p1[sure]
        t0 = t_u[rows]
        arrive = t0 + segment_time(lat.scene.current, p0, p1, t0, self.speed, self.max_pitch, 1)
        good = (arrive <= self.horizon) & (arrive < self.g[v])
        self._relax(v[good], arrive[good], batch[rows[good]])
        if lat.goal_node < 0:
            self._goal_edges(batch, t_u, lat.positions(batch))
        elif self.g[lat.goal_node] < self.g_goal:
            self.g_goal = float(self.g[lat.goal_node])
            self.goal_parent = int(self.parent[lat.goal_node])

    def _relax(self, v: IntArray, arrive: FloatArray, src: IntArray) -> None:
        """Lower the labels of ``v`` to ``arrive`` where better and open the improved nodes."""
        if not v.size:
            return
        g = self.g
        old = g[v].copy()
        np.minimum.at(g, v, arrive)
        win = (arrive == g[v]) & (arrive < old)
        self.parent[v[win]] = src[win]
        improved = np.unique(v[win])
        fresh = improved[~self.in_open[improved]]
        self.in_open[fresh] = True
        self.open_idx = np.concatenate([self.open_idx, fresh])

    def _goal_edges(self, batch: IntArray, t_u: FloatArray, p_u: FloatArray) -> None:
        """Straight edges to an off-lattice goal from the nodes within the longest edge."""
        near = np.linalg.norm(p_u - self.goal, axis=1) <= float(self.lengths.max())
        if not near.any():
            return
        scene = self.lat.scene
        k = np.flatnonzero(near)
        ends = np.tile(self.goal, (k.size, 1))
        tt = segment_time(scene.current, p_u[k], ends, t_u[k], self.speed, self.max_pitch, 1)
        clear = segments_clear(scene.packed, p_u[k], ends, self.lat.margin)
        arr = np.where(clear, t_u[k] + tt, np.inf)
        j = int(np.argmin(arr))
        if arr[j] < self.g_goal and arr[j] <= self.horizon:
            self.g_goal, self.goal_parent = float(arr[j]), int(batch[k[j]])

    def result(self) -> tuple[float, IntArray, FloatArray, int]:
        """``(time, node path, arrival times, expansions)`` as :func:`search` returns them."""
        if not math.isfinite(self.g_goal):
            return math.inf, np.zeros(0, dtype=np.int64), np.zeros(0), self.expanded
        nodes = [self.lat.goal_node]
        u = self.goal_parent
        while u >= 0:
            nodes.append(u)
            u = int(self.parent[u])
        nodes.reverse()
        idx = np.asarray(nodes, dtype=np.int64)
        times = np.where(idx >= 0, self.g[np.maximum(idx, 0)], self.g_goal)
        times[-1] = self.g_goal
        return self.g_goal, idx, times, self.expanded


# --------------------------------------------------------------------------------------------
# Every variant of a scene
# --------------------------------------------------------------------------------------------


@dataclass
class LatticeRecord:
    """One lattice variant of a reference run."""

    cell: float
    """Cell size, m."""
    stencil: int
    """Edge directions (26 or 98)."""
    time: float
    """Earliest arrival on the lattice, s (``inf``: unreachable)."""
    expanded: int
    """Node expansions."""
    nodes: int
    """Lattice nodes."""
    seconds: float
    """Wall-clock time of this variant (search; the first stencil of a cell also carries the
    cell's clearances and heuristic), s."""


@dataclass
class LatticeRun:
    """Every lattice variant of one scene (:func:`search_lattices`)."""

    records: list[LatticeRecord]
    """Variants, coarse cells first, larger stencils first within a cell."""
    paths: dict[float, FloatArray]
    """Per cell, the fastest variant's path from start to goal, (P, 3) m (reached cells only)."""
    max_current_speed: float
    """Largest sampled current speed over the domain and the horizon, m/s."""
    tubes: list[LatticeRecord] = field(default_factory=list)
    """The tube lattices (largest stencil), coarse to fine; ``nodes`` counts the tube's."""
    path: FloatArray | None = None
    """The path stage 2 refines: the finest tube lattice's that reached the goal, else the
    finest cell's (``None``: the finest cell is unreachable)."""


#: Radii of the tube lattices, m: the i-th has half the cell of the one before it (the first,
#: half the finest cell's) and keeps the nodes within its radius of that one's path.
TUBES = (2.0, 1.0)


def search_lattices(
    scene: Scene,
    low: FloatArray,
    high: FloatArray,
    cells: Sequence[float],
    stencils: Sequence[int],
    speed: float,
    max_pitch: float,
    margin: float,
    horizon: float,
    tubes: Sequence[float] = TUBES,
) -> LatticeRun:
    """Search every (cell, stencil) lattice of a scene, then finer lattices in tubes.

    One heuristic per cell, computed for the largest stencil, serves every stencil of that
    cell: a smaller stencil's edges are a subset of the 98-stencil's (and its reach, over which
    the current bound is dilated, is shorter), so its static cost to go is no smaller and the
    heuristic stays a lower bound. Coarse cells come first; the heuristic of a finer cell stops
    expanding at 1.02 times the coarser cell's time, which only limits where it is tight (it
    stays admissible, see :func:`heuristic`). Then each tube lattice, at half the cell of the
    level before it and limited to the nodes within its radius of that level's path, is
    searched with the largest stencil: the path of a fine lattice for a fraction of its cost
    (its time bounds that lattice's from above), to start the refinement from.

    :param scene: the scene.
    :param low: (3,) lower corner of the domain box, m.
    :param high: (3,) upper corner, m.
    :param cells: cell sizes, m.
    :param stencils: stencils, each 26 or 98.
    :param speed: water speed V, m/s.
    :param max_pitch: pitch limit, rad.
    :param margin: clearance margin, m.
    :param horizon: arrivals later than this are dropped, s.
    :param tubes: radii of the tube lattices, m (empty: none).
    :return: the records and paths.
    """
    coarse = coarse_grids(scene, low, high, horizon)
    sizes = sorted({int(s) for s in stencils}, reverse=True)
    run = LatticeRun([], {}, coarse.max_speed)
    cap = horizon
    for cell in sorted({float(c) for c in cells}, reverse=True):
        lattice = Lattice(scene, low, high, cell, margin, coarse)
        found, path = _search_cell(lattice, sizes, speed, max_pitch, horizon, cap)
        run.records += found
        if path is not None:
            run.paths[cell] = path
            cap = min(horizon, 1.02 * found[0].time)
    cell = min(float(c) for c in cells)
    run.path = run.paths.get(cell)
    for radius in tubes if run.path is not None else ():
        cell *= 0.5
        box = (
            np.maximum(run.path.min(0) - radius, low),
            np.minimum(run.path.max(0) + radius, high),
        )
        lattice = Lattice(scene, *box, cell, margin, coarse, tube=(run.path, radius))
        (record,), path = _search_cell(lattice, sizes[:1], speed, max_pitch, horizon, cap)
        record.nodes = int(np.count_nonzero(lattice.sd > -np.inf))
        run.tubes.append(record)
        if path is None:
            break
        run.path, cap = path, min(horizon, 1.02 * record.time)
    return run


def _search_cell(
    lattice: Lattice,
    sizes: list[int],
    speed: float,
    max_pitch: float,
    horizon: float,
    cap: float,
) -> tuple[list[LatticeRecord], FloatArray | None]:
    """Search one lattice with each stencil of ``sizes`` (largest first, whose heuristic all
    share); returns the records and the fastest path (``None``: unreachable)."""
    t0 = time.perf_counter()
    offsets = stencil(sizes[0])
    reach = lattice.cell * float(np.linalg.norm(offsets, axis=1).max())
    h = heuristic(lattice, offsets, speed, cap, reach)
    setup = time.perf_counter() - t0
    records, best, path = [], math.inf, None
    for size in sizes:
        t0 = time.perf_counter()
        t_goal, idx, _, expanded = search(lattice, size, speed, max_pitch, horizon, h)
        seconds = time.perf_counter() - t0 + setup
        records.append(LatticeRecord(lattice.cell, size, t_goal, expanded, lattice.size, seconds))
        setup = 0.0
        if t_goal < best:
            best = t_goal
            path = lattice.positions(np.maximum(idx, 0))
            path[idx < 0] = lattice.scene.goal
    return records, path
