"""Sensing and vehicle regimes: named overrides of a task's sonar and vehicle, as data.

Two axes of the benchmark suites (issue 12) that any task, family or level is crossed with
(the current regimes are :mod:`auvbench.envs.current_regimes`). A regime is a plain mapping of
field overrides; :func:`with_regimes` applies them to a :class:`~auvbench.envs.tasks.Task` by
``dataclasses.replace``, so a misspelt field raises and every value is checked by the field's own
validation.

Sensing (:data:`SENSING_REGIMES`, overrides of :class:`~auvbench.envs.sonar.Sonar` fields; the
measurement model is in the ``Sonar`` docstring; the default sonar has range R = 10 m):

=============  ==================================  =============================================
name           overrides                           meaning
=============  ==================================  =============================================
``exact``      none                                the paper's setting: exact ranges
``noisy``      ``noise_std=0.2``, ``dropout=0.1``  Gaussian range noise of 0.2 m (2% of R) on
                                                   every echo, 10% of the echoes lost
``degraded``   ``noise_std=0.5``, ``dropout=0.3``  0.5 m noise (5% of R), 30% of the echoes lost
``blanked``    ``blank=True``                      every beam reads R: the probe "each learned
                                                   agent with its sonar blanked" (an agent that
                                                   still succeeds does not use its sonar)
=============  ==================================  =============================================

The noise acts on the observation of every method (``obs["sonar"]``) and on the scripted
planners in sonar perception mode (``make_planner(name, obstacles="sonar")``, which read
``Truth.measured_ranges``); in map mode (``obstacles="map"``, the paper's setting) a planner
reads the true obstacle descriptors, so the sonar regime does not reach it. Map vs sonar
perception is the planner's half of the sensing axis, chosen by the planner's parameters, not
here.

Vehicle (:data:`VEHICLE_REGIMES`, overrides of the task's ``max_rate`` and ``speed``; the default
vehicle is the paper's 1.5 m/s at 1 rad/s):

=============  ====================  ===========================================
name           overrides             turning radius ``speed / max_rate``
=============  ====================  ===========================================
``paper``      none                  1.5 m (1.5 m/s, 1 rad/s)
``rate-0.5``   ``max_rate=0.5``      3 m: half the turn rate
``rate-2``     ``max_rate=2.0``      0.75 m: twice the turn rate
``speed-1``    ``speed=1.0``         1 m: slower vehicle (the current is stronger
                                     relative to it; the default time limit grows)
``speed-2``    ``speed=2.0``         2 m: faster vehicle
=============  ====================  ===========================================

The current regimes are scaled to the default 1.5 m/s, so under ``speed-1`` and ``speed-2`` a
current's peak speed relative to the vehicle is 1.5 and 0.75 times its nominal ratio.

What an agent trained in one vehicle regime sees in another: the spaces are the same (the
action is ``Box([-1, 1]^2)`` as fractions of the largest change per step, ``max_rate * dt``; the
observation bounds hold no vehicle field), so a committed agent loads and runs in every
regime. The meaning changes: the same action turns in proportion to ``max_rate`` (an agent
trained at 1 rad/s turns half as far per step at 0.5 rad/s and twice as far at 2 rad/s), the
``current`` feature (current / speed) scales with 1 / speed and the progress reward per step
with the speed (``tests/envs/test_regimes.py`` checks the action scaling and the spaces).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

from auvbench.envs.tasks import Task

#: Sensing regimes: name -> overrides of :class:`~auvbench.envs.sonar.Sonar` fields.
SENSING_REGIMES: Mapping[str, Mapping[str, Any]] = MappingProxyType(
    {
        "exact": MappingProxyType({}),
        "noisy": MappingProxyType({"noise_std": 0.2, "dropout": 0.1}),
        "degraded": MappingProxyType({"noise_std": 0.5, "dropout": 0.3}),
        "blanked": MappingProxyType({"blank": True}),
    }
)

#: Vehicle regimes: name -> overrides of the :class:`~auvbench.envs.tasks.Task` fields
#: ``max_rate`` (rad/s) and ``speed`` (m/s).
VEHICLE_REGIMES: Mapping[str, Mapping[str, Any]] = MappingProxyType(
    {
        "paper": MappingProxyType({}),
        "rate-0.5": MappingProxyType({"max_rate": 0.5}),
        "rate-2": MappingProxyType({"max_rate": 2.0}),
        "speed-1": MappingProxyType({"speed": 1.0}),
        "speed-2": MappingProxyType({"speed": 2.0}),
    }
)


def _regime(table: Mapping[str, Mapping[str, Any]], name: str, arg: str) -> Mapping[str, Any]:
    """The overrides of regime ``name`` of ``table``; ``arg`` names the argument in errors."""
    if not isinstance(name, str) or name not in table:
        raise ValueError(f"{arg}: unknown regime {name!r}; known: {', '.join(table)}")
    return table[name]


def with_regimes(task: Task, sensing: str = "exact", vehicle: str = "paper") -> Task:
    """``task`` in the given sensing and vehicle regimes (the task's own sonar layout and other
    fields kept; ``exact`` and ``paper`` together return ``task`` itself).

    :param task: any task (a paper task, a family's level, ...).
    :param sensing: a key of :data:`SENSING_REGIMES`.
    :param vehicle: a key of :data:`VEHICLE_REGIMES`.
    :raises ValueError: an unknown regime name (naming ``sensing`` or ``vehicle``), or a value
        the task's validation refuses.
    """
    sonar = _regime(SENSING_REGIMES, sensing, "sensing")
    overrides = dict(_regime(VEHICLE_REGIMES, vehicle, "vehicle"))
    if sonar:
        overrides["sonar"] = dataclasses.replace(task.sonar, **sonar)
    return task.replace(**overrides) if overrides else task
