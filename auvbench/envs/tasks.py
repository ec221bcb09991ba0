"""Tasks: the paper's three scenarios and procedural scenes, as frozen dataclasses.

A :class:`Task` is configuration (units beside each field). ``task.sample(rng)`` turns it into a
concrete :class:`Scene` (start, goal, initial attitude, obstacles, current) for one episode: the
paper-exact form (``randomize=False``) always gives the same scene; the randomised form draws
start jitter, current phase and obstacle jitter from the generator it is handed.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from auvbench.envs._validate import check_finite, check_positive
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
        for f in dataclasses.fields(self):
            check_finite(f"RewardWeights.{f.name}", getattr(self, f.name))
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
        object.__setattr__(self, "start", check_finite("Scene.start", self.start, 3))
        object.__setattr__(self, "goal", check_finite("Scene.goal", self.goal, 3))
        check_finite("Scene.theta0", self.theta0)
        check_finite("Scene.psi0", self.psi0)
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
    ``TypeError``. ``randomize=False`` is the paper-exact form.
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
    """Constant surge speed through the water, m/s."""
    heave: float = 0.0
    """Constant heave speed through the water, m/s."""
    max_rate: float | None = 1.0
    """Pitch and heading rate limit, rad/s; ``None``: the paper's point-mass setting."""
    max_pitch: float = math.radians(60.0)
    """Pitch limit, rad."""
    dt: float = 0.1
    """Integration step, s."""
    goal_tolerance: float = 0.02
    """Success when a step's swept segment passes within this distance of G, m (paper: 0.02)."""
    time_limit: float | None = None
    """Episode time limit, s; ``None``: 3x the straight-line time plus ``time_margin``."""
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
    """Half-width of the uniform start jitter per axis, m."""
    attitude_jitter: float = 0.3
    """Half-width of the uniform initial heading jitter, rad (half of it for pitch)."""
    obstacle_jitter: float = 0.2
    """Half-width of the uniform obstacle-centre jitter per axis, m."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", check_finite(f"{self.name}.start", self.start, 3))
        object.__setattr__(self, "goal", check_finite(f"{self.name}.goal", self.goal, 3))
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        for i, ob in enumerate(self.obstacles):
            if not isinstance(ob, (Sphere, Cuboid, UShape)):
                raise ValueError(f"{self.name}.obstacles[{i}] is not an obstacle: {ob!r}")
        self.vehicle  # noqa: B018  (validates speed, heave, max_rate, max_pitch)
        check_positive(f"{self.name}.dt", self.dt)
        check_positive(f"{self.name}.goal_tolerance", self.goal_tolerance)
        if self.time_limit is not None:
            check_positive(f"{self.name}.time_limit", self.time_limit)
        check_positive(f"{self.name}.time_margin", self.time_margin, allow_zero=True)
        lo = check_finite(f"{self.name}.domain_low", self.domain_low, 3)
        hi = check_finite(f"{self.name}.domain_high", self.domain_high, 3)
        if not all(a < b for a, b in zip(lo, hi, strict=True)):
            raise ValueError(f"{self.name}.domain_low must be below domain_high, got {lo}, {hi}")
        object.__setattr__(self, "domain_low", lo)
        object.__setattr__(self, "domain_high", hi)
        for name in ("start", "goal"):
            p = np.asarray(getattr(self, name))
            if np.any(p <= lo) or np.any(p >= hi):
                raise ValueError(f"{self.name}.{name} {tuple(p)} is outside the domain box")
        for name in ("start_jitter", "attitude_jitter", "obstacle_jitter"):
            check_positive(f"{self.name}.{name}", getattr(self, name), allow_zero=True)
        if not isinstance(self.sonar, Sonar):
            raise ValueError(f"{self.name}.sonar must be a Sonar, got {self.sonar!r}")
        if not isinstance(self.reward, RewardWeights):
            raise ValueError(f"{self.name}.reward must be RewardWeights, got {self.reward!r}")
        if not hasattr(self.current, "velocity"):
            raise ValueError(f"{self.name}.current must be a current field, got {self.current!r}")
        check_outside(self.name, self.obstacles, start=self.start, goal=self.goal)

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
        if self.time_limit is not None:
            return float(self.time_limit)
        return 3.0 * scene.straight_line / self.speed + self.time_margin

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
    """Lower corner of the box where start, goal and obstacles are placed, m."""
    area_high: tuple[float, float, float] = (30.0, 30.0, 20.0)
    """Upper corner of that box, m."""
    min_distance: float = 15.0
    """Smallest start-goal distance, m."""
    n_spheres: tuple[int, int] = (3, 9)
    """Range [low, high) of the number of spheres."""
    n_cuboids: tuple[int, int] = (0, 4)
    """Range [low, high) of the number of cuboids."""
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
        lo = check_finite(f"{self.name}.area_low", self.area_low, 3)
        hi = check_finite(f"{self.name}.area_high", self.area_high, 3)
        if not all(a < b for a, b in zip(lo, hi, strict=True)):
            raise ValueError(f"{self.name}.area_low must be below area_high")
        for name in ("n_spheres", "n_cuboids"):
            a, b = getattr(self, name)
            if not 0 <= a < b:
                raise ValueError(f"{self.name}.{name} must be a range 0 <= low < high")
        check_positive(f"{self.name}.min_distance", self.min_distance)
        check_positive(f"{self.name}.lateral_spread", self.lateral_spread, allow_zero=True)
        check_positive(f"{self.name}.clearance", self.clearance, allow_zero=True)
        if not 0.0 <= self.cup_probability <= 1.0:
            raise ValueError(f"{self.name}.cup_probability must be in [0, 1]")

    def sample(self, rng: np.random.Generator) -> Scene:
        """A procedurally generated scene drawn from ``rng`` (or from ``scene_seed``)."""
        if not self.randomize:
            rng = np.random.default_rng(self.scene_seed)
        lo, hi = np.asarray(self.area_low), np.asarray(self.area_high)
        for _ in range(1000):
            start, goal = rng.uniform(lo, hi), rng.uniform(lo, hi)
            if np.linalg.norm(goal - start) >= self.min_distance:
                break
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
    return Task(name="GNRON", obstacles=(Sphere((19.5, 19.5, 14.0), 0.5, influence=3.0),))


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
    return Task(name="UTrap", obstacles=(cup,))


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
    return Task(name="Clutter", obstacles=spheres)


#: Task factories by name; each Gymnasium id ``auvbench/<name>-v0`` builds one of these.
TASKS = {"GNRON": gnron, "UTrap": utrap, "Clutter": clutter, "Random": RandomTask}


def make_task(name: str, **overrides: Any) -> Task:
    """Build the registered task ``name`` (``"GNRON"`` or ``"auvbench/GNRON-v0"``) with overrides.

    :raises KeyError: unknown task name.
    :raises TypeError: unknown override field.
    """
    short = name.removeprefix("auvbench/").removesuffix("-v0")
    if short not in TASKS:
        raise KeyError(f"unknown task {name!r}; known: {sorted(TASKS)}")
    task = TASKS[short]()
    return task.replace(**overrides) if overrides else task
