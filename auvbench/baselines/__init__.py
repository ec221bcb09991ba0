"""auvbench.baselines: scripted planners (APF, MPF-VS, ablations, reference).

Build planners by name with :func:`make_planner` (names in :data:`PLANNERS`); every planner
implements :class:`Planner`. The paper's formulas live in :mod:`.potentials` (eq. 2-5, 8-16)
and :mod:`.velocity_synthesis` (eq. 6-7).
"""

from auvbench.baselines.base import Planner
from auvbench.baselines.potential_field import (
    APF,
    MPF,
    PAPER_PARAMS,
    FieldParams,
    PotentialFieldPlanner,
)
from auvbench.baselines.registry import PLANNERS, make_planner
from auvbench.baselines.steering import steering_action
from auvbench.baselines.velocity_synthesis import velocity_synthesis

__all__ = [
    "APF",
    "MPF",
    "PAPER_PARAMS",
    "PLANNERS",
    "FieldParams",
    "Planner",
    "PotentialFieldPlanner",
    "make_planner",
    "steering_action",
    "velocity_synthesis",
]
