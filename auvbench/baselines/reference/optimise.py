"""Waypoint optimisation of the reference (stage 2): the Zermelo time of a polyline, minimised.

:func:`optimise` moves the interior waypoints of the densified polyline to minimise its Zermelo
travel time (:func:`path_time`, the midpoint rule of the env's integrator in its continuous
form) under the clearance and pitch constraints, with L-BFGS-B and quadratic penalties on the
exact signed distance and on the pitch excess; the result is accepted only if every segment then
passes the exact tests.

The gradient (:class:`_Objective`) is the adjoint of the segment-by-segment march: the time of
segment ``k`` depends only on its two waypoints and its departure time ``t_k``, so one
sequential march gives every ``t_k``, one batched march of every segment at its own departure
(8 rows each: as is, each end moved by ``eps`` along each axis, departure moved by ``eps``) gives
every local forward difference, and ``lambda_k = dJ / dt_k`` follows backwards from
``lambda_{W-1} = 1``. That is two kernel calls per evaluation instead of a march of
``3 (W - 2) + 1`` perturbed polylines.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from auvbench.baselines.reference.common import (
    FloatArray,
    march_limit,
    segment_march,
    segment_march_rows,
    segments_clear,
)
from auvbench.baselines.reference.kernels import field_code, march_paths
from auvbench.envs.current import CurrentField
from auvbench.envs.obstacles import PackedObstacles, signed_distance
from auvbench.envs.tasks import Scene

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
#: Forward-difference step of the gradient, m and s.
FD_STEP = 1e-6


def densify(waypoints: FloatArray, spacing: float) -> FloatArray:
    """Split every segment into equal pieces no longer than ``spacing``."""
    out = [waypoints[:1]]
    for a, b in zip(waypoints[:-1], waypoints[1:], strict=True):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / spacing))
        s = np.arange(1, n + 1)[:, None] / n
        out.append(a + s * (b - a))
    return np.concatenate(out, axis=0)


def path_march(
    field: CurrentField,
    waypoints: FloatArray,
    speed: float,
    max_pitch: float | None,
    n_sub: NDArray[np.int64],
) -> tuple[FloatArray, FloatArray]:
    """Zermelo travel of C polylines with W waypoints each, departing at t = 0.

    One call of the compiled :func:`~auvbench.baselines.reference.kernels.march_paths` for the
    project's current fields, a loop of :func:`segment_march` over the segments otherwise.

    :param field: current field.
    :param waypoints: (C, W, 3), m.
    :param speed: water speed V, m/s.
    :param max_pitch: pitch limit, rad (``None``: unchecked).
    :param n_sub: (W - 1,) substeps per segment.
    :return: ``(arrival times (C, W), pitch excess (C, W - 1))``: the time at each waypoint as
        if pitch were unlimited (``inf`` from where synthesis is infeasible), and each segment's
        largest pitch-limit excess (see
        :func:`~auvbench.baselines.reference.common.segment_march`; feasible where <= 0).
    """
    code = field_code(field)
    if code is not None:
        limit = march_limit(speed, max_pitch)
        steps = np.asarray(n_sub, dtype=np.int64)
        wps = np.ascontiguousarray(waypoints, dtype=float)
        return march_paths(wps, steps, speed, limit, code.kind, code.uniform, code.jet)
    c, w = waypoints.shape[:2]
    arrivals = np.zeros((c, w))
    excess = np.empty((c, w - 1))
    for k in range(w - 1):
        tau, excess[:, k] = segment_march(
            field, waypoints[:, k], waypoints[:, k + 1], arrivals[:, k], speed, max_pitch,
            int(n_sub[k]),
        )  # fmt: skip
        arrivals[:, k + 1] = arrivals[:, k] + tau
    return arrivals, excess


def path_time(
    field: CurrentField,
    waypoints: FloatArray,
    speed: float,
    max_pitch: float | None,
    n_sub: NDArray[np.int64],
) -> tuple[FloatArray, FloatArray]:
    """:func:`path_march` reduced to ``(times (C,), pitch excess (C, W - 1))``."""
    arrivals, excess = path_march(field, waypoints, speed, max_pitch, n_sub)
    return arrivals[:, -1], excess


def feasible_time(
    field: CurrentField,
    waypoints: FloatArray,
    speed: float,
    max_pitch: float,
    n_sub: NDArray[np.int64],
) -> float:
    """Zermelo time of one polyline (W, 3) with the pitch limit enforced (``inf`` if broken)."""
    t, excess = path_time(field, waypoints[None], speed, max_pitch, n_sub)
    return float(t[0]) if np.all(excess <= 0.0) else math.inf


def substeps(field: CurrentField, waypoints: FloatArray, speed: float) -> NDArray[np.int64]:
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


#: The 8 local variants of a segment: (start moved along axis, end moved along axis, departure
#: moved); -1 means unmoved. Row 0 is the segment as is.
_VARIANTS = np.array(
    [(-1, -1, 0), (0, -1, 0), (1, -1, 0), (2, -1, 0), (-1, 0, 0), (-1, 1, 0), (-1, 2, 0),
     (-1, -1, 1)]
)  # fmt: skip


class _Objective:
    """``J(v)``: the Zermelo time of the polyline with interior waypoints ``v``, plus the pitch
    and clearance penalties, and its gradient (see the module docstring).

    :param scene: the scene.
    :param x0: (W, 3) polyline; its first and last waypoints stay fixed.
    :param speed: water speed V, m/s.
    :param max_pitch: pitch limit, rad.
    :param penalty: the clearance penalty (``None``: a scene without obstacles).
    """

    def __init__(
        self,
        scene: Scene,
        x0: FloatArray,
        speed: float,
        max_pitch: float,
        penalty: _Penalty | None,
    ) -> None:
        self.field, self.x0, self.speed, self.max_pitch = scene.current, x0, speed, max_pitch
        self.penalty = penalty
        self.pitch_weight = PITCH_WEIGHT
        self.n_sub = substeps(self.field, x0, speed)
        self.evals = 0

    def full(self, v: FloatArray) -> FloatArray:
        """The polyline (W, 3) with interior waypoints ``v`` (flat)."""
        x = self.x0.copy()
        x[1:-1] = v.reshape(-1, 3)
        return x

    def _pitch_cost(self, excess: FloatArray) -> FloatArray:
        """The pitch penalty of each segment, aimed a little inside the limit, s."""
        over = np.maximum(excess + PITCH_BUFFER * self.speed, 0.0)
        return self.pitch_weight * over * over

    def _local(self, x: FloatArray, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Forward differences of each segment's time and pitch cost: ``(dtau, dcost)``, each
        (W - 1, 7) over the 7 moved variants of :data:`_VARIANTS` (0 where one is infeasible)."""
        nseg, nvar = len(x) - 1, len(_VARIANTS)
        a = np.repeat(x[:-1], nvar, axis=0)
        b = np.repeat(x[1:], nvar, axis=0)
        t0 = np.repeat(t[:-1], nvar)
        rows = np.arange(nseg * nvar)
        var = np.tile(_VARIANTS, (nseg, 1))
        moved = var[:, 0] >= 0
        a[rows[moved], var[moved, 0]] += FD_STEP
        moved = var[:, 1] >= 0
        b[rows[moved], var[moved, 1]] += FD_STEP
        t0 = t0 + FD_STEP * var[:, 2]
        steps = np.repeat(self.n_sub, nvar)
        tau, excess = segment_march_rows(self.field, a, b, t0, self.speed, self.max_pitch, steps)
        tau, cost = tau.reshape(nseg, nvar), self._pitch_cost(excess).reshape(nseg, nvar)
        dtau = np.where(np.isfinite(tau[:, 1:]), (tau[:, 1:] - tau[:, :1]) / FD_STEP, 0.0)
        dcost = np.where(np.isfinite(tau[:, 1:]), (cost[:, 1:] - cost[:, :1]) / FD_STEP, 0.0)
        return dtau, dcost

    def __call__(self, v: FloatArray) -> tuple[float, FloatArray]:
        self.evals += 1
        x = self.full(v)
        arrivals, excess = path_march(self.field, x[None], self.speed, self.max_pitch, self.n_sub)
        t, cost = arrivals[0], self._pitch_cost(excess[0])
        if not np.isfinite(t[-1]):
            return 1e6, np.zeros_like(v)
        dtau, dcost = self._local(x, t)
        # lambda_k = dJ / dt_k, backwards from the arrival.
        lam = np.ones(len(x))
        for k in range(len(x) - 2, -1, -1):
            lam[k] = dcost[k, 6] + lam[k + 1] * (1.0 + dtau[k, 6])
        # Waypoint j ends segment j - 1 (variants 3..5) and starts segment j (variants 0..2).
        grad = (
            lam[1:-1, None] * dtau[:-1, 3:6] + dcost[:-1, 3:6]
            + lam[2:, None] * dtau[1:, 0:3] + dcost[1:, 0:3]
        )  # fmt: skip
        val = float(t[-1] + cost.sum())
        if self.penalty is not None:
            pv, pg = self.penalty(x)
            val += pv
            grad = grad + pg[1:-1]
        return val, grad.ravel()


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

    Up to three rounds of L-BFGS-B; after a round whose result fails the exact clearance or
    pitch test, the penalties are made ten times stiffer (and the clearance one acts a little
    further out) and the next round starts from that result.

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
    field_ = scene.current
    has_obstacles = scene.packed.num_spheres + scene.packed.num_boxes > 0

    def clear(x: FloatArray) -> bool:
        return not has_obstacles or bool(
            np.all(segments_clear(scene.packed, x[:-1], x[1:], margin))
        )

    n_sub = substeps(field_, x0, speed)
    base_time = feasible_time(field_, x0, speed, max_pitch, n_sub) if clear(x0) else math.inf
    if len(x0) <= 2:
        return x0, base_time, 1
    penalty = _clearance_penalty(scene, x0, margin) if has_obstacles else None
    objective = _Objective(scene, x0, speed, max_pitch, penalty)
    w = len(x0)
    bounds = list(
        zip(
            np.tile(np.asarray(low, dtype=float) + 1e-6, w - 2),
            np.tile(np.asarray(high, dtype=float) - 1e-6, w - 2),
            strict=True,
        )
    )
    options = {"maxiter": max_iter, "maxfun": 2 * max_iter, "ftol": 1e-12, "gtol": 1e-7}
    best, best_time = x0, base_time
    v = x0[1:-1].ravel()
    for _ in range(3):
        objective.n_sub = substeps(field_, objective.full(v), speed)
        v = minimize(objective, v, jac=True, method="L-BFGS-B", bounds=bounds, options=options).x
        x = objective.full(v)
        t = feasible_time(field_, x, speed, max_pitch, objective.n_sub)
        if math.isfinite(t) and clear(x):
            if t < best_time:
                best, best_time = x, t
            break
        if penalty is not None:
            penalty.weight *= 10.0
            penalty.level += PENALTY_BUFFER
        objective.pitch_weight *= 10.0
    return best, best_time, objective.evals


def _clearance_penalty(scene: Scene, x0: FloatArray, margin: float) -> _Penalty:
    """The clearance penalty on samples every ``PENALTY_SPACING`` along each segment of ``x0``."""
    lengths = np.linalg.norm(np.diff(x0, axis=0), axis=1)
    n_s = np.maximum(2, np.ceil(lengths / PENALTY_SPACING)).astype(np.int64)
    seg = np.repeat(np.arange(len(x0) - 1), n_s)
    s = np.concatenate([(np.arange(k) + 0.5) / k for k in n_s])
    return _Penalty(scene.packed, margin + PENALTY_BUFFER, 1e3, s, seg)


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
