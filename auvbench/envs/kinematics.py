"""4-DOF AUV kinematics, paper eq. (1) with its typo fixed, and the batched integrator.

State ``eta = [x, y, z, theta, psi]`` (m, m, m, rad, rad), earth frame x north, y east, z down;
pitch theta positive nose up, heading psi from x towards y. Body velocity ``nu = [u, w, q, r]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from auvbench.envs._validate import Interval, check_fields
from auvbench.envs.current import CurrentField
from auvbench.jit import dual

FloatArray = NDArray[np.float64]

#: Surge speed through the water, m/s: from creeping to a fast torpedo (the paper: 1.5 m/s).
#: Slower speeds are bounded in effect by the episode length (``tasks.MAX_EPISODE_STEPS``).
SPEED_BOUNDS = Interval(0.0, 50.0, "m/s", "kinematics.SPEED_BOUNDS", open_low=True)
#: Heave speed through the water, m/s (the paper: 0).
HEAVE_BOUNDS = Interval(-50.0, 50.0, "m/s", "kinematics.HEAVE_BOUNDS")
#: Pitch and heading rate limit, rad/s (default 1; ``None`` is the point-mass setting).
MAX_RATE_BOUNDS = Interval(0.0, 10.0, "rad/s", "kinematics.MAX_RATE_BOUNDS", open_low=True)
#: Pitch limit, rad: below pi/2, where the heading rate psi' = r / cos(theta) of eq. (1) blows up.
MAX_PITCH_BOUNDS = Interval(
    0.0, math.pi / 2, "rad", "kinematics.MAX_PITCH_BOUNDS", open_low=True, open_high=True
)


@dataclass(frozen=True)
class Vehicle:
    """Kinematic limits of the vehicle."""

    speed: float = 1.5
    """Constant surge speed u through the water, m/s."""
    heave: float = 0.0
    """Constant heave speed w through the water, m/s (paper: 0)."""
    max_rate: float | None = 1.0
    """Largest pitch rate and heading rate, rad/s; ``None`` sets the direction instantly
    (the paper's point-mass setting)."""
    max_pitch: float = math.radians(60.0)
    """Pitch limit |theta| <= max_pitch, rad."""

    def __post_init__(self) -> None:
        check_fields(self)
        SPEED_BOUNDS.check("Vehicle.speed", self.speed)
        HEAVE_BOUNDS.check("Vehicle.heave", self.heave)
        if self.max_rate is not None:
            MAX_RATE_BOUNDS.check("Vehicle.max_rate", self.max_rate)
        MAX_PITCH_BOUNDS.check("Vehicle.max_pitch", self.max_pitch)

    def max_change(self, dt: float) -> float:
        """Largest change of pitch or heading in one step of ``dt`` seconds, rad."""
        return math.pi if self.max_rate is None else self.max_rate * dt


@dual
def body_velocity_to_earth(theta: FloatArray, psi: FloatArray, u: float, w: float) -> FloatArray:
    """Translational part of paper eq. (1), with row 3 corrected (``cos theta``, not ``cos psi``).

    ``x' = u cos psi cos theta + w cos psi sin theta``,
    ``y' = u sin psi cos theta + w sin psi sin theta``,
    ``z' = -u sin theta + w cos theta``.

    :param theta: (N,) pitch, rad.
    :param psi: (N,) heading, rad.
    :param u: surge speed, m/s.
    :param w: heave speed, m/s.
    :return: (N, 3) water-relative velocity in the earth frame, m/s.
    """
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    out = np.empty((ct.shape[0], 3))
    out[:, 0] = cp * (u * ct + w * st)
    out[:, 1] = sp * (u * ct + w * st)
    out[:, 2] = -u * st + w * ct
    return out


@dual
def body_to_earth(theta: FloatArray, psi: FloatArray) -> FloatArray:
    """Rotation matrices from the body frame (x forward, y starboard, z down) to the earth frame.

    ``R = Rz(psi) Ry(theta)``, consistent with eq. (1): ``R @ [u, 0, w]`` is the translational
    velocity of :func:`body_velocity_to_earth`.

    :param theta: (N,) pitch, rad.
    :param psi: (N,) heading, rad.
    :return: (N, 3, 3).
    """
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    rot = np.empty((ct.shape[0], 3, 3))
    rot[:, 0, 0] = cp * ct
    rot[:, 0, 1] = -sp
    rot[:, 0, 2] = cp * st
    rot[:, 1, 0] = sp * ct
    rot[:, 1, 1] = cp
    rot[:, 1, 2] = sp * st
    rot[:, 2, 0] = -st
    rot[:, 2, 1] = 0.0
    rot[:, 2, 2] = ct
    return rot


@dual
def _wrap(a: FloatArray) -> FloatArray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def wrap_angle(a: FloatArray) -> FloatArray:
    """Wrap angles to [-pi, pi)."""
    return _wrap(np.asarray(a, dtype=float))


@dual
def _turn(
    state: FloatArray,
    action: FloatArray,
    big: float,
    max_pitch: float,
    speed: float,
    heave: float,
    out: FloatArray,
) -> FloatArray:
    """Attitude step of :func:`integrate` into ``out[:, 3:]``; returns the water-relative
    velocity (eq. 1) of the new attitude."""
    theta = np.minimum(np.maximum(state[:, 3] + action[:, 0] * big, -max_pitch), max_pitch)
    psi = _wrap(state[:, 4] + action[:, 1] * big)
    out[:, 3] = theta
    out[:, 4] = psi
    return body_velocity_to_earth(theta, psi, speed, heave)


@dual
def _drift(pos: FloatArray, v_water: FloatArray, current: FloatArray, dt: float) -> FloatArray:
    """``pos + dt (v_water + current)``: the straight segment of one step (or of half a step)."""
    return pos + dt * (v_water + current)


def integrate(
    state: FloatArray,
    action: FloatArray,
    field: CurrentField,
    t: FloatArray,
    dt: float,
    vehicle: Vehicle,
    phase: FloatArray | None = None,
    current: FloatArray | None = None,
) -> FloatArray:
    """Advance N vehicles by one step of ``dt``: the one integrator of the project, eq. (1).

    The action is ``[pitch change, heading change]`` as fractions in [-1, 1] of
    ``vehicle.max_change(dt)``; it is applied first (so the pitch rate is
    ``q = a0 * max_rate`` and the heading rate ``psi' = a1 * max_rate``, which keeps
    ``|r| = |psi' cos theta| <= max_rate``), then the position moves along a straight segment
    with the new attitude's water-relative velocity (eq. 1) plus the current, taken at the
    midpoint of the step (second-order in the current; exact for a uniform current).

    :param state: (N, 5) ``[x, y, z, theta, psi]``.
    :param action: (N, 2) in [-1, 1] (the caller clips).
    :param field: current field.
    :param t: (N,) time at the start of the step, s.
    :param dt: step, s.
    :param vehicle: kinematic limits.
    :param phase: optional per-vehicle current phase (N,) for a :class:`MeanderingJet`.
    :param current: the current at the start positions, ``field.velocity(state[:, :3], t,
        phase)``, when the caller has it already (it is then not evaluated again).
    :return: (N, 5) new state.
    """
    out = np.empty_like(state)
    v_water = _turn(
        state, action, vehicle.max_change(dt), vehicle.max_pitch, vehicle.speed, vehicle.heave, out
    )
    pos = np.ascontiguousarray(state[:, :3])
    c0 = field.velocity(pos, t, phase) if current is None else current
    mid = _drift(pos, v_water, c0, 0.5 * dt)
    c_mid = field.velocity(mid, t + 0.5 * dt, phase)
    out[:, :3] = _drift(pos, v_water, c_mid, dt)
    return out


@dual
def _segment_point(p0: FloatArray, p1: FloatArray, point: FloatArray) -> tuple:
    d = p1 - p0
    d0, d1, d2 = d[:, 0], d[:, 1], d[:, 2]
    dd = d0 * d0 + d1 * d1 + d2 * d2
    r = point - p0
    dot = r[:, 0] * d0 + r[:, 1] * d1 + r[:, 2] * d2
    s = np.where(dd > 0, dot / np.where(dd > 0, dd, 1.0), 0.0)
    s = np.minimum(np.maximum(s, 0.0), 1.0)
    e = point - (p0 + np.expand_dims(s, 1) * d)
    e0, e1, e2 = e[:, 0], e[:, 1], e[:, 2]
    return np.sqrt(e0 * e0 + e1 * e1 + e2 * e2), s


def segment_point_distance(p0: FloatArray, p1: FloatArray, point: FloatArray) -> tuple:
    """Distance from ``point`` to each segment p0 -> p1 and the segment parameter of the closest
    point (0 at p0, 1 at p1): the swept goal test.

    :param p0: (N, 3) segment starts.
    :param p1: (N, 3) segment ends.
    :param point: (3,) or (N, 3).
    :return: ``(distance (N,), s (N,))``.
    """
    p0 = np.ascontiguousarray(p0, dtype=float)
    point = np.array(np.broadcast_to(np.asarray(point, dtype=float), p0.shape))
    return _segment_point(p0, np.ascontiguousarray(p1, dtype=float), point)
