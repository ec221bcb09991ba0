"""Numba loop kernels of the obstacle queries: ray-casts (vehicles x beams x primitives) and signed
distances.

They are the compiled form of the numpy kernels in :mod:`auvbench.envs.obstacles`
(``_ray_spheres``, ``_ray_boxes``, ``signed_distance``), which stay the reference and the
fallback: each kernel evaluates the same IEEE operations in the same order (no fast-math, no FMA
contraction), so the two agree bit for bit; ``tests/envs/test_numba.py`` checks it. What the loops
add is speed only:

- one pass over vehicles x primitives x beams with no temporaries, beams innermost (contiguous,
  branch-free, so LLVM vectorises it);
- a primitive whose bounding sphere lies entirely beyond the range limit is skipped for that
  vehicle (its hits would be clipped to the limit anyway; the test has a relative margin of 1e-9,
  far above round-off, so no hit that survives the clip is ever skipped);
- inactive padding primitives (:func:`~auvbench.envs.obstacles.stack_packed`: radius 0, half
  extents 0) are skipped, as the numpy kernels mask them.

Scene layout (built once per :class:`~auvbench.envs.obstacles.PackedObstacles`,
``packed.kernel_arrays``): ``spheres (S, Ms, 4)`` = centre, radius; ``boxes (S, Mb, 15)`` =
centre, box-to-earth rotation ``R[j, k]`` at ``3 + 3 j + k``, half extents. ``S`` is 1 for a
shared scene and N for a per-slot one.

Nothing here is imported unless numba is installed.
"""

from __future__ import annotations

import numpy as np

from auvbench.envs._backend import njit

#: Relative margin of the range culling (far above round-off, far below anything physical).
_CULL = 1.0 + 1e-9


@njit
def _cast_spheres(sph, o0, o1, o2, dx, dy, dz, limit, best):  # noqa: ANN001, ANN202
    """Lower ``best`` (B,) to the nearest sphere hit of each ray; True if the origin is inside.

    Same operations as ``obstacles._ray_spheres``: ``c = |o - c|^2 - r^2``,
    ``b = d . (o - c)``, ``s = sqrt(b^2 - c) + b``; a hit ahead has ``s <= 0`` at ``t = -s``.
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
        for j in range(nb):
            b = ocx * dx[j] + ocy * dy[j] + ocz * dz[j]
            s = np.sqrt(b * b - c) + b
            t = -s
            best[j] = t if (s <= 0.0 and t < best[j]) else best[j]
    return False


@njit
def _cast_boxes(box, o0, o1, o2, dx, dy, dz, limit, best):  # noqa: ANN001, ANN202
    """Lower ``best`` (B,) to the nearest box hit of each ray (slab method in the box frame).

    Same operations as ``obstacles._ray_boxes``; an axis whose slab times are NaN (0 / 0: a ray
    parallel to the slab from a point on its plane) does not constrain, as there.
    """
    nb = best.shape[0]
    for m in range(box.shape[0]):
        h0 = box[m, 12]
        h1 = box[m, 13]
        h2 = box[m, 14]
        if not (h0 > 0.0 and h1 > 0.0 and h2 > 0.0):  # inactive padding
            continue
        r0 = o0 - box[m, 0]
        r1 = o1 - box[m, 1]
        r2 = o2 - box[m, 2]
        reach = (np.sqrt(h0 * h0 + h1 * h1 + h2 * h2) + limit) * _CULL
        if r0 * r0 + r1 * r1 + r2 * r2 > reach * reach:
            continue
        a00 = box[m, 3]
        a01 = box[m, 4]
        a02 = box[m, 5]
        a10 = box[m, 6]
        a11 = box[m, 7]
        a12 = box[m, 8]
        a20 = box[m, 9]
        a21 = box[m, 10]
        a22 = box[m, 11]
        # origin in the box frame, R^T (o - c)
        l0 = r0 * a00 + r1 * a10 + r2 * a20
        l1 = r0 * a01 + r1 * a11 + r2 * a21
        l2 = r0 * a02 + r1 * a12 + r2 * a22
        lo0 = -h0 - l0
        hi0 = h0 - l0
        lo1 = -h1 - l1
        hi1 = h1 - l1
        lo2 = -h2 - l2
        hi2 = h2 - l2
        for j in range(nb):
            d0 = a00 * dx[j] + a10 * dy[j] + a20 * dz[j]
            d1 = a01 * dx[j] + a11 * dy[j] + a21 * dz[j]
            d2 = a02 * dx[j] + a12 * dy[j] + a22 * dz[j]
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


@njit
def _cast_row(sph, box, o0, o1, o2, dx, dy, dz, limit, out):  # noqa: ANN001, ANN202
    """First hit of each ray from one origin, clipped to ``limit``, into ``out`` (B,)."""
    out[:] = limit
    if _cast_spheres(sph, o0, o1, o2, dx, dy, dz, limit, out):
        out[:] = 0.0
        return
    _cast_boxes(box, o0, o1, o2, dx, dy, dz, limit, out)


@njit
def raycast(spheres, boxes, origins, directions, limit):  # noqa: ANN001, ANN201
    """Ranges (N, B) of rays ``origins (N, 3)`` x ``directions (N, B, 3)``, clipped to ``limit``."""
    n, nb = directions.shape[0], directions.shape[1]
    out = np.empty((n, nb))
    dx = np.empty(nb)
    dy = np.empty(nb)
    dz = np.empty(nb)
    per_slot = spheres.shape[0] > 1 or boxes.shape[0] > 1
    for i in range(n):
        s = i if per_slot else 0
        for j in range(nb):
            dx[j] = directions[i, j, 0]
            dy[j] = directions[i, j, 1]
            dz[j] = directions[i, j, 2]
        _cast_row(
            spheres[s], boxes[s], origins[i, 0], origins[i, 1], origins[i, 2],
            dx, dy, dz, limit, out[i],
        )  # fmt: skip
    return out


@njit
def sonar_ranges(spheres, boxes, positions, rotations, body, limit):  # noqa: ANN001, ANN201
    """Sonar ranges (N, B): beams ``body (3, B)`` turned by ``rotations (N, 3, 3)`` from
    ``positions (N, 3)``, clipped to ``limit``. Earth-frame beam ``k`` component:
    ``R[k, 0] b_x + R[k, 1] b_y + R[k, 2] b_z``, as in :meth:`Sonar.directions`."""
    n, nb = positions.shape[0], body.shape[1]
    out = np.empty((n, nb))
    dx = np.empty(nb)
    dy = np.empty(nb)
    dz = np.empty(nb)
    per_slot = spheres.shape[0] > 1 or boxes.shape[0] > 1
    for i in range(n):
        s = i if per_slot else 0
        r = rotations[i]
        for j in range(nb):
            bx = body[0, j]
            by = body[1, j]
            bz = body[2, j]
            dx[j] = r[0, 0] * bx + r[0, 1] * by + r[0, 2] * bz
            dy[j] = r[1, 0] * bx + r[1, 1] * by + r[1, 2] * bz
            dz[j] = r[2, 0] * bx + r[2, 1] * by + r[2, 2] * bz
        _cast_row(
            spheres[s], boxes[s], positions[i, 0], positions[i, 1], positions[i, 2],
            dx, dy, dz, limit, out[i],
        )  # fmt: skip
    return out


@njit
def signed_distance(spheres, boxes, points):  # noqa: ANN001, ANN201
    """Signed distance (N,) of ``points (N, 3)`` to the nearest primitive (+inf: none).

    Same operations as ``obstacles.signed_distance``: spheres ``|p - c| - r``; boxes
    ``|max(q, 0)| + min(max_k q_k, 0)`` with ``q = |R^T (p - c)| - h``.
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
            r = sph[m, 3]
            if not r > 0.0:
                continue
            x = p0 - sph[m, 0]
            y = p1 - sph[m, 1]
            z = p2 - sph[m, 2]
            d = np.sqrt(x * x + y * y + z * z) - r
            best = d if d < best else best
        box = boxes[s]
        for m in range(box.shape[0]):
            h0 = box[m, 12]
            h1 = box[m, 13]
            h2 = box[m, 14]
            if not (h0 > 0.0 and h1 > 0.0 and h2 > 0.0):
                continue
            r0 = p0 - box[m, 0]
            r1 = p1 - box[m, 1]
            r2 = p2 - box[m, 2]
            q0 = abs(r0 * box[m, 3] + r1 * box[m, 6] + r2 * box[m, 9]) - h0
            q1 = abs(r0 * box[m, 4] + r1 * box[m, 7] + r2 * box[m, 10]) - h1
            q2 = abs(r0 * box[m, 5] + r1 * box[m, 8] + r2 * box[m, 11]) - h2
            m0 = max(q0, 0.0)
            m1 = max(q1, 0.0)
            m2 = max(q2, 0.0)
            d = np.sqrt(m0 * m0 + m1 * m1 + m2 * m2) + min(max(max(q0, q1), q2), 0.0)
            best = d if d < best else best
        out[i] = best
    return out
