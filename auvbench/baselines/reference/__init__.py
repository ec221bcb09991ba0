"""The time-optimal reference planner, the "physical limit" column of every table (SPEC 6).

Stage 1 (:mod:`.lattice`): a time-dependent label-setting search on a 3D lattice. Stage 2
(:mod:`.refine`): line-of-sight shortcuts and waypoint optimisation, then a replay through the
env's physics core. :func:`reference_time` runs both and returns a JSON-ready
:class:`ReferenceResult`; :class:`ReferencePlanner` replays the refined path in the env.
"""

from auvbench.baselines.reference.common import ground_speed
from auvbench.baselines.reference.lattice import stencil, stencil_bias, stencil_time, straight_time
from auvbench.baselines.reference.planner import (
    REFERENCE_VERSION,
    LatticeRecord,
    ReferencePlanner,
    ReferenceResult,
    reference_time,
)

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
