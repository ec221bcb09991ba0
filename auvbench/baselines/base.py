"""The one planner interface, for scripted and learned planners alike (modelled on SB3's predict).

The evaluation loop is the same for every row of every table::

    obs, info = env.reset(seed=seed)
    planner.reset(env.unwrapped.task, seed=seed, scene=env.unwrapped.scene)
    while True:
        action, _ = planner.predict(obs, deterministic=True, info=info)
        obs, reward, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break

Scripted planners read the true state from ``info`` (``info["state"]``, ``info["current"]``,
``info["sonar_ranges"]``) and the obstacles from the scene (``obstacles="map"``); learned planners
read only ``obs``. ``predict`` returns ``(action, None)`` like SB3, so an SB3 model fits too.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from auvbench.envs.tasks import Scene, Task


class Planner(ABC):
    """Base class of every planner."""

    #: Registry name (``make_planner(name)``).
    name: str = "planner"

    def reset(self, task: Task, seed: int | None = None, scene: Scene | None = None) -> None:
        """Prepare for an episode of ``task`` (``scene``: the layout the env drew at reset).

        :param task: the env's task (``env.unwrapped.task``).
        :param seed: seed of the planner's own generator (e.g. MPF's random angle).
        :param scene: the episode's scene (``env.unwrapped.scene``); scripted planners in map
            mode need it.
        """
        self.task = task
        self.scene = scene
        self.np_random = np.random.default_rng(seed)

    @abstractmethod
    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
        info: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, Any]:
        """The action for ``observation`` (and, for scripted planners, the env's ``info``).

        :return: ``(action (2,) float32, None)``.
        """
