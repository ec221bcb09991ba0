"""Potential-field planners: the traditional APF (eq. 2-5) and MPF-VS (eq. 8-16 with 6-7).

Both are the paper's algorithm (Table 1): from the vehicle's position X the total force is
integrated as a point-mass gradient path ("a sequence of objective points that the AUV must
attain"), one step of ``speed * dt`` at a time. The planner then

1. predicts that path ahead (:func:`~.path.predict_path`) and takes the point ``lookahead``
   metres along it as the target (:func:`~.path.path_point`): with ``lookahead`` = one step
   (the point-mass setting) this is exactly "move along the total force"; with a rate-limited
   vehicle it is pure pursuit of the paper's path, the usual way to track a path with a bounded
   turn rate;
2. turns the direction to that target into a water-relative heading with velocity synthesis
   (eq. 6-7, :mod:`auvbench.baselines.velocity_synthesis`), so the ground track follows it;
3. hands that heading to the shared steering law
   (:func:`auvbench.baselines.steering.steering_action`).

The MPF's rotation F(X) = Rz(B(X) theta) is gated by B = exp(-H^m) (eq. 12-13). In discrete
time the vehicle never sits at the trap's equilibrium: it settles into a two-step cycle whose
force alternates between large values of opposite sign. So H is judged over consecutive steps of
the predicted path: the smallest force in the convex hull of two consecutive forces, i.e. the
distance from 0 to the segment between them (:func:`~.path.cycle_force`), which is ~0 across a
two-step cycle and equals ``min |F|`` on ordinary paths. B is taken as the largest value on the
predicted path (the paper's B at the trap, seen ``horizon`` metres ahead, so a rate-limited
vehicle turns away before it enters the cup, as in the paper's Fig. 9) and then held, decaying
by ``exp(-step / escape_length)`` per step, so the rotated attraction carries the vehicle out of
the trap's basin instead of releasing it at the basin's edge. ``docs/paper-notes.md`` lists
every choice and why.

One planner step serves one vehicle and N alike: :func:`~.slots.plan_slots`, one compiled loop
over the slots of a :class:`~.slots.SlotBatch`. :meth:`PotentialFieldPlanner.act` runs it on
the planner's own batch of one slot and :meth:`PotentialFieldPlanner.predict` on the N slots of
a rollout, then one steering call over the rows; slot i acts, bit for bit, as a single planner.

Obstacles come from the scene (``obstacles="map"``: the true descriptors, the paper's setting)
or from the sonar (``obstacles="sonar"``: the current step's hit points, each a point obstacle).

Modules, each one idea: :mod:`.params` (:class:`FieldParams`, the paper's table, what a planner
derives from its task), :mod:`.field` (the force at a point, eq. 2-16, and its input records),
:mod:`.path` (the predicted path, H along it, the steering target), :mod:`.slots` (the planner
step for N slots) and :mod:`.planner` (the planners). The compiled kernels go through the one
JIT switch of :mod:`auvbench.jit`. Those of :mod:`.path` and :mod:`.slots` call the kernels of
the modules before them, and numba's cache of a function does not notice edits in another
file: ``tests/baselines/test_planners.py`` runs the planner step compiled and interpreted on
the same inputs, which a stale cache fails.
"""

from auvbench.baselines.potential_field.field import (
    APF_MODEL,
    MPF_MODEL,
    Field,
    FieldObstacles,
    Gains,
    field_force,
)
from auvbench.baselines.potential_field.params import (
    MODELS,
    PAPER_PARAMS,
    PERCEPTION,
    FieldParams,
    TaskSettings,
    resolve_params,
)
from auvbench.baselines.potential_field.path import (
    approach_guard,
    cycle_force,
    path_point,
    predict_path,
)
from auvbench.baselines.potential_field.planner import APF, MPF, Fleet, PotentialFieldPlanner
from auvbench.baselines.potential_field.slots import SlotBatch, plan_slots

__all__ = [
    "APF",
    "APF_MODEL",
    "MODELS",
    "MPF",
    "MPF_MODEL",
    "PAPER_PARAMS",
    "PERCEPTION",
    "Field",
    "FieldObstacles",
    "FieldParams",
    "Fleet",
    "Gains",
    "PotentialFieldPlanner",
    "SlotBatch",
    "TaskSettings",
    "approach_guard",
    "cycle_force",
    "field_force",
    "path_point",
    "plan_slots",
    "predict_path",
    "resolve_params",
]
