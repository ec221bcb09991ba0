"""The safe model format: a folder that loads without unpickling anything.

An SB3 ``.zip`` holds cloudpickled objects and ``VecNormalize.save`` writes a plain pickle, so
loading a downloaded one can run code. A safe agent folder holds instead::

    policy.pt          the policy's state_dict (torch.save; read with torch.load(weights_only=True))
    agent.json         format version, policy class and kwargs, observation and action spaces,
                       normalisation settings, training metadata (hyperparameters, task, seed)
    vecnormalize.npz   VecNormalize statistics (obs mean/var/count per key, return mean/var/count);
                       read with numpy.load(allow_pickle=False); absent without normalisation
    manifest.json      SHA-256 of each file above; checked before anything is read

The manifest guards integrity (a modified or truncated file is refused, naming it); safety comes
from the formats themselves (tensors, JSON, plain arrays), so even a folder with a forged manifest
cannot run code. Publish the manifest's own SHA-256 to pin a folder exactly (``manifest_sha256``).
"""

from __future__ import annotations

import hashlib
import json
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

#: Format name and version written into ``agent.json`` and ``manifest.json``.
FORMAT = "auvbench-ppo-safe"
VERSION = 1
POLICY_FILE = "policy.pt"
AGENT_FILE = "agent.json"
NORM_FILE = "vecnormalize.npz"
MANIFEST_FILE = "manifest.json"
#: ``policy_kwargs`` keys the format can hold (JSON values only).
POLICY_KWARGS = ("net_arch", "activation_fn", "log_std_init", "ortho_init")


class SafeFormatError(ValueError):
    """A safe agent folder is incomplete, modified or not in the expected format."""


def sha256_file(path: Path) -> str:
    """Hex SHA-256 of a file."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


# --------------------------------------------------------------------------- spaces as JSON


def space_to_json(space: spaces.Space) -> dict[str, Any]:
    """A ``Box`` or ``Dict`` of ``Box`` spaces as JSON data."""
    if isinstance(space, spaces.Dict):
        return {"type": "Dict", "spaces": {k: space_to_json(s) for k, s in space.spaces.items()}}
    if isinstance(space, spaces.Box):
        return {
            "type": "Box",
            "shape": list(space.shape),
            "dtype": np.dtype(space.dtype).name,
            "low": space.low.tolist(),
            "high": space.high.tolist(),
        }
    raise SafeFormatError(f"cannot store a {type(space).__name__} space in the safe format")


def space_from_json(data: dict[str, Any]) -> spaces.Space:
    """Inverse of :func:`space_to_json`."""
    kind = data.get("type") if isinstance(data, dict) else None
    if kind == "Dict":
        return spaces.Dict({k: space_from_json(v) for k, v in data["spaces"].items()})
    if kind == "Box":
        dtype = np.dtype(data["dtype"])
        if dtype.kind != "f":
            raise SafeFormatError(f"unsupported Box dtype {dtype}")
        low = np.asarray(data["low"], dtype=dtype).reshape(data["shape"])
        high = np.asarray(data["high"], dtype=dtype).reshape(data["shape"])
        return spaces.Box(low, high, tuple(data["shape"]), dtype)
    raise SafeFormatError(f"unknown space description {data!r}")


def spaces_equal(a: spaces.Space, b: spaces.Space) -> bool:
    """Same structure, shapes, dtypes and bounds."""
    return space_to_json(a) == space_to_json(b)


# --------------------------------------------------------------------------- normalisation


@dataclass
class ObsNormalizer:
    """The observation (and return) statistics of a ``VecNormalize``, applied without it.

    ``normalize`` computes exactly what ``VecNormalize.normalize_obs`` computes:
    ``clip((obs - mean) / sqrt(var + epsilon), -clip_obs, clip_obs)`` in float64, cast to float32,
    for each key in ``keys``; other keys pass through unchanged.
    """

    keys: list[str]
    """Observation keys that are normalised."""
    mean: dict[str, np.ndarray]
    """Running mean per key (float64)."""
    var: dict[str, np.ndarray]
    """Running variance per key (float64)."""
    count: dict[str, float]
    """Number of samples behind each key's statistics."""
    clip_obs: float
    """Clip of the normalised observations."""
    epsilon: float
    """Added to the variance."""
    ret_mean: float = 0.0
    """Running mean of the discounted return (reward normalisation)."""
    ret_var: float = 1.0
    """Running variance of the discounted return."""
    ret_count: float = 0.0
    """Samples behind the return statistics."""
    norm_reward: bool = False
    """Whether training scaled rewards."""
    clip_reward: float = 10.0
    """Clip of the normalised rewards."""
    gamma: float = 0.99
    """Discount of the return statistics."""

    @classmethod
    def from_vec_normalize(cls, vec: Any) -> ObsNormalizer:
        """Copy the statistics of a ``stable_baselines3`` ``VecNormalize``."""
        if not vec.norm_obs:
            keys: list[str] = []
            rms: dict[str, Any] = {}
        elif isinstance(vec.obs_rms, dict):
            keys = list(vec.norm_obs_keys)
            rms = {k: vec.obs_rms[k] for k in keys}
        else:
            raise SafeFormatError("only Dict observations are supported")
        return cls(
            keys=keys,
            mean={k: np.array(r.mean, dtype=np.float64) for k, r in rms.items()},
            var={k: np.array(r.var, dtype=np.float64) for k, r in rms.items()},
            count={k: float(r.count) for k, r in rms.items()},
            clip_obs=float(vec.clip_obs),
            epsilon=float(vec.epsilon),
            ret_mean=float(np.asarray(vec.ret_rms.mean)),
            ret_var=float(np.asarray(vec.ret_rms.var)),
            ret_count=float(vec.ret_rms.count),
            norm_reward=bool(vec.norm_reward),
            clip_reward=float(vec.clip_reward),
            gamma=float(vec.gamma),
        )

    def normalize(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Normalised copy of a (single or batched) Dict observation."""
        out = dict(obs)
        for k in self.keys:
            z = (np.asarray(obs[k]) - self.mean[k]) / np.sqrt(self.var[k] + self.epsilon)
            out[k] = np.clip(z, -self.clip_obs, self.clip_obs).astype(np.float32)
        return out

    def settings(self) -> dict[str, Any]:
        """The scalar settings (stored in ``agent.json``)."""
        return {
            "keys": list(self.keys),
            "clip_obs": self.clip_obs,
            "epsilon": self.epsilon,
            "norm_reward": self.norm_reward,
            "clip_reward": self.clip_reward,
            "gamma": self.gamma,
        }

    def arrays(self) -> dict[str, np.ndarray]:
        """The statistics as named arrays (stored in ``vecnormalize.npz``)."""
        arrays: dict[str, np.ndarray] = {}
        for k in self.keys:
            arrays[f"obs_mean.{k}"] = self.mean[k]
            arrays[f"obs_var.{k}"] = self.var[k]
            arrays[f"obs_count.{k}"] = np.asarray(self.count[k])
        arrays["ret_mean"] = np.asarray(self.ret_mean)
        arrays["ret_var"] = np.asarray(self.ret_var)
        arrays["ret_count"] = np.asarray(self.ret_count)
        return arrays

    @classmethod
    def from_arrays(cls, settings: dict[str, Any], arrays: Any) -> ObsNormalizer:
        """Inverse of :meth:`settings` + :meth:`arrays`."""
        keys = list(settings["keys"])
        try:
            return cls(
                keys=keys,
                mean={k: np.asarray(arrays[f"obs_mean.{k}"], dtype=np.float64) for k in keys},
                var={k: np.asarray(arrays[f"obs_var.{k}"], dtype=np.float64) for k in keys},
                count={k: float(arrays[f"obs_count.{k}"]) for k in keys},
                clip_obs=float(settings["clip_obs"]),
                epsilon=float(settings["epsilon"]),
                ret_mean=float(arrays["ret_mean"]),
                ret_var=float(arrays["ret_var"]),
                ret_count=float(arrays["ret_count"]),
                norm_reward=bool(settings["norm_reward"]),
                clip_reward=float(settings["clip_reward"]),
                gamma=float(settings["gamma"]),
            )
        except KeyError as exc:
            raise SafeFormatError(f"{NORM_FILE}: missing array {exc.args[0]!r}") from None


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


def policy_kwargs_from_json(data: dict[str, Any]) -> dict[str, Any]:
    """Inverse of :func:`policy_kwargs_to_json`."""
    from auvbench.agents.config import ConfigError, activation_class

    out = {}
    for key, value in data.items():
        if key not in POLICY_KWARGS:
            raise SafeFormatError(f"{AGENT_FILE}: unknown policy_kwargs key {key!r}")
        if key == "activation_fn":
            try:
                value = activation_class(value)
            except ConfigError as exc:
                raise SafeFormatError(f"{AGENT_FILE}: {exc}") from None
        out[key] = value
    return out


# --------------------------------------------------------------------------- save / load


@dataclass
class SafeAgent:
    """What :func:`load_safe` returns."""

    policy: Any
    """The rebuilt ``MultiInputActorCriticPolicy`` (eval mode, CPU)."""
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
) -> Path:
    """Write a safe agent folder (see the module docstring); the manifest is written last.

    :param folder: destination (created; existing files of the format are replaced).
    :param policy: an SB3 ``MultiInputActorCriticPolicy`` (e.g. ``model.policy``).
    :param policy_kwargs: the policy's ``policy_kwargs`` (SB3 or JSON form).
    :param normalizer: the training ``VecNormalize`` statistics, or ``None``.
    :param metadata: JSON data stored under ``"training"`` (hyperparameters, task, seed, ...).
    :return: the folder.
    """
    import torch

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / MANIFEST_FILE).unlink(missing_ok=True)
    state = {k: v.detach().cpu().clone() for k, v in policy.state_dict().items()}
    torch.save(state, folder / POLICY_FILE)
    agent = {
        "format": FORMAT,
        "version": VERSION,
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
    manifest = {
        "format": FORMAT,
        "version": VERSION,
        "sha256": {name: sha256_file(folder / name) for name in files},
    }
    (folder / MANIFEST_FILE).write_text(json.dumps(manifest, indent=2) + "\n")
    return folder


def verify(folder: str | Path, manifest_sha256: str | None = None) -> dict[str, Any]:
    """Check a safe folder's manifest and every file's SHA-256; return the manifest.

    :param manifest_sha256: if given, the manifest file itself must have this SHA-256.
    :raises SafeFormatError: a missing file, a checksum mismatch (naming the file) or a foreign
        format.
    """
    folder = Path(folder)
    mpath = folder / MANIFEST_FILE
    if not mpath.is_file():
        raise SafeFormatError(f"{folder}: no {MANIFEST_FILE}; not a safe agent folder")
    if manifest_sha256 is not None and sha256_file(mpath) != manifest_sha256.lower():
        raise SafeFormatError(
            f"{mpath}: SHA-256 mismatch for {MANIFEST_FILE} (expected {manifest_sha256}, got "
            f"{sha256_file(mpath)}); refusing to load"
        )
    try:
        manifest = json.loads(mpath.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SafeFormatError(f"{mpath}: not valid JSON ({exc})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise SafeFormatError(f"{mpath}: not an {FORMAT} manifest")
    if manifest.get("version") != VERSION:
        raise SafeFormatError(f"{mpath}: format version {manifest.get('version')!r} != {VERSION}")
    hashes = manifest.get("sha256")
    if not isinstance(hashes, dict):
        raise SafeFormatError(f"{mpath}: no 'sha256' table")
    for required in (POLICY_FILE, AGENT_FILE):
        if required not in hashes:
            raise SafeFormatError(f"{mpath}: {required} is not listed")
    for name, expected in hashes.items():
        if name not in (POLICY_FILE, AGENT_FILE, NORM_FILE):
            raise SafeFormatError(f"{mpath}: unexpected file {name!r} listed")
        path = folder / name
        if not path.is_file():
            raise SafeFormatError(f"{folder}: {name} is listed in {MANIFEST_FILE} but missing")
        actual = sha256_file(path)
        if actual != expected:
            raise SafeFormatError(
                f"{path}: SHA-256 mismatch for {name} (manifest {expected}, file {actual}); "
                "the file was modified or corrupted; refusing to load"
            )
    return manifest


def load_safe(folder: str | Path, manifest_sha256: str | None = None) -> SafeAgent:
    """Load a safe agent folder: verify checksums, then read tensors, JSON and plain arrays only.

    :param folder: a folder written by :func:`save_safe`.
    :param manifest_sha256: optional pinned SHA-256 of ``manifest.json``.
    :raises SafeFormatError: see :func:`verify`; also inconsistent contents.
    """
    import torch
    from stable_baselines3.common.policies import MultiInputActorCriticPolicy

    folder = Path(folder)
    manifest = verify(folder, manifest_sha256)
    try:
        meta = json.loads((folder / AGENT_FILE).read_text(encoding="utf-8"))
        if meta.get("format") != FORMAT or meta.get("version") != VERSION:
            raise SafeFormatError(f"{folder / AGENT_FILE}: not an {FORMAT} v{VERSION} description")
        if meta.get("policy_class") != MultiInputActorCriticPolicy.__name__:
            raise SafeFormatError(
                f"{AGENT_FILE}: unsupported policy class {meta.get('policy_class')!r}"
            )
        obs_space = space_from_json(meta["observation_space"])
        act_space = space_from_json(meta["action_space"])
        kwargs = policy_kwargs_from_json(meta["policy_kwargs"])
        policy = MultiInputActorCriticPolicy(obs_space, act_space, lambda _: 0.0, **kwargs)
    except SafeFormatError:
        raise
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise SafeFormatError(
            f"{folder / AGENT_FILE}: invalid agent description ({exc!r})"
        ) from None
    try:
        state = torch.load(folder / POLICY_FILE, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:  # anything but tensors and plain containers
        raise SafeFormatError(
            f"{folder / POLICY_FILE}: not a plain state_dict; refusing to load ({exc})"
        ) from None
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise SafeFormatError(f"{folder / POLICY_FILE}: not a state_dict of tensors")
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
        with np.load(folder / NORM_FILE, allow_pickle=False) as arrays:
            normalizer = ObsNormalizer.from_arrays(settings, arrays)
    return SafeAgent(policy=policy, normalizer=normalizer, meta=meta)
