"""Small validation helpers shared by the world model: every error names its field."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def check_finite(name: str, value: Any, size: int | None = None) -> Any:
    """Raise ``ValueError`` naming ``name`` unless ``value`` is finite (and of length ``size``).

    :param name: field name used in the message, e.g. ``"Task.start"``.
    :param value: a number or a sequence of numbers.
    :param size: required length for a sequence; ``None`` for a scalar.
    :return: the value as a float, or as a tuple of floats for a sequence.
    """
    if size is None:
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a number, got {value!r}") from None
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite, got {value!r}")
        return v
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {size} numbers, got {value!r}") from None
    if arr.shape != (size,):
        raise ValueError(f"{name} must have {size} components, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {tuple(arr.tolist())}")
    return tuple(float(v) for v in arr)


def check_positive(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """Raise ``ValueError`` naming ``name`` unless ``value`` is finite and > 0 (>= 0)."""
    v = check_finite(name, value)
    if v < 0 or (v == 0 and not allow_zero):
        raise ValueError(f"{name} must be {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    return v
