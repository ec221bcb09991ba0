"""Observation and action spaces as JSON data, read back bounded.

:func:`space_to_json` writes a ``Box`` or a ``Dict`` of ``Box`` spaces; :func:`space_from_json`
reads one back only within the limits below (float dtypes, a small rank, at most
:data:`MAX_SPACE_ELEMENTS` values, bounds of the declared shape), so that a forged description
cannot exhaust memory or fail late, naming the field that it breaks.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces

from auvbench.agents.safe_files import SafeFormatError

#: Most values of an observation (all keys together) or action space.
MAX_SPACE_ELEMENTS = 65_536
#: Most keys of a ``Dict`` observation space.
MAX_SPACE_KEYS = 16
#: Most dimensions of a ``Box`` space.
MAX_SPACE_RANK = 3
#: ``Box`` dtypes the format holds.
BOX_DTYPES = ("float32", "float64")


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
