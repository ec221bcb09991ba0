"""The potential-field planners: :class:`PotentialFieldPlanner` and its two models, :class:`APF`
(eq. 2-5) and :class:`MPF` (MPF-VS, eq. 6-16, and its ablations)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from auvbench.baselines.base import Planner
from auvbench.baselines.potential_field.field import Field, FieldObstacles, FloatArray, Gains
from auvbench.baselines.potential_field.params import (
    MODELS,
    PERCEPTION,
    FieldParams,
    TaskSettings,
    resolve_params,
    sonar_influence,
)
from auvbench.baselines.potential_field.slots import SlotBatch, SlotStart, slot_row
from auvbench.envs.kinematics import body_to_earth
from auvbench.envs.tasks import Scene, Task
from auvbench.envs.truth import Truth, VehicleTruth

_ONE = np.ones(1, dtype=bool)


class PotentialFieldPlanner(Planner):
    """A potential-field planner acting through the env's action interface.

    :param model: ``"apf"`` (eq. 2-5) or ``"mpf"`` (eq. 8-16).
    :param obstacles: ``"map"`` (true obstacle descriptors from the scene) or ``"sonar"`` (the
        current step's sonar hit points, each a point obstacle).
    :param rotation: MPF only: rotate the attraction by F(X) (eq. 12-14).
    :param distance_factor: MPF only: multiply the attraction by M(X) (eq. 15-16).
    :param velocity_synthesis: turn the desired ground direction into a water heading with
        eq. (6)-(7); without it the vehicle heads along the desired direction and drifts.
    :param paper_b: MPF with rotation only: the paper's memoryless ``B(X) = exp(-H(X)^m)`` as
        printed (eq. 13, H the force magnitude at X alone; no look-ahead, no hold), instead of
        the discrete-time B (judged on the predicted path and held; package docstring).
    :param approach_guard: with a turn-rate limit, hold the heading while the goal lies inside
        the turning circle (:func:`~.path.approach_guard`, not in the paper); False: steer at
        the goal regardless (the ``-no-guard`` ablation, which may orbit the goal).
    :param params: :class:`FieldParams` fields overriding the task's own values
        (``task.planner_params``, the paper's table for the paper tasks:
        :data:`~.params.PAPER_PARAMS`); an unknown name raises ``TypeError``.

    The episode's state is :attr:`own`, a :class:`~.slots.SlotBatch` of one slot, and
    :meth:`act` is :func:`~.slots.plan_slots` on it: the one planner step, which
    :meth:`predict` runs for N vehicles at once. After each :meth:`act`, :attr:`last` holds what
    the planner did: ``vs_feasible`` (this step's velocity synthesis), ``vs_infeasible_steps``
    (count so far), ``attenuation`` (the held B), ``stagnation`` (H judged on the predicted
    path; inf without rotation), ``rotation`` (the angle B theta, rad), ``target`` (the point
    steered to) and ``holding`` (the approach guard). :meth:`record` reports the episode's
    ``vs_infeasible_steps``. For N vehicles, ``slot_planner(i)`` is slot i's planner, ``last``
    included; :attr:`vectorised` ``= False`` runs the per-slot reference path of
    :meth:`Planner.predict` instead (copies calling :meth:`act`; the same actions, bit for bit).
    """

    name = "potential-field"

    def __init__(
        self,
        model: str = "mpf",
        *,
        obstacles: str = "map",
        rotation: bool = True,
        distance_factor: bool = True,
        velocity_synthesis: bool = True,
        paper_b: bool = False,
        approach_guard: bool = True,
        **params: Any,
    ) -> None:
        if model not in MODELS:
            raise ValueError(f"model must be one of {MODELS}, got {model!r}")
        if obstacles not in PERCEPTION:
            raise ValueError(f"obstacles must be one of {PERCEPTION}, got {obstacles!r}")
        resolve_params(model, None, params)  # fail early on an unknown or invalid parameter
        self.model = model
        self.obstacles = obstacles
        self.rotation = bool(rotation) and model == "mpf"
        self.distance_factor = bool(distance_factor)
        self.velocity_synthesis = bool(velocity_synthesis)
        self.paper_b = bool(paper_b) and self.rotation
        self.approach_guard = bool(approach_guard)
        self.overrides = dict(params)
        self.params: FieldParams | None = None
        #: What :meth:`reset` derived from the task (:class:`~.params.TaskSettings`).
        self.task_settings: TaskSettings | None = None
        #: What the episode's slot starts from (:meth:`reset`).
        self.start: SlotStart | None = None
        self._own: SlotBatch | None = None
        #: :meth:`predict` steps the N slots in one batch; ``False``: the per-slot reference
        #: path of :meth:`Planner.predict` (copies calling :meth:`act`), which gives the same
        #: actions bit for bit (``tests/baselines/test_planners.py``).
        self.vectorised = True
        self._fleet: Fleet | None = None
        self._settings_cache: dict[str, tuple[Task, TaskSettings]] = {}

    def __repr__(self) -> str:
        flags = []
        if self.model == "mpf":
            flags += [f"rotation={self.rotation}", f"distance_factor={self.distance_factor}"]
            if self.paper_b:
                flags.append("paper_b=True")
        flags += [f"velocity_synthesis={self.velocity_synthesis}", f"obstacles={self.obstacles!r}"]
        if not self.approach_guard:
            flags.append("approach_guard=False")
        extra = "".join(f", {k}={v!r}" for k, v in self.overrides.items())
        return f"{type(self).__name__}({self.model!r}, {', '.join(flags)}{extra})"

    def reset(self, task: Task, seed: int | None = None, scene: Scene | None = None) -> None:
        """Resolve the parameters for ``task``, read the scene, draw theta from the planner's
        generator and clear the held attenuation.

        :param task: the env's task.
        :param seed: seed of the planner's generator (theta).
        :param scene: the episode's scene (needed for the goal, and for the obstacles in map
            mode); ``None`` uses the task's own start/goal and obstacles (its paper-exact form).
        """
        super().reset(task, seed, scene)
        s = self.task_settings = self._task_settings(task)
        p = self.params = s.params
        obstacles = task.obstacles if scene is None else scene.obstacles
        self._goal = np.asarray(task.goal if scene is None else scene.goal, dtype=float)
        self.map_obstacles = FieldObstacles.from_obstacles(obstacles, p.d_o, p.R)
        self._sonar_d_o = p.d_o if p.d_o is not None else sonar_influence(obstacles)
        sign = 1.0 if self.np_random.random() < 0.5 else -1.0
        theta = sign * float(self.np_random.uniform(p.theta_min, p.theta_max))
        seen = self.map_obstacles if self.obstacles == "map" else self.sonar_obstacles(None, None)
        self.start = SlotStart(self._slot_row(task), self._goal, seen, theta)
        self._own = None

    def _task_settings(self, task: Task) -> TaskSettings:
        """What :meth:`reset` derives from the task alone, kept for the task last seen (shared
        by the slot copies: an episode start costs only its scene and theta)."""
        return self._derived(task)[0]

    def _slot_row(self, task: Task) -> np.void:
        """The :func:`~.slots.slot_row` of the planner on ``task`` (kept as the settings)."""
        return self._derived(task)[1]

    def _derived(self, task: Task) -> tuple[TaskSettings, np.void]:
        cached = self._settings_cache.get("task")
        if cached is not None and cached[0] is task:
            return cached[1], cached[2]
        settings = TaskSettings.derive(self.model, task, self.overrides, self.paper_b)
        switches = (self.model, self.distance_factor, self.rotation, self.velocity_synthesis)
        row = slot_row(switches, settings)
        if not self.approach_guard:
            row["radius"] = math.nan  # the slot's "no guard" (slot_direction)
        self._settings_cache["task"] = (task, settings, row)
        return settings, row

    @property
    def field(self) -> Field:
        """The episode's field in map mode: the goal, the scene's obstacles, the gains."""
        if self.params is None:
            raise ValueError("call reset(task, seed, scene) first")
        gains = Gains.of(self.model, self.params, self.distance_factor)
        return Field(self._goal, self.map_obstacles, gains)

    @property
    def own(self) -> SlotBatch:
        """The episode's state: a :class:`~.slots.SlotBatch` of one slot, made from
        :attr:`start` at the first need (a slot of a vectorised :meth:`predict` needs it only
        when it is handed out).

        :raises ValueError: :meth:`reset` was not called.
        """
        if self._own is None:
            if self.start is None:
                raise ValueError("call reset(task, seed, scene) first")
            self._own = SlotBatch(1)
            self._own.begin(0, self.start)
        return self._own

    @property
    def theta(self) -> float:
        """The random angle theta of the episode, rad (0 before :meth:`reset`)."""
        if self._own is None:
            return 0.0 if self.start is None else self.start.theta
        return float(self._own.state[0]["theta"])

    @theta.setter
    def theta(self, value: float) -> None:
        self.own.state[0]["theta"] = value

    @property
    def attenuation(self) -> float:
        """The held attenuation B (0 before the episode's first step)."""
        return 0.0 if self._own is None else float(self._own.state[0]["b"])

    @attenuation.setter
    def attenuation(self, value: float) -> None:
        self.own.state[0]["b"] = value

    @property
    def last(self) -> dict[str, Any]:
        """What the last :meth:`act` did (``{}`` before the episode's first)."""
        return {} if self._own is None else self._own.last(0)

    def record(self) -> dict[str, Any]:
        """``{"vs_infeasible_steps": steps of this episode where velocity synthesis was
        infeasible}``."""
        infeasible = 0 if self._own is None else int(self._own.state[0]["infeasible"])
        return {"vs_infeasible_steps": infeasible}

    def sonar_obstacles(
        self, state: FloatArray | None, ranges: FloatArray | None
    ) -> FieldObstacles:
        """Sonar mode: the obstacles of the exact scan ``ranges`` taken from ``state``, its hit
        points (``None``: none)."""
        points = np.zeros((0, 3))
        if state is not None and ranges is not None:
            rotation = body_to_earth(state[3:4], state[4:5])[0]
            points = self.task.sonar.hit_points(state[:3], rotation, ranges)
        return FieldObstacles.from_points(points, self._sonar_d_o)

    def act(self, observation: dict[str, np.ndarray], truth: VehicleTruth) -> np.ndarray:
        """The action for the present step, from the true state (``truth.state``,
        ``truth.current``, and ``truth.measured_ranges`` in sonar mode): one step of
        :func:`~.slots.plan_slots` on :attr:`own`.

        :raises ValueError: :meth:`reset` was not called.
        """
        own = self.own
        if self.obstacles == "sonar":
            own.set_obstacles(0, self.sonar_obstacles(truth.state, truth.measured_ranges))
        state = np.asarray(truth.state, dtype=float).reshape(1, 5)
        current = np.asarray(truth.current, dtype=float).reshape(1, 3)
        return own.actions(state, current, _ONE)[0]

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
        truth: Truth | None = None,
    ) -> tuple[np.ndarray, Any]:
        """The actions of N vehicles, :meth:`Planner.predict` in one batch: the slots' planners
        are gathered into one :class:`~.slots.SlotBatch` (:class:`Fleet`) and stepped by one
        :meth:`~.slots.SlotBatch.actions`, the step :meth:`act` takes for one. Slots whose
        episode starts (``episode_start``, or a slot's first call) are reset from
        ``truth.scenes[i]`` and ``truth.seeds[i]`` as :meth:`Planner.predict` resets its copies,
        so every slot acts, bit for bit, as a single planner would. In sonar mode the hit points
        are taken per slot. Slots that ``truth.active`` marks inactive are skipped, as
        :meth:`Planner.predict` skips them.

        Arguments, return value and errors as :meth:`Planner.predict`.
        """
        if not self.vectorised:
            self._fleet = None  # the per-slot copies of Planner.predict hold the state
        if truth is None or not self.vectorised:  # (no truth: Planner.predict raises)
            return super().predict(observation, state, episode_start, deterministic, truth)
        n, batched = self._batch_shape(observation, truth)
        fleet = self._fleet
        if fleet is None or fleet.n != n:
            fleet = self._fleet = Fleet(n)
        fleet.take_back()
        starts = ~fleet.started
        if episode_start is not None:
            starts |= np.asarray(episode_start, dtype=bool).reshape(n)
        active = np.ones(n, dtype=bool) if truth.active is None else truth.active.reshape(n)
        for i in np.flatnonzero(starts & ~active).tolist():
            fleet.defer(i)
        starts &= active
        for i in np.flatnonzero(starts).tolist():
            planner = self._spawn()
            seed = int(truth.seeds[i])
            planner.reset(truth.task, seed=seed if seed >= 0 else None, scene=truth.scenes[i])
            fleet.start(i, planner)
        if self.obstacles == "sonar":
            fleet.scan(truth, active)
        actions = fleet.batch.actions(truth.state, truth.current, active)
        return (actions if batched else actions[0]), None

    def slot_planner(self, slot: int = 0) -> Planner | None:
        """The single-vehicle planner of ``slot``, with the slot's present state (``theta``,
        the held B, ``last``, ...); changes made to it are taken back at the next
        :meth:`predict`. ``None`` before the slot's first call."""
        if self._fleet is None:
            return super().slot_planner(slot)
        return self._fleet.planner(slot) if slot < self._fleet.n else None

    def _spawn(self) -> PotentialFieldPlanner:
        clone = super()._spawn()
        assert isinstance(clone, PotentialFieldPlanner)
        clone._fleet = None
        return clone


class Fleet:
    """The single-vehicle planners of N slots and the one :class:`~.slots.SlotBatch` that steps
    them.

    A slot starts from its planner, just reset as :meth:`Planner.predict` resets its copies
    (:meth:`start`, from its :class:`~.slots.SlotStart`), and from then on its state lives in
    the batch. :meth:`planner` copies it back into that planner (``slot_planner(i)``, with
    ``last``); what a caller changes there, or an ``act`` on it, is taken back before the next
    step (:meth:`take_back`).
    """

    def __init__(self, n: int) -> None:
        self.n = n
        self.batch = SlotBatch(n)
        self.planners: list[PotentialFieldPlanner | None] = [None] * n
        self.started = np.zeros(n, dtype=bool)
        self.lent: set[int] = set()  # slots whose planner was handed out by planner()

    def start(self, i: int, planner: PotentialFieldPlanner) -> None:
        """Start slot ``i`` from ``planner``, just reset."""
        assert planner.start is not None
        self.batch.begin(i, planner.start)
        self.planners[i] = planner
        self.started[i] = True
        self.lent.discard(i)

    def defer(self, i: int) -> None:
        """Slot ``i``'s episode started while it was inactive: it has no planner until its next
        active step starts it."""
        self.planners[i] = None
        self.started[i] = self.batch.stepped[i] = False
        self.lent.discard(i)

    def scan(self, truth: Truth, active: NDArray[np.bool_]) -> None:
        """Sonar mode: each active slot's obstacles are the hit points of its present exact scan
        (per slot, through :meth:`PotentialFieldPlanner.sonar_obstacles`)."""
        for i in np.flatnonzero(active).tolist():
            planner = self.planners[i]
            assert planner is not None
            seen = planner.sonar_obstacles(truth.state[i], truth.measured_ranges[i])
            self.batch.set_obstacles(i, seen)

    def planner(self, i: int) -> PotentialFieldPlanner | None:
        """Slot ``i``'s planner with the slot's present state copied back (``None`` before its
        first step)."""
        planner = self.planners[i]
        if planner is None or i in self.lent:  # lent since the last step: it holds the state
            return planner
        planner.own.copy_slot(0, self.batch, i)
        self.lent.add(i)
        return planner

    def take_back(self) -> None:
        """Copy back the state of the planners :meth:`planner` handed out (a caller may have
        changed it, or stepped it with ``act``)."""
        for i in self.lent:
            planner = self.planners[i]
            assert planner is not None
            self.batch.copy_slot(i, planner.own, 0)
        self.lent.clear()


class APF(PotentialFieldPlanner):
    """The traditional artificial potential field, eq. (2)-(5).

    :param velocity_synthesis: with eq. (6)-(7) (the ``apf-vs`` ablation) or without (``apf``).
    :param obstacles: ``"map"`` or ``"sonar"``.
    :param params: :class:`FieldParams` overrides.
    """

    name = "apf"

    def __init__(
        self,
        *,
        velocity_synthesis: bool = False,
        obstacles: str = "map",
        approach_guard: bool = True,
        **params: Any,
    ) -> None:
        super().__init__(
            "apf",
            obstacles=obstacles,
            velocity_synthesis=velocity_synthesis,
            approach_guard=approach_guard,
            **params,
        )
        self.name = ("apf-vs" if velocity_synthesis else "apf") + ("" if approach_guard
                                                                   else "-no-guard")  # fmt: skip


class MPF(PotentialFieldPlanner):
    """The modified potential field with velocity synthesis (MPF-VS), eq. (6)-(16), and its
    ablations.

    :param rotation: rotate the attraction by F(X) (False: ``mpf-no-rotation``).
    :param distance_factor: multiply it by M(X) (False: ``mpf-no-m``).
    :param velocity_synthesis: eq. (6)-(7) (False: ``mpf-no-vs``).
    :param paper_b: the paper's memoryless B(X) as printed (``mpf-paper-b``; see
        :class:`PotentialFieldPlanner`).
    :param approach_guard: the turn-rate approach guard (False: ``...-no-guard``).
    :param obstacles: ``"map"`` or ``"sonar"``.
    :param params: :class:`FieldParams` overrides.
    """

    name = "mpf-vs"

    def __init__(
        self,
        *,
        rotation: bool = True,
        distance_factor: bool = True,
        velocity_synthesis: bool = True,
        paper_b: bool = False,
        obstacles: str = "map",
        approach_guard: bool = True,
        **params: Any,
    ) -> None:
        super().__init__(
            "mpf",
            obstacles=obstacles,
            rotation=rotation,
            distance_factor=distance_factor,
            velocity_synthesis=velocity_synthesis,
            paper_b=paper_b,
            approach_guard=approach_guard,
            **params,
        )
        off = [n for n, on in (("m", distance_factor), ("rotation", rotation)) if not on]
        if not velocity_synthesis:
            off.append("vs")
        self.name = "mpf-vs" if not off else "mpf-no-" + "-no-".join(off)
        if self.paper_b:
            self.name = "mpf-paper-b" if not off else self.name + "-paper-b"
        if not approach_guard:
            self.name += "-no-guard"
