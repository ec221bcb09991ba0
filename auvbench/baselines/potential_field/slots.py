"""One planner step for N vehicles in one compiled loop (:func:`plan_slots`), over the per-slot
records of a :class:`SlotBatch`.

A single planner is a batch of one (:meth:`PotentialFieldPlanner.act
<auvbench.baselines.potential_field.planner.PotentialFieldPlanner.act>`), the way the single
env is the physics ``Batch`` with N = 1, so there is one planner step, not two.

A slot's scalars are rows of numpy structured arrays (:data:`SLOT`, :data:`SLOT_STATE`,
:data:`SLOT_OUTPUT`: a named field each, which numba compiles as records), not named tuples of
(N,) arrays: numba's dispatch types a named tuple member by member, and the forty-odd arrays of
a slot made every call from Python 10 us slower (4 us as records), a quarter of a one-vehicle
step.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from auvbench.baselines.potential_field.field import (
    GROUP_COLUMNS,
    SPHERE_COLUMNS,
    BoolArray,
    Field,
    FieldObstacles,
    FloatArray,
    Gains,
    Vec3,
)
from auvbench.baselines.potential_field.params import MODELS, TaskSettings
from auvbench.baselines.potential_field.path import approach_guard, path_point, predict_path
from auvbench.baselines.potentials import attenuation
from auvbench.baselines.steering import steering_action
from auvbench.baselines.velocity_synthesis import synthesize
from auvbench.jit import jit

#: (N,) rows of a structured array; a row: a numba record compiled, a ``np.void`` view
#: interpreted.
Records = NDArray[np.void]
Row = Any

#: One slot of a batch, a row of :attr:`SlotBatch.slots`: what the slot's episode fixes.
#: ``goal`` (m); ``counts``, its own rows of the padded obstacles (spheres, boxes, groups; in
#: sonar mode the present scan's); the planner's switches (``model``, :attr:`~.field.Gains.model`;
#: ``use_m``, ``rotation``, ``synthesis``: M(X), F(X), velocity synthesis); the gains of its
#: field (:class:`~.params.FieldParams` names); its task's :class:`~.params.TaskSettings`, a
#: ``radius`` of NaN for none (no turn-rate limit, no approach guard).
SLOT = np.dtype(
    [("goal", np.float64, (3,)), ("counts", np.int64, (3,)), ("model", np.int64)]
    + [(name, np.bool_) for name in ("use_m", "rotation", "synthesis")]
    + [(name, np.float64) for name in ("l1", "l2", "a", "m", "u_repmax")]
    + [(name, np.float64) for name in ("step", "lookahead", "hold", "radius", "speed")]
    + [("max_pitch", np.float64), ("max_change", np.float64)]
    + [("n_look", np.int64), ("n_judge", np.int64)],
    align=True,
)
#: What a slot carries from step to step, a row of :attr:`SlotBatch.state` (updated in place):
#: ``theta`` (the random angle, rad, drawn at reset), ``b`` (the held attenuation B),
#: ``holding`` (the approach guard's flag), ``infeasible`` (infeasible velocity-synthesis steps
#: so far).
SLOT_STATE = np.dtype(
    [("theta", np.float64), ("b", np.float64), ("holding", np.bool_), ("infeasible", np.int64)],
    align=True,
)
#: What a step writes for a slot, a row of :attr:`SlotBatch.out`: ``direction`` (the
#: water-relative unit direction for the steering law), ``target`` (the point steered to, m),
#: ``stagnation`` (H judged on the predicted path; inf without rotation), ``angle`` (the
#: rotation angle B theta, rad), ``feasible`` (this step's velocity synthesis).
SLOT_OUTPUT = np.dtype(
    [("direction", np.float64, (3,)), ("target", np.float64, (3,)), ("stagnation", np.float64)]
    + [("angle", np.float64), ("feasible", np.bool_)],
    align=True,
)


# ----------------------------------------------------------------------------------------------
# The compiled step
# ----------------------------------------------------------------------------------------------


@jit
def slot_field(s: Row, obstacles: FieldObstacles, i: int) -> Field:
    """The :class:`~.field.Field` of slot ``i`` (:data:`SLOT` row ``s``): its own rows of the
    padded ``obstacles``."""
    ns, nb, ng = s["counts"][0], s["counts"][1], s["counts"][2]
    o = obstacles
    obs = FieldObstacles(o.spheres[i, :ns], o.box_centers[i, :nb], o.box_rotations[i, :nb],
                         o.box_halves[i, :nb], o.groups[i, :ng])  # fmt: skip
    gains = Gains(s["model"], s["l1"], s["l2"], s["a"], s["use_m"], s["u_repmax"])
    return Field(s["goal"], obs, gains)


@jit
def slot_target(
    x: FloatArray, field: Field, s: Row, st: Row, paths: FloatArray
) -> tuple[float, float, float, float, float]:
    """A slot's predicted path (in ``paths[0]``) and the point steered to on it; with the
    rotation, H judged on the path updates the held B (eq. 13) and B theta rotates the path
    (eq. 12; in ``paths[1]``).

    :param s: the slot (:data:`SLOT`); ``st``: its state (:data:`SLOT_STATE`), updated.
    :return: ``(target (3), H or inf, angle B theta)``.
    """
    step, n_look, n_judge = s["step"], s["n_look"], s["n_judge"]
    path = paths[0]
    path[0, 0], path[0, 1], path[0, 2] = x[0], x[1], x[2]
    if s["rotation"]:
        n, _, h = predict_path(path, max(n_look, n_judge), step, n_judge, field, 1.0, 0.0)
        att = 0.0 if math.isinf(h) else attenuation(h, s["m"])
        st["b"] = max(att, st["b"] * s["hold"])
    else:
        n, _, h = predict_path(path, n_look, step, 0, field, 1.0, 0.0)
    angle = st["b"] * st["theta"]
    if angle != 0.0 and abs(angle) > 1e-9:
        path = paths[1]
        path[0, 0], path[0, 1], path[0, 2] = x[0], x[1], x[2]
        n, _, _ = predict_path(path, n_look, step, 0, field, math.cos(angle), math.sin(angle))
    tx, ty, tz = path_point(path, n, s["lookahead"])
    return tx, ty, tz, h, angle


@jit
def slot_direction(x: FloatArray, target: Vec3, s: Row, st: Row) -> Vec3:
    """A slot's unit ground direction: towards ``target``, or the approach guard's while it
    holds (the guard's flag updated in the state ``st``)."""
    tx, ty, tz = target
    hold = False
    dx, dy, dz = 0.0, 0.0, 0.0
    goal, radius = s["goal"], s["radius"]
    if not math.isnan(radius) and tx == goal[0] and ty == goal[1] and tz == goal[2]:
        hold, dx, dy, dz = approach_guard(x, goal, radius, s["max_pitch"], st["holding"])
    st["holding"] = hold
    if not hold:
        dx, dy, dz = tx - x[0], ty - x[1], tz - x[2]
        norm = math.sqrt(dx * dx + dy * dy + dz * dz)
        if norm == 0.0:  # no force anywhere (an empty field): keep the present heading
            ct = math.cos(x[3])
            dx, dy, dz, norm = math.cos(x[4]) * ct, math.sin(x[4]) * ct, -math.sin(x[3]), 1.0
        dx, dy, dz = dx / norm, dy / norm, dz / norm
    return dx, dy, dz


@jit
def plan_slots(
    active: BoolArray,
    states: FloatArray,
    currents: FloatArray,
    slots: Records,
    state: Records,
    out: Records,
    obstacles: FieldObstacles,
    paths: FloatArray,
) -> None:
    """One step of N potential-field planners, up to the direction handed to the steering law:
    for each active slot the predicted path (Table 1) and its target (:func:`slot_target`),
    the direction to it (:func:`slot_direction`) and velocity synthesis (eq. 6-7).

    :param active: (N,) the slots to step; the others are skipped (nothing of theirs is read or
        written).
    :param states: (N, 5) true states.
    :param currents: (N, 3) currents at the vehicles, m/s.
    :param slots: (N,) :data:`SLOT`; ``state``: (N,) :data:`SLOT_STATE`, updated; ``out``:
        (N,) :data:`SLOT_OUTPUT`, written.
    :param obstacles: each slot's obstacles, padded to the largest slot (a leading axis N).
    :param paths: (N, 2, L, 3) scratch for the predicted paths, ``L >= max(n_look, n_judge) + 1``.
    """
    for i in range(states.shape[0]):
        if not active[i]:
            continue
        x, s, st, o = states[i], slots[i], state[i], out[i]
        field = slot_field(s, obstacles, i)
        tx, ty, tz, h, angle = slot_target(x, field, s, st, paths[i])
        dx, dy, dz = slot_direction(x, (tx, ty, tz), s, st)
        ok = True
        if s["synthesis"]:
            c = currents[i]
            dx, dy, dz, ok = synthesize(dx, dy, dz, c[0], c[1], c[2], s["speed"])
            if not ok:
                st["infeasible"] += 1
        # element by element (measured faster than a tuple assigned to a view of the field)
        o["direction"][0], o["direction"][1], o["direction"][2] = dx, dy, dz
        o["target"][0], o["target"][1], o["target"][2] = tx, ty, tz
        o["stagnation"], o["angle"], o["feasible"] = h, angle, ok


# ----------------------------------------------------------------------------------------------
# The batch
# ----------------------------------------------------------------------------------------------


def slot_row(switches: tuple[str, bool, bool, bool], task: TaskSettings) -> np.void:
    """The :data:`SLOT` row of a planner's ``switches`` (model, M(X), F(X), velocity synthesis)
    on a task (its goal and counts left 0: the episode's)."""
    model, use_m, rotation, synthesis = switches
    p = task.params
    radius = math.nan if task.radius is None else task.radius
    values = {**task._asdict(), "goal": (0.0, 0.0, 0.0), "counts": (0, 0, 0), "radius": radius,
              "model": MODELS.index(model), "use_m": use_m, "rotation": rotation,
              "synthesis": synthesis, "l1": p.l1, "l2": p.l2, "a": p.a, "m": p.m,
              "u_repmax": p.u_repmax}  # fmt: skip
    return np.array(tuple(values[name] for name in SLOT.names), dtype=SLOT)[()]


class SlotStart(NamedTuple):
    """What a slot's episode starts from (:meth:`SlotBatch.begin`)."""

    row: np.void
    """The planner's :func:`slot_row` on the task."""
    goal: FloatArray
    """(3,) the episode's goal, m."""
    obstacles: FieldObstacles
    """The obstacles the slot starts with (the map; none in sonar mode)."""
    theta: float
    """The random angle theta, rad."""


class SlotBatch:
    """The per-slot records of N potential-field planners (:func:`plan_slots`'s arguments).

    A slot starts from its planner's reset (:meth:`begin`); :meth:`copy_slot` copies one
    slot into another (of this batch or another), which is how N planners' slots are gathered
    into one batch and handed back.
    """

    def __init__(self, n: int) -> None:
        self.n = n
        #: (N,) :data:`SLOT`.
        self.slots = np.zeros(n, dtype=SLOT)
        #: (N,) :data:`SLOT_STATE`.
        self.state = np.zeros(n, dtype=SLOT_STATE)
        #: (N,) :data:`SLOT_OUTPUT`.
        self.out = np.zeros(n, dtype=SLOT_OUTPUT)
        #: Each slot's obstacles, padded to the largest slot (``slots["counts"]``: its own).
        self.obstacles = FieldObstacles(np.zeros((n, 0, SPHERE_COLUMNS)), np.zeros((n, 0, 3)),
                                        np.zeros((n, 0, 3, 3)), np.zeros((n, 0, 3)),
                                        np.zeros((n, 0, GROUP_COLUMNS)))  # fmt: skip
        #: (N, 2, L, 3) scratch: each slot's predicted path and its rotated path.
        self.paths = np.zeros((n, 2, 1, 3))
        #: Whether the slot has stepped since it began (``last`` is then its last step's).
        self.stepped = np.zeros(n, dtype=bool)

    def begin(self, i: int, start: SlotStart) -> None:
        """Start slot ``i``'s episode from ``start``: B, the guard's flag and the infeasible
        count cleared."""
        self.slots[i] = start.row
        self.slots[i]["goal"] = start.goal
        self.set_obstacles(i, start.obstacles)
        self.state[i] = start.theta, 0.0, False, 0
        self._path_room(max(start.row["n_look"], start.row["n_judge"]) + 1)
        self.stepped[i] = False

    def set_obstacles(self, i: int, obstacles: FieldObstacles) -> None:
        """Slot ``i``'s obstacles (the map at :meth:`begin`; in sonar mode each step's scan)."""
        counts = (len(obstacles.spheres), len(obstacles.box_centers), len(obstacles.groups))
        self._obstacle_room(counts)
        for padded, own in zip(self.obstacles, obstacles, strict=True):
            padded[i, : len(own)] = own
        self.slots[i]["counts"] = counts

    def obstacles_of(self, i: int) -> FieldObstacles:
        """Slot ``i``'s own rows of the padded obstacles (views)."""
        rows = _row_counts(tuple(int(k) for k in self.slots[i]["counts"]))
        return FieldObstacles(*(a[i, :k] for a, k in zip(self.obstacles, rows, strict=True)))

    def copy_slot(self, i: int, source: SlotBatch, j: int) -> None:
        """Make slot ``i`` what slot ``j`` of ``source`` is (``last`` included)."""
        self.slots[i], self.state[i], self.out[i] = source.slots[j], source.state[j], source.out[j]
        self.set_obstacles(i, source.obstacles_of(j))
        self._path_room(max(self.slots[i]["n_look"], self.slots[i]["n_judge"]) + 1)
        self.stepped[i] = source.stepped[j]

    def actions(
        self, states: FloatArray, currents: FloatArray, active: BoolArray
    ) -> NDArray[np.float32]:
        """One step of the active slots (:func:`plan_slots`), then one
        :func:`~auvbench.baselines.steering.steering_action` over their rows (elementwise, so
        row i is what row i alone gives).

        :return: (N, 2) actions, zeros for the inactive slots.
        """
        plan_slots(active, np.ascontiguousarray(states, dtype=float),
                   np.ascontiguousarray(currents, dtype=float), self.slots, self.state, self.out,
                   self.obstacles, self.paths)  # fmt: skip
        self.stepped |= active
        rows = slice(None) if active.all() else active
        actions = np.zeros((self.n, 2), dtype=np.float32)
        s = self.slots[rows]
        actions[rows] = steering_action(
            states[rows], self.out["direction"][rows], s["max_change"], s["max_pitch"]
        )
        return actions

    def last(self, i: int) -> dict[str, Any]:
        """What slot ``i`` did at its last step (``{}`` before its first)."""
        if not self.stepped[i]:
            return {}
        state, out = self.state[i], self.out[i]
        return {
            "vs_feasible": bool(out["feasible"]),
            "vs_infeasible_steps": int(state["infeasible"]),
            "attenuation": float(state["b"]),
            "stagnation": float(out["stagnation"]),
            "rotation": float(out["angle"]),
            "target": tuple(float(v) for v in out["target"]),
            "holding": bool(state["holding"]),
        }

    def _obstacle_room(self, counts: tuple[int, int, int]) -> None:
        """Grow the padded obstacle arrays to at least ``counts`` rows (zeros added)."""
        padded = self.obstacles
        grown = [_room(a, k) for a, k in zip(padded, _row_counts(counts), strict=True)]
        if any(a is not b for a, b in zip(grown, padded, strict=True)):
            self.obstacles = FieldObstacles(*grown)

    def _path_room(self, length: int) -> None:
        if self.paths.shape[2] < length:
            grown = np.zeros((self.n, 2, length, 3))
            grown[:, :, : self.paths.shape[2]] = self.paths
            self.paths = grown


def _row_counts(counts: tuple[int, int, int]) -> tuple[int, int, int, int, int]:
    """The rows of each :class:`~.field.FieldObstacles` array for ``(spheres, boxes, groups)``."""
    ns, nb, ng = counts
    return ns, nb, nb, nb, ng


def _room(a: np.ndarray, rows: int) -> np.ndarray:
    """``a`` (N, M, ...) with at least ``rows`` rows per slot (grown with zeros, kept as is)."""
    if a.shape[1] >= rows:
        return a
    out = np.zeros((a.shape[0], rows, *a.shape[2:]), dtype=a.dtype)
    out[:, : a.shape[1]] = a
    return out
