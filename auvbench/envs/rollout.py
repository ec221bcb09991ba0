"""One episode loop for every caller: :func:`rollout` runs a policy on N vehicles at once.

Evaluation, ``auvbench plan``, ``auvbench demo``, the reference planner's flights of its
candidate paths (``auvbench.baselines.reference.refine.simulate``) and the tests all run episodes
through :func:`rollout`; there is no second episode loop in the package.

The policy protocol is Stable-Baselines3's ``predict``::

    actions, state = policy.predict(observation, state, episode_start, deterministic)

with a batched Dict observation (leading axis N), the recurrent ``state`` it returned last time,
and ``episode_start`` (N,) marking the slots whose episode starts with this observation. Any SB3
model (PPO, SAC, TD3, A2C, sb3-contrib's RecurrentPPO) and any object with such a ``predict``
work without subclassing. A policy whose attribute ``uses_truth`` is true (the scripted
planners) is also given ``truth=`` a :class:`Truth`: the privileged state that the paper's
planners read (true pose, current at the vehicle, exact and measured sonar ranges, the scene and
the episode seed), typed and documented here rather than passed in a free ``info`` dict.

N vehicles run in one :class:`~auvbench.envs.vector_env.AUVVectorEnv` (``autoreset_mode``
``DISABLED``): each slot plays the seeds given to it in turn, and slot i of a vector env equals
the single env on the same seed bit for bit, so a rollout's episodes do not depend on N
(``tests/envs/test_rollout.py``). A single env (``gymnasium.make(...)``, wrappers included) is
run one episode after another through its own ``reset``/``step``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray

from auvbench.envs import schema
from auvbench.envs._validate import FieldTypeError
from auvbench.envs.auv_env import AUVEnv
from auvbench.envs.tasks import Scene, Task
from auvbench.envs.truth import Truth, VehicleTruth
from auvbench.envs.vector_env import AUVVectorEnv

__all__ = ["Episode", "Policy", "Truth", "VehicleTruth", "rollout"]

FloatArray = NDArray[np.float64]


@runtime_checkable
class Policy(Protocol):
    """What :func:`rollout` runs: SB3's ``predict`` on batched observations."""

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]:
        """``(actions (N, 2), next recurrent state or None)``."""
        ...


@dataclass
class Episode:
    """One finished episode of a rollout."""

    seed: int
    """Its reset seed."""
    scene: Scene
    """Its scene."""
    info: dict[str, Any]
    """The env's last ``info`` (the single env's keys; arrays of one vehicle)."""
    terminated: bool
    """Ended by success or collision."""
    truncated: bool
    """Ended by the time limit or by leaving the domain."""
    ret: float
    """Sum of the rewards."""
    steps: int
    """Steps taken."""
    compute_s: float
    """Seconds the policy spent on this vehicle (a batched call's time shared by its vehicles)."""
    positions: FloatArray = field(repr=False)
    """(steps + 1, 3) positions, m."""
    attitudes: FloatArray = field(repr=False)
    """(steps + 1, 2) ``[theta, psi]``, rad."""
    times: FloatArray = field(repr=False)
    """(steps + 1,) episode times, s."""
    closest: FloatArray = field(repr=False)
    """(steps + 1,) closest approach to the goal so far (swept), m."""
    record: dict[str, Any] = field(default_factory=dict, repr=False)
    """What the policy reported of the episode (``policy.episode_record(slot)``, if it has one:
    e.g. ``vs_infeasible_steps``, the reference planner's plan), JSON data."""


class _Trace:
    """The growing record of one slot's episode."""

    def __init__(self, seed: int, scene: Scene, info: dict[str, Any], state: FloatArray) -> None:
        self.seed, self.scene = seed, scene
        self.positions = [state[:3].copy()]
        self.attitudes = [state[3:].copy()]
        self.times = [float(info["time"])]
        self.closest = [float(info["closest_approach"])]
        self.ret, self.compute = 0.0, 0.0

    def add(self, state: FloatArray, t: float, closest: float, reward: float) -> None:
        self.positions.append(state[:3].copy())
        self.attitudes.append(state[3:].copy())
        self.times.append(t)
        self.closest.append(closest)
        self.ret += float(reward)

    def finish(
        self, info: dict[str, Any], terminated: bool, truncated: bool, record: dict[str, Any]
    ) -> Episode:
        return Episode(
            seed=self.seed,
            scene=self.scene,
            info=info,
            terminated=terminated,
            truncated=truncated,
            ret=self.ret,
            steps=len(self.times) - 1,
            compute_s=self.compute,
            positions=np.asarray(self.positions),
            attitudes=np.asarray(self.attitudes),
            times=np.asarray(self.times),
            closest=np.asarray(self.closest),
            record=record,
        )


def _slot_info(infos: dict[str, Any], i: int) -> dict[str, Any]:
    """Slot ``i`` of a vector env's info (the single env's form, :func:`schema.slot_view`)."""
    return schema.slot_view(infos, i)


class _Driver:
    """N slots of a vector env, or one of a single env, behind one interface."""

    n: int

    def start(
        self, slots: NDArray[np.int64], seeds: Sequence[int], scenes: Sequence[Scene] | None
    ) -> None:
        """Reset ``slots`` with ``seeds`` (and ``scenes``, if given; the first call resets every
        slot)."""
        raise NotImplementedError

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(reward, terminated, truncated)``, each (N,)."""
        raise NotImplementedError

    obs: dict[str, np.ndarray]
    truth: Truth
    infos: list[dict[str, Any]] | dict[str, Any]

    def info(self, i: int) -> dict[str, Any]:
        raise NotImplementedError


class _VectorDriver(_Driver):
    def __init__(self, venv: Any) -> None:
        if venv.autoreset_mode != AutoresetMode.DISABLED:
            raise ValueError(
                "rollout needs an AUVVectorEnv with autoreset_mode=DISABLED (it resets each "
                f"slot with the next seed itself), got {venv.autoreset_mode}"
            )
        self.venv, self.n = venv, venv.num_envs
        self.started = False

    def start(
        self, slots: NDArray[np.int64], seeds: Sequence[int], scenes: Sequence[Scene] | None
    ) -> None:
        # one reset: each slot its seed, and its scene if given (the env's "scenes" option)
        per_slot: list[int | None] = [None] * self.n
        mask = np.zeros(self.n, dtype=bool)
        slot_scenes: list[Scene | None] = [None] * self.n
        for j in range(len(slots)):
            per_slot[int(slots[j])] = int(seeds[j])
            mask[slots[j]] = True
            if scenes is not None:
                slot_scenes[int(slots[j])] = scenes[j]
        options: dict[str, Any] = {} if scenes is None else {"scenes": slot_scenes}
        if self.started or not mask.all():
            options["reset_mask"] = mask
        self.obs, self.infos = self.venv.reset(seed=per_slot, options=options)
        self.started = True
        self.truth = self.venv.truth()

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        self.obs, reward, terminated, truncated, self.infos = self.venv.step(actions)
        self.truth = self.venv.truth()
        return reward, terminated, truncated

    def info(self, i: int) -> dict[str, Any]:
        return _slot_info(self.infos, i)  # type: ignore[arg-type]


class _SingleDriver(_Driver):
    def __init__(self, env: gym.Env) -> None:
        self.env, self.n = env, 1
        self.core = env.unwrapped

    def start(
        self, slots: NDArray[np.int64], seeds: Sequence[int], scenes: Sequence[Scene] | None
    ) -> None:
        options = None if scenes is None else {"scene": scenes[0]}
        obs, info = self.env.reset(seed=int(seeds[0]), options=options)
        self._set(obs, info)

    def _set(self, obs: Any, info: dict[str, Any]) -> None:
        self.obs = (
            {k: np.asarray(v)[None] for k, v in obs.items()}
            if isinstance(obs, dict)
            else (np.asarray(obs)[None])
        )
        self.infos = info
        self.truth = self.core.truth()

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        obs, reward, terminated, truncated, info = self.env.step(np.asarray(actions)[0])
        self._set(obs, info)
        return np.array([reward]), np.array([terminated]), np.array([truncated])

    def info(self, i: int) -> dict[str, Any]:
        return dict(self.infos)  # type: ignore[arg-type]


def _driver(env: Any, task_kwargs: dict[str, Any], num_envs: int) -> tuple[_Driver, Any]:
    """The driver for ``env`` and the env to close afterwards (``None``: the caller's)."""
    if isinstance(env, AUVVectorEnv):
        return _VectorDriver(env), None
    if isinstance(env, gym.Env):
        if not isinstance(env.unwrapped, AUVEnv):
            raise FieldTypeError(f"env: not an auvbench env ({type(env.unwrapped).__name__})")
        return _SingleDriver(env), None
    if isinstance(env, str | Task):
        venv = AUVVectorEnv(env, num_envs, autoreset_mode=AutoresetMode.DISABLED, **task_kwargs)
        return _VectorDriver(venv), venv
    raise FieldTypeError(
        f"env: expected an auvbench env, an AUVVectorEnv, a task or a task id, got "
        f"{type(env).__name__}"
    )


def rollout(
    policy: Policy,
    env: Any,
    seeds: Sequence[int],
    *,
    deterministic: bool = True,
    num_envs: int = 16,
    max_steps: int | None = None,
    scenes: Sequence[Scene] | None = None,
    on_episode: Callable[[Episode], None] | None = None,
    **overrides: Any,
) -> list[Episode]:
    """Run one episode of ``policy`` per seed and return them, in the order of ``seeds``.

    :param policy: anything with SB3's ``predict`` (see the module docstring); a policy with
        ``uses_truth`` gets ``truth=`` too, and one with ``episode_record(slot)`` is asked for
        each episode's record when it ends.
    :param env: an :class:`~auvbench.envs.vector_env.AUVVectorEnv` with ``autoreset_mode``
        ``DISABLED`` (its N slots run at once), a single auvbench env (``gymnasium.make``, with
        any wrappers; one episode at a time), or a task / task id (a vector env of
        ``min(num_envs, len(seeds))`` slots is made with ``overrides`` and closed afterwards).
    :param seeds: one reset seed per episode (e.g. ``EVAL_SEEDS``).
    :param deterministic: passed to ``predict``.
    :param num_envs: slots of the vector env made from a task id.
    :param max_steps: cut every episode after this many steps (then ``truncated``; default: the
        env's own ends only).
    :param scenes: one scene per seed to start instead of the one the seed draws (the seed still
        seeds the slot's generator, e.g. the sonar noise).
    :param on_episode: called with each episode as it ends (in the order they end, e.g. to
        advance a progress bar).
    :param overrides: task fields, with a task id only.
    :return: the episodes, ``episodes[k]`` reset with ``seeds[k]``.
    :raises FieldTypeError: ``env`` is not an auvbench env; ``ValueError``: a vector env that
        autoresets, overrides with an env object, no seeds.
    """
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds: no episode seeds given")
    if overrides and not isinstance(env, str | Task):
        raise ValueError("task overrides are only taken with a task id (the env is built)")
    if scenes is not None and len(scenes) != len(seeds):
        raise ValueError(f"scenes: {len(scenes)} given for {len(seeds)} seeds")
    if max_steps is not None and (isinstance(max_steps, bool) or int(max_steps) < 1):
        raise ValueError(f"max_steps must be a positive integer or None, got {max_steps!r}")
    driver, owned = _driver(env, overrides, max(1, min(int(num_envs), len(seeds))))
    plan = _Plan(seeds, None if scenes is None else list(scenes), max_steps, on_episode)
    try:
        return _run(policy, driver, plan, deterministic)
    finally:
        if owned is not None:
            owned.close()


@dataclass
class _Plan:
    """What a rollout plays: seeds (and optional scenes) in order, a step cap, and whom to tell
    when an episode ends."""

    seeds: list[int]
    scenes: list[Scene] | None
    max_steps: int | None
    on_episode: Callable[[Episode], None] | None = None

    def start(self, driver: _Driver, slots: NDArray[np.int64], episodes: np.ndarray) -> None:
        """Start episode ``episodes[j]`` in slot ``slots[j]`` (-1: idle, a repeat of the
        first)."""
        ks = [max(int(k), 0) for k in episodes]
        driver.start(slots, [self.seeds[k] for k in ks], None if self.scenes is None else [
            self.scenes[k] for k in ks
        ])  # fmt: skip


def _run(policy: Policy, driver: _Driver, plan: _Plan, deterministic: bool) -> list[Episode]:
    """Play the plan's seeds on the driver's slots: each slot takes the next seed when its
    episode ends; a slot with no seed left idles on a repeat of the first seed, unrecorded."""
    n, seeds = driver.n, plan.seeds
    uses_truth = bool(getattr(policy, "uses_truth", False))
    recorder = getattr(policy, "episode_record", None)
    queue = iter(range(len(seeds)))
    playing = np.array([next(queue, -1) for _ in range(n)])  # episode index per slot, -1 idle
    plan.start(driver, np.arange(n), playing)
    check = getattr(policy, "check_task", None)
    if check is not None:  # e.g. a PPO agent refuses a task with other observations
        check(driver.truth.task)
    traces = [_start_trace(driver, i, seeds, k) for i, k in enumerate(playing)]
    out: list[Episode | None] = [None] * len(seeds)
    starts, state = np.ones(n, dtype=bool), None
    while (playing >= 0).any():
        kwargs = {"truth": _with_active(driver.truth, playing >= 0)} if uses_truth else {}
        t0 = time.perf_counter()
        actions, state = policy.predict(driver.obs, state, starts, deterministic, **kwargs)
        spent = time.perf_counter() - t0
        active = np.flatnonzero(playing >= 0)
        reward, terminated, truncated = driver.step(np.asarray(actions).reshape(n, 2))
        truth, infos = driver.truth, driver.infos
        for i in active:
            traces[i].compute += spent / len(active)
            traces[i].add(truth.state[i], float(truth.time[i]), _closest(infos, i), reward[i])
        if plan.max_steps is not None:
            cut = np.array([t is not None and len(t.times) > plan.max_steps for t in traces])
            truncated = truncated | (cut & ~terminated)
        ended = np.flatnonzero(terminated | truncated)
        for i in ended:
            if playing[i] >= 0:
                record = dict(recorder(int(i)) or {}) if recorder is not None else {}
                episode = traces[i].finish(
                    driver.info(int(i)), bool(terminated[i]), bool(truncated[i]), record
                )
                out[playing[i]] = episode
                if plan.on_episode is not None:
                    plan.on_episode(episode)
            playing[i] = next(queue, -1)
        starts = np.zeros(n, dtype=bool)
        if len(ended) and (playing >= 0).any():
            plan.start(driver, ended, playing[ended])
            starts[ended] = True
            for i in ended:
                traces[i] = _start_trace(driver, int(i), seeds, playing[i])
    return [e for e in out if e is not None]


def _with_active(truth: Truth, active: NDArray[np.bool_]) -> Truth:
    """``truth`` with :attr:`Truth.active` set where some slot idles (as it is where none
    does)."""
    return truth if active.all() else replace(truth, active=active)


def _closest(infos: Any, i: int) -> float:
    value = infos["closest_approach"]
    return float(value if np.ndim(value) == 0 else value[i])


def _start_trace(driver: _Driver, i: int, seeds: list[int], k: int) -> _Trace | None:
    """The trace of slot ``i`` starting episode ``k`` (``None`` for an idle slot)."""
    if k < 0:
        return None
    truth = driver.truth
    return _Trace(seeds[k], truth.scenes[i], driver.info(i), truth.state[i])
