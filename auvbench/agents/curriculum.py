"""The goal-tolerance curriculum: its rule (pure Python) and the env hook.

The rule (:class:`ToleranceCurriculum`) sees one finished training episode at a time, with the
tolerance that episode ran under, and decides when to tighten; the training envs learn of a new
tolerance through :meth:`GoalTolerance.set_goal_tolerance` (``AUVEnv.set_task``, effective from
their next reset, so an episode never changes tolerance half-way); the SB3 callback
:class:`~auvbench.agents.callbacks.CurriculumCallback` connects the two inside ``model.learn``
and logs the tolerance to TensorBoard. The state is saved in every checkpoint
(``checkpoints/<N>/curriculum.json``, :mod:`auvbench.agents.checkpoint`) so that ``--resume``
continues at the tolerance the run had reached. The evaluation env is never touched.
"""

from __future__ import annotations

from collections import deque
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from auvbench.agents.config import Curriculum
from auvbench.records import write_json_atomic

#: ``checkpoints/<N>/curriculum.json``: the curriculum state at checkpoint ``N``.
STATE_FILE = "curriculum.json"


class ToleranceCurriculum:
    """The promotion rule of a :class:`~auvbench.agents.config.Curriculum`.

    Episodes are fed in the order they finish with :meth:`record`. Only episodes run at the
    current tolerance count (an episode that started before a promotion finishes at the old
    one and is ignored). When the window holds ``window`` such episodes and their success rate
    is at least ``promote_at``, the tolerance becomes ``max(end, tolerance * factor)`` and the
    window is emptied. At ``end`` the window keeps the recent success rate for the logs, and
    nothing changes any more.

    :param spec: the curriculum settings.
    :param state: a :meth:`state` to continue from (a resumed run); ``None``: start at
        ``spec.start``.
    """

    def __init__(self, spec: Curriculum, state: dict[str, Any] | None = None) -> None:
        self.spec = spec
        self.tolerance = float(spec.start)
        self.window: deque[bool] = deque(maxlen=spec.window)
        self.episodes = 0
        #: ``(timesteps, new tolerance)`` of every promotion.
        self.promotions: list[tuple[int, float]] = []
        if state is not None:
            self._load(state)

    @property
    def finished(self) -> bool:
        """Whether the tolerance has reached ``end``."""
        return self.tolerance <= self.spec.end

    @property
    def success_rate(self) -> float:
        """Success rate of the window (``nan`` while it is empty)."""
        return float(np.mean(self.window)) if self.window else float("nan")

    def record(self, success: bool, tolerance: float, timesteps: int = 0) -> bool:
        """Count one finished training episode; return whether the tolerance was tightened.

        :param success: whether the episode reached the goal.
        :param tolerance: the goal tolerance the episode ran under, m.
        :param timesteps: the training step count now (kept in :attr:`promotions`).
        """
        self.episodes += 1
        if tolerance != self.tolerance:
            return False
        self.window.append(bool(success))
        if self.finished or len(self.window) < self.spec.window:
            return False
        if self.success_rate < self.spec.promote_at:
            return False
        self.tolerance = max(self.spec.end, self.tolerance * self.spec.factor)
        self.window.clear()
        self.promotions.append((int(timesteps), self.tolerance))
        return True

    def state(self) -> dict[str, Any]:
        """JSON-ready state (what a checkpoint stores)."""
        return {
            "curriculum": self.spec.to_dict(),
            "tolerance": self.tolerance,
            "window": [bool(x) for x in self.window],
            "episodes": self.episodes,
            "promotions": [[t, tol] for t, tol in self.promotions],
        }

    def _load(self, state: dict[str, Any]) -> None:
        if state.get("curriculum") != self.spec.to_dict():
            raise ValueError(
                f"curriculum state was saved for {state.get('curriculum')!r}, "
                f"not {self.spec.to_dict()!r}"
            )
        tolerance = float(state["tolerance"])
        if not self.spec.end <= tolerance <= self.spec.start:
            raise ValueError(f"curriculum state: tolerance {tolerance} outside [end, start]")
        self.tolerance = tolerance
        self.window.extend(bool(x) for x in state["window"])
        self.episodes = int(state["episodes"])
        self.promotions = [(int(t), float(tol)) for t, tol in state["promotions"]]


def save_state(path: Path, curriculum: ToleranceCurriculum) -> None:
    """Write ``curriculum.state()`` to ``path`` atomically."""
    write_json_atomic(path, curriculum.state(), indent=1)


class GoalTolerance(gym.Wrapper):
    """Lets the curriculum change the goal tolerance of an ``AUVEnv`` from its next reset, and
    tags every step's ``info["goal_tolerance"]`` with the tolerance of the running episode.

    :param env: an ``AUVEnv`` or a wrapper of one.
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.episode_tolerance = float(env.unwrapped.task.goal_tolerance)

    def set_goal_tolerance(self, tolerance: float) -> None:
        """Use ``tolerance`` (m) from the next reset on (``AUVEnv.set_task``)."""
        base = self.env.unwrapped
        base.set_task(base.task.replace(goal_tolerance=float(tolerance)))

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Start an episode at the tolerance set now."""
        obs, info = self.env.reset(seed=seed, options=options)
        self.episode_tolerance = float(self.env.unwrapped.task.goal_tolerance)
        info["goal_tolerance"] = self.episode_tolerance
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Step the env and tag ``info`` with the episode's tolerance."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["goal_tolerance"] = self.episode_tolerance
        return obs, reward, terminated, truncated, info
