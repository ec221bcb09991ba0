"""Stage 2 of the reference: line-of-sight shortcuts, waypoint optimisation, env replay.

1. :func:`shortcut` pulls the lattice path taut by time-dependent line of sight: from each kept
   waypoint it jumps to the farthest later lattice node that a straight, clear segment reaches
   no later than the lattice path did (with FIFO travel times the rest of the path then arrives
   no later either), so the time never grows.
2. :func:`optimise` moves the waypoints of the densified polyline to minimise its Zermelo travel
   time (:func:`~auvbench.baselines.reference.common.segment_time`, the midpoint rule of the
   env's integrator in its continuous form) under the clearance and pitch constraints, with
   L-BFGS-B on batched finite differences and quadratic penalties on the exact signed distance
   and on the pitch excess; the result is accepted only if every segment then passes the exact
   tests, otherwise the shortcut path is kept. :func:`bow` gives it a start it can leave where
   the pitch limit blocks every shortcut (descents steeper than the limit).
3. :func:`simulate` flies waypoint paths through the environment's own physics core
   (:class:`~auvbench.envs.physics.Batch`, i.e. :func:`~auvbench.envs.kinematics.integrate` and
   the swept goal and collision tests) with the same steering law that
   :class:`~auvbench.baselines.reference.ReferencePlanner` uses in the env, so its travel time is
   the time that planner achieves: a feasible time, hence an upper bound on the optimum.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from auvbench.baselines.reference.common import (
    BoolArray,
    FloatArray,
    pitch_limit,
    segment_march,
    segment_time,
    segments_clear,
)
from auvbench.baselines.reference.kernels import field_code, march_paths
from auvbench.baselines.steering import steering_action
from auvbench.baselines.velocity_synthesis import velocity_synthesis
from auvbench.envs.current import CurrentField
from auvbench.envs.obstacles import PackedObstacles, signed_distance
from auvbench.envs.physics import Batch
from auvbench.envs.sonar import Sonar
from auvbench.envs.tasks import Scene, Task

#: A waypoint is passed when the vehicle is within this distance of it, m (or past its plane).
SWITCH_RADIUS = 1e-3
#: Substep of the travel-time integration of the optimiser and the shortcuts, m.
SUBSTEP = 0.25
#: Current variation along a segment below which one substep integrates it, m/s.
UNIFORM_CURRENT = 0.01
#: Weight of the optimiser's pitch-limit penalty, s / (m/s)^2.
PITCH_WEIGHT = 1e3
#: The pitch penalty acts above ``(sin(max_pitch) - PITCH_BUFFER) V`` of vertical water speed.
PITCH_BUFFER = 1e-3
#: Spacing of the clearance samples of the optimiser's penalty, m.
PENALTY_SPACING = 0.05
#: The penalty acts below margin + this buffer, so that the optimum passes the exact test, m.
PENALTY_BUFFER = 3e-3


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
            raise RuntimeError("lattice edge infeasible on re-integration")
        i, t = int(j[k]), t + float(tau[k])
        keep.append(i)
        t_keep.append(t)
    return path[keep], np.asarray(t_keep)


def densify(waypoints: FloatArray, spacing: float) -> FloatArray:
    """Split every segment into equal pieces no longer than ``spacing``."""
    out = [waypoints[:1]]
    for a, b in zip(waypoints[:-1], waypoints[1:], strict=True):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / spacing))
        s = np.arange(1, n + 1)[:, None] / n
        out.append(a + s * (b - a))
    return np.concatenate(out, axis=0)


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


def path_time(
    field: CurrentField,
    waypoints: FloatArray,
    speed: float,
    max_pitch: float,
    n_sub: np.ndarray,
) -> tuple[FloatArray, FloatArray]:
    """Zermelo travel time of C polylines with W waypoints each, departing at t = 0.

    One call of the compiled :func:`~auvbench.baselines.reference.kernels.march_paths` for the
    project's current fields, a loop of :func:`segment_march` over the segments otherwise.

    :param field: current field.
    :param waypoints: (C, W, 3), m.
    :param speed: water speed V, m/s.
    :param max_pitch: pitch limit, rad.
    :param n_sub: (W - 1,) substeps per segment.
    :return: ``(times (C,), pitch excess (C, W - 1))``: times as if pitch were unlimited
        (``inf`` where synthesis is infeasible), and each segment's largest pitch-limit excess
        (see :func:`~auvbench.baselines.reference.common.segment_march`; feasible where <= 0).
    """
    code = field_code(field)
    if code is not None:
        limit = math.inf if max_pitch is None else pitch_limit(speed, max_pitch)
        steps = np.asarray(n_sub, dtype=np.int64)
        wps = np.ascontiguousarray(waypoints, dtype=float)
        return march_paths(wps, steps, speed, limit, code.kind, code.uniform, code.jet)
    c, w = waypoints.shape[:2]
    t = np.zeros(c)
    excess = np.empty((c, w - 1))
    for k in range(w - 1):
        tau, excess[:, k] = segment_march(
            field, waypoints[:, k], waypoints[:, k + 1], t, speed, max_pitch, int(n_sub[k])
        )
        t = t + tau
    return t, excess


def feasible_time(
    field: CurrentField, waypoints: FloatArray, speed: float, max_pitch: float, n_sub: np.ndarray
) -> float:
    """Zermelo time of one polyline (W, 3) with the pitch limit enforced (``inf`` if broken)."""
    t, excess = path_time(field, waypoints[None], speed, max_pitch, n_sub)
    return float(t[0]) if np.all(excess <= 0.0) else math.inf


def substeps(field: CurrentField, waypoints: FloatArray, speed: float) -> np.ndarray:
    """Substeps per segment for :func:`path_time`: one where the current is uniform along the
    segment over its nominal travel (within ``UNIFORM_CURRENT`` m/s), else ``SUBSTEP`` long.

    :param field: current field.
    :param waypoints: (W, 3) polyline, m.
    :param speed: water speed V, m/s (for the nominal times).
    :return: (W - 1,) int substeps.
    """
    seg = np.diff(waypoints, axis=0)
    length = np.linalg.norm(seg, axis=1)
    t_start = np.concatenate([[0.0], np.cumsum(length)[:-1]]) / speed
    s = np.linspace(0.0, 1.0, 6)
    pts = waypoints[:-1, None, :] + s[None, :, None] * seg[:, None, :]
    ts = t_start[:, None] + s[None, :] * (length / speed)[:, None]
    c = field.velocity(pts.reshape(-1, 3), ts.ravel()).reshape(len(seg), len(s), 3)
    spread = np.linalg.norm(c - c[:, :1], axis=2).max(axis=1)
    fine = np.maximum(1, np.ceil(length / SUBSTEP)).astype(np.int64)
    return np.where(spread < UNIFORM_CURRENT, 1, fine)


@dataclass
class _Penalty:
    """Quadratic clearance penalty on fixed sample points of each segment."""

    packed: PackedObstacles
    level: float
    weight: float
    s: FloatArray  # (K,) parameters of the samples along their segment
    seg: np.ndarray  # (K,) segment of each sample

    def __call__(self, x: FloatArray) -> tuple[float, FloatArray]:
        a, b = x[self.seg], x[self.seg + 1]
        p = a + self.s[:, None] * (b - a)
        viol = self.level - signed_distance(self.packed, p)
        grad = np.zeros_like(x)
        bad = viol > 0
        if not bad.any():
            return 0.0, grad
        pb, vb = p[bad], viol[bad]
        eps = 1e-6
        steps = np.concatenate([np.eye(3), -np.eye(3)]) * eps
        sd = signed_distance(self.packed, (pb[:, None, :] + steps[None]).reshape(-1, 3))
        sd = sd.reshape(len(pb), 6)
        nabla = (sd[:, :3] - sd[:, 3:]) / (2 * eps)
        gp = (-2.0 * self.weight * vb)[:, None] * nabla  # d penalty / d point
        sb, kb = self.s[bad], self.seg[bad]
        np.add.at(grad, kb, (1.0 - sb)[:, None] * gp)
        np.add.at(grad, kb + 1, sb[:, None] * gp)
        return float(self.weight * np.sum(vb * vb)), grad


def optimise(
    scene: Scene,
    waypoints: FloatArray,
    speed: float,
    max_pitch: float,
    margin: float,
    low: FloatArray,
    high: FloatArray,
    spacing: float = 1.5,
    max_iter: int = 60,
) -> tuple[FloatArray, float, int]:
    """Minimise the Zermelo time of the polyline over its interior waypoints, keeping clearance.

    :param scene: the scene.
    :param waypoints: (W, 3) waypoints from start to goal (e.g. the shortcut path), m.
    :param speed: water speed V, m/s.
    :param max_pitch: pitch limit, rad.
    :param margin: clearance margin, m.
    :param low: (3,) lower corner of the domain box, m.
    :param high: (3,) upper corner, m.
    :param spacing: the path is first split into segments no longer than this, m.
    :param max_iter: L-BFGS-B iterations per round.
    :return: ``(waypoints, Zermelo time, evaluations)``; the input path when nothing better
        passes the exact clearance and pitch tests (its time ``inf`` if it fails them itself).
    """
    x0 = densify(np.asarray(waypoints, dtype=float), spacing)
    w = len(x0)
    lengths = np.linalg.norm(np.diff(x0, axis=0), axis=1)
    field_ = scene.current
    n_sub = substeps(field_, x0, speed)
    has_obstacles = scene.packed.num_spheres + scene.packed.num_boxes > 0

    def clear(x: FloatArray) -> bool:
        return not has_obstacles or bool(
            np.all(segments_clear(scene.packed, x[:-1], x[1:], margin))
        )

    base_time = feasible_time(field_, x0, speed, max_pitch, n_sub) if clear(x0) else math.inf
    if w <= 2:
        return x0, base_time, 1
    n_s = np.maximum(2, np.ceil(lengths / PENALTY_SPACING)).astype(np.int64)
    seg = np.repeat(np.arange(w - 1), n_s)
    s = np.concatenate([(np.arange(k) + 0.5) / k for k in n_s])
    penalty = _Penalty(scene.packed, margin + PENALTY_BUFFER, 1e3, s, seg)
    eps = 1e-6
    nv = 3 * (w - 2)
    steps = np.eye(nv) * eps
    evals = 0
    lo = np.tile(np.asarray(low, dtype=float) + 1e-6, w - 2)
    hi = np.tile(np.asarray(high, dtype=float) - 1e-6, w - 2)

    def full(v: FloatArray) -> FloatArray:
        x = x0.copy()
        x[1:-1] = v.reshape(-1, 3)
        return x

    def fun(v: FloatArray) -> tuple[float, FloatArray]:
        nonlocal evals
        evals += 1
        cands = np.concatenate([v[None], v[None] + steps], axis=0)
        xs = np.broadcast_to(x0, (len(cands), w, 3)).copy()
        xs[:, 1:-1] = cands.reshape(len(cands), w - 2, 3)
        t, excess = path_time(field_, xs, speed, max_pitch, n_sub)
        # The pitch limit enters as a smooth penalty, aimed a little inside the limit.
        over = np.maximum(excess + PITCH_BUFFER * speed, 0.0)
        t = t + pitch_weight * np.sum(over * over, axis=1)
        if not np.isfinite(t[0]):
            return 1e6, np.zeros(nv)
        grad = np.where(np.isfinite(t[1:]), (t[1:] - t[0]) / eps, 0.0)
        val = float(t[0])
        if has_obstacles:
            pv, pg = penalty(xs[0])
            val += pv
            grad = grad + pg[1:-1].ravel()
        return val, grad

    best, best_time = x0, base_time
    pitch_weight = PITCH_WEIGHT
    v = x0[1:-1].ravel()
    for _ in range(3):
        n_sub = substeps(field_, full(v), speed)
        res = minimize(
            fun,
            v,
            jac=True,
            method="L-BFGS-B",
            bounds=list(zip(lo, hi, strict=True)),
            options={"maxiter": max_iter, "maxfun": 2 * max_iter, "ftol": 1e-12, "gtol": 1e-7},
        )
        v = res.x
        x = full(v)
        t = feasible_time(field_, x, speed, max_pitch, n_sub)
        if math.isfinite(t) and clear(x):
            if t < best_time:
                best, best_time = x, t
            break
        penalty.weight *= 10.0
        penalty.level += PENALTY_BUFFER
        pitch_weight *= 10.0
    return best, best_time, evals


@dataclass
class Refinement:
    """The candidate paths of stage 2 (:func:`refine_path`), each to be flown."""

    candidates: list[FloatArray]
    """Waypoint paths from start to goal, (W_i, 3) m: the shortcut path first, then the
    optimised ones."""
    zermelo: list[float]
    """Zermelo time of each candidate (the optimiser's objective), s."""
    starts: list[FloatArray]
    """The optimiser's start paths (the shortcut path, and the spirals where built)."""
    sources: list[int]
    """Index in :attr:`starts` of each candidate's start (the shortcut path's own is 0)."""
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
    paths, times, sources = [wps], [float(wtimes[-1])], [0]
    for i, start in enumerate(starts):
        x, t_x = optimise_all(scene, [start], speed, max_pitch, margin, low, high, spacing)
        paths += x
        times += t_x
        sources += [i] * len(x)
    seconds["optimise"] = time.perf_counter() - t0
    return Refinement(paths, times, starts, sources, float(wtimes[-1]), seconds)


def optimise_all(
    scene: Scene,
    starts: list[FloatArray],
    speed: float,
    max_pitch: float,
    margin: float,
    low: FloatArray,
    high: FloatArray,
    spacing: float,
) -> tuple[list[FloatArray], list[float]]:
    """:func:`optimise` from each start; the results that pass the exact tests and their
    Zermelo times."""
    paths, times = [], []
    for start in starts:
        x, t_x, _ = optimise(scene, start, speed, max_pitch, margin, low, high, spacing)
        if math.isfinite(t_x):
            paths.append(x)
            times.append(t_x)
    return paths, times


# --------------------------------------------------------------------------------------------
# Following a waypoint path in the environment
# --------------------------------------------------------------------------------------------


def advance_targets(position: FloatArray, waypoints: FloatArray, target: np.ndarray) -> np.ndarray:
    """Move each vehicle's target waypoint on once it is passed.

    Waypoint k is passed when the vehicle is within ``SWITCH_RADIUS`` of it or beyond the plane
    through it perpendicular to the segment that leads to it; the last waypoint (the goal) is
    never passed.

    :param position: (N, 3) vehicle positions, m.
    :param waypoints: (N, W, 3) or (W, 3) waypoints, m.
    :param target: (N,) current target indices (>= 1).
    :return: (N,) new target indices.
    """
    wp = np.broadcast_to(waypoints, (len(position), *np.shape(waypoints)[-2:]))
    last = wp.shape[1] - 1
    target = target.copy()
    rows = np.arange(len(position))
    for _ in range(last):
        k = target
        q = wp[rows, k]
        u = q - wp[rows, k - 1]
        passed = (np.einsum("ij,ij->i", position - q, u) >= 0.0) | (
            np.linalg.norm(position - q, axis=1) <= SWITCH_RADIUS
        )
        move = passed & (k < last)
        if not move.any():
            break
        target = np.where(move, k + 1, k)
    return target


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

    The desired ground direction points from the vehicle to its target waypoint; velocity
    synthesis (eq. 6-7, the baselines' shared
    :func:`~auvbench.baselines.velocity_synthesis.velocity_synthesis`, with its best effort when
    infeasible) turns it into the water-relative direction; the shared steering law turns that
    into the action (clipping the pitch to the limit). The reference knows the field in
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
    pos = state[:, :3]
    target = advance_targets(pos, waypoints, target)
    wp = np.broadcast_to(waypoints, (len(pos), *np.shape(waypoints)[-2:]))
    rows = np.arange(len(pos))
    aim = wp[rows, target] - pos
    # On the waypoint itself (only ever the goal, once the episode is over) aim along the segment;
    # where that is zero too (coincident waypoints) hold the vehicle's heading, never zero.
    seg = wp[rows, target] - wp[rows, target - 1]
    theta, psi = state[:, 3], state[:, 4]
    heading = np.stack(
        [np.cos(psi) * np.cos(theta), np.sin(psi) * np.cos(theta), -np.sin(theta)], axis=1
    )
    aim = np.where(np.linalg.norm(aim, axis=1)[:, None] > 1e-12, aim, seg)
    aim = np.where(np.linalg.norm(aim, axis=1)[:, None] > 1e-12, aim, heading)
    d = aim / np.linalg.norm(aim, axis=1)[:, None]
    v, feasible = velocity_synthesis(d, current, task.speed)
    if field is not None and time is not None:
        half = 0.5 * task.dt
        for _ in range(2):
            c_mid = field.velocity(pos + half * (v + current), np.asarray(time) + half)
            v, feasible = velocity_synthesis(d, c_mid, task.speed)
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


def simulate(
    task: Task,
    scene: Scene,
    waypoints: list[FloatArray],
    time_limit: float | None = None,
    record: bool = False,
) -> Replay:
    """Fly each waypoint path through :class:`~auvbench.envs.physics.Batch` (one slot each).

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
    batch = Batch.start(sim_task, [scene] * n, [np.random.default_rng(0) for _ in range(n)])
    target = np.ones(n, dtype=np.int64)
    last = np.array([len(w) - 1 for w in waypoints])
    running = np.ones(n, dtype=bool)
    out_time = np.zeros(n)
    traj = [[batch.state[i, :3].copy()] for i in range(n)] if record else []
    success = np.zeros(n, dtype=bool)
    collision = np.zeros(n, dtype=bool)
    clearance = np.zeros(n)
    length = np.zeros(n)
    while running.any():
        action, target, _ = follow_action(
            batch.state, batch.current_here, wp, target, sim_task, scene.current, batch.time
        )
        target = np.minimum(target, last)
        result = batch.step(action.astype(np.float64))
        done = (result.terminated | result.truncated) & running
        if record:
            for i in np.flatnonzero(running):
                traj[i].append(batch.state[i, :3].copy())
        # Finished slots keep being stepped with the others; their outcome is frozen here.
        out_time[done] = batch.time[done]
        success[done] = batch.success[done]
        collision[done] = batch.collision[done]
        clearance[done] = batch.min_clearance[done]
        length[done] = batch.path_length[done]
        running &= ~done
    return Replay(
        time=out_time,
        success=success,
        collision=collision,
        min_clearance=clearance,
        path_length=length,
        trajectories=[np.asarray(t) for t in traj],
    )
