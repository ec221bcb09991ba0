"""Velocity synthesis, paper eq. (6)-(7), generalised to 3D (SPEC section 6).

The vehicle moves at a fixed speed V through the water; the current c carries it. To make the
ground velocity point along a desired unit direction d, the water-relative velocity cancels the
current's component across d (eq. 7: ``|V_auv| sin a1 = |V_c| sin(a2 + a3)``) and spends the rest
of the speed along d::

    c_perp = c - (c . d) d
    v      = -c_perp + sqrt(V^2 - |c_perp|^2) d        ->  v + c = (c . d + sqrt(...)) d

It is infeasible when ``|c_perp| >= V`` (the vehicle cannot cancel the cross-current) or when the
along-track ground speed ``c . d + sqrt(V^2 - |c_perp|^2)`` is not positive (the current pushes it
backwards faster than it can move forwards; possible only when ``|c| >= V``). The best effort
then is the water velocity whose ground velocity makes the smallest angle with d: the reachable
ground velocities ``c + v`` (``|v| = V``) fill a cone around c of half-angle ``asin(V / |c|)``,
and the best one lies on the cone's edge towards d (``v . (c + v) = 0``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from auvbench.baselines.potentials import jit

FloatArray = NDArray[np.float64]


@jit
def synthesize(
    dx: float, dy: float, dz: float, cx: float, cy: float, cz: float, speed: float
) -> tuple[float, float, float, bool]:
    """Water-relative velocity that makes the ground velocity point along ``d``, eq. (6)-(7).

    :param dx: desired ground direction d, x component (``d`` must be a unit vector).
    :param dy: its y component.
    :param dz: its z component.
    :param cx: current velocity at the vehicle, x component, m/s.
    :param cy: y component, m/s.
    :param cz: z component, m/s.
    :param speed: the vehicle's speed through the water V, m/s (> 0).
    :return: ``(vx, vy, vz, feasible)``: the water-relative velocity (``|v| = V``) and whether the
        ground velocity is exactly along ``d``; when not, ``v`` is the documented best effort.
    """
    along = cx * dx + cy * dy + cz * dz
    px, py, pz = cx - along * dx, cy - along * dy, cz - along * dz  # c_perp
    perp2 = px * px + py * py + pz * pz
    spare = speed * speed - perp2
    if spare > 0.0:
        root = math.sqrt(spare)
        if along + root > 0.0:
            return root * dx - px, root * dy - py, root * dz - pz, True
    # Infeasible (so |c| >= V): aim the ground velocity at the edge of the reachable cone
    # nearest to d. e is the unit vector across c towards d.
    c2 = cx * cx + cy * cy + cz * cz
    cn = math.sqrt(c2)
    ux, uy, uz = cx / cn, cy / cn, cz / cn
    dd = dx * ux + dy * uy + dz * uz
    ex, ey, ez = dx - dd * ux, dy - dd * uy, dz - dd * uz
    en = math.sqrt(ex * ex + ey * ey + ez * ez)
    if en < 1e-12:  # d against c: every edge of the cone is as good; take one deterministically
        if abs(ux) < 0.9:  # x axis made orthogonal to c
            ex, ey, ez = 1.0 - ux * ux, -ux * uy, -ux * uz
        else:  # y axis made orthogonal to c
            ex, ey, ez = -uy * ux, 1.0 - uy * uy, -uy * uz
        en = math.sqrt(ex * ex + ey * ey + ez * ez)
    ex, ey, ez = ex / en, ey / en, ez / en
    sin_b = min(speed / cn, 1.0)
    cos_b = math.sqrt(1.0 - sin_b * sin_b)
    g = cn * cos_b  # ground speed along the cone's edge
    gx = g * (cos_b * ux + sin_b * ex)
    gy = g * (cos_b * uy + sin_b * ey)
    gz = g * (cos_b * uz + sin_b * ez)
    return gx - cx, gy - cy, gz - cz, False


class SynthesisResult(NamedTuple):
    """What :func:`velocity_synthesis` returns."""

    water_velocity: FloatArray
    """(..., 3) water-relative velocity, m/s (norm V)."""
    feasible: NDArray[np.bool_]
    """(...,) whether the ground velocity is exactly along the desired direction."""


def velocity_synthesis(direction: FloatArray, current: FloatArray, speed: float) -> SynthesisResult:
    """Velocity synthesis, eq. (6)-(7) in 3D, for one direction ``(3,)`` or many ``(N, 3)``.

    :param direction: desired ground direction(s) (normalised here; must be non-zero).
    :param current: current velocity at the vehicle(s), m/s, same shape.
    :param speed: speed through the water V, m/s.
    :return: the water-relative velocities and feasibility flags (see :func:`synthesize`).
    :raises ValueError: a zero or non-finite direction, or a non-positive speed.
    """
    d = np.asarray(direction, dtype=float)
    c = np.broadcast_to(np.asarray(current, dtype=float), d.shape)
    if d.shape[-1:] != (3,) or d.ndim > 2:
        raise ValueError(f"direction must have shape (3,) or (N, 3), got {d.shape}")
    if not speed > 0.0:
        raise ValueError(f"speed must be > 0, got {speed}")
    flat_d, flat_c = d.reshape(-1, 3), c.reshape(-1, 3)
    norms = np.linalg.norm(flat_d, axis=1)
    if not np.all(np.isfinite(flat_d)) or not np.all(norms > 0.0):
        raise ValueError("direction must be finite and non-zero")
    if not np.all(np.isfinite(flat_c)):
        raise ValueError("current must be finite")
    unit = flat_d / norms[:, None]
    out = np.empty_like(unit)
    ok = np.empty(len(unit), dtype=bool)
    for i in range(len(unit)):
        vx, vy, vz, ok[i] = synthesize(*unit[i], *flat_c[i], float(speed))
        out[i] = vx, vy, vz
    return SynthesisResult(out.reshape(d.shape), ok.reshape(d.shape[:-1]))
