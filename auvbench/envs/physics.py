"""The one physics core: N vehicles stepped together, shared by the single and the vector env.

:class:`Batch` holds the state of N episodes (one scene each) and advances them with the batched
kernels: :func:`~auvbench.envs.kinematics.integrate` (eq. 1 + current), the swept collision and
goal tests (success at the task's tolerance, and the first passage within each radius of
:data:`~auvbench.envs.schema.SUCCESS_RADII`), the clearance and the sonar ray-cast.
:class:`~auvbench.envs.auv_env.AUVEnv` is a ``Batch`` of one,
:class:`~auvbench.envs.vector_env.AUVVectorEnv` a ``Batch`` of N.

The arithmetic of a step lives in small functions written once in the numpy subset that numba
compiles (:func:`~auvbench.jit.dual`): the numba backend runs them compiled, the numpy
backend runs the same source (see :mod:`auvbench.jit`). Everything is elementwise over
slots, with no reduction across them, so a slot's numbers never depend on N. The reward is
:func:`auvbench.envs.reward.step_reward`; what a step reports (``info``) is declared in
:mod:`auvbench.envs.schema`, which reads it from a ``Batch``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from auvbench.envs import schema
from auvbench.envs._validate import check_action
from auvbench.envs.current import CurrentField, PhasedField
from auvbench.envs.kinematics import _segment_point, body_to_earth, integrate
from auvbench.envs.obstacles import PackedObstacles, raycast, signed_distance, stack_packed
from auvbench.envs.reward import REWARD_TERMS, reward_weights, step_reward
from auvbench.envs.schema import SUCCESS_RADII
from auvbench.envs.tasks import Scene, Task
from auvbench.envs.truth import Truth
from auvbench.jit import dual

FloatArray = NDArray[np.float64]

#: Scale of the near-goal distance feature exp(-d / GOAL_NEAR_SCALE), m.
GOAL_NEAR_SCALE = 1.0
#: Bound of the body-frame current / speed feature.
CURRENT_OBS_BOUND = 3.0


def observation_space(task: Task) -> spaces.Dict:
    """The Dict observation space of ``task`` (see :class:`AUVEnv`)."""
    f32 = np.float32
    return spaces.Dict(
        {
            "sonar": spaces.Box(0.0, 1.0, task.sonar.shape, f32),
            "goal": spaces.Box(-1.0, 1.0, (5,), f32),
            "current": spaces.Box(-CURRENT_OBS_BOUND, CURRENT_OBS_BOUND, (3,), f32),
            "attitude": spaces.Box(-1.0, 1.0, (4,), f32),
        }
    )


def domain_diagonal(task: Task) -> float:
    """Length of the domain box's diagonal, m (the scale of the goal-distance feature)."""
    return float(np.linalg.norm(np.subtract(task.domain_high, task.domain_low)))


@dataclass
class StepResult:
    """What one batched step returns."""

    reward: FloatArray
    terminated: NDArray[np.bool_]
    truncated: NDArray[np.bool_]


#: Columns of the flat float32 observation row: sonar (n_beams), goal (5), current (3),
#: attitude (4); see :meth:`Batch.observation`.
OBS_TAIL = 12


# The arithmetic of a step, written once in the numpy subset that numba compiles (``dual``): the
# numba backend runs these compiled, the numpy backend runs the same source as numpy.


@dual
def _clip_action(action: FloatArray) -> tuple:
    """``(action clipped to [-1, 1], whether a row was out of range, whether all are finite)``."""
    finite = np.isfinite(action).all()
    over = (np.abs(action[:, 0]) > 1.0) | (np.abs(action[:, 1]) > 1.0)
    return np.minimum(np.maximum(action, -1.0), 1.0), over, finite


@dual
def _sweep(p0: FloatArray, p1: FloatArray, goal: FloatArray) -> tuple:
    """The straight segment of a step: ``(seg, length, safe length, unit direction (N, 1, 3),
    distance from p0 to the goal)``; a zero-length segment gets the direction +x."""
    seg = p1 - p0
    s0, s1, s2 = seg[:, 0], seg[:, 1], seg[:, 2]
    seg_len = np.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
    moved = seg_len > 0
    safe_len = np.where(moved, seg_len, 1.0)
    dirs = np.empty((seg.shape[0], 1, 3))
    dirs[:, 0, 0] = np.where(moved, s0 / safe_len, 1.0)
    dirs[:, 0, 1] = np.where(moved, s1 / safe_len, 0.0)
    dirs[:, 0, 2] = np.where(moved, s2 / safe_len, 0.0)
    g = goal - p0
    g0, g1, g2 = g[:, 0], g[:, 1], g[:, 2]
    return seg, seg_len, safe_len, dirs, np.sqrt(g0 * g0 + g1 * g1 + g2 * g2)


@dual
def _resolve(
    p0: FloatArray,
    seg: FloatArray,
    seg_len: FloatArray,
    safe_len: FloatArray,
    hit: FloatArray,
    goal_dist: FloatArray,
    s: FloatArray,
    tolerance: float,
    new: FloatArray,
) -> tuple:
    """Swept goal and collision tests of a step; moves ``new[:, :3]`` to where the step ends
    (the contact or closest-approach point, at the fraction of dt taken).

    :param goal_dist: distance of the goal to the segment; ``s``: segment parameter of the
        closest point (:func:`~auvbench.envs.kinematics.segment_point_distance`).
    :return: ``(success, collision, fraction of dt)``.
    """
    collision = hit <= seg_len
    success = (goal_dist <= tolerance) & np.logical_not(collision & (hit < s * seg_len))
    collision = collision & np.logical_not(success)
    frac = np.where(success, s, np.where(collision, hit / safe_len, 1.0))
    frac = np.minimum(np.maximum(frac, 0.0), 1.0)
    new[:, :3] = p0 + np.expand_dims(frac, 1) * seg
    return success, collision, frac


@dual
def _first_passage(
    goal_dist: FloatArray,
    s: FloatArray,
    hit: FloatArray,
    seg_len: FloatArray,
    time: FloatArray,
    dt: float,
    radii: FloatArray,
    passage: NDArray[np.bool_],
    passage_time: FloatArray,
) -> None:
    """Success at several goal radii, in place: row k of ``passage`` (R, N) becomes True, and
    row k of ``passage_time`` the episode time, where this step first passes within
    ``radii[k]`` of the goal before any collision.

    The test is the one of success in :func:`_resolve`, at radius ``radii[k]`` instead of the
    task's tolerance: the goal's distance to the step's segment is at most the radius, and the
    step's obstacle hit (if any) does not come before the segment's closest point to the goal
    (parameter ``s``). The time is that of the closest point, ``time + s * dt`` (``time``: the
    episode time at the start of the step), the very sum the step's ``time`` is when the step
    ends there; so at the task's tolerance the record equals ``success`` and its time
    ``time``, bit for bit. An episode terminates at the tolerance, so a radius below it is
    reached only where the terminating step's segment passes within it.
    """
    ahead = np.logical_not((hit <= seg_len) & (hit < s * seg_len))
    when = time + s * dt
    for k in range(radii.shape[0]):
        first = (goal_dist <= radii[k]) & ahead & np.logical_not(passage[k])
        passage[k] |= first
        passage_time[k] = np.where(first, when, passage_time[k])


#: Rows of :attr:`Batch._tally`, the running sums and extremes of each episode.
_TIME, _PATH_LENGTH, _CLOSEST, _MIN_CLEARANCE, _DISTANCE = range(5)


@dual
def _tally(
    pos: FloatArray,
    goal: FloatArray,
    frac: FloatArray,
    seg_len: FloatArray,
    goal_dist: FloatArray,
    clearance: FloatArray,
    dt: float,
    tally: FloatArray,
    steps: NDArray[np.int64],
) -> None:
    """Bookkeeping of a step, in place: the rows of ``tally`` (time, path length, closest
    approach, min clearance, distance to the goal at ``pos``; see ``_TIME`` ...) and ``steps``.

    :param goal_dist: distance of the goal to the step's segment (the swept closest approach).
    """
    tally[_TIME] += frac * dt
    steps += 1
    tally[_PATH_LENGTH] += frac * seg_len
    tally[_CLOSEST] = np.minimum(tally[_CLOSEST], goal_dist)
    tally[_MIN_CLEARANCE] = np.minimum(tally[_MIN_CLEARANCE], clearance)
    g = goal - pos
    g0, g1, g2 = g[:, 0], g[:, 1], g[:, 2]
    tally[_DISTANCE] = np.sqrt(g0 * g0 + g1 * g1 + g2 * g2)


@dual
def _episode_end(
    pos: FloatArray,
    success: NDArray[np.bool_],
    collision: NDArray[np.bool_],
    time: FloatArray,
    time_limit: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    flags: NDArray[np.bool_],
) -> tuple:
    """Whether each episode ends with this step: terminated (success or collision), truncated
    (time limit, or ``pos`` outside the domain box ``lo``..``hi``); the rows of ``flags``
    (success, collision, out of domain) are set in place.

    :return: ``(terminated, truncated)``.
    """
    x, y, z = pos[:, 0], pos[:, 1], pos[:, 2]
    outside = (x < lo[0]) | (x > hi[0]) | (y < lo[1]) | (y > hi[1]) | (z < lo[2]) | (z > hi[2])
    out = outside & np.logical_not(success) & np.logical_not(collision)
    timeout = time >= time_limit - 1e-9
    flags[0] |= success
    flags[1] |= collision
    flags[2] |= out
    terminated = success | collision
    return terminated, (out | timeout) & np.logical_not(terminated)


@dual
def _observe(
    state: FloatArray,
    goal: FloatArray,
    rot: FloatArray,
    current: FloatArray,
    ranges: FloatArray,
    max_range: float,
    diag: float,
    speed: float,
    bound: float,
) -> tuple:
    """The observation of every slot as one float32 row (see :meth:`Batch.observation`), but
    for the near-goal feature; also returns the goal distance it needs."""
    n = state.shape[0]
    nb = ranges.shape[1] * ranges.shape[2]
    obs = np.empty((n, nb + OBS_TAIL), dtype=np.float32)
    obs[:, :nb] = ranges.reshape(n, nb) / max_range
    g = goal - state[:, :3]
    # R^T v in the body frame, written out: component i is sum_j R[j, i] v_j
    v0 = rot[:, 0, 0] * g[:, 0] + rot[:, 1, 0] * g[:, 1] + rot[:, 2, 0] * g[:, 2]
    v1 = rot[:, 0, 1] * g[:, 0] + rot[:, 1, 1] * g[:, 1] + rot[:, 2, 1] * g[:, 2]
    v2 = rot[:, 0, 2] * g[:, 0] + rot[:, 1, 2] * g[:, 1] + rot[:, 2, 2] * g[:, 2]
    dist = np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    safe = np.where(dist > 0, dist, 1.0)
    obs[:, nb] = v0 / safe
    obs[:, nb + 1] = v1 / safe
    obs[:, nb + 2] = v2 / safe
    obs[:, nb + 3] = np.minimum(dist / diag, 1.0)
    c = current
    c0 = (rot[:, 0, 0] * c[:, 0] + rot[:, 1, 0] * c[:, 1] + rot[:, 2, 0] * c[:, 2]) / speed
    c1 = (rot[:, 0, 1] * c[:, 0] + rot[:, 1, 1] * c[:, 1] + rot[:, 2, 1] * c[:, 2]) / speed
    c2 = (rot[:, 0, 2] * c[:, 0] + rot[:, 1, 2] * c[:, 1] + rot[:, 2, 2] * c[:, 2]) / speed
    obs[:, nb + 5] = np.minimum(np.maximum(c0, -bound), bound)
    obs[:, nb + 6] = np.minimum(np.maximum(c1, -bound), bound)
    obs[:, nb + 7] = np.minimum(np.maximum(c2, -bound), bound)
    th, ps = state[:, 3], state[:, 4]
    obs[:, nb + 8] = np.sin(th)
    obs[:, nb + 9] = np.cos(th)
    obs[:, nb + 10] = np.sin(ps)
    obs[:, nb + 11] = np.cos(ps)
    return obs, dist


@dual
def _unchanged(a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray) -> bool:
    """``a == b`` and ``c == d`` everywhere."""
    return bool(np.all(a == b)) and bool(np.all(c == d))


class Batch:
    """State and dynamics of N episodes of one task (one :class:`Scene` per slot).

    Slots are independent: every array operation is elementwise over slots and the obstacle
    kernels treat each slot's scene alone, so slot i of a batch gives, bit for bit, what a batch
    of one gives for the same scene and actions (the single env is a batch of one; the vector env
    relies on this).
    """

    def __init__(self, task: Task, n: int) -> None:
        """Allocate ``n`` slots; call :meth:`reset_slots` before stepping."""
        self.task = task
        self.n = n
        self.vehicle = task.vehicle
        self.scenes: list[Scene | None] = [None] * n
        self.rngs: list[np.random.Generator | None] = [None] * n
        self.state = np.zeros((n, 5))
        self.steps = np.zeros(n, dtype=np.int64)
        self.goal = np.zeros((n, 3))
        self.time_limit = np.zeros(n)
        self.phase: FloatArray | None = None
        # the running sums and extremes of each episode, one row each (views below)
        self._tally = np.zeros((5, n))
        self.time = self._tally[_TIME]
        self.path_length = self._tally[_PATH_LENGTH]
        self.closest_approach = self._tally[_CLOSEST]
        self.min_clearance = self._tally[_MIN_CLEARANCE]
        self.distance_to_goal = self._tally[_DISTANCE]
        self.closest_approach[:] = np.inf
        self.min_clearance[:] = np.inf
        self.clipped = np.zeros(n, dtype=np.int64)
        #: each episode's reset seed, -1 where unknown (the vector env's ``episode_seed``)
        self.episode_seed = np.full(n, -1, dtype=np.int64)
        self._flags = np.zeros((3, n), dtype=bool)
        self.success, self.collision, self.out_of_domain = self._flags
        #: success at each radius of :data:`SUCCESS_RADII` this episode, (R, N), and the
        #: episode time of its first passage, s (inf before: never reached so far;
        #: :func:`_first_passage`)
        self._radii = np.asarray(SUCCESS_RADII, dtype=float)
        self.passage = np.zeros((len(SUCCESS_RADII), n), dtype=bool)
        self.passage_time = np.full((len(SUCCESS_RADII), n), np.inf)
        #: the last step's reward terms, (5, N), rows in the order of REWARD_TERMS (and as a
        #: dict of the rows)
        self.reward_rows = np.zeros((len(REWARD_TERMS), n))
        self.terms = dict(zip(REWARD_TERMS, self.reward_rows, strict=True))
        self.ranges = np.zeros((n, *task.sonar.shape))
        self.true_ranges = self.ranges
        self.rotation = np.zeros((n, 3, 3))
        self.current_here = np.zeros((n, 3))
        self._lo = np.asarray(task.domain_low, dtype=float)
        self._hi = np.asarray(task.domain_high, dtype=float)
        self._diag = domain_diagonal(task)
        self._weights = reward_weights(task.reward)
        self._sensed: tuple[FloatArray, FloatArray] | None = None
        self.packed: PackedObstacles | None = None
        self.field: CurrentField | None = None

    @classmethod
    def start(
        cls,
        task: Task,
        scenes: Sequence[Scene],
        rngs: Sequence[np.random.Generator],
        seeds: Sequence[int] | None = None,
    ) -> Batch:
        """A batch whose slot i starts ``scenes[i]`` with generator ``rngs[i]`` (``seeds``: the
        episodes' reset seeds, for :attr:`episode_seed`; default -1, unknown)."""
        batch = cls(task, len(scenes))
        batch.reset_slots(np.arange(len(scenes)), scenes, rngs)
        if seeds is not None:
            batch.episode_seed[:] = seeds
        return batch

    def reset_slots(
        self,
        slots: NDArray[np.int64],
        scenes: Sequence[Scene],
        rngs: Sequence[np.random.Generator],
    ) -> None:
        """Start new episodes in ``slots`` (the rest keep running)."""
        slots = np.asarray(slots, dtype=np.int64)
        for i, scene, rng in zip(slots, scenes, rngs, strict=True):
            self.scenes[i] = scene
            self.rngs[i] = rng
            self.state[i] = (*scene.start, scene.theta0, scene.psi0)
            self.goal[i] = scene.goal
            self.time_limit[i] = self.task.episode_time_limit(scene)
        self.time[slots] = 0.0
        self.steps[slots] = 0
        self.path_length[slots] = 0.0
        self.clipped[slots] = 0
        self._flags[:, slots] = False
        self.passage[:, slots] = False
        self.passage_time[:, slots] = np.inf
        self.reward_rows[:, slots] = 0.0
        self._refresh_world(slots)
        pos = self.state[slots, :3]
        packed = self._packed_rows(slots)
        self.min_clearance[slots] = signed_distance(packed, pos)
        self.closest_approach[slots] = np.linalg.norm(self.goal[slots] - pos, axis=1)
        self.distance_to_goal[slots] = self.closest_approach[slots]
        self._sense_rows(slots, packed)

    def _packed_rows(self, slots: NDArray[np.int64]) -> PackedObstacles:
        """The scene of ``slots`` alone (for queries on a subset of rows)."""
        if not self.packed.per_slot or np.array_equal(slots, np.arange(self.n)):
            return self.packed
        if len(slots) == 1:  # the slot's own scene (per-slot and shared forms agree bit for bit)
            return self.scenes[int(slots[0])].packed
        return stack_packed([self.scenes[i].packed for i in slots])

    def _refresh_world(self, slots: NDArray[np.int64]) -> None:
        """Pack the obstacles and the current's phases after ``slots`` got new scenes."""
        scenes = self.scenes
        first = scenes[0]
        if self.n == 1 or all(s is first for s in scenes):
            self.packed = first.packed
        elif self.packed is not None and self.packed.per_slot and len(slots) < self.n:
            self.packed = self.packed.with_slots(slots, [scenes[i].packed for i in slots])
        else:
            self.packed = stack_packed([s.packed for s in scenes])
        fresh = self.field is None or len(slots) == self.n
        if fresh:
            self.field = scenes[int(slots[0])].current
            self.phase = np.zeros(self.n) if isinstance(self.field, PhasedField) else None
        news = [scenes[i] for i in slots] if not fresh else scenes
        idx = slots if not fresh else np.arange(self.n)
        if isinstance(self.field, PhasedField):
            for s in news:
                if not self.field.same_but_phase(s.current):
                    raise ValueError("all slots of a batch need the same current up to its phase")
            self.phase[idx] = [s.current.phase for s in news]
        else:
            for s in news:
                if s.current != self.field:
                    raise ValueError("all slots of a batch need the same current field")

    def _sense(self, rows: NDArray[np.int64] | None = None) -> None:
        """Attitude rotation, current at the vehicle and the sonar scan at the present state.

        :param rows: the slots whose sonar noise is drawn (default: all); the other slots keep
            their measured ranges (a slot's generator is used once per step or reset of that
            slot, as in a single env).
        """
        # Contiguous copies: the compiled kernels then see one array layout only.
        pos = self.state[:, :3].copy()
        self.rotation = body_to_earth(self.state[:, 3].copy(), self.state[:, 4].copy())
        self.current_here = self.field.velocity(pos, self.time, self.phase)
        self._sensed = (pos, self.time.copy())
        sonar = self.task.sonar
        true_ranges = sonar.cast(self.packed, pos, self.rotation)
        if sonar.exact:
            measured = true_ranges
        elif rows is None:
            measured = sonar.measure(true_ranges, self.rngs)
        else:
            measured = self.ranges.copy()
            if len(rows):
                measured[rows] = sonar.measure(true_ranges[rows], [self.rngs[i] for i in rows])
        self.ranges, self.true_ranges = measured, true_ranges

    def _sense_rows(self, rows: NDArray[np.int64], packed: PackedObstacles) -> None:
        """:meth:`_sense` for ``rows`` only (the others did not move); ``packed``: the scene of
        those rows (:meth:`_packed_rows`)."""
        if self._sensed is None or len(rows) == self.n:
            self._sense(rows)
            return
        pos = self.state[rows, :3]
        rot = body_to_earth(self.state[rows, 3], self.state[rows, 4])
        phase = None if self.phase is None else self.phase[rows]
        # copies first: arrays handed out earlier (obs, infos) never change under the caller
        self.rotation = self.rotation.copy()
        self.current_here = self.current_here.copy()
        self.rotation[rows] = rot
        self.current_here[rows] = self.field.velocity(pos, self.time[rows], phase)
        self._sensed[0][rows] = pos
        self._sensed[1][rows] = self.time[rows]
        sonar = self.task.sonar
        true_ranges = sonar.cast(packed, pos, rot)
        measured = sonar.measure(true_ranges, [self.rngs[i] for i in rows])
        self.true_ranges = self.true_ranges.copy()
        self.true_ranges[rows] = true_ranges
        if not sonar.exact:
            self.ranges = self.ranges.copy()
            self.ranges[rows] = measured
        else:
            self.ranges = self.true_ranges

    def step(self, action: FloatArray, skip: NDArray[np.bool_] | None = None) -> StepResult:
        """Advance every slot by ``dt`` with ``action`` (N, 2).

        :param skip: slots whose step is thrown away (a vector env resets them right after):
            they are stepped with the others but draw no sonar noise from their generators.
        :raises FieldTypeError: an action that is not an array of real numbers.
        :raises ValueError: an action of another shape than (N, 2), or a non-finite one.
        """
        given = check_action("action", action, (self.n, 2))
        action, over, finite = _clip_action(given)
        if not finite:
            raise ValueError(_non_finite_message(given))
        self.clipped += over
        task, dt = self.task, self.task.dt
        p0 = self.state[:, :3].copy()
        # The current at the start of the step is the one sensed there after the last step
        # (unless the state was changed from outside since).
        sensed = self._sensed
        c0 = None
        if sensed is not None and _unchanged(sensed[0], p0, sensed[1], self.time):
            c0 = self.current_here
        new = integrate(self.state, action, self.field, self.time, dt, self.vehicle, self.phase, c0)
        p1 = new[:, :3].copy()
        seg, seg_len, safe_len, dirs, d_prev = _sweep(p0, p1, self.goal)
        reach = float(seg_len.max()) * (1.0 + 1e-9) + 1e-12
        hit = raycast(self.packed, p0, dirs, reach)[:, 0]
        # (a compiled function calls only compiled functions of its own file: numba's cache
        # does not notice edits in other files)
        goal_dist, s = _segment_point(p0, p1, self.goal)
        success, collision, frac = _resolve(
            p0, seg, seg_len, safe_len, hit, goal_dist, s, task.goal_tolerance, new
        )
        _first_passage(
            goal_dist, s, hit, seg_len, self.time, dt, self._radii, self.passage, self.passage_time
        )
        self.state = new
        pos = new[:, :3].copy()
        clearance = signed_distance(self.packed, pos)
        _tally(pos, self.goal, frac, seg_len, goal_dist, clearance, dt, self._tally, self.steps)
        terminated, truncated = _episode_end(
            pos, success, collision, self.time, self.time_limit, self._lo, self._hi, self._flags
        )
        reward = step_reward(
            self._weights, d_prev, self.distance_to_goal, clearance, success, collision, frac, dt,
            self.reward_rows,
        )  # fmt: skip
        self._sense(None if skip is None else np.flatnonzero(~skip))
        return StepResult(reward, terminated, truncated)

    def observation_rows(self) -> FloatArray:
        """The observations of all slots as one float32 array (N, n_beams + 12): sonar ranges /
        max range (row-major beams), goal (5), current (3), attitude (4)."""
        rows, dist = _observe(
            self.state, self.goal, self.rotation, self.current_here, self.ranges,
            float(self.task.sonar.max_range), self._diag, float(self.vehicle.speed),
            CURRENT_OBS_BOUND,
        )  # fmt: skip
        rows[:, -OBS_TAIL + 4] = np.exp(-dist / GOAL_NEAR_SCALE)
        return rows

    def observation(self, i: int | None = None) -> dict[str, np.ndarray]:
        """Observation of slot ``i`` (or of all slots, stacked, when ``i`` is None).

        The four arrays are views of one fresh float32 array (a new one at every call).
        """
        rows = self.observation_rows()
        return split_observation(rows if i is None else rows[i], self.task.sonar.shape)

    def truth(self, seeds: NDArray[np.int64] | None = None) -> Truth:
        """The privileged state of every slot now (copies; ``seeds``: each episode's reset
        seed, -1 if unknown; default :attr:`episode_seed`)."""
        exact = self.true_ranges.copy()
        return Truth(
            task=self.task,
            state=self.state.copy(),
            current=self.current_here.copy(),
            time=self.time.copy(),
            sonar_ranges=exact,
            measured_ranges=exact if self.ranges is self.true_ranges else self.ranges.copy(),
            scenes=tuple(self.scenes),
            seeds=np.asarray(self.episode_seed if seeds is None else seeds, dtype=np.int64).copy(),
        )

    def info(self, i: int) -> dict[str, Any]:
        """The ``info`` dict of slot ``i``, as the single env reports it (the keys of
        :data:`~auvbench.envs.schema.INFO_FIELDS`)."""
        return schema.slot_info(self, i)


def _non_finite_message(action: FloatArray) -> str:
    """The error for the non-finite rows of ``action`` (N, 2), with the values as given."""
    bad = np.flatnonzero(~np.isfinite(action).all(axis=1))
    if action.shape[0] == 1:
        return f"action must be finite, got {action[0].tolist()}"
    return f"actions must be finite; slots {bad.tolist()} got {action[bad].tolist()}"


def split_observation(rows: FloatArray, sonar_shape: tuple[int, int]) -> dict[str, np.ndarray]:
    """The Dict observation from flat rows (:meth:`Batch.observation_rows`), as views.

    :param rows: (n_beams + 12,) for one slot or (N, n_beams + 12) for N.
    :param sonar_shape: ``(n_elevation, n_azimuth)``.
    """
    nb = sonar_shape[0] * sonar_shape[1]
    lead = rows.shape[:-1]
    return {
        "sonar": rows[..., :nb].reshape(*lead, *sonar_shape),
        "goal": rows[..., nb : nb + 5],
        "current": rows[..., nb + 5 : nb + 8],
        "attitude": rows[..., nb + 8 :],
    }
