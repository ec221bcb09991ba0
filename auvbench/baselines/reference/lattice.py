"""Stage 1 of the reference: time-dependent label-setting searches on 3D lattices.

:func:`search_lattices` runs every (cell, stencil) variant of a scene with one heuristic per
cell, then the tube lattices: finer cells limited to a tube around the path of the level before,
whose paths stage 2 refines. Its parts, one module each:

- :mod:`~auvbench.baselines.reference.stencils`: the edge offsets (26: ``|i|, |j|, |k| <= 1``;
  98: ``<= 2`` without multiples of shorter offsets) and their bias over the straight line;
- :mod:`~auvbench.baselines.reference.grid`: the :class:`Lattice` of one cell size (nodes at
  ``start + cell * (i, j, k)`` strictly inside the domain box, their clearances and current
  bounds) and the coarse grids every lattice of a scene shares;
- :mod:`~auvbench.baselines.reference.heuristic`: the admissible time to go, a static backward
  search with optimistic edge costs;
- :mod:`~auvbench.baselines.reference.search`: the forward time-dependent search, exact on the
  lattice graph when the vehicle is faster than the current everywhere (FIFO edges).

Their names are importable from here too.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from auvbench.baselines.reference.common import FloatArray
from auvbench.baselines.reference.grid import CoarseGrids, Lattice, coarse_grids, goal_neighbours
from auvbench.baselines.reference.heuristic import _static_backward, heuristic
from auvbench.baselines.reference.search import candidate_edges, search
from auvbench.baselines.reference.stencils import stencil, stencil_bias, stencil_time, straight_time
from auvbench.envs.tasks import Scene

__all__ = [
    "TUBES",
    "CoarseGrids",
    "Lattice",
    "LatticeRecord",
    "LatticeRun",
    "_static_backward",  # its compiled-or-not state is probed here (tests/envs/test_numba.py)
    "candidate_edges",
    "coarse_grids",
    "goal_neighbours",
    "heuristic",
    "search",
    "search_lattices",
    "stencil",
    "stencil_bias",
    "stencil_time",
    "straight_time",
]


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
