"""Stage 2 of the reference: line-of-sight shortcuts, waypoint optimisation, env replay.

1. :func:`shortcut` pulls the lattice path taut by time-dependent line of sight: from each kept
   waypoint it jumps to the farthest later lattice node that a straight, clear segment reaches
   no later than the lattice path did (with FIFO travel times the rest of the path then arrives
   no later either), so the time never grows.
2. :func:`~auvbench.baselines.reference.optimise.optimise` moves the waypoints of the densified
   polyline to minimise its Zermelo travel time under the clearance and pitch constraints (see
   :mod:`auvbench.baselines.reference.optimise`); the result is accepted only if every segment
   then passes the exact tests, otherwise the shortcut path is kept. :func:`bow` gives it a
   start it can leave where the pitch limit blocks every shortcut (descents steeper than the
   limit). :func:`refine_path` runs both and returns the candidates.
3. :func:`simulate` flies waypoint paths in the environment: one episode per path through the
   package's one episode loop, :func:`~auvbench.envs.rollout.rollout`, on a vector env (its
   physics core, :func:`~auvbench.envs.kinematics.integrate` and the swept goal and collision
   tests), steered by :func:`follow_action`, the steering that
   :class:`~auvbench.baselines.reference.ReferencePlanner` uses in the env, so its travel time is
   the time that planner achieves: a feasible time, hence an upper bound on the optimum.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from auvbench.baselines.reference.common import (
    BoolArray,
    FloatArray,
    segment_time,
    segments_clear,
)
from auvbench.baselines.reference.kernels import synthesize_rows
from auvbench.baselines.reference.optimise import SUBSTEP, optimise_all
from auvbench.baselines.steering import steering_action
from auvbench.envs.current import CurrentField
from auvbench.envs.rollout import rollout
from auvbench.envs.sonar import Sonar
from auvbench.envs.tasks import Scene, Task
from auvbench.envs.truth import Truth
from auvbench.jit import dual

#: A waypoint is passed when the vehicle is within this distance of it, m (or past its plane).
SWITCH_RADIUS = 1e-3


def shortcut(
    scene: Scene,
    path: FloatArray,
    speed: float,
    max_pitch: float,
    margin: float,
) -> tuple[FloatArray, FloatArray]:
    """Time-dependent line-of-sight shortcutting of a lattice path.

    The lattice path is first re-timed with the shortcuts' own integration (substeps of
    ``SUBSTEP``), so that a shortcut along the path's own line compares equal, not by
    quadrature error.

    :param scene: the scene.
    :param path: (P, 3) lattice path from start to goal, m.
    :param speed: water speed V, m/s.
    :param max_pitch: pitch limit, rad.
    :param margin: clearance margin, m.
    :return: ``(waypoints (W, 3), arrival times (W,))``, a sub-sequence of ``path``.
    """
    path = np.asarray(path, dtype=float)
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    times = np.zeros(len(path))
    for k in range(len(path) - 1):
        n_sub = max(1, math.ceil(steps[k] / SUBSTEP))
        a, b = path[k : k + 1], path[k + 1 : k + 2]
        tau = segment_time(scene.current, a, b, times[k : k + 1], speed, max_pitch, n_sub)
        times[k + 1] = times[k] + tau[0]
    keep, t_keep = [0], [0.0]
    i, t = 0, 0.0
    last = len(path) - 1
    while i < last:
        j = np.arange(i + 1, last + 1)
        p0 = np.tile(path[i], (j.size, 1))
        p1 = path[j]
        n_sub = max(1, math.ceil(float(np.linalg.norm(p1[-1] - p0[0])) / SUBSTEP))
        n_sub = max(n_sub, math.ceil(float(np.linalg.norm(p1 - p0, axis=1).max()) / SUBSTEP))
        tau = segment_time(scene.current, p0, p1, np.full(j.size, t), speed, max_pitch, n_sub)
        ok = np.isfinite(tau) & (t + tau <= times[j] * (1.0 + 1e-6))
        ok[0] = np.isfinite(tau[0])
        cand = np.flatnonzero(ok)[::-1]
        clear = segments_clear(scene.packed, p0[cand], p1[cand], margin) if cand.size else cand
        hit = cand[np.asarray(clear, dtype=bool)]
        k = int(hit[0]) if hit.size else 0
        if not math.isfinite(tau[k]):
            # no shortcut, and the next lattice edge, integrated in substeps of SUBSTEP, meets
            # a point where synthesis is infeasible (or too steep) that the search's own one
            # midpoint substep stepped over: take the edge as the search timed it (the env
            # replay, simulate, is what decides whether the path is flyable)
            tau = segment_time(scene.current, path[i : i + 1], path[i + 1 : i + 2],
                               np.array([t]), speed, max_pitch, 1)  # fmt: skip
            if not math.isfinite(tau[0]):
                raise RuntimeError("lattice edge infeasible on re-integration")
            k = 0
        i, t = int(j[k]), t + float(tau[k])
        keep.append(i)
        t_keep.append(t)
    return path[keep], np.asarray(t_keep)


def bow(waypoints: FloatArray, max_pitch: float, spacing: float, side: float) -> FloatArray:
    """Densify a polyline and turn its too-steep segments into flyable circular-arc spirals.

    A straight segment steeper than the pitch limit has no feasible neighbour that is
    first-order better (bending it either way helps equally), so gradient-based optimisation
    cannot leave it. Each such segment is replaced by a descent at 98% of the limit whose
    horizontal projection is the circular arc through its ends, bulging to the ``side`` (+1 left,
    -1 right of its horizontal direction), long enough for that slope (central angle up to
    2 pi); pieces are equally long and no longer than ``spacing``.

    :param waypoints: (W, 3) polyline, m.
    :param max_pitch: pitch limit, rad.
    :param spacing: largest piece length, m.
    :param side: +1 or -1.
    :return: the new polyline, m.
    """
    out = [waypoints[:1]]
    slope = math.tan(0.98 * max_pitch)
    for a, b in zip(waypoints[:-1], waypoints[1:], strict=True):
        d = b - a
        chord = math.hypot(d[0], d[1])
        need = abs(d[2]) / slope  # horizontal length for the slope
        if need <= chord:
            n = max(1, math.ceil(float(np.linalg.norm(d)) / spacing))
            out.append(a + (np.arange(1, n + 1) / n)[:, None] * d)
            continue
        # Central angle phi of the arc of length `need` on the chord: need / chord =
        # (phi / 2) / sin(phi / 2), solved by bisection on (0, 2 pi).
        lo, hi = 1e-9, 2.0 * math.pi - 1e-9
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if (0.5 * mid) * chord < need * math.sin(0.5 * mid):
                lo = mid
            else:
                hi = mid
        phi = 0.5 * (lo + hi)
        radius = need / phi
        u = np.array([d[0], d[1]]) / chord if chord > 1e-9 else np.array([1.0, 0.0])
        left = side * np.array([-u[1], u[0]])
        # Circle centre from the chord's midpoint, on the bulge's far side for a major arc.
        mid_pt = a[:2] + 0.5 * chord * u
        centre = mid_pt - left * radius * math.cos(0.5 * phi)
        start_angle = np.arctan2(*(a[:2] - centre)[::-1])
        turn = -side if chord > 1e-9 else 1.0
        n = max(2, math.ceil(math.hypot(need, d[2]) / spacing))
        s = np.arange(1, n + 1) / n
        ang = start_angle + turn * phi * s
        xy = centre + radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        xy[-1] = b[:2]
        out.append(np.column_stack([xy, a[2] + s * d[2]]))
    return np.concatenate(out, axis=0)


@dataclass
class Refinement:
    """The candidate paths of stage 2 (:func:`refine_path`), each to be flown."""

    candidates: list[FloatArray]
    """Waypoint paths from start to goal, (W_i, 3) m: the shortcut path first, then the
    optimised ones."""
    zermelo: list[float]
    """Zermelo time of each candidate (the optimiser's objective), s."""
    shortcut_time: float
    """Zermelo time of the shortcut path, s."""
    seconds: dict[str, float]
    """Wall-clock seconds of the shortcuts and of the optimisation."""


def refine_path(
    scene: Scene,
    path: FloatArray,
    speed: float,
    max_pitch: float,
    margin: float,
    low: FloatArray,
    high: FloatArray,
    spacing: float,
) -> Refinement:
    """Shortcut a lattice path and optimise it (and, where the pitch limit blocks shortcuts, the
    pitch-free shortcut bent into spirals both ways).

    :param scene: the scene.
    :param path: (P, 3) lattice path from start to goal, m.
    :param speed: water speed V, m/s.
    :param max_pitch: pitch limit, rad.
    :param margin: clearance margin, m.
    :param low: (3,) lower corner of the domain box, m.
    :param high: (3,) upper corner, m.
    :param spacing: largest segment of the optimised polylines, m.
    :return: the candidates.
    """
    t0 = time.perf_counter()
    wps, wtimes = shortcut(scene, path, speed, max_pitch, margin)
    starts = [wps]
    # Where the pitch limit blocks shortcuts (a steep descent can only zigzag on the lattice),
    # also optimise from the shortcut path that ignores it; the optimiser enforces the limit.
    relaxed, _ = shortcut(scene, path, speed, None, margin)
    if len(relaxed) < len(wps):
        starts += [bow(relaxed, max_pitch, spacing, side) for side in (1.0, -1.0)]
    seconds = {"shortcut": time.perf_counter() - t0}
    t0 = time.perf_counter()
    paths, times = optimise_all(scene, starts, speed, max_pitch, margin, low, high, spacing)
    seconds["optimise"] = time.perf_counter() - t0
    return Refinement([wps, *paths], [float(wtimes[-1]), *times], float(wtimes[-1]), seconds)


# --------------------------------------------------------------------------------------------
# Following a waypoint path in the environment
# --------------------------------------------------------------------------------------------


@dual
def aim_rows(
    state: FloatArray, waypoints: FloatArray, target: NDArray[np.int64]
) -> tuple[FloatArray, NDArray[np.int64]]:
    """Move each vehicle's target waypoint on once it is passed, and aim at it.

    Waypoint k is passed when the vehicle is within ``SWITCH_RADIUS`` of it or beyond the plane
    through it perpendicular to the segment that leads to it; the last waypoint (the goal) is
    never passed. The aim points from the vehicle to its target; on the waypoint itself (only
    ever the goal, once the episode is over) along the segment; where that is zero too
    (coincident waypoints) along the vehicle's heading, so it is never zero.

    :param state: (N, 5) true states.
    :param waypoints: (N, W, 3) waypoints, m.
    :param target: (N,) current target indices (>= 1).
    :return: ``(unit aim directions (N, 3), new target indices (N,))``.
    """
    n, last = state.shape[0], waypoints.shape[1] - 1
    out = np.empty((n, 3))
    target = target.copy()
    for i in range(n):
        p = state[i, :3]
        k = target[i]
        while k < last:
            rel, u = p - waypoints[i, k], waypoints[i, k] - waypoints[i, k - 1]
            if (rel * u).sum() < 0.0 and np.sqrt((rel * rel).sum()) > SWITCH_RADIUS:
                break
            k += 1
        target[i] = k
        aim = waypoints[i, k] - p
        if not np.sqrt((aim * aim).sum()) > 1e-12:
            aim = waypoints[i, k] - waypoints[i, k - 1]
        if not np.sqrt((aim * aim).sum()) > 1e-12:
            ct = np.cos(state[i, 3])
            aim = np.array(
                [np.cos(state[i, 4]) * ct, np.sin(state[i, 4]) * ct, -np.sin(state[i, 3])]
            )
        out[i] = aim / np.sqrt((aim * aim).sum())
    return out, target


def follow_action(
    state: FloatArray,
    current: FloatArray,
    waypoints: FloatArray,
    target: np.ndarray,
    task: Task,
    field: CurrentField | None = None,
    time: FloatArray | None = None,
) -> tuple[np.ndarray, np.ndarray, BoolArray]:
    """The reference's steering: aim at the target waypoint with velocity synthesis.

    The desired ground direction points from the vehicle to its target waypoint
    (:func:`aim_rows`); velocity synthesis (eq. 6-7, the baselines' shared
    :func:`~auvbench.baselines.velocity_synthesis.synthesize` row by row, with its best effort
    when infeasible) turns it into the water-relative direction; the shared steering law turns
    that into the action (clipping the pitch to the limit). The reference knows the field in
    advance, so with ``field`` and ``time`` it synthesises against the current where the env's
    integrator will take it, at the step's predicted midpoint (two fixed-point passes), rather
    than against the current measured at the vehicle: in the jet's strong gradients that keeps
    the ground track on the segment.

    :param state: (N, 5) true states.
    :param current: (N, 3) current at the vehicles, m/s.
    :param waypoints: (N, W, 3) or (W, 3) waypoints, m.
    :param target: (N,) target indices.
    :param task: the task (vehicle limits, dt).
    :param field: the scene's current field (optional, see above).
    :param time: (N,) episode times, s (with ``field``).
    :return: ``(action (N, 2) float32, new targets (N,), synthesis feasible (N,))``.
    """
    state = np.ascontiguousarray(state, dtype=float)
    current = np.ascontiguousarray(current, dtype=float)
    pos = state[:, :3]
    wp = np.broadcast_to(waypoints, (len(pos), *np.shape(waypoints)[-2:]))
    d, target = aim_rows(state, np.ascontiguousarray(wp, dtype=float), target.astype(np.int64))
    v, feasible = synthesize_rows(d, current, task.speed)
    if field is not None and time is not None:
        half = 0.5 * task.dt
        for _ in range(2):
            c_mid = field.velocity(pos + half * (v + current), np.asarray(time) + half)
            v, feasible = synthesize_rows(d, np.ascontiguousarray(c_mid), task.speed)
    speed = np.linalg.norm(v, axis=1)
    v_dir = np.where(speed[:, None] > 0, v / np.maximum(speed, 1e-300)[:, None], d)
    vehicle = task.vehicle
    action = steering_action(state, v_dir, vehicle.max_change(task.dt), vehicle.max_pitch)
    return action.astype(np.float32), target, feasible


@dataclass
class Replay:
    """Outcome of flying waypoint paths through the env's physics core, one entry per path."""

    time: FloatArray
    """Episode time at the end (success, collision, leaving the domain or time limit), s."""
    success: BoolArray
    collision: BoolArray
    min_clearance: FloatArray
    """Smallest signed distance at the step ends, m."""
    path_length: FloatArray
    """Distance flown, m."""
    trajectories: list[FloatArray]
    """(T + 1, 3) positions per path (only when requested)."""


class Follower:
    """The reference's steering along waypoint paths, one per vehicle, with its targets.

    :meth:`steer` is :func:`follow_action` with each target kept at or before its path's last
    waypoint; :meth:`predict` makes it a :func:`~auvbench.envs.rollout.rollout` policy (what
    :func:`simulate` flies), and :class:`~auvbench.baselines.reference.ReferencePlanner` steers
    one vehicle with it in the env.

    :param waypoints: (N, W, 3) waypoint paths, m (shorter ones padded with their goal).
    :param last: (N,) index of each path's own last waypoint.
    :param field: the scene's current field (the reference knows it in advance).
    """

    uses_truth = True

    def __init__(self, waypoints: FloatArray, last: NDArray[np.int64], field: CurrentField) -> None:
        self.waypoints, self.last, self.field = waypoints, last, field
        self.target = np.ones(len(waypoints), dtype=np.int64)

    def steer(
        self, state: FloatArray, current: FloatArray, now: FloatArray, task: Task
    ) -> np.ndarray:
        """The actions (N, 2) float32 of :func:`follow_action` at true states ``state`` (N, 5),
        currents at the vehicles ``current`` (N, 3) and episode times ``now`` (N,); the targets
        move on."""
        action, target, _ = follow_action(
            state, current, self.waypoints, self.target, task, self.field, now
        )
        self.target = np.minimum(target, self.last)
        return action

    def predict(
        self, observation: object, state: object, starts: BoolArray, *_: object, truth: Truth
    ) -> tuple[np.ndarray, None]:
        """Rollout's ``predict``: :meth:`steer` on ``truth`` (a slot in ``starts`` aims at its
        waypoint 1 again)."""
        self.target[np.asarray(starts, dtype=bool)] = 1
        return self.steer(truth.state, truth.current, truth.time, truth.task), None


def simulate(
    task: Task,
    scene: Scene,
    waypoints: list[FloatArray],
    time_limit: float | None = None,
    record: bool = False,
) -> Replay:
    """Fly each waypoint path in the env: one :func:`~auvbench.envs.rollout.rollout` episode
    per path, all at once in the slots of one vector env (the steering of :class:`_Follower`).

    :param task: the task (its vehicle, dt and goal tolerance are used; the sonar is replaced
        by a single beam, which nothing here reads).
    :param scene: the scene.
    :param waypoints: paths, each (W_i, 3) from the start to the goal.
    :param time_limit: episode time limit, s (default: the task's).
    :param record: keep the trajectories.
    :return: the outcomes.
    """
    n = len(waypoints)
    width = max(len(w) for w in waypoints)
    # Pad shorter paths by repeating the goal (a repeated last waypoint is never reached).
    wp = np.stack([np.concatenate([w, np.repeat(w[-1:], width - len(w), 0)]) for w in waypoints])
    sim_task = task.replace(
        sonar=Sonar(n_azimuth=1, n_elevation=1),
        time_limit=time_limit if time_limit is not None else task.episode_time_limit(scene),
    )
    last = np.array([len(w) - 1 for w in waypoints], dtype=np.int64)
    follower = Follower(wp, last, scene.current)
    episodes = rollout(follower, sim_task, [0] * n, num_envs=n, scenes=[scene] * n)
    info = [e.info for e in episodes]
    return Replay(
        time=np.array([i["time"] for i in info], dtype=float),
        success=np.array([i["success"] for i in info], dtype=bool),
        collision=np.array([i["collision"] for i in info], dtype=bool),
        min_clearance=np.array([i["min_clearance"] for i in info], dtype=float),
        path_length=np.array([i["path_length"] for i in info], dtype=float),
        trajectories=[e.positions for e in episodes] if record else [],
    )
