"""The one registry of planners by name: ``make_planner(name, **params) -> Planner``.

=====================  ===========================================================
name                   planner
=====================  ===========================================================
``apf``                traditional APF, eq. (2)-(5), no velocity synthesis
``apf-vs``             APF with velocity synthesis, eq. (6)-(7)
``mpf-vs``             the paper's MPF-VS, eq. (6)-(16)
``mpf-no-m``           MPF-VS without the distance factor M(X) (rotation unreachable)
``mpf-no-rotation``    MPF-VS without the rotation F(X) (U-trap)
``mpf-no-vs``          MPF without velocity synthesis (drift)
``goal-seeker``        straight for the goal with velocity synthesis, obstacle-blind (a probe)
``reference``          the time-optimal reference (``auvbench.baselines.reference``)
``ppo``                a trained PPO agent (``auvbench.agents``; needs ``model=``)
=====================  ===========================================================

The scripted planners take ``obstacles="map" | "sonar"`` and any
:class:`~auvbench.baselines.potential_field.FieldParams` field as keyword parameters (the
paper's per-task values are the defaults); an unknown name raises ``TypeError``. ``reference``
and ``ppo`` are imported only when built, so the registry costs nothing to import.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from auvbench.baselines.base import Planner
from auvbench.baselines.potential_field import APF, MPF


def _lazy(target: str) -> Callable[..., Planner]:
    """A factory that imports ``"module:Class"`` when first called."""
    module, attr = target.split(":")

    def build(**params: Any) -> Planner:
        cls = getattr(importlib.import_module(module), attr)
        return cls(**params)  # type: ignore[no-any-return]

    build.__qualname__ = build.__name__ = f"lazy({target})"
    build.__doc__ = f"Build ``{target}`` (imported on first use)."
    return build


def _fixed(cls: type[Planner], **flags: Any) -> Callable[..., Planner]:
    """A factory of ``cls`` with ``flags`` fixed by the registry name (passing them again is a
    ``TypeError``: ``make_planner("mpf-no-m", distance_factor=True)`` is not ``mpf-no-m``)."""

    def build(**params: Any) -> Planner:
        clash = sorted(set(params) & set(flags))
        if clash:
            raise TypeError(f"{clash} are fixed by the planner's name; use another name instead")
        return cls(**flags, **params)

    build.__qualname__ = build.__name__ = f"{cls.__name__}({flags})"
    return build


#: Planner factories by registry name (SPEC section 9).
PLANNERS: dict[str, Callable[..., Planner]] = {
    "apf": _fixed(APF, velocity_synthesis=False),
    "apf-vs": _fixed(APF, velocity_synthesis=True),
    "mpf-vs": _fixed(MPF),
    "mpf-no-m": _fixed(MPF, distance_factor=False),
    "mpf-no-rotation": _fixed(MPF, rotation=False),
    "mpf-no-vs": _fixed(MPF, velocity_synthesis=False),
    "goal-seeker": _lazy("auvbench.baselines.goal_seeker:GoalSeeker"),
    "reference": _lazy("auvbench.baselines.reference:ReferencePlanner"),
    "ppo": _lazy("auvbench.agents.planner:PPOPlanner"),
}


def make_planner(name: str, **params: Any) -> Planner:
    """Build the registered planner ``name`` with ``params``.

    :param name: a key of :data:`PLANNERS`.
    :param params: the planner's keyword parameters (e.g. ``obstacles="sonar"``, ``l1=2.5``).
    :raises KeyError: unknown name (the message lists the registered ones).
    :raises TypeError: unknown or fixed parameter.
    """
    if name not in PLANNERS:
        raise KeyError(f"unknown planner {name!r}; known: {', '.join(sorted(PLANNERS))}")
    planner = PLANNERS[name](**params)
    planner.name = name
    return planner
