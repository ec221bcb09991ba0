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
annotation alone. The same walk (:class:`TypeChecker`) also reads ``Literal[...]``, ``list[X]``,
``dict[K, V]`` and unions of any of these; the agents' settings files are checked by it with
their own rules (any finite number; a dataclass field may be written as a mapping of its
fields). Stepping an episode that has ended raises :class:`ResetNeededError`.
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
from typing import Any, Literal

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

    :param message: the message, starting with the field name.
    :param field: the field name (``""`` where the raiser gave none); the annotation checks
        always give it, with ``expected`` and ``value``, so a caller can word the message its
        own way (the agents' settings say ``expected an integer, got 1.5``).
    :param expected: what the field must hold, in words (:meth:`TypeChecker.describe`).
    :param value: the value refused.
    """

    def __init__(self, message: str, *, field: str = "", expected: str = "", value: Any = None):
        super().__init__(message)
        self.field, self.expected, self.value = field, expected, value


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


def _wrong_type(name: str, expected: str, value: Any) -> FieldTypeError:
    """The :class:`FieldTypeError` of ``name`` holding ``value`` where it must hold
    ``expected`` (words, e.g. ``"a real number"``)."""
    return FieldTypeError(
        f"{name}: must be {expected}, got {_typed(value)}",
        field=name,
        expected=expected,
        value=value,
    )


def check_real(name: str, value: Any, *, bounded: bool = True) -> float:
    """Raise naming ``name`` unless ``value`` is a real number, finite and (``bounded``) within
    :data:`MAX_MAGNITUDE`.

    :param bounded: also refuse a magnitude above :data:`MAX_MAGNITUDE` (the world model's
        fields); ``False``: any finite number.
    :raises FieldTypeError: not a real number (a str, a bool, None, ...).
    :raises ValueError: NaN, inf or (``bounded``) larger in magnitude than
        :data:`MAX_MAGNITUDE`.
    :return: the value as a float.
    """
    if not is_real(value):
        raise _wrong_type(name, "a real number", value)
    try:
        v = float(value)
    except OverflowError:  # an int beyond the float range: too big (unbounded: not finite)
        big = 2.0 * MAX_MAGNITUDE if bounded else math.inf
        v = big if value > 0 else -big
    if not math.isfinite(v):
        raise ValueError(f"{name}: must be finite, got {_show(value)}")
    if bounded and abs(v) > MAX_MAGNITUDE:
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
def field_types(cls: type) -> tuple[tuple[str, Any], ...]:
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
    for name, hint in field_types(type(obj)):
        WORLD.check(f"{owner}.{name}", getattr(obj, name), hint)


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
#: ``build(cls, mapping, name)``: the dataclass ``cls`` from a mapping of its fields, raising
#: a ``ValueError`` that names the field (see :attr:`TypeChecker.build`).
Builder = Callable[[type, Mapping[str, Any], str], Any]


@dataclass(frozen=True)
class TypeChecker:
    """Checks a value against an annotation and returns it in the annotated form; every error
    names the field. :data:`WORLD` holds the world model's rules (:func:`check_type`).

    ``float``: a real number (:func:`check_real`; as a float); ``int``: an integer (as an int);
    ``bool``: a bool or numpy bool; ``str``: a str; ``Literal[a, b]``: one of the values, of
    the same type; ``X | None`` and other unions: a value of one of the options (the first
    that takes it); ``tuple[X, Y, Z]``: a tuple, list or array of that length, element by
    element (returned as it is); ``tuple[X, ...]``: of any length; ``list[X]``: a list or tuple
    (as a new list); ``dict[K, V]``: a mapping (as a new dict, keys and values checked); a
    class: an instance (a ``runtime_checkable`` protocol too), or with :attr:`build` a
    dataclass given as a mapping of its fields; ``Any``: anything.
    """

    bounded: bool = True
    """Real numbers within :data:`MAX_MAGNITUDE` (the world model's fields); ``False``: any
    finite number (a setting such as a gradient-clipping norm may be huge)."""
    build: Builder | None = None
    """Builds a dataclass annotation's value from a mapping of its fields (the nested sections
    of a settings file); ``None``: such a field takes only an instance. Messages then describe
    the dataclass by its fields (``a schedule {schedule, start, end}``)."""

    def describe(self, hint: Any, plural: bool = False) -> str:
        """The annotation ``hint`` in words, for messages (``"a tuple of 3 real numbers"``)."""
        if hint in _NOUNS:
            return _NOUNS[hint][plural]
        origin, args = typing.get_origin(hint), typing.get_args(hint)
        if origin is tuple:
            head = "tuples" if plural else "a tuple"
            if len(args) == 2 and args[1] is Ellipsis:
                return f"{head} of {self.describe(args[0], True)}"
            if len(set(args)) == 1:
                return f"{head} of {len(args)} {self.describe(args[0], True)}"
            return f"{head} ({', '.join(self.describe(a) for a in args)})"
        if origin is list:
            return f"{'lists' if plural else 'a list'} of {self.describe(args[0], True)}"
        if origin is dict:
            keys, values = (self.describe(a, True) for a in args)
            return f"{'mappings' if plural else 'a mapping'} of {keys} to {values}"
        if origin is Literal:
            return "one of " + ", ".join(repr(a) for a in args)
        if origin is typing.Union or origin is types.UnionType:
            words = [self.describe(a, plural) for a in args if a is not type(None)]
            return " or ".join(words) + (" or None" if type(None) in args else "")
        if hint is Any:
            return "anything"
        name = getattr(hint, "__name__", repr(hint))
        if self.build is not None and dataclasses.is_dataclass(hint):
            fields = ", ".join(f.name for f in dataclasses.fields(hint))
            return f"{name.lower()}s {{{fields}}}" if plural else f"a {name.lower()} {{{fields}}}"
        return f"{name}s" if plural else f"a {name}"

    def check(self, name: str, value: Any, hint: Any) -> Any:
        """``value`` in the form of the annotation ``hint`` (see the class), or an error naming
        ``name``.

        :raises FieldTypeError: the wrong type (a str for a number, a number for a sequence, a
            value outside a ``Literal``, ...).
        :raises ValueError: a non-finite or (:attr:`bounded`) huge number, a sequence of the
            wrong length, or what :attr:`build` refused.
        """
        if hint is Any:
            return value
        if hint is float:
            return check_real(name, value, bounded=self.bounded)
        if hint in _SCALAR_CHECKS:
            if not _SCALAR_CHECKS[hint](value):
                raise self.wrong(name, hint, value)
            return hint(value)
        origin, args = typing.get_origin(hint), typing.get_args(hint)
        if origin is typing.Union or origin is types.UnionType:
            return self._union(name, value, hint, args)
        if origin is Literal:
            if any(type(value) is type(a) and value == a for a in args):
                return value
            raise self.wrong(name, hint, value)
        if origin is tuple:
            self._tuple(name, value, hint, args)
            return value
        if origin in (list, dict):
            return self._collection(name, value, hint, args)
        if not isinstance(hint, type):  # pragma: no cover - a programming error in an annotation
            raise NotImplementedError(f"check_type: unsupported annotation {hint!r}")
        if isinstance(value, hint):
            return value
        if self.build is not None and dataclasses.is_dataclass(hint) and isinstance(value, Mapping):
            return self.build(hint, value, name)
        raise self.wrong(name, hint, value)

    def wrong(self, name: str, hint: Any, value: Any) -> FieldTypeError:
        """The error of ``name`` holding ``value``, not a value of ``hint``."""
        return _wrong_type(name, self.describe(hint), value)

    def _union(self, name: str, value: Any, hint: Any, args: tuple[Any, ...]) -> Any:
        """:meth:`check` for a union: ``None`` where it is an option, else the first option
        that takes the value."""
        if value is None and type(None) in args:
            return None
        rest = [a for a in args if a is not type(None)]
        if len(rest) == 1:  # X | None: X's own message
            if value is None:
                raise self.wrong(name, hint, value)
            return self.check(name, value, rest[0])
        errors: list[ValueError] = []
        for option in rest:
            try:
                return self.check(name, value, option)
            except ValueError as exc:  # FieldTypeError is one too
                errors.append(exc)
        # A value of a right type but refused (nan for `float | Schedule`, a schedule with a
        # bad field): say that, not the list of types.
        for exc in errors:
            if not (isinstance(exc, FieldTypeError) and exc.field == name):
                raise exc
        raise self.wrong(name, hint, value)

    def _tuple(self, name: str, value: Any, hint: Any, args: tuple[Any, ...]) -> None:
        """:meth:`check` for ``tuple[...]``: a tuple, list or array, element by element."""
        if not isinstance(value, tuple | list | np.ndarray) or np.ndim(value) == 0:
            raise self.wrong(name, hint, value)
        if len(args) == 2 and args[1] is Ellipsis:
            args = (args[0],) * len(value)
        elif len(value) != len(args):
            raise ValueError(f"{name}: must have {len(args)} components, got {len(value)}")
        for i, (v, a) in enumerate(zip(value, args, strict=True)):
            self.check(f"{name}[{i}]", v, a)

    def _collection(self, name: str, value: Any, hint: Any, args: tuple[Any, ...]) -> Any:
        """:meth:`check` for ``list[X]`` (a list or tuple) and ``dict[K, V]`` (a mapping): a new
        list or dict of the checked items."""
        if typing.get_origin(hint) is list:
            if not isinstance(value, list | tuple):
                raise self.wrong(name, hint, value)
            return [self.check(f"{name}[{i}]", v, args[0]) for i, v in enumerate(value)]
        if not isinstance(value, Mapping):
            raise self.wrong(name, hint, value)
        key_hint, item_hint = args
        return {
            self.check(f"{name} key {k!r}", k, key_hint): self.check(f"{name}.{k}", v, item_hint)
            for k, v in value.items()
        }


#: The world model's rules: real numbers within :data:`MAX_MAGNITUDE`, a dataclass field
#: holds an instance.
WORLD = TypeChecker()


def describe(hint: Any, plural: bool = False) -> str:
    """The annotation ``hint`` in words, for messages (:meth:`TypeChecker.describe` of
    :data:`WORLD`)."""
    return WORLD.describe(hint, plural)


def check_type(name: str, value: Any, hint: Any) -> Any:
    """Raise naming ``name`` unless ``value`` matches the annotation ``hint``, by the world
    model's rules (:data:`WORLD`, :meth:`TypeChecker.check`).

    :raises FieldTypeError: the wrong type (a str for a number, a number for a sequence, ...).
    :raises ValueError: a non-finite or huge number, or a sequence of the wrong length.
    :return: the value in the annotated form (a float for ``float``, ...).
    """
    return WORLD.check(name, value, hint)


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
