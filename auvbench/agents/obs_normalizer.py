"""Observation normalisation without ``VecNormalize``: its statistics as plain, checked data.

:class:`ObsNormalizer` copies a ``VecNormalize``'s statistics, applies them exactly as it does,
stores them as JSON settings and ``.npz`` arrays (no pickle), and reads them back checked by type,
range and shape; it can put them back into a fresh ``VecNormalize`` (a resumed run).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

from auvbench.agents.safe_files import AGENT_FILE, NORM_FILE, SafeFormatError
from auvbench.agents.space_json import MAX_SPACE_KEYS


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
        :param arrays: name -> array (e.g. :func:`~auvbench.agents.safe_files.read_arrays` of a
            ``vecnormalize.npz``).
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
