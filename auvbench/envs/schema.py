"""The step-output schema: every ``info`` key declared once, and the views derived from it.

:data:`INFO_FIELDS` lists the keys every step (and reset) reports, :data:`OPTIONAL_FIELDS` those
a vector env adds on request; each :class:`InfoField` names its key, its kind, dtype and per-slot
shape, its meaning with units, and how it is read from a :class:`~auvbench.envs.physics.Batch`.
The keys of SPEC section 9 (``success``, ``collision``, ``position``, ``time``,
``distance_to_goal``, ``min_clearance``, ``reward_terms``) are public names. Every front end
builds its info from these declarations, so the forms cannot drift apart:

* :func:`slot_info`: the single env's ``info`` (:class:`~auvbench.envs.auv_env.AUVEnv`): Python
  ``bool``/``int``/``float`` for numbers, arrays of its own otherwise, ``reward_terms`` a dict of
  floats;
* :func:`batched` and :func:`with_masks`: the Gymnasium vector-env form
  (:class:`~auvbench.envs.vector_env.AUVVectorEnv`): one array per key with a leading slot axis
  and a ``_key`` mask per key, as ``SyncVectorEnv`` merges single envs' infos; :func:`expand`
  gives ``final_info`` (the ended slots' values, zeros / None elsewhere, masked);
* :func:`slot_view`: slot k of a batched record in the single env's form (the SB3 adapter's
  per-env info dicts, :func:`~auvbench.envs.rollout.rollout`'s episode info).

Slot i of the batched form converted by :func:`slot_view` equals, bit for bit and type for type,
what :func:`slot_info` gives the single env (``tests/envs/test_schema.py``).
"""

from __future__ import annotations

import enum
import functools
import operator
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, TypeAlias

import numpy as np
from numpy.typing import NDArray

from auvbench.envs.reward import REWARD_TERMS
from auvbench.envs.tasks import Task

#: What the schema reads its fields from: a :class:`~auvbench.envs.physics.Batch` (any object
#: with the batch's attributes). Named, not imported: the physics core imports the schema, so
#: the schema stays below it.
Batch: TypeAlias = Any

#: The slots a field is read for: one slot (an int: its value alone) or a slice / index array
#: of slots (a leading slot axis).
Rows = int | slice | NDArray[np.int64]


class Kind(enum.Enum):
    """What a key holds per slot, which decides its form in each view."""

    NUMBER = "number"
    """One number: batched ``(N,)`` of the field's dtype; per env a Python bool, int or float."""
    ARRAY = "array"
    """An array of fixed shape: batched ``(N, *shape)``; per env an array of its own."""
    OBJECT = "object"
    """Any object (a variable-length array): batched an object array ``(N,)``; per env itself."""
    TERMS = "terms"
    """Named numbers: batched a dict of ``(N,)`` float arrays; per env a dict of floats."""


_PYTHON = {np.bool_: bool, np.int64: int, np.float64: float}


@dataclass(frozen=True, eq=False)  # a declaration: equal only to itself (a fast hash)
class InfoField:
    """One key of the step output."""

    name: str
    """The key."""
    kind: Kind
    """Its form per slot (:class:`Kind`)."""
    dtype: type
    """The numpy dtype of its batched array(s): ``np.bool_``, ``np.int64``, ``np.float64`` or
    ``object``."""
    doc: str
    """Meaning and units."""
    read: Callable[[Batch, Rows], Any]
    """``read(batch, rows)``: its value in the slots ``rows`` (:data:`Rows`): one slot's
    value for an int, else with a leading slot axis; for ``TERMS`` an array with the terms
    first, ``(len(terms), ...)``. May be a view of the batch's arrays (the views copy)."""
    shape: Callable[[Task], tuple[int, ...]] = lambda task: ()
    """Per-slot shape for a task (``()`` for numbers, terms and objects)."""
    terms: tuple[str, ...] = ()
    """The names of a ``TERMS`` field, in order."""

    def to_slot(self) -> Callable[[Any], Any]:
        """The function that turns one slot's value (as :attr:`read` gives it for an int) into
        the single env's form."""
        if self.kind is Kind.NUMBER:
            return _PYTHON[self.dtype]
        if self.kind is Kind.ARRAY:
            return np.ndarray.copy
        if self.kind is Kind.TERMS:
            names = self.terms
            return lambda value: dict(zip(names, value.tolist(), strict=True))
        return lambda value: value


def _attr(name: str) -> Callable[[Batch, Rows], Any]:
    """Read the rows of the batch's per-slot array ``name``."""
    get = operator.attrgetter(name)
    return lambda b, rows: get(b)[rows]


def _number(name: str, dtype: type, doc: str, read: Callable | None = None) -> InfoField:
    return InfoField(name, Kind.NUMBER, dtype, doc, read or _attr(name))


def _goal_tolerance(b: Batch, rows: Rows) -> float | NDArray[np.float64]:
    tolerance = float(b.task.goal_tolerance)  # one task for every slot
    return tolerance if _one(rows) else np.full(len(b.time[rows]), tolerance)


def _sonar_points(b: Batch, rows: Rows) -> np.ndarray:
    sonar = b.task.sonar
    if _one(rows):
        return sonar.hit_points(b.state[rows, :3], b.rotation[rows], b.true_ranges[rows])
    idx = np.arange(b.n)[rows]
    points = np.empty(len(idx), dtype=object)
    for k, i in enumerate(idx):
        points[k] = sonar.hit_points(b.state[i, :3], b.rotation[i], b.true_ranges[i])
    return points


def _one(rows: Rows) -> bool:
    return isinstance(rows, int | np.integer)


#: The goal radii at which every episode's success is recorded, m (``info["success_at"]``,
#: ``info["passage_time"]``, in this order): the paper's 0.02 m, then 0.1, 0.25 and 0.5 m.
#: Declared here, with the keys that report them; the physics core records them
#: (:meth:`auvbench.envs.physics.Batch.step`).
SUCCESS_RADII: tuple[float, ...] = (0.02, 0.1, 0.25, 0.5)


def _radii(task: Task) -> tuple[int, ...]:
    return (len(SUCCESS_RADII),)


def _per_radius(name: str) -> Callable[[Batch, Rows], Any]:
    """Read the batch's ``(len(SUCCESS_RADII), N)`` array ``name`` with the slots first."""
    get = operator.attrgetter(name)
    return lambda b, rows: get(b)[:, rows].T


#: Every key of every step's and reset's ``info``, in the order the dicts hold them.
INFO_FIELDS: tuple[InfoField, ...] = (
    _number("success", np.bool_, "The swept step passed within goal_tolerance of the goal "
            "(the episode is terminated)."),
    _number("is_success", np.bool_, "success, under the name SB3's Monitor and EvalCallback "
            "read.", _attr("success")),
    _number("collision", np.bool_, "The swept step touched an obstacle first (terminated)."),
    _number("out_of_domain", np.bool_, "The vehicle left the domain box (truncated)."),
    InfoField("position", Kind.ARRAY, np.float64, "Position [x, y, z], m.",
              lambda b, rows: b.state[rows, :3], lambda task: (3,)),
    _number("time", np.float64, "Episode time, s (the last step may take a fraction of dt)."),
    _number("steps", np.int64, "Steps taken this episode."),
    _number("distance_to_goal", np.float64, "Distance to the goal now, m."),
    _number("closest_approach", np.float64, "Closest distance to the goal so far, swept along "
            "the steps, m."),
    _number("min_clearance", np.float64, "Smallest signed distance to an obstacle surface so "
            "far (at the start and each step's end), m."),
    _number("path_length", np.float64, "Distance travelled this episode, m."),
    _number("goal_tolerance", np.float64, "The tolerance success is judged at now, m (a "
            "curriculum changes it).", _goal_tolerance),
    InfoField("reward_terms", Kind.TERMS, np.float64, "The named terms of the last step's "
              "reward (all 0 after a reset); their sum is the reward "
              "(auvbench.envs.reward.step_reward).",
              lambda b, rows: b.reward_rows[:, rows], terms=REWARD_TERMS),
    _number("action_clipped", np.int64, "Actions clipped to [-1, 1] this episode.",
            _attr("clipped")),
    InfoField("state", Kind.ARRAY, np.float64, "True state [x, y, z, theta, psi], m and rad.",
              _attr("state"), lambda task: (5,)),
    InfoField("current", Kind.ARRAY, np.float64, "Current velocity at the vehicle, earth "
              "frame, m/s.", _attr("current_here"), lambda task: (3,)),
    InfoField("sonar_ranges", Kind.ARRAY, np.float64, "Exact sonar ranges (no noise or "
              "dropout), m, rows top to bottom, port to starboard. A fixed shape, so vector envs "
              "can stack it; the hit points are Sonar.hit_points(position, body_to_earth(theta, "
              "psi), sonar_ranges).", _attr("true_ranges"), lambda task: task.sonar.shape),
    InfoField("success_at", Kind.ARRAY, np.bool_, "Per radius of SUCCESS_RADII (0.02, 0.1, "
              "0.25, 0.5 m): a swept step of this episode passed within that radius of the goal "
              "before any collision (the test of success at another tolerance; first passage, "
              "kept once reached).", _per_radius("passage"), _radii),
    InfoField("passage_time", Kind.ARRAY, np.float64, "Per radius of SUCCESS_RADII: the "
              "episode time of the first passage within it, s (at the closest point of that "
              "step's segment to the goal), inf until then (not NaN: an info compares equal to "
              "itself, as Gymnasium's check_env needs).", _per_radius("passage_time"), _radii),
)  # fmt: skip

#: Keys a vector env reports on request (after those of :data:`INFO_FIELDS`, in this order).
OPTIONAL_FIELDS: tuple[InfoField, ...] = (
    InfoField("sonar_points", Kind.OBJECT, object, "Sonar hit points, (K, 3) m, earth frame "
              "(AUVVectorEnv(sonar_points=True)).", _sonar_points),
    _number("episode_seed", np.int64, "The episode's reset seed, -1 before the first "
            "(AUVVectorEnv(episode_seeds=...)).", _attr("episode_seed")),
)  # fmt: skip

#: The keys a vector env's ``SAME_STEP`` info adds where slots ended (with their masks): the
#: last observations (object array) and the last infos (:func:`expand`).
FINAL_KEYS = ("final_obs", "final_info")

_BY_NAME = {f.name: f for f in INFO_FIELDS + OPTIONAL_FIELDS}
_TO_SLOT = {f.name: f.to_slot() for f in INFO_FIELDS + OPTIONAL_FIELDS}


def field(name: str) -> InfoField:
    """The declaration of key ``name``.

    :raises KeyError: not a key of the step output.
    """
    try:
        return _BY_NAME[name]
    except KeyError:
        raise KeyError(f"{name!r} is not a key of the step output ({list(_BY_NAME)})") from None


def fields(optional: Sequence[str] = ()) -> tuple[InfoField, ...]:
    """:data:`INFO_FIELDS` and the optional fields named in ``optional`` (in declaration order).

    :raises KeyError: a name that is not an optional field.
    """
    return _fields(tuple(optional))


@functools.cache
def _fields(optional: tuple[str, ...]) -> tuple[InfoField, ...]:
    unknown = set(optional) - {f.name for f in OPTIONAL_FIELDS}
    if unknown:
        raise KeyError(f"not optional info fields: {sorted(unknown)}")
    return INFO_FIELDS + tuple(f for f in OPTIONAL_FIELDS if f.name in optional)


# ------------------------------------------------------------------------------------ views


def slot_info(batch: Batch, i: int, fields: Sequence[InfoField] = INFO_FIELDS) -> dict[str, Any]:
    """The single env's ``info``: slot ``i`` of ``batch``, numbers as Python scalars, arrays
    of its own, ``reward_terms`` a dict of floats."""
    return {name: convert(read(batch, i)) for name, read, convert in _slot_plan(tuple(fields))}


@functools.cache
def _slot_plan(fields: tuple[InfoField, ...]) -> tuple[tuple[str, Callable, Callable], ...]:
    """``(key, read, to_slot)`` per field (built once: the single env reads it every step)."""
    return tuple((f.name, f.read, _TO_SLOT[f.name]) for f in fields)


def batched(
    batch: Batch, rows: NDArray[np.int64] | None = None, fields: Sequence[InfoField] = INFO_FIELDS
) -> dict[str, Any]:
    """The values of ``rows`` (default: every slot), one fresh array per key with a leading axis
    over ``rows`` (``reward_terms`` a dict of them), without masks."""
    sl: Rows = slice(None) if rows is None else rows
    out: dict[str, Any] = {}
    for name, read, terms in _batch_plan(tuple(fields)):
        value = read(batch, sl)
        if terms:
            out[name] = {t: value[j].copy() for j, t in enumerate(terms)}
        else:
            out[name] = value.copy()
    return out


@functools.cache
def _batch_plan(fields: tuple[InfoField, ...]) -> tuple[tuple[str, Callable, tuple], ...]:
    """``(key, read, term names or ())`` per field (built once: the vector env reads it every
    step)."""
    return tuple((f.name, f.read, f.terms if f.kind is Kind.TERMS else ()) for f in fields)


def with_masks(values: dict[str, Any]) -> dict[str, Any]:
    """:func:`batched` values of every slot in the Gymnasium vector-env form, in place: after
    the keys, a ``_key`` mask (all True: every slot reports every key) per key (and per term
    inside ``reward_terms``, after the terms)."""
    every = np.ones(len(values["success"]), dtype=bool)
    for key in list(values):
        value = values[key]
        if isinstance(value, dict):  # the terms (field(key).kind is Kind.TERMS)
            for t in list(value):
                value[f"_{t}"] = every.copy()
        values[f"_{key}"] = every.copy()
    return values


def expand(values: dict[str, Any], rows: NDArray[np.int64], n: int) -> dict[str, Any]:
    """:func:`batched` values of the slots ``rows`` as arrays over all ``n`` slots (zeros, or
    None for objects, elsewhere), each key followed by its mask (True at ``rows``), as
    Gymnasium's ``_add_info`` builds ``final_info`` from the ended slots only."""
    mask = np.zeros(n, dtype=bool)
    mask[rows] = True
    out: dict[str, Any] = {}
    for key, value in values.items():
        f = field(key)
        if f.kind is Kind.TERMS:
            terms: dict[str, Any] = {}
            for t in f.terms:
                terms[t] = _spread(value[t], rows, n, f.dtype)
                terms[f"_{t}"] = mask.copy()
            out[key] = terms
        else:
            out[key] = _spread(value, rows, n, f.dtype)
        out[f"_{key}"] = mask.copy()
    return out


def _spread(value: np.ndarray, rows: NDArray[np.int64], n: int, dtype: type) -> np.ndarray:
    full = (
        np.full(n, None, dtype=object)
        if dtype is object
        else np.zeros((n, *value.shape[1:]), dtype=dtype)
    )
    full[rows] = value
    return full


def slot_view(values: dict[str, Any], k: int) -> dict[str, Any]:
    """Row ``k`` of batched values (:func:`batched`, or a vector env's info with its masks) in
    the single env's form; the masks and a ``SAME_STEP`` step's :data:`FINAL_KEYS` are left
    out (``slot_view(info["final_info"], k)`` is slot k's last info).

    :raises KeyError: a key that is not declared.
    """
    out: dict[str, Any] = {}
    for key, value in values.items():
        if key.startswith("_") or key in FINAL_KEYS:
            continue
        if field(key).kind is Kind.TERMS:
            out[key] = {t: float(value[t][k]) for t in field(key).terms}
        else:
            out[key] = _TO_SLOT[key](value[k])
    return out
