"""A Stable-Baselines3 ``VecEnv`` over the natively batched :class:`AUVVectorEnv`.

SB3 does not take Gymnasium vector envs, so this adapter speaks SB3's ``VecEnv`` protocol
(``reset() -> obs``, ``step_async``/``step_wait``, one info dict per env with
``terminal_observation`` and ``TimeLimit.truncated`` where an episode ended, ``seed``,
``get_attr``/``set_attr``/``env_method``) on top of one :class:`AUVVectorEnv` in ``SAME_STEP``
autoreset mode, through the vector env's public arrays API (:meth:`AUVVectorEnv.step_arrays`,
:meth:`~AUVVectorEnv.observation`, :meth:`~AUVVectorEnv.slot_infos`); the per-env info dicts are
the step-output schema's single-env view (:mod:`auvbench.envs.schema`). It is what
``auvbench train --vec native`` runs; slot i reproduces a ``DummyVecEnv`` of single
:class:`AUVEnv` envs seeded alike (``tests/agents/test_sb3_vec_env.py``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

from auvbench.envs.tasks import Task
from auvbench.envs.vector_env import AUVVectorEnv

#: ``step_infos`` choices: ``"end"`` (full info only where an episode ended) or ``"all"``.
STEP_INFOS = ("end", "all")


class AUVSB3VecEnv(VecEnv):
    """SB3 ``VecEnv`` of ``num_envs`` AUV episodes stepped together by one physics batch.

    Per-env infos follow ``DummyVecEnv``: where an episode ended, the full info dict of its last
    step (the single env's keys, Python scalars, plus ``sonar_ranges``) with
    ``terminal_observation`` (the last observation; the returned one is the new episode's) and
    ``TimeLimit.truncated`` (truncated and not terminated); ``is_success`` is in it, which SB3's
    ``ep_success_buffer`` and ``EvalCallback`` read. For an env whose episode runs on, the info
    is ``{"TimeLimit.truncated": False}`` with ``step_infos="end"`` (the default: building 256
    dicts per step costs more than the physics), or the full dict with ``step_infos="all"``.
    ``reset_infos`` holds the full reset info of each env, as in ``DummyVecEnv``.

    :param task_or_name: a :class:`Task` or a registered task name (``"Clutter"`` or
        ``"auvbench/Clutter-v0"``).
    :param num_envs: number of envs.
    :param seed: seed of the first reset (env i gets ``seed + i``, as ``VecEnv.seed``);
        ``None`` for random.
    :param step_infos: ``"end"`` or ``"all"`` (see above).
    :param sonar_points: also report ``sonar_points`` in the full infos.
    :param episode_seeds: optional ``env index -> seed`` called before every reset of an env
        (see :class:`AUVVectorEnv`).
    :param overrides: task fields to replace.
    """

    def __init__(
        self,
        task_or_name: Task | str = "GNRON",
        num_envs: int = 1,
        seed: int | None = None,
        *,
        step_infos: str = "end",
        sonar_points: bool = False,
        episode_seeds: Callable[[int], int] | None = None,
        **overrides: Any,
    ) -> None:
        if step_infos not in STEP_INFOS:
            raise ValueError(f"step_infos must be one of {STEP_INFOS}, got {step_infos!r}")
        self.vector_env = AUVVectorEnv(
            task_or_name,
            num_envs,
            autoreset_mode=AutoresetMode.SAME_STEP,
            sonar_points=sonar_points,
            episode_seeds=episode_seeds,
            **overrides,
        )
        self.step_infos = step_infos
        super().__init__(
            num_envs,
            self.vector_env.single_observation_space,
            self.vector_env.single_action_space,
        )
        self._actions: np.ndarray | None = None
        if seed is not None:
            self.seed(seed)

    @property
    def task(self) -> Task:
        """The task every env runs."""
        return self.vector_env.task

    # ------------------------------------------------------------------------- VecEnv API

    def reset(self) -> VecEnvObs:
        """Reset every env (with the seeds of the last :meth:`seed` call, used once)."""
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        options = self._options[0] if self._options and self._options[0] else None
        if any(o != self._options[0] for o in self._options):
            raise ValueError("AUVSB3VecEnv takes the same reset options for every env")
        obs, _ = self.vector_env.reset(seed=seeds, options=options)
        self.reset_infos = self.vector_env.slot_infos()
        self._reset_seeds()
        self._reset_options()
        return _contiguous(obs)

    def step_async(self, actions: np.ndarray) -> None:
        """Store the actions of the next :meth:`step_wait`."""
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        """Step every env; ended episodes are reset in the same call.

        :raises ValueError: actions of another shape than ``(num_envs, 2)`` (never reshaped, as
            in :meth:`AUVVectorEnv.step`) or non-finite ones.
        """
        if self._actions is None:
            raise RuntimeError("call step_async() before step_wait()")
        venv = self.vector_env
        out = venv.step_arrays(self._actions)
        self._actions = None
        terminated, truncated = out.terminated, out.truncated
        if self.step_infos == "all":
            infos = venv.slot_infos()
            for info in infos:
                info["TimeLimit.truncated"] = False
        else:
            infos = [{"TimeLimit.truncated": False} for _ in range(self.num_envs)]
        if out.final is not None:
            final = out.final
            fresh = venv.slot_infos(final.slots)
            for j, i in enumerate(final.slots):
                info = final.slot_info(j)
                info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
                info["terminal_observation"] = final.observation(j)
                infos[i] = info
                self.reset_infos[i] = fresh[j]
        obs = _contiguous(venv.observation())
        return obs, out.reward.astype(np.float32), terminated | truncated, infos

    def close(self) -> None:
        """Close the vector env."""
        self.vector_env.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        """No rendering in the batched env (render a slot with ``AUVEnv`` instead)."""
        return [None] * self.num_envs

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The attribute of the vector env (the same for every env), once per index.

        :raises AttributeError: no such attribute.
        """
        value = getattr(self.vector_env, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set an attribute of the vector env; it is shared, so only for all envs at once.

        :raises ValueError: ``indices`` names a strict subset of the envs.
        """
        if sorted(self._get_indices(indices)) != list(range(self.num_envs)):
            raise ValueError("the envs share one vector env: set attributes for all at once")
        setattr(self.vector_env, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs
    ) -> list[Any]:
        """Call a method of the vector env once; its result is returned once per index."""
        result = getattr(self.vector_env, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._get_indices(indices)]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        """No env is wrapped (wrap the VecEnv instead, e.g. ``VecMonitor``)."""
        return [False for _ in self._get_indices(indices)]


def _contiguous(obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Each observation array as its own contiguous array (as ``DummyVecEnv`` returns them)."""
    return {k: np.ascontiguousarray(v) for k, v in obs.items()}
