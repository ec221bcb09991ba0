"""The lattice of one cell size over a scene's domain, and the coarse grids behind its bounds.

Nodes sit at ``start + cell * (i, j, k)`` strictly inside the domain box (:class:`Lattice`, with
flat indices, coordinates and positions). Each node carries its clearance: the coarse grid's
exact signed distance minus the distance to its coarse node (a lower bound, the distance being
1-Lipschitz), replaced by the exact value near obstacles. The heuristic's current-speed bound
(:meth:`Lattice.current_bound`) is sampled on a coarse space-time grid, dilated and multiplied
by a safety factor, so its admissibility rests on the sampling resolving the field; in a
uniform current it is exact. The coarse grids (:func:`coarse_grids`) are shared by every lattice
of a scene.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import maximum_filter

from auvbench.baselines.reference.common import (
    BoolArray,
    FloatArray,
    IntArray,
    current_speed_bound,
)
from auvbench.envs.obstacles import signed_distance
from auvbench.envs.tasks import Scene

#: Spacing of the coarse grid used to screen obstacles and bound the current, m.
COARSE_SPACING = 1.0
#: Sampling interval in time of the current bound, s.
BOUND_TIME_STEP = 1.0
#: Safety factor on the sampled current-speed bound of the heuristic.
BOUND_SAFETY = 1.25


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
