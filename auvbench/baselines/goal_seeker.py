"""The obstacle-blind goal-seeker: straight for the goal, ignoring every obstacle.

A probe, not a method: a scene that it solves does not test perception. With velocity synthesis
(eq. 6-7, the default) its ground track is the straight start-goal line wherever the current
allows; without it the vehicle heads at the goal and drifts (what ``auvbench demo`` draws).
"""

from __future__ import annotations

import numpy as np

from auvbench.baselines.base import Planner
from auvbench.baselines.steering import steering_action
from auvbench.baselines.velocity_synthesis import synthesize
from auvbench.envs.tasks import Scene, Task
from auvbench.envs.truth import VehicleTruth


class GoalSeeker(Planner):
    """Steer straight at the goal (``make_planner("goal-seeker")``).

    :param velocity_synthesis: turn the direction to the goal into a water heading with eq.
        (6)-(7), so the ground track points at the goal; without it, head at the goal.
    """

    name = "goal-seeker"

    def __init__(self, velocity_synthesis: bool = True) -> None:
        self.velocity_synthesis = bool(velocity_synthesis)
        self._infeasible = 0

    def reset(self, task: Task, seed: int | None = None, scene: Scene | None = None) -> None:
        """Read the goal of ``scene`` (or of the task's paper-exact form)."""
        super().reset(task, seed, scene)
        self._goal = np.asarray(task.goal if scene is None else scene.goal, dtype=float)
        self._infeasible = 0
        # fixed for the episode: read once, not rebuilt (a validated Vehicle) at every step
        self._max_change = task.vehicle.max_change(task.dt)

    def target(self, position: np.ndarray) -> np.ndarray:
        """The point steered at from ``position`` (3,): the goal. A subclass may steer at
        another point (:class:`~auvbench.baselines.blind_detour.BlindDetour`'s waypoint)."""
        return self._goal

    def record(self) -> dict[str, int]:
        """``{"vs_infeasible_steps": ...}`` of the episode."""
        return {"vs_infeasible_steps": self._infeasible}

    def act(self, observation: dict[str, np.ndarray], truth: VehicleTruth) -> np.ndarray:
        """Turn towards the goal (:meth:`target`) as fast as the rate limits allow."""
        x = truth.state
        d = self.target(x[:3]) - x[:3]
        norm = float(np.linalg.norm(d))
        if norm == 0.0:  # on the goal: hold the heading
            ct = np.cos(x[3])
            d, norm = np.array([np.cos(x[4]) * ct, np.sin(x[4]) * ct, -np.sin(x[3])]), 1.0
        d = d / norm
        if self.velocity_synthesis:
            c = truth.current
            dx, dy, dz, feasible = synthesize(
                d[0], d[1], d[2], float(c[0]), float(c[1]), float(c[2]), float(self.task.speed)
            )
            self._infeasible += not feasible
            d = np.array([dx, dy, dz])
        action = steering_action(x, d, self._max_change, self.task.max_pitch)
        return action[0].astype(np.float32)
