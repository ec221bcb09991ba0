"""The lattice search's heuristic: a static backward search with optimistic edge costs.

``h`` is a static shortest-time search backwards from the goal (Dial's bucket queue, compiled
through the package's one JIT switch, :func:`auvbench.jit.dual`; interpreted, the same search)
with every edge costed at its length / (V + a bound of the current speed within the longest edge
of its end nearer the goal, over the whole horizon), which is never more than the edge's true
time. That bound is sampled (:meth:`~auvbench.baselines.reference.grid.Lattice.current_bound`),
so admissibility rests on the sampling resolving the field; in a uniform current it is exact.
"""

from __future__ import annotations

import numpy as np

from auvbench.baselines.reference.common import FloatArray, IntArray
from auvbench.baselines.reference.grid import BOUND_SAFETY, Lattice, goal_neighbours
from auvbench.jit import dual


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
