"""Current regimes of the task families: one current field per regime, crossed with every family.

The families (:mod:`auvbench.envs.families`) place start and goal on opposite sides of the line
``y = 0`` of their area (:data:`AREA_LOW` to :data:`AREA_HIGH`), so every route crosses the jets'
axis and the middle of the double gyre. A regime is one field for all scenes of a family and
level up to its ``phase``, which each scene draws (a vector env's slots may differ in the phase
only, :class:`~auvbench.envs.current.PhasedField`).

| regime | field | peak / V | route mean / V |
|---|---|---|---|
| ``still`` | no current | 0 | 0 |
| ``paper-jet`` | the paper's jet, eq. (17)-(18) as printed: L = 1 m, U = 1 m/s | 0.67 | 0.02-0.20 |
| ``jet-0.3`` | the jet with L = 5 m, U = 0.3 V | 0.3 | 0.05-0.30 |
| ``jet-0.7`` | the jet with L = 5 m, U = 0.7 V | 0.7 | 0.15-0.65 |
| ``jet-1.1`` | the jet with L = 7.5 m, U = 1.1 V (infeasible core) | 1.1 | 0.45-1.10 |
| ``gyre`` | double gyre over the area: L = 15 m, U = 0.5 V, eps = 0.25, 20 s | 0.75 | 0.10-0.60 |
| ``tail-jet`` | straight jet along the route through the centre: L = 5 m, U = 0.5 V | 0.5 | 0-0.5 |

V is the vehicle's speed through the water, :data:`VEHICLE_SPEED` = 1.5 m/s (the task
default). "route mean" is the mean current speed along the straight start-goal line at t = 0
(:func:`route_strength`), the stated range that every generated scene meets (tested; measured
over 480 scenes of every family and level: paper-jet 0.045-0.12, jet-0.3 0.10-0.23, jet-0.7
0.24-0.54, jet-1.1 0.52-1.02, gyre 0.22-0.44); it is wide because the routes differ in length
and in how squarely they cross the band.

The jets and the gyre mostly hinder: the routes cross the jets' axis, and the reference beats its
still-water time in few scenes. ``tail-jet`` is the regime where the current helps: its jet
(:class:`~auvbench.envs.current.StraightJet`) flows along each scene's route heading
(``along_route``: the field's phase is the heading, not a draw), its axis through the centre of the
area, so a route gains by riding it downstream, the more the closer it runs to the axis (its
calibration on train scenes, the reference's time against its still-water time on the same
scenes, is in docs/paper-notes.md).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from auvbench.envs.current import (
    CurrentField,
    DoubleGyre,
    MeanderingJet,
    NoCurrent,
    PhasedField,
    StraightJet,
)

#: Vehicle speed the regimes are scaled to, m/s (``Task.speed``'s default).
VEHICLE_SPEED = 1.5
#: Lower corner of the area where the families place start, goal and obstacles, m.
AREA_LOW: tuple[float, float, float] = (0.0, -15.0, 0.0)
#: Upper corner of that area, m.
AREA_HIGH: tuple[float, float, float] = (30.0, 15.0, 20.0)
#: Length scale of the scaled jets, m: their strong band (sech^2 above one half) is ~9 m wide.
JET_LENGTH_SCALE = 5.0
#: Length scale of the strongest jet (``jet-1.1``), m: a ~13 m band, so that the optimum leaves
#: the straight line on every family (at L = 5 m the U-trap routes, which the cups already bend,
#: gained only 14% in median over the still-water straight line; docs/paper-notes.md).
STRONG_JET_LENGTH_SCALE = 7.5
#: Peak speed of the ``tail-jet`` regime's jet over :data:`VEHICLE_SPEED`.
TAIL_JET_RATIO = 0.5


@dataclass(frozen=True)
class CurrentRegime:
    """One current regime: its field (phase drawn per scene) and what it promises."""

    name: str
    """Name used in task names and tables."""
    field: CurrentField
    """The field of every scene, up to the phase."""
    route_strength: tuple[float, float]
    """Stated range of the mean current speed along the straight start-goal line divided by
    :data:`VEHICLE_SPEED`, met by every scene the families generate."""
    description: str
    """One line for tables and docs."""
    along_route: bool = False
    """The field's phase is the scene's route heading (``atan2`` of the start-goal line in the
    horizontal plane), not a draw: a :class:`~auvbench.envs.current.StraightJet` that flows
    with every route, the regimes where the current helps."""

    def scene_field(
        self,
        rng: np.random.Generator,
        start: tuple[float, ...] | None = None,
        goal: tuple[float, ...] | None = None,
    ) -> CurrentField:
        """The field of one scene: ``field`` with a phase drawn uniformly in [0, 2 pi) (a field
        without a phase is returned as is; the draw is made anyway, so that everything a scene
        draws after it is the same in every regime), or with the route's heading as its phase
        (``along_route``).

        :param rng: the scene's generator.
        :param start: the scene's start (needed by an ``along_route`` regime), m.
        :param goal: the scene's goal (likewise), m.
        :raises ValueError: an ``along_route`` regime without ``start`` and ``goal``.
        """
        phase = float(rng.uniform(0.0, 2.0 * math.pi))
        if self.along_route:
            if start is None or goal is None:
                raise ValueError(
                    f"scene_field: regime {self.name!r} needs the route's start and goal"
                )
            phase = math.atan2(goal[1] - start[1], goal[0] - start[0])
        if isinstance(self.field, PhasedField):
            return dataclasses.replace(self.field, phase=phase)
        return self.field


def _jet(ratio: float, length_scale: float = JET_LENGTH_SCALE) -> MeanderingJet:
    """The paper's jet scaled to ``L = length_scale`` and a peak speed of ``ratio`` V."""
    return MeanderingJet(length_scale=length_scale, peak_speed=ratio * VEHICLE_SPEED)


#: The regimes by name.
REGIMES: dict[str, CurrentRegime] = {
    r.name: r
    for r in (
        CurrentRegime("still", NoCurrent(), (0.0, 0.0), "still water"),
        CurrentRegime(
            "paper-jet", MeanderingJet(), (0.02, 0.20), "the paper's jet (L = 1 m, U = 1 m/s)"
        ),
        CurrentRegime("jet-0.3", _jet(0.3), (0.05, 0.30), "jet, L = 5 m, peak 0.3 V"),
        CurrentRegime("jet-0.7", _jet(0.7), (0.15, 0.65), "jet, L = 5 m, peak 0.7 V"),
        CurrentRegime(
            "jet-1.1",
            _jet(1.1, STRONG_JET_LENGTH_SCALE),
            (0.45, 1.10),
            "jet, L = 7.5 m, peak 1.1 V (infeasible core)",
        ),
        CurrentRegime(
            "gyre",
            DoubleGyre(
                x0=AREA_LOW[0],
                y0=AREA_LOW[1],
                length_scale=0.5 * (AREA_HIGH[0] - AREA_LOW[0]),
                peak_speed=0.5 * VEHICLE_SPEED,
            ),
            (0.10, 0.60),
            "double gyre over the area, U = 0.5 V",
        ),
        CurrentRegime(
            "tail-jet",
            StraightJet(
                x0=0.5 * (AREA_LOW[0] + AREA_HIGH[0]),
                y0=0.5 * (AREA_LOW[1] + AREA_HIGH[1]),
                length_scale=JET_LENGTH_SCALE,
                peak_speed=TAIL_JET_RATIO * VEHICLE_SPEED,
            ),
            (0.0, TAIL_JET_RATIO),
            "straight jet along the route, L = 5 m, peak 0.5 V (helps)",
            along_route=True,
        ),
    )
}


def regime(name: str) -> CurrentRegime:
    """The regime ``name``.

    :raises ValueError: unknown name (the message lists the known ones).
    """
    if name not in REGIMES:
        raise ValueError(f"regime: unknown current regime {name!r}; known: {sorted(REGIMES)}")
    return REGIMES[name]


def route_strength(
    field: CurrentField, start: np.ndarray, goal: np.ndarray, samples: int = 201
) -> float:
    """Mean current speed along the straight line ``start -> goal`` at t = 0, divided by
    :data:`VEHICLE_SPEED`.

    :param field: the scene's field (its own phase).
    :param start: (3,) start, m.
    :param goal: (3,) goal, m.
    :param samples: points on the line.
    """
    s = np.linspace(0.0, 1.0, samples)[:, None]
    pts = np.asarray(start, dtype=float) + s * (np.asarray(goal) - np.asarray(start))
    return float(np.linalg.norm(field.velocity(pts, 0.0), axis=1).mean() / VEHICLE_SPEED)
