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

The readers and the manifest here (:func:`read_torch`, :func:`read_state_dict`,
:func:`read_arrays`, :func:`read_json`, :func:`write_manifest`, :func:`check_manifest`) also
serve the training checkpoints (:mod:`auvbench.agents.checkpoint`).
"""

from __future__ import annotations

import hashlib
import json
import math
import pickle
from collections.abc import Sequence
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
#: ``policy_kwargs`` keys the format can hold (JSON values only); each algorithm takes those of
#: its config (``net_arch``, ``activation_fn`` and its ``POLICY_NAMES``).
POLICY_KWARGS = (
    "net_arch", "activation_fn", "log_std_init", "ortho_init", "lstm_hidden_size",
    "n_lstm_layers", "shared_lstm", "enable_critic_lstm",
)  # fmt: skip
#: Most parameters of a policy :func:`load_safe` builds (40 MB of float32), counted from the
#: spaces and ``net_arch`` before anything is allocated (:func:`policy_parameter_count`).
MAX_POLICY_PARAMETERS = 10_000_000
#: Most values of an observation (all keys together) or action space.
MAX_SPACE_ELEMENTS = 65_536
#: Most keys of a ``Dict`` observation space.
MAX_SPACE_KEYS = 16
#: Most dimensions of a ``Box`` space.
MAX_SPACE_RANK = 3
#: ``Box`` dtypes the format holds.
BOX_DTYPES = ("float32", "float64")


class SafeFormatError(ValueError):
    """A safe folder (agent or checkpoint) is incomplete, modified, out of bounds or not in the
    expected format; the message names the file and the field."""


class UntrustedPickleError(SafeFormatError):
    """A file that only unpickling can read (an SB3 ``.zip``, a ``VecNormalize`` ``.pkl``) was
    given without ``trust_pickle=True`` (CLI: ``--trust-pickle``); unpickling can run code."""


def sha256_file(path: Path) -> str:
    """Hex SHA-256 of a file."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


# --------------------------------------------------------------------------- safe readers


def read_json(path: Path) -> dict[str, Any]:
    """A JSON object from ``path``.

    :raises SafeFormatError: not valid JSON, or not an object, naming the file.
    """
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise SafeFormatError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise SafeFormatError(f"{path}: expected a JSON object, got {type(data).__name__}")
    return data


def read_torch(path: Path) -> Any:
    """``torch.load(path, weights_only=True)`` on the CPU: tensors and plain containers only.

    :raises SafeFormatError: the file holds anything else (a pickled object is refused before it
        is built), or torch cannot read it (empty, truncated, not a torch file), naming the file.
    """
    import torch

    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:  # anything but tensors and plain containers
        # torch's message is a page long and suggests weights_only=False: keep only the reason.
        reason = _one_line(str(exc).partition("WeightsUnpickler error:")[2] or str(exc))
        raise SafeFormatError(
            f"{path}: not a plain state_dict (tensors and containers only); refusing to load "
            f"({reason.split('. ')[0]})"
        ) from None
    except Exception as exc:  # a damaged file raises EOFError, KeyError, ...: all "unreadable"
        raise SafeFormatError(
            f"{path}: not a readable torch file (empty, truncated or corrupt: "
            f"{type(exc).__name__}: {_one_line(str(exc))})"
        ) from None


def _one_line(text: str, limit: int = 200) -> str:
    """The first non-empty line of ``text``, at most ``limit`` characters (messages are printed
    as one line)."""
    line = next((x.strip() for x in text.splitlines() if x.strip()), "")
    return line if len(line) <= limit else line[: limit - 3] + "..."


def check_finite(tensors: Any, path: Path, field: str = "") -> None:
    """Every floating-point tensor in ``tensors`` (nested dicts, lists and tuples) is finite.

    :raises SafeFormatError: naming the file and the tensor (e.g. ``state[3]['exp_avg']``).
    """
    import torch

    if isinstance(tensors, dict):
        for key, value in tensors.items():
            check_finite(value, path, f"{field}[{key!r}]" if field else str(key))
    elif isinstance(tensors, (list, tuple)):
        for i, value in enumerate(tensors):
            check_finite(value, path, f"{field}[{i}]")
    elif isinstance(tensors, torch.Tensor) and tensors.is_floating_point():
        if not bool(torch.isfinite(tensors).all()):
            raise SafeFormatError(f"{path}: tensor {field!r} has non-finite values (NaN or inf)")


def read_state_dict(path: Path) -> dict[str, Any]:
    """A module's ``state_dict`` (name -> float tensor, all finite), read by :func:`read_torch`.

    :raises SafeFormatError: see :func:`read_torch`; not a flat mapping of float tensors, or a
        non-finite value, naming the file and the tensor.
    """
    import torch

    state = read_torch(path)
    if not isinstance(state, dict) or not all(
        isinstance(k, str) and isinstance(v, torch.Tensor) and v.is_floating_point()
        for k, v in state.items()
    ):
        raise SafeFormatError(f"{path}: not a state_dict of float tensors")
    check_finite(state, path)
    return state


def read_arrays(path: Path) -> dict[str, np.ndarray]:
    """Every array of an ``.npz`` file, read with ``allow_pickle=False``.

    :raises SafeFormatError: an object array (refused unread), or a file numpy cannot read
        (empty, truncated, corrupt), naming the file.
    """
    try:
        with np.load(path, allow_pickle=False) as npz:
            return {name: npz[name] for name in npz.files}
    except Exception as exc:  # a damaged file raises BadZipFile, EOFError, ...: all "unreadable"
        raise SafeFormatError(
            f"{path}: not a readable .npz of plain arrays ({type(exc).__name__}: "
            f"{_one_line(str(exc))})"
        ) from None


# --------------------------------------------------------------------------- manifest


def write_manifest(
    folder: Path, files: Sequence[str], fmt: str = FORMAT, version: int = VERSION
) -> Path:
    """Write ``folder/manifest.json``: ``fmt``, ``version`` and the SHA-256 of each of ``files``
    (call it last, once the files are complete)."""
    folder = Path(folder)
    manifest = {
        "format": fmt,
        "version": version,
        "sha256": {name: sha256_file(folder / name) for name in files},
    }
    path = folder / MANIFEST_FILE
    path.write_text(json.dumps(manifest, indent=2) + "\n")
    return path


def check_manifest(
    folder: str | Path,
    *,
    fmt: str = FORMAT,
    version: int = VERSION,
    files: Sequence[str] = (POLICY_FILE, AGENT_FILE, NORM_FILE),
    required: Sequence[str] = (POLICY_FILE, AGENT_FILE),
    manifest_sha256: str | None = None,
    what: str = "safe agent folder",
) -> dict[str, Any]:
    """Check a folder's manifest (written by :func:`write_manifest`) and every listed file's
    SHA-256; return the manifest.

    :param fmt: the format name the manifest must carry.
    :param version: the format version it must carry.
    :param files: the file names it may list.
    :param required: the file names it must list.
    :param manifest_sha256: if given, the manifest file itself must have this SHA-256.
    :param what: what the folder is, for the messages.
    :raises SafeFormatError: a missing file, a checksum mismatch (naming the file) or a foreign
        format.
    """
    folder = Path(folder)
    mpath = folder / MANIFEST_FILE
    if not mpath.is_file():
        raise SafeFormatError(f"{folder}: no {MANIFEST_FILE}; not a {what}")
    if manifest_sha256 is not None and sha256_file(mpath) != manifest_sha256.lower():
        raise SafeFormatError(
            f"{mpath}: SHA-256 mismatch for {MANIFEST_FILE} (expected {manifest_sha256}, got "
            f"{sha256_file(mpath)}); refusing to load"
        )
    manifest = read_json(mpath)
    if manifest.get("format") != fmt:
        raise SafeFormatError(f"{mpath}: not an {fmt} manifest")
    if manifest.get("version") != version:
        raise SafeFormatError(f"{mpath}: format version {manifest.get('version')!r} != {version}")
    hashes = manifest.get("sha256")
    if not isinstance(hashes, dict):
        raise SafeFormatError(f"{mpath}: no 'sha256' table")
    for name in required:
        if name not in hashes:
            raise SafeFormatError(f"{mpath}: {name} is not listed")
    for name, expected in hashes.items():
        if name not in files:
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


def _box_from_json(data: dict[str, Any], where: str) -> spaces.Box:
    shape = data.get("shape")
    if (
        not isinstance(shape, list)
        or len(shape) > MAX_SPACE_RANK
        or not all(isinstance(n, int) and not isinstance(n, bool) and n > 0 for n in shape)
    ):
        raise SafeFormatError(
            f"{where}.shape: expected a list of at most {MAX_SPACE_RANK} positive integers, "
            f"got {shape!r}"
        )
    size = math.prod(shape)
    if size > MAX_SPACE_ELEMENTS:
        raise SafeFormatError(
            f"{where}.shape: {shape} holds {size} values, more than {MAX_SPACE_ELEMENTS}"
        )
    dtype = data.get("dtype")
    if dtype not in BOX_DTYPES:
        raise SafeFormatError(f"{where}.dtype: expected one of {list(BOX_DTYPES)}, got {dtype!r}")
    bounds = {}
    for key in ("low", "high"):
        try:
            values = np.asarray(data.get(key), dtype=dtype)
        except (TypeError, ValueError) as exc:
            raise SafeFormatError(f"{where}.{key}: expected numbers ({exc})") from None
        if values.shape != tuple(shape):
            raise SafeFormatError(
                f"{where}.{key}: shape {list(values.shape)} does not match the shape {shape}"
            )
        if np.isnan(values).any():
            raise SafeFormatError(f"{where}.{key}: NaN bound")
        bounds[key] = values
    if (bounds["low"] > bounds["high"]).any():
        raise SafeFormatError(f"{where}: a low bound exceeds its high bound")
    return spaces.Box(bounds["low"], bounds["high"], tuple(shape), np.dtype(dtype))


def space_from_json(data: Any, where: str = "space") -> spaces.Space:
    """Inverse of :func:`space_to_json`, bounded: a ``Box`` (float32/float64, rank at most
    :data:`MAX_SPACE_RANK`, bounds of its declared shape, no NaN) or a ``Dict`` of at most
    :data:`MAX_SPACE_KEYS` of them; at most :data:`MAX_SPACE_ELEMENTS` values in all.

    :param where: the field, for the messages (e.g. ``"agent.json: observation_space"``).
    :raises SafeFormatError: anything else, naming the field.
    """
    kind = data.get("type") if isinstance(data, dict) else None
    if kind == "Box":
        return _box_from_json(data, where)
    if kind != "Dict":
        raise SafeFormatError(f"{where}: unknown space description {str(data)[:80]!r}")
    subspaces = data.get("spaces")
    if not isinstance(subspaces, dict) or not subspaces:
        raise SafeFormatError(f"{where}.spaces: expected a mapping of Box spaces")
    if len(subspaces) > MAX_SPACE_KEYS:
        raise SafeFormatError(f"{where}.spaces: {len(subspaces)} keys, more than {MAX_SPACE_KEYS}")
    boxes = {}
    for key, sub in subspaces.items():
        if not isinstance(sub, dict) or sub.get("type") != "Box":
            raise SafeFormatError(f"{where}.spaces.{key}: expected a Box space")
        boxes[key] = _box_from_json(sub, f"{where}.spaces.{key}")
    size = sum(math.prod(b.shape) for b in boxes.values())
    if size > MAX_SPACE_ELEMENTS:
        raise SafeFormatError(f"{where}: {size} values in all, more than {MAX_SPACE_ELEMENTS}")
    return spaces.Dict(boxes)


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
    def from_arrays(
        cls,
        settings: Any,
        arrays: Any,
        where: str | Path = NORM_FILE,
        settings_where: str = f"{AGENT_FILE}: normalization",
    ) -> ObsNormalizer:
        """Inverse of :meth:`settings` + :meth:`arrays`, checked: the settings by type and range,
        the arrays numeric and finite, variances and counts ``>= 0``.

        :param settings: what :meth:`settings` returned (read from JSON).
        :param arrays: name -> array (e.g. :func:`read_arrays` of a ``vecnormalize.npz``).
        :param where: the arrays' file, for the messages.
        :param settings_where: the settings' file and field, for the messages.
        :raises SafeFormatError: naming the file and the setting or array.
        """
        checked = _check_settings(settings, settings_where)

        def array(name: str, scalar: bool = False, nonnegative: bool = False) -> np.ndarray:
            if name not in arrays:
                raise SafeFormatError(f"{where}: missing array {name!r}")
            values = np.asarray(arrays[name])
            if values.dtype.kind not in "fiu":
                raise SafeFormatError(f"{where}: array {name!r} is not numeric ({values.dtype})")
            values = values.astype(np.float64)
            if scalar and values.ndim != 0:
                raise SafeFormatError(
                    f"{where}: array {name!r} must be a scalar, got shape {list(values.shape)}"
                )
            if not np.isfinite(values).all():
                raise SafeFormatError(f"{where}: array {name!r} has non-finite values (NaN or inf)")
            if nonnegative and (values < 0).any():
                raise SafeFormatError(
                    f"{where}: array {name!r} has negative values (a variance or a count)"
                )
            return values

        keys = checked["keys"]
        return cls(
            keys=keys,
            mean={k: array(f"obs_mean.{k}") for k in keys},
            var={k: array(f"obs_var.{k}", nonnegative=True) for k in keys},
            count={k: float(array(f"obs_count.{k}", True, True)) for k in keys},
            clip_obs=checked["clip_obs"],
            epsilon=checked["epsilon"],
            ret_mean=float(array("ret_mean", True)),
            ret_var=float(array("ret_var", True, True)),
            ret_count=float(array("ret_count", True, True)),
            norm_reward=checked["norm_reward"],
            clip_reward=checked["clip_reward"],
            gamma=checked["gamma"],
        )

    def check_fits(self, space: spaces.Dict, where: str | Path = NORM_FILE) -> None:
        """The statistics are those of observations from ``space`` (keys and shapes).

        :raises SafeFormatError: naming the file and the array.
        """
        for k in self.keys:
            if k not in space.spaces:
                raise SafeFormatError(
                    f"{where}: statistics for {k!r}, which is not an observation key "
                    f"({list(space.spaces)})"
                )
            shape = space.spaces[k].shape
            for name, values in (("obs_mean", self.mean[k]), ("obs_var", self.var[k])):
                if values.shape != shape:
                    raise SafeFormatError(
                        f"{where}: array '{name}.{k}' has shape {list(values.shape)}, the "
                        f"observation {k!r} has {list(shape)}"
                    )

    def restore(self, vec: Any, where: str | Path = NORM_FILE) -> None:
        """Put these statistics into a ``VecNormalize`` with the same settings (a resumed run's
        fresh one), exactly (float64), as ``VecNormalize.load`` would have.

        :raises SafeFormatError: other settings, keys or shapes than ``vec``'s, naming the file.
        """
        mine, theirs = self.settings(), ObsNormalizer.from_vec_normalize(vec).settings()
        if mine != theirs:
            raise SafeFormatError(
                f"{where}: normalisation settings {mine} differ from the run's {theirs}"
            )
        self.check_fits(vec.observation_space, where)
        for k in self.keys:
            rms = vec.obs_rms[k]
            rms.mean, rms.var, rms.count = self.mean[k].copy(), self.var[k].copy(), self.count[k]
        vec.ret_rms.mean = np.array(self.ret_mean, dtype=np.float64)
        vec.ret_rms.var = np.array(self.ret_var, dtype=np.float64)
        vec.ret_rms.count = self.ret_count


def _check_settings(settings: Any, where: str) -> dict[str, Any]:
    """The settings of :meth:`ObsNormalizer.settings`, checked by type and range."""
    if not isinstance(settings, dict):
        raise SafeFormatError(f"{where}: expected a mapping, got {type(settings).__name__}")
    for name in ("keys", "clip_obs", "epsilon", "norm_reward", "clip_reward", "gamma"):
        if name not in settings:
            raise SafeFormatError(f"{where}.{name}: missing")
    keys = settings["keys"]
    if (
        not isinstance(keys, list)
        or len(keys) > MAX_SPACE_KEYS
        or not all(isinstance(k, str) for k in keys)
        or len(set(keys)) != len(keys)
    ):
        raise SafeFormatError(
            f"{where}.keys: expected a list of at most {MAX_SPACE_KEYS} distinct names"
        )
    out: dict[str, Any] = {"keys": list(keys)}
    for name in ("clip_obs", "epsilon", "clip_reward", "gamma"):
        value = settings[name]
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not ok or not math.isfinite(value) or value <= 0 or (name == "gamma" and value > 1):
            valid = "in (0, 1]" if name == "gamma" else "a finite number > 0"
            raise SafeFormatError(f"{where}.{name}: must be {valid}, got {value!r}")
        out[name] = float(value)
    if not isinstance(settings["norm_reward"], bool):
        raise SafeFormatError(f"{where}.norm_reward: expected a boolean")
    out["norm_reward"] = settings["norm_reward"]
    return out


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
