"""Independent numpy oracles of the geometry kernels (:mod:`auvbench.envs.geometry`).

These are the broadcast forms that the library used before its kernels were written once: they
broadcast over vehicles x primitives x beams and reduce with numpy, read the scene from the
:class:`~auvbench.envs.obstacles.PackedObstacles` fields (not from the kernels' packed rows) and
share no code with the kernels. The tests compare the kernels with them to 1e-12.
"""

from __future__ import annotations

import numpy as np

from auvbench.envs.obstacles import PackedObstacles


def _lead(*arrays: np.ndarray, ndim: int) -> tuple[np.ndarray, ...]:
    """The arrays with a leading slot axis (shared scenes get one of length 1)."""
    if arrays[0].ndim == ndim:
        return tuple(a[None] for a in arrays)
    return arrays


def _to_frame(rots: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R^T v`` broadcast over (..., 3, 3) x (..., 3), summed over j = 0, 1, 2 in that order
    (as every implementation must, to agree on rays that graze a box's face plane)."""
    return (v[..., 0, None] * rots[..., 0, :] + v[..., 1, None] * rots[..., 1, :]) + v[
        ..., 2, None
    ] * rots[..., 2, :]


def _ray_spheres(packed: PackedObstacles, o: np.ndarray, dt: np.ndarray) -> np.ndarray:
    """First hit of each ray on any sphere, (N, B); a miss is +inf or NaN. ``dt``: (N, 3, B)."""
    centers, radii = _lead(packed.sphere_centers, packed.sphere_radii, ndim=2)
    oc = o[:, None, :] - centers  # (N, Ms, 3)
    ox, oy, oz = oc[..., 0], oc[..., 1], oc[..., 2]
    c = ox * ox + oy * oy + oz * oz - radii * radii  # <= 0: origin inside or on the sphere
    b = ox[..., None] * dt[:, None, 0, :] + oy[..., None] * dt[:, None, 1, :]
    b += oz[..., None] * dt[:, None, 2, :]
    # near root t = -b - sqrt(b^2 - c) = -s: NaN on a miss, s > 0 behind, s <= 0 ahead
    s = np.sqrt(b * b - c[:, :, None]) + b
    s[s > 0.0] = -np.inf
    active = radii > 0.0
    s[~np.broadcast_to(active[..., None], s.shape)] = -np.inf
    t = -np.fmax.reduce(s, axis=1)  # skips NaN; all-NaN (every sphere missed) stays NaN
    inside = ((c <= 0.0) & active).any(axis=-1)
    t[inside] = 0.0
    return t


def _ray_boxes(packed: PackedObstacles, o: np.ndarray, dt: np.ndarray) -> np.ndarray:
    """First hit of each ray on any box (slab method in the box frame), (N, B); a miss is +inf.

    A direction component 0 gives x / 0 = +-inf, or 0 / 0 = NaN on the slab's plane, which the
    fmax/fmin reductions skip (a ray along a slab's closed boundary stays inside it).
    """
    centers, rots, halves = _lead(
        packed.box_centers, packed.box_rotations, packed.box_half_extents, ndim=2
    )
    ol = _to_frame(rots, o[:, None, :] - centers)  # (N, Mb, 3)
    # R^T d for every box and beam, (N, Mb, 3, B)
    dl = (
        rots[..., 0, :, None] * dt[:, None, None, 0, :]
        + rots[..., 1, :, None] * dt[:, None, None, 1, :]
    )
    dl += rots[..., 2, :, None] * dt[:, None, None, 2, :]
    ta = (-halves - ol)[..., None] / dl  # (N, Mb, 3, B)
    tb = (halves - ol)[..., None] / dl
    tnear = np.fmax.reduce(np.minimum(ta, tb), axis=2)
    tfar = np.fmin.reduce(np.maximum(ta, tb), axis=2)
    miss = (tnear > tfar) | (tfar < 0.0) | ~np.all(halves > 0.0, axis=-1)[..., None]
    t = np.maximum(tnear, 0.0)  # origin inside a box: range 0
    t[miss] = np.inf
    return t.min(axis=1)


def first_hit(packed: PackedObstacles, o: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Unclipped first-hit distance of rays ``o (N, 3)`` x ``d (N, B, 3)``; a miss is +inf."""
    t = np.full(d.shape[:2], np.inf)
    dt = np.ascontiguousarray(d.transpose(0, 2, 1))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if packed.num_spheres:
            t = np.fmin(t, _ray_spheres(packed, o, dt))
        if packed.num_boxes:
            t = np.fmin(t, _ray_boxes(packed, o, dt))
    return t


def raycast(packed: PackedObstacles, o: np.ndarray, d: np.ndarray, max_range: float) -> np.ndarray:
    """Ranges (N, B) clipped to ``max_range``."""
    return np.minimum(first_hit(packed, o, d), max_range)


def segment_hits(packed: PackedObstacles, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """Swept test: the ray from ``p0`` towards ``p1`` hits within the segment's length."""
    seg = p1 - p0
    length = np.linalg.norm(seg, axis=1)
    direction = np.tile([1.0, 0.0, 0.0], (len(seg), 1))  # zero length: any unit vector
    moved = length > 0.0
    direction[moved] = seg[moved] / length[moved, None]
    return first_hit(packed, p0, direction[:, None, :])[:, 0] <= length


def _sphere_sdf(packed: PackedObstacles, p: np.ndarray) -> np.ndarray:
    """(N, Ms) signed distances to every sphere (+inf for padding)."""
    centers, radii = _lead(packed.sphere_centers, packed.sphere_radii, ndim=2)
    dist = np.linalg.norm(p[:, None, :] - centers, axis=-1) - radii
    return np.where(radii > 0.0, dist, np.inf)


def _box_local(packed: PackedObstacles, p: np.ndarray) -> np.ndarray:
    """(N, Mb, 3) the points in every box frame, R^T (p - c)."""
    centers, rots = _lead(packed.box_centers, packed.box_rotations, ndim=2)
    return _to_frame(rots, p[:, None, :] - centers)


def _box_sdf(packed: PackedObstacles, p: np.ndarray) -> np.ndarray:
    """(N, Mb) signed distances to every box (+inf for padding)."""
    (halves,) = _lead(packed.box_half_extents, ndim=2)
    q = np.abs(_box_local(packed, p)) - halves
    dist = np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(q.max(axis=-1), 0.0)
    return np.where(np.all(halves > 0.0, axis=-1), dist, np.inf)


def signed_distance(packed: PackedObstacles, p: np.ndarray) -> np.ndarray:
    """Signed distance (N,) to the nearest primitive; +inf for an empty scene."""
    parts = [_sphere_sdf(packed, p), _box_sdf(packed, p)]
    return np.concatenate(parts, axis=1).min(axis=1, initial=np.inf)


def closest_point(packed: PackedObstacles, p: np.ndarray) -> np.ndarray:
    """Closest surface point (N, 3) of the nearest primitive (the first on a tie, spheres
    first); NaN for an empty scene."""
    n = len(p)
    sdf = np.concatenate([_sphere_sdf(packed, p), _box_sdf(packed, p)], axis=1)
    out = np.full((n, 3), np.nan)
    if sdf.shape[1] == 0:
        return out
    best = np.argmin(sdf, axis=1)
    rows = np.arange(n)
    found = np.isfinite(sdf[rows, best])
    ms = packed.num_spheres
    # spheres: c + r (p - c) / |p - c|, the centre itself to the +x pole
    centers, radii = _lead(packed.sphere_centers, packed.sphere_radii, ndim=2)
    slot = rows if centers.shape[0] > 1 else np.zeros(n, dtype=int)
    on_sphere = found & (best < ms)
    if on_sphere.any():
        i, m = rows[on_sphere], best[on_sphere]
        c, r = centers[slot[i], m], radii[slot[i], m]
        v = p[i] - c
        norm = np.linalg.norm(v, axis=1, keepdims=True)
        unit = np.divide(v, norm, out=np.tile([1.0, 0.0, 0.0], (len(i), 1)), where=norm > 0)
        out[i] = c + r[:, None] * unit
    # boxes: clamp in the box frame; a point inside goes to the nearest face
    on_box = found & (best >= ms)
    if on_box.any():
        i, m = rows[on_box], best[on_box] - ms
        bc, rots, halves = _lead(
            packed.box_centers, packed.box_rotations, packed.box_half_extents, ndim=2
        )
        c, rot, half = bc[slot[i], m], rots[slot[i], m], halves[slot[i], m]
        local = _to_frame(rot, p[i] - c)
        q = np.clip(local, -half, half)
        inside = np.all(np.abs(local) <= half, axis=1)
        axis = np.argmin(half - np.abs(local), axis=1)
        k = np.arange(len(i))
        side = np.where(local[k, axis] >= 0.0, 1.0, -1.0)
        q[k[inside], axis[inside]] = (side * half[k, axis])[inside]
        out[i] = c + np.einsum("njk,nk->nj", rot, q)
    return out


def rotate_to_earth(rotations: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """``R_i v_j``: (N, 3, 3) x (B, 3) -> (N, B, 3), by einsum."""
    return np.einsum("nkj,bj->nbk", rotations, vectors)
