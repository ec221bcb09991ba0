"""A trained agent (PPO, SAC, TD3, RecurrentPPO, or any SB3 model) as a policy of the one rollout
(SB3's ``predict``), like the planners."""

from __future__ import annotations

import json
import pickle
import sys
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from auvbench.agents.safe_io import (
    MANIFEST_FILE,
    ObsNormalizer,
    SafeFormatError,
    UntrustedPickleError,
    load_safe,
    spaces_equal,
)
from auvbench.envs import physics
from auvbench.envs.tasks import Scene, Task

#: Deterministic actions are computed on blocks of this many rows (the last padded): a float32
#: matmul's rounding depends on the number of rows, so without it a vehicle's action would depend
#: on how many vehicles are evaluated with it; with it, N vehicles act exactly as N single envs.
BLOCK_ROWS = 64


class AgentPlanner:
    """A learned policy that reads only the observation (normalised as in training) and acts:
    PPO, SAC, TD3 or RecurrentPPO (whose LSTM state is carried per vehicle by the rollout and
    reset where an episode starts). ``PPOPlanner`` is the same class (its first name).

    Load from a safe agent folder (:mod:`auvbench.agents.safe_io`; nothing is unpickled; the
    folder says its algorithm)::

        planner = AgentPlanner("runs/UTrap__sac__3/agent")

    or, for your own runs only, from an SB3 ``.zip`` with its ``VecNormalize`` pickle, which can
    run code when loaded and therefore needs ``trust_pickle=True``::

        planner = PPOPlanner("runs/UTrap__ppo__3/model.zip", trust_pickle=True)

    :param model: a safe agent folder (holding ``manifest.json``) or an SB3 ``.zip`` (of PPO,
        SAC, TD3 or RecurrentPPO: the zip's policy class says which).
    :param trust_pickle: allow unpickling an SB3 zip and a VecNormalize ``.pkl``.
    :param vecnormalize: with a zip: the VecNormalize pickle (default: ``vecnormalize.pkl``
        beside the zip, or for a zip of SB3's ``CheckpointCallback`` its
        ``*_vecnormalize_<N>_steps.pkl``); ``False``: the model was trained without
        normalisation.
    :param manifest_sha256: with a safe folder: optional pinned SHA-256 of its manifest.
    :param deterministic: default of ``predict``'s ``deterministic`` (the mean action).
    :raises UntrustedPickleError: an SB3 ``.zip`` without ``trust_pickle=True`` (a
        :class:`~auvbench.agents.safe_io.SafeFormatError`, hence a ``ValueError``; the message
        says to pass ``trust_pickle=True`` / ``--trust-pickle``).
    :raises SafeFormatError: a safe folder that is modified, incomplete or out of bounds.
    :raises FileNotFoundError: nothing at ``model``.
    """

    name = "ppo"
    """The algorithm (``ppo``, ``sac``, ``td3``, ``recurrentppo``, or an SB3 class name)."""
    uses_truth = False

    def __init__(
        self,
        model: str | Path,
        trust_pickle: bool = False,
        vecnormalize: str | Path | bool | None = None,
        manifest_sha256: str | None = None,
        deterministic: bool = True,
    ) -> None:
        path = Path(model)
        self.deterministic = deterministic
        self.meta: dict[str, Any] = {}
        if path.is_dir():
            if not (path / MANIFEST_FILE).is_file():
                raise SafeFormatError(f"{path}: no {MANIFEST_FILE}; not a safe agent folder")
            agent = load_safe(path, manifest_sha256)
            self.policy, self.normalizer, self.meta = agent.policy, agent.normalizer, agent.meta
            self.name = self.meta.get("algo", "ppo")
        elif not path.exists():
            raise FileNotFoundError(f"no agent at {path}")
        elif path.suffix == ".zip":
            if not trust_pickle:
                raise UntrustedPickleError(
                    f"{path} is an SB3 zip, which is unpickled on loading and can run code; "
                    "load a safe agent folder instead, or pass trust_pickle=True "
                    "(CLI: --trust-pickle) for a file you made yourself"
                )
            self.name = zip_algo(path)
            self.policy, self.normalizer = _load_trusted_zip(path, vecnormalize, self.name)
        else:
            raise ValueError(f"{path}: expected a safe agent folder or an SB3 .zip")
        self.policy.set_training_mode(False)

    @classmethod
    def from_model(cls, model: Any, vec_normalize: Any = None, deterministic: bool = True) -> Any:
        """A planner around an in-memory SB3 model (e.g. right after training, or one trained
        with SB3's own API): the model's policy, acting on raw observations normalised with
        ``vec_normalize``'s statistics.

        :param model: an SB3 model (``PPO``, ``SAC``, ``TD3``, ``RecurrentPPO``, ``A2C``, ...).
        :param vec_normalize: its training ``VecNormalize`` (statistics are copied), or ``None``.
        """
        from auvbench.agents.algos import algo_of

        planner = cls.__new__(cls)
        try:
            planner.name = algo_of(model)
        except TypeError:
            planner.name = type(model).__name__.lower()
        planner.policy = model.policy
        planner.normalizer = (
            None if vec_normalize is None else ObsNormalizer.from_vec_normalize(vec_normalize)
        )
        planner.deterministic = deterministic
        planner.meta = {}
        planner.policy.set_training_mode(False)
        return planner

    @property
    def observation_space(self) -> Any:
        """The observation space the policy was trained on."""
        return self.policy.observation_space

    def reset(self, task: Task, seed: int | None = None, scene: Scene | None = None) -> None:
        """Check that ``task``'s observations fit the policy, then start an episode.

        :raises ValueError: the task's observation space differs from the training one.
        """
        self.task, self.scene = task, scene
        self.check_task(task)

    def check_task(self, task: Task) -> None:
        """Refuse a task whose observations differ from the training ones (:func:`rollout
        <auvbench.envs.rollout.rollout>` calls this once before the episodes).

        :raises ValueError: the task's observation space differs from the training one.
        """
        space = physics.observation_space(task)
        if not spaces_equal(space, self.policy.observation_space):
            raise ValueError(
                f"task {task.name!r} has observation space {space}, but the agent was trained "
                f"on {self.policy.observation_space}"
            )

    def normalize(self, observation: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The observation as the policy saw it in training."""
        return observation if self.normalizer is None else self.normalizer.normalize(observation)

    def act(self, observation: dict[str, np.ndarray], truth: Any = None) -> np.ndarray:
        """The action of one vehicle (the truth is not read)."""
        return self.predict(observation)[0]

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool | None = None,
        truth: Any = None,
    ) -> tuple[np.ndarray, Any]:
        """The policy's actions for raw (un-normalised) observations, in one batched call.

        :param observation: the env's Dict observation (batched, or one vehicle's).
        :param state: the recurrent state SB3's ``predict`` returned last (RecurrentPPO: the
            LSTM's ``(h, c)``, each ``(layers, N, hidden)``; ``None`` for the others, and at the
            first step).
        :param episode_start: (N,) slots whose episode starts (a recurrent policy resets their
            state).
        :param deterministic: the mean action (default: the constructor's setting); stochastic
            actions draw from torch's global generator.
        :param truth: ignored (a learned planner reads only the observation).
        :return: ``(actions float32, state)``.
        """
        det = self.deterministic if deterministic is None else deterministic
        obs = self.normalize(observation)
        single = np.ndim(obs["sonar"]) == len(self.policy.observation_space["sonar"].shape)
        if single:
            obs = {k: np.asarray(v)[None] for k, v in obs.items()}
        n = len(obs["sonar"])
        starts = None if episode_start is None else np.asarray(episode_start, dtype=bool)
        if starts is not None and starts.ndim == 0:
            starts = starts.reshape(1)
        if not det:  # stochastic draws share torch's generator: no per-vehicle equality to keep
            action, state = self.policy.predict(obs, state, starts, deterministic=False)
            actions = np.asarray(action, dtype=np.float32)
            return (actions[0] if single else actions), state
        blocks, states = [], []
        for lo in range(0, n, BLOCK_ROWS):
            rows = slice(lo, lo + BLOCK_ROWS)
            block = {k: _pad_rows(v[rows]) for k, v in obs.items()}
            # a recurrent state is per row too (axis 1 of each (layers, N, hidden) array)
            sub = None if state is None else tuple(_pad_rows(x[:, rows], 1) for x in state)
            begin = None if starts is None else _pad_rows(starts[rows])
            action, out = _mean_actions(self.policy, block, sub, begin)
            k = min(BLOCK_ROWS, n - lo)
            blocks.append(np.asarray(action)[:k])
            if out is not None:
                states.append(tuple(x[:, :k] for x in out))
        actions = np.concatenate(blocks).astype(np.float32)
        new_state = None
        if states:
            new_state = tuple(np.concatenate(parts, axis=1) for parts in zip(*states, strict=True))
        return (actions[0] if single else actions), new_state


#: The algorithm of an SB3 zip, by the module of the policy class it names.
_ZIP_POLICY_MODULES = {
    "stable_baselines3.common.policies": "ppo",
    "stable_baselines3.sac.policies": "sac",
    "stable_baselines3.td3.policies": "td3",
    "sb3_contrib.common.recurrent.policies": "recurrentppo",
}


PPOPlanner = AgentPlanner


def as_policy(obj: Any) -> Any:
    """``obj`` as a policy of the one rollout: an SB3 model object becomes an
    :class:`AgentPlanner` around its policy (raw observations normalised with the model's own
    ``VecNormalize`` if it was trained with one, deterministic actions computed in blocks so
    that they do not depend on how many vehicles run); anything else (a planner, an object with
    SB3's ``predict``) is returned as it is."""
    sb3 = sys.modules.get("stable_baselines3")
    if sb3 is not None and isinstance(obj, sb3.common.base_class.BaseAlgorithm):
        return AgentPlanner.from_model(obj, obj.get_vec_normalize_env())
    return obj


def zip_algo(path: str | Path) -> str:
    """The algorithm of an SB3 zip, read from its ``data`` JSON (the policy class's module;
    nothing is unpickled here).

    :raises ValueError: not an SB3 zip, or a policy of another algorithm.
    """
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
        module = data["policy_class"]["__module__"]
    except (OSError, KeyError, TypeError, ValueError, zipfile.BadZipFile) as exc:
        raise ValueError(f"{path}: not an SB3 model zip ({exc!r})") from None
    if module not in _ZIP_POLICY_MODULES:
        raise ValueError(
            f"{path}: a policy of {module}; supported: {sorted(_ZIP_POLICY_MODULES.values())}"
        )
    return _ZIP_POLICY_MODULES[module]


def _mean_actions(
    policy: Any,
    obs: dict[str, np.ndarray],
    state: tuple[np.ndarray, ...] | None = None,
    starts: np.ndarray | None = None,
) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
    """``(actions, state)`` of SB3's deterministic ``predict``: the same tensors through the
    policy's ``_predict`` (RecurrentPPO: with the LSTM state, zero where none is given, reset
    where an episode starts), unscaled or clipped as ``predict`` does, without its per-call
    overhead (``set_training_mode``, a deep copy and checks of the observation), which is most
    of a call's time for the small networks here (``tests/agents/test_planner_fast.py``)."""
    import torch
    from gymnasium import spaces

    if policy.training:
        policy.set_training_mode(False)
    tensors = {k: torch.as_tensor(v, device=policy.device) for k, v in obs.items()}
    new_state = None
    with torch.no_grad():
        if hasattr(policy, "lstm_actor"):  # sb3-contrib's RecurrentActorCriticPolicy
            n = len(next(iter(obs.values())))
            if state is None:
                zeros = np.concatenate([np.zeros(policy.lstm_hidden_state_shape)] * n, axis=1)
                state = (zeros, zeros)
            begin = np.zeros(n, dtype=bool) if starts is None else starts
            lstm = tuple(torch.tensor(x, dtype=torch.float32, device=policy.device) for x in state)
            flags = torch.tensor(begin, dtype=torch.float32, device=policy.device)
            actions, out = policy._predict(
                tensors, lstm_states=lstm, episode_starts=flags, deterministic=True
            )
            new_state = (out[0].cpu().numpy(), out[1].cpu().numpy())
        else:
            actions = policy._predict(tensors, deterministic=True)
    actions = actions.cpu().numpy().reshape((-1, *policy.action_space.shape))
    if isinstance(policy.action_space, spaces.Box):
        if policy.squash_output:
            actions = policy.unscale_action(actions)
        else:
            actions = np.clip(actions, policy.action_space.low, policy.action_space.high)
    return actions, new_state


def _pad_rows(rows: np.ndarray, axis: int = 0) -> np.ndarray:
    """``rows`` padded to :data:`BLOCK_ROWS` along ``axis`` with copies of its first row."""
    missing = BLOCK_ROWS - rows.shape[axis]
    if missing == 0:
        return rows
    first = np.take(rows, [0], axis=axis)
    return np.concatenate([rows, np.repeat(first, missing, axis)], axis=axis)


def _load_trusted_zip(
    path: Path, vecnormalize: str | Path | bool | None, algo: str = "ppo"
) -> tuple[Any, Any]:
    """Policy and normalisation of an SB3 zip of ``algo`` (unpickles; the caller has opted
    in)."""
    from auvbench.agents.algos import model_class

    model = model_class(algo).load(path, device="cpu")
    if vecnormalize is False:
        return model.policy, None
    if vecnormalize is None or vecnormalize is True:
        candidates = [path.with_name("vecnormalize.pkl")]
        stem = path.stem  # e.g. ppo_20000_steps -> ppo_vecnormalize_20000_steps
        prefix, sep, rest = stem.partition("_")
        if sep and rest.endswith("_steps"):
            candidates.insert(0, path.with_name(f"{prefix}_vecnormalize_{rest}.pkl"))
        found = [c for c in candidates if c.is_file()]
        if not found:
            raise FileNotFoundError(
                f"no VecNormalize statistics beside {path} (looked for "
                f"{', '.join(c.name for c in candidates)}); pass vecnormalize=<path>, or "
                "vecnormalize=False if the model was trained without normalisation"
            )
        vecnormalize = found[0]
    with open(vecnormalize, "rb") as f:
        vec = pickle.load(f)  # noqa: S301  (trust_pickle=True was given)
    return model.policy, ObsNormalizer.from_vec_normalize(vec)
