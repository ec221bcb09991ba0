"""The time-optimal reference planner, the "physical limit" column of every table (SPEC 6).

Stage 1 (:mod:`.lattice`): time-dependent label-setting searches on 3D lattices (exact at two
cell sizes and two stencils, then finer lattices in tubes around the path), from the stencils
(:mod:`.stencils`), the lattice of one cell (:mod:`.grid`), its heuristic (:mod:`.heuristic`) and
the forward search (:mod:`.search`). Stage 2 (:mod:`.refine`, :mod:`.optimise`): line-of-sight
shortcuts and waypoint optimisation; the candidates are flown through the env's physics core and
one is chosen (:mod:`.flight`). :mod:`.kernels` holds the compiled kernels. :func:`reference_time`
runs it all and returns a JSON-ready :class:`ReferenceResult`; :class:`ReferencePlanner` replays
the refined path in the env.
"""

from auvbench.baselines.reference.common import ground_speed
from auvbench.baselines.reference.planner import (
    REFERENCE_VERSION,
    LatticeRecord,
    ReferencePlanner,
    ReferenceResult,
    reference_time,
)
from auvbench.baselines.reference.stencils import stencil, stencil_bias, stencil_time, straight_time

__all__ = [
    "REFERENCE_VERSION",
    "ground_speed",
    "LatticeRecord",
    "ReferencePlanner",
    "ReferenceResult",
    "reference_time",
    "stencil",
    "stencil_bias",
    "stencil_time",
    "straight_time",
]
