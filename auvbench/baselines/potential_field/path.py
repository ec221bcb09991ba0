"""The paper's point-mass gradient path (Table 1, :func:`predict_path`), the H judged along it
(:func:`cycle_force`), and the steering target taken on it (:func:`path_point`,
:func:`approach_guard`)."""

from __future__ import annotations

import math

import numpy as np

from auvbench.baselines.potential_field.field import (
    MPF_MODEL,
    Field,
    FieldObstacles,
    FloatArray,
    IntArray,
    Vec3,
    box_distance,
    box_frame,
    box_gap,
    goal_attraction,
    group_repulsion,
    nearest_box_group,
    sphere_repulsion,
)
from auvbench.jit import jit

#: Slack of the bounds by which :func:`predict_path` skips obstacles, m per path step: far
#: above the rounding of coordinates up to the env's bound of 1e6 m (about 1e-10 m per
#: operation).
REACH_SLACK = 1e-6
#: Relative slack of the same bounds: box distances are computed with rotations orthonormal
#: to 1e-9 (``obstacles._ROTATION_TOL``), so they are 1-Lipschitz and norm-preserving to ~3e-9.
REACH_SLACK_REL = 1e-8
#: Margins of :func:`approach_guard` (relative): it starts to hold when the goal is within
#: ``GUARD_ENTER`` turning radii of the turning circle's centre (or that much too steep), and
#: turns in once it is beyond ``GUARD_EXIT`` (hysteresis, so it does not chatter at the edge).
GUARD_ENTER = 1.1
GUARD_EXIT = 1.4


@jit
def cycle_force(a: Vec3, b: Vec3) -> float:
    """H judged over two consecutive steps: the distance from 0 to the segment between the
    forces ``a`` and ``b`` (the smallest force in their convex hull).

    ~0 when the two forces oppose each other (the two-step cycle of a discrete-time trap),
    ``min(|a|, |b|)`` when they point the same way.
    """
    ax, ay, az = a
    bx, by, bz = b
    dx, dy, dz = bx - ax, by - ay, bz - az
    dd = dx * dx + dy * dy + dz * dz
    t = 0.0
    if dd > 0.0:
        t = -(ax * dx + ay * dy + az * dz) / dd
        t = min(max(t, 0.0), 1.0)
    qx, qy, qz = ax + t * dx, ay + t * dy, az + t * dz
    return math.sqrt(qx * qx + qy * qy + qz * qz)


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
    obs: FieldObstacles,
    model: int,
    first_s: IntArray,
    first_g: IntArray,
) -> None:
    """For a path of ``n_steps`` steps of ``step`` metres from X: the first point at which each
    obstacle can act (``first_s`` per ball, ``first_g`` per box group; ``n_steps``: at none).

    Point k of the path lies within ``k * step`` of X and distances are 1-Lipschitz, so an
    obstacle farther from X than its reach (d_o; for an open obstacle in the MPF also the inner
    radius around its centroid) plus ``k * step`` (plus :func:`reach_slack`) exerts no force at
    the first k points: :func:`predict_path` skips it there, which changes no sum.
    """
    spheres, groups = obs.spheres, obs.groups
    box_c, box_r, box_h = obs.box_centers, obs.box_rotations, obs.box_halves
    slack = reach_slack(n_steps, step)
    for i in range(spheres.shape[0]):
        ox, oy, oz = px - spheres[i, 0], py - spheres[i, 1], pz - spheres[i, 2]
        gap = math.sqrt(ox * ox + oy * oy + oz * oz) - spheres[i, 3] - spheres[i, 4] - slack
        first_s[i] = _first_step(gap, step, n_steps)
    for g in range(groups.shape[0]):
        first, end = int(groups[g, 0]), int(groups[g, 1])
        d, _, _, _ = nearest_box_group(px, py, pz, box_c, box_r, box_h, first, end)
        k = _first_step(d - groups[g, 5] - slack, step, n_steps)
        if model == MPF_MODEL and groups[g, 6] > 0.0:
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
    field: Field,
    cos_phi: float,
    sin_phi: float,
) -> tuple[int, bool, float]:
    """The paper's point-mass gradient path (Table 1) from ``out[0]``: ``n_steps`` steps of
    ``step`` metres along the total force, written to ``out[1:]``; a step that can reach the
    goal ends on it (the path stops there).

    The force is :func:`~.field.field_force`'s sum (eq. 2-16) rotated by ``(cos_phi, sin_phi)``,
    written out here (its terms are the same kernels, in the same order, so the two agree bit
    for bit: ``tests/baselines/test_potentials.py``): compiled, a call of a function that loops
    over arrays costs numba's reference counting of them on every call, which was most of a
    step's time. Obstacles that cannot reach the path's first points are skipped there
    (:func:`first_steps`; they would add nothing).

    :param out: (n_steps + 1, 3), ``out[0]`` the start X.
    :param judge: also return H judged over the path's first ``judge`` points (0: none;
        :func:`cycle_force` of each pair of consecutive forces, smallest over them; at one
        point, ``|F(X)|``).
    :return: ``(number of points written, reached the goal, H or inf)``.
    """
    goal, obs, gains = field.goal, field.obstacles, field.gains
    spheres, groups = obs.spheres, obs.groups
    box_c, box_r, box_h = obs.box_centers, obs.box_rotations, obs.box_halves
    first_s = np.empty(spheres.shape[0], dtype=np.int64)
    first_g = np.empty(groups.shape[0], dtype=np.int64)
    slack, shrink = reach_slack(n_steps, step), 1.0 - REACH_SLACK_REL
    first_steps(out[0, 0], out[0, 1], out[0, 2], n_steps, step, obs, gains.model, first_s, first_g)
    h = math.inf
    q = (0.0, 0.0, 0.0)
    for k in range(n_steps):
        px, py, pz = out[k, 0], out[k, 1], out[k, 2]
        # field_force(px, py, pz, ...), without the obstacles that cannot act yet
        r, nx, ny, nz, fx, fy, fz = goal_attraction(px, py, pz, goal, gains, cos_phi, sin_phi)
        if r == 0.0:
            fx, fy, fz = 0.0, 0.0, 0.0
        else:
            goal_pull = 0.0
            for i in range(spheres.shape[0]):
                if k < first_s[i]:
                    continue
                hit, ax, ay, az, cg = sphere_repulsion(px, py, pz, spheres, i, r, gains)
                if hit:
                    fx, fy, fz, goal_pull = fx + ax, fy + ay, fz + az, goal_pull + cg
            for g in range(groups.shape[0]):
                if k < first_g[g]:
                    continue
                # nearest_box_group(...); outside the inner regime (group_repulsion's test)
                # the group acts only if its nearest box lies within d_o, so a box whose slab
                # bound lies beyond d_o is skipped
                inner = False
                if gains.model == MPF_MODEL and groups[g, 6] > 0.0:
                    cx, cy, cz = px - groups[g, 2], py - groups[g, 3], pz - groups[g, 4]
                    inner = cx * cx + cy * cy + cz * cz < groups[g, 6] * groups[g, 6]
                reach = groups[g, 5] + slack
                d, ux, uy, uz = math.inf, 1.0, 0.0, 0.0
                for j in range(int(groups[g, 0]), int(groups[g, 1])):
                    frame = box_frame(px, py, pz, box_c, box_r, j)
                    if not inner and box_gap(frame, box_h, j) * shrink > reach:
                        continue
                    dist, ex, ey, ez = box_distance(frame, box_r, box_h, j)
                    if dist < d:
                        d, ux, uy, uz = dist, ex, ey, ez
                nearest = (d, ux, uy, uz)
                hit, ax, ay, az, cg = group_repulsion(px, py, pz, groups, g, nearest, r, gains)
                if hit:
                    fx, fy, fz, goal_pull = fx + ax, fy + ay, fz + az, goal_pull + cg
            fx, fy, fz = fx + goal_pull * nx, fy + goal_pull * ny, fz + goal_pull * nz
        fn = math.sqrt(fx * fx + fy * fy + fz * fz)
        if k < judge:
            h = min(h, fn if k == 0 else cycle_force(q, (fx, fy, fz)))
            q = (fx, fy, fz)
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


@jit
def path_point(path: FloatArray, n: int, length: float) -> Vec3:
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


@jit
def approach_guard(
    x: FloatArray, goal: FloatArray, radius: float, max_pitch: float, holding: bool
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
