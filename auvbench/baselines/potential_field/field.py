"""The total force of the potential field at a point, eq. (2)-(5) (APF) and (8)-(16) (MPF).

The field's inputs are three records that the compiled kernels take as they are:
:class:`FieldObstacles` (the obstacles as arrays), :class:`Gains` (the model and its gains) and
:class:`Field` (those two and the goal). :func:`field_force` sums the terms
(:func:`goal_attraction`, :func:`sphere_repulsion`, :func:`group_repulsion`) in the order of the
obstacles; :func:`~.path.predict_path` writes the same sum out along a path. A per-obstacle
kernel takes the arrays it reads, not the whole :class:`FieldObstacles`: compiled, a call counts
the references of every array it is passed, and the per-box kernels run at every path point.

The distance ``d_XO`` to an obstacle is the shortest distance to its surface, one repulsion per
obstacle (a U-cup is one obstacle: its nearest wall).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from auvbench.baselines.potential_field.params import MODELS, FieldParams
from auvbench.baselines.potentials import (
    attractive_force,
    distance_factor,
    max_repulsive_force,
    modified_attractive_force,
    modified_repulsive_force,
    repulsive_force,
)
from auvbench.envs.obstacles import Cuboid, Sphere, UShape
from auvbench.jit import jit

#: :attr:`Gains.model` of the traditional APF and of the modified potential field.
APF_MODEL, MPF_MODEL = MODELS.index("apf"), MODELS.index("mpf")
#: Columns of :attr:`FieldObstacles.spheres`: centre x, y, z, radius, d_o, inner radius.
SPHERE_COLUMNS = 6
#: Columns of :attr:`FieldObstacles.groups`: first box, end box, centroid x, y, z, d_o, inner R.
GROUP_COLUMNS = 7

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]
#: A point or a vector ``(x, y, z)``.
Vec3 = tuple[float, float, float]
#: A point relative to box ``j`` (:func:`box_frame`): ``(rx, ry, rz)`` in the earth frame, then
#: ``(lx, ly, lz)`` in the box's.
BoxFrame = tuple[float, float, float, float, float, float]
#: A distance and a unit vector ``(d, ux, uy, uz)``.
Offset = tuple[float, float, float, float]


class FieldObstacles(NamedTuple):
    """The obstacles of one scene as the kernels read them: one repulsion per row of
    ``spheres`` (balls, and sonar hit points as balls of radius 0) and per row of ``groups``
    (a cuboid is a group of one box, a U-cup a group of its five walls; the group's distance is
    that of its nearest box). The slot batch keeps N of them, padded, with a leading axis."""

    spheres: FloatArray
    """(Ms, 6): centre, radius, d_o, inner radius (0: none)."""
    box_centers: FloatArray
    """(Mb, 3) box centres, m."""
    box_rotations: FloatArray
    """(Mb, 3, 3) box-to-earth rotations."""
    box_halves: FloatArray
    """(Mb, 3) half extents, m."""
    groups: FloatArray
    """(Mg, 7): first box, end box (exclusive), centroid, d_o, inner radius (0: none)."""

    @classmethod
    def from_obstacles(
        cls, obstacles: tuple[Sphere | Cuboid | UShape, ...], d_o: float | None, inner: float
    ) -> FieldObstacles:
        """Map mode: the true obstacles.

        :param obstacles: the scene's obstacles.
        :param d_o: influence distance for all, m; ``None``: each obstacle's ``influence``.
        :param inner: radius R of the inner regime of open obstacles (U-cups), m.
        """
        spheres, centers, rotations, halves, groups = [], [], [], [], []
        for ob in obstacles:
            infl = ob.influence if d_o is None else d_o
            if isinstance(ob, Sphere):
                spheres.append((*ob.center, ob.radius, infl, 0.0))
                continue
            walls = ob.walls if isinstance(ob, UShape) else (ob,)
            first = len(centers)
            for w in walls:
                centers.append(w.center)
                rotations.append(w.rotation)
                halves.append(w.half_extents)
            r_in = inner if isinstance(ob, UShape) else 0.0
            groups.append((first, len(centers), *ob.centroid, infl, r_in))
        return cls(
            np.array(spheres, dtype=float).reshape(-1, SPHERE_COLUMNS),
            np.array(centers, dtype=float).reshape(-1, 3),
            np.array(rotations, dtype=float).reshape(-1, 3, 3),
            np.array(halves, dtype=float).reshape(-1, 3),
            np.array(groups, dtype=float).reshape(-1, GROUP_COLUMNS),
        )

    @classmethod
    def from_points(cls, points: FloatArray, d_o: float) -> FieldObstacles:
        """Sonar mode: each hit point a point obstacle (a ball of radius 0).

        :param points: (K, 3) earth-frame hit points, m.
        :param d_o: influence distance, m.
        """
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        spheres = np.zeros((len(pts), SPHERE_COLUMNS))
        spheres[:, :3] = pts
        spheres[:, 4] = d_o
        return cls(spheres, *_NO_BOXES)


_NO_BOXES = (np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros((0, 3)), np.zeros((0, GROUP_COLUMNS)))


class Gains(NamedTuple):
    """The field model and its gains, as the kernels read them (:class:`FieldParams` names)."""

    model: int
    """:data:`APF_MODEL` (eq. 2-5) or :data:`MPF_MODEL` (eq. 8-16)."""
    l1: float
    """Attractive gain lambda_1."""
    l2: float
    """Repulsive gain lambda_2."""
    a: float
    """Exponent a of ``|d_XG|^a`` (MPF, eq. 8)."""
    use_m: bool
    """Multiply the MPF's attraction by M(X) (eq. 16; False: eq. 14)."""
    u_repmax: float
    """U_repmax of the inner regime (MPF, eq. 8)."""

    @classmethod
    def of(cls, model: str, params: FieldParams, use_m: bool) -> Gains:
        """The gains of ``model`` (``"apf"`` or ``"mpf"``) with ``params``."""
        return cls(MODELS.index(model), params.l1, params.l2, params.a, use_m, params.u_repmax)


class Field(NamedTuple):
    """What the force at a point depends on: the goal, the obstacles and the gains."""

    goal: FloatArray
    """(3,) goal G, m."""
    obstacles: FieldObstacles
    """The obstacles."""
    gains: Gains
    """The model and its gains."""


# ----------------------------------------------------------------------------------------------
# Distances to boxes
# ----------------------------------------------------------------------------------------------


@jit
def box_frame(
    px: float, py: float, pz: float, box_c: FloatArray, box_r: FloatArray, j: int
) -> BoxFrame:
    """X relative to box ``j``'s centre (``box_c``, rotation ``box_r``), in the earth frame and
    in the box's (``R^T rel``)."""
    rx, ry, rz = px - box_c[j, 0], py - box_c[j, 1], pz - box_c[j, 2]
    lx = box_r[j, 0, 0] * rx + box_r[j, 1, 0] * ry + box_r[j, 2, 0] * rz
    ly = box_r[j, 0, 1] * rx + box_r[j, 1, 1] * ry + box_r[j, 2, 1] * rz
    lz = box_r[j, 0, 2] * rx + box_r[j, 1, 2] * ry + box_r[j, 2, 2] * rz
    return rx, ry, rz, lx, ly, lz


@jit
def box_gap(frame: BoxFrame, box_h: FloatArray, j: int) -> float:
    """A lower bound of the distance to box ``j`` (half extents ``box_h``) from X's
    :func:`box_frame`: the distance to its farthest slab, ``max_k (|l_k| - h_k)`` (<= 0
    inside)."""
    _, _, _, lx, ly, lz = frame
    return max(abs(lx) - box_h[j, 0], abs(ly) - box_h[j, 1], abs(lz) - box_h[j, 2])


@jit
def box_distance(frame: BoxFrame, box_r: FloatArray, box_h: FloatArray, j: int) -> Offset:
    """:func:`box_offset` from X's :func:`box_frame`."""
    rx, ry, rz, lx, ly, lz = frame
    # the local coordinates clamped to the box; the remainder, rotated back, is X - nearest point
    ex, ey, ez = 0.0, 0.0, 0.0
    for k in range(3):
        loc = lx if k == 0 else (ly if k == 1 else lz)
        h = box_h[j, k]
        out = loc - h if loc > h else (loc + h if loc < -h else 0.0)
        ex += box_r[j, 0, k] * out
        ey += box_r[j, 1, k] * out
        ez += box_r[j, 2, k] * out
    dist = math.sqrt(ex * ex + ey * ey + ez * ez)
    if dist < 1e-9:
        norm = math.sqrt(rx * rx + ry * ry + rz * rz) + 1e-300
        return 1e-9, rx / norm, ry / norm, rz / norm
    return dist, ex / dist, ey / dist, ez / dist


@jit
def box_offset(
    px: float, py: float, pz: float, box_c: FloatArray, box_r: FloatArray, box_h: FloatArray, j: int
) -> Offset:
    """Shortest distance from X to box ``j`` and the unit vector from its nearest surface point
    to X (``n_OX``).

    A point inside the box (which the swept collision test never lets the vehicle reach, but a
    predicted path may) gets a tiny distance and the direction from the box's centre.
    """
    return box_distance(box_frame(px, py, pz, box_c, box_r, j), box_r, box_h, j)


@jit
def nearest_box_group(
    px: float,
    py: float,
    pz: float,
    box_c: FloatArray,
    box_r: FloatArray,
    box_h: FloatArray,
    first: int,
    end: int,
) -> Offset:
    """Shortest distance from X to boxes ``first..end-1`` (a group, columns 0-1 of
    :attr:`FieldObstacles.groups`) and the unit vector from the nearest surface point to X
    (``n_OX``): the nearest of their :func:`box_offset`."""
    best, bx, by, bz = math.inf, 1.0, 0.0, 0.0
    for j in range(first, end):
        dist, ex, ey, ez = box_offset(px, py, pz, box_c, box_r, box_h, j)
        if dist < best:
            best, bx, by, bz = dist, ex, ey, ez
    return best, bx, by, bz


# ----------------------------------------------------------------------------------------------
# The terms of the force
# ----------------------------------------------------------------------------------------------


@jit
def goal_attraction(
    px: float, py: float, pz: float, goal: FloatArray, gains: Gains, cos_phi: float, sin_phi: float
) -> tuple[float, float, float, float, float, float, float]:
    """The attraction at X: eq. (5) of eq. (3) (APF), or eq. (16) (eq. 14 without ``use_m``)
    rotated about z by the angle whose cosine and sine are given (eq. 12).

    :return: ``(|d_XG|, n_XG (3), force (3))``; all zero at the goal itself.
    """
    gx, gy, gz = goal[0] - px, goal[1] - py, goal[2] - pz
    r = math.sqrt(gx * gx + gy * gy + gz * gz)
    if r == 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    nx, ny, nz = gx / r, gy / r, gz / r
    if gains.model == APF_MODEL:
        fa = attractive_force(r, gains.l1)
        return r, nx, ny, nz, fa * nx, fa * ny, fa * nz
    fa = modified_attractive_force(r, gains.l1, distance_factor(r) if gains.use_m else 1.0)
    ax, ay = fa * nx, fa * ny
    return r, nx, ny, nz, cos_phi * ax - sin_phi * ay, sin_phi * ax + cos_phi * ay, fa * nz


@jit
def repulsion(d: float, r: float, gains: Gains, d_o: float) -> tuple[float, float]:
    """An obstacle's repulsion ``d < d_o`` metres away, ``r`` from the goal: eq. (5) of eq. (4)
    (APF) or ``F_rep1 + F_rep2`` of eq. (10) (MPF).

    :return: ``(component along n_OX, F_rep2's coefficient along n_XG)`` (0 for the APF).
    """
    if gains.model == APF_MODEL:
        return repulsive_force(d, gains.l2, d_o), 0.0
    return modified_repulsive_force(d, r, gains.l2, d_o, gains.a)


@jit
def sphere_repulsion(
    px: float, py: float, pz: float, spheres: FloatArray, i: int, r: float, gains: Gains
) -> tuple[bool, float, float, float, float]:
    """The repulsion of ball ``i`` (row ``i`` of :attr:`FieldObstacles.spheres`) at X: eq. (5)
    of eq. (4) (APF) or ``F_rep1 + F_rep2`` of eq. (10) (MPF) within its d_o.

    :param r: ``|d_XG|``, m.
    :return: ``(within d_o, F along n_OX as (x, y, z), F_rep2's coefficient along n_XG)``; the
        coefficient is 0 for the APF.
    """
    ox, oy, oz = px - spheres[i, 0], py - spheres[i, 1], pz - spheres[i, 2]
    dc = math.sqrt(ox * ox + oy * oy + oz * oz)
    d = dc - spheres[i, 3]
    d_o = spheres[i, 4]
    if d >= d_o:
        return False, 0.0, 0.0, 0.0, 0.0
    if d < 1e-9:
        d = 1e-9
    if dc == 0.0:
        ox, oy, oz, dc = 1.0, 0.0, 0.0, 1.0
    ux, uy, uz = ox / dc, oy / dc, oz / dc
    c, cg = repulsion(d, r, gains, d_o)
    return True, c * ux, c * uy, c * uz, cg


@jit
def group_repulsion(
    px: float,
    py: float,
    pz: float,
    groups: FloatArray,
    g: int,
    nearest: Offset,
    r: float,
    gains: Gains,
) -> tuple[bool, float, float, float, float]:
    """The repulsion of box group ``g`` (row ``g`` of :attr:`FieldObstacles.groups`) at X,
    given the distance and direction ``n_OX`` to its nearest box (:func:`nearest_box_group`): as
    :func:`sphere_repulsion`, and the MPF's ``F_rep3`` (eq. 10) inside the inner radius of an
    open obstacle (eq. 8, third case).

    :return: ``(acts, F along n_OX as (x, y, z), F_rep2's coefficient along n_XG)``; the
        coefficient is 0 for the APF and in the inner regime.
    """
    d, ux, uy, uz = nearest
    d_o = groups[g, 5]
    r_in = groups[g, 6]
    if gains.model == MPF_MODEL and r_in > 0.0:
        cx, cy, cz = px - groups[g, 2], py - groups[g, 3], pz - groups[g, 4]
        if cx * cx + cy * cy + cz * cz < r_in * r_in:
            c = max_repulsive_force(d, gains.u_repmax)
            return True, c * ux, c * uy, c * uz, 0.0
    if d >= d_o:
        return False, 0.0, 0.0, 0.0, 0.0
    c, cg = repulsion(d, r, gains, d_o)
    return True, c * ux, c * uy, c * uz, cg


@jit
def field_force(
    px: float, py: float, pz: float, field: Field, cos_phi: float, sin_phi: float
) -> tuple[float, float, float]:
    """Total force at X, eq. (5): attraction plus the superposed repulsions of every obstacle
    (eq. 2).

    APF: eq. (3)-(5). MPF: attraction of eq. (16) (``M = 1`` without ``use_m``: eq. 14)
    rotated about z by the angle whose cosine and sine are given (``F(X)`` of eq. 12);
    repulsion of eq. (10), ``F_rep1 + F_rep2`` within d_o, ``F_rep3`` inside the inner radius of
    an open obstacle (eq. 8, third case). The terms are :func:`goal_attraction`,
    :func:`sphere_repulsion` and :func:`group_repulsion`, summed in the order of the obstacles
    (:func:`~.path.predict_path` sums them in the same order).

    :return: the force (x, y, z); (0, 0, 0) at the goal itself.
    """
    obs, gains = field.obstacles, field.gains
    box_c, box_r, box_h = obs.box_centers, obs.box_rotations, obs.box_halves
    r, nx, ny, nz, fx, fy, fz = goal_attraction(px, py, pz, field.goal, gains, cos_phi, sin_phi)
    if r == 0.0:
        return 0.0, 0.0, 0.0
    goal_pull = 0.0  # sum of the F_rep2 components along n_XG (stays +0.0 for the APF)
    for i in range(obs.spheres.shape[0]):
        hit, ax, ay, az, cg = sphere_repulsion(px, py, pz, obs.spheres, i, r, gains)
        if hit:
            fx, fy, fz, goal_pull = fx + ax, fy + ay, fz + az, goal_pull + cg
    for g in range(obs.groups.shape[0]):
        first, end = int(obs.groups[g, 0]), int(obs.groups[g, 1])
        nearest = nearest_box_group(px, py, pz, box_c, box_r, box_h, first, end)
        hit, ax, ay, az, cg = group_repulsion(px, py, pz, obs.groups, g, nearest, r, gains)
        if hit:
            fx, fy, fz, goal_pull = fx + ax, fy + ay, fz + az, goal_pull + cg
    return fx + goal_pull * nx, fy + goal_pull * ny, fz + goal_pull * nz
