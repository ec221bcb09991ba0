"""Obstacles of the world model: spheres, oriented boxes and U-shaped traps (paper Assumptions 1-2).

Frame: earth-fixed, x north, y east, z down; all lengths in metres.

Every obstacle is a frozen, hashable dataclass that validates itself on construction and carries
the paper's descriptors (Assumptions 1-2): the geometric ``centroid``, the radius
``bounding_radius`` R (the largest distance from the centroid to any point of the obstacle) and
the influence distance ``influence`` d_o of the potential field.

The geometry is evaluated over a :class:`PackedObstacles` scene: all primitives (spheres and
oriented boxes; a U-shape is its five box walls) flattened into arrays, so that one call handles
N vehicles x B beams x M primitives. The queries here (:func:`raycast`, :func:`signed_distance`,
:func:`closest_point`, :func:`segment_hits`) check their arguments and run the kernels of
:mod:`auvbench.envs.geometry`, where each geometric test is written once; the per-obstacle
methods (``Sphere.raycast`` ...) run the same kernels on the obstacle alone.

Conventions shared by all queries:

- obstacles are closed sets: a point on the surface counts as touching;
- signed distances are negative inside;
- a ray whose origin is inside (or on) an obstacle has range 0;
- ray directions must be unit vectors (ranges are then in metres).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from auvbench.envs import geometry
from auvbench.envs._validate import check_fields
from auvbench.envs.exact import matmul3, norm3

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]

_IDENTITY: Mat3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
_ROTATION_TOL = 1e-9
#: Centre coordinate of the inactive primitives that :func:`stack_packed` pads with, m.
INACTIVE_CENTER = 1e9


# --------------------------------------------------------------------------------------------
# Validation helpers
# --------------------------------------------------------------------------------------------


def _vec3(owner: str, name: str, value: Any) -> Vec3:
    if type(value) is tuple and len(value) == 3 and all(type(v) is float for v in value):
        if all(math.isfinite(v) for v in value):  # the common case, without numpy
            return value
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{owner}.{name} must be 3 numbers, got {value!r}") from exc
    if arr.shape != (3,):
        raise ValueError(f"{owner}.{name} must have shape (3,), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{owner}.{name} must be finite, got {tuple(arr.tolist())}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def _scalar(owner: str, name: str, value: Any, *, strict: bool) -> float:
    try:
        val = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{owner}.{name} must be a number, got {value!r}") from exc
    if not math.isfinite(val):
        raise ValueError(f"{owner}.{name} must be finite, got {val}")
    if strict and not val > 0.0:
        raise ValueError(f"{owner}.{name} must be > 0, got {val}")
    if not strict and val < 0.0:
        raise ValueError(f"{owner}.{name} must be >= 0, got {val}")
    return val


def _rotation(owner: str, name: str, value: Any) -> Mat3:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{owner}.{name} must be a 3x3 matrix, got {value!r}") from exc
    if arr.shape != (3, 3):
        raise ValueError(f"{owner}.{name} must have shape (3, 3), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{owner}.{name} must be finite, got {arr.tolist()}")
    ortho_err = float(np.max(np.abs(arr.T @ arr - np.eye(3))))
    if ortho_err > _ROTATION_TOL:
        raise ValueError(
            f"{owner}.{name} must be orthonormal (R^T R = I within {_ROTATION_TOL}), "
            f"max error {ortho_err:.3g}"
        )
    det = float(np.linalg.det(arr))
    if abs(det - 1.0) > _ROTATION_TOL:
        raise ValueError(f"{owner}.{name} must be a proper rotation (det = +1), got det = {det}")
    return tuple((float(r[0]), float(r[1]), float(r[2])) for r in arr)  # type: ignore[return-value]


def _points(points: Any, name: str = "points") -> np.ndarray:
    arr = np.asarray(points, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got shape {arr.shape}")
    return arr


def _directions(directions: Any, n: int) -> np.ndarray:
    arr = np.asarray(directions, dtype=float)
    if arr.ndim != 3 or arr.shape[0] != n or arr.shape[2] != 3:
        raise ValueError(f"directions must have shape ({n}, B, 3), got shape {arr.shape}")
    return arr


def check_slots(packed: PackedObstacles, n: int) -> None:
    """Raise ``ValueError`` unless ``packed`` fits a query of ``n`` rows (shared, or n slots)."""
    if packed.sphere_radii.ndim == 2 and packed.sphere_radii.shape[0] != n:
        raise ValueError(
            f"per-slot obstacles hold {packed.sphere_radii.shape[0]} slots, the query has {n} rows"
        )


def half_diagonal(half_extents: Any) -> float:
    """Distance from a box's centre to its corners, m: the bounding radius of a cuboid (and of a
    cup's outer box) with these half extents (:func:`~auvbench.envs.exact.norm3`: the same bits
    on every CPU, as the scene generators need)."""
    return norm3(half_extents)


def euler_to_rotation(yaw: float = 0.0, pitch: float = 0.0, roll: float = 0.0) -> np.ndarray:
    """Body-to-earth rotation ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (z down: pitch > 0 is nose up).

    :param yaw: rotation about z (from x towards y), rad
    :param pitch: rotation about y, rad
    :param roll: rotation about x, rad
    :return: the (3, 3) rotation matrix
    """
    cy, sy = math.cos(yaw), math.sin(yaw)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cr, sr = math.cos(roll), math.sin(roll)
    rz = [[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]]
    ry = [[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]]
    rx = [[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]]
    # products in Python floats, not numpy's BLAS-backed ``@``: the same bits on every CPU
    return np.array(matmul3(matmul3(rz, ry), rx))


# --------------------------------------------------------------------------------------------
# Obstacles
# --------------------------------------------------------------------------------------------


class _ObstacleQueries:
    """Vectorised queries shared by every obstacle; they delegate to the packed kernels."""

    def primitives(self) -> tuple[Sphere | Cuboid, ...]:  # pragma: no cover - overridden
        raise NotImplementedError

    @cached_property
    def packed(self) -> PackedObstacles:
        """This obstacle alone as a packed scene (computed once, cached on the instance)."""
        return pack((self,))  # type: ignore[arg-type]

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Signed Euclidean distance to the obstacle, negative inside.

        :param points: query points, shape (N, 3), m
        :return: distances, shape (N,), m
        """
        return signed_distance(self.packed, points)

    def raycast(self, origins: np.ndarray, directions: np.ndarray, max_range: float) -> np.ndarray:
        """Distance along each ray to the first surface hit.

        :param origins: ray origins, shape (N, 3), m
        :param directions: unit ray directions, shape (N, B, 3)
        :param max_range: range returned when nothing is hit within it, m
        :return: ranges, shape (N, B), m (0 for origins inside the obstacle)
        """
        return raycast(self.packed, origins, directions, max_range)

    def segment_hits(self, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
        """Whether the closed segment from ``p0`` to ``p1`` touches the obstacle.

        :param p0: segment starts, shape (N, 3), m
        :param p1: segment ends, shape (N, 3), m
        :return: hit flags, shape (N,)
        """
        return segment_hits(self.packed, p0, p1)

    def closest_point(self, points: np.ndarray) -> np.ndarray:
        """Closest point on the surface of the obstacle's nearest primitive: a sphere maps its
        centre to the +x pole; a box pushes a point inside to the nearest face; a U-shape takes
        its nearest wall (exact outside the walls; for a point inside a wall, the nearest face of
        that wall, which at a joint between two walls can be a face shared with the neighbour).

        :param points: query points, shape (N, 3), m
        :return: surface points, shape (N, 3), m
        """
        return closest_point(self.packed, points)


@dataclass(frozen=True)
class Sphere(_ObstacleQueries):
    """A floating ball.

    :param center: centre (x north, y east, z down), m
    :param radius: radius, m (> 0)
    :param influence: influence distance d_o of the potential field, m (>= 0)
    """

    center: Vec3
    radius: float
    influence: float = 3.0

    def __post_init__(self) -> None:
        check_fields(self)
        object.__setattr__(self, "center", _vec3("Sphere", "center", self.center))
        object.__setattr__(self, "radius", _scalar("Sphere", "radius", self.radius, strict=True))
        object.__setattr__(
            self, "influence", _scalar("Sphere", "influence", self.influence, strict=False)
        )

    @property
    def centroid(self) -> np.ndarray:
        """Geometric centre, shape (3,), m."""
        return np.array(self.center)

    @property
    def bounding_radius(self) -> float:
        """Largest distance from the centroid to the obstacle (paper's R), m."""
        return self.radius

    def primitives(self) -> tuple[Sphere, ...]:
        """The primitives this obstacle is made of: ``(self,)``."""
        return (self,)


@dataclass(frozen=True)
class Cuboid(_ObstacleQueries):
    """An oriented box.

    :param center: centre (x north, y east, z down), m
    :param half_extents: half side lengths along the box axes, m (each > 0)
    :param rotation: box-to-earth rotation, ``p_earth = center + R @ p_box`` (orthonormal,
        det +1); rows of a 3x3 matrix
    :param influence: influence distance d_o of the potential field, m (>= 0)
    """

    center: Vec3
    half_extents: Vec3
    rotation: Mat3 = _IDENTITY
    influence: float = 3.0

    def __post_init__(self) -> None:
        check_fields(self)
        object.__setattr__(self, "center", _vec3("Cuboid", "center", self.center))
        half = _vec3("Cuboid", "half_extents", self.half_extents)
        if min(half) <= 0.0:
            raise ValueError(f"Cuboid.half_extents must be > 0, got {half}")
        object.__setattr__(self, "half_extents", half)
        object.__setattr__(self, "rotation", _rotation("Cuboid", "rotation", self.rotation))
        object.__setattr__(
            self, "influence", _scalar("Cuboid", "influence", self.influence, strict=False)
        )

    @classmethod
    def from_euler(
        cls,
        center: Sequence[float],
        half_extents: Sequence[float],
        yaw: float = 0.0,
        pitch: float = 0.0,
        roll: float = 0.0,
        influence: float = 3.0,
    ) -> Cuboid:
        """Box rotated by ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``.

        :param center: centre, m
        :param half_extents: half side lengths along the box axes, m
        :param yaw: rotation about z, rad
        :param pitch: rotation about y, rad
        :param roll: rotation about x, rad
        :param influence: influence distance d_o, m
        """
        rot = euler_to_rotation(yaw, pitch, roll)
        return cls(tuple(center), tuple(half_extents), rot, influence)  # type: ignore[arg-type]

    @property
    def rotation_matrix(self) -> np.ndarray:
        """Box-to-earth rotation as an array, shape (3, 3)."""
        return np.array(self.rotation)

    @property
    def centroid(self) -> np.ndarray:
        """Geometric centre, shape (3,), m."""
        return np.array(self.center)

    @property
    def bounding_radius(self) -> float:
        """Largest distance from the centroid to the obstacle (a corner), m."""
        return half_diagonal(self.half_extents)

    def primitives(self) -> tuple[Cuboid, ...]:
        """The primitives this obstacle is made of: ``(self,)``."""
        return (self,)


@dataclass(frozen=True)
class UShape(_ObstacleQueries):
    """An open cup (a box with one face missing) made of five :class:`Cuboid` walls.

    The cup's axis ``a = -opening`` points from the open face into the cup, towards the back
    wall. Its frame is (a, width axis, height axis); the height axis is ``up`` made orthogonal to
    ``a`` (Gram-Schmidt; when ``up`` is parallel to ``a``, the world axis least aligned with ``a``
    is used instead) and the width axis completes a right-handed frame. The cavity is
    ``inner_depth`` deep along the axis (from the open face to the back wall's inner face) and
    ``inner_width`` x ``inner_height`` across; the walls are ``wall`` thick. The outer bounding
    box is therefore ``inner_depth + wall`` long and ``inner_width + 2 wall`` x
    ``inner_height + 2 wall`` across, and ``center`` is its centre.

    The walls do not overlap: the back wall spans the full cross-section, the two side walls the
    full height, the top and bottom walls the inner width.

    :param center: centre of the outer bounding box, m
    :param opening: direction the open face points to (normalised on construction; non-zero)
    :param inner_width: cavity width, m (> 0)
    :param inner_height: cavity height, m (> 0)
    :param inner_depth: cavity depth along the axis, m (> 0)
    :param wall: wall thickness, m (> 0)
    :param influence: influence distance d_o of the potential field, m (>= 0)
    :param up: direction of the cup's "top" wall (default (0, 0, -1): up, as z is down)
    """

    center: Vec3
    opening: Vec3
    inner_width: float = 4.0
    inner_height: float = 4.0
    inner_depth: float = 4.0
    wall: float = 0.3
    influence: float = 3.0
    up: Vec3 = (0.0, 0.0, -1.0)

    def __post_init__(self) -> None:
        check_fields(self)
        object.__setattr__(self, "center", _vec3("UShape", "center", self.center))
        opening = np.asarray(_vec3("UShape", "opening", self.opening))
        norm = norm3(opening)  # not the BLAS: the same bits on every CPU (auvbench.envs.exact)
        if not norm > 0.0:
            raise ValueError(f"UShape.opening must be non-zero, got {tuple(opening.tolist())}")
        opening = opening / norm
        object.__setattr__(self, "opening", tuple(float(v) for v in opening))
        for name in ("inner_width", "inner_height", "inner_depth", "wall"):
            object.__setattr__(
                self, name, _scalar("UShape", name, getattr(self, name), strict=True)
            )
        object.__setattr__(
            self, "influence", _scalar("UShape", "influence", self.influence, strict=False)
        )
        up = _vec3("UShape", "up", self.up)
        if not np.linalg.norm(up) > 0.0:
            raise ValueError(f"UShape.up must be non-zero, got {up}")
        object.__setattr__(self, "up", up)

    @cached_property
    def frame(self) -> np.ndarray:
        """Cup-to-earth rotation, shape (3, 3); columns: axis, width axis, height axis."""
        axis = -np.asarray(self.opening)
        up = np.asarray(self.up) / np.linalg.norm(self.up)
        height = up - (up @ axis) * axis
        # Nearly parallel: the remainder would be mostly round-off, so take a world axis.
        if np.linalg.norm(height) < 1e-6:
            world = np.eye(3)[int(np.argmin(np.abs(axis)))]
            height = world - (world @ axis) * axis
        height = height / np.linalg.norm(height)
        height -= (height @ axis) * axis  # second pass: orthogonal to round-off
        height /= np.linalg.norm(height)
        frame = np.column_stack([axis, np.cross(height, axis), height])
        frame.setflags(write=False)
        return frame

    @cached_property
    def outer_half_extents(self) -> np.ndarray:
        """Half extents of the outer bounding box in the cup frame (axis, width, height), m."""
        t = self.wall
        half = 0.5 * np.array(
            [self.inner_depth + t, self.inner_width + 2.0 * t, self.inner_height + 2.0 * t]
        )
        half.setflags(write=False)
        return half

    @cached_property
    def walls(self) -> tuple[Cuboid, ...]:
        """The five walls: back, the two sides (+/- width), top (+height) and bottom."""
        t, depth = self.wall, self.inner_depth
        w, h = self.inner_width, self.inner_height
        # Cup frame coordinates: the open face is at s = -(depth + t) / 2, the back wall's inner
        # face at s = (depth - t) / 2.
        side_s = -0.5 * t
        local = [
            ((0.5 * depth, 0.0, 0.0), (0.5 * t, 0.5 * w + t, 0.5 * h + t)),
            ((side_s, 0.5 * (w + t), 0.0), (0.5 * depth, 0.5 * t, 0.5 * h + t)),
            ((side_s, -0.5 * (w + t), 0.0), (0.5 * depth, 0.5 * t, 0.5 * h + t)),
            ((side_s, 0.0, 0.5 * (h + t)), (0.5 * depth, 0.5 * w, 0.5 * t)),
            ((side_s, 0.0, -0.5 * (h + t)), (0.5 * depth, 0.5 * w, 0.5 * t)),
        ]
        rot = self.frame
        c = np.asarray(self.center)
        return tuple(
            Cuboid(tuple(c + rot @ np.asarray(pos)), half, rot, self.influence)  # type: ignore[arg-type]
            for pos, half in local
        )

    @property
    def centroid(self) -> np.ndarray:
        """Centre of the outer bounding box, shape (3,), m."""
        return np.array(self.center)

    @property
    def bounding_radius(self) -> float:
        """Largest distance from the centroid to the obstacle (outer box half-diagonal), m."""
        return half_diagonal(self.outer_half_extents)

    def primitives(self) -> tuple[Cuboid, ...]:
        """The primitives this obstacle is made of: its walls."""
        return self.walls

    def contains_in_envelope(self, points: np.ndarray) -> np.ndarray:
        """Whether each point is inside the cup's cavity (in the outer box, not in a wall).

        :param points: query points, shape (N, 3), m
        :return: flags, shape (N,)
        """
        p = _points(points)
        local = (p - np.asarray(self.center)) @ self.frame
        t = self.wall
        s0 = -0.5 * (self.inner_depth + t)
        return (
            (local[:, 0] >= s0)
            & (local[:, 0] < s0 + self.inner_depth)
            & (np.abs(local[:, 1]) < 0.5 * self.inner_width)
            & (np.abs(local[:, 2]) < 0.5 * self.inner_height)
        )


Obstacle = Sphere | Cuboid | UShape


# --------------------------------------------------------------------------------------------
# Packed scenes and batched kernels
# --------------------------------------------------------------------------------------------


_PACKED_FIELDS = (
    "sphere_centers",
    "sphere_radii",
    "box_centers",
    "box_rotations",
    "box_half_extents",
)


@dataclass(frozen=True, eq=False)
class PackedObstacles:
    """All primitives of a scene as arrays; the input of the batched kernels.

    Two forms: *shared* (one scene for every query row; arrays ``(M, ...)``) and *per-slot*
    (scene i for query row i; arrays ``(N, M, ...)``, built by :func:`stack_packed`). Arrays are
    stored read-only as float64.

    :param sphere_centers: (Ms, 3) or (N, Ms, 3), m
    :param sphere_radii: (Ms,) or (N, Ms), m
    :param box_centers: (Mb, 3) or (N, Mb, 3), m
    :param box_rotations: box-to-earth rotations, (Mb, 3, 3) or (N, Mb, 3, 3)
    :param box_half_extents: (Mb, 3) or (N, Mb, 3), m
    """

    sphere_centers: np.ndarray
    sphere_radii: np.ndarray
    box_centers: np.ndarray
    box_rotations: np.ndarray
    box_half_extents: np.ndarray

    def __post_init__(self) -> None:
        for name in _PACKED_FIELDS:
            arr = np.array(getattr(self, name), dtype=float)  # private copy, then frozen
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        lead = self.sphere_radii.shape[:-1]
        if self.sphere_radii.ndim not in (1, 2):
            raise ValueError(
                f"sphere_radii must be (Ms,) or (N, Ms), got {self.sphere_radii.shape}"
            )
        ms = self.sphere_radii.shape[-1]
        if self.sphere_centers.shape != (*lead, ms, 3):
            raise ValueError(
                f"sphere_centers must have shape {(*lead, ms, 3)}, got {self.sphere_centers.shape}"
            )
        if self.box_half_extents.ndim != len(lead) + 2 or self.box_half_extents.shape[-1] != 3:
            raise ValueError(
                f"box_half_extents must have shape {(*lead, 'Mb', 3)}, "
                f"got {self.box_half_extents.shape}"
            )
        mb = self.box_half_extents.shape[-2]
        if self.box_centers.shape != (*lead, mb, 3):
            raise ValueError(
                f"box_centers must have shape {(*lead, mb, 3)}, got {self.box_centers.shape}"
            )
        if self.box_rotations.shape != (*lead, mb, 3, 3):
            raise ValueError(
                f"box_rotations must have shape {(*lead, mb, 3, 3)}, got {self.box_rotations.shape}"
            )

    @classmethod
    def _trusted(cls, *arrays: np.ndarray) -> PackedObstacles:
        """From fresh float64 arrays that nothing else holds and that have the right shapes
        (the builders below): no copy, no checks. Same fields, in order."""
        packed = object.__new__(cls)
        for name, arr in zip(_PACKED_FIELDS, arrays, strict=True):
            arr.setflags(write=False)
            object.__setattr__(packed, name, arr)
        return packed

    @property
    def per_slot(self) -> bool:
        """True for the per-slot form (N, M, ...), False for the shared form (M, ...)."""
        return self.sphere_radii.ndim == 2

    @property
    def num_spheres(self) -> int:
        """Ms (in the per-slot form, including padding)."""
        return int(self.sphere_radii.shape[-1])

    @property
    def num_boxes(self) -> int:
        """Mb (in the per-slot form, including padding)."""
        return int(self.box_half_extents.shape[-2])

    @cached_property
    def has_inactive(self) -> bool:
        """Whether some primitive is inactive (radius 0 or a half extent 0: the padding of
        :func:`stack_packed`); the kernels skip those."""
        return bool(np.any(~(self.sphere_radii > 0.0)) or np.any(~(self.box_half_extents > 0.0)))

    @cached_property
    def kernel_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The scene in the layout of the geometry kernels (:mod:`auvbench.envs.geometry`).

        ``spheres (S, Ms, 4)``: centre, radius; ``boxes (S, Mb, 15)``: centre, rotation
        ``R[j, k]`` at ``3 + 3 j + k``, half extents; ``S = 1`` (shared) or N (per-slot).
        """
        lead = self.sphere_radii.shape[:-1]
        spheres = np.concatenate([self.sphere_centers, self.sphere_radii[..., None]], axis=-1)
        mb = self.num_boxes
        boxes = np.concatenate(
            [
                self.box_centers,
                self.box_rotations.reshape(*lead, mb, 9),
                self.box_half_extents,
            ],
            axis=-1,
        )
        if not lead:
            spheres, boxes = spheres[None], boxes[None]
        spheres = np.ascontiguousarray(spheres)
        boxes = np.ascontiguousarray(boxes)
        spheres.setflags(write=False)
        boxes.setflags(write=False)
        return spheres, boxes

    def with_slots(self, slots: Sequence[int], packs: Sequence[PackedObstacles]) -> PackedObstacles:
        """A per-slot copy with slot ``slots[k]`` replaced by the shared-form scene ``packs[k]``.

        Cheaper than restacking every slot (what a vector env needs on an autoreset); grows the
        padding when a new scene has more primitives than this one holds.

        :param slots: slot indices.
        :param packs: shared-form scenes, one per index.
        :return: the new per-slot scene.
        """
        if not self.per_slot:
            raise ValueError("with_slots needs a per-slot scene (built by stack_packed)")
        ms = max([self.num_spheres, *(p.num_spheres for p in packs)])
        mb = max([self.num_boxes, *(p.num_boxes for p in packs)])
        if ms == self.num_spheres and mb == self.num_boxes:
            arrays = [getattr(self, name).copy() for name in _PACKED_FIELDS]
        else:
            arrays = _padded_arrays(self.sphere_radii.shape[0], ms, mb)
            arrays[0][:, : self.num_spheres] = self.sphere_centers
            arrays[1][:, : self.num_spheres] = self.sphere_radii
            arrays[2][:, : self.num_boxes] = self.box_centers
            arrays[3][:, : self.num_boxes] = self.box_rotations
            arrays[4][:, : self.num_boxes] = self.box_half_extents
        for i, p in zip(slots, packs, strict=True):
            _fill_slot(arrays, int(i), p)
        return PackedObstacles._trusted(*arrays)


def pack(obstacles: Sequence[Obstacle]) -> PackedObstacles:
    """Flatten obstacles into their primitives (shared form; empty arrays when there are none).

    :param obstacles: spheres, cuboids and U-shapes
    :return: the packed scene
    """
    spheres: list[Sphere] = []
    boxes: list[Cuboid] = []
    for obstacle in obstacles:
        if not isinstance(obstacle, Sphere | Cuboid | UShape):
            raise TypeError(f"not an obstacle: {obstacle!r}")
        for prim in obstacle.primitives():
            (spheres if isinstance(prim, Sphere) else boxes).append(prim)  # type: ignore[arg-type]
    sphere_rows = np.array([(*s.center, s.radius) for s in spheres], dtype=float).reshape(-1, 4)
    box_rows = np.array(
        [(*b.center, *(x for row in b.rotation for x in row), *b.half_extents) for b in boxes],
        dtype=float,
    ).reshape(-1, 15)
    packed = PackedObstacles._trusted(
        sphere_rows[:, :3].copy(),
        sphere_rows[:, 3].copy(),
        box_rows[:, :3].copy(),
        box_rows[:, 3:12].reshape(-1, 3, 3).copy(),
        box_rows[:, 12:].copy(),
    )
    # the kernels' layout is these rows (what ``kernel_arrays`` would build), cached right away
    sphere_rows.setflags(write=False)
    box_rows.setflags(write=False)
    packed.__dict__["kernel_arrays"] = (sphere_rows[None], box_rows[None])
    return packed


def _padded_arrays(n: int, ms: int, mb: int) -> list[np.ndarray]:
    """Per-slot arrays for ``n`` slots of ``ms`` spheres and ``mb`` boxes, all inactive."""
    return [
        np.full((n, ms, 3), INACTIVE_CENTER),
        np.zeros((n, ms)),
        np.full((n, mb, 3), INACTIVE_CENTER),
        np.broadcast_to(np.eye(3), (n, mb, 3, 3)).copy(),
        np.zeros((n, mb, 3)),
    ]


def _fill_slot(arrays: list[np.ndarray], i: int, p: PackedObstacles) -> None:
    """Write the shared-form scene ``p`` into slot ``i`` of per-slot ``arrays`` (rest inactive)."""
    if p.per_slot:
        raise ValueError("stack_packed takes shared-form scenes (arrays (M, ...))")
    ms, mb = p.num_spheres, p.num_boxes
    arrays[0][i, :ms] = p.sphere_centers
    arrays[1][i, :ms] = p.sphere_radii
    arrays[2][i, :mb] = p.box_centers
    arrays[3][i, :mb] = p.box_rotations
    arrays[4][i, :mb] = p.box_half_extents
    if ms < arrays[1].shape[1]:
        arrays[0][i, ms:] = INACTIVE_CENTER
        arrays[1][i, ms:] = 0.0
    if mb < arrays[4].shape[1]:
        arrays[2][i, mb:] = INACTIVE_CENTER
        arrays[3][i, mb:] = np.eye(3)
        arrays[4][i, mb:] = 0.0


def stack_packed(packs: Sequence[PackedObstacles]) -> PackedObstacles:
    """Stack shared-form scenes into one per-slot scene (slot i = ``packs[i]``).

    Slots with fewer primitives are padded with inactive ones: spheres of radius 0 and boxes of
    half extents 0 (identity rotation), centred at (1e9, 1e9, 1e9) m. Every kernel skips them
    (a primitive with radius or a half extent that is not > 0 is inactive), so it gives slot i
    the same result as ``packs[i]`` alone, bit for bit: an empty slot is never hit and its
    signed distance is +inf.

    :param packs: shared-form packed scenes, one per slot
    :return: the per-slot packed scene, arrays (N, M, ...)
    """
    if len(packs) == 0:
        raise ValueError("stack_packed needs at least one scene")
    if any(p.per_slot for p in packs):
        raise ValueError("stack_packed takes shared-form scenes (arrays (M, ...))")
    ms = max(p.num_spheres for p in packs)
    mb = max(p.num_boxes for p in packs)
    arrays = _padded_arrays(len(packs), ms, mb)
    for i, p in enumerate(packs):
        _fill_slot(arrays, i, p)
    return PackedObstacles._trusted(*arrays)


def raycast(
    packed: PackedObstacles, origins: np.ndarray, directions: np.ndarray, max_range: float
) -> np.ndarray:
    """Distance along each ray to the first obstacle surface it hits.

    :param packed: the scene, shared or per-slot form
    :param origins: ray origins, shape (N, 3), m
    :param directions: unit ray directions, shape (N, B, 3)
    :param max_range: range returned when nothing is hit within it, m (> 0; may be inf)
    :return: ranges, shape (N, B), m; 0 for a ray whose origin is inside or on an obstacle
    """
    o = _points(origins, "origins")
    d = _directions(directions, o.shape[0])
    check_slots(packed, o.shape[0])
    if not max_range > 0.0:
        raise ValueError(f"max_range must be > 0, got {max_range}")
    return geometry.first_hits(*packed.kernel_arrays, o, d, float(max_range))


def signed_distance(packed: PackedObstacles, points: np.ndarray) -> np.ndarray:
    """Signed distance to the nearest primitive (min over primitives), negative inside.

    Exact outside the obstacles; inside, it is the depth in the deepest primitive.

    :param packed: the scene, shared or per-slot form
    :param points: query points, shape (N, 3), m
    :return: distances, shape (N,), m; +inf where the scene is empty
    """
    p = _points(points)
    check_slots(packed, p.shape[0])
    return geometry.signed_distances(*packed.kernel_arrays, p)


def closest_point(packed: PackedObstacles, points: np.ndarray) -> np.ndarray:
    """Closest surface point of the nearest primitive (the one :func:`signed_distance` takes).

    :param packed: the scene, shared or per-slot form
    :param points: query points, shape (N, 3), m
    :return: surface points, shape (N, 3), m; NaN where the scene is empty
    """
    p = _points(points)
    check_slots(packed, p.shape[0])
    return geometry.closest_points(*packed.kernel_arrays, p)[1]


def segment_hits(packed: PackedObstacles, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """Whether each closed segment from ``p0`` to ``p1`` touches an obstacle (swept test).

    A ray is cast from ``p0`` towards ``p1`` and hits if its first hit is no farther than the
    segment length, so a segment can never tunnel through a wall, however long or thin. A
    segment that starts inside or on an obstacle hits (range 0); one that ends inside hits the
    surface on its way in. Zero-length segments hit when the point is inside or on an obstacle.

    :param packed: the scene, shared or per-slot form
    :param p0: segment starts, shape (N, 3), m
    :param p1: segment ends, shape (N, 3), m
    :return: hit flags, shape (N,)
    """
    a = _points(p0, "p0")
    b = _points(p1, "p1")
    if a.shape != b.shape:
        raise ValueError(f"p0 and p1 must have the same shape, got {a.shape} and {b.shape}")
    check_slots(packed, a.shape[0])
    return geometry.segments_hit(*packed.kernel_arrays, a, b)
