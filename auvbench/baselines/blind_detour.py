"""The blind detour: an obstacle-blind goal-seeker that first steers round one fixed waypoint.

A probe, not a method. The goal-seeker (:mod:`.goal_seeker`) measures whether a scene can be
solved without perception by the straight line; the blind detour measures whether it can be
solved by one fixed route shape chosen without looking at the scene: a waypoint beside the
start-goal line's midpoint,

    W = S + (G - S) / 2 + offset (cos(angle) e1 + sin(angle) e2),

with u the unit vector from start S to goal G, e1 = unit(u x z) (z = (0, 0, 1); u x x where u
is vertical) and e2 = u x e1, so W lies ``offset`` m from the midpoint, perpendicular to the
route, at ``angle`` round it. The vehicle steers at W exactly as the goal-seeker steers at the
goal (velocity synthesis and all) until its progress along u passes W's or it comes within
:data:`WAYPOINT_RADIUS` of W, then at the goal for good. ``offset = 0`` is the goal-seeker, bit
for bit (no waypoint phase at all). Which ``(offset, angle)`` a suite cell plays is chosen on
its train scenes (:mod:`auvbench.experiments.suites.blind`), never on the test scenes.
"""

from __future__ import annotations

import math

import numpy as np

from auvbench.baselines.goal_seeker import GoalSeeker
from auvbench.envs.tasks import Scene, Task

#: Distance to the waypoint within which the vehicle turns for the goal, m.
WAYPOINT_RADIUS = 1.0


def detour_waypoint(
    start: np.ndarray, goal: np.ndarray, offset: float, angle: float
) -> np.ndarray | None:
    """The waypoint W of the module docstring, or ``None`` where there is none to steer at
    (``offset`` 0, or start and goal at one point)."""
    s, g = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
    line = g - s
    length = float(np.linalg.norm(line))
    if offset == 0.0 or length == 0.0:
        return None
    u = line / length
    e1 = np.cross(u, (0.0, 0.0, 1.0))
    if float(np.linalg.norm(e1)) < 1e-9:  # a vertical route: any horizontal e1 will do
        e1 = np.cross(u, (1.0, 0.0, 0.0))
    e1 = e1 / float(np.linalg.norm(e1))
    e2 = np.cross(u, e1)
    return s + 0.5 * line + offset * (math.cos(angle) * e1 + math.sin(angle) * e2)


def _number(name: str, value: float) -> float:
    """``value`` as a finite float, or ``ValueError`` naming ``BlindDetour.<name>``."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ValueError(f"BlindDetour.{name}: must be a number, got {value!r}")
    if not math.isfinite(float(value)):
        raise ValueError(f"BlindDetour.{name}: must be finite, got {value!r}")
    return float(value)


class BlindDetour(GoalSeeker):
    """Steer at one fixed waypoint beside the route, then at the goal, obstacles ignored
    (``make_planner("blind-detour", offset=..., angle=...)``; module docstring).

    :param offset: the waypoint's distance from the route's midpoint, m (>= 0; 0: the
        goal-seeker).
    :param angle: its angle round the route, rad (0: along e1, horizontal).
    :param velocity_synthesis: as the goal-seeker's.
    :raises ValueError: an offset that is not a finite number >= 0, or an angle that is not a
        finite number (names the field).
    """

    name = "blind-detour"

    def __init__(
        self, offset: float = 0.0, angle: float = 0.0, velocity_synthesis: bool = True
    ) -> None:
        super().__init__(velocity_synthesis=velocity_synthesis)
        self.offset = _number("offset", offset)
        if self.offset < 0.0:
            raise ValueError(f"BlindDetour.offset: must be >= 0 m, got {offset!r}")
        self.angle = _number("angle", angle)

    def reset(self, task: Task, seed: int | None = None, scene: Scene | None = None) -> None:
        """Read start and goal of ``scene`` (or of the task's paper-exact form) and place the
        waypoint."""
        super().reset(task, seed, scene)
        self._start = np.asarray(task.start if scene is None else scene.start, dtype=float)
        self._waypoint = detour_waypoint(self._start, self._goal, self.offset, self.angle)
        if self._waypoint is not None:
            line = self._goal - self._start
            self._along = line / float(np.linalg.norm(line))
            self._passed = float(np.dot(self._waypoint - self._start, self._along))

    @property
    def waypoint(self) -> np.ndarray | None:
        """The waypoint still steered at, or ``None`` once the vehicle has turned for the goal
        (or where there is none)."""
        return self._waypoint

    def target(self, position: np.ndarray) -> np.ndarray:
        """The waypoint, until ``position`` has passed it along the route or come within
        :data:`WAYPOINT_RADIUS` of it; the goal from then on."""
        w = self._waypoint
        if w is not None and (
            float(np.dot(position - self._start, self._along)) >= self._passed
            or float(np.linalg.norm(position - w)) <= WAYPOINT_RADIUS
        ):
            self._waypoint = w = None  # never back to the waypoint
        return self._goal if w is None else w
