"""Custom scenes: a :class:`~auvbench.envs.tasks.Task` from plain data (a dict or a YAML file),
and the task behind any registered Gymnasium id whose env is an auvbench env
(:func:`env_task`: ``gymnasium.register(id="my/Scene-v0", entry_point="auvbench.envs:AUVEnv",
kwargs={"task": my_task})``, or any entry point that returns an :class:`AUVEnv`).

A scene file holds the task's fields by name (units as in :class:`~auvbench.envs.tasks.Task`);
nested objects are mappings with a ``type``, the class name (case-insensitive)::

    name: MyScene                      # optional (default "Custom")
    base: UTrap                        # optional: a registered task whose values are the defaults
    start: [0, 0, 0]                   # m
    goal: [20, 20, 15]                 # m
    randomize: false                   # the paper-exact form: this very scene every episode
    obstacles:
      - {type: Sphere, center: [10, 9, 7], radius: 1.5, influence: 3}
      - {type: Cuboid, center: [5, 12, 6], half_extents: [1, 2, 1], yaw: 0.5}   # or rotation
      - {type: UShape, center: [15, 15, 11], opening: [-1, -1, -0.75]}
    current: {type: MeanderingJet, peak_speed: 0.5}       # UniformCurrent {vector}, NoCurrent
    planner_params:                    # the scripted planners' parameters on this scene
      mpf: {l1: 2.0, l2: 3.0, a: 0.5, d_o: 3.0}
    sonar: {max_range: 15}             # Sonar fields; reward: RewardWeights fields

A misspelt key, an unknown ``type``, a value of the wrong type or out of bounds raises naming
it (``scene.obstacles[1].radius: ...``; the file name leads the message of
:func:`task_from_yaml`). The planner parameter *names* are checked by the planner when it is
reset on the task (the envs layer does not know the planners). :func:`task_to_dict` is the
inverse (``task_from_dict(task_to_dict(t)) == t``); YAML is read with ``yaml.safe_load``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import yaml

import auvbench.envs.current as current_module
from auvbench.envs._validate import FieldTypeError
from auvbench.envs.auv_env import AUVEnv
from auvbench.envs.obstacles import Cuboid, Sphere, UShape
from auvbench.envs.sonar import Sonar
from auvbench.envs.tasks import TASKS, RewardWeights, Task, make_task
from auvbench.records import write_atomic

#: Obstacle classes by the lower-cased ``type`` of a scene file.
OBSTACLE_TYPES: dict[str, type] = {c.__name__.lower(): c for c in (Sphere, Cuboid, UShape)}
#: Current-field classes by the lower-cased ``type`` of a scene file: every dataclass of
#: :mod:`auvbench.envs.current` with a ``velocity`` method (``MeanderingJet``,
#: ``UniformCurrent``, ``NoCurrent``, ...).
CURRENT_TYPES: dict[str, type] = {
    c.__name__.lower(): c
    for c in vars(current_module).values()
    if isinstance(c, type)
    and dataclasses.is_dataclass(c)
    and c.__module__ == current_module.__name__
    and callable(getattr(c, "velocity", None))
}
#: The Euler-angle keys a cuboid may give instead of ``rotation`` (``Cuboid.from_euler``), rad.
EULER_KEYS = ("yaw", "pitch", "roll")
#: Task fields that hold nested dataclasses, and the class each is built as.
_NESTED = {"sonar": Sonar, "reward": RewardWeights}


def _mapping(where: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise FieldTypeError(
            f"{where}: must be a mapping, got {type(value).__name__} {value!r:.60}"
        )
    bad = [k for k in value if not isinstance(k, str)]
    if bad:
        raise FieldTypeError(f"{where}: keys must be str, got {bad[0]!r}")
    return dict(value)


def _build(where: str, cls: type, fields: dict[str, Any], factory: Any = None) -> Any:
    """``cls(**fields)`` (or ``factory``), an unknown key or a bad value named under ``where``."""
    known = {f.name for f in dataclasses.fields(cls)}
    if factory is not None:
        known |= set(EULER_KEYS)
    unknown = sorted(set(fields) - known)
    if unknown:
        raise TypeError(f"{where}: unknown key(s) {unknown}; valid: {sorted(known)}")
    try:
        return (factory or cls)(**fields)
    except FieldTypeError as exc:
        raise FieldTypeError(f"{where}: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise type(exc)(f"{where}: {exc}") from None


def _typed(where: str, value: Any, types: dict[str, type]) -> Any:
    """The object a ``{type: ..., field: value}`` mapping describes."""
    fields = _mapping(where, value)
    kind = fields.pop("type", None)
    if not isinstance(kind, str) or kind.lower() not in types:
        names = ", ".join(c.__name__ for c in types.values())
        raise ValueError(f"{where}.type: must be one of {names}, got {kind!r}")
    cls = types[kind.lower()]
    if cls is Cuboid and any(k in fields for k in EULER_KEYS):
        if "rotation" in fields:
            raise ValueError(f"{where}: give rotation or {'/'.join(EULER_KEYS)}, not both")
        return _build(where, cls, fields, factory=Cuboid.from_euler)
    return _build(where, cls, fields)


def task_from_dict(data: Mapping[str, Any], where: str = "scene") -> Task:
    """Build a task from plain data (the module docstring shows the keys).

    :param data: the task's fields by name; ``base`` (optional) names a registered task whose
        values are the defaults (``"Random"`` gives a :class:`~auvbench.envs.tasks.RandomTask`),
        otherwise :class:`~auvbench.envs.tasks.Task`'s defaults with the name ``"Custom"``.
    :param where: the data's name in messages (e.g. a file name).
    :raises TypeError: an unknown key (named, with the valid ones) or a value of the wrong type.
    :raises ValueError: an unknown ``type`` or ``base``, a value outside its bounds (named).
    :return: the validated task.
    """
    fields = _mapping(where, data)
    base_name = fields.pop("base", None)
    if base_name is None:
        base: Task = Task(name="Custom")
    elif isinstance(base_name, str) and base_name in TASKS:
        base = make_task(base_name)
    else:
        raise ValueError(f"{where}.base: must be one of {', '.join(TASKS)}, got {base_name!r}")
    known = {f.name for f in dataclasses.fields(base)}
    unknown = sorted(set(fields) - known)
    if unknown:
        raise TypeError(f"{where}: unknown key(s) {unknown}; valid: {sorted(known | {'base'})}")
    if "obstacles" in fields:
        obstacles = fields["obstacles"]
        if not isinstance(obstacles, list | tuple):
            raise FieldTypeError(
                f"{where}.obstacles: must be a list, got {type(obstacles).__name__}"
            )
        fields["obstacles"] = tuple(
            _typed(f"{where}.obstacles[{i}]", ob, OBSTACLE_TYPES) for i, ob in enumerate(obstacles)
        )
    if "current" in fields:
        fields["current"] = _typed(f"{where}.current", fields["current"], CURRENT_TYPES)
    for name, cls in _NESTED.items():
        if name in fields:
            fields[name] = _build(f"{where}.{name}", cls, _mapping(f"{where}.{name}", fields[name]))
    fields = {k: _tuples(v) for k, v in fields.items()}
    try:
        return base.replace(**fields)
    except FieldTypeError as exc:
        raise FieldTypeError(f"{where}: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise type(exc)(f"{where}: {exc}") from None


def _tuples(value: Any) -> Any:
    """Lists (YAML sequences) as tuples, so that a task built from data equals and hashes like
    one built in code."""
    return tuple(_tuples(v) for v in value) if isinstance(value, list) else value


def _plain(value: Any) -> Any:
    """``value`` as YAML / JSON data: tuples as lists, objects as ``{type, fields}``."""
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        out = {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
        if isinstance(value, (Sonar, RewardWeights)):
            return out
        return {"type": type(value).__name__, **out}
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    return value


def task_to_dict(task: Task) -> dict[str, Any]:
    """Every field of ``task`` as plain data (lists, numbers, strings, ``{type: ...}``
    mappings), the inverse of :func:`task_from_dict`.

    :raises TypeError: a task of a class :func:`task_from_dict` cannot rebuild.
    """
    if type(task) is not Task and not any(type(task) is type(f()) for f in TASKS.values()):
        raise TypeError(f"task_to_dict: cannot write a {type(task).__name__}")
    out: dict[str, Any] = {}
    if type(task) is not Task:
        out["base"] = next(n for n, f in TASKS.items() if type(f()) is type(task))
    for f in dataclasses.fields(task):
        value = getattr(task, f.name)
        out[f.name] = value.to_dict() if f.name == "planner_params" else _plain(value)
    return out


def task_from_yaml(path: str | Path) -> Task:
    """Build a task from a YAML scene file (``yaml.safe_load``; see the module docstring).

    :raises OSError: the file cannot be read.
    :raises ValueError: not YAML, or a field outside its bounds (messages name the file and
        the field); ``TypeError``: an unknown key or a value of the wrong type.
    """
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({' '.join(str(exc).split())})") from None
    return task_from_dict(data if data is not None else {}, where=str(path))


def task_to_yaml(task: Task, path: str | Path) -> Path:
    """Write ``task`` as a YAML scene file that :func:`task_from_yaml` reads back equal.

    :return: the path written.
    """
    return write_atomic(path, yaml.safe_dump(task_to_dict(task), sort_keys=False))


def builtin_task_name(task_id: str) -> str | None:
    """The short name of a task :func:`~auvbench.envs.tasks.make_task` builds (``"GNRON"`` for
    ``"GNRON"`` or ``"auvbench/GNRON-v0"``), ``None`` for any other string."""
    short = task_id.removeprefix("auvbench/").removesuffix("-v0")
    if task_id not in (short, f"auvbench/{short}-v0"):
        return None
    try:
        make_task(short)
    except KeyError:
        return None
    return short


def env_task(task_id: str | Task, **overrides: Any) -> tuple[Task, int | None]:
    """The task an evaluation runs for ``task_id``, and the step limit its registration sets.

    :param task_id: a :class:`Task`; a task name or its id (``"GNRON"``,
        ``"auvbench/GNRON-v0"``); or any registered Gymnasium id whose env is an auvbench env
        (``"my/Scene-v0"``, or ``"my_module:my/Scene-v0"`` to import the module that registers
        it): the env is made once with ``gymnasium.make`` and its ``unwrapped.task`` is taken.
        Wrappers of that env are not part of the task (the batched evaluation steps the task);
        the registration's ``max_episode_steps`` is returned, for the caller to cut episodes.
    :param overrides: task fields to replace.
    :raises KeyError: neither a task name nor a registered id (one line, names it).
    :raises FieldTypeError: ``task_id`` is not a str or Task, or the id's env is not an auvbench
        env (names its class).
    :return: ``(task, max_episode_steps or None)``.
    """
    if isinstance(task_id, Task):
        return (task_id.replace(**overrides) if overrides else task_id), None
    if not isinstance(task_id, str):
        raise FieldTypeError(
            f"task_id: must be a task name, an env id or a Task, got {type(task_id).__name__}"
        )
    short = builtin_task_name(task_id)
    if short is not None:
        return make_task(short, **overrides), None
    try:
        spec = gym.spec(task_id)
    except (gym.error.Error, ModuleNotFoundError) as exc:
        raise KeyError(
            f"unknown task {task_id!r}: not a task name ({', '.join(TASKS)}) and not "
            f"a registered Gymnasium id ({' '.join(str(exc).split())}); register your scene with "
            "gymnasium.register(id, entry_point='auvbench.envs:AUVEnv', kwargs={'task': task})"
        ) from None
    env = gym.make(spec, disable_env_checker=True)
    try:
        core = env.unwrapped
        if not isinstance(core, AUVEnv):
            raise FieldTypeError(
                f"task_id {task_id!r}: not an auvbench env (gymnasium.make gives "
                f"{type(core).__name__}, not an AUVEnv)"
            )
        task = core.task
    finally:
        env.close()
    return (task.replace(**overrides) if overrides else task), spec.max_episode_steps
