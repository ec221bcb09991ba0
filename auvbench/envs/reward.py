"""The reward of a step: a sum of five named terms, each reported in ``info["reward_terms"]``.

:func:`step_reward` is the reward's one definition (SPEC section 5; docs/paper-notes.md "Reward,
observation and info"); the physics core (:meth:`auvbench.envs.physics.Batch.step`) calls it for
every slot at once. The weights are those of the task's
:class:`~auvbench.envs.tasks.RewardWeights`, read by field name from a one-row structured array
(:func:`reward_weights`), a form that numba compiles (:func:`~auvbench.jit.dual`).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from auvbench.envs.tasks import RewardWeights
from auvbench.jit import dual

FloatArray = NDArray[np.float64]

#: Names of the reward terms, in the order they are summed (the rows of ``terms``).
REWARD_TERMS = ("progress", "success", "collision", "clearance", "time")
#: The fields of :class:`RewardWeights`, as the record :func:`step_reward` reads by name.
WEIGHTS_DTYPE = np.dtype([(f.name, np.float64) for f in dataclasses.fields(RewardWeights)])


def reward_weights(weights: RewardWeights) -> np.ndarray:
    """``weights`` as a one-row structured array of dtype :data:`WEIGHTS_DTYPE` (float64 fields
    named as in :class:`RewardWeights`), the argument of :func:`step_reward`."""
    row = tuple(float(getattr(weights, name)) for name in WEIGHTS_DTYPE.names)
    return np.array([row], dtype=WEIGHTS_DTYPE)


@dual
def step_reward(
    weights: np.ndarray,
    d_prev: FloatArray,
    d: FloatArray,
    clearance: FloatArray,
    success: NDArray[np.bool_],
    collision: NDArray[np.bool_],
    frac: FloatArray,
    dt: float,
    terms: FloatArray,
) -> FloatArray:
    """The reward of one step of every slot, and its named terms.

    With ``w`` the task's :class:`~auvbench.envs.tasks.RewardWeights` (defaults in brackets),
    per slot:

    - ``progress = w.progress * (d_prev - d) + w.progress_log * (log(d_prev + eps) - log(d +
      eps))``, ``eps = w.progress_log_eps`` [1, 1, 0.05 m]: closer to the goal, in metres and in
      log-distance. Potential-based (a telescoping sum over the episode), so circling earns
      nothing; the log part keeps a strong gradient in the last metre, where the goal tolerance is
      won or lost.
    - ``success = w.success`` [+50] on the step that reaches the goal, else 0.
    - ``collision = w.collision`` [-50] on the step that touches an obstacle, else 0.
    - ``clearance = w.clearance * clip(1 - c / w.clearance_distance, 0, 1)`` [-0.1, 0.5 m], with
      ``c`` the signed distance to the nearest obstacle surface at the step's end: ``w.clearance``
      per step at zero clearance, linear to 0 at ``clearance_distance``.
    - ``time = w.time * frac * dt`` [-0.1 per s]: the time travelled (``frac`` < 1 on a last
      step cut at the goal or the contact).

    ``reward = progress + success + collision + clearance + time``, summed in that order
    (:data:`REWARD_TERMS`).

    :param weights: the weights as :func:`reward_weights` packs them (read by name).
    :param d_prev: distance to the goal at the start of the step, (N,), m.
    :param d: distance to the goal at the end of the step, (N,), m.
    :param clearance: signed distance to the nearest obstacle at the end of the step, (N,), m.
    :param success: the step reached the goal, (N,).
    :param collision: the step touched an obstacle, (N,).
    :param frac: fraction of ``dt`` the step took, (N,).
    :param dt: step length, s.
    :param terms: (5, N), overwritten with the terms, rows in the order :data:`REWARD_TERMS`.
    :return: the reward, (N,).
    """
    w = weights[0]
    eps = w["progress_log_eps"]
    near = np.minimum(np.maximum(1.0 - clearance / w["clearance_distance"], 0.0), 1.0)
    terms[0] = w["progress"] * (d_prev - d) + w["progress_log"] * (
        np.log(d_prev + eps) - np.log(d + eps)
    )
    terms[1] = w["success"] * success.astype(np.float64)
    terms[2] = w["collision"] * collision.astype(np.float64)
    terms[3] = w["clearance"] * near
    terms[4] = w["time"] * frac * dt
    return (((terms[0] + terms[1]) + terms[2]) + terms[3]) + terms[4]
