"""Tasks: the paper's three scenarios and procedural scenes, as frozen dataclasses.

A :class:`Task` is configuration (units beside each field). ``task.sample(rng)`` turns it into a
concrete :class:`Scene` (start, goal, initial attitude, obstacles, current) for one episode: the
paper-exact form (``randomize=False``) always gives the same scene; the randomised form draws
start jitter, current phase and obstacle jitter from the generator it is handed.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from auvbench.envs._validate import (
    FieldTypeError,
    Interval,
    check_fields,
    check_positive,
    check_real,
)
from auvbench.envs.current import CurrentField, MeanderingJet
from auvbench.envs.kinematics import Vehicle
from auvbench.envs.obstacles import (
    Cuboid,
    Obstacle,
    PackedObstacles,
    Sphere,
    UShape,
    pack,
    signed_distance,
)
from auvbench.envs.sonar import Sonar

FloatArray = NDArray[np.float64]

#: Seeds of the evaluation episodes, the same for every planner and never used in training.
EVAL_SEEDS: tuple[int, ...] = tuple(range(1_000_000, 1_000_100))
#: Training episode seeds and PPO run seeds are drawn below this bound (disjoint from EVAL_SEEDS).
TRAIN_SEED_LIMIT: int = 1_000_000
#: Seeds of the validation episodes that PPO training chooses its exported checkpoint and its
#: early stop on: disjoint from the training seeds and from EVAL_SEEDS, so no model selection
#: ever sees an evaluation episode.
VALIDATION_SEEDS: tuple[int, ...] = tuple(range(2_000_000, 2_000_100))
#: Seeds of the PPO training runs (one agent per seed and task).
TRAIN_SEEDS: tuple[int, ...] = (0, 1, 2)

# Bounds of the task fields (see also kinematics.SPEED_BOUNDS, current.CURRENT_SPEED_BOUNDS,
# sonar.MAX_BEAMS and _validate.MAX_MAGNITUDE; docs/paper-notes.md, "Input bounds").

#: Integration step, s (default 0.1).
DT_BOUNDS = Interval(0.0, 10.0, "s", "tasks.DT_BOUNDS", open_low=True)
#: Goal tolerance, m (the paper: 0.02; a curriculum starts wider). Below a micrometre the swept
#: goal test would judge round-off, not planning.
GOAL_TOLERANCE_BOUNDS = Interval(1e-6, 100.0, "m", "tasks.GOAL_TOLERANCE_BOUNDS")
#: Half-width of the initial heading jitter, rad (half of it for pitch): half a turn at most.
ATTITUDE_JITTER_BOUNDS = Interval(0.0, math.pi, "rad", "tasks.ATTITUDE_JITTER_BOUNDS")
#: Most steps of ``dt`` that the time limit of an episode may span, the default limit included,
#: so that every episode ends (1e4 s at the default dt = 0.1 s; the paper tasks need ~1500).
MAX_EPISODE_STEPS = 100_000
#: Largest exclusive upper end of ``RandomTask.n_spheres`` and ``n_cuboids``.
MAX_RANDOM_OBSTACLES = 100
#: Start-goal pairs that ``RandomTask.sample`` draws to meet ``min_distance``.
START_GOAL_DRAWS = 1000
#: Smallest share of start-goal pairs in ``RandomTask``'s area that must lie ``min_distance``
#: apart (estimated on construction): a scene then misses it in all ``START_GOAL_DRAWS`` draws
#: with probability below 0.98 ** 1000 ~ 2e-9.
MIN_DISTANCE_ACCEPTANCE = 0.02


#: The potential-field models whose parameters a task may carry in ``Task.planner_params``
#: (``auvbench.baselines.potential_field.MODELS``: ``"apf"`` for ``apf``/``apf-vs``, ``"mpf"``
#: for ``mpf-vs`` and its ablations; a test keeps the two equal).
PLANNER_MODELS: tuple[str, ...] = ("apf", "mpf")

#: The paper's planner parameters per task and model (Sec. 4; SPEC section 4 table), the
#: ``planner_params`` of :func:`gnron`, :func:`utrap` and :func:`clutter`.
PAPER_PLANNER_PARAMS: dict[str, dict[str, dict[str, float]]] = {
    "GNRON": {
        "apf": {"l1": 2.0, "l2": 3.0, "d_o": 3.0, "m": 2.0, "R": 0.5},
        "mpf": {"l1": 2.0, "l2": 3.0, "a": 0.5, "d_o": 3.0, "m": 2.0, "R": 0.5},
    },
    "UTrap": {
        "apf": {"l1": 0.01, "l2": 5.0, "d_o": 5.0, "m": 2.0, "R": 1.0},
        "mpf": {"l1": 2.0, "l2": 3.0, "a": 0.5, "d_o": 3.0, "m": 2.0, "R": 1.0},
    },
    "Clutter": {
        "apf": {"l1": 2.8, "l2": 2.8, "d_o": 6.0, "m": 2.0},
        "mpf": {"l1": 2.8, "l2": 2.8, "a": 1.5, "d_o": 6.0, "m": 2.0},
    },
}


class PlannerParams(Mapping[str, Mapping[str, "float | None"]]):
    """Planner parameters carried by a task: ``{model: {parameter: value}}``, frozen and hashable.

    Plain data (the envs layer does not know the planners): each model is one of
    :data:`PLANNER_MODELS`, each parameter a name (the planner checks it: an unknown name raises
    ``TypeError`` naming ``<task>.planner_params[<model>]`` at its reset) with a finite real
    value or ``None`` (e.g. ``d_o: None``, each obstacle's own influence distance). Built from
    any mapping of mappings; compares equal to the equivalent plain dict.
    """

    __slots__ = ("_data", "_hash")

    def __init__(self, data: Any = None, owner: str = "Task.planner_params") -> None:
        """:param data: a mapping ``{model: {name: value}}`` (``None``: empty).
        :param owner: the field's name in messages.
        :raises FieldTypeError: not a mapping, a key not a str, a value neither a real nor None.
        :raises ValueError: an unknown model, a non-finite value.
        """
        data = {} if data is None else data
        if not isinstance(data, Mapping):
            raise FieldTypeError(
                f"{owner}: must be a mapping {{model: {{parameter: value}}}}, got "
                f"{type(data).__name__} {data!r:.60}"
            )
        frozen: dict[str, Mapping[str, float | None]] = {}
        for model, params in data.items():
            if model not in PLANNER_MODELS:
                raise ValueError(
                    f"{owner}: unknown model {model!r}; valid: {', '.join(PLANNER_MODELS)}"
                )
            where = f"{owner}[{model!r}]"
            if not isinstance(params, Mapping):
                raise FieldTypeError(
                    f"{where}: must be a mapping {{parameter: value}}, got "
                    f"{type(params).__name__} {params!r:.60}"
                )
            values: dict[str, float | None] = {}
            for name, value in params.items():
                if not isinstance(name, str):
                    raise FieldTypeError(f"{where}: parameter names must be str, got {name!r}")
                values[name] = None if value is None else check_real(f"{where}[{name!r}]", value)
            frozen[model] = MappingProxyType(values)
        self._data = frozen
        self._hash = hash(tuple((m, tuple(sorted(p.items()))) for m, p in sorted(frozen.items())))

    def __getitem__(self, model: str) -> Mapping[str, float | None]:
        return self._data[model]

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __hash__(self) -> int:
        return self._hash

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Mapping):
            return NotImplemented
        return self.to_dict() == {k: dict(v) for k, v in other.items()}

    def __repr__(self) -> str:
        return f"PlannerParams({self.to_dict()!r})"

    def __reduce__(self) -> tuple[type, tuple[dict[str, dict[str, float | None]]]]:
        """Pickle (and deep-copy: ``gymnasium.make`` copies its kwargs) as plain dicts."""
        return PlannerParams, (self.to_dict(),)

    def to_dict(self) -> dict[str, dict[str, float | None]]:
        """The parameters as plain nested dicts (JSON / YAML data)."""
        return {model: dict(params) for model, params in self._data.items()}


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the named reward terms (each term is reported in ``info["reward_terms"]``)."""

    progress: float = 1.0
    """Per metre of reduction of the distance d to the goal."""
    progress_log: float = 1.0
    """Per unit reduction of ``log(d + progress_log_eps)``: potential-based shaping that keeps a
    strong signal in the last metre, where the 0.02 m tolerance is won or lost."""
    progress_log_eps: float = 0.05
    """Softening of the log-distance potential, m."""
    success: float = 50.0
    """Once, when the goal is reached."""
    collision: float = -50.0
    """Once, on collision."""
    clearance: float = -0.1
    """Per step at zero clearance, rising linearly from 0 at ``clearance_distance``."""
    clearance_distance: float = 0.5
    """Clearance below which the clearance penalty applies, m (GNRON's goal is 0.72 m from the
    sphere's surface, so 1 m would penalise the goal itself)."""
    time: float = -0.1
    """Per second of travel."""

    def __post_init__(self) -> None:
        check_fields(self)  # every weight a finite real number
        check_positive("RewardWeights.clearance_distance", self.clearance_distance)
        check_positive("RewardWeights.progress_log_eps", self.progress_log_eps)


@dataclass(frozen=True)
class Scene:
    """One concrete episode layout, validated on construction."""

    start: tuple[float, float, float]
    """Start position, m."""
    goal: tuple[float, float, float]
    """Goal position G, m."""
    theta0: float
    """Initial pitch, rad."""
    psi0: float
    """Initial heading, rad."""
    obstacles: tuple[Obstacle, ...]
    """Obstacles."""
    current: CurrentField
    """Current field of this episode."""

    def __post_init__(self) -> None:
        check_fields(self)
        object.__setattr__(self, "start", _floats(self.start))
        object.__setattr__(self, "goal", _floats(self.goal))
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        check_outside("Scene", self.obstacles, start=self.start, goal=self.goal)

    @cached_property
    def packed(self) -> PackedObstacles:
        """Obstacles packed for the batched kernels."""
        return pack(self.obstacles)

    @property
    def straight_line(self) -> float:
        """Straight-line distance from start to goal, m."""
        return float(np.linalg.norm(np.subtract(self.goal, self.start)))


def _floats(values: Any) -> tuple[float, ...]:
    """A type-checked sequence of real numbers as a tuple of floats."""
    return tuple(float(v) for v in values)


def check_outside(owner: str, obstacles: tuple[Obstacle, ...], **points: Any) -> None:
    """Raise ``ValueError`` naming the field if any named point is inside (or on) an obstacle."""
    if not obstacles:
        return
    pts = np.asarray(list(points.values()), dtype=float)
    if np.all(signed_distance(pack(obstacles), pts) > 0.0):  # one packed query; loop only to word
        return
    for name, p in points.items():
        for i, ob in enumerate(obstacles):
            if float(ob.signed_distance(np.asarray([p], dtype=float))[0]) <= 0.0:
                raise ValueError(
                    f"{owner}.{name} {tuple(p)} is inside obstacle {i} ({type(ob).__name__})"
                )


def heading_towards(start: FloatArray, goal: FloatArray) -> tuple[float, float]:
    """Pitch and heading (rad) of the straight line from ``start`` to ``goal`` (z down)."""
    d = np.asarray(goal, dtype=float) - np.asarray(start, dtype=float)
    return math.atan2(-d[2], math.hypot(d[0], d[1])), math.atan2(d[1], d[0])


@dataclass(frozen=True)
class Task:
    """A scenario: geometry, current, vehicle, sensor, reward and episode limits.

    Override any field with ``gymnasium.make(id, field=value)``; an unknown field raises
    ``TypeError``. ``randomize=False`` is the paper-exact form. Every field is checked on
    construction against its annotation (a wrong type raises ``TypeError``) and its bounds
    (``ValueError``), each error naming the field (docs/paper-notes.md, "Input bounds").
    """

    name: str = "GNRON"
    """Short name (the Gymnasium id is ``auvbench/<name>-v0``)."""
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Start X, m."""
    goal: tuple[float, float, float] = (20.0, 20.0, 15.0)
    """Goal G, m."""
    obstacles: tuple[Obstacle, ...] = ()
    """Obstacles (paper Assumption 1)."""
    current: CurrentField = field(default_factory=MeanderingJet)
    """Current field (the paper's meandering jet by default)."""
    speed: float = 1.5
    """Constant surge speed through the water, m/s, in (0, 50] (``kinematics.SPEED_BOUNDS``)."""
    heave: float = 0.0
    """Constant heave speed through the water, m/s, in [-50, 50]."""
    max_rate: float | None = 1.0
    """Pitch and heading rate limit, rad/s, in (0, 10]; ``None``: the paper's point-mass
    setting."""
    max_pitch: float = math.radians(60.0)
    """Pitch limit, rad, in (0, pi/2)."""
    dt: float = 0.1
    """Integration step, s, in (0, 10] (:data:`DT_BOUNDS`)."""
    goal_tolerance: float = 0.02
    """Success when a step's swept segment passes within this distance of G, m (paper: 0.02),
    in [1e-6, 100] (:data:`GOAL_TOLERANCE_BOUNDS`)."""
    time_limit: float | None = None
    """Episode time limit, s; ``None``: 3x the straight-line time plus ``time_margin``. Either
    spans at most :data:`MAX_EPISODE_STEPS` steps of ``dt``."""
    time_margin: float = 20.0
    """Added to the default time limit, s."""
    domain_low: tuple[float, float, float] = (-10.0, -10.0, -10.0)
    """Lower corner of the domain box, m (leaving it truncates the episode)."""
    domain_high: tuple[float, float, float] = (30.0, 30.0, 25.0)
    """Upper corner of the domain box, m."""
    sonar: Sonar = field(default_factory=Sonar)
    """Forward-looking sonar."""
    reward: RewardWeights = field(default_factory=RewardWeights)
    """Reward weights."""
    randomize: bool = True
    """Draw start jitter, current phase and obstacle jitter at each reset (False: paper-exact)."""
    start_jitter: float = 0.5
    """Half-width of the uniform start jitter per axis, m; below the distance from ``start`` to
    the domain box's nearest face, so the jittered start stays inside."""
    attitude_jitter: float = 0.3
    """Half-width of the uniform initial heading jitter, rad (half of it for pitch), in
    [0, pi]."""
    obstacle_jitter: float = 0.2
    """Half-width of the uniform obstacle-centre jitter per axis, m."""
    planner_params: PlannerParams = field(default_factory=PlannerParams)
    """Parameters of the scripted planners on this task, ``{model: {parameter: value}}``
    (:class:`PlannerParams`; any mapping is accepted and frozen): ``"apf"`` for ``apf`` and
    ``apf-vs``, ``"mpf"`` for ``mpf-vs`` and its ablations, parameter names those of
    ``auvbench.baselines.potential_field.FieldParams``. The paper tasks carry the paper's table
    (:data:`PAPER_PLANNER_PARAMS`); a model without an entry uses the ``FieldParams`` defaults
    with each obstacle's own ``influence`` as d_o. ``make_planner(name, **params)`` overrides
    both."""

    def __post_init__(self) -> None:
        owner = self.name if isinstance(self.name, str) else type(self).__name__
        if not isinstance(self.planner_params, PlannerParams):
            params = PlannerParams(self.planner_params, f"{owner}.planner_params")
            object.__setattr__(self, "planner_params", params)
        check_fields(self, owner)
        n = self.name
        for name in ("start", "goal", "domain_low", "domain_high"):
            object.__setattr__(self, name, _floats(getattr(self, name)))
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        self.vehicle  # noqa: B018  (bounds of speed, heave, max_rate, max_pitch)
        DT_BOUNDS.check(f"{n}.dt", self.dt)
        GOAL_TOLERANCE_BOUNDS.check(f"{n}.goal_tolerance", self.goal_tolerance)
        if self.time_limit is not None:
            check_positive(f"{n}.time_limit", self.time_limit)
        check_positive(f"{n}.time_margin", self.time_margin, allow_zero=True)
        lo, hi = self.domain_low, self.domain_high
        if not all(a < b for a, b in zip(lo, hi, strict=True)):
            raise ValueError(f"{n}.domain_low must be below domain_high, got {lo}, {hi}")
        self._check_in_domain(n, start=self.start, goal=self.goal)
        for name in ("start_jitter", "obstacle_jitter"):
            check_positive(f"{n}.{name}", getattr(self, name), allow_zero=True)
        ATTITUDE_JITTER_BOUNDS.check(f"{n}.attitude_jitter", self.attitude_jitter)
        if self.randomize:
            # the jittered start lies within start_jitter of start on each axis
            room = min(min(np.subtract(self.start, lo)), min(np.subtract(hi, self.start)))
            if self.start_jitter >= room:
                raise ValueError(
                    f"{n}.start_jitter: must be below {room:g} m, the distance from start "
                    f"{self.start} to the nearest face of the domain box (a jittered start "
                    f"would leave it), got {self.start_jitter!r}"
                )
        check_outside(n, self.obstacles, start=self.start, goal=self.goal)
        self._check_episode_length(self.longest_straight_line(), "")

    def _check_in_domain(self, owner: str, **points: tuple[float, ...]) -> None:
        """Raise ``ValueError`` naming the point (``owner.name``) unless every point lies
        strictly inside the domain box."""
        lo, hi = np.asarray(self.domain_low), np.asarray(self.domain_high)
        for name, p in points.items():
            if np.any(np.asarray(p) <= lo) or np.any(np.asarray(p) >= hi):
                raise ValueError(
                    f"{owner}.{name} {tuple(p)} is outside the domain box "
                    f"({self.domain_low} to {self.domain_high})"
                )

    def longest_straight_line(self) -> float:
        """The longest start-goal distance of any scene :meth:`sample` can draw, m."""
        line = float(np.linalg.norm(np.subtract(self.goal, self.start)))
        return line + math.sqrt(3.0) * self.start_jitter if self.randomize else line

    def _check_episode_length(self, straight_line: float, what: str) -> None:
        """Raise ``ValueError`` naming the fields unless an episode with this start-goal
        distance (m) ends within :data:`MAX_EPISODE_STEPS` steps; ``what`` prefixes the
        message (e.g. ``"options['scene']: "``)."""
        limit = self._time_limit(straight_line)
        steps = limit / self.dt
        if steps <= MAX_EPISODE_STEPS:
            return
        n = self.name
        if self.time_limit is not None:
            raise ValueError(
                f"{what}{n}.time_limit: {limit:.4g} s is {steps:.3g} steps of dt = {self.dt} s, "
                f"above MAX_EPISODE_STEPS = {MAX_EPISODE_STEPS}"
            )
        raise ValueError(
            f"{what}{n}.speed, {n}.dt, {n}.time_margin: the default time limit, 3 x "
            f"{straight_line:.4g} m / speed {self.speed!r} m/s + time_margin {self.time_margin!r}"
            f" s = {limit:.4g} s, is {steps:.3g} steps of dt = {self.dt!r} s, above "
            f"MAX_EPISODE_STEPS = {MAX_EPISODE_STEPS} (raise speed or dt, or set time_limit)"
        )

    def check_scene(self, scene: Any, name: str = "scene") -> Scene:
        """Raise naming ``name`` unless ``scene`` is a :class:`Scene` this task can run: start and
        goal inside the domain box, an episode within :data:`MAX_EPISODE_STEPS` steps (the
        scenes that :meth:`sample` draws always are).

        :param scene: e.g. ``options["scene"]`` of a reset.
        :param name: what to call it in messages.
        :raises FieldTypeError: not a :class:`Scene`.
        :raises ValueError: a start or goal outside the domain box, or too long an episode.
        :return: the scene.
        """
        if not isinstance(scene, Scene):
            raise FieldTypeError(
                f"{name}: must be a Scene, got {type(scene).__name__} {scene!r:.60}"
            )
        self._check_in_domain(name, start=scene.start, goal=scene.goal)
        self._check_episode_length(scene.straight_line, f"{name}: ")
        return scene

    @property
    def vehicle(self) -> Vehicle:
        """The vehicle's kinematic limits."""
        return Vehicle(self.speed, self.heave, self.max_rate, self.max_pitch)

    @property
    def id(self) -> str:
        """Gymnasium id."""
        return f"auvbench/{self.name}-v0"

    def episode_time_limit(self, scene: Scene) -> float:
        """Time limit of an episode on ``scene``, s."""
        return self._time_limit(scene.straight_line)

    def _time_limit(self, straight_line: float) -> float:
        """Time limit of an episode whose start and goal are ``straight_line`` m apart, s."""
        if self.time_limit is not None:
            return float(self.time_limit)
        return 3.0 * straight_line / self.speed + self.time_margin

    def replace(self, **overrides: Any) -> Task:
        """A copy with ``overrides``; an unknown field raises ``TypeError`` naming it."""
        known = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise TypeError(
                f"unknown {type(self).__name__} field(s) {unknown}; valid: {sorted(known)}"
            )
        return dataclasses.replace(self, **overrides)

    def sample(self, rng: np.random.Generator) -> Scene:
        """The scene of one episode, drawn from ``rng`` in the randomised form.

        :param rng: the env's generator (``env.np_random``).
        :return: a validated scene.
        """
        if not self.randomize:
            theta0, psi0 = heading_towards(self.start, self.goal)
            return Scene(self.start, self.goal, theta0, psi0, self.obstacles, self.current)
        for _ in range(100):
            start = np.asarray(self.start) + rng.uniform(-1, 1, 3) * self.start_jitter
            obstacles = tuple(
                dataclasses.replace(
                    ob,
                    center=tuple(
                        np.asarray(ob.center) + rng.uniform(-1, 1, 3) * self.obstacle_jitter
                    ),
                )
                for ob in self.obstacles
            )
            current = self.current
            if isinstance(current, MeanderingJet):
                current = dataclasses.replace(current, phase=float(rng.uniform(0.0, 2 * math.pi)))
            theta0, psi0 = heading_towards(start, self.goal)
            theta0 += 0.5 * self.attitude_jitter * rng.uniform(-1, 1)
            psi0 += self.attitude_jitter * rng.uniform(-1, 1)
            theta0 = float(np.clip(theta0, -self.max_pitch, self.max_pitch))
            try:
                return Scene(tuple(start), self.goal, theta0, psi0, obstacles, current)
            except ValueError:
                continue
        raise RuntimeError(f"{self.name}: no valid randomised scene in 100 draws")


@dataclass(frozen=True)
class RandomTask(Task):
    """Procedurally generated scenes of spheres, cuboids and U-cups, for generalisation.

    Each reset draws start, goal and obstacles from the env's generator; ``randomize=False``
    always builds the scene of ``scene_seed``.
    """

    name: str = "Random"
    domain_low: tuple[float, float, float] = (-10.0, -10.0, -10.0)
    domain_high: tuple[float, float, float] = (40.0, 40.0, 30.0)
    area_low: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Lower corner of the box where start, goal and obstacles are placed, m (strictly inside
    the domain box)."""
    area_high: tuple[float, float, float] = (30.0, 30.0, 20.0)
    """Upper corner of that box, m."""
    min_distance: float = 15.0
    """Smallest start-goal distance, m; met by at least :data:`MIN_DISTANCE_ACCEPTANCE` of the
    start-goal pairs in the area."""
    n_spheres: tuple[int, int] = (3, 9)
    """Range [low, high) of the number of spheres (high <= :data:`MAX_RANDOM_OBSTACLES`)."""
    n_cuboids: tuple[int, int] = (0, 4)
    """Range [low, high) of the number of cuboids (high <= :data:`MAX_RANDOM_OBSTACLES`)."""
    cup_probability: float = 0.3
    """Probability of a U-cup across the start-goal line."""
    lateral_spread: float = 3.0
    """Standard deviation of obstacle offsets from the start-goal line, m."""
    clearance: float = 1.0
    """Smallest free distance around start and goal, m."""
    scene_seed: int = 0
    """Seed of the one scene used when ``randomize=False``."""

    def __post_init__(self) -> None:
        super().__post_init__()
        n = self.name
        for name in ("area_low", "area_high"):
            object.__setattr__(self, name, _floats(getattr(self, name)))
        lo, hi = np.asarray(self.area_low), np.asarray(self.area_high)
        if not np.all(lo < hi):
            raise ValueError(f"{n}.area_low must be below area_high")
        if np.any(lo <= self.domain_low):
            raise ValueError(
                f"{n}.area_low {self.area_low} must lie inside the domain box, above "
                f"domain_low {self.domain_low} (start and goal are drawn in the area)"
            )
        if np.any(hi >= self.domain_high):
            raise ValueError(
                f"{n}.area_high {self.area_high} must lie inside the domain box, below "
                f"domain_high {self.domain_high} (start and goal are drawn in the area)"
            )
        for name in ("n_spheres", "n_cuboids"):
            a, b = getattr(self, name)
            if not 0 <= a < b <= MAX_RANDOM_OBSTACLES:
                raise ValueError(
                    f"{n}.{name} must be a range 0 <= low < high <= MAX_RANDOM_OBSTACLES = "
                    f"{MAX_RANDOM_OBSTACLES}, got {(a, b)}"
                )
        check_positive(f"{n}.min_distance", self.min_distance)
        self._check_min_distance()
        check_positive(f"{n}.lateral_spread", self.lateral_spread, allow_zero=True)
        check_positive(f"{n}.clearance", self.clearance, allow_zero=True)
        if not 0.0 <= self.cup_probability <= 1.0:
            raise ValueError(f"{n}.cup_probability must be in [0, 1]")
        if self.scene_seed < 0:
            raise ValueError(f"{n}.scene_seed must be >= 0, got {self.scene_seed!r}")

    def longest_straight_line(self) -> float:
        """The longest start-goal distance of a scene: the diagonal of the area, m."""
        return float(np.linalg.norm(np.subtract(self.area_high, self.area_low)))

    def _check_min_distance(self) -> None:
        """Raise ``ValueError`` naming ``min_distance`` unless a share of at least
        :data:`MIN_DISTANCE_ACCEPTANCE` of the start-goal pairs in the area lie that far apart
        (estimated from 4096 pairs of a fixed generator, not the env's)."""
        n, md = self.name, self.min_distance
        diagonal = self.longest_straight_line()
        if md >= diagonal:
            raise ValueError(
                f"{n}.min_distance: {md!r} m cannot be met, the diagonal of the area "
                f"(area_low to area_high) is {diagonal:.4g} m"
            )
        pairs = np.random.default_rng(0).uniform(self.area_low, self.area_high, (2, 4096, 3))
        share = float(np.mean(np.linalg.norm(pairs[1] - pairs[0], axis=1) >= md))
        if share < MIN_DISTANCE_ACCEPTANCE:
            raise ValueError(
                f"{n}.min_distance: only {share:.1%} of the start-goal pairs in the area lie "
                f"{md!r} m apart, below MIN_DISTANCE_ACCEPTANCE = {MIN_DISTANCE_ACCEPTANCE:.0%} "
                f"(the diagonal of the area is {diagonal:.4g} m)"
            )

    def sample(self, rng: np.random.Generator) -> Scene:
        """A procedurally generated scene drawn from ``rng`` (or from ``scene_seed``)."""
        if not self.randomize:
            rng = np.random.default_rng(self.scene_seed)
        lo, hi = np.asarray(self.area_low), np.asarray(self.area_high)
        for _ in range(START_GOAL_DRAWS):
            start, goal = rng.uniform(lo, hi), rng.uniform(lo, hi)
            if np.linalg.norm(goal - start) >= self.min_distance:
                break
        else:  # (construction makes this all but impossible: MIN_DISTANCE_ACCEPTANCE)
            raise RuntimeError(
                f"{self.name}: no start-goal pair {self.min_distance} m apart in "
                f"{START_GOAL_DRAWS} draws"
            )
        line = goal - start
        axis = line / np.linalg.norm(line)
        obstacles: list[Obstacle] = []

        def along(low: float = 0.15, high: float = 0.85, spread: float = 1.0) -> np.ndarray:
            return start + rng.uniform(low, high) * line + rng.normal(0, spread, 3)

        if rng.random() < self.cup_probability:
            obstacles.append(UShape(center=tuple(along(0.4, 0.6, 0.3)), opening=tuple(-axis)))
        for _ in range(rng.integers(*self.n_spheres)):
            radius = float(rng.uniform(0.5, 2.0))
            obstacles.append(Sphere(center=tuple(along(spread=self.lateral_spread)), radius=radius))
        for _ in range(rng.integers(*self.n_cuboids)):
            obstacles.append(
                Cuboid.from_euler(
                    center=tuple(along(spread=self.lateral_spread)),
                    half_extents=tuple(rng.uniform(0.3, 1.5, 3)),
                    yaw=float(rng.uniform(-math.pi, math.pi)),
                    pitch=float(rng.uniform(-0.5, 0.5)),
                )
            )
        keep = []
        for ob in obstacles:
            d = ob.signed_distance(np.stack([start, goal]))
            if np.all(d > self.clearance):
                keep.append(ob)
        current = self.current
        if isinstance(current, MeanderingJet):
            current = dataclasses.replace(current, phase=float(rng.uniform(0.0, 2 * math.pi)))
        theta0, psi0 = heading_towards(start, goal)
        return Scene(tuple(start), tuple(goal), theta0, psi0, tuple(keep), current)


def _direction(src: tuple[float, float, float], dst: tuple[float, float, float]) -> tuple:
    d = np.subtract(dst, src)
    return tuple(d / np.linalg.norm(d))


def gnron() -> Task:
    """Goal next to an obstacle (paper Sec. 4.A, Fig. 6-7): one sphere beside G."""
    return Task(
        name="GNRON",
        obstacles=(Sphere((19.5, 19.5, 14.0), 0.5, influence=3.0),),
        planner_params=PAPER_PLANNER_PARAMS["GNRON"],
    )


def utrap() -> Task:
    """U-shaped trap (paper Sec. 4.B, Fig. 8-9): a cup at (10, 10, 7.5) facing the start, so the
    straight start-goal line enters its opening and meets its back wall."""
    center = (10.0, 10.0, 7.5)
    cup = UShape(
        center=center,
        opening=_direction(center, (0.0, 0.0, 0.0)),
        inner_width=4.0,
        inner_height=4.0,
        inner_depth=4.0,
        wall=0.3,
        influence=3.0,
    )
    return Task(name="UTrap", obstacles=(cup,), planner_params=PAPER_PLANNER_PARAMS["UTrap"])


#: The paper's clutter scene (Sec. 4.C): 12 centres printed with (6, 2, 5) twice and 11 radii;
#: the duplicate is dropped and centres and radii are paired in order.
CLUTTER_SPHERES: tuple[tuple[tuple[float, float, float], float], ...] = (
    ((3.0, 2.5, 2.0), 0.5),
    ((4.5, 4.5, 2.5), 1.5),
    ((3.0, 6.0, 4.0), 1.2),
    ((6.0, 2.0, 5.0), 1.2),
    ((7.5, 9.0, 6.0), 1.5),
    ((9.0, 6.0, 7.0), 1.5),
    ((14.0, 8.0, 6.0), 1.2),
    ((14.5, 16.0, 10.0), 1.5),
    ((16.0, 12.0, 10.0), 1.5),
    ((18.0, 18.0, 12.0), 1.5),
    ((20.0, 16.0, 6.0), 1.5),
)


def clutter() -> Task:
    """Cluttered field, the paper's "rotation unreachable" scene (Sec. 4.C, Fig. 10-11)."""
    spheres = tuple(Sphere(c, r, influence=6.0) for c, r in CLUTTER_SPHERES)
    return Task(name="Clutter", obstacles=spheres, planner_params=PAPER_PLANNER_PARAMS["Clutter"])


#: Task factories by name; each Gymnasium id ``auvbench/<name>-v0`` builds one of these.
TASKS = {"GNRON": gnron, "UTrap": utrap, "Clutter": clutter, "Random": RandomTask}
#: Further task factories by name, registered by the modules that define them (the task
#: families, :data:`auvbench.envs.splits.FAMILY_TASKS`); :func:`make_task` knows them too.
EXTRA_TASKS: dict[str, Callable[[], Task]] = {}


def make_task(name: str, **overrides: Any) -> Task:
    """Build the registered task ``name`` (``"GNRON"`` or ``"auvbench/GNRON-v0"``) with overrides.

    :raises KeyError: unknown task name.
    :raises TypeError: unknown override field (or a field of the wrong type).
    :raises ValueError: a field outside its bounds.
    """
    if not isinstance(name, str):
        raise FieldTypeError(f"task name: must be a str, got {type(name).__name__} {name!r:.60}")
    short = name.removeprefix("auvbench/").removesuffix("-v0")
    factory = TASKS.get(short) or EXTRA_TASKS.get(short)
    if factory is None:
        raise KeyError(f"unknown task {name!r}; known: {sorted(TASKS) + sorted(EXTRA_TASKS)}")
    task = factory()
    return task.replace(**overrides) if overrides else task


def resolve_task(task: Task | str, overrides: dict[str, Any]) -> Task:
    """The task an env runs: ``task`` (a :class:`Task` or a registered name) with ``overrides``.

    :raises FieldTypeError: ``task`` is neither a :class:`Task` nor a str.
    :raises TypeError: an unknown override field (or one of the wrong type).
    :raises ValueError: an override outside its bounds.
    """
    if isinstance(task, str):
        return make_task(task, **overrides)
    if not isinstance(task, Task):
        raise FieldTypeError(
            f"task: must be a Task or a task name, got {type(task).__name__} {task!r:.60}"
        )
    return task.replace(**overrides) if overrides else task
