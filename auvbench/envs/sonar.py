"""Multi-beam forward-looking sonar (FLS): 240 beams fixed to the body frame, one batched cast."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from auvbench.envs import geometry
from auvbench.envs._validate import Interval, check_fields, check_positive
from auvbench.envs.obstacles import PackedObstacles, check_slots

FloatArray = NDArray[np.float64]

#: Most beams of one sonar (``n_azimuth * n_elevation``; default 240): the scan of every step
#: and the observation grow with it.
MAX_BEAMS = 10_000
#: Sonar range, m (default 10; forward-looking sonars reach some hundreds of metres).
MAX_RANGE_BOUNDS = Interval(0.0, 1000.0, "m", "sonar.MAX_RANGE_BOUNDS", open_low=True)


@dataclass(frozen=True)
class Sonar:
    """Beam layout and imperfections of the forward-looking sonar.

    Beams form a grid of ``n_elevation`` rows (top row first, i.e. most nose-up) by
    ``n_azimuth`` columns (port to starboard); the outermost beams lie on the edges of the field
    of view. A beam that hits nothing within ``max_range`` reads ``max_range``.

    Measurement model (:meth:`measure`), applied per beam and step to the exact range r of a
    beam; R = ``max_range``, noise and dropout drawn from the vehicle's own generator
    (``env.np_random``; one per slot in the vector env):

    1. range noise: a beam with an echo (r < R) reads ``clip(r + e, 0, R)``, e ~ N(0,
       ``noise_std``²) in m; a beam without one keeps R (no false echoes). A noisy
       range pushed to R reads as no echo.
    2. dropout: with probability ``dropout`` the beam reads R (the echo is lost).
    3. ``blank=True``: every beam reads R (the probe "the agent with its sonar blanked"); nothing
       is drawn.

    The draws are one ``normal`` array (when ``noise_std > 0``) then one ``random`` array (when
    ``dropout > 0``) of the scan's shape per vehicle, for every beam whether or not it hit, so
    the generator advances by the same amount whatever the scene. With the defaults (no noise,
    no dropout, no blanking) the measured ranges are the exact ones and the generator is not
    touched. The exact ranges stay available (``info["sonar_ranges"]``, ``Truth.sonar_ranges``)
    for the hit points and metrics; the measured ones are the observation's ``sonar`` (/ R) and
    ``Truth.measured_ranges``.
    """

    n_azimuth: int = 24
    """Beams across (horizontal)."""
    n_elevation: int = 10
    """Beams up-down (vertical)."""
    fov_azimuth: float = math.radians(120.0)
    """Horizontal field of view, rad."""
    fov_elevation: float = math.radians(30.0)
    """Vertical field of view, rad."""
    max_range: float = 10.0
    """Range, m."""
    noise_std: float = 0.0
    """Standard deviation of Gaussian range noise, m (0: exact ranges)."""
    dropout: float = 0.0
    """Probability that a beam returns no echo (reads ``max_range``), per beam and step, in
    [0, 1]."""
    blank: bool = False
    """Every beam reads ``max_range`` (the sonar sees nothing); for the blanked-sonar probe."""

    def __post_init__(self) -> None:
        check_fields(self)
        for name in ("n_azimuth", "n_elevation"):
            value = getattr(self, name)
            if value < 1:
                raise ValueError(f"Sonar.{name} must be a positive integer, got {value!r}")
        if self.n_azimuth * self.n_elevation > MAX_BEAMS:
            raise ValueError(
                f"Sonar.n_azimuth * Sonar.n_elevation: at most MAX_BEAMS = {MAX_BEAMS} beams, "
                f"got {self.n_azimuth} x {self.n_elevation}"
            )
        check_positive("Sonar.fov_azimuth", self.fov_azimuth)
        check_positive("Sonar.fov_elevation", self.fov_elevation)
        if self.fov_azimuth >= 2 * math.pi or self.fov_elevation >= math.pi:
            raise ValueError("Sonar.fov_azimuth must be < 2 pi and Sonar.fov_elevation < pi")
        MAX_RANGE_BOUNDS.check("Sonar.max_range", self.max_range)
        check_positive("Sonar.noise_std", self.noise_std, allow_zero=True)
        if not 0.0 <= float(self.dropout) <= 1.0:
            raise ValueError(f"Sonar.dropout must be in [0, 1], got {self.dropout!r}")

    @property
    def n_beams(self) -> int:
        """Number of beams (default 240)."""
        return self.n_azimuth * self.n_elevation

    @property
    def shape(self) -> tuple[int, int]:
        """Shape of one scan, ``(n_elevation, n_azimuth)``."""
        return (self.n_elevation, self.n_azimuth)

    @cached_property
    def angles(self) -> tuple[FloatArray, FloatArray]:
        """Beam azimuths (positive to starboard) and elevations (positive nose up), rad."""
        az = _grid(self.n_azimuth, self.fov_azimuth)
        el = _grid(self.n_elevation, self.fov_elevation)[::-1]
        return az, el

    @cached_property
    def body_directions(self) -> FloatArray:
        """Unit beam directions in the body frame (x forward, y starboard, z down), (B, 3)."""
        az, el = self.angles
        el_g, az_g = np.meshgrid(el, az, indexing="ij")
        d = np.stack(
            [np.cos(el_g) * np.cos(az_g), np.cos(el_g) * np.sin(az_g), -np.sin(el_g)], axis=-1
        )
        return d.reshape(-1, 3)

    @cached_property
    def _body_t(self) -> FloatArray:
        """:attr:`body_directions` transposed, (3, B), contiguous (the geometry kernels' layout)."""
        return np.ascontiguousarray(self.body_directions.T)

    def directions(self, rotations: FloatArray) -> FloatArray:
        """Earth-frame unit beam directions of N sonars, ``R @ d_body``, (N, B, 3)
        (:func:`~auvbench.envs.geometry.rotate_to_earth` of :attr:`body_directions`, the beam
        rotation that :meth:`cast` and :meth:`hit_points` use too).

        :param rotations: (N, 3, 3) body-to-earth rotations.
        """
        return geometry.rotate_to_earth(np.asarray(rotations, dtype=float), self._body_t)

    @property
    def noisy(self) -> bool:
        """Whether the scan draws from the generators: range noise or dropout on, not blanked."""
        return not self.blank and (self.noise_std != 0.0 or self.dropout != 0.0)

    @property
    def exact(self) -> bool:
        """Whether the measured ranges are the exact ones (no noise, dropout or blanking)."""
        return not self.blank and not self.noisy

    def scan(
        self,
        obstacles: PackedObstacles,
        positions: FloatArray,
        rotations: FloatArray,
        rngs: Sequence[np.random.Generator] | None = None,
    ) -> tuple[FloatArray, FloatArray]:
        """Cast every beam of N sonars against every obstacle in one call.

        :param obstacles: packed obstacles (shared or per vehicle).
        :param positions: (N, 3) sonar heads, m.
        :param rotations: (N, 3, 3) body-to-earth rotations.
        :param rngs: one generator per vehicle, used only when noise or dropout is on.
        :return: ``(ranges (N, n_el, n_az) m, true_ranges (N, n_el, n_az) m)``; the first has the
            configured noise and dropout, the second is exact (for hit points and metrics).
        """
        true_ranges = self.cast(obstacles, positions, rotations)
        return self.measure(true_ranges, rngs), true_ranges

    def cast(
        self, obstacles: PackedObstacles, positions: FloatArray, rotations: FloatArray
    ) -> FloatArray:
        """The exact ranges of :meth:`scan` (no noise), (N, n_el, n_az) m."""
        n = positions.shape[0]
        check_slots(obstacles, n)
        spheres, boxes = obstacles.kernel_arrays
        ranges = geometry.beam_hits(
            spheres, boxes, positions, rotations, self._body_t, float(self.max_range)
        )
        return ranges.reshape(n, *self.shape)

    def measure(
        self, true_ranges: FloatArray, rngs: Sequence[np.random.Generator] | None
    ) -> FloatArray:
        """The measured ranges of :meth:`scan`: ``true_ranges`` with the configured noise and
        dropout, drawn from ``rngs[i]`` for vehicle i (``true_ranges`` itself when :attr:`exact`;
        every beam at ``max_range`` when :attr:`blank`); the model is in the class docstring.

        :param true_ranges: (N, n_el, n_az) exact ranges, m.
        :param rngs: one generator per vehicle (read only when :attr:`noisy`).
        :raises ValueError: noise or dropout on and not one generator per vehicle.
        """
        if self.blank:
            return np.full_like(true_ranges, float(self.max_range))
        if not self.noisy:
            return true_ranges
        n = true_ranges.shape[0]
        if rngs is None or len(rngs) != n:
            raise ValueError("Sonar.scan needs one generator per vehicle when noise is on")
        measured = true_ranges.copy()
        for i, rng in enumerate(rngs):
            hit = true_ranges[i] < self.max_range
            if self.noise_std > 0.0:
                noisy = true_ranges[i] + rng.normal(0.0, self.noise_std, self.shape)
                measured[i] = np.where(hit, np.clip(noisy, 0.0, self.max_range), self.max_range)
            if self.dropout > 0.0:
                measured[i][rng.random(self.shape) < self.dropout] = self.max_range
        return measured

    def hit_points(
        self, position: FloatArray, rotation: FloatArray, ranges: FloatArray
    ) -> FloatArray:
        """Earth-frame points where the beams of one sonar met a surface.

        :param position: (3,) sonar head, m.
        :param rotation: (3, 3) body-to-earth rotation.
        :param ranges: (n_el, n_az) exact ranges, m.
        :return: (K, 3), one row per beam that saw an echo within range (row-major beam order).
        """
        return geometry.beam_points(
            np.asarray(position, dtype=float),
            np.asarray(rotation, dtype=float),
            np.ascontiguousarray(ranges, dtype=float).reshape(-1),
            self._body_t,
            float(self.max_range),
        )


def _grid(n: int, fov: float) -> FloatArray:
    """``n`` angles spanning ``[-fov/2, fov/2]`` with the outer beams on the edges."""
    if n == 1:
        return np.zeros(1)
    return np.linspace(-fov / 2.0, fov / 2.0, n)
