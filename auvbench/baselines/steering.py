"""The shared steering law: a desired earth-frame direction of travel -> the env's action."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from auvbench.envs.kinematics import wrap_angle

FloatArray = NDArray[np.float64]


def direction_to_attitude(direction: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Pitch and heading (rad) that point the body x axis along ``direction`` (N, 3), z down."""
    d = np.atleast_2d(np.asarray(direction, dtype=float))
    return np.arctan2(-d[:, 2], np.hypot(d[:, 0], d[:, 1])), np.arctan2(d[:, 1], d[:, 0])


def steering_action(
    state: FloatArray, direction: FloatArray, max_change: float, max_pitch: float
) -> FloatArray:
    """Action that turns the vehicle towards ``direction`` as fast as the rate limits allow.

    The pitch and heading errors (heading wrapped to [-pi, pi)) are divided by the largest
    change per step and clipped to [-1, 1]; the pitch target is clipped to the pitch limit.

    :param state: (N, 5) ``[x, y, z, theta, psi]``.
    :param direction: (N, 3) desired water-relative direction in the earth frame.
    :param max_change: largest pitch or heading change per step, rad.
    :param max_pitch: pitch limit, rad.
    :return: (N, 2) action in [-1, 1].
    """
    state = np.atleast_2d(state)
    theta_d, psi_d = direction_to_attitude(direction)
    theta_d = np.clip(theta_d, -max_pitch, max_pitch)
    d_theta = theta_d - state[:, 3]
    d_psi = wrap_angle(psi_d - state[:, 4])
    return np.clip(np.stack([d_theta, d_psi], axis=1) / max_change, -1.0, 1.0)
