"""Compiled kernels of the reference: velocity synthesis and the midpoint march of segments.

The reference spends its time integrating travel times along straight segments (lattice edges
to an off-lattice goal, line-of-sight shortcuts, and above all the waypoint optimiser, which
evaluates dozens of perturbed polylines per gradient). Written as numpy loops over substeps,
that is a few hundred small array operations per polyline; here the whole march of a batch of
polylines is one call. The kernels follow the physics core's one-source pattern
(:func:`auvbench.jit.dual`): the numpy source below is what numba compiles under the
numba backend and what runs as plain numpy otherwise, and the current is the world model's own
:func:`~auvbench.envs.current.jet_velocity` (compiled in place). They know the project's fields
(:class:`~auvbench.envs.current.NoCurrent`, :class:`~auvbench.envs.current.UniformCurrent`,
:class:`~auvbench.envs.current.MeanderingJet`, :class:`~auvbench.envs.current.DoubleGyre` and
:class:`~auvbench.envs.current.StraightJet`, whose kernels are compiled in place too) through
:func:`field_code`; any other
:class:`~auvbench.envs.current.CurrentField` takes the generic numpy path of
:func:`auvbench.baselines.reference.common.segment_march`, which the tests check these kernels
against.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from auvbench.baselines.velocity_synthesis import synthesize
from auvbench.envs.current import (
    CurrentField,
    DoubleGyre,
    MeanderingJet,
    NoCurrent,
    StraightJet,
    UniformCurrent,
    gyre_velocity,
    jet_velocity,
    straight_jet_velocity,
)
from auvbench.jit import dual

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: ``FieldCode.kind`` of a uniform current (still water included).
UNIFORM = 0
#: ``FieldCode.kind`` of the meandering jet.
JET = 1
#: ``FieldCode.kind`` of the double gyre.
GYRE = 2
#: ``FieldCode.kind`` of the straight jet.
STRAIGHT = 3


@dataclass(frozen=True)
class FieldCode:
    """A current field as plain numbers, the form the compiled kernels take."""

    kind: int
    """:data:`UNIFORM`, :data:`JET`, :data:`GYRE` or :data:`STRAIGHT`."""
    uniform: FloatArray
    """(3,) velocity of a uniform current, m/s (zeros for the jet)."""
    jet: FloatArray
    """(11,) jet parameters ``c, k, gamma, b0, delta, omega, phase, x0, y0, L, U`` (see
    :class:`~auvbench.envs.current.MeanderingJet`), or the gyre's ``eps, omega, phase, x0, y0,
    L, U`` then zeros (:class:`~auvbench.envs.current.DoubleGyre`), or the straight jet's
    ``phase, x0, y0, L, U`` then zeros (:class:`~auvbench.envs.current.StraightJet`); zeros for a
    uniform current."""

    def velocity(self, points: FloatArray, times: FloatArray) -> FloatArray:
        """Current at ``points`` (N, 3) and ``times`` (N,), m/s (as the field's ``velocity``)."""
        return current(self.kind, self.uniform, self.jet, points, times)


def field_code(field: CurrentField) -> FieldCode | None:
    """The kernels' form of ``field``, or ``None`` for a field they do not know.

    Exact types only: a subclass may override ``velocity``.
    """
    none = np.zeros(11)
    if type(field) is NoCurrent:
        return FieldCode(UNIFORM, np.zeros(3), none)
    if type(field) is UniformCurrent:
        return FieldCode(UNIFORM, np.asarray(field.vector, dtype=float), none)
    if type(field) is MeanderingJet:
        names = ("c", "k", "gamma_value", "b0", "delta", "omega", "phase", "x0", "y0")
        values = [float(getattr(field, n)) for n in names]
        jet = np.array([*values, float(field.length_scale), float(field.peak_speed)])
        return FieldCode(JET, np.zeros(3), jet)
    if type(field) is DoubleGyre:
        names = ("eps", "omega", "phase", "x0", "y0", "length_scale", "peak_speed")
        gyre = np.zeros(11)
        gyre[: len(names)] = [float(getattr(field, n)) for n in names]
        return FieldCode(GYRE, np.zeros(3), gyre)
    if type(field) is StraightJet:
        names = ("phase", "x0", "y0", "length_scale", "peak_speed")
        straight = np.zeros(11)
        straight[: len(names)] = [float(getattr(field, n)) for n in names]
        return FieldCode(STRAIGHT, np.zeros(3), straight)
    return None


@dual
def current(
    kind: int, uniform: FloatArray, jet: FloatArray, points: FloatArray, times: FloatArray
) -> FloatArray:
    """Velocity of a coded field (see :class:`FieldCode`) at ``points`` (N, 3), ``times`` (N,).

    :return: (N, 3) velocity, m/s.
    """
    n = points.shape[0]
    if kind == JET:
        phase = np.full(n, jet[6])
        return jet_velocity(
            points, times, phase, jet[0], jet[1], jet[2], jet[3], jet[4], jet[5], jet[7],
            jet[8], jet[9], jet[10],
        )  # fmt: skip
    if kind == GYRE:
        phase = np.full(n, jet[2])
        return gyre_velocity(points, times, phase, jet[0], jet[1], jet[3], jet[4], jet[5], jet[6])
    if kind == STRAIGHT:
        phase = np.full(n, jet[0])
        return straight_jet_velocity(points, times, phase, jet[1], jet[2], jet[3], jet[4])
    return np.zeros((n, 3)) + uniform


@dual
def synthesis_speed(
    along: FloatArray, current2: FloatArray, speed: float
) -> tuple[FloatArray, BoolArray]:
    """Ground speed of velocity synthesis, eq. (6)-(7), without the pitch limit.

    ``g = c.d + sqrt(V^2 - |c_perp|^2)`` with ``|c_perp|^2 = |c|^2 - (c.d)^2``; infeasible where
    ``|c_perp| >= V`` or ``g <= 0`` (see
    :func:`auvbench.baselines.reference.common.ground_speed`, which adds the pitch limit).

    :param along: along-track current ``c . d``, m/s.
    :param current2: ``|c|^2``, (m/s)^2.
    :param speed: water speed V, m/s.
    :return: ``(g, feasible)``, ``g`` unmasked (any value where infeasible).
    """
    perp2 = current2 - along * along
    root2 = speed * speed - perp2
    ground = along + np.sqrt(np.maximum(root2, 0.0))
    return ground, (root2 > 0.0) & (ground > 0.0)


@dual
def march_rows(
    p0: FloatArray,
    p1: FloatArray,
    t0: FloatArray,
    n_sub: NDArray[np.int64],
    speed: float,
    limit: float,
    kind: int,
    uniform: FloatArray,
    jet: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Travel times of N straight segments at the ground speed of velocity synthesis.

    The explicit midpoint rule in ``n_sub[i]`` equal substeps (two current evaluations per
    substep, like the env's integrator), the same operations in the same order as
    :func:`auvbench.baselines.reference.common.segment_march`.

    :param p0: (N, 3) segment starts, m.
    :param p1: (N, 3) segment ends, m.
    :param t0: (N,) departure times, s (``inf``: infeasible upstream, stays infeasible).
    :param n_sub: (N,) substeps per segment (>= 1).
    :param speed: water speed V, m/s.
    :param limit: largest vertical water speed ``V sin(max_pitch)``, m/s (``inf``: unchecked).
    :param kind: :attr:`FieldCode.kind`.
    :param uniform: :attr:`FieldCode.uniform`.
    :param jet: :attr:`FieldCode.jet`.
    :return: ``(times (N,), pitch excess (N,))``: ``inf`` where synthesis is infeasible (pitch
        not enforced), 0 for zero-length segments; the largest ``|v_z| - limit`` over the
        evaluation points (``-inf`` for zero-length segments or without a limit).
    """
    n = p0.shape[0]
    seg = p1 - p0
    length = np.sqrt((seg * seg).sum(axis=1))
    d = seg / np.where(length > 0, length, 1.0).reshape(n, 1)
    ds = length / n_sub
    half = 0.5 * ds
    ok = np.isfinite(t0)
    t = np.where(ok, t0, 0.0)
    start = t.copy()
    excess = np.full(n, -np.inf)
    steps = n_sub.max() if n > 0 else 0
    for i in range(steps):
        live = i < n_sub
        pa = p0 + (i * ds).reshape(n, 1) * d
        c0 = current(kind, uniform, jet, pa, t)
        g0, f0 = synthesis_speed((c0 * d).sum(axis=1), (c0 * c0).sum(axis=1), speed)
        tm = t + half / np.where(f0, g0, 1.0)
        cm = current(kind, uniform, jet, pa + half.reshape(n, 1) * d, tm)
        gm, fm = synthesis_speed((cm * d).sum(axis=1), (cm * cm).sum(axis=1), speed)
        e0 = np.abs(np.where(f0, g0, 0.0) * d[:, 2] - c0[:, 2]) - limit
        em = np.abs(np.where(fm, gm, 0.0) * d[:, 2] - cm[:, 2]) - limit
        excess = np.where(live, np.maximum(excess, np.maximum(e0, em)), excess)
        ok = ok & (~live | (f0 & fm))
        t = np.where(live, t + ds / np.where(fm, gm, 1.0), t)
    out = np.where(length == 0, 0.0, t - start)
    out = np.where(ok, out, np.inf)
    return out, np.where(length > 0, excess, -np.inf)


@dual
def march_paths(
    waypoints: FloatArray,
    n_sub: NDArray[np.int64],
    speed: float,
    limit: float,
    kind: int,
    uniform: FloatArray,
    jet: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Travel of C polylines with W waypoints each, departing at t = 0 (one call).

    :param waypoints: (C, W, 3), m.
    :param n_sub: (W - 1,) substeps per segment.
    :param speed: water speed V, m/s.
    :param limit: largest vertical water speed, m/s (``inf``: unchecked).
    :param kind: :attr:`FieldCode.kind`.
    :param uniform: :attr:`FieldCode.uniform`.
    :param jet: :attr:`FieldCode.jet`.
    :return: ``(arrival times (C, W), pitch excess (C, W - 1))``: the time at each waypoint
        (0 at the first) and each segment's excess, as :func:`march_rows` gives them.
    """
    c = waypoints.shape[0]
    w = waypoints.shape[1]
    arrivals = np.zeros((c, w))
    excess = np.empty((c, w - 1))
    for k in range(w - 1):
        a = np.ascontiguousarray(waypoints[:, k])
        b = np.ascontiguousarray(waypoints[:, k + 1])
        t = np.ascontiguousarray(arrivals[:, k])
        tau, e = march_rows(a, b, t, np.full(c, n_sub[k]), speed, limit, kind, uniform, jet)
        excess[:, k] = e
        arrivals[:, k + 1] = t + tau
    return arrivals, excess


@dual
def synthesize_rows(
    direction: FloatArray, current: FloatArray, speed: float
) -> tuple[FloatArray, BoolArray]:
    """Velocity synthesis, eq. (6)-(7), of N rows in one call: the baselines' one
    :func:`~auvbench.baselines.velocity_synthesis.synthesize`, row by row, on the normalised
    directions (what :func:`~auvbench.baselines.velocity_synthesis.velocity_synthesis` does,
    without its checks: the callers' directions are finite and non-zero).

    :param direction: (N, 3) desired ground directions.
    :param current: (N, 3) currents, m/s.
    :param speed: water speed V, m/s.
    :return: ``(water velocities (N, 3), feasible (N,))``.
    """
    n = direction.shape[0]
    norms = np.sqrt((direction * direction).sum(axis=1))
    out = np.empty((n, 3))
    ok = np.empty(n, dtype=np.bool_)
    for i in range(n):
        u = direction[i] / norms[i]
        c = current[i]
        vx, vy, vz, f = synthesize(u[0], u[1], u[2], c[0], c[1], c[2], speed)
        out[i, 0], out[i, 1], out[i, 2], ok[i] = vx, vy, vz, f
    return out, ok
