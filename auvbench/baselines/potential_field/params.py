"""The parameters of a potential-field planner: :class:`FieldParams` (the paper's names), where a
task's values come from (:func:`resolve_params`), and what a planner derives from its task
(:class:`TaskSettings`)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

from auvbench.envs.obstacles import Cuboid, Sphere, UShape
from auvbench.envs.tasks import PAPER_PLANNER_PARAMS, Task

#: Field models: the traditional APF (eq. 2-5) and the modified potential field (eq. 8-16); a
#: model's index here is its id in the kernels (:attr:`~.field.Gains.model`).
MODELS = ("apf", "mpf")
#: Perception modes.
PERCEPTION = ("map", "sonar")


@dataclass(frozen=True)
class FieldParams:
    """Parameters of a potential-field planner (the paper's names; units in each docstring)."""

    l1: float = 2.0
    """Attractive gain lambda_1."""
    l2: float = 3.0
    """Repulsive gain lambda_2."""
    d_o: float | None = 3.0
    """Influence distance d_o, m; ``None``: each obstacle's own ``influence``."""
    a: float = 0.5
    """Exponent a of the GNRON factor ``|d_XG|^a`` (MPF, eq. 8)."""
    m: float = 2.0
    """Decay rate m of ``B = exp(-H^m)`` (MPF, eq. 13)."""
    R: float = 1.0
    """Radius of the inner maximum-repulsion regime around an open obstacle's centroid, m
    (MPF, eq. 8; solid obstacles never have it: inside their radius is inside them)."""
    u_repmax: float = 30.0
    """Maximum repulsive potential U_repmax of the inner regime (MPF, eq. 8; not given in the
    paper)."""
    theta_min: float = 0.75 * math.pi
    """Smallest |theta| of the random rotation angle, rad (MPF, eq. 12)."""
    theta_max: float = math.pi
    """Largest |theta|, rad; theta is drawn uniformly in [theta_min, theta_max] with a random
    sign at reset."""
    horizon: float = 7.5
    """Length of the predicted path on which B is judged, m (MPF with rotation)."""
    escape_length: float = 4.0
    """Decay length of the held attenuation B, m of travel (MPF with rotation)."""
    lookahead: float | None = None
    """Distance along the predicted path of the steering target, m; ``None``: one step
    (``speed * dt``) in the point-mass setting, the turning radius ``speed / max_rate``
    otherwise."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if value is None and f.name in ("d_o", "lookahead"):
                continue
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"FieldParams.{f.name} must be a finite number, got {value!r}")
        for name in ("l1", "l2", "m", "horizon", "escape_length"):
            if not getattr(self, name) > 0:
                raise ValueError(f"FieldParams.{name} must be > 0, got {getattr(self, name)}")
        for name in ("a", "R", "u_repmax"):
            if getattr(self, name) < 0:
                raise ValueError(f"FieldParams.{name} must be >= 0, got {getattr(self, name)}")
        for name in ("d_o", "lookahead"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ValueError(f"FieldParams.{name} must be > 0 or None, got {value}")
        if not 0.0 <= self.theta_min <= self.theta_max <= math.pi:
            raise ValueError("FieldParams needs 0 <= theta_min <= theta_max <= pi")


#: The paper's parameters per model and task (Sec. 4; SPEC section 4 table), a view of the
#: tasks' own data (:data:`auvbench.envs.tasks.PAPER_PLANNER_PARAMS`, what ``gnron()``,
#: ``utrap()`` and ``clutter()`` carry as ``Task.planner_params``). The planner reads the task's
#: field, never a task name.
PAPER_PARAMS: dict[str, dict[str, dict[str, float]]] = {
    model: {task: dict(table[model]) for task, table in PAPER_PLANNER_PARAMS.items()}
    for model in MODELS
}
#: What a task without an entry for the model gets: the defaults, each obstacle's own d_o.
_OTHER_TASKS: dict[str, float | None] = {"d_o": None}


def resolve_params(model: str, task: Task | None, overrides: dict[str, Any]) -> FieldParams:
    """The parameters of ``model`` on ``task``: the task's ``planner_params[model]`` (the
    paper's table for the paper tasks; without an entry the :class:`FieldParams` defaults with
    each obstacle's own influence distance), then ``overrides``.

    :param model: ``"apf"`` or ``"mpf"``.
    :param task: the task (``None``: check ``overrides`` alone).
    :param overrides: the planner's keyword parameters.
    :raises TypeError: an unknown parameter name, in ``overrides`` or in the task's entry (named
        ``<task>.planner_params['<model>']``).
    :raises ValueError: a value outside its bounds (the task's entry named likewise).
    """
    known = {f.name for f in dataclasses.fields(FieldParams)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise TypeError(f"unknown planner parameter(s) {unknown}; valid: {sorted(known)}")
    if task is None or model not in task.planner_params:
        return FieldParams(**{**_OTHER_TASKS, **overrides})
    base = dict(task.planner_params[model])
    where = f"{task.name}.planner_params[{model!r}]"
    unknown = sorted(set(base) - known)
    if unknown:
        raise TypeError(f"{where}: unknown planner parameter(s) {unknown}; valid: {sorted(known)}")
    try:
        FieldParams(**base)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    return FieldParams(**{**base, **overrides})


def sonar_influence(obstacles: tuple[Sphere | Cuboid | UShape, ...]) -> float:
    """d_o for sonar points when the parameters leave it to the obstacles: their largest."""
    return max((ob.influence for ob in obstacles), default=FieldParams.d_o or 3.0)


class TaskSettings(NamedTuple):
    """What a potential-field planner derives from its task and parameters (:meth:`derive`):
    the same for every episode of the task."""

    params: FieldParams
    """The resolved parameters (:func:`resolve_params`)."""
    speed: float
    """Speed through the water V, m/s."""
    step: float
    """Step of the predicted path, ``speed * dt``, m."""
    max_change: float
    """Largest pitch or heading change per step, rad."""
    max_pitch: float
    """Pitch limit, rad."""
    lookahead: float
    """Distance of the steering target along the predicted path, m."""
    radius: float | None
    """Turning radius ``speed / max_rate``, m; ``None``: no turn-rate limit (point mass)."""
    n_look: int
    """Steps of the path the target is taken on."""
    n_judge: int
    """Points of the path H is judged on (the paper's B: 1, X alone)."""
    hold: float
    """Decay of the held B per step, ``exp(-step / escape_length)`` (the paper's B: 0)."""

    @classmethod
    def derive(
        cls, model: str, task: Task, overrides: dict[str, Any], paper_b: bool
    ) -> TaskSettings:
        """The settings of ``model`` (with ``overrides``) on ``task``; ``paper_b``: the paper's
        memoryless B, judged at X alone and not held."""
        p = resolve_params(model, task, overrides)
        step = task.speed * task.dt
        if p.lookahead is not None:
            look = p.lookahead
        elif task.max_rate is None:
            look = step
        else:
            look = task.speed / task.max_rate
        n_look = max(1, math.ceil(look / step - 1e-9))
        return cls(
            params=p,
            speed=float(task.speed),
            step=step,
            max_change=task.vehicle.max_change(task.dt),
            max_pitch=float(task.max_pitch),
            lookahead=float(look),
            radius=None if task.max_rate is None else task.speed / task.max_rate,
            n_look=n_look,
            n_judge=1 if paper_b else max(n_look, math.ceil(p.horizon / step - 1e-9)),
            hold=0.0 if paper_b else math.exp(-step / p.escape_length),
        )
