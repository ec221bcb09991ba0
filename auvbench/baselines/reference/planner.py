"""The reference pipeline (:func:`reference_time`), its JSON-ready result and the planner."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from auvbench.baselines.base import Planner
from auvbench.baselines.reference import lattice as lat_mod
from auvbench.baselines.reference.common import FloatArray
from auvbench.baselines.reference.flight import Flights, fly
from auvbench.baselines.reference.lattice import LatticeRecord
from auvbench.baselines.reference.refine import Follower, refine_path
from auvbench.envs.obstacles import signed_distance
from auvbench.envs.tasks import Scene, Task
from auvbench.envs.truth import VehicleTruth

#: Version of the result format and of the algorithm (a cache keyed on it stays valid).
REFERENCE_VERSION = 2
#: Worst-case relative excess of a stencil's path length over the straight line in still water
#: (:func:`auvbench.baselines.reference.lattice.stencil_bias` over 4000 directions).
STILL_WATER_BIAS = {26: 0.1281, 98: 0.0494}
#: Default lattice cell sizes, m, and stencils of :func:`reference_time`.
DEFAULT_CELLS = (2.0, 1.0)
DEFAULT_STENCILS = (26, 98)


@dataclass
class ReferenceResult:
    """Outcome of :func:`reference_time`; ``to_dict`` / ``from_dict`` round-trip through JSON.

    ``time`` is the reference ("physical limit"): the travel time of the refined path flown by
    the point-mass vehicle through the env's physics core, a feasible time and so an upper bound
    on the optimum. For a task with a turn-rate limit the path is also one the task's vehicle
    flies without collision wherever a candidate within 1% does (``rate_limited``; see
    :mod:`auvbench.baselines.reference.flight`). The lattice times at each cell size and stencil
    show how far the discrete search is from it.
    """

    task: str
    """Task name."""
    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    speed: float
    """Water speed V, m/s."""
    margin: float
    """Clearance margin kept from every obstacle, m."""
    time: float
    """The reference: refined path's time through the env's integrator (point mass), s."""
    success: bool
    """The refined path's replay reached the goal without collision."""
    min_clearance: float
    """Smallest clearance of that replay at the step ends, m."""
    path_time: float
    """Zermelo time of the refined polyline (the optimiser's objective), s."""
    shortcut_time: float
    """Zermelo time after line-of-sight shortcutting of the finest lattice path, s."""
    lattice: list[LatticeRecord]
    """Lattice variants, coarse to fine (exact searches of the whole domain)."""
    waypoints: list[tuple[float, float, float]]
    """Refined path from start to goal, m."""
    max_current_speed: float
    """Largest sampled current speed over the domain and the horizon, m/s."""
    fifo: bool
    """Vehicle faster than the current everywhere (label setting exact on each lattice)."""
    lower_estimate: float
    """Smallest lattice time of the largest stencil on the finest cell and the tubes / (1 + that
    stencil's still-water worst-case excess), s: an estimate of the optimum from below, not a
    proof (in a current or near the pitch limit a stencil's excess can be larger)."""
    remaining_error: float
    """``max(0, 1 - lower_estimate / time)``: the stated remaining error of the reference."""
    rate_limited: dict[str, float | bool] | None = None
    """Replay of the path with the task's rate-limited vehicle (time, success, collision,
    min_clearance); ``None`` for a point-mass task."""
    tubes: list[LatticeRecord] = field(default_factory=list)
    """The tube lattices, coarse to fine: each at half the cell of the level before it, within
    its radius (``config["tubes"]``) of that level's path (its time bounds the full lattice's
    of that cell from above; ``nodes`` counts the tube's)."""
    seconds: dict[str, float] = field(default_factory=dict)
    """Wall-clock seconds per stage."""
    config: dict[str, Any] = field(default_factory=dict)
    """The arguments of :func:`reference_time` that produced it (cells, stencils, margin,
    spacing), for a cache to compare with."""
    version: int = REFERENCE_VERSION

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-serialisable dict (``inf`` becomes ``None``)."""

        def clean(v: Any) -> Any:
            if isinstance(v, float) and not math.isfinite(v):
                return None
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            if isinstance(v, (list, tuple)):
                return [clean(x) for x in v]
            if isinstance(v, (np.floating, np.integer, np.bool_)):
                return clean(v.item())
            return v

        return clean(asdict(self))

    def to_json(self) -> str:
        """JSON text of :meth:`to_dict`."""
        return json.dumps(self.to_dict(), indent=1, allow_nan=False)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ReferenceResult:
        """Inverse of :meth:`to_dict`."""

        def num(v: Any) -> float:
            return math.inf if v is None else float(v)

        d = dict(data)
        d["lattice"] = [LatticeRecord(**{**r, "time": num(r["time"])}) for r in data["lattice"]]
        d["tubes"] = [LatticeRecord(**{**r, "time": num(r["time"])}) for r in d.get("tubes", [])]
        for key in ("time", "path_time", "shortcut_time", "lower_estimate", "min_clearance"):
            d[key] = num(d[key])
        d["start"] = tuple(d["start"])
        d["goal"] = tuple(d["goal"])
        d["waypoints"] = [tuple(w) for w in d["waypoints"]]
        return cls(**d)

    def lattice_time(self, cell: float, stencil: int) -> float:
        """Lattice time of one variant, s."""
        for r in self.lattice:
            if math.isclose(r.cell, cell) and r.stencil == stencil:
                return r.time
        raise KeyError(f"no lattice variant cell={cell}, stencil={stencil}")


def reference_time(
    task: Task,
    scene: Scene | None = None,
    *,
    cells: Sequence[float] = DEFAULT_CELLS,
    stencils: Sequence[int] = DEFAULT_STENCILS,
    margin: float = 0.1,
    spacing: float = 1.5,
    tubes: Sequence[float] = lat_mod.TUBES,
) -> ReferenceResult:
    """The time-optimal reference of one scene: lattice search, then refinement (SPEC 6).

    A pure function of its arguments. Every (cell, stencil) lattice is searched, then the tube
    lattices (:func:`~auvbench.baselines.reference.lattice.search_lattices`); the finest path is
    shortcut and optimised; the candidates are flown through the env's physics core and one is
    chosen (:mod:`~auvbench.baselines.reference.flight`): its point-mass replay time is the
    reference.

    :param task: the task (vehicle speed and pitch limit, dt, goal tolerance, domain box).
    :param scene: the scene (default: the paper-exact scene, ``randomize=False``).
    :param cells: lattice cell sizes, m.
    :param stencils: stencils, each 26 or 98.
    :param margin: clearance margin, m (capped at half the start's and the goal's clearance).
    :param spacing: the shortcut path is split into segments no longer than this before the
        waypoint optimisation, m.
    :param tubes: radii of the tube lattices searched after the cells for the path to refine
        (see :func:`~auvbench.baselines.reference.lattice.search_lattices`), m (empty: refine
        the finest cell's path).
    :return: the result.
    :raises ValueError: a task with non-zero heave (the reference assumes w = 0).
    """
    if task.heave != 0.0:
        raise ValueError("reference_time assumes heave = 0 (the paper's vehicle)")
    if scene is None:
        scene = task.replace(randomize=False).sample(np.random.default_rng(0))
    config = {
        "cells": [float(c) for c in cells],
        "stencils": [int(s) for s in stencils],
        "margin": float(margin),
        "spacing": float(spacing),
        "tubes": [float(r) for r in tubes],
    }
    t_all = time.perf_counter()
    low, high = np.asarray(task.domain_low), np.asarray(task.domain_high)
    ends = signed_distance(scene.packed, np.asarray([scene.start, scene.goal]))
    margin = float(min(margin, 0.5 * ends.min()))
    run = lat_mod.search_lattices(
        scene, low, high, cells, stencils, task.speed, task.max_pitch, margin,
        task.episode_time_limit(scene), tubes,
    )  # fmt: skip
    seconds = {"lattice": time.perf_counter() - t_all}
    if run.path is None:
        failed = _failed(task, scene, margin, run)
        failed.seconds = {**seconds, "total": time.perf_counter() - t_all}
        failed.config = config
        return failed
    refined = refine_path(scene, run.path, task.speed, task.max_pitch, margin, low, high, spacing)
    seconds.update(refined.seconds)
    t0 = time.perf_counter()
    flights = fly(task, scene, refined.candidates, refined.zermelo)
    pick = flights.pick()
    seconds["replay"] = time.perf_counter() - t0
    seconds["total"] = time.perf_counter() - t_all
    result = _result(task, scene, margin, run, refined.shortcut_time, flights, pick)
    result.seconds, result.config = seconds, config
    return result


def _result(
    task: Task,
    scene: Scene,
    margin: float,
    run: lat_mod.LatticeRun,
    shortcut_time: float,
    flights: Flights,
    pick: int,
) -> ReferenceResult:
    """The result of a scene whose lattices reached the goal: path ``pick`` of ``flights``."""
    ref_time = flights.point_time(pick)
    lower, remaining = _stated_error(run, ref_time)
    return ReferenceResult(
        **_scene_fields(task, scene, margin, run),
        time=ref_time,
        success=math.isfinite(ref_time),
        min_clearance=float(flights.outcome(pick, flights.point)["min_clearance"]),
        path_time=flights.zermelo[pick],
        shortcut_time=shortcut_time,
        tubes=run.tubes,
        waypoints=[tuple(map(float, w)) for w in flights.paths[pick]],
        lower_estimate=lower,
        remaining_error=remaining,
        rate_limited=flights.outcome(pick, flights.rate) if flights.rate else None,
    )


def _stated_error(run: lat_mod.LatticeRun, ref_time: float) -> tuple[float, float]:
    """``(lower_estimate, remaining_error)``: the smallest time of the largest stencil on the
    finest cell and the tubes, discounted by that stencil's still-water worst case, and
    ``max(0, 1 - lower / time)``."""
    finest = min(r.cell for r in run.records)
    size = max(r.stencil for r in run.records)
    tops = [r for r in run.records if r.cell == finest and r.stencil == size]
    lower = min(r.time for r in tops + run.tubes) / (1.0 + STILL_WATER_BIAS[size])
    remaining = max(0.0, 1.0 - lower / ref_time) if math.isfinite(ref_time) else 1.0
    return float(lower), float(remaining)


def _failed(task: Task, scene: Scene, margin: float, run: lat_mod.LatticeRun) -> ReferenceResult:
    """The result when no lattice path reaches the goal within the horizon."""
    return ReferenceResult(
        **_scene_fields(task, scene, margin, run),
        time=math.inf,
        success=False,
        min_clearance=math.inf,
        path_time=math.inf,
        shortcut_time=math.inf,
        waypoints=[],
        lower_estimate=0.0,
        remaining_error=1.0,
    )


def _scene_fields(task: Task, scene: Scene, margin: float, run: lat_mod.LatticeRun) -> dict:
    """The fields of a result that the task, the scene and the lattices give, whether a path
    was found or not."""
    return {
        "task": task.name,
        "start": scene.start,
        "goal": scene.goal,
        "speed": task.speed,
        "margin": margin,
        "lattice": run.records,
        "max_current_speed": run.max_current_speed,
        "fifo": bool(task.speed > run.max_current_speed),
    }


class ReferencePlanner(Planner):
    """The time-optimal reference as a planner: it replays the refined path in the env.

    At ``reset`` it computes (or takes) the reference of the episode's scene; ``act`` aims at the
    next waypoint with velocity synthesis against the current at the step's predicted midpoint
    (it knows the field) and the shared steering law, exactly as
    :func:`~auvbench.baselines.reference.refine.simulate` does, so in the point-mass setting
    (``max_rate=None``) the env episode reproduces the reference time. With the default
    rate-limited vehicle it follows the same path, a little later, in the time of
    ``ReferenceResult.rate_limited`` (the path was chosen among those that vehicle flies, see
    :mod:`auvbench.baselines.reference.flight`).

    :param result: a precomputed :class:`ReferenceResult` to replay (its start and goal must
        match the scene's), e.g. loaded from the runs folder.
    :param config: keyword arguments of :func:`reference_time` used when no result is given
        (default: its defaults, so the planner's records are the full reference's).
    """

    name = "reference"

    def __init__(self, result: ReferenceResult | None = None, **config: Any) -> None:
        unknown = sorted(set(config) - {"cells", "stencils", "margin", "spacing", "tubes"})
        if unknown:
            raise TypeError(f"unknown ReferencePlanner argument(s) {unknown}")
        self.result = result
        self.config = dict(config)
        self._cache: dict[tuple[Task, Scene], ReferenceResult] = {}
        self.waypoints: FloatArray | None = None
        self._follower: Follower | None = None

    def reset(self, task: Task, seed: int | None = None, scene: Scene | None = None) -> None:
        """Compute (or look up) the reference of ``scene`` and restart at its first waypoint."""
        super().reset(task, seed, scene)
        if scene is None:
            if task.randomize:
                raise ValueError("ReferencePlanner needs the episode's scene for randomised tasks")
            scene = task.sample(np.random.default_rng(0))
            self.scene = scene
        result = self.result
        if result is not None:
            if not (
                np.allclose(result.start, scene.start) and np.allclose(result.goal, scene.goal)
            ):
                raise ValueError("the given ReferenceResult is for another scene")
        else:
            key = (task, scene)
            if key not in self._cache:
                self._cache[key] = reference_time(task, scene, **self.config)
            result = self._cache[key]
        if not result.waypoints:
            raise RuntimeError("the reference found no path for this scene")
        self.reference = result
        self.waypoints = np.asarray(result.waypoints, dtype=float)
        last = np.array([len(self.waypoints) - 1], dtype=np.int64)
        self._follower = Follower(self.waypoints[None], last, scene.current)

    def record(self) -> dict[str, Any]:
        """The reference of the episode's scene, as JSON data (cached in the run folder)."""
        return self.reference.to_dict()

    def act(self, observation: dict[str, np.ndarray], truth: VehicleTruth) -> np.ndarray:
        """Steer towards the next waypoint (reads the true state, current and time)."""
        if self._follower is None:
            raise ValueError("ReferencePlanner.act needs a reset first")
        st = np.asarray(truth.state, dtype=float)[None]
        cur = np.asarray(truth.current, dtype=float)[None]
        return self._follower.steer(st, cur, np.array([truth.time]), self.task)[0]
