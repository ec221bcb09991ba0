"""The forward time-dependent search on one lattice (:func:`search`).

An edge's traversal time is integrated along it with the ground speed of velocity synthesis
(:func:`~auvbench.baselines.reference.common.segment_time`, one midpoint substep); an edge is
usable when velocity synthesis is feasible along it (``|c_perp| < V``, ground speed > 0, pitch
within the limit) and its whole segment keeps the clearance margin (exact signed distances,
Lipschitz bisection near obstacles).

The search is A* in label-correcting form: it expands, in batches, the open nodes whose
``f = g + h`` lies within a bucket of the smallest (and whose arrival lies within a few buckets
of the smallest among those), and re-opens any node whose arrival time improves, until no open
node has ``f`` below the goal's label. With an admissible ``h`` (a lower bound of the time to
go, :mod:`~auvbench.baselines.reference.heuristic`; re-opening makes consistency unnecessary)
and FIFO edges (an earlier departure never arrives later) the result is the exact earliest
arrival on the lattice graph. Edges are FIFO when the vehicle is faster than the current
everywhere: the ground speed is then at least ``V - |c| > 0`` and travel along an edge is an ODE
whose solutions cannot cross. Otherwise (``V <=`` the largest current speed) an edge can be
impassable at some departure times, waiting would help and a vehicle at constant speed cannot
wait: the search then still returns a feasible path (an upper bound), not necessarily the
graph's best, and the result says ``fifo=False``. The pitch limit can also close an edge at some
times only; that is the same caveat.
"""

from __future__ import annotations

import math

import numpy as np

from auvbench.baselines.reference.common import (
    BoolArray,
    FloatArray,
    IntArray,
    segment_time,
    segments_clear,
)
from auvbench.baselines.reference.grid import BOUND_SAFETY, Lattice
from auvbench.baselines.reference.stencils import stencil
from auvbench.jit import dual

#: Width of a batch of the forward search in arrival time, in buckets (see ``_Search``).
G_WINDOW = 4.0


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
