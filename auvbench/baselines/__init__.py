"""auvbench.baselines: scripted planners (APF, MPF-VS, ablations, goal-seeker, reference).

Build planners by name with :func:`auvbench.make_planner` (the registry is
:mod:`auvbench.experiments.registry`); every scripted planner implements :class:`Planner`. The
paper's formulas live in :mod:`.potentials` (eq. 2-5, 8-16) and :mod:`.velocity_synthesis`
(eq. 6-7).
"""

from auvbench.baselines.base import Planner
from auvbench.baselines.potential_field import (
    APF,
    MPF,
    PAPER_PARAMS,
    FieldParams,
    PotentialFieldPlanner,
)
from auvbench.baselines.steering import steering_action
from auvbench.baselines.velocity_synthesis import velocity_synthesis

__all__ = [
    "APF",
    "MPF",
    "PAPER_PARAMS",
    "FieldParams",
    "Planner",
    "PotentialFieldPlanner",
    "steering_action",
    "velocity_synthesis",
]
