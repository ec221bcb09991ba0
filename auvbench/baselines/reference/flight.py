"""The reference's choice among its candidate paths: each is flown through the env's physics core.

Every candidate of stage 2 (:func:`~auvbench.baselines.reference.refine.refine_path`) is flown by
the point-mass vehicle (``max_rate=None``), whose time is the reference, and, for a task with a
turn-rate limit, also by the task's own vehicle, so that the path the reference gives the env is
one that vehicle can fly. The choice (:meth:`Flights.pick`): the fastest point-mass success that
the rate-limited vehicle also flies to the goal without collision, provided its point-mass time
is within :data:`RATE_TOLERANCE` of the fastest point-mass success; where no candidate is, the
fastest point-mass success (its rate-limited replay then reports the failure).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from auvbench.baselines.reference.common import BoolArray, FloatArray
from auvbench.baselines.reference.refine import Replay, simulate
from auvbench.envs.tasks import Scene, Task

#: The replay outcomes a result reports.
OUTCOME = ("time", "success", "collision", "min_clearance")
#: A candidate the rate-limited vehicle flies is preferred to the fastest point-mass path only
#: if its point-mass time is within this fraction of it (below every stated remaining error).
RATE_TOLERANCE = 0.01
#: The rate-limited replays stop at this multiple of the slowest point-mass time of their batch
#: (a vehicle circling a waypoint it cannot reach would otherwise fly the whole time limit).
RATE_SLACK = 1.5


@dataclass
class Flights:
    """Candidate paths and their replays through the env's physics core (:func:`fly`)."""

    paths: list[FloatArray] = field(default_factory=list)
    zermelo: list[float] = field(default_factory=list)
    """Zermelo time of each path, s."""
    point: list[Replay] = field(default_factory=list)
    """Replays by the point-mass vehicle (``max_rate=None``), one batch per round."""
    rate: list[Replay] = field(default_factory=list)
    """Replays by the task's rate-limited vehicle (empty without ``max_rate``)."""

    def add(
        self,
        task: Task,
        scene: Scene,
        paths: list[FloatArray],
        zermelo: list[float],
    ) -> None:
        """Fly ``paths`` (one batch per vehicle) and keep them."""
        self.paths += paths
        self.zermelo += zermelo
        point = simulate(task.replace(max_rate=None), scene, paths)
        self.point.append(point)
        if task.max_rate is not None:
            slowest = float(np.max(point.time))
            limit = min(task.episode_time_limit(scene), RATE_SLACK * slowest)
            self.rate.append(simulate(task, scene, paths, time_limit=limit))

    def times(self) -> FloatArray:
        """Point-mass replay time of every path, s."""
        return np.concatenate([r.time for r in self.point])

    @staticmethod
    def flown(replays: list[Replay]) -> BoolArray:
        """Which paths the vehicle of ``replays`` flew to the goal without collision."""
        return np.concatenate([r.success & ~r.collision for r in replays])

    def flyable(self) -> BoolArray:
        """Paths both vehicles fly, with a point-mass time within :data:`RATE_TOLERANCE` of the
        fastest point-mass success (every point-mass success without a rate limit)."""
        ok = self.flown(self.point)
        if not self.rate:
            return ok
        best = np.min(np.where(ok, self.times(), np.inf))
        return ok & self.flown(self.rate) & (self.times() <= best * (1.0 + RATE_TOLERANCE))

    def fastest(self, ok: BoolArray) -> int:
        """Index of the fastest point-mass replay among ``ok`` (0 when none is)."""
        return int(np.argmin(np.where(ok, self.times(), np.inf)))

    def pick(self) -> int:
        """The fastest :meth:`flyable` path, else the fastest point-mass success."""
        ok = self.flyable()
        return self.fastest(ok if ok.any() else self.flown(self.point))

    def point_time(self, i: int) -> float:
        """Path ``i``'s point-mass replay time (the reference), s; ``inf`` if it failed."""
        return float(self.times()[i]) if self.flown(self.point)[i] else math.inf

    def outcome(self, i: int, replays: list[Replay]) -> dict[str, float | bool]:
        """Time, success, collision and smallest clearance of path ``i``'s replay."""
        values = {k: np.concatenate([getattr(r, k) for r in replays])[i] for k in OUTCOME}
        return {
            k: bool(v) if k in ("success", "collision") else float(v) for k, v in values.items()
        }


def fly(task: Task, scene: Scene, paths: list[FloatArray], zermelo: list[float]) -> Flights:
    """Fly every candidate (see the module docstring); :meth:`Flights.pick` chooses.

    :param task: the task (its vehicle's ``max_rate`` decides whether to check flyability).
    :param scene: the scene.
    :param paths: the candidates of stage 2, (W_i, 3) m.
    :param zermelo: their Zermelo times, s.
    :return: the flights.
    """
    flights = Flights()
    flights.add(task, scene, paths, zermelo)
    return flights
