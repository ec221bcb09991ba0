"""The natively batched environment: N vehicles stepped in one call of the physics core.

:class:`AUVVectorEnv` is a :class:`gymnasium.vector.VectorEnv` over one
:class:`~auvbench.envs.physics.Batch` of N slots, the same core that :class:`AUVEnv` runs with one
slot, so there is no second copy of any equation. Slot i behaves, bit for bit, like
``gymnasium.make(id).reset(seed=seed + i)`` run alone, over whole episodes and autoresets
(``tests/envs/test_vector_env.py``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from auvbench.envs import physics, schema
from auvbench.envs._validate import (
    FieldTypeError,
    ResetNeededError,
    check_action,
    check_options,
    check_type,
)
from auvbench.envs.tasks import Scene, Task, resolve_task
from auvbench.envs.truth import Truth

#: The keys of ``reset(options=...)``.
RESET_OPTIONS = ("reset_mask", "scene", "scenes")


@dataclass(frozen=True)
class FinalStep:
    """The last step of the episodes that ended in a ``SAME_STEP`` step, kept before the slots
    were reset (what ``info["final_obs"]``/``info["final_info"]`` and the SB3 adapter's
    ``terminal_observation`` report)."""

    slots: NDArray[np.int64]
    """The slots whose episode ended, (k,), ascending."""
    observation_rows: NDArray[np.float32]
    """Their last observations as flat float32 rows (k, n_beams + 12)
    (:meth:`~auvbench.envs.physics.Batch.observation_rows`)."""
    info: dict[str, Any]
    """Their last info values, one row per slot of :attr:`slots`, without masks
    (:func:`auvbench.envs.schema.batched`)."""
    sonar_shape: tuple[int, int]
    """The sonar's ``(n_elevation, n_azimuth)``, to split the observation rows."""

    def observation(self, j: int) -> dict[str, np.ndarray]:
        """The last observation of ``slots[j]`` (a Dict observation of views of one row)."""
        return physics.split_observation(self.observation_rows[j], self.sonar_shape)

    def slot_info(self, j: int) -> dict[str, Any]:
        """The last info of ``slots[j]``, as the single env reports it."""
        return schema.slot_view(self.info, j)


@dataclass(frozen=True)
class StepArrays:
    """What :meth:`AUVVectorEnv.step_arrays` returns: the step's arrays, no info dicts built."""

    reward: NDArray[np.float64]
    """(N,) rewards (0 for a slot that a ``NEXT_STEP`` autoreset reset instead of stepping)."""
    terminated: NDArray[np.bool_]
    """(N,) success or collision."""
    truncated: NDArray[np.bool_]
    """(N,) time limit or out of the domain, and not terminated."""
    final: FinalStep | None
    """``SAME_STEP`` mode, where some slots ended: their last step (they are reset already, so
    the env's present state is that of their new episodes); None otherwise."""


class AUVVectorEnv(VectorEnv):
    """N independent episodes of one task, stepped together (the fast path of the benchmark).

    The MDP of every slot is that of :class:`~auvbench.envs.auv_env.AUVEnv` (see its docstring).

    ## Spaces
    ``single_observation_space``/``single_action_space`` are those of the single env;
    ``observation_space`` is their batch (a ``Dict`` of arrays with a leading ``num_envs`` axis),
    ``action_space`` is ``Box(-1, 1, (num_envs, 2), float32)``, and :meth:`step` takes exactly
    that shape (a transposed or flat batch raises ``ValueError``, never reshaped).

    ## Seeding
    As :class:`gymnasium.vector.SyncVectorEnv`: ``reset(seed=s)`` seeds slot i with ``s + i``
    (a list gives one seed per slot, ``None`` keeps each slot's generator). Each slot has its own
    generator (``seeding.np_random``, as ``Env.reset`` makes it), which draws that slot's scenes
    and sonar noise and nothing else, so a slot's episodes do not depend on ``num_envs``.
    ``episode_seeds`` (optional) is called as ``episode_seeds(i)`` before every reset of slot i,
    also the automatic ones; when it returns a seed, the slot is reset with it (the generator is
    made anew from it, after any ``reset(seed=...)``), like a single env wrapped to reseed every
    episode, and ``info["episode_seed"]`` holds it (-1 before the first).

    ## Autoreset
    ``metadata["autoreset_mode"]`` is the mode given (Gymnasium's ``AutoresetMode``):

    * ``NEXT_STEP`` (default, as ``SyncVectorEnv``): the step after a slot's episode ended resets
      it instead of stepping it (reward 0, not terminated, not truncated; its action is ignored;
      its info is the reset info);
    * ``SAME_STEP``: a slot that ends is reset in the same step; the returned observation and
      info are those of the new episode, and the last ones are in ``info["final_obs"]`` (object
      array of observation dicts) and ``info["final_info"]`` (a dict of arrays), with the masks
      ``_final_obs``/``_final_info`` (:meth:`step_arrays` gives them as a :class:`FinalStep`);
    * ``DISABLED``: no automatic reset; reset ended slots with
      ``reset(options={"reset_mask": mask})`` before stepping them again.

    ## Info
    A dict of arrays with a leading ``num_envs`` axis and a ``_key`` mask per key (all True:
    every slot reports every key), as Gymnasium vector envs merge the single envs' infos. Keys:
    those of the single env (:data:`auvbench.envs.schema.INFO_FIELDS`), ``reward_terms`` as a
    dict of arrays; ``sonar_ranges`` (exact ranges, (N, n_el, n_az), m) instead of the
    variable-length ``sonar_points``, which :meth:`~auvbench.envs.sonar.Sonar.hit_points`
    rebuilds from ``state`` and them (pass ``sonar_points=True`` for an object array of them as
    well, at some cost per step). :func:`auvbench.envs.schema.slot_view` turns slot i of it
    into the single env's info dict.

    ## Arrays without infos (for front ends such as the SB3 adapter)
    :meth:`step_arrays` is :meth:`step` without the info dicts: it returns a
    :class:`StepArrays` (rewards, terminated, truncated, and in ``SAME_STEP`` mode the
    :class:`FinalStep` of the slots that ended: their last observation rows and info values).
    After it, :meth:`observation` is the batched observation of the present state and
    :meth:`slot_infos` the single-env info dicts of some or all slots.

    ## Arguments
    ``AUVVectorEnv(task, num_envs, autoreset_mode=..., sonar_points=False, episode_seeds=None,
    **overrides)``, or ``gymnasium.make_vec("auvbench/Clutter-v0", num_envs,
    vectorization_mode="vector_entry_point", **kwargs)``.

    :param task: a :class:`Task` or a registered task name.
    :param num_envs: number of slots N.
    :param autoreset_mode: ``AutoresetMode`` (or its string value).
    :param sonar_points: also report ``info["sonar_points"]`` (object array of (K_i, 3)).
    :param episode_seeds: optional ``slot -> seed`` called before every reset of a slot.
    :param render_mode: only ``None`` (render a slot with ``AUVEnv`` and ``options={"scene"}``).
    :param overrides: task fields to replace (an unknown key raises ``TypeError``).
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        task: Task | str = "GNRON",
        num_envs: int = 1,
        *,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        sonar_points: bool = False,
        episode_seeds: Callable[[int], int] | None = None,
        render_mode: str | None = None,
        **overrides: Any,
    ) -> None:
        task = resolve_task(task, overrides)
        check_type("num_envs", num_envs, int)
        if num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        check_type("sonar_points", sonar_points, bool)
        if episode_seeds is not None and not callable(episode_seeds):
            raise FieldTypeError(
                f"episode_seeds: must be callable or None, got {type(episode_seeds).__name__}"
            )
        if render_mode is not None:
            raise ValueError(
                f"AUVVectorEnv does not render; render_mode must be None, got {render_mode!r}"
            )
        self.task = task
        self.num_envs = int(num_envs)
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
        self.render_mode = None
        self.sonar_points = bool(sonar_points)
        self.episode_seeds = episode_seeds
        self.single_observation_space = physics.observation_space(task)
        self.single_action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.batch = physics.Batch(task, self.num_envs)
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._slot_seeds: list[int | None] = [None] * self.num_envs
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._ended = np.zeros(self.num_envs, dtype=bool)
        self._started = False

    # ---------------------------------------------------------------------------------- API

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Reset every slot (or those of ``options["reset_mask"]``).

        :param seed: ``None``, an int (slot i gets ``seed + i``) or one seed (or None) per slot.
        :param options: ``{"reset_mask": (N,) bool}`` resets only those slots (the others keep
            running); ``{"scene": Scene}`` starts every reset slot on that scene;
            ``{"scenes": [Scene | None] * N}`` starts each reset slot on its own scene (None:
            drawn from the slot's generator; slots not reset ignore theirs).
        :return: the batched observation and info.
        :raises ValueError: an unknown option, a bad mask, a scene outside the domain box, both
            ``scene`` and ``scenes``, or ``scenes`` of another length than N.
        :raises FieldTypeError: ``options["scene"]`` (or an entry of ``scenes``) is not a
            :class:`Scene`.
        """
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, int | np.integer):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed must be an int or {n} seeds, got {len(seeds)}")
        options = check_options(options, RESET_OPTIONS)
        per_slot = self._slot_scenes(options)
        mask = options.get("reset_mask")
        if mask is None:
            slots = np.arange(n)
        else:
            mask = np.asarray(mask)
            if mask.shape != (n,) or mask.dtype != np.bool_:
                raise ValueError(f"options['reset_mask'] must be a bool array of shape ({n},)")
            slots = np.flatnonzero(mask)
            if not self._started and len(slots) < n:
                raise RuntimeError("the first reset must reset every slot")
        for i in slots:
            if seeds[i] is not None:
                self._rngs[i], self._slot_seeds[i] = seeding.np_random(seeds[i])
        self._reset_slots(slots, per_slot)
        if self.episode_seeds is None:
            for i in slots:
                self.batch.episode_seed[i] = -1 if seeds[i] is None else int(seeds[i])
        self._started = True
        self._autoreset[slots] = False
        self._ended[slots] = False
        return self.observation(), schema.with_masks(self._info_values())

    def step(
        self, actions: np.ndarray
    ) -> tuple[
        dict[str, np.ndarray], NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], dict
    ]:
        """Step every slot with its action (N, 2), autoresetting as ``autoreset_mode`` says."""
        out = self.step_arrays(actions)
        infos: dict[str, Any] = {}
        if out.final is not None:
            final, n = out.final, self.num_envs
            done = np.zeros(n, dtype=bool)
            done[final.slots] = True
            final_obs = np.full(n, None, dtype=object)
            for j, i in enumerate(final.slots):
                final_obs[i] = final.observation(j)
            infos["final_obs"], infos["_final_obs"] = final_obs, done.copy()
            infos["final_info"] = schema.expand(final.info, final.slots, n)
            infos["_final_info"] = done.copy()
        obs = self.observation()
        infos.update(schema.with_masks(self._info_values()))
        return obs, out.reward, out.terminated, out.truncated, infos

    def step_arrays(self, actions: np.ndarray) -> StepArrays:
        """:meth:`step` without building the info dicts: the physics and the autoresets.

        Read the new state with :meth:`observation` and :meth:`slot_infos` afterwards.

        :param actions: (N, 2), finite (out-of-range values are clipped).
        :return: the rewards, terminated, truncated, and in ``SAME_STEP`` mode the last step of
            the slots that ended (:class:`StepArrays`).
        :raises ResetNeededError: before the first :meth:`reset`, or (``DISABLED``) a slot
            whose episode ended and was not reset.
        :raises ValueError: actions of another shape than (N, 2), or non-finite ones.
        """
        if not self._started:
            raise ResetNeededError("step() called before reset(); call reset() first")
        mode = self.autoreset_mode
        if mode == AutoresetMode.DISABLED and self._ended.any():
            raise ResetNeededError(
                f"step() called after the episodes of slots {np.flatnonzero(self._ended).tolist()}"
                " ended; reset them with reset(options={'reset_mask': ...}) first "
                "(autoreset_mode DISABLED)"
            )
        actions = check_action("actions", actions, (self.num_envs, 2))
        pending = np.flatnonzero(self._autoreset) if mode == AutoresetMode.NEXT_STEP else ()
        skip = None
        if len(pending):
            skip = self._autoreset.copy()
            actions = actions.copy()
            actions[skip] = 0.0  # ignored, as SyncVectorEnv ignores them
        result = self.batch.step(actions, skip)
        reward = result.reward
        terminated, truncated = result.terminated, result.truncated
        if len(pending):
            self._reset_slots(pending)
            reward[pending] = 0.0
            terminated[pending] = False
            truncated[pending] = False
        done = terminated | truncated
        final = None
        if mode == AutoresetMode.SAME_STEP and done.any():
            ended = np.flatnonzero(done)
            final = FinalStep(
                slots=ended,
                observation_rows=self.batch.observation_rows()[ended],
                info=self._info_values(ended),
                sonar_shape=self.task.sonar.shape,
            )
            self._reset_slots(ended)
        self._autoreset = done
        if mode == AutoresetMode.DISABLED:
            self._ended = done.copy()
        return StepArrays(reward, terminated, truncated, final)

    def observation(self) -> dict[str, np.ndarray]:
        """The batched observation of the present state (views of one fresh float32 array)."""
        return physics.split_observation(self.batch.observation_rows(), self.task.sonar.shape)

    def slot_infos(self, rows: Sequence[int] | NDArray[np.int64] | None = None) -> list[dict]:
        """The info of each slot of ``rows`` (default: every slot) at the present state, as the
        single env reports it (Python scalars, arrays of their own), with this env's optional
        keys (``sonar_points``, ``episode_seed``)."""
        rows = None if rows is None else np.asarray(rows, dtype=np.int64)
        values = self._info_values(rows)
        return [schema.slot_view(values, k) for k in range(len(values["success"]))]

    def truth(self) -> Truth:
        """The privileged state of every slot now, for scripted planners
        (:class:`~auvbench.envs.rollout.Truth`; ``seeds`` are the episodes' reset seeds, -1 for
        an automatic reset without one).

        :raises ResetNeededError: before the first :meth:`reset`.
        """
        if not self._started:
            raise ResetNeededError("truth() called before reset(); call reset() first")
        return self.batch.truth()

    def set_goal_tolerance(self, tolerance: float) -> None:
        """Judge success with ``tolerance`` (m) from now on, in every slot (a goal-tolerance
        curriculum). Unlike ``AUVEnv.set_task``, which waits for the next reset, the slots share
        one task, so running episodes switch at once too."""
        check_type("tolerance", tolerance, float)
        task = self.task.replace(goal_tolerance=float(tolerance))
        self.task = self.batch.task = task

    def close_extras(self, **kwargs: Any) -> None:
        """Nothing to release."""

    # ------------------------------------------------------------------------------ helpers

    @property
    def np_random_seed(self) -> tuple[int | None, ...]:
        """The seed of each slot's generator (None where it was never seeded)."""
        return tuple(self._slot_seeds)

    def _slot_scenes(self, options: dict[str, Any]) -> list[Scene | None]:
        """The scene of each slot that ``options`` gives (``scene`` or ``scenes``; None: the
        slot draws its own), each checked against the task."""
        n, scene, scenes = self.num_envs, options.get("scene"), options.get("scenes")
        if scene is not None and scenes is not None:
            raise ValueError("options: give 'scene' (every slot) or 'scenes' (per slot), not both")
        if scene is not None:
            return [self.task.check_scene(scene, "options['scene']")] * n
        if scenes is None:
            return [None] * n
        if isinstance(scenes, str | bytes) or len(scenes) != n:
            raise ValueError(f"options['scenes'] must hold {n} entries (a Scene or None per slot)")
        return [
            None if sc is None else self.task.check_scene(sc, f"options['scenes'][{i}]")
            for i, sc in enumerate(scenes)
        ]

    def _reset_slots(
        self, slots: NDArray[np.int64], per_slot: Sequence[Scene | None] | None = None
    ) -> None:
        """Start new episodes in ``slots``: each on its scene of ``per_slot``, or one drawn
        from the slot's generator where that is None (or ``per_slot`` is)."""
        if len(slots) == 0:
            return
        scenes, rngs = [], []
        for i in slots:
            s = None if self.episode_seeds is None else self.episode_seeds(int(i))
            if s is not None:
                self._rngs[i], self._slot_seeds[i] = seeding.np_random(int(s))
                self.batch.episode_seed[i] = int(s)
            elif self.episode_seeds is None:
                self.batch.episode_seed[i] = -1  # reset() sets the seeds it was given afterwards
            if self._rngs[i] is None:
                self._rngs[i], self._slot_seeds[i] = seeding.np_random()
            rng = self._rngs[i]
            given = None if per_slot is None else per_slot[i]
            scenes.append(given if given is not None else self.task.sample(rng))
            rngs.append(rng)
        self.batch.reset_slots(np.asarray(slots, dtype=np.int64), scenes, rngs)

    @property
    def info_fields(self) -> tuple[schema.InfoField, ...]:
        """The keys this env reports: :data:`~auvbench.envs.schema.INFO_FIELDS`, then
        ``sonar_points`` (with ``sonar_points``) and ``episode_seed`` (with ``episode_seeds``)."""
        optional = []
        if self.sonar_points:
            optional.append("sonar_points")
        if self.episode_seeds is not None:
            optional.append("episode_seed")
        return schema.fields(optional)

    def _info_values(self, rows: NDArray[np.int64] | None = None) -> dict[str, Any]:
        """The info values of the present state, one row per slot of ``rows`` (default: all),
        without masks (:func:`auvbench.envs.schema.batched`)."""
        return schema.batched(self.batch, rows, self.info_fields)
