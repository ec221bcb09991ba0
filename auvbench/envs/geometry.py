"""The geometry of the world model, written once: body-frame vectors (the sonar's beams) turned
into the earth frame, and the obstacle queries (first ray hit, signed distance and closest point,
swept segment test) over the packed primitives of a scene (spheres and oriented boxes; a U-shape
is its five box walls).

Every function here is a :func:`~auvbench.jit.dual` kernel: loops over vehicles x
primitives x beams in the numpy subset that numba compiles, run compiled under the numba backend
and as the same source, interpreted, under the numpy backend (:mod:`auvbench.jit`).
Callers: the checked queries of :mod:`auvbench.envs.obstacles` (``raycast``, ``signed_distance``,
``closest_point``, ``segment_hits``) and the sonar (:class:`~auvbench.envs.sonar.Sonar`:
:func:`rotate_to_earth`, :func:`beam_hits`, :func:`beam_points`, which share the one beam
rotation :func:`_rotate`). ``tests/envs/_oracle_geometry.py`` holds independent numpy versions
that the tests compare these kernels with.

Scene layout (built once per :class:`~auvbench.envs.obstacles.PackedObstacles`,
``packed.kernel_arrays``): ``spheres (S, Ms, 4)`` = centre, radius; ``boxes (S, Mb, 15)`` =
centre, box-to-earth rotation ``R[j, k]`` at ``3 + 3 j + k``, half extents. ``S`` is 1 for a
shared scene (every query row sees it) and N for a per-slot one (row i sees scene i).

What the loops do for speed, not changing any result:

- one pass over vehicles x primitives x beams with no temporaries, beams innermost (contiguous,
  branch-free, so LLVM vectorises it);
- a primitive whose bounding sphere lies entirely beyond the range limit is skipped for that
  vehicle (its hits would be clipped to the limit anyway; the test has a relative margin of 1e-9,
  far above round-off, so no hit that survives the clip is ever skipped);
- for a sonar (:func:`beam_hits`), a primitive whose bounding sphere lies wholly outside the
  cone round the sonar's axis that holds every beam is skipped for that vehicle
  (:func:`_outside_cone`: no beam can meet it; the test widens the sphere by
  :data:`CONE_MARGIN` m, far above round-off, and the cone by :data:`CONE_MARGIN` rad, so a
  skipped primitive would have lowered no range, and the ranges are those of the unculled cast
  bit for bit);
- inactive padding primitives (:func:`~auvbench.envs.obstacles.stack_packed`: radius 0, half
  extents 0) are skipped.

Conventions: obstacles are closed sets (a point on the surface touches); signed distances are
negative inside (the depth in the deepest primitive); a ray whose origin is inside or on an
obstacle has range 0; ray directions are unit vectors. A miss computes ``sqrt(negative)`` and a
ray parallel to a box slab ``x / 0``, on purpose: NaN and inf, silently, in both executions
(numpy's error model).
"""

from __future__ import annotations

import numpy as np

from auvbench.jit import dual

#: Relative margin of the range culling (far above round-off, far below anything physical).
_CULL = 1.0 + 1e-9
#: Margin of the cone cull (:func:`_outside_cone`), m on the bounding radius, rad on the cone.
CONE_MARGIN = 1e-6


# --------------------------------------------------------------------------------------------
# Body-frame vectors in the earth frame (the sonar's beams)
# --------------------------------------------------------------------------------------------


@dual
def _rotate(r, x, y, z):  # noqa: ANN001, ANN202
    """``R v`` for the rotation ``r`` (3, 3) and the vector ``v = (x, y, z)``: component k is
    ``(R[k, 0] x + R[k, 1] y) + R[k, 2] z``, written out (no BLAS, whose fused multiply-adds and
    blocking round differently from machine to machine). The one beam rotation of the package."""
    return (
        r[0, 0] * x + r[0, 1] * y + r[0, 2] * z,
        r[1, 0] * x + r[1, 1] * y + r[1, 2] * z,
        r[2, 0] * x + r[2, 1] * y + r[2, 2] * z,
    )


@dual
def rotate_to_earth(rotations, vectors):  # noqa: ANN001, ANN201
    """Body-frame vectors in the earth frame, ``R_i v_j`` (e.g. a sonar's beam directions).

    :param rotations: (N, 3, 3) body-to-earth rotations
        (:func:`~auvbench.envs.kinematics.body_to_earth`).
    :param vectors: (3, B) body-frame vectors, one per column.
    :return: (N, B, 3).
    """
    n, nb = rotations.shape[0], vectors.shape[1]
    out = np.empty((n, nb, 3))
    for i in range(n):
        r = rotations[i]
        for j in range(nb):
            out[i, j, 0], out[i, j, 1], out[i, j, 2] = _rotate(
                r, vectors[0, j], vectors[1, j], vectors[2, j]
            )
    return out


# --------------------------------------------------------------------------------------------
# One primitive
# --------------------------------------------------------------------------------------------


@dual
def _box_axes(box, m):  # noqa: ANN001, ANN202
    """The box-to-earth rotation ``R`` of box row ``m``, row-major, as a 9-tuple."""
    return (
        box[m, 3], box[m, 4], box[m, 5],
        box[m, 6], box[m, 7], box[m, 8],
        box[m, 9], box[m, 10], box[m, 11],
    )  # fmt: skip


@dual
def _to_box_frame(a, x, y, z):  # noqa: ANN001, ANN202
    """``R^T v`` for the vector ``v = (x, y, z)`` and the rotation ``a`` (:func:`_box_axes`): the
    box-frame components ``sum_j v_j R[j, k]``, written out (no BLAS)."""
    return (
        x * a[0] + y * a[3] + z * a[6],
        x * a[1] + y * a[4] + z * a[7],
        x * a[2] + y * a[5] + z * a[8],
    )


@dual
def _from_box_frame(box, m, x, y, z):  # noqa: ANN001, ANN202
    """``c + R v`` for the box-frame point ``v = (x, y, z)`` of box row ``m`` (earth frame)."""
    a = _box_axes(box, m)
    return (
        box[m, 0] + (a[0] * x + a[1] * y + a[2] * z),
        box[m, 1] + (a[3] * x + a[4] * y + a[5] * z),
        box[m, 2] + (a[6] * x + a[7] * y + a[8] * z),
    )


@dual
def _active_box(box, m):  # noqa: ANN001, ANN202
    """Whether box row ``m`` is a real box (every half extent > 0; padding has 0)."""
    return box[m, 12] > 0.0 and box[m, 13] > 0.0 and box[m, 14] > 0.0


@dual
def _sphere_distance(sph, m, p0, p1, p2):  # noqa: ANN001, ANN202
    """Signed distance ``|p - c| - r`` of the point to sphere row ``m``."""
    x = p0 - sph[m, 0]
    y = p1 - sph[m, 1]
    z = p2 - sph[m, 2]
    return np.sqrt(x * x + y * y + z * z) - sph[m, 3]


@dual
def _box_distance(box, m, p0, p1, p2):  # noqa: ANN001, ANN202
    """Signed distance of the point to box row ``m``: ``|max(q, 0)| + min(max_k q_k, 0)`` with
    ``q = |R^T (p - c)| - h`` (exact outside and inside)."""
    a = _box_axes(box, m)
    l0, l1, l2 = _to_box_frame(a, p0 - box[m, 0], p1 - box[m, 1], p2 - box[m, 2])
    q0 = abs(l0) - box[m, 12]
    q1 = abs(l1) - box[m, 13]
    q2 = abs(l2) - box[m, 14]
    m0 = max(q0, 0.0)
    m1 = max(q1, 0.0)
    m2 = max(q2, 0.0)
    return np.sqrt(m0 * m0 + m1 * m1 + m2 * m2) + min(max(max(q0, q1), q2), 0.0)


@dual
def _sphere_closest(sph, m, p0, p1, p2):  # noqa: ANN001, ANN202
    """Closest surface point of sphere row ``m``: ``c + r (p - c) / |p - c|`` (the centre itself
    maps to the +x pole)."""
    x = p0 - sph[m, 0]
    y = p1 - sph[m, 1]
    z = p2 - sph[m, 2]
    norm = np.sqrt(x * x + y * y + z * z)
    if norm > 0.0:
        x, y, z = x / norm, y / norm, z / norm
    else:
        x, y, z = 1.0, 0.0, 0.0
    r = sph[m, 3]
    return sph[m, 0] + r * x, sph[m, 1] + r * y, sph[m, 2] + r * z


@dual
def _box_closest(box, m, p0, p1, p2):  # noqa: ANN001, ANN202
    """Closest surface point of box row ``m``: the point clamped to the box, in its frame; a
    point inside is pushed to the nearest face (the first axis on a tie, the + face for 0)."""
    a = _box_axes(box, m)
    l0, l1, l2 = _to_box_frame(a, p0 - box[m, 0], p1 - box[m, 1], p2 - box[m, 2])
    h0, h1, h2 = box[m, 12], box[m, 13], box[m, 14]
    c0 = min(max(l0, -h0), h0)
    c1 = min(max(l1, -h1), h1)
    c2 = min(max(l2, -h2), h2)
    if abs(l0) <= h0 and abs(l1) <= h1 and abs(l2) <= h2:
        g0 = h0 - abs(l0)
        g1 = h1 - abs(l1)
        g2 = h2 - abs(l2)
        if g0 <= g1 and g0 <= g2:
            c0 = h0 if l0 >= 0.0 else -h0
        elif g1 <= g2:
            c1 = h1 if l1 >= 0.0 else -h1
        else:
            c2 = h2 if l2 >= 0.0 else -h2
    return _from_box_frame(box, m, c0, c1, c2)


# --------------------------------------------------------------------------------------------
# Ray casts
# --------------------------------------------------------------------------------------------


@dual
def _outside_cone(v0, v1, v2, dist2, radius, cone):  # noqa: ANN001, ANN202
    """Whether a ball (centre ``v`` from the rays' origin, ``dist2 = |v|^2``, ``radius``) lies
    wholly outside the cone ``cone = (a0, a1, a2, cos t, sin t)`` (unit axis ``a``, half angle
    ``t``; ``cos t <= 0`` is no cone): then no ray within the cone meets it.

    The rays that meet a ball at distance ``L`` fill a cone of half angle ``b = asin(r / L)``
    round ``v``; it misses the sonar's cone when ``angle(v, a) > t + b``, that is (with
    ``t + b < pi``, true for ``t < pi / 2``) ``v . a < L cos(t + b) = cos t sqrt(L^2 - r^2) - sin
    t r``. The ball is widened by :data:`CONE_MARGIN` (the cone's margin is in ``t``).
    """
    if not cone[3] > 0.0:
        return False
    r = radius + CONE_MARGIN
    if dist2 <= r * r:
        return False
    along = v0 * cone[0] + v1 * cone[1] + v2 * cone[2]
    return along < cone[3] * np.sqrt(dist2 - r * r) - cone[4] * r


@dual
def _cast_spheres(sph, o0, o1, o2, dx, dy, dz, limit, best, cone):  # noqa: ANN001, ANN202
    """Lower ``best`` (B,) to the nearest sphere hit of each ray; True if the origin is inside.

    With ``c = |o - c|^2 - r^2`` and ``b = d . (o - c)``, the near root is ``t = -s``,
    ``s = sqrt(b^2 - c) + b``: NaN when the ray misses, > 0 when the sphere is behind, <= 0 for
    a hit ahead. A sphere outside ``cone`` (:func:`_outside_cone`) is skipped.
    """
    nb = best.shape[0]
    for m in range(sph.shape[0]):
        r = sph[m, 3]
        if not r > 0.0:  # inactive padding
            continue
        ocx = o0 - sph[m, 0]
        ocy = o1 - sph[m, 1]
        ocz = o2 - sph[m, 2]
        oc2 = ocx * ocx + ocy * ocy + ocz * ocz
        c = oc2 - r * r
        if c <= 0.0:
            return True
        reach = (limit + r) * _CULL
        if oc2 > reach * reach:
            continue
        if _outside_cone(-ocx, -ocy, -ocz, oc2, r, cone):
            continue
        for j in range(nb):
            b = ocx * dx[j] + ocy * dy[j] + ocz * dz[j]
            s = np.sqrt(b * b - c) + b
            t = -s
            best[j] = t if (s <= 0.0 and t < best[j]) else best[j]
    return False


@dual
def _cast_boxes(box, o0, o1, o2, dx, dy, dz, limit, best, cone):  # noqa: ANN001, ANN202
    """Lower ``best`` (B,) to the nearest box hit of each ray (slab method in the box frame); a
    box whose bounding sphere lies outside ``cone`` (:func:`_outside_cone`) is skipped.

    A direction component equal to 0 gives x / 0 = +-inf, and 0 / 0 = NaN when the origin lies
    exactly on that slab's plane: such an axis does not constrain, which is right, since a ray
    parallel to a slab whose origin lies on the slab's closed boundary stays inside it.
    """
    nb = best.shape[0]
    for m in range(box.shape[0]):
        if not _active_box(box, m):
            continue
        h0 = box[m, 12]
        h1 = box[m, 13]
        h2 = box[m, 14]
        r0 = o0 - box[m, 0]
        r1 = o1 - box[m, 1]
        r2 = o2 - box[m, 2]
        half = np.sqrt(h0 * h0 + h1 * h1 + h2 * h2)
        reach = (half + limit) * _CULL
        d2 = r0 * r0 + r1 * r1 + r2 * r2
        if d2 > reach * reach:
            continue
        if _outside_cone(-r0, -r1, -r2, d2, half, cone):
            continue
        a = _box_axes(box, m)
        l0, l1, l2 = _to_box_frame(a, r0, r1, r2)  # the origin in the box frame
        lo0 = -h0 - l0
        hi0 = h0 - l0
        lo1 = -h1 - l1
        hi1 = h1 - l1
        lo2 = -h2 - l2
        hi2 = h2 - l2
        for j in range(nb):
            d0, d1, d2 = _to_box_frame(a, dx[j], dy[j], dz[j])
            tnear = -np.inf
            tfar = np.inf
            ta = lo0 / d0
            tb = hi0 / d0
            if ta == ta and tb == tb:
                tnear = max(tnear, min(ta, tb))
                tfar = min(tfar, max(ta, tb))
            ta = lo1 / d1
            tb = hi1 / d1
            if ta == ta and tb == tb:
                tnear = max(tnear, min(ta, tb))
                tfar = min(tfar, max(ta, tb))
            ta = lo2 / d2
            tb = hi2 / d2
            if ta == ta and tb == tb:
                tnear = max(tnear, min(ta, tb))
                tfar = min(tfar, max(ta, tb))
            t = max(tnear, 0.0) + 0.0  # origin inside a box: range 0 (+ 0.0: never -0.0)
            hit = tnear <= tfar and tfar >= 0.0
            best[j] = t if (hit and t < best[j]) else best[j]


@dual
def _cast_row(sph, box, o0, o1, o2, dx, dy, dz, limit, out, cone):  # noqa: ANN001, ANN202
    """First hit of each ray from one origin, clipped to ``limit``, into ``out`` (B,); every
    ray lies within ``cone`` (:func:`_outside_cone`; ``cone[3] = 0``: no cone)."""
    out[:] = limit
    if _cast_spheres(sph, o0, o1, o2, dx, dy, dz, limit, out, cone):
        out[:] = 0.0
        return
    _cast_boxes(box, o0, o1, o2, dx, dy, dz, limit, out, cone)


@dual
def first_hits(spheres, boxes, origins, directions, limit):  # noqa: ANN001, ANN201
    """Distance along each ray to the first surface it hits, clipped to ``limit``.

    :param spheres: (S, Ms, 4) packed spheres.
    :param boxes: (S, Mb, 15) packed boxes.
    :param origins: (N, 3) ray origins, m.
    :param directions: (N, B, 3) unit directions.
    :param limit: range of a ray that hits nothing, m (> 0; may be inf).
    :return: (N, B) ranges, m; 0 for a ray whose origin is inside or on an obstacle.
    """
    n, nb = directions.shape[0], directions.shape[1]
    out = np.empty((n, nb))
    dx = np.empty(nb)
    dy = np.empty(nb)
    dz = np.empty(nb)
    no_cone = np.zeros(5)
    per_slot = spheres.shape[0] > 1 or boxes.shape[0] > 1
    for i in range(n):
        s = i if per_slot else 0
        for j in range(nb):
            dx[j] = directions[i, j, 0]
            dy[j] = directions[i, j, 1]
            dz[j] = directions[i, j, 2]
        _cast_row(
            spheres[s], boxes[s], origins[i, 0], origins[i, 1], origins[i, 2],
            dx, dy, dz, limit, out[i], no_cone,
        )  # fmt: skip
    return out


@dual
def beam_cone(body):  # noqa: ANN001, ANN201
    """``(cos t, sin t)`` of the half angle ``t`` of the cone round the body x axis that holds
    every beam of ``body`` (3, B), widened by :data:`CONE_MARGIN` rad; ``(0, 1)`` (no cone) when
    ``t`` reaches pi / 2."""
    lowest = 1.0
    for j in range(body.shape[1]):
        lowest = min(lowest, body[0, j])
    t = np.arccos(min(max(lowest, -1.0), 1.0)) + CONE_MARGIN
    if t >= 0.5 * np.pi:
        return 0.0, 1.0
    return np.cos(t), np.sin(t)


@dual
def beam_hits(spheres, boxes, positions, rotations, body, limit, cull=True):  # noqa: ANN001, ANN201
    """:func:`first_hits` of body-fixed beams (a sonar): the beams ``body`` turned into the
    earth frame by each vehicle's rotation (:func:`rotate_to_earth`, beam by beam, without the
    (N, B, 3) array). With ``cull``, the primitives outside each vehicle's beam cone
    (:func:`beam_cone` round its body x axis) are skipped: the same ranges, bit for bit.

    :param positions: (N, 3) ray origins (the sonar heads), m.
    :param rotations: (N, 3, 3) body-to-earth rotations.
    :param body: (3, B) unit beam directions in the body frame, one per column (contiguous rows:
        the rotation loop then vectorises).
    :param limit: range of a beam that hits nothing, m.
    :param cull: skip the primitives outside the beam cone (False: test every one).
    :return: (N, B) ranges, m.
    """
    n, nb = positions.shape[0], body.shape[1]
    out = np.empty((n, nb))
    dx = np.empty(nb)
    dy = np.empty(nb)
    dz = np.empty(nb)
    cone = np.zeros(5)
    if cull:
        cone[3], cone[4] = beam_cone(body)
    per_slot = spheres.shape[0] > 1 or boxes.shape[0] > 1
    for i in range(n):
        s = i if per_slot else 0
        r = rotations[i]
        cone[0], cone[1], cone[2] = _rotate(r, 1.0, 0.0, 0.0)
        for j in range(nb):
            dx[j], dy[j], dz[j] = _rotate(r, body[0, j], body[1, j], body[2, j])
        _cast_row(
            spheres[s], boxes[s], positions[i, 0], positions[i, 1], positions[i, 2],
            dx, dy, dz, limit, out[i], cone,
        )  # fmt: skip
    return out


@dual
def beam_points(position, rotation, ranges, body, limit):  # noqa: ANN001, ANN201
    """Earth-frame points where the beams of one sonar met a surface: ``p + r R d`` for the
    beams with a range ``r < limit``.

    :param position: (3,) sonar head, m.
    :param rotation: (3, 3) body-to-earth rotation.
    :param ranges: (B,) ranges, m.
    :param body: (3, B) unit beam directions in the body frame, one per column.
    :return: (K, 3), one row per beam with an echo, in beam order.
    """
    k = 0
    for j in range(ranges.shape[0]):
        if ranges[j] < limit:
            k += 1
    out = np.empty((k, 3))
    k = 0
    for j in range(ranges.shape[0]):
        r = ranges[j]
        if r < limit:
            d0, d1, d2 = _rotate(rotation, body[0, j], body[1, j], body[2, j])
            out[k, 0] = position[0] + r * d0
            out[k, 1] = position[1] + r * d1
            out[k, 2] = position[2] + r * d2
            k += 1
    return out


@dual
def segments_hit(spheres, boxes, p0, p1):  # noqa: ANN001, ANN201
    """Whether each closed segment ``p0 -> p1`` touches an obstacle (the swept test).

    A ray is cast from ``p0`` towards ``p1`` and hits if its first hit is no farther than the
    segment length, so a segment never tunnels through a wall, however long or thin. A segment
    that starts inside or on an obstacle hits (range 0), one that ends inside hits the surface on
    its way in; a zero-length segment (cast along +x) hits when its point is inside or on one.

    :param p0: (N, 3) segment starts, m.
    :param p1: (N, 3) segment ends, m.
    :return: (N,) flags.
    """
    n = p0.shape[0]
    hits = np.empty(n, dtype=np.bool_)
    dx = np.empty(1)
    dy = np.empty(1)
    dz = np.empty(1)
    t = np.empty(1)
    no_cone = np.zeros(5)
    per_slot = spheres.shape[0] > 1 or boxes.shape[0] > 1
    for i in range(n):
        s = i if per_slot else 0
        s0 = p1[i, 0] - p0[i, 0]
        s1 = p1[i, 1] - p0[i, 1]
        s2 = p1[i, 2] - p0[i, 2]
        length = np.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
        if length > 0.0:
            dx[0], dy[0], dz[0] = s0 / length, s1 / length, s2 / length
        else:
            dx[0], dy[0], dz[0] = 1.0, 0.0, 0.0
        _cast_row(
            spheres[s], boxes[s], p0[i, 0], p0[i, 1], p0[i, 2], dx, dy, dz, np.inf, t, no_cone,
        )  # fmt: skip
        hits[i] = t[0] <= length
    return hits


# --------------------------------------------------------------------------------------------
# Distances
# --------------------------------------------------------------------------------------------


@dual
def signed_distances(spheres, boxes, points):  # noqa: ANN001, ANN201
    """Signed distance of each point to the nearest primitive (negative inside).

    :param points: (N, 3) query points, m.
    :return: (N,) distances, m; +inf where the scene is empty.
    """
    n = points.shape[0]
    out = np.empty(n)
    per_slot = spheres.shape[0] > 1 or boxes.shape[0] > 1
    for i in range(n):
        s = i if per_slot else 0
        p0 = points[i, 0]
        p1 = points[i, 1]
        p2 = points[i, 2]
        best = np.inf
        sph = spheres[s]
        for m in range(sph.shape[0]):
            if not sph[m, 3] > 0.0:
                continue
            d = _sphere_distance(sph, m, p0, p1, p2)
            best = d if d < best else best
        box = boxes[s]
        for m in range(box.shape[0]):
            if not _active_box(box, m):
                continue
            d = _box_distance(box, m, p0, p1, p2)
            best = d if d < best else best
        out[i] = best
    return out


@dual
def closest_points(spheres, boxes, points):  # noqa: ANN001, ANN201
    """Signed distance of each point to the nearest primitive and that primitive's closest
    surface point (the first primitive on a tie, spheres before boxes).

    :param points: (N, 3) query points, m.
    :return: ``(distances (N,) m, +inf where the scene is empty; closest points (N, 3) m, NaN
        where the scene is empty)``.
    """
    n = points.shape[0]
    dist = np.empty(n)
    closest = np.empty((n, 3))
    per_slot = spheres.shape[0] > 1 or boxes.shape[0] > 1
    for i in range(n):
        s = i if per_slot else 0
        p0 = points[i, 0]
        p1 = points[i, 1]
        p2 = points[i, 2]
        best = np.inf
        sph = spheres[s]
        box = boxes[s]
        kind = -1  # 0: sphere, 1: box
        which = 0
        for m in range(sph.shape[0]):
            if not sph[m, 3] > 0.0:
                continue
            d = _sphere_distance(sph, m, p0, p1, p2)
            if d < best:
                best, kind, which = d, 0, m
        for m in range(box.shape[0]):
            if not _active_box(box, m):
                continue
            d = _box_distance(box, m, p0, p1, p2)
            if d < best:
                best, kind, which = d, 1, m
        dist[i] = best
        if kind == 0:
            c0, c1, c2 = _sphere_closest(sph, which, p0, p1, p2)
        elif kind == 1:
            c0, c1, c2 = _box_closest(box, which, p0, p1, p2)
        else:
            c0, c1, c2 = np.nan, np.nan, np.nan
        closest[i, 0] = c0
        closest[i, 1] = c1
        closest[i, 2] = c2
    return dist, closest
