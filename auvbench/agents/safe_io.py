"""The safe model format: a folder that loads without unpickling anything.

An SB3 ``.zip`` holds cloudpickled objects and ``VecNormalize.save`` writes a plain pickle, so
loading a downloaded one can run code. A safe agent folder holds instead::

    policy.pt          the policy's state_dict (torch.save; read with torch.load(weights_only=True))
    agent.json         format version, algorithm (``ppo`` if absent: the first agents), policy
                       class and kwargs, observation and action spaces,
                       normalisation settings, training metadata (hyperparameters, task, seed)
    vecnormalize.npz   VecNormalize statistics (obs mean/var/count per key, return mean/var/count);
                       read with numpy.load(allow_pickle=False); absent without normalisation
    manifest.json      SHA-256 of each file above; checked before anything is read

The manifest guards integrity (a modified or truncated file is refused, naming it); safety comes
from the formats themselves (tensors, JSON, plain arrays), so even a folder with a forged manifest
cannot run code. Publish the manifest's own SHA-256 to pin a folder exactly (``manifest_sha256``).

Nor can a forged folder exhaust memory or fail late: before the policy is built,
``policy_kwargs`` are checked by type and size (``net_arch`` at most
:data:`~auvbench.agents.config.MAX_NET_LAYERS` layers of at most
:data:`~auvbench.agents.config.MAX_LAYER_UNITS` units, at most :data:`MAX_POLICY_PARAMETERS`
parameters in all, counted from the spaces; ``log_std_init`` finite and at most
:data:`~auvbench.agents.config.MAX_ABS_LOG_STD_INIT` in magnitude; ``ortho_init`` a boolean),
and so are the spaces (float ``Box`` spaces of at most :data:`MAX_SPACE_ELEMENTS` values, bounds
of the declared shape); every tensor of ``policy.pt`` must be finite, every array of
``vecnormalize.npz`` finite with variances and counts ``>= 0``, of the observation shapes. A
refusal is a :class:`SafeFormatError` naming the file and the field.

Its parts: the readers and the manifest (:mod:`auvbench.agents.safe_files`, which also serve
the training checkpoints, :mod:`auvbench.agents.checkpoint`), the spaces as JSON
(:mod:`auvbench.agents.space_json`) and the normalisation statistics
(:mod:`auvbench.agents.obs_normalizer`); here the policy's description and the folder itself
(:func:`save_safe`, :func:`verify`, :func:`load_safe`). Every name of those modules that this
one had is importable from here too.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

from auvbench.agents.obs_normalizer import ObsNormalizer
from auvbench.agents.safe_files import (
    AGENT_FILE,
    FORMAT,
    MANIFEST_FILE,
    NORM_FILE,
    POLICY_FILE,
    VERSION,
    SafeFormatError,
    UntrustedPickleError,
    check_manifest,
    read_arrays,
    read_json,
    read_state_dict,
    sha256_file,
    write_manifest,
)
from auvbench.agents.space_json import (
    BOX_DTYPES,
    MAX_SPACE_ELEMENTS,
    MAX_SPACE_KEYS,
    MAX_SPACE_RANK,
    space_from_json,
    space_to_json,
    spaces_equal,
)

__all__ = [
    "AGENT_FILE",
    "BOX_DTYPES",
    "FORMAT",
    "MANIFEST_FILE",
    "MAX_POLICY_PARAMETERS",
    "MAX_SPACE_ELEMENTS",
    "MAX_SPACE_KEYS",
    "MAX_SPACE_RANK",
    "NORM_FILE",
    "POLICY_FILE",
    "POLICY_KWARGS",
    "VERSION",
    "ObsNormalizer",
    "SafeAgent",
    "SafeFormatError",
    "UntrustedPickleError",
    "check_manifest",
    "load_safe",
    "policy_kwargs_from_json",
    "policy_kwargs_to_json",
    "policy_parameter_count",
    "read_arrays",
    "read_json",
    "read_state_dict",
    "save_safe",
    "sha256_file",
    "space_from_json",
    "space_to_json",
    "spaces_equal",
    "verify",
    "write_manifest",
]

#: ``policy_kwargs`` keys the format can hold (JSON values only); each algorithm takes those of
#: its config (``net_arch``, ``activation_fn`` and its ``POLICY_NAMES``).
POLICY_KWARGS = (
    "net_arch", "activation_fn", "log_std_init", "ortho_init", "lstm_hidden_size",
    "n_lstm_layers", "shared_lstm", "enable_critic_lstm",
)  # fmt: skip
#: Most parameters of a policy :func:`load_safe` builds (40 MB of float32), counted from the
#: spaces and ``net_arch`` before anything is allocated (:func:`policy_parameter_count`).
MAX_POLICY_PARAMETERS = 10_000_000


# --------------------------------------------------------------------------- policy kwargs


def policy_kwargs_to_json(kwargs: dict[str, Any]) -> dict[str, Any]:
    """SB3 ``policy_kwargs`` as JSON data (activation classes by name).

    :raises SafeFormatError: a key the format cannot hold (e.g. a custom features extractor).
    """
    from auvbench.agents.config import ACTIVATIONS, activation_class

    out: dict[str, Any] = {}
    for key, value in kwargs.items():
        if key not in POLICY_KWARGS:
            raise SafeFormatError(
                f"policy_kwargs[{key!r}] cannot be stored in the safe format; "
                f"supported: {list(POLICY_KWARGS)}"
            )
        if key == "activation_fn" and not isinstance(value, str):
            names = [n for n in ACTIVATIONS if activation_class(n) is value]
            if not names:
                raise SafeFormatError(f"policy_kwargs['activation_fn']: unsupported {value!r}")
            value = names[0]
        out[key] = value
    json.dumps(out)  # fails early on anything that is not JSON data
    return out


def policy_kwargs_from_json(
    data: Any, where: str | Path = AGENT_FILE, algo: str = "ppo"
) -> dict[str, Any]:
    """Inverse of :func:`policy_kwargs_to_json`, checked by type and size: ``net_arch`` a list
    of layer sizes or ``{"pi": [...], "vf": [...]}`` of such lists (at most
    :data:`~auvbench.agents.config.MAX_NET_LAYERS` layers of 1 to
    :data:`~auvbench.agents.config.MAX_LAYER_UNITS` units), ``activation_fn`` a known name,
    ``log_std_init`` a finite number of magnitude at most
    :data:`~auvbench.agents.config.MAX_ABS_LOG_STD_INIT`, ``ortho_init`` a boolean; for
    RecurrentPPO ``lstm_hidden_size`` (1 to ``MAX_LAYER_UNITS``), ``n_lstm_layers`` (1 to
    ``MAX_NET_LAYERS``), ``shared_lstm`` and ``enable_critic_lstm`` booleans. Only the keys of
    ``algo``'s config are taken, and ``net_arch`` has its keys (``pi``/``vf`` or ``pi``/``qf``).

    :param where: the file, for the messages.
    :param algo: the agent's algorithm.
    :raises SafeFormatError: naming the file and the field.
    """
    from auvbench.agents.config import (
        MAX_ABS_LOG_STD_INIT,
        MAX_LAYER_UNITS,
        MAX_NET_LAYERS,
        ConfigError,
        activation_class,
        config_class,
        net_arch_problem,
    )

    cls = config_class(algo)
    valid = ("net_arch", "activation_fn", *cls.POLICY_NAMES)
    if not isinstance(data, dict):
        raise SafeFormatError(f"{where}: policy_kwargs: expected a mapping")
    out: dict[str, Any] = {}
    bounds = {"lstm_hidden_size": MAX_LAYER_UNITS, "n_lstm_layers": MAX_NET_LAYERS}
    for key, value in data.items():
        field = f"{where}: policy_kwargs.{key}"
        if key not in valid:
            raise SafeFormatError(f"{where}: unknown policy_kwargs key {key!r} for {algo}")
        if key == "net_arch":
            problem = net_arch_problem(value, cls.NET_KEYS)
            if problem is not None:
                raise SafeFormatError(f"{field}{problem[0]}: {problem[1]}")
            value = {k: list(v) for k, v in value.items()} if isinstance(value, dict) else value
        elif key == "activation_fn":
            if not isinstance(value, str):
                raise SafeFormatError(f"{field}: expected an activation name, got {value!r}")
            try:
                value = activation_class(value)
            except ConfigError as exc:
                raise SafeFormatError(f"{field}: {exc}") from None
        elif key == "log_std_init":
            number = isinstance(value, (int, float)) and not isinstance(value, bool)
            if not number or not abs(value) <= MAX_ABS_LOG_STD_INIT:  # also refuses NaN
                raise SafeFormatError(
                    f"{field}: must be a number in [-{MAX_ABS_LOG_STD_INIT:g}, "
                    f"{MAX_ABS_LOG_STD_INIT:g}], got {value!r}"
                )
            value = float(value)
        elif key in bounds:
            integer = isinstance(value, int) and not isinstance(value, bool)
            if not integer or not 1 <= value <= bounds[key]:
                raise SafeFormatError(
                    f"{field}: must be an integer in [1, {bounds[key]}], got {value!r}"
                )
        elif not isinstance(value, bool):  # ortho_init, shared_lstm, enable_critic_lstm
            raise SafeFormatError(f"{field}: expected a boolean, got {value!r}")
        out[key] = value
    return out


def policy_parameter_count(
    observation_space: spaces.Dict,
    action_space: spaces.Box,
    policy_kwargs: dict[str, Any],
    algo: str = "ppo",
) -> int:
    """Parameters of the policy that these arguments build for ``algo``, counted without
    building it (:func:`auvbench.agents.algos.parameter_count`)."""
    from auvbench.agents.algos import parameter_count

    return parameter_count(algo, observation_space, action_space, policy_kwargs)


# --------------------------------------------------------------------------- save / load


@dataclass
class SafeAgent:
    """What :func:`load_safe` returns."""

    policy: Any
    """The rebuilt policy (``MultiInputActorCriticPolicy`` for PPO; eval mode, CPU)."""
    normalizer: ObsNormalizer | None
    """Observation normalisation, or ``None``."""
    meta: dict[str, Any]
    """The contents of ``agent.json``."""


def save_safe(
    folder: str | Path,
    policy: Any,
    policy_kwargs: dict[str, Any],
    normalizer: ObsNormalizer | None = None,
    metadata: dict[str, Any] | None = None,
    algo: str = "ppo",
) -> Path:
    """Write a safe agent folder (see the module docstring); the manifest is written last.

    :param folder: destination (created; existing files of the format are replaced).
    :param policy: the SB3 policy of a model of ``algo`` (``model.policy``).
    :param policy_kwargs: the policy's ``policy_kwargs`` (SB3 or JSON form).
    :param normalizer: the training ``VecNormalize`` statistics, or ``None``.
    :param metadata: JSON data stored under ``"training"`` (hyperparameters, task, seed, ...).
    :param algo: the algorithm (one of :data:`~auvbench.agents.config.ALGOS`).
    :return: the folder.
    """
    import torch

    from auvbench.agents.algos import policy_class

    expected = policy_class(algo)
    if not isinstance(policy, expected):
        raise SafeFormatError(
            f"a {algo} agent has a {expected.__name__}, got a {type(policy).__name__}"
        )
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / MANIFEST_FILE).unlink(missing_ok=True)
    state = {k: v.detach().cpu().clone() for k, v in policy.state_dict().items()}
    torch.save(state, folder / POLICY_FILE)
    agent = {
        "format": FORMAT,
        "version": VERSION,
        "algo": algo,
        "policy_class": type(policy).__name__,
        "policy_kwargs": policy_kwargs_to_json(policy_kwargs),
        "observation_space": space_to_json(policy.observation_space),
        "action_space": space_to_json(policy.action_space),
        "normalization": None if normalizer is None else normalizer.settings(),
        "training": metadata or {},
    }
    (folder / AGENT_FILE).write_text(json.dumps(agent, indent=2, allow_nan=False) + "\n")
    files = [POLICY_FILE, AGENT_FILE]
    if normalizer is not None:
        np.savez(folder / NORM_FILE, **normalizer.arrays())
        files.append(NORM_FILE)
    else:
        (folder / NORM_FILE).unlink(missing_ok=True)
    write_manifest(folder, files)
    return folder


def verify(folder: str | Path, manifest_sha256: str | None = None) -> dict[str, Any]:
    """Check a safe folder's manifest and every file's SHA-256; return the manifest.

    :param manifest_sha256: if given, the manifest file itself must have this SHA-256.
    :raises SafeFormatError: a missing file, a checksum mismatch (naming the file) or a foreign
        format.
    """
    return check_manifest(folder, manifest_sha256=manifest_sha256)


def load_safe(folder: str | Path, manifest_sha256: str | None = None) -> SafeAgent:
    """Load a safe agent folder: verify checksums, then read tensors, JSON and plain arrays only,
    each checked (bounded sizes, finite values) before the policy is built.

    :param folder: a folder written by :func:`save_safe`.
    :param manifest_sha256: optional pinned SHA-256 of ``manifest.json``.
    :raises SafeFormatError: see :func:`verify`; also contents out of bounds, non-finite or
        inconsistent (naming the file and the field).
    """
    from auvbench.agents.algos import policy_class
    from auvbench.agents.config import ALGOS

    folder = Path(folder)
    manifest = verify(folder, manifest_sha256)
    agent_path = folder / AGENT_FILE
    meta = read_json(agent_path)
    if meta.get("format") != FORMAT or meta.get("version") != VERSION:
        raise SafeFormatError(f"{agent_path}: not an {FORMAT} v{VERSION} description")
    algo = meta.get("algo", "ppo")
    if algo not in ALGOS:
        raise SafeFormatError(f"{agent_path}: algo: unknown {algo!r}; valid: {list(ALGOS)}")
    cls = policy_class(algo)
    if meta.get("policy_class") != cls.__name__:
        raise SafeFormatError(
            f"{agent_path}: unsupported policy class {meta.get('policy_class')!r}"
        )
    for key in ("observation_space", "action_space", "policy_kwargs"):
        if key not in meta:
            raise SafeFormatError(f"{agent_path}: {key}: missing")
    obs_space = space_from_json(meta["observation_space"], f"{agent_path}: observation_space")
    if not isinstance(obs_space, spaces.Dict):
        raise SafeFormatError(f"{agent_path}: observation_space: expected a Dict space")
    act_space = space_from_json(meta["action_space"], f"{agent_path}: action_space")
    if not isinstance(act_space, spaces.Box) or len(act_space.shape) != 1:
        raise SafeFormatError(f"{agent_path}: action_space: expected a one-dimensional Box")
    kwargs = policy_kwargs_from_json(meta["policy_kwargs"], agent_path, algo)
    n_parameters = policy_parameter_count(obs_space, act_space, kwargs, algo)
    if n_parameters > MAX_POLICY_PARAMETERS:
        raise SafeFormatError(
            f"{agent_path}: policy_kwargs.net_arch: the policy would have {n_parameters} "
            f"parameters, more than {MAX_POLICY_PARAMETERS}"
        )
    state = read_state_dict(folder / POLICY_FILE)
    try:
        policy = cls(obs_space, act_space, lambda _: 0.0, **kwargs)
    except (TypeError, ValueError, RuntimeError) as exc:
        raise SafeFormatError(f"{agent_path}: invalid agent description ({exc!r})") from None
    try:
        policy.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        raise SafeFormatError(f"{folder / POLICY_FILE}: does not fit the policy ({exc})") from None
    policy.set_training_mode(False)
    normalizer = None
    settings = meta.get("normalization")
    if settings is not None:
        if NORM_FILE not in manifest["sha256"]:
            raise SafeFormatError(f"{folder}: normalisation is declared but {NORM_FILE} is absent")
        norm_path = folder / NORM_FILE
        normalizer = ObsNormalizer.from_arrays(
            settings, read_arrays(norm_path), norm_path, f"{agent_path}: normalization"
        )
        normalizer.check_fits(obs_space, norm_path)
    return SafeAgent(policy=policy, normalizer=normalizer, meta=meta)
