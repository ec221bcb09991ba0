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
from auvbench.baselines.reference.refine import (
    bow,
    follow_action,
    optimise,
    shortcut,
    simulate,
)
from auvbench.envs.obstacles import signed_distance
from auvbench.envs.tasks import Scene, Task

#: Version of the result format and of the algorithm (a cache keyed on it stays valid).
REFERENCE_VERSION = 1
#: Worst-case relative excess of a stencil's path length over the straight line in still water
#: (:func:`auvbench.baselines.reference.lattice.stencil_bias` over 4000 directions).
STILL_WATER_BIAS = {26: 0.1281, 98: 0.0494}


@dataclass
class LatticeRecord:
    """One lattice variant of a reference run."""

    cell: float
    """Cell size, m."""
    stencil: int
    """Edge directions (26 or 98)."""
    time: float
    """Earliest arrival on the lattice, s (``inf``: unreachable)."""
    expanded: int
    """Node expansions."""
    nodes: int
    """Lattice nodes."""
    seconds: float
    """Wall-clock time of this variant (clearances, heuristic, search), s."""


@dataclass
class ReferenceResult:
    """Outcome of :func:`reference_time`; ``to_dict`` / ``from_dict`` round-trip through JSON.

    ``time`` is the reference ("physical limit"): the travel time of the refined path flown by
    the point-mass vehicle through the env's physics core, a feasible time and so an upper bound
    on the optimum. The lattice times at each cell size and stencil show how far the discrete
    search is from it.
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
    """Lattice variants, coarse to fine."""
    waypoints: list[tuple[float, float, float]]
    """Refined path from start to goal, m."""
    max_current_speed: float
    """Largest sampled current speed over the domain and the horizon, m/s."""
    fifo: bool
    """Vehicle faster than the current everywhere (label setting exact on each lattice)."""
    lower_estimate: float
    """Lattice time of the finest cell and largest stencil / (1 + that stencil's still-water
    worst-case excess), s: an estimate of the optimum from below, not a proof (in a current or
    near the pitch limit a stencil's excess can be larger)."""
    remaining_error: float
    """``max(0, 1 - lower_estimate / time)``: the stated remaining error of the reference."""
    rate_limited: dict[str, float | bool] | None = None
    """Replay with the task's rate-limited vehicle (time, success, collision, min_clearance)."""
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
    cells: Sequence[float] = (0.5, 0.25),
    stencils: Sequence[int] = (26, 98),
    margin: float = 0.1,
    spacing: float = 1.5,
) -> ReferenceResult:
    """The time-optimal reference of one scene: lattice search, then refinement (SPEC 6).

    A pure function of its arguments. Each (cell, stencil) lattice is searched (coarse cells
    first, so a coarse time bounds the finer search's heuristic); the best path of the finest
    cell is shortcut and optimised; the optimised path is flown through the env's physics core
    by the point-mass vehicle (``max_rate=None``) and its time is the reference.

    :param task: the task (vehicle speed and pitch limit, dt, goal tolerance, domain box).
    :param scene: the scene (default: the paper-exact scene, ``randomize=False``).
    :param cells: lattice cell sizes, m.
    :param stencils: stencils, each 26 or 98.
    :param margin: clearance margin, m (capped at half the start's and the goal's clearance).
    :param spacing: the shortcut path is split into segments no longer than this before the
        waypoint optimisation, m.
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
    }
    seconds: dict[str, float] = {}
    t_all = time.perf_counter()
    speed, max_pitch = task.speed, task.max_pitch
    horizon = task.episode_time_limit(scene)
    low, high = np.asarray(task.domain_low), np.asarray(task.domain_high)
    ends = signed_distance(scene.packed, np.asarray([scene.start, scene.goal]))
    margin = float(min(margin, 0.5 * ends.min()))

    t0 = time.perf_counter()
    coarse = lat_mod.coarse_grids(scene, low, high, horizon)
    seconds["coarse"] = time.perf_counter() - t0
    records: list[LatticeRecord] = []
    best_paths: dict[float, tuple[float, FloatArray]] = {}
    previous: dict[int, float] = {}
    t_lat = time.perf_counter()
    for cell in sorted(cells, reverse=True):
        t0 = time.perf_counter()
        lattice = lat_mod.Lattice(scene, low, high, cell, margin, coarse)
        setup = time.perf_counter() - t0
        for size in sorted(stencils, reverse=True):
            t0 = time.perf_counter()
            offsets = lat_mod.stencil(size)
            reach = cell * float(np.linalg.norm(offsets, axis=1).max())
            cap = min(horizon, 1.01 * previous.get(size, math.inf))
            h = lat_mod.heuristic(lattice, offsets, speed, cap, reach)
            t_goal, idx, _, expanded = lat_mod.search(lattice, size, speed, max_pitch, horizon, h)
            previous[size] = t_goal
            records.append(
                LatticeRecord(
                    cell, size, t_goal, expanded, lattice.size, time.perf_counter() - t0 + setup
                )
            )
            setup = 0.0
            if math.isfinite(t_goal) and t_goal < best_paths.get(cell, (math.inf,))[0]:
                pos = lattice.positions(np.maximum(idx, 0))
                pos[idx < 0] = scene.goal
                best_paths[cell] = (t_goal, pos)
    seconds["lattice"] = time.perf_counter() - t_lat
    fifo = speed > coarse.max_speed

    finest = min(cells)
    if finest not in best_paths:
        failed = _failed(task, scene, speed, margin, records, coarse.max_speed, fifo, seconds)
        failed.config = config
        return failed
    path = best_paths[finest][1]
    t0 = time.perf_counter()
    wps, wtimes = shortcut(scene, path, speed, max_pitch, margin)
    starts = [wps]
    # Where the pitch limit blocks shortcuts (a steep descent can only zigzag on the lattice),
    # also optimise from the shortcut path that ignores it; the optimiser enforces the limit.
    relaxed, _ = shortcut(scene, path, speed, None, margin)
    if len(relaxed) < len(wps):
        starts += [bow(relaxed, max_pitch, spacing, side) for side in (1.0, -1.0)]
    seconds["shortcut"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    candidates, zermelo = [wps], [float(wtimes[-1])]
    for start in starts:
        x, t_x, _ = optimise(scene, start, speed, max_pitch, margin, low, high, spacing)
        if math.isfinite(t_x):
            candidates.append(x)
            zermelo.append(t_x)
    seconds["optimise"] = time.perf_counter() - t0

    # Every candidate is flown through the env's physics core; the fastest success is the
    # reference (the optimised path unless its replay is slower or fails).
    t0 = time.perf_counter()
    replay = simulate(task.replace(max_rate=None), scene, candidates)
    ok = replay.success & ~replay.collision
    pick = int(np.argmin(np.where(ok, replay.time, np.inf)))
    final = candidates[pick]
    rate = None
    if task.max_rate is not None:
        r = simulate(task, scene, [final])
        rate = {
            "time": float(r.time[0]),
            "success": bool(r.success[0]),
            "collision": bool(r.collision[0]),
            "min_clearance": float(r.min_clearance[0]),
        }
    seconds["replay"] = time.perf_counter() - t0
    seconds["total"] = time.perf_counter() - t_all

    ref_time = float(replay.time[pick]) if ok[pick] else math.inf
    # The finest cell's largest stencil, discounted by that stencil's still-water worst case.
    top = max((r for r in records if r.cell == finest), key=lambda r: r.stencil)
    lower = top.time / (1.0 + STILL_WATER_BIAS[top.stencil])
    remaining = max(0.0, 1.0 - lower / ref_time) if math.isfinite(ref_time) else 1.0
    return ReferenceResult(
        task=task.name,
        start=scene.start,
        goal=scene.goal,
        speed=speed,
        margin=margin,
        time=ref_time,
        success=bool(ok[pick]),
        min_clearance=float(replay.min_clearance[pick]),
        path_time=zermelo[pick],
        shortcut_time=float(wtimes[-1]),
        lattice=records,
        waypoints=[tuple(map(float, w)) for w in final],
        max_current_speed=coarse.max_speed,
        fifo=bool(fifo),
        lower_estimate=float(lower),
        remaining_error=float(remaining),
        rate_limited=rate,
        seconds=seconds,
        config=config,
    )


def _failed(
    task: Task,
    scene: Scene,
    speed: float,
    margin: float,
    records: list[LatticeRecord],
    max_speed: float,
    fifo: bool,
    seconds: dict[str, float],
) -> ReferenceResult:
    """The result when no lattice path reaches the goal within the horizon."""
    return ReferenceResult(
        task=task.name,
        start=scene.start,
        goal=scene.goal,
        speed=speed,
        margin=margin,
        time=math.inf,
        success=False,
        min_clearance=math.inf,
        path_time=math.inf,
        shortcut_time=math.inf,
        lattice=records,
        waypoints=[],
        max_current_speed=max_speed,
        fifo=fifo,
        lower_estimate=0.0,
        remaining_error=1.0,
        seconds=seconds,
    )


class ReferencePlanner(Planner):
    """The time-optimal reference as a planner: it replays the refined path in the env.

    At ``reset`` it computes (or takes) the reference of the episode's scene; ``predict`` aims at
    the next waypoint with velocity synthesis against the current at the step's predicted
    midpoint (it knows the field) and the shared steering law, exactly as
    :func:`~auvbench.baselines.reference.refine.simulate` does, so in the point-mass setting
    (``max_rate=None``) the env episode reproduces the reference time. With the default
    rate-limited vehicle it follows the same path, a little later (docs/paper-notes.md).

    :param result: a precomputed :class:`ReferenceResult` to replay (its start and goal must
        match the scene's), e.g. loaded from the runs folder.
    :param config: keyword arguments of :func:`reference_time` used when no result is given
        (default: the 98-direction lattices only; the 0.25 m one is what the reference refines,
        the 0.5 m one bounds its heuristic, so the path is the full reference's).
    """

    name = "reference"

    def __init__(self, result: ReferenceResult | None = None, **config: Any) -> None:
        unknown = sorted(set(config) - {"cells", "stencils", "margin", "spacing"})
        if unknown:
            raise TypeError(f"unknown ReferencePlanner argument(s) {unknown}")
        self.result = result
        self.config = {"cells": (0.5, 0.25), "stencils": (98,), **config}
        self._cache: dict[tuple[Task, Scene], ReferenceResult] = {}
        self.waypoints: FloatArray | None = None
        self._target = np.ones(1, dtype=np.int64)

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
        self._target = np.ones(1, dtype=np.int64)

    def episode_record(self) -> dict[str, Any]:
        """The reference of the episode's scene, as JSON data (cached in the run folder)."""
        return self.reference.to_dict()

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
        info: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, Any]:
        """Steer towards the next waypoint (reads ``info`` keys state, current and time)."""
        if info is None or self.waypoints is None:
            raise ValueError("ReferencePlanner.predict needs the env's info and a reset")
        st = np.asarray(info["state"], dtype=float)[None]
        cur = np.asarray(info["current"], dtype=float)[None]
        now = np.array([float(info["time"])])
        action, self._target, _ = follow_action(
            st, cur, self.waypoints, self._target, self.task, self.scene.current, now
        )
        self._target = np.minimum(self._target, len(self.waypoints) - 1)
        return action[0], None
