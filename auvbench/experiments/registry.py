"""The one registry of planners, scripted and learned: ``make_planner(name, **params)``.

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
``blind-detour``       the goal-seeker round one fixed waypoint (``offset=``, ``angle=``; a probe)
``reference``          the time-optimal reference (``auvbench.baselines.reference``)
``ppo``                a trained PPO agent (``auvbench.agents``; needs ``model=``)
=====================  ===========================================================

The scripted planners take ``obstacles="map" | "sonar"`` and any
:class:`~auvbench.baselines.potential_field.FieldParams` field as keyword parameters (the
paper's per-task values are the defaults); an unknown name raises ``TypeError``. ``reference``
and ``ppo`` are imported only when built, so the registry costs little to import. The registry
lives in ``experiments``, the layer above both ``baselines`` and ``agents``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from auvbench.baselines.base import Planner
from auvbench.baselines.blind_detour import BlindDetour
from auvbench.baselines.goal_seeker import GoalSeeker
from auvbench.baselines.potential_field import APF, MPF


def _reference(**params: Any) -> Planner:
    """The time-optimal reference (its lattice code is imported on first use)."""
    from auvbench.baselines.reference import ReferencePlanner

    return ReferencePlanner(**params)


def _ppo(**params: Any) -> Any:
    """A PPO agent (torch and stable-baselines3 are imported on first use, not with the
    registry)."""
    from auvbench.agents.planner import PPOPlanner

    return PPOPlanner(**params)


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
PLANNERS: dict[str, Callable[..., Any]] = {
    "apf": _fixed(APF, velocity_synthesis=False),
    "apf-vs": _fixed(APF, velocity_synthesis=True),
    "mpf-vs": _fixed(MPF),
    "mpf-no-m": _fixed(MPF, distance_factor=False),
    "mpf-no-rotation": _fixed(MPF, rotation=False),
    "mpf-no-vs": _fixed(MPF, velocity_synthesis=False),
    "mpf-paper-b": _fixed(MPF, paper_b=True),
    "goal-seeker": GoalSeeker,
    "blind-detour": BlindDetour,
    "reference": _reference,
    "ppo": _ppo,
}


def make_planner(name: str, **params: Any) -> Any:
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
