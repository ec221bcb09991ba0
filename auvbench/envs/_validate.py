"""Validation helpers shared by the world model and the envs: every error names its field.

Two kinds of error, as Python's own conventions have them:

* a value of the wrong *type* (``speed="1.5"``, ``randomize="False"``, a scene that is a string)
  raises :class:`FieldTypeError`, a ``TypeError`` (it also derives from ``ValueError``, which these
  checks raised before, so callers that caught that keep working);
* a value of the right type outside its bounds (``dt=0``, ``speed=1e300``, an action of shape
  (3,)) raises ``ValueError``.

Every dataclass of the world model calls :func:`check_fields` first in its ``__post_init__``: it
walks the fields with their annotations (``float``, ``int``, ``bool``, ``str``, ``X | None``,
``tuple[float, float, float]``, ``tuple[X, ...]``, classes), so a new field is checked by its
annotation alone. Stepping an episode that has ended raises :class:`ResetNeededError`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
import reprlib
import types
import typing
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium
import numpy as np
from numpy.typing import NDArray

#: Largest magnitude of any real field of the world model, in its SI unit (1000 km, 11.6 days,
#: 1e6 m/s, ...). No physical field comes near it; tighter physical bounds are stated beside
#: each field. The cap keeps products of a few fields (squared distances, ``B^2 sin^2`` of the
#: jet) far from float overflow, so no accepted value ends in inf or NaN.
MAX_MAGNITUDE = 1e6


class FieldTypeError(TypeError, ValueError):
    """A field (or argument) holds a value of the wrong type; the message names the field.

    A ``TypeError``; also a ``ValueError`` because the checks before it raised ``ValueError`` for
    these inputs (as numpy's ``AxisError`` is both a ``ValueError`` and an ``IndexError``).
    """


class ResetNeededError(gymnasium.error.ResetNeeded, RuntimeError):
    """``step()`` before the first ``reset()`` or after the episode ended.

    Gymnasium's ``ResetNeeded`` (what its order-enforcing wrapper raises); also a
    ``RuntimeError``, which the envs raised before for a step before the first reset.
    """


@dataclass(frozen=True)
class Interval:
    """Allowed values of a field: ``[low, high]``, either end open, in ``unit``.

    The bounds of the world model are constants of this type (e.g.
    :data:`auvbench.envs.kinematics.SPEED_BOUNDS`); their messages print the interval, the unit
    and the constant's name, so a user can find the bound.
    """

    low: float
    """Lower end."""
    high: float
    """Upper end."""
    unit: str
    """Unit, for messages (``"m/s"``, ``"rad"``, ``""``)."""
    constant: str
    """Name of the constant that holds this interval, for messages."""
    open_low: bool = False
    """Exclude ``low``."""
    open_high: bool = False
    """Exclude ``high``."""

    def __str__(self) -> str:
        lo = "(" if self.open_low else "["
        hi = ")" if self.open_high else "]"
        return f"{lo}{self.low:g}, {self.high:g}{hi} {self.unit}".rstrip()

    def __contains__(self, value: float) -> bool:
        above = value > self.low if self.open_low else value >= self.low
        below = value < self.high if self.open_high else value <= self.high
        return bool(above and below)

    def check(self, name: str, value: float) -> float:
        """Raise ``ValueError`` naming ``name`` and this bound unless ``value`` lies inside.

        :param name: field name, e.g. ``"Vehicle.speed"``.
        :param value: a real number (already type-checked).
        :return: the value as a float.
        """
        v = float(value)
        if v not in self:
            raise ValueError(f"{name}: must be in {self} ({self.constant}), got {_show(value)}")
        return v


# ------------------------------------------------------------------------------- values


def _show(value: Any) -> str:
    """``value`` for a message: its repr, shortened (a huge int or array stays readable)."""
    return reprlib.repr(value)


def _typed(value: Any) -> str:
    """``"str '1.5'"``: the type and the shortened repr of ``value``."""
    return f"{type(value).__name__} {_show(value)}"


def is_real(value: Any) -> bool:
    """Whether ``value`` is a real number: int, float, numpy integer or floating; not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def is_integer(value: Any) -> bool:
    """Whether ``value`` is an integer (int or numpy integer), not a bool."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool | np.bool_)


def check_real(name: str, value: Any) -> float:
    """Raise naming ``name`` unless ``value`` is a real number, finite and within
    :data:`MAX_MAGNITUDE`.

    :raises FieldTypeError: not a real number (a str, a bool, None, ...).
    :raises ValueError: NaN, inf or larger in magnitude than :data:`MAX_MAGNITUDE`.
    :return: the value as a float.
    """
    if not is_real(value):
        raise FieldTypeError(f"{name}: must be a real number, got {_typed(value)}")
    try:
        v = float(value)
    except OverflowError:  # an int beyond the float range: too big, not infinite
        v = 2.0 * MAX_MAGNITUDE if value > 0 else -2.0 * MAX_MAGNITUDE
    if not math.isfinite(v):
        raise ValueError(f"{name}: must be finite, got {_show(value)}")
    if abs(v) > MAX_MAGNITUDE:
        raise ValueError(
            f"{name}: must be at most {MAX_MAGNITUDE:g} in magnitude (MAX_MAGNITUDE), "
            f"got {_show(value)}"
        )
    return v


def check_positive(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """Raise naming ``name`` unless ``value`` is a finite real number > 0 (>= 0)."""
    v = check_real(name, value)
    if v < 0 or (v == 0 and not allow_zero):
        raise ValueError(f"{name} must be {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    return v


# ------------------------------------------------------------------------- annotations


@functools.cache
def _field_types(cls: type) -> tuple[tuple[str, Any], ...]:
    """``(name, annotation)`` of each dataclass field of ``cls``, resolved once per class."""
    hints = typing.get_type_hints(cls)
    return tuple((f.name, hints[f.name]) for f in dataclasses.fields(cls))


def check_fields(obj: Any, owner: str | None = None) -> None:
    """Raise naming the field unless every field of the dataclass ``obj`` holds a value of its
    annotated type (:func:`check_type`).

    Nested dataclasses (a task's ``sonar``, its obstacles) validated themselves when they were
    built; here they are checked to be instances of their class.

    :param obj: a dataclass instance (called from its ``__post_init__``).
    :param owner: prefix of the field names in messages (default: the class name).
    """
    owner = type(obj).__name__ if owner is None else owner
    for name, hint in _field_types(type(obj)):
        check_type(f"{owner}.{name}", getattr(obj, name), hint)


#: Words for the scalar annotations, singular and plural.
_NOUNS: dict[Any, tuple[str, str]] = {
    float: ("a real number", "real numbers"),
    int: ("an integer", "integers"),
    bool: ("a bool", "bools"),
    str: ("a str", "strs"),
}
#: Whether a value matches a scalar annotation other than ``float`` (see :func:`check_real`).
_SCALAR_CHECKS: dict[Any, Callable[[Any], bool]] = {
    int: is_integer,
    bool: lambda v: isinstance(v, bool | np.bool_),
    str: lambda v: isinstance(v, str),
}


def describe(hint: Any, plural: bool = False) -> str:
    """The annotation ``hint`` in words, for messages (``"a tuple of 3 real numbers"``)."""
    if hint in _NOUNS:
        return _NOUNS[hint][plural]
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is tuple:
        head = "tuples" if plural else "a tuple"
        if len(args) == 2 and args[1] is Ellipsis:
            return f"{head} of {describe(args[0], True)}"
        if len(set(args)) == 1:
            return f"{head} of {len(args)} {describe(args[0], True)}"
        return f"{head} ({', '.join(describe(a) for a in args)})"
    if origin is typing.Union or origin is types.UnionType:
        words = [describe(a, plural) for a in args if a is not type(None)]
        return " or ".join(words) + (" or None" if type(None) in args else "")
    name = getattr(hint, "__name__", repr(hint))
    return f"{name}s" if plural else f"a {name}"


def check_type(name: str, value: Any, hint: Any) -> None:
    """Raise naming ``name`` unless ``value`` matches the annotation ``hint``.

    ``float``: a real number (:func:`check_real`: finite, within :data:`MAX_MAGNITUDE`);
    ``int``: an integer; ``bool``: a bool or numpy bool; ``str``: a str; ``X | None``: None or
    an ``X``; ``tuple[X, Y, Z]``: a tuple, list or array of that length (element by element);
    ``tuple[X, ...]``: of any length; a class: an instance (a ``runtime_checkable`` protocol
    too); ``Any``: anything.

    :raises FieldTypeError: the wrong type (a str for a number, a number for a sequence, ...).
    :raises ValueError: a non-finite or huge number, or a sequence of the wrong length.
    """
    if hint is Any:
        return
    if hint is float:
        check_real(name, value)
        return
    if hint in _SCALAR_CHECKS:
        if not _SCALAR_CHECKS[hint](value):
            raise FieldTypeError(f"{name}: must be {describe(hint)}, got {_typed(value)}")
        return
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is typing.Union or origin is types.UnionType:
        if value is None and type(None) in args:
            return
        rest = [a for a in args if a is not type(None)]
        if len(rest) == 1:
            if value is None:
                raise FieldTypeError(f"{name}: must be {describe(hint)}, got None")
            check_type(name, value, rest[0])
            return
        if not all(isinstance(a, type) for a in rest):  # pragma: no cover - not in our fields
            raise NotImplementedError(f"check_type: unsupported annotation {hint!r}")
        if not isinstance(value, tuple(rest)):
            raise FieldTypeError(f"{name}: must be {describe(hint)}, got {_typed(value)}")
        return
    if origin is tuple:
        _check_sequence(name, value, hint, args)
        return
    if not isinstance(hint, type):  # pragma: no cover - a programming error in an annotation
        raise NotImplementedError(f"check_type: unsupported annotation {hint!r}")
    if not isinstance(value, hint):
        raise FieldTypeError(f"{name}: must be {describe(hint)}, got {_typed(value)}")


def _check_sequence(name: str, value: Any, hint: Any, args: tuple[Any, ...]) -> None:
    """:func:`check_type` for ``tuple[...]`` annotations: a tuple, list or array, by element."""
    if not isinstance(value, tuple | list | np.ndarray) or np.ndim(value) == 0:
        raise FieldTypeError(f"{name}: must be {describe(hint)}, got {_typed(value)}")
    if len(args) == 2 and args[1] is Ellipsis:
        args = (args[0],) * len(value)
    elif len(value) != len(args):
        raise ValueError(f"{name}: must have {len(args)} components, got {len(value)}")
    for i, (v, a) in enumerate(zip(value, args, strict=True)):
        check_type(f"{name}[{i}]", v, a)


# ------------------------------------------------------------------------ env arguments


def check_options(options: Any, allowed: Collection[str]) -> dict[str, Any]:
    """The ``options`` of a ``reset`` as a new dict, every key one of ``allowed``.

    :param options: ``None`` or a mapping.
    :param allowed: the keys the env understands.
    :raises FieldTypeError: ``options`` is neither None nor a mapping.
    :raises ValueError: an unknown key (a misspelt option must not be ignored).
    """
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise FieldTypeError(f"options: must be a dict or None, got {_typed(options)}")
    unknown = [k for k in options if k not in allowed]
    if unknown:
        raise ValueError(f"options: unknown key(s) {unknown}; valid: {sorted(allowed)}")
    return dict(options)


def check_action(name: str, value: Any, shape: tuple[int, ...]) -> NDArray[np.float64]:
    """An action (or a batch of them) as float64, of exactly ``shape``.

    No reshaping: a transposed (2, N) batch or a flat (2N,) array would hand each slot another
    slot's action, so any other shape is an error.

    :param name: ``"action"`` or ``"actions"``.
    :param value: the array-like the user passed.
    :param shape: the required shape, e.g. ``(2,)`` or ``(num_envs, 2)``.
    :raises FieldTypeError: not an array of real numbers (strings, bools, None, objects).
    :raises ValueError: another shape.
    :return: the action as a float64 array (the input itself when it is one).
    """
    arr = np.asarray(value)
    if arr.dtype.kind not in "fiu":
        raise FieldTypeError(f"{name}: must be an array of real numbers, got dtype {arr.dtype}")
    if arr.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {arr.shape}")
    return arr.astype(np.float64, copy=False)
