"""The privileged state of the vehicles at the present step: what the paper's planners read.

:class:`Truth` (N vehicles, one row per slot) is built by the physics core's batch and given by
:meth:`AUVEnv.truth() <auvbench.envs.auv_env.AUVEnv.truth>` (N = 1) and
:meth:`AUVVectorEnv.truth() <auvbench.envs.vector_env.AUVVectorEnv.truth>` (N = num_envs);
:func:`~auvbench.envs.rollout.rollout` passes it to a policy whose ``uses_truth`` is set.
:class:`VehicleTruth` is one slot of it. The module sits below the envs and the episode loop, so
all of them import it at module level.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from auvbench.envs.tasks import Scene, Task

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class VehicleTruth:
    """The privileged state of one vehicle at the present step (what the paper's planners know).

    Built by :meth:`Truth.slot`; arrays are the env's own (read, don't write).
    """

    task: Task
    """The env's task (vehicle limits, sonar, dt)."""
    state: FloatArray
    """True state ``[x, y, z, theta, psi]`` (m, rad), shape (5,)."""
    current: FloatArray
    """Current velocity at the vehicle, earth frame, m/s, shape (3,)."""
    time: float
    """Episode time, s."""
    sonar_ranges: FloatArray
    """Exact sonar ranges (no noise or dropout), m, shape ``task.sonar.shape``."""
    scene: Scene
    """The episode's scene (start, goal, obstacles, current field)."""
    seed: int
    """The episode's reset seed (-1 if the env was reset without one)."""
    measured_ranges: FloatArray | None = None
    """Sonar ranges as measured (the task's noise, dropout or blanking, the observation's
    ``sonar`` times ``max_range``), m, shape ``task.sonar.shape``: what a planner that perceives
    through the sonar reads. Given as None (a truth built by hand), it is ``sonar_ranges``."""

    def __post_init__(self) -> None:
        if self.measured_ranges is None:
            object.__setattr__(self, "measured_ranges", self.sonar_ranges)


@dataclass(frozen=True)
class Truth:
    """The privileged state of N vehicles at the present step, one row per slot.

    :meth:`AUVEnv.truth() <auvbench.envs.auv_env.AUVEnv.truth>` gives N = 1,
    :meth:`AUVVectorEnv.truth() <auvbench.envs.vector_env.AUVVectorEnv.truth>` N = num_envs.
    """

    task: Task
    """The env's task."""
    state: FloatArray
    """(N, 5) true states ``[x, y, z, theta, psi]``, m and rad."""
    current: FloatArray
    """(N, 3) current at each vehicle, earth frame, m/s."""
    time: FloatArray
    """(N,) episode times, s."""
    sonar_ranges: FloatArray
    """(N, n_elevation, n_azimuth) exact sonar ranges, m."""
    scenes: tuple[Scene, ...]
    """The N episodes' scenes."""
    seeds: NDArray[np.int64]
    """(N,) the episodes' reset seeds (-1 where reset without one)."""
    measured_ranges: FloatArray
    """(N, n_elevation, n_azimuth) sonar ranges as measured (with the task's noise, dropout or
    blanking; the observation's ``sonar`` times ``max_range`` before float32 rounding), m; the
    same array as :attr:`sonar_ranges` when the sonar is exact."""
    active: NDArray[np.bool_] | None = None
    """(N,) the slots whose actions are used at this step, or None (all of them).
    :func:`rollout` marks a slot with no seed left inactive: it idles on a repeat of the first
    seed, unrecorded, and its actions are discarded. A planner may skip inactive slots: it
    returns zero actions for them, and it resets a slot whose episode started while it was
    inactive at the slot's next active step. The scripted planners do this, so the idle slots
    of a ragged batch cost no planning."""

    def __len__(self) -> int:
        return len(self.scenes)

    def is_active(self, i: int) -> bool:
        """Whether slot ``i``'s action is used at this step (:attr:`active`)."""
        return self.active is None or bool(self.active[i])

    def slot(self, i: int) -> VehicleTruth:
        """The truth of slot ``i``."""
        return VehicleTruth(
            task=self.task,
            state=self.state[i],
            current=self.current[i],
            time=float(self.time[i]),
            sonar_ranges=self.sonar_ranges[i],
            scene=self.scenes[i],
            seed=int(self.seeds[i]),
            measured_ranges=self.measured_ranges[i],
        )
