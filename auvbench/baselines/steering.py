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
    state: FloatArray,
    direction: FloatArray,
    max_change: float | FloatArray,
    max_pitch: float | FloatArray,
) -> FloatArray:
    """Action that turns the vehicle towards ``direction`` as fast as the rate limits allow.

    The pitch and heading errors (heading wrapped to [-pi, pi)) are divided by the largest
    change per step and clipped to [-1, 1]; the pitch target is clipped to the pitch limit.
    Every operation is elementwise, so row i of N rows is, bit for bit, what row i alone gives.

    :param state: (N, 5) ``[x, y, z, theta, psi]``.
    :param direction: (N, 3) desired water-relative direction in the earth frame.
    :param max_change: largest pitch or heading change per step, rad (one, or (N,) per row).
    :param max_pitch: pitch limit, rad (one, or (N,) per row).
    :return: (N, 2) action in [-1, 1].
    """
    state = np.atleast_2d(state)
    theta_d, psi_d = direction_to_attitude(direction)
    out = np.empty((len(theta_d), 2))
    # np.minimum(np.maximum(x, lo), hi) is np.clip, element for element, without its overhead
    out[:, 0] = np.minimum(np.maximum(theta_d, np.negative(max_pitch)), max_pitch) - state[:, 3]
    out[:, 1] = wrap_angle(psi_d - state[:, 4])
    out /= np.reshape(max_change, (-1, 1))
    return np.minimum(np.maximum(out, -1.0, out=out), 1.0, out=out)
