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

Obstacles come from the scene (``obstacles="map"``: the true descriptors, the paper's setting)
or from the sonar (``obstacles="sonar"``: the current step's hit points, each a point obstacle).
The distance ``d_XO`` to an obstacle is the shortest distance to its surface, one repulsion per
obstacle (a U-cup is one obstacle: its nearest wall).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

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
from auvbench.envs._backend import jit
from auvbench.envs.kinematics import body_to_earth
from auvbench.envs.obstacles import Cuboid, Sphere, UShape
from auvbench.envs.rollout import VehicleTruth
from auvbench.envs.tasks import Scene, Task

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


#: The paper's parameters per task (Sec. 4; SPEC section 4 table). Other tasks use the
#: :class:`FieldParams` defaults with each obstacle's own influence distance.
PAPER_PARAMS: dict[str, dict[str, dict[str, float]]] = {
    "apf": {
        "GNRON": {"l1": 2.0, "l2": 3.0, "d_o": 3.0, "m": 2.0, "R": 0.5},
        "UTrap": {"l1": 0.01, "l2": 5.0, "d_o": 5.0, "m": 2.0, "R": 1.0},
        "Clutter": {"l1": 2.8, "l2": 2.8, "d_o": 6.0, "m": 2.0},
    },
    "mpf": {
        "GNRON": {"l1": 2.0, "l2": 3.0, "a": 0.5, "d_o": 3.0, "m": 2.0, "R": 0.5},
        "UTrap": {"l1": 2.0, "l2": 3.0, "a": 0.5, "d_o": 3.0, "m": 2.0, "R": 1.0},
        "Clutter": {"l1": 2.8, "l2": 2.8, "a": 1.5, "d_o": 6.0, "m": 2.0},
    },
}
_OTHER_TASKS: dict[str, float | None] = {"d_o": None}


def resolve_params(model: str, task_name: str, overrides: dict[str, Any]) -> FieldParams:
    """The parameters of ``model`` on ``task_name``: the paper's values, then ``overrides``.

    :raises TypeError: an unknown parameter name.
    """
    known = {f.name for f in dataclasses.fields(FieldParams)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise TypeError(f"unknown planner parameter(s) {unknown}; valid: {sorted(known)}")
    base = PAPER_PARAMS[model].get(task_name, _OTHER_TASKS)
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
# Kernels (compiled by numba, or plain Python: the one switch of auvbench.envs._backend)
# ----------------------------------------------------------------------------------------------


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
    surface point to X (``n_OX``).

    A point inside a box (which the swept collision test never lets the vehicle reach, but a
    predicted path may) gets a tiny distance and the direction from that box's centre.
    """
    best, bx, by, bz = math.inf, 1.0, 0.0, 0.0
    for j in range(first, end):
        rx, ry, rz = px - box_c[j, 0], py - box_c[j, 1], pz - box_c[j, 2]
        r = box_r[j]
        # local = R^T rel, clamped to the box; the remainder, rotated back, is X - nearest point
        ex, ey, ez = 0.0, 0.0, 0.0
        for k in range(3):
            loc = r[0, k] * rx + r[1, k] * ry + r[2, k] * rz
            h = box_h[j, k]
            out = loc - h if loc > h else (loc + h if loc < -h else 0.0)
            ex += r[0, k] * out
            ey += r[1, k] * out
            ez += r[2, k] * out
        dist = math.sqrt(ex * ex + ey * ey + ez * ez)
        if dist < 1e-9:
            norm = math.sqrt(rx * rx + ry * ry + rz * rz) + 1e-300
            ex, ey, ez, dist = rx / norm, ry / norm, rz / norm, 1e-9
        else:
            ex, ey, ez = ex / dist, ey / dist, ez / dist
        if dist < best:
            best, bx, by, bz = dist, ex, ey, ez
    return best, bx, by, bz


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
    inside the inner radius of an open obstacle (eq. 8, third case).

    :param goal: (3,) goal G, m.
    :return: the force (x, y, z); (0, 0, 0) at the goal itself.
    """
    gx, gy, gz = goal[0] - px, goal[1] - py, goal[2] - pz
    r = math.sqrt(gx * gx + gy * gy + gz * gz)
    if r == 0.0:
        return 0.0, 0.0, 0.0
    nx, ny, nz = gx / r, gy / r, gz / r
    if model == _APF:
        fa = attractive_force(r, l1)
        fx, fy, fz = fa * nx, fa * ny, fa * nz
    else:
        fa = modified_attractive_force(r, l1, distance_factor(r) if use_m else 1.0)
        ax, ay = fa * nx, fa * ny
        fx, fy, fz = cos_phi * ax - sin_phi * ay, sin_phi * ax + cos_phi * ay, fa * nz
    goal_pull = 0.0  # sum of the F_rep2 components along n_XG
    for i in range(spheres.shape[0]):
        ox, oy, oz = px - spheres[i, 0], py - spheres[i, 1], pz - spheres[i, 2]
        dc = math.sqrt(ox * ox + oy * oy + oz * oz)
        d = dc - spheres[i, 3]
        d_o = spheres[i, 4]
        if d >= d_o:
            continue
        if d < 1e-9:
            d = 1e-9
        if dc == 0.0:
            ox, oy, oz, dc = 1.0, 0.0, 0.0, 1.0
        ux, uy, uz = ox / dc, oy / dc, oz / dc
        if model == _APF:
            c = repulsive_force(d, l2, d_o)
        else:
            c, cg = modified_repulsive_force(d, r, l2, d_o, a)
            goal_pull += cg
        fx += c * ux
        fy += c * uy
        fz += c * uz
    for g in range(groups.shape[0]):
        d, ux, uy, uz = nearest_box_group(
            px, py, pz, box_c, box_r, box_h, int(groups[g, 0]), int(groups[g, 1])
        )
        d_o = groups[g, 5]
        r_in = groups[g, 6]
        if model == _MPF and r_in > 0.0:
            cx, cy, cz = px - groups[g, 2], py - groups[g, 3], pz - groups[g, 4]
            if cx * cx + cy * cy + cz * cz < r_in * r_in:
                c = max_repulsive_force(d, u_repmax)
                fx += c * ux
                fy += c * uy
                fz += c * uz
                continue
        if d >= d_o:
            continue
        if model == _APF:
            c = repulsive_force(d, l2, d_o)
        else:
            c, cg = modified_repulsive_force(d, r, l2, d_o, a)
            goal_pull += cg
        fx += c * ux
        fy += c * uy
        fz += c * uz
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


@jit
def predict_path(
    out: FloatArray,
    n_steps: int,
    step: float,
    judge: bool,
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

    :param out: (n_steps + 1, 3), ``out[0]`` the start X.
    :param judge: also return H judged over the path (:func:`cycle_force` of each pair of
        consecutive forces, smallest over the path).
    :return: ``(number of points written, reached the goal, H or inf)``.
    """
    h = math.inf
    qx, qy, qz = 0.0, 0.0, 0.0
    for k in range(n_steps):
        px, py, pz = out[k, 0], out[k, 1], out[k, 2]
        fx, fy, fz = field_force(
            px, py, pz, goal, spheres, box_c, box_r, box_h, groups,
            model, l1, l2, a, use_m, u_repmax, cos_phi, sin_phi,
        )  # fmt: skip
        fn = math.sqrt(fx * fx + fy * fy + fz * fz)
        if judge:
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
# Planners
# ----------------------------------------------------------------------------------------------


class PotentialFieldPlanner(Planner):
    """A potential-field planner acting through the env's action interface.

    :param model: ``"apf"`` (eq. 2-5) or ``"mpf"`` (eq. 8-16).
    :param obstacles: ``"map"`` (true obstacle descriptors from the scene) or ``"sonar"`` (the
        current step's sonar hit points, each a point obstacle).
    :param rotation: MPF only: rotate the attraction by F(X) (eq. 12-14).
    :param distance_factor: MPF only: multiply the attraction by M(X) (eq. 15-16).
    :param velocity_synthesis: turn the desired ground direction into a water heading with
        eq. (6)-(7); without it the vehicle heads along the desired direction and drifts.
    :param params: :class:`FieldParams` fields overriding the paper's per-task values
        (:data:`PAPER_PARAMS`); an unknown name raises ``TypeError``.

    After each :meth:`act`, :attr:`last` holds what the planner did: ``vs_feasible`` (this
    step's velocity synthesis), ``vs_infeasible_steps`` (count so far), ``attenuation`` (the held
    B), ``stagnation`` (H judged on the predicted path; inf without rotation), ``rotation`` (the
    angle B theta, rad), ``target`` (the point steered to) and ``holding`` (the approach guard).
    :meth:`record` reports the episode's ``vs_infeasible_steps``.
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
        **params: Any,
    ) -> None:
        if model not in MODELS:
            raise ValueError(f"model must be one of {MODELS}, got {model!r}")
        if obstacles not in PERCEPTION:
            raise ValueError(f"obstacles must be one of {PERCEPTION}, got {obstacles!r}")
        resolve_params(model, "", params)  # fail early on an unknown or invalid parameter
        self.model = model
        self.obstacles = obstacles
        self.rotation = bool(rotation) and model == "mpf"
        self.distance_factor = bool(distance_factor)
        self.velocity_synthesis = bool(velocity_synthesis)
        self.overrides = dict(params)
        self.params: FieldParams | None = None
        self.theta = 0.0
        self.last: dict[str, Any] = {}

    def __repr__(self) -> str:
        flags = []
        if self.model == "mpf":
            flags += [f"rotation={self.rotation}", f"distance_factor={self.distance_factor}"]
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
        p = resolve_params(self.model, task.name, self.overrides)
        self.params = p
        obstacles = task.obstacles if scene is None else scene.obstacles
        self._goal = np.asarray(task.goal if scene is None else scene.goal, dtype=float)
        self._map = FieldObstacles.from_obstacles(obstacles, p.d_o, p.R)
        self._sonar_d_o = p.d_o if p.d_o is not None else _sonar_influence(obstacles)
        self._speed = float(task.speed)
        self._step = task.speed * task.dt
        self._max_change = task.vehicle.max_change(task.dt)
        self._max_pitch = float(task.max_pitch)
        if p.lookahead is not None:
            look = p.lookahead
        elif task.max_rate is None:
            look = self._step
        else:
            look = task.speed / task.max_rate
        self._lookahead = float(look)
        self._radius = None if task.max_rate is None else task.speed / task.max_rate
        self._holding = False
        self._n_look = max(1, math.ceil(look / self._step - 1e-9))
        self._n_judge = max(self._n_look, math.ceil(p.horizon / self._step - 1e-9))
        self._path = np.zeros((max(self._n_look, self._n_judge) + 1, 3))
        self._turn = np.zeros((self._n_look + 1, 3))
        sign = 1.0 if self.np_random.random() < 0.5 else -1.0
        self.theta = sign * float(self.np_random.uniform(p.theta_min, p.theta_max))
        self._hold = math.exp(-self._step / p.escape_length)
        self._b = 0.0
        self._infeasible = 0
        self.last = {}
        _warm_up(self._map)

    def _obstacle_arrays(self, truth: VehicleTruth) -> FieldObstacles:
        if self.obstacles == "map":
            return self._map
        state = truth.state
        rotation = body_to_earth(state[3:4], state[4:5])[0]
        points = self.task.sonar.hit_points(state[:3], rotation, truth.sonar_ranges)
        return FieldObstacles.from_points(points, self._sonar_d_o)

    def record(self) -> dict[str, Any]:
        """``{"vs_infeasible_steps": steps of this episode where velocity synthesis was
        infeasible}``."""
        return {"vs_infeasible_steps": self._infeasible}

    def act(self, observation: dict[str, np.ndarray], truth: VehicleTruth) -> np.ndarray:
        """The action for the present step, from the true state (``truth.state``,
        ``truth.current``, and ``truth.sonar_ranges`` in sonar mode).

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
            n, _, h = predict_path(path, self._n_judge, self._step, True, *kern, 1.0, 0.0)
            self._b = max(_attenuation(h, p.m), self._b * self._hold)
        else:
            n, _, h = predict_path(path, self._n_look, self._step, False, *kern, 1.0, 0.0)
        angle = self._b * self.theta
        if angle != 0.0 and abs(angle) > 1e-9:
            path = self._turn
            path[0] = x[:3]
            n, _, _ = predict_path(
                path, self._n_look, self._step, False, *kern, math.cos(angle), math.sin(angle)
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
        predict_path(path, 1, 0.1, True, *kern, 1.0, 0.0)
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
        obstacles: str = "map",
        **params: Any,
    ) -> None:
        super().__init__(
            "mpf",
            obstacles=obstacles,
            rotation=rotation,
            distance_factor=distance_factor,
            velocity_synthesis=velocity_synthesis,
            **params,
        )
        off = [n for n, on in (("m", distance_factor), ("rotation", rotation)) if not on]
        if not velocity_synthesis:
            off.append("vs")
        self.name = "mpf-vs" if not off else "mpf-no-" + "-no-".join(off)
