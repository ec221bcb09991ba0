"""Potential-field planners: the traditional APF (eq. 2-5) and MPF-VS (eq. 8-16 with 6-7).

Both are the paper's algorithm (Table 1): from the vehicle's position X the total force is
integrated as a point-mass gradient path ("a sequence of objective points that the AUV must
attain"), one step of ``speed * dt`` at a time. The planner then

1. predicts that path ahead (:func:`predict_path`) and takes the point ``lookahead`` metres along
   it as the target (:func:`path_point`): with ``lookahead`` = one step (the point-mass setting)
   this is exactly "move along the total force"; with a rate-limited vehicle it is pure pursuit
   of the paper's path, the usual way to track a path with a bounded turn rate;
2. turns the direction to that target into a water-relative heading with velocity synthesis
   (eq. 6-7, :mod:`auvbench.baselines.velocity_synthesis`), so the ground track follows it;
3. hands that heading to the shared steering law
   (:func:`auvbench.baselines.steering.steering_action`).

The MPF's rotation F(X) = Rz(B(X) theta) is gated by B = exp(-H^m) (eq. 12-13). In discrete
time the vehicle never sits at the trap's equilibrium: it settles into a two-step cycle whose
force alternates between large values of opposite sign. So H is judged over consecutive steps of
the predicted path: the smallest force in the convex hull of two consecutive forces, i.e. the
distance from 0 to the segment between them (:func:`cycle_force`), which is ~0 across a two-step
cycle and equals ``min |F|`` on ordinary paths. B is taken as the largest value on the predicted
path (the paper's B at the trap, seen ``horizon`` metres ahead, so a rate-limited vehicle turns
away before it enters the cup, as in the paper's Fig. 9) and then held, decaying by
``exp(-step / escape_length)`` per step, so the rotated attraction carries the vehicle out of
the trap's basin instead of releasing it at the basin's edge. ``docs/paper-notes.md`` lists
every choice and why.

N vehicles (:meth:`PotentialFieldPlanner.predict`) run in one compiled loop over the slots
(:func:`plan_slots`, each slot's state in the arrays of a :class:`SlotBatch`) that calls the same
kernels as the single-vehicle :meth:`~PotentialFieldPlanner.act`, in the same order, and then one
steering call over the N rows; slot i acts, bit for bit, as a single planner would.

Obstacles come from the scene (``obstacles="map"``: the true descriptors, the paper's setting)
or from the sonar (``obstacles="sonar"``: the current step's hit points, each a point obstacle).
The distance ``d_XO`` to an obstacle is the shortest distance to its surface, one repulsion per
obstacle (a U-cup is one obstacle: its nearest wall).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from auvbench.baselines.base import Planner
from auvbench.baselines.potentials import (
    attenuation,
    attractive_force,
    distance_factor,
    max_repulsive_force,
    modified_attractive_force,
    modified_repulsive_force,
    repulsive_force,
)
from auvbench.baselines.steering import steering_action
from auvbench.baselines.velocity_synthesis import synthesize
from auvbench.envs.kinematics import body_to_earth
from auvbench.envs.obstacles import Cuboid, Sphere, UShape
from auvbench.envs.tasks import PAPER_PLANNER_PARAMS, Scene, Task
from auvbench.envs.truth import Truth, VehicleTruth
from auvbench.jit import jit

FloatArray = NDArray[np.float64]

#: Field models: the traditional APF (eq. 2-5) and the modified potential field (eq. 8-16).
MODELS = ("apf", "mpf")
#: Perception modes.
PERCEPTION = ("map", "sonar")
_APF, _MPF = 0, 1


# ----------------------------------------------------------------------------------------------
# Parameters
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FieldParams:
    """Parameters of a potential-field planner (the paper's names; units in each docstring)."""

    l1: float = 2.0
    """Attractive gain lambda_1."""
    l2: float = 3.0
    """Repulsive gain lambda_2."""
    d_o: float | None = 3.0
    """Influence distance d_o, m; ``None``: each obstacle's own ``influence``."""
    a: float = 0.5
    """Exponent a of the GNRON factor ``|d_XG|^a`` (MPF, eq. 8)."""
    m: float = 2.0
    """Decay rate m of ``B = exp(-H^m)`` (MPF, eq. 13)."""
    R: float = 1.0
    """Radius of the inner maximum-repulsion regime around an open obstacle's centroid, m
    (MPF, eq. 8; solid obstacles never have it: inside their radius is inside them)."""
    u_repmax: float = 30.0
    """Maximum repulsive potential U_repmax of the inner regime (MPF, eq. 8; not given in the
    paper)."""
    theta_min: float = 0.75 * math.pi
    """Smallest |theta| of the random rotation angle, rad (MPF, eq. 12)."""
    theta_max: float = math.pi
    """Largest |theta|, rad; theta is drawn uniformly in [theta_min, theta_max] with a random
    sign at reset."""
    horizon: float = 7.5
    """Length of the predicted path on which B is judged, m (MPF with rotation)."""
    escape_length: float = 4.0
    """Decay length of the held attenuation B, m of travel (MPF with rotation)."""
    lookahead: float | None = None
    """Distance along the predicted path of the steering target, m; ``None``: one step
    (``speed * dt``) in the point-mass setting, the turning radius ``speed / max_rate``
    otherwise."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if value is None and f.name in ("d_o", "lookahead"):
                continue
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"FieldParams.{f.name} must be a finite number, got {value!r}")
        for name in ("l1", "l2", "m", "horizon", "escape_length"):
            if not getattr(self, name) > 0:
                raise ValueError(f"FieldParams.{name} must be > 0, got {getattr(self, name)}")
        for name in ("a", "R", "u_repmax"):
            if getattr(self, name) < 0:
                raise ValueError(f"FieldParams.{name} must be >= 0, got {getattr(self, name)}")
        for name in ("d_o", "lookahead"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ValueError(f"FieldParams.{name} must be > 0 or None, got {value}")
        if not 0.0 <= self.theta_min <= self.theta_max <= math.pi:
            raise ValueError("FieldParams needs 0 <= theta_min <= theta_max <= pi")


#: The paper's parameters per model and task (Sec. 4; SPEC section 4 table), a view of the
#: tasks' own data (:data:`auvbench.envs.tasks.PAPER_PLANNER_PARAMS`, what ``gnron()``,
#: ``utrap()`` and ``clutter()`` carry as ``Task.planner_params``). The planner reads the task's
#: field, never a task name.
PAPER_PARAMS: dict[str, dict[str, dict[str, float]]] = {
    model: {task: dict(table[model]) for task, table in PAPER_PLANNER_PARAMS.items()}
    for model in MODELS
}
#: What a task without an entry for the model gets: the defaults, each obstacle's own d_o.
_OTHER_TASKS: dict[str, float | None] = {"d_o": None}


def resolve_params(model: str, task: Task | None, overrides: dict[str, Any]) -> FieldParams:
    """The parameters of ``model`` on ``task``: the task's ``planner_params[model]`` (the
    paper's table for the paper tasks; without an entry the :class:`FieldParams` defaults with
    each obstacle's own influence distance), then ``overrides``.

    :param model: ``"apf"`` or ``"mpf"``.
    :param task: the task (``None``: check ``overrides`` alone).
    :param overrides: the planner's keyword parameters.
    :raises TypeError: an unknown parameter name, in ``overrides`` or in the task's entry (named
        ``<task>.planner_params['<model>']``).
    :raises ValueError: a value outside its bounds (the task's entry named likewise).
    """
    known = {f.name for f in dataclasses.fields(FieldParams)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise TypeError(f"unknown planner parameter(s) {unknown}; valid: {sorted(known)}")
    if task is None or model not in task.planner_params:
        return FieldParams(**{**_OTHER_TASKS, **overrides})
    base = dict(task.planner_params[model])
    where = f"{task.name}.planner_params[{model!r}]"
    unknown = sorted(set(base) - known)
    if unknown:
        raise TypeError(f"{where}: unknown planner parameter(s) {unknown}; valid: {sorted(known)}")
    try:
        FieldParams(**base)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    return FieldParams(**{**base, **overrides})


# ----------------------------------------------------------------------------------------------
# Obstacles as arrays for the kernels
# ----------------------------------------------------------------------------------------------

#: Columns of :attr:`FieldObstacles.spheres`: centre x, y, z, radius, d_o, inner radius.
SPHERE_COLUMNS = 6
#: Columns of :attr:`FieldObstacles.groups`: first box, end box, centroid x, y, z, d_o, inner R.
GROUP_COLUMNS = 7


@dataclass(frozen=True, eq=False)
class FieldObstacles:
    """The obstacles of one scene as the kernels read them: one repulsion per row of
    ``spheres`` (balls, and sonar hit points as balls of radius 0) and per row of ``groups``
    (a cuboid is a group of one box, a U-cup a group of its five walls; the group's distance is
    that of its nearest box)."""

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
        return cls(spheres, _NO_BOXES[0], _NO_BOXES[1], _NO_BOXES[2], _NO_BOXES[3])


_NO_BOXES = (np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros((0, 3)), np.zeros((0, GROUP_COLUMNS)))


# ----------------------------------------------------------------------------------------------
# Kernels (compiled by numba, or plain Python: the one switch of auvbench.jit)
# ----------------------------------------------------------------------------------------------


@jit
def box_frame(
    px: float, py: float, pz: float, box_c: FloatArray, box_r: FloatArray, j: int
) -> tuple[float, float, float, float, float, float]:
    """X relative to box ``j``'s centre, in the earth frame and in the box's (``R^T rel``)."""
    rx, ry, rz = px - box_c[j, 0], py - box_c[j, 1], pz - box_c[j, 2]
    lx = box_r[j, 0, 0] * rx + box_r[j, 1, 0] * ry + box_r[j, 2, 0] * rz
    ly = box_r[j, 0, 1] * rx + box_r[j, 1, 1] * ry + box_r[j, 2, 1] * rz
    lz = box_r[j, 0, 2] * rx + box_r[j, 1, 2] * ry + box_r[j, 2, 2] * rz
    return rx, ry, rz, lx, ly, lz


@jit
def box_gap(lx: float, ly: float, lz: float, box_h: FloatArray, j: int) -> float:
    """A lower bound of the distance to box ``j`` from its :func:`box_frame` coordinates: the
    distance to its farthest slab, ``max_k (|l_k| - h_k)`` (<= 0 inside)."""
    return max(abs(lx) - box_h[j, 0], abs(ly) - box_h[j, 1], abs(lz) - box_h[j, 2])


@jit
def box_offset(
    px: float, py: float, pz: float, box_c: FloatArray, box_r: FloatArray, box_h: FloatArray, j: int
) -> tuple[float, float, float, float]:
    """Shortest distance from X to box ``j`` and the unit vector from its nearest surface point
    to X (``n_OX``).

    A point inside the box (which the swept collision test never lets the vehicle reach, but a
    predicted path may) gets a tiny distance and the direction from the box's centre.
    """
    rx, ry, rz, lx, ly, lz = box_frame(px, py, pz, box_c, box_r, j)
    return box_distance(rx, ry, rz, lx, ly, lz, box_r, box_h, j)


@jit
def box_distance(
    rx: float,
    ry: float,
    rz: float,
    lx: float,
    ly: float,
    lz: float,
    box_r: FloatArray,
    box_h: FloatArray,
    j: int,
) -> tuple[float, float, float, float]:
    """:func:`box_offset` from X's :func:`box_frame` coordinates."""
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
def nearest_box_group(
    px: float,
    py: float,
    pz: float,
    box_c: FloatArray,
    box_r: FloatArray,
    box_h: FloatArray,
    first: int,
    end: int,
) -> tuple[float, float, float, float]:
    """Shortest distance from X to boxes ``first..end-1`` and the unit vector from the nearest
    surface point to X (``n_OX``): the nearest of their :func:`box_offset`."""
    best, bx, by, bz = math.inf, 1.0, 0.0, 0.0
    for j in range(first, end):
        dist, ex, ey, ez = box_offset(px, py, pz, box_c, box_r, box_h, j)
        if dist < best:
            best, bx, by, bz = dist, ex, ey, ez
    return best, bx, by, bz


@jit
def goal_attraction(
    px: float,
    py: float,
    pz: float,
    goal: FloatArray,
    model: int,
    l1: float,
    use_m: bool,
    cos_phi: float,
    sin_phi: float,
) -> tuple[float, float, float, float, float, float, float]:
    """The attraction at X: eq. (5) of eq. (3) (``model`` 0, APF), or eq. (16) (eq. 14 when
    ``use_m`` is False) rotated about z by the angle whose cosine and sine are given (eq. 12).

    :return: ``(|d_XG|, n_XG (3), force (3))``; all zero at the goal itself.
    """
    gx, gy, gz = goal[0] - px, goal[1] - py, goal[2] - pz
    r = math.sqrt(gx * gx + gy * gy + gz * gz)
    if r == 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    nx, ny, nz = gx / r, gy / r, gz / r
    if model == _APF:
        fa = attractive_force(r, l1)
        return r, nx, ny, nz, fa * nx, fa * ny, fa * nz
    fa = modified_attractive_force(r, l1, distance_factor(r) if use_m else 1.0)
    ax, ay = fa * nx, fa * ny
    return r, nx, ny, nz, cos_phi * ax - sin_phi * ay, sin_phi * ax + cos_phi * ay, fa * nz


@jit
def repulsion(
    d: float, r: float, model: int, l2: float, d_o: float, a: float
) -> tuple[float, float]:
    """An obstacle's repulsion ``d < d_o`` metres away, ``r`` from the goal: eq. (5) of eq. (4)
    (``model`` APF) or ``F_rep1 + F_rep2`` of eq. (10) (MPF).

    :return: ``(component along n_OX, F_rep2's coefficient along n_XG)`` (0 for the APF).
    """
    if model == _APF:
        return repulsive_force(d, l2, d_o), 0.0
    return modified_repulsive_force(d, r, l2, d_o, a)


@jit
def sphere_repulsion(
    px: float,
    py: float,
    pz: float,
    spheres: FloatArray,
    i: int,
    r: float,
    model: int,
    l2: float,
    a: float,
) -> tuple[bool, float, float, float, float]:
    """The repulsion of ball ``i`` at X: eq. (5) of eq. (4) (APF) or ``F_rep1 + F_rep2`` of eq.
    (10) (MPF) within its d_o.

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
    c, cg = repulsion(d, r, model, l2, d_o, a)
    return True, c * ux, c * uy, c * uz, cg


@jit
def group_repulsion(
    px: float,
    py: float,
    pz: float,
    groups: FloatArray,
    g: int,
    d: float,
    ux: float,
    uy: float,
    uz: float,
    r: float,
    model: int,
    l2: float,
    a: float,
    u_repmax: float,
) -> tuple[bool, float, float, float, float]:
    """The repulsion of box group ``g`` at X, given the distance ``d`` and direction ``n_OX`` to
    its nearest box (:func:`nearest_box_group`): as :func:`sphere_repulsion`, and the MPF's
    ``F_rep3`` (eq. 10) inside the inner radius of an open obstacle (eq. 8, third case).

    :return: ``(acts, F along n_OX as (x, y, z), F_rep2's coefficient along n_XG)``; the
        coefficient is 0 for the APF and in the inner regime.
    """
    d_o = groups[g, 5]
    r_in = groups[g, 6]
    if model == _MPF and r_in > 0.0:
        cx, cy, cz = px - groups[g, 2], py - groups[g, 3], pz - groups[g, 4]
        if cx * cx + cy * cy + cz * cz < r_in * r_in:
            c = max_repulsive_force(d, u_repmax)
            return True, c * ux, c * uy, c * uz, 0.0
    if d >= d_o:
        return False, 0.0, 0.0, 0.0, 0.0
    c, cg = repulsion(d, r, model, l2, d_o, a)
    return True, c * ux, c * uy, c * uz, cg


@jit
def field_force(
    px: float,
    py: float,
    pz: float,
    goal: FloatArray,
    spheres: FloatArray,
    box_c: FloatArray,
    box_r: FloatArray,
    box_h: FloatArray,
    groups: FloatArray,
    model: int,
    l1: float,
    l2: float,
    a: float,
    use_m: bool,
    u_repmax: float,
    cos_phi: float,
    sin_phi: float,
) -> tuple[float, float, float]:
    """Total force at X, eq. (5): attraction plus the superposed repulsions of every obstacle.

    ``model`` 0 (APF): eq. (3)-(5). ``model`` 1 (MPF): attraction of eq. (16) (``M = 1`` when
    ``use_m`` is False: eq. 14) rotated about z by the angle whose cosine and sine are given
    (``F(X)`` of eq. 12); repulsion of eq. (10), ``F_rep1 + F_rep2`` within d_o, ``F_rep3``
    inside the inner radius of an open obstacle (eq. 8, third case). The terms are
    :func:`goal_attraction`, :func:`sphere_repulsion` and :func:`group_repulsion`, summed in
    the order of the obstacles (:func:`predict_path` sums them in the same order).

    :param goal: (3,) goal G, m.
    :return: the force (x, y, z); (0, 0, 0) at the goal itself.
    """
    r, nx, ny, nz, fx, fy, fz = goal_attraction(
        px, py, pz, goal, model, l1, use_m, cos_phi, sin_phi
    )
    if r == 0.0:
        return 0.0, 0.0, 0.0
    goal_pull = 0.0  # sum of the F_rep2 components along n_XG (stays +0.0 for the APF)
    for i in range(spheres.shape[0]):
        hit, ax, ay, az, cg = sphere_repulsion(px, py, pz, spheres, i, r, model, l2, a)
        if hit:
            fx, fy, fz, goal_pull = fx + ax, fy + ay, fz + az, goal_pull + cg
    for g in range(groups.shape[0]):
        d, ux, uy, uz = nearest_box_group(
            px, py, pz, box_c, box_r, box_h, int(groups[g, 0]), int(groups[g, 1])
        )
        hit, ax, ay, az, cg = group_repulsion(
            px, py, pz, groups, g, d, ux, uy, uz, r, model, l2, a, u_repmax
        )
        if hit:
            fx, fy, fz, goal_pull = fx + ax, fy + ay, fz + az, goal_pull + cg
    return fx + goal_pull * nx, fy + goal_pull * ny, fz + goal_pull * nz


@jit
def cycle_force(ax: float, ay: float, az: float, bx: float, by: float, bz: float) -> float:
    """H judged over two consecutive steps: the distance from 0 to the segment between the
    forces ``a`` and ``b`` (the smallest force in their convex hull).

    ~0 when the two forces oppose each other (the two-step cycle of a discrete-time trap),
    ``min(|a|, |b|)`` when they point the same way.
    """
    dx, dy, dz = bx - ax, by - ay, bz - az
    dd = dx * dx + dy * dy + dz * dz
    t = 0.0
    if dd > 0.0:
        t = -(ax * dx + ay * dy + az * dz) / dd
        t = min(max(t, 0.0), 1.0)
    qx, qy, qz = ax + t * dx, ay + t * dy, az + t * dz
    return math.sqrt(qx * qx + qy * qy + qz * qz)


#: Slack of the bounds by which :func:`predict_path` skips obstacles, m per path step: far
#: above the rounding of coordinates up to the env's bound of 1e6 m (about 1e-10 m per
#: operation).
REACH_SLACK = 1e-6
#: Relative slack of the same bounds: box distances are computed with rotations orthonormal
#: to 1e-9 (``obstacles._ROTATION_TOL``), so they are 1-Lipschitz and norm-preserving to ~3e-9.
REACH_SLACK_REL = 1e-8


@jit
def reach_slack(n_steps: int, step: float) -> float:
    """The slack of the skipping bounds for a path of ``n_steps`` steps of ``step`` metres."""
    return REACH_SLACK * (1.0 + n_steps) + REACH_SLACK_REL * n_steps * step


@jit
def _first_step(gap: float, step: float, n_steps: int) -> int:
    """The first path point (index) that may lie ``gap`` metres closer to an obstacle than X:
    ``floor(gap / step)`` (point k is within ``k * step`` of X), 0 for ``gap <= 0`` (or NaN),
    ``n_steps`` (none of the path's points) beyond the path."""
    if not gap > 0.0:
        return 0
    k = gap / step
    return n_steps if k >= n_steps else int(k)


@jit
def first_steps(
    px: float,
    py: float,
    pz: float,
    n_steps: int,
    step: float,
    spheres: FloatArray,
    box_c: FloatArray,
    box_r: FloatArray,
    box_h: FloatArray,
    groups: FloatArray,
    model: int,
    first_s: NDArray[np.int64],
    first_g: NDArray[np.int64],
) -> None:
    """For a path of ``n_steps`` steps of ``step`` metres from X: the first point at which each
    obstacle can act (``first_s`` per ball, ``first_g`` per box group; ``n_steps``: at none).

    Point k of the path lies within ``k * step`` of X and distances are 1-Lipschitz, so an
    obstacle farther from X than its reach (d_o; for an open obstacle in the MPF also the inner
    radius around its centroid) plus ``k * step`` (plus :func:`reach_slack`) exerts no force at
    the first k points: :func:`predict_path` skips it there, which changes no sum.
    """
    slack = reach_slack(n_steps, step)
    for i in range(spheres.shape[0]):
        ox, oy, oz = px - spheres[i, 0], py - spheres[i, 1], pz - spheres[i, 2]
        gap = math.sqrt(ox * ox + oy * oy + oz * oz) - spheres[i, 3] - spheres[i, 4] - slack
        first_s[i] = _first_step(gap, step, n_steps)
    for g in range(groups.shape[0]):
        d, _, _, _ = nearest_box_group(
            px, py, pz, box_c, box_r, box_h, int(groups[g, 0]), int(groups[g, 1])
        )
        k = _first_step(d - groups[g, 5] - slack, step, n_steps)
        if model == _MPF and groups[g, 6] > 0.0:
            cx, cy, cz = px - groups[g, 2], py - groups[g, 3], pz - groups[g, 4]
            gap = math.sqrt(cx * cx + cy * cy + cz * cz) - groups[g, 6] - slack
            k = min(k, _first_step(gap, step, n_steps))
        first_g[g] = k


@jit
def predict_path(
    out: FloatArray,
    n_steps: int,
    step: float,
    judge: int,
    goal: FloatArray,
    spheres: FloatArray,
    box_c: FloatArray,
    box_r: FloatArray,
    box_h: FloatArray,
    groups: FloatArray,
    model: int,
    l1: float,
    l2: float,
    a: float,
    use_m: bool,
    u_repmax: float,
    cos_phi: float,
    sin_phi: float,
) -> tuple[int, bool, float]:
    """The paper's point-mass gradient path (Table 1) from ``out[0]``: ``n_steps`` steps of
    ``step`` metres along the total force, written to ``out[1:]``; a step that can reach the
    goal ends on it (the path stops there).

    The force is :func:`field_force`'s sum, written out here (its terms are the same kernels,
    in the same order, so the two agree bit for bit: ``tests/baselines/test_potentials.py``):
    compiled, a call of a function that loops over arrays costs numba's reference counting
    of them on every call, which was most of a step's time. Obstacles that cannot reach the
    path's first points are skipped there (:func:`first_steps`; they would add nothing).

    :param out: (n_steps + 1, 3), ``out[0]`` the start X.
    :param judge: also return H judged over the path's first ``judge`` points (0: none;
        :func:`cycle_force` of each pair of consecutive forces, smallest over them; at one
        point, ``|F(X)|``).
    :return: ``(number of points written, reached the goal, H or inf)``.
    """
    first_s = np.empty(spheres.shape[0], dtype=np.int64)
    first_g = np.empty(groups.shape[0], dtype=np.int64)
    slack, shrink = reach_slack(n_steps, step), 1.0 - REACH_SLACK_REL
    first_steps(out[0, 0], out[0, 1], out[0, 2], n_steps, step, spheres, box_c, box_r, box_h,
                groups, model, first_s, first_g)  # fmt: skip
    h = math.inf
    qx, qy, qz = 0.0, 0.0, 0.0
    for k in range(n_steps):
        px, py, pz = out[k, 0], out[k, 1], out[k, 2]
        # field_force(px, py, pz, ...), without the obstacles that cannot act yet
        r, nx, ny, nz, fx, fy, fz = goal_attraction(
            px, py, pz, goal, model, l1, use_m, cos_phi, sin_phi
        )
        if r == 0.0:
            fx, fy, fz = 0.0, 0.0, 0.0
        else:
            goal_pull = 0.0
            for i in range(spheres.shape[0]):
                if k < first_s[i]:
                    continue
                hit, ax, ay, az, cg = sphere_repulsion(px, py, pz, spheres, i, r, model, l2, a)
                if hit:
                    fx, fy, fz, goal_pull = fx + ax, fy + ay, fz + az, goal_pull + cg
            for g in range(groups.shape[0]):
                if k < first_g[g]:
                    continue
                # nearest_box_group(...); outside the inner regime (group_repulsion's test)
                # the group acts only if its nearest box lies within d_o, so a box whose slab
                # bound lies beyond d_o is skipped
                inner = False
                if model == _MPF and groups[g, 6] > 0.0:
                    cx, cy, cz = px - groups[g, 2], py - groups[g, 3], pz - groups[g, 4]
                    inner = cx * cx + cy * cy + cz * cz < groups[g, 6] * groups[g, 6]
                reach = groups[g, 5] + slack
                d, ux, uy, uz = math.inf, 1.0, 0.0, 0.0
                for j in range(int(groups[g, 0]), int(groups[g, 1])):
                    rx, ry, rz, lx, ly, lz = box_frame(px, py, pz, box_c, box_r, j)
                    if not inner and box_gap(lx, ly, lz, box_h, j) * shrink > reach:
                        continue
                    dist, ex, ey, ez = box_distance(rx, ry, rz, lx, ly, lz, box_r, box_h, j)
                    if dist < d:
                        d, ux, uy, uz = dist, ex, ey, ez
                hit, ax, ay, az, cg = group_repulsion(
                    px, py, pz, groups, g, d, ux, uy, uz, r, model, l2, a, u_repmax
                )
                if hit:
                    fx, fy, fz, goal_pull = fx + ax, fy + ay, fz + az, goal_pull + cg
            fx, fy, fz = fx + goal_pull * nx, fy + goal_pull * ny, fz + goal_pull * nz
        fn = math.sqrt(fx * fx + fy * fy + fz * fz)
        if k < judge:
            hk = fn if k == 0 else cycle_force(qx, qy, qz, fx, fy, fz)
            h = min(h, hk)
            qx, qy, qz = fx, fy, fz
        gx, gy, gz = goal[0] - px, goal[1] - py, goal[2] - pz
        if gx * gx + gy * gy + gz * gz <= step * step:
            out[k + 1, 0], out[k + 1, 1], out[k + 1, 2] = goal[0], goal[1], goal[2]
            return k + 2, True, h
        if fn == 0.0:
            return k + 1, False, h
        out[k + 1, 0] = px + step * fx / fn
        out[k + 1, 1] = py + step * fy / fn
        out[k + 1, 2] = pz + step * fz / fn
    return n_steps + 1, False, h


#: Margins of :func:`approach_guard` (relative): it starts to hold when the goal is within
#: ``GUARD_ENTER`` turning radii of the turning circle's centre (or that much too steep), and
#: turns in once it is beyond ``GUARD_EXIT`` (hysteresis, so it does not chatter at the edge).
GUARD_ENTER = 1.1
GUARD_EXIT = 1.4


@jit
def approach_guard(
    x: FloatArray,
    goal: FloatArray,
    radius: float,
    max_pitch: float,
    holding: bool,
) -> tuple[bool, float, float, float]:
    """Whether a rate-limited vehicle must open the distance before it turns onto the goal, and
    the direction to fly meanwhile.

    A vehicle at constant speed with turning radius ``radius`` cannot reach a goal that lies
    inside the horizontal turning circle on the goal's side, nor one below or above it more
    steeply than ``max_pitch``: pursuing it, it orbits the goal for ever (the vehicle-setting
    twin of the paper's "rotation unreachable"). Then it holds its heading, pitching towards the
    goal's depth (within the limit), until the goal is reachable with a margin (hysteresis).

    :param x: (5,) state ``[x, y, z, theta, psi]``.
    :param goal: (3,) goal, m.
    :param radius: turning radius ``speed / max_rate``, m.
    :param max_pitch: pitch limit, rad.
    :param holding: whether the previous step held.
    :return: ``(hold, dx, dy, dz)``: the direction is meaningful only when ``hold``.
    """
    gx, gy, gz = goal[0] - x[0], goal[1] - x[1], goal[2] - x[2]
    cp, sp = math.cos(x[4]), math.sin(x[4])
    fwd = cp * gx + sp * gy
    lat = -sp * gx + cp * gy
    horiz = math.sqrt(gx * gx + gy * gy)
    margin = GUARD_EXIT if holding else GUARD_ENTER
    inside = math.sqrt(fwd * fwd + (abs(lat) - radius) ** 2) < radius * margin
    steep = abs(gz) * margin > horiz * math.tan(max_pitch)
    if not (inside or steep):
        return False, 0.0, 0.0, 0.0
    pitch = min(max(math.atan2(-gz, horiz), -max_pitch), max_pitch)
    cth = math.cos(pitch)
    return True, cp * cth, sp * cth, -math.sin(pitch)


@jit
def path_point(path: FloatArray, n: int, length: float) -> tuple[float, float, float]:
    """The point ``length`` metres along the polyline ``path[:n]`` (its end if shorter)."""
    travelled = 0.0
    for k in range(n - 1):
        dx = path[k + 1, 0] - path[k, 0]
        dy = path[k + 1, 1] - path[k, 1]
        dz = path[k + 1, 2] - path[k, 2]
        seg = math.sqrt(dx * dx + dy * dy + dz * dz)
        if travelled + seg >= length and seg > 0.0:
            f = (length - travelled) / seg
            return path[k, 0] + f * dx, path[k, 1] + f * dy, path[k, 2] + f * dz
        travelled += seg
    return path[n - 1, 0], path[n - 1, 1], path[n - 1, 2]


# ----------------------------------------------------------------------------------------------
# N vehicles in one compiled loop
# ----------------------------------------------------------------------------------------------

#: Columns of the per-slot settings of :func:`plan_slots` (:class:`SlotBatch.settings`).
SETTINGS = ("l1", "l2", "a", "m", "u_repmax", "step", "lookahead", "hold", "radius", "speed")
_L1, _L2, _A, _M, _UREP, _STEP, _LOOK, _HOLD, _RADIUS, _SPEED = range(len(SETTINGS))


@jit
def plan_slots(
    active: NDArray[np.bool_],
    states: FloatArray,
    currents: FloatArray,
    goals: FloatArray,
    spheres: FloatArray,
    box_c: FloatArray,
    box_r: FloatArray,
    box_h: FloatArray,
    groups: FloatArray,
    sizes: NDArray[np.int64],
    settings: FloatArray,
    max_pitch: FloatArray,
    model: int,
    use_m: bool,
    rotation: bool,
    synthesis: bool,
    theta: FloatArray,
    b: FloatArray,
    holding: NDArray[np.bool_],
    infeasible: NDArray[np.int64],
    paths: FloatArray,
    turns: FloatArray,
    directions: FloatArray,
    targets: FloatArray,
    stagnation: FloatArray,
    angles: FloatArray,
    feasible: NDArray[np.bool_],
) -> None:
    """One step of N potential-field planners: :meth:`PotentialFieldPlanner.act` for each slot,
    with the same kernels in the same order (so slot i gives what a single planner gives, bit
    for bit), up to the direction handed to the steering law.

    :param active: (N,) the slots to step; the others are skipped (nothing of theirs is read or
        written).
    :param states: (N, 5) true states.
    :param currents: (N, 3) currents at the vehicles, m/s.
    :param goals: (N, 3) goals, m.
    :param spheres: (N, Ms, 6), ``box_c`` (N, Mb, 3), ``box_r`` (N, Mb, 3, 3), ``box_h``
        (N, Mb, 3), ``groups`` (N, Mg, 7): each slot's :class:`FieldObstacles`, padded.
    :param sizes: (N, 5) per slot: its numbers of spheres, boxes and groups (the rows of the
        padded arrays that are its own), ``n_look`` and ``n_judge`` (path steps).
    :param settings: (N, len(SETTINGS)) per slot, the columns :data:`SETTINGS` (``radius`` NaN:
        no turn-rate limit, no approach guard).
    :param max_pitch: (N,) pitch limits, rad.
    :param model: ``_APF`` or ``_MPF``; ``use_m``, ``rotation``, ``synthesis``: the planner's
        switches (shared by the slots).
    :param theta: (N,) the random angles.
    :param b: (N,) the held attenuation B, updated in place.
    :param holding: (N,) the approach guard's flag, updated in place (this step's).
    :param infeasible: (N,) infeasible velocity-synthesis steps so far, updated in place.
    :param paths: (N, L, 3) and ``turns`` (N, L, 3), scratch for the predicted paths
        (``L >= max(n_look, n_judge) + 1``).
    :param directions: (N, 3) written: the water-relative direction for the steering law.
    :param targets: (N, 3) written: the points steered to.
    :param stagnation: (N,) written: H judged on the predicted path (inf without rotation).
    :param angles: (N,) written: the rotation angle B theta, rad.
    :param feasible: (N,) written: this step's velocity synthesis was feasible.
    """
    for i in range(states.shape[0]):
        if not active[i]:
            continue
        x = states[i]
        goal = goals[i]
        s = settings[i]
        ns, nb, ng = sizes[i, 0], sizes[i, 1], sizes[i, 2]
        n_look, n_judge = sizes[i, 3], sizes[i, 4]
        sp, bc, br, bh = spheres[i, :ns], box_c[i, :nb], box_r[i, :nb], box_h[i, :nb]
        gr = groups[i, :ng]
        path = paths[i]
        path[0, 0], path[0, 1], path[0, 2] = x[0], x[1], x[2]
        if rotation:
            n, _, h = predict_path(
                path, max(n_look, n_judge), s[_STEP], n_judge, goal, sp, bc, br, bh, gr,
                model, s[_L1], s[_L2], s[_A], use_m, s[_UREP], 1.0, 0.0,
            )  # fmt: skip
            att = 0.0 if math.isinf(h) else attenuation(h, s[_M])
            b[i] = max(att, b[i] * s[_HOLD])
        else:
            n, _, h = predict_path(
                path, n_look, s[_STEP], 0, goal, sp, bc, br, bh, gr,
                model, s[_L1], s[_L2], s[_A], use_m, s[_UREP], 1.0, 0.0,
            )  # fmt: skip
        angle = b[i] * theta[i]
        if angle != 0.0 and abs(angle) > 1e-9:
            path = turns[i]
            path[0, 0], path[0, 1], path[0, 2] = x[0], x[1], x[2]
            n, _, _ = predict_path(
                path, n_look, s[_STEP], 0, goal, sp, bc, br, bh, gr,
                model, s[_L1], s[_L2], s[_A], use_m, s[_UREP], math.cos(angle), math.sin(angle),
            )  # fmt: skip
        tx, ty, tz = path_point(path, n, s[_LOOK])
        hold = False
        dx, dy, dz = 0.0, 0.0, 0.0
        radius = s[_RADIUS]
        if not math.isnan(radius) and tx == goal[0] and ty == goal[1] and tz == goal[2]:
            hold, dx, dy, dz = approach_guard(x, goal, radius, max_pitch[i], holding[i])
        holding[i] = hold
        if not hold:
            dx, dy, dz = tx - x[0], ty - x[1], tz - x[2]
            norm = math.sqrt(dx * dx + dy * dy + dz * dz)
            if norm == 0.0:  # no force anywhere (an empty field): keep the present heading
                ct = math.cos(x[3])
                dx, dy, dz, norm = math.cos(x[4]) * ct, math.sin(x[4]) * ct, -math.sin(x[3]), 1.0
            dx, dy, dz = dx / norm, dy / norm, dz / norm
        ok = True
        if synthesis:
            c = currents[i]
            dx, dy, dz, ok = synthesize(dx, dy, dz, c[0], c[1], c[2], s[_SPEED])
            if not ok:
                infeasible[i] += 1
        feasible[i] = ok
        directions[i, 0], directions[i, 1], directions[i, 2] = dx, dy, dz
        targets[i, 0], targets[i, 1], targets[i, 2] = tx, ty, tz
        stagnation[i], angles[i] = h, angle


# ----------------------------------------------------------------------------------------------
# Planners
# ----------------------------------------------------------------------------------------------


class _TaskSettings(NamedTuple):
    """What a :class:`PotentialFieldPlanner` derives from its task (:meth:`reset`)."""

    params: FieldParams
    speed: float
    step: float
    max_change: float
    max_pitch: float
    lookahead: float
    radius: float | None
    n_look: int
    n_judge: int
    hold: float


class PotentialFieldPlanner(Planner):
    """A potential-field planner acting through the env's action interface.

    :param model: ``"apf"`` (eq. 2-5) or ``"mpf"`` (eq. 8-16).
    :param obstacles: ``"map"`` (true obstacle descriptors from the scene) or ``"sonar"`` (the
        current step's sonar hit points, each a point obstacle).
    :param rotation: MPF only: rotate the attraction by F(X) (eq. 12-14).
    :param distance_factor: MPF only: multiply the attraction by M(X) (eq. 15-16).
    :param velocity_synthesis: turn the desired ground direction into a water heading with
        eq. (6)-(7); without it the vehicle heads along the desired direction and drifts.
    :param paper_b: MPF with rotation only: the paper's memoryless ``B(X) = exp(-H(X)^m)`` as
        printed (eq. 13, H the force magnitude at X alone; no look-ahead, no hold), instead of
        the discrete-time B (judged on the predicted path and held; module docstring).
    :param params: :class:`FieldParams` fields overriding the task's own values
        (``task.planner_params``, the paper's table for the paper tasks:
        :data:`PAPER_PARAMS`); an unknown name raises ``TypeError``.

    After each :meth:`act`, :attr:`last` holds what the planner did: ``vs_feasible`` (this
    step's velocity synthesis), ``vs_infeasible_steps`` (count so far), ``attenuation`` (the held
    B), ``stagnation`` (H judged on the predicted path; inf without rotation), ``rotation`` (the
    angle B theta, rad), ``target`` (the point steered to) and ``holding`` (the approach guard).
    :meth:`record` reports the episode's ``vs_infeasible_steps``. For N vehicles,
    :meth:`predict` steps every slot in one compiled loop (:func:`plan_slots`) and
    ``slot_planner(i)`` is slot i's planner, ``last`` included; :attr:`vectorised` ``= False``
    runs the per-slot reference path instead (the same actions, bit for bit).
    """

    name = "potential-field"

    def __init__(
        self,
        model: str = "mpf",
        *,
        obstacles: str = "map",
        rotation: bool = True,
        distance_factor: bool = True,
        velocity_synthesis: bool = True,
        paper_b: bool = False,
        **params: Any,
    ) -> None:
        if model not in MODELS:
            raise ValueError(f"model must be one of {MODELS}, got {model!r}")
        if obstacles not in PERCEPTION:
            raise ValueError(f"obstacles must be one of {PERCEPTION}, got {obstacles!r}")
        resolve_params(model, None, params)  # fail early on an unknown or invalid parameter
        self.model = model
        self.obstacles = obstacles
        self.rotation = bool(rotation) and model == "mpf"
        self.distance_factor = bool(distance_factor)
        self.velocity_synthesis = bool(velocity_synthesis)
        self.paper_b = bool(paper_b) and self.rotation
        self.overrides = dict(params)
        self.params: FieldParams | None = None
        self.theta = 0.0
        self.last: dict[str, Any] = {}
        #: :meth:`predict` runs the N slots in one compiled loop (:func:`plan_slots`); ``False``:
        #: the per-slot reference path of :meth:`Planner.predict` (copies calling :meth:`act`),
        #: which gives the same actions bit for bit (``tests/baselines/test_planners.py``).
        self.vectorised = True
        self._batch: SlotBatch | None = None
        self._settings_cache: dict[str, tuple[Task, _TaskSettings]] = {}

    def __repr__(self) -> str:
        flags = []
        if self.model == "mpf":
            flags += [f"rotation={self.rotation}", f"distance_factor={self.distance_factor}"]
            if self.paper_b:
                flags.append("paper_b=True")
        flags += [f"velocity_synthesis={self.velocity_synthesis}", f"obstacles={self.obstacles!r}"]
        extra = "".join(f", {k}={v!r}" for k, v in self.overrides.items())
        return f"{type(self).__name__}({self.model!r}, {', '.join(flags)}{extra})"

    def reset(self, task: Task, seed: int | None = None, scene: Scene | None = None) -> None:
        """Resolve the parameters for ``task``, read the scene, draw theta from the planner's
        generator and clear the held attenuation.

        :param task: the env's task.
        :param seed: seed of the planner's generator (theta).
        :param scene: the episode's scene (needed for the goal, and for the obstacles in map
            mode); ``None`` uses the task's own start/goal and obstacles (its paper-exact form).
        """
        super().reset(task, seed, scene)
        s = self._task_settings(task)
        p = self.params = s.params
        obstacles = task.obstacles if scene is None else scene.obstacles
        self._goal = np.asarray(task.goal if scene is None else scene.goal, dtype=float)
        self._map = FieldObstacles.from_obstacles(obstacles, p.d_o, p.R)
        self._sonar_d_o = p.d_o if p.d_o is not None else _sonar_influence(obstacles)
        self._speed, self._step, self._max_change, self._max_pitch = s[1:5]
        self._lookahead, self._radius, self._n_look, self._n_judge, self._hold = s[5:]
        self._holding = False
        self._path = np.zeros((max(self._n_look, self._n_judge) + 1, 3))
        self._turn = np.zeros((self._n_look + 1, 3))
        sign = 1.0 if self.np_random.random() < 0.5 else -1.0
        self.theta = sign * float(self.np_random.uniform(p.theta_min, p.theta_max))
        self._b = 0.0
        self._infeasible = 0
        self.last = {}
        _warm_up(self._map)

    def _task_settings(self, task: Task) -> _TaskSettings:
        """What :meth:`reset` derives from the task alone, kept for the task last seen (shared
        by the slot copies: an episode start costs only its scene and theta)."""
        cached = self._settings_cache.get("task")
        if cached is not None and cached[0] is task:
            return cached[1]  # type: ignore[no-any-return]
        p = resolve_params(self.model, task, self.overrides)
        step = task.speed * task.dt
        if p.lookahead is not None:
            look = p.lookahead
        elif task.max_rate is None:
            look = step
        else:
            look = task.speed / task.max_rate
        n_look = max(1, math.ceil(look / step - 1e-9))
        settings = _TaskSettings(
            params=p,
            speed=float(task.speed),
            step=step,
            max_change=task.vehicle.max_change(task.dt),
            max_pitch=float(task.max_pitch),
            lookahead=float(look),
            radius=None if task.max_rate is None else task.speed / task.max_rate,
            n_look=n_look,
            # the paper's B (mpf-paper-b): judged at X alone, not held
            n_judge=1 if self.paper_b else max(n_look, math.ceil(p.horizon / step - 1e-9)),
            hold=0.0 if self.paper_b else math.exp(-step / p.escape_length),
        )
        self._settings_cache["task"] = (task, settings)
        return settings

    def _obstacle_arrays(self, truth: VehicleTruth) -> FieldObstacles:
        if self.obstacles == "map":
            return self._map
        points = self._hit_points(truth.state, truth.measured_ranges)
        return FieldObstacles.from_points(points, self._sonar_d_o)

    def _hit_points(self, state: FloatArray, ranges: FloatArray) -> FloatArray:
        """Sonar mode: the (K, 3) earth-frame hit points of the exact scan ``ranges`` taken from
        ``state``."""
        rotation = body_to_earth(state[3:4], state[4:5])[0]
        return self.task.sonar.hit_points(state[:3], rotation, ranges)

    def record(self) -> dict[str, Any]:
        """``{"vs_infeasible_steps": steps of this episode where velocity synthesis was
        infeasible}``."""
        return {"vs_infeasible_steps": self._infeasible}

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
        truth: Truth | None = None,
    ) -> tuple[np.ndarray, Any]:
        """The actions of N vehicles, :meth:`Planner.predict` vectorised: one compiled loop over
        the slots (:func:`plan_slots`, the kernels :meth:`act` calls, in its order), then one
        :func:`~auvbench.baselines.steering.steering_action` over the N rows. Slots whose episode
        starts (``episode_start``, or a slot's first call) are reset from ``truth.scenes[i]`` and
        ``truth.seeds[i]`` as :meth:`Planner.predict` resets its copies, so every slot acts, bit
        for bit, as a single planner would. In sonar mode the hit points are taken per slot.
        Slots that ``truth.active`` marks inactive are skipped, as :meth:`Planner.predict` skips
        them.

        Arguments, return value and errors as :meth:`Planner.predict`.
        """
        if not self.vectorised:
            self._batch = None  # the per-slot copies of Planner.predict hold the state
        if truth is None or not self.vectorised:  # (no truth: Planner.predict raises)
            return super().predict(observation, state, episode_start, deterministic, truth)
        n, batched = self._batch_shape(observation, truth)
        batch = self._batch
        if batch is None or batch.n != n:
            batch = self._batch = SlotBatch(n)
        batch.take_back()
        starts = ~batch.started
        if episode_start is not None:
            starts |= np.asarray(episode_start, dtype=bool).reshape(n)
        active = np.ones(n, dtype=bool) if truth.active is None else truth.active.reshape(n)
        for i in np.flatnonzero(starts & ~active).tolist():
            batch.defer(i)
        starts &= active
        for i in np.flatnonzero(starts).tolist():
            planner = self._spawn()
            seed = int(truth.seeds[i])
            planner.reset(truth.task, seed=seed if seed >= 0 else None, scene=truth.scenes[i])
            batch.start(i, planner)
        if self.obstacles == "sonar":
            batch.scan(truth, active)
        batch.step(self, truth.state, truth.current, active)
        rows = slice(None) if active.all() else active  # (steering is elementwise)
        actions = np.zeros((n, 2), dtype=np.float32)
        actions[rows] = steering_action(
            truth.state[rows], batch.directions[rows], batch.max_change[rows],
            batch.max_pitch[rows],
        )  # fmt: skip
        return (actions if batched else actions[0]), None

    def slot_planner(self, slot: int = 0) -> Planner | None:
        """The single-vehicle planner of ``slot``, with the slot's present state (``theta``,
        the held B, ``last``, ...); changes made to it are taken back at the next
        :meth:`predict`. ``None`` before the slot's first call."""
        if self._batch is None:
            return super().slot_planner(slot)
        return self._batch.planner(slot) if slot < self._batch.n else None

    def _spawn(self) -> Planner:
        clone = super()._spawn()
        assert isinstance(clone, PotentialFieldPlanner)
        clone._batch = None
        return clone

    def act(self, observation: dict[str, np.ndarray], truth: VehicleTruth) -> np.ndarray:
        """The action for the present step, from the true state (``truth.state``,
        ``truth.current``, and ``truth.measured_ranges`` in sonar mode).

        :raises ValueError: :meth:`reset` was not called.
        """
        if self.params is None:
            raise ValueError("call reset(task, seed, scene) before act()")
        p = self.params
        x = np.asarray(truth.state, dtype=float)
        obs = self._obstacle_arrays(truth)
        kern = (
            self._goal, obs.spheres, obs.box_centers, obs.box_rotations, obs.box_halves,
            obs.groups, _MPF if self.model == "mpf" else _APF, p.l1, p.l2, p.a,
            self.distance_factor, p.u_repmax,
        )  # fmt: skip
        path = self._path
        path[0] = x[:3]
        if self.rotation:
            n_path = max(self._n_look, self._n_judge)
            n, _, h = predict_path(path, n_path, self._step, self._n_judge, *kern, 1.0, 0.0)
            self._b = max(_attenuation(h, p.m), self._b * self._hold)
        else:
            n, _, h = predict_path(path, self._n_look, self._step, 0, *kern, 1.0, 0.0)
        angle = self._b * self.theta
        if angle != 0.0 and abs(angle) > 1e-9:
            path = self._turn
            path[0] = x[:3]
            n, _, _ = predict_path(
                path, self._n_look, self._step, 0, *kern, math.cos(angle), math.sin(angle)
            )
        tx, ty, tz = path_point(path, n, self._lookahead)
        hold = False
        g = self._goal
        if self._radius is not None and tx == g[0] and ty == g[1] and tz == g[2]:
            hold, dx, dy, dz = approach_guard(x, g, self._radius, self._max_pitch, self._holding)
        self._holding = hold
        if not hold:
            dx, dy, dz = tx - x[0], ty - x[1], tz - x[2]
            norm = math.sqrt(dx * dx + dy * dy + dz * dz)
            if norm == 0.0:  # no force anywhere (an empty field): keep the present heading
                ct = math.cos(x[3])
                dx, dy, dz, norm = math.cos(x[4]) * ct, math.sin(x[4]) * ct, -math.sin(x[3]), 1.0
            dx, dy, dz = dx / norm, dy / norm, dz / norm
        feasible = True
        if self.velocity_synthesis:
            c = truth.current
            dx, dy, dz, feasible = synthesize(
                dx, dy, dz, float(c[0]), float(c[1]), float(c[2]), self._speed
            )
            if not feasible:
                self._infeasible += 1
        action = steering_action(x, np.array([dx, dy, dz]), self._max_change, self._max_pitch)
        self.last = {
            "vs_feasible": bool(feasible),
            "vs_infeasible_steps": self._infeasible,
            "attenuation": self._b,
            "stagnation": h,
            "rotation": angle,
            "target": (tx, ty, tz),
            "holding": hold,
        }
        return action[0].astype(np.float32)


class SlotBatch:
    """The per-slot state of N potential-field planners as the arrays of :func:`plan_slots`.

    A slot is started from a single-vehicle planner reset exactly as :meth:`Planner.predict`
    resets its copies (:meth:`start`): its goal, obstacles (padded to the largest slot), settings,
    theta, B, approach-guard flag and infeasible count are copied in, and from then on they live
    here. :meth:`planner` copies them back into that planner (``slot_planner(i)``, with ``last``);
    what a caller changes there is taken back before the next step (:meth:`take_back`).
    """

    def __init__(self, n: int) -> None:
        self.n = n
        self.planners: list[PotentialFieldPlanner | None] = [None] * n
        self.goals = np.zeros((n, 3))
        self.spheres = np.zeros((n, 0, SPHERE_COLUMNS))
        self.box_c = np.zeros((n, 0, 3))
        self.box_r = np.zeros((n, 0, 3, 3))
        self.box_h = np.zeros((n, 0, 3))
        self.groups = np.zeros((n, 0, GROUP_COLUMNS))
        self.sizes = np.zeros((n, 5), dtype=np.int64)
        self.settings = np.zeros((n, len(SETTINGS)))
        self.max_pitch = np.zeros(n)
        self.max_change = np.zeros(n)
        self.theta = np.zeros(n)
        self.b = np.zeros(n)
        self.holding = np.zeros(n, dtype=bool)
        self.infeasible = np.zeros(n, dtype=np.int64)
        self.paths = np.zeros((n, 1, 3))
        self.turns = np.zeros((n, 1, 3))
        self.directions = np.zeros((n, 3))
        self.targets = np.zeros((n, 3))
        self.stagnation = np.full(n, math.inf)
        self.angles = np.zeros(n)
        self.feasible = np.ones(n, dtype=bool)
        self.started = np.zeros(n, dtype=bool)
        self.stepped = np.zeros(n, dtype=bool)
        self.lent: set[int] = set()  # slots whose planner was handed out by planner()

    def start(self, i: int, planner: PotentialFieldPlanner) -> None:
        """Start slot ``i`` from ``planner``, just reset (map-mode obstacles from its scene)."""
        p = planner.params
        assert p is not None
        if planner.obstacles == "map":
            obs = planner._map
            ns, nb, ng = len(obs.spheres), len(obs.box_centers), len(obs.groups)
            self.spheres = _room(self.spheres, ns)
            self.box_c, self.box_r = _room(self.box_c, nb), _room(self.box_r, nb)
            self.box_h, self.groups = _room(self.box_h, nb), _room(self.groups, ng)
            self.spheres[i, :ns] = obs.spheres
            self.box_c[i, :nb] = obs.box_centers
            self.box_r[i, :nb] = obs.box_rotations
            self.box_h[i, :nb] = obs.box_halves
            self.groups[i, :ng] = obs.groups
        else:  # filled from each step's scan (scan)
            ns = nb = ng = 0
        self.planners[i] = planner
        self.goals[i] = planner._goal
        self.sizes[i] = ns, nb, ng, planner._n_look, planner._n_judge
        radius = math.nan if planner._radius is None else planner._radius
        self.settings[i] = (
            p.l1, p.l2, p.a, p.m, p.u_repmax, planner._step, planner._lookahead, planner._hold,
            radius, planner._speed,
        )  # fmt: skip
        self.max_pitch[i], self.max_change[i] = planner._max_pitch, planner._max_change
        self.theta[i], self.b[i] = planner.theta, planner._b
        self.holding[i], self.infeasible[i] = planner._holding, planner._infeasible
        length = max(planner._n_look, planner._n_judge) + 1
        self.paths, self.turns = _room(self.paths, length), _room(self.turns, length)
        self.started[i], self.stepped[i] = True, False
        self.lent.discard(i)

    def defer(self, i: int) -> None:
        """Slot ``i``'s episode started while it was inactive: it has no planner until its next
        active step starts it."""
        self.planners[i] = None
        self.started[i] = self.stepped[i] = False
        self.lent.discard(i)

    def scan(self, truth: Truth, active: NDArray[np.bool_]) -> None:
        """Sonar mode: each active slot's obstacles are the hit points of its present exact scan
        (per slot, through :meth:`PotentialFieldPlanner._hit_points`)."""
        points = {}
        for i in np.flatnonzero(active).tolist():
            planner = self.planners[i]
            assert planner is not None
            points[i] = planner._hit_points(truth.state[i], truth.measured_ranges[i])
        self.spheres = _room(self.spheres, max(len(pts) for pts in points.values()))
        for i, pts in points.items():
            k = len(pts)
            rows = self.spheres[i, :k]
            rows[:, :3] = pts
            rows[:, 3] = 0.0
            rows[:, 4] = self.planners[i]._sonar_d_o  # type: ignore[union-attr]
            rows[:, 5] = 0.0
            self.sizes[i, :3] = k, 0, 0

    def step(
        self,
        planner: PotentialFieldPlanner,
        states: FloatArray,
        currents: FloatArray,
        active: NDArray[np.bool_],
    ) -> None:
        """One step of every active slot (:func:`plan_slots`) with ``planner``'s switches."""
        plan_slots(
            active,
            np.ascontiguousarray(states, dtype=float), np.ascontiguousarray(currents, dtype=float),
            self.goals, self.spheres, self.box_c, self.box_r, self.box_h, self.groups,
            self.sizes, self.settings, self.max_pitch,
            _MPF if planner.model == "mpf" else _APF, planner.distance_factor, planner.rotation,
            planner.velocity_synthesis, self.theta, self.b, self.holding, self.infeasible,
            self.paths, self.turns, self.directions, self.targets, self.stagnation, self.angles,
            self.feasible,
        )  # fmt: skip
        self.stepped |= active

    def planner(self, i: int) -> PotentialFieldPlanner | None:
        """Slot ``i``'s planner with the slot's present state written back (``None`` before its
        first step)."""
        planner = self.planners[i]
        if planner is None or i in self.lent:  # lent since the last step: it holds the state
            return planner
        planner.theta, planner._b = float(self.theta[i]), float(self.b[i])
        planner._holding, planner._infeasible = bool(self.holding[i]), int(self.infeasible[i])
        if self.stepped[i]:
            planner.last = {
                "vs_feasible": bool(self.feasible[i]),
                "vs_infeasible_steps": planner._infeasible,
                "attenuation": planner._b,
                "stagnation": float(self.stagnation[i]),
                "rotation": float(self.angles[i]),
                "target": tuple(float(v) for v in self.targets[i]),
                "holding": planner._holding,
            }
        self.lent.add(i)
        return planner

    def take_back(self) -> None:
        """Read back the state of the planners :meth:`planner` handed out (a caller may have
        changed it, or stepped it with ``act``)."""
        for i in self.lent:
            planner = self.planners[i]
            assert planner is not None
            self.theta[i], self.b[i] = planner.theta, planner._b
            self.holding[i], self.infeasible[i] = planner._holding, planner._infeasible
        self.lent.clear()


def _room(a: np.ndarray, rows: int) -> np.ndarray:
    """``a`` (N, M, ...) with at least ``rows`` rows per slot (grown with zeros, kept as is)."""
    if a.shape[1] >= rows:
        return a
    out = np.zeros((a.shape[0], rows, *a.shape[2:]), dtype=a.dtype)
    out[:, : a.shape[1]] = a
    return out


_WARM = False


def _warm_up(obs: FieldObstacles) -> None:
    """Compile (or load from numba's cache) every kernel once per process, at reset, so the
    one-time cost does not land in the first step's compute time."""
    global _WARM
    if _WARM:
        return
    goal = np.ones(3)
    path = np.zeros((2, 3))
    for arrays in (obs, FieldObstacles.from_points(np.ones((1, 3)), 1.0)):
        kern = (
            goal, arrays.spheres, arrays.box_centers, arrays.box_rotations, arrays.box_halves,
            arrays.groups, _MPF, 1.0, 1.0, 0.5, True, 1.0,
        )  # fmt: skip
        predict_path(path, 1, 0.1, 1, *kern, 1.0, 0.0)
    path_point(path, 2, 0.05)
    approach_guard(np.zeros(5), goal, 1.0, 1.0, False)
    synthesize(1.0, 0.0, 0.0, 0.1, 0.0, 0.0, 1.0)
    attenuation(1.0, 2.0)
    _WARM = True


def _attenuation(h: float, m: float) -> float:
    return 0.0 if math.isinf(h) else attenuation(h, m)


def _sonar_influence(obstacles: tuple[Sphere | Cuboid | UShape, ...]) -> float:
    """d_o for sonar points when the parameters leave it to the obstacles: their largest."""
    return max((ob.influence for ob in obstacles), default=FieldParams.d_o or 3.0)


class APF(PotentialFieldPlanner):
    """The traditional artificial potential field, eq. (2)-(5).

    :param velocity_synthesis: with eq. (6)-(7) (the ``apf-vs`` ablation) or without (``apf``).
    :param obstacles: ``"map"`` or ``"sonar"``.
    :param params: :class:`FieldParams` overrides.
    """

    name = "apf"

    def __init__(
        self, *, velocity_synthesis: bool = False, obstacles: str = "map", **params: Any
    ) -> None:
        super().__init__(
            "apf", obstacles=obstacles, velocity_synthesis=velocity_synthesis, **params
        )
        self.name = "apf-vs" if velocity_synthesis else "apf"


class MPF(PotentialFieldPlanner):
    """The modified potential field with velocity synthesis (MPF-VS), eq. (6)-(16), and its
    ablations.

    :param rotation: rotate the attraction by F(X) (False: ``mpf-no-rotation``).
    :param distance_factor: multiply it by M(X) (False: ``mpf-no-m``).
    :param velocity_synthesis: eq. (6)-(7) (False: ``mpf-no-vs``).
    :param paper_b: the paper's memoryless B(X) as printed (``mpf-paper-b``; see
        :class:`PotentialFieldPlanner`).
    :param obstacles: ``"map"`` or ``"sonar"``.
    :param params: :class:`FieldParams` overrides.
    """

    name = "mpf-vs"

    def __init__(
        self,
        *,
        rotation: bool = True,
        distance_factor: bool = True,
        velocity_synthesis: bool = True,
        paper_b: bool = False,
        obstacles: str = "map",
        **params: Any,
    ) -> None:
        super().__init__(
            "mpf",
            obstacles=obstacles,
            rotation=rotation,
            distance_factor=distance_factor,
            velocity_synthesis=velocity_synthesis,
            paper_b=paper_b,
            **params,
        )
        off = [n for n, on in (("m", distance_factor), ("rotation", rotation)) if not on]
        if not velocity_synthesis:
            off.append("vs")
        self.name = "mpf-vs" if not off else "mpf-no-" + "-no-".join(off)
        if self.paper_b:
            self.name = "mpf-paper-b" if not off else self.name + "-paper-b"
