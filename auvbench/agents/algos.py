"""What differs between the learning algorithms (PPO, SAC, TD3, RecurrentPPO), in one place.

Everything else (envs, seeds, curriculum, evaluations, checkpoints, the safe agent format, the
planner) is shared: a run differs only by its :class:`~auvbench.agents.config.AgentConfig`
subclass and by the :class:`Algo` entry here, which names the SB3 class, its policy, the
optimizers a checkpoint holds and how many parameters a policy description builds (counted
before anything is allocated, for the safe format's size bound).

torch, stable-baselines3 and sb3-contrib are imported only by the functions that build things.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from gymnasium import spaces

from auvbench.agents.config import ALGOS, ConfigError, activation_class, config_class


@dataclass(frozen=True)
class Algo:
    """One learning algorithm as SB3 (or sb3-contrib) implements it."""

    name: str
    """The ``--algo`` name."""
    model: str
    """Import path of the SB3 class, ``module:Class``."""
    policy: str
    """The SB3 policy alias the model is built with."""
    policy_class: str
    """Import path of the policy class the safe format rebuilds, ``module:Class``."""
    optimizers: tuple[str, ...]
    """Attribute paths of the model's optimizers (SB3's ``_get_torch_save_params`` names)."""
    recurrent: bool = False
    """The policy carries a state per vehicle (reset at episode starts)."""
    off_policy: bool = False
    """Trained from a replay buffer (not kept in checkpoints: a resume starts an empty one)."""


ALGORITHMS: dict[str, Algo] = {
    "ppo": Algo(
        "ppo", "stable_baselines3:PPO", "MultiInputPolicy",
        "stable_baselines3.common.policies:MultiInputActorCriticPolicy", ("policy.optimizer",),
    ),
    "sac": Algo(
        "sac", "stable_baselines3:SAC", "MultiInputPolicy",
        "stable_baselines3.sac.policies:MultiInputPolicy",
        ("actor.optimizer", "critic.optimizer", "ent_coef_optimizer"), off_policy=True,
    ),
    "td3": Algo(
        "td3", "stable_baselines3:TD3", "MultiInputPolicy",
        "stable_baselines3.td3.policies:MultiInputPolicy",
        ("actor.optimizer", "critic.optimizer"), off_policy=True,
    ),
    "recurrentppo": Algo(
        "recurrentppo", "sb3_contrib:RecurrentPPO", "MultiInputLstmPolicy",
        "sb3_contrib.common.recurrent.policies:RecurrentMultiInputActorCriticPolicy",
        ("policy.optimizer",), recurrent=True,
    ),
}  # fmt: skip
assert tuple(ALGORITHMS) == ALGOS


def algo(name: str) -> Algo:
    """The :class:`Algo` named ``name``.

    :raises ConfigError: an unknown name, listing the valid ones.
    """
    config_class(name)  # the one check of the name
    return ALGORITHMS[name]


def _load(path: str) -> Any:
    module, _, attr = path.partition(":")
    try:
        return getattr(importlib.import_module(module), attr)
    except ImportError as exc:
        raise ConfigError(
            f"algo: {path} needs {module.split('.')[0]} ({exc}), a dependency of auvbench: "
            "pip install -e . (or pip install sb3-contrib)"
        ) from None


def model_class(name: str) -> type:
    """The SB3 class of algorithm ``name`` (e.g. ``stable_baselines3.SAC``)."""
    return _load(algo(name).model)


def policy_class(name: str) -> type:
    """The policy class the safe format rebuilds for algorithm ``name``."""
    return _load(algo(name).policy_class)


def algo_of(model: Any) -> str:
    """The ``--algo`` name of an SB3 model object.

    :raises TypeError: a model of another class.
    """
    for entry in ALGORITHMS.values():
        if type(model).__name__ == entry.model.partition(":")[2]:
            return entry.name
    raise TypeError(f"not a model of {list(ALGOS)}: {type(model).__name__}")


def build_model(
    venv: Any, cfg: Any, seed: int, tensorboard_log: str | None = None, verbose: int = 0
) -> Any:
    """A new SB3 model of ``cfg.algo`` on ``venv`` (CPU, seeded with ``seed``), with the
    config's SB3 and policy arguments; TD3 gets Gaussian action noise of ``cfg.action_noise``.
    """
    kwargs = dict(cfg.sb3_kwargs())
    if cfg.algo == "td3" and cfg.action_noise is not None:
        import numpy as np
        from stable_baselines3.common.noise import NormalActionNoise

        n = venv.action_space.shape[0]
        kwargs["action_noise"] = NormalActionNoise(np.zeros(n), cfg.action_noise * np.ones(n))
    policy_kwargs = cfg.policy_kwargs()
    policy_kwargs["activation_fn"] = activation_class(cfg.activation)
    entry = algo(cfg.algo)
    return model_class(cfg.algo)(
        entry.policy,
        venv,
        policy_kwargs=policy_kwargs,
        seed=seed,
        device="cpu",
        tensorboard_log=tensorboard_log,
        verbose=verbose,
        **kwargs,
    )


def optimizers(model: Any) -> dict[str, Any]:
    """The model's optimizers by attribute path (SAC's ``ent_coef_optimizer`` only when the
    entropy coefficient is learned)."""
    out = {}
    for path in algo(algo_of(model)).optimizers:
        obj: Any = model
        for part in path.split("."):
            obj = getattr(obj, part, None)
        if obj is not None:
            out[path] = obj
    return out


# --------------------------------------------------------------------------- sizes


def _mlp(width: int, sizes: Sequence[int]) -> tuple[int, int]:
    """Parameters of an MLP of hidden ``sizes`` from ``width`` inputs, and its output width."""
    count = 0
    for size in sizes:
        count, width = count + width * size + size, size
    return count, width


def _lstm(width: int, hidden: int, layers: int) -> int:
    """Parameters of a ``torch.nn.LSTM`` (four gates, two bias vectors per layer)."""
    return sum(4 * hidden * ((width if i == 0 else hidden) + hidden) + 8 * hidden
               for i in range(layers))  # fmt: skip


def parameter_count(
    name: str,
    observation_space: spaces.Dict,
    action_space: spaces.Box,
    policy_kwargs: dict[str, Any],
) -> int:
    """Parameters of the policy that algorithm ``name`` builds from these arguments, counted
    without building it (flattened ``Box`` features have none): PPO's actor and critic MLPs with
    the Gaussian head, its log std and the value head; RecurrentPPO's LSTMs before them (the
    critic's own LSTM, or a linear layer without one); SAC's actor (mean and log-std heads) and
    two Q-networks with their targets; TD3's actor and two Q-networks, each with its target.
    Tested equal to the built policies' counts.
    """
    features = sum(math.prod(s.shape) for s in observation_space.spaces.values())
    actions = math.prod(action_space.shape)
    arch = policy_kwargs.get("net_arch")
    if name in ("sac", "td3"):
        arch = {"pi": [256, 256], "qf": [256, 256]} if arch is None else arch
        pi, qf = (arch.get("pi", []), arch.get("qf", [])) if isinstance(arch, dict) else (arch,) * 2
        n_pi, last_pi = _mlp(features, pi)
        n_qf, last_qf = _mlp(features + actions, qf)
        critics = 2 * 2 * (n_qf + last_qf + 1)  # two Q-networks and their targets
        if name == "sac":
            return n_pi + 2 * (last_pi * actions + actions) + critics
        return 2 * (n_pi + last_pi * actions + actions) + critics
    arch = {"pi": [64, 64], "vf": [64, 64]} if arch is None else arch
    pi, vf = (arch.get("pi", []), arch.get("vf", [])) if isinstance(arch, dict) else (arch,) * 2
    width, lstm = features, 0
    if name == "recurrentppo":
        hidden = int(policy_kwargs.get("lstm_hidden_size", 256))
        layers = int(policy_kwargs.get("n_lstm_layers", 1))
        lstm = _lstm(features, hidden, layers)
        if not policy_kwargs.get("shared_lstm", False):
            critic_lstm = policy_kwargs.get("enable_critic_lstm", True)
            lstm += _lstm(features, hidden, layers) if critic_lstm else features * hidden + hidden
        width = hidden
    (n_pi, last_pi), (n_vf, last_vf) = _mlp(width, pi), _mlp(width, vf)
    return lstm + n_pi + n_vf + (last_pi * actions + actions) + actions + (last_vf + 1)
