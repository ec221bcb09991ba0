"""The one planner interface, for scripted and learned planners alike: SB3's batched ``predict``.

Every episode runs through :func:`auvbench.envs.rollout.rollout`, which calls::

    actions, state = planner.predict(observation, state, episode_start, deterministic, truth=truth)

on N vehicles at once (observation and actions with a leading axis N). Scripted planners
(``uses_truth = True``) read the privileged :class:`~auvbench.envs.rollout.Truth` (true pose,
current at the vehicle, exact sonar ranges, the scene and the episode seed); learned planners read
only the observation, and any SB3 model or object with SB3's ``predict`` is a policy too.

A scripted planner is written for one vehicle: :meth:`Planner.reset` starts an episode (task,
seed, scene) and :meth:`Planner.act` returns that vehicle's action. :meth:`Planner.predict`
batches it: each slot has its own copy of the planner, started from the truth's scene and seed
where ``episode_start`` is set (or on the slot's first call), so N vehicles give, bit for bit,
what N single-vehicle episodes give. A planner may override :meth:`predict` with a vectorised
version that keeps that property.
"""

from __future__ import annotations

import copy
from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from auvbench.envs.tasks import Scene, Task
from auvbench.envs.truth import Truth, VehicleTruth


class Planner(ABC):
    """Base class of the scripted planners (and of the PPO planner, which overrides
    :meth:`predict`)."""

    #: Registry name (``make_planner(name)``).
    name: str = "planner"
    #: :func:`~auvbench.envs.rollout.rollout` passes ``truth=`` to :meth:`predict`.
    uses_truth: bool = True

    def reset(self, task: Task, seed: int | None = None, scene: Scene | None = None) -> None:
        """Prepare this (single-vehicle) planner for an episode of ``task``.

        :param task: the env's task (``env.unwrapped.task``).
        :param seed: seed of the planner's own generator (e.g. MPF's random angle).
        :param scene: the episode's scene (``env.unwrapped.scene``); scripted planners in map
            mode need it.
        """
        self.task = task
        self.scene = scene
        self.np_random = np.random.default_rng(seed)

    @abstractmethod
    def act(self, observation: dict[str, np.ndarray], truth: VehicleTruth) -> np.ndarray:
        """The action (2,) float32 of one vehicle, after :meth:`reset`.

        :param observation: the vehicle's (unbatched) Dict observation.
        :param truth: its privileged state now (``Truth.slot(i)``).
        """

    def record(self) -> dict[str, Any]:
        """What the planner did in its present episode, as JSON data (e.g.
        ``vs_infeasible_steps``); :func:`~auvbench.envs.rollout.rollout` stores it with the
        episode."""
        return {}

    # ------------------------------------------------------------------------------ batched

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
        truth: Truth | None = None,
    ) -> tuple[np.ndarray, Any]:
        """The actions of N vehicles (SB3's ``predict``, batched).

        :param observation: batched Dict observation (leading axis N), or one vehicle's.
        :param state: unused (scripted planners keep their state per slot).
        :param episode_start: (N,) bool, the slots whose episode starts now; a slot's first call
            always starts it.
        :param deterministic: unused (scripted planners draw only at an episode start).
        :param truth: the env's :meth:`truth() <auvbench.envs.vector_env.AUVVectorEnv.truth>`.
            Slots it marks inactive (:attr:`Truth.active <auvbench.envs.rollout.Truth.active>`)
            are not planned: their actions are zeros, and one whose episode starts meanwhile is
            started at its next active call.
        :return: ``(actions (N, 2) float32, None)``, or ``(action (2,), None)`` for one
            vehicle's observation.
        :raises ValueError: no ``truth``, or one of another size than the observation.
        """
        n, batched = self._batch_shape(observation, truth)
        slots: list[Planner | None] = getattr(self, "_slots", None) or []
        if len(slots) != n:
            slots = [None] * n
        self._slots = slots
        starts = np.zeros(n, dtype=bool) if episode_start is None else np.asarray(episode_start)
        actions = np.zeros((n, 2), dtype=np.float32)
        for i in range(n):
            if not truth.is_active(i):
                if bool(starts.reshape(n)[i]):
                    slots[i] = None  # started at its next active call
                continue
            vehicle = truth.slot(i)
            if slots[i] is None or bool(starts.reshape(n)[i]):
                slots[i] = self._spawn()
                seed = vehicle.seed if vehicle.seed >= 0 else None
                slots[i].reset(truth.task, seed=seed, scene=vehicle.scene)
            obs = {k: v[i] for k, v in observation.items()} if batched else observation
            actions[i] = slots[i].act(obs, vehicle)
        return (actions if batched else actions[0]), None

    def _batch_shape(
        self, observation: dict[str, np.ndarray], truth: Truth | None
    ) -> tuple[int, bool]:
        """``(N, whether the observation is batched)`` of a :meth:`predict` call.

        :raises ValueError: no ``truth``, or one of another size than the observation.
        """
        if truth is None:
            raise ValueError(
                f"{self.name} is a scripted planner and reads the true state: pass "
                "truth=env.unwrapped.truth() (or run it with auvbench.rollout)"
            )
        n = len(truth)
        batched = np.ndim(observation["sonar"]) == len(truth.task.sonar.shape) + 1
        if batched and len(observation["sonar"]) != n:
            raise ValueError(f"observation has {len(observation['sonar'])} rows, truth has {n}")
        return n, batched

    def episode_record(self, slot: int = 0) -> dict[str, Any]:
        """:meth:`record` of slot ``slot``'s present episode (``{}`` before its first step)."""
        planner = self.slot_planner(slot)
        return {} if planner is None else planner.record()

    def slot_planner(self, slot: int = 0) -> Planner | None:
        """The single-vehicle planner that :meth:`predict` runs in ``slot`` (its state, e.g.
        MPF's ``last``), or ``None`` before the slot's first call."""
        slots = getattr(self, "_slots", None) or []
        return slots[slot] if slot < len(slots) else None

    def _spawn(self) -> Planner:
        """A fresh copy for one slot: the settings are shared (a shallow copy; :meth:`reset`
        makes every per-episode attribute anew), the slots are not."""
        clone = copy.copy(self)
        clone._slots = None
        return clone
