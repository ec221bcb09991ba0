"""The seeds of training and evaluation episodes: training episodes on fresh seeds below
:data:`~auvbench.envs.tasks.TRAIN_SEED_LIMIT`, evaluation episodes on a fixed list, in order.

Training episodes reset with seeds drawn by :class:`TrainSeeds` from a generator keyed on the run
seed, the env's rank and the step count at which the (re)started training began; every one is
below ``TRAIN_SEED_LIMIT``, so none is an evaluation or validation seed.
:class:`NativeTrainSeeds` draws the same seeds for the batched native env. An evaluation env
resets with a fixed list of seeds, in order, rewound before every evaluation (:class:`EvalSeeds`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from auvbench.envs.tasks import EVAL_SEEDS, TRAIN_SEED_LIMIT

_EVAL_SEED_SET = frozenset(EVAL_SEEDS)


def draw_train_seed(rng: np.random.Generator) -> int:
    """One training episode seed, uniform in ``[0, TRAIN_SEED_LIMIT)`` (so never an evaluation
    or validation seed)."""
    episode_seed = int(rng.integers(0, TRAIN_SEED_LIMIT))
    if episode_seed in _EVAL_SEED_SET:  # impossible with the fixed lists; kept as a guard
        raise RuntimeError(f"training seed {episode_seed} is an evaluation seed")
    return episode_seed


class TrainSeeds(gym.Wrapper):
    """Resets the wrapped env with a fresh training seed every episode.

    Seeds are drawn from this wrapper's own generator, uniformly in ``[0, TRAIN_SEED_LIMIT)``, so a
    training episode is never an evaluation episode. A seed passed to ``reset`` (SB3 passes
    ``run_seed + rank`` once, at the start) re-keys the generator instead of being used directly.
    Each step's ``info["episode_seed"]`` is the seed of the running episode.

    :param env: the env to wrap.
    :param entropy: integers that key the generator (run seed, rank, resume step).
    """

    def __init__(self, env: gym.Env, entropy: Sequence[int]) -> None:
        super().__init__(env)
        self._entropy = tuple(int(e) for e in entropy)
        self._rng = np.random.default_rng(np.random.SeedSequence(self._entropy))
        self.episode_seed: int | None = None

    def set_salt(self, salt: int) -> None:
        """Re-key the generator with ``salt`` as its last entropy integer (the step count a
        training session starts at), as a wrapper made with that salt is keyed."""
        self._entropy = (*self._entropy[:-1], int(salt))
        self._rng = np.random.default_rng(np.random.SeedSequence(self._entropy))

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Start an episode with the next training seed."""
        if seed is not None:
            self._rng = np.random.default_rng(np.random.SeedSequence((*self._entropy, int(seed))))
        episode_seed = draw_train_seed(self._rng)
        self.episode_seed = episode_seed
        obs, info = self.env.reset(seed=episode_seed, options=options)
        info["episode_seed"] = episode_seed
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Step the env and tag ``info`` with the episode's seed."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["episode_seed"] = self.episode_seed
        return obs, reward, terminated, truncated, info


def session_seed(seed: int, steps: int) -> int:
    """The seed of Python's, NumPy's and torch's global generators (and the action space) in
    the training session that starts at ``steps``
    (:func:`auvbench.agents.checkpoint.start_session`): a function of the run seed and the step
    count only, so an uninterrupted run and one resumed at ``steps`` draw the same numbers from
    there on."""
    return int(np.random.SeedSequence((int(seed), int(steps))).generate_state(1)[0] >> 1)


class EvalSeeds(gym.Wrapper):
    """Resets the wrapped env with ``seeds`` in order (cycling); :meth:`rewind` starts over.

    SB3's ``evaluate_policy`` resets without seeds, so the episodes of an evaluation are the
    evaluation seeds only if the env supplies them itself.

    :param env: the env to wrap.
    :param seeds: the seeds, e.g. ``EVAL_SEEDS[:n]``.
    """

    def __init__(self, env: gym.Env, seeds: Sequence[int]) -> None:
        super().__init__(env)
        if not seeds:
            raise ValueError("EvalSeeds needs at least one seed")
        self.seeds = tuple(int(s) for s in seeds)
        self._next = 0
        self.episode_seed: int | None = None

    def rewind(self) -> None:
        """The next reset uses ``seeds[0]``."""
        self._next = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Start an episode with the next seed of the list (a passed ``seed`` is ignored)."""
        self.episode_seed = self.seeds[self._next % len(self.seeds)]
        self._next += 1
        obs, info = self.env.reset(seed=self.episode_seed, options=options)
        info["episode_seed"] = self.episode_seed
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Step the env and tag ``info`` with the episode's seed."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["episode_seed"] = self.episode_seed
        return obs, reward, terminated, truncated, info


class NativeTrainSeeds:
    """The training seeds of :class:`TrainSeeds` for a native vector env: ``draw(i)`` is the
    seed of env ``i``'s next episode, from the generator that ``TrainSeeds`` of rank ``i`` uses
    after SB3 seeds the envs (``run_seed + rank`` at the first reset), so ``--vec native`` trains
    on the very episodes of ``--vec dummy``.

    :param seed: the run seed.
    :param n_envs: number of envs.
    :param salt: the step count a resumed run starts at.
    """

    def __init__(self, seed: int, n_envs: int, salt: int = 0) -> None:
        self._rngs = [
            np.random.default_rng(np.random.SeedSequence((seed, rank, salt, seed + rank)))
            for rank in range(n_envs)
        ]

    def __call__(self, i: int) -> int:
        return draw_train_seed(self._rngs[i])


class NativeEvalSeeds:
    """The evaluation seeds of :class:`EvalSeeds` for a native vector env: slot ``i`` resets
    with ``chunks[i]`` in order (cycling), as an ``EvalSeeds`` env of that chunk does;
    :meth:`rewind` starts every slot over.

    :param chunks: the seeds of each slot (:func:`~auvbench.agents.venvs.eval_seed_chunks`).
    """

    def __init__(self, chunks: Sequence[Sequence[int]]) -> None:
        if not chunks or not all(chunks):
            raise ValueError("NativeEvalSeeds needs at least one seed per slot")
        self.chunks = tuple(tuple(int(s) for s in c) for c in chunks)
        self._next = [0] * len(self.chunks)

    def rewind(self) -> None:
        """The next reset of every slot uses its first seed."""
        self._next = [0] * len(self.chunks)

    def __call__(self, i: int) -> int:
        chunk = self.chunks[i]
        seed = chunk[self._next[i] % len(chunk)]
        self._next[i] += 1
        return seed
