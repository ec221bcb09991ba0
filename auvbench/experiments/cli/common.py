"""What every ``auvbench`` command shares: the one-line error, the parser class, argument types,
options generated from a settings dataclass, and the task / planner checks."""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import textwrap
import types
import typing
from pathlib import Path
from typing import Any, Literal, NoReturn

from auvbench.runner import BACKENDS, available_cores


class CliError(Exception):
    """A user error: printed as one line, exit status 2."""


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line (``auvbench <command>: error: ...``, with
    a pointer to ``--help``) instead of the usage block."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def nonnegative_int(text: str) -> int:
    """``argparse`` type: an integer >= 0 (seeds)."""
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def positive_int(text: str) -> int:
    """``argparse`` type: an integer >= 1 (counts)."""
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


nonnegative_int.__name__ = "non-negative integer"  # how argparse names the type in errors
positive_int.__name__ = "positive integer"
#: The ``argparse`` type of an ``int`` option, by its field's ``metadata["minimum"]``.
INT_TYPES: dict[int | None, Any] = {None: int, 0: nonnegative_int, 1: positive_int}


def field_docs(cls: type) -> dict[str, str]:
    """The docstring under each field of the dataclass ``cls`` and of its dataclass bases (the
    string literal after the field's annotated line), whitespace folded. Read from the source,
    so the class's reader and ``--help`` see one text; none where the source cannot be read."""
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if not dataclasses.is_dataclass(klass):
            continue
        try:
            body = ast.parse(textwrap.dedent(inspect.getsource(klass))).body[0].body
        except (OSError, TypeError):  # no source (a build without .py files)
            continue
        for node, after in zip(body, body[1:], strict=False):
            if (
                isinstance(node, ast.AnnAssign)
                and isinstance(node.target, ast.Name)
                and isinstance(after, ast.Expr)
                and isinstance(after.value, ast.Constant)
                and isinstance(after.value.value, str)
            ):
                docs[node.target.id] = " ".join(after.value.value.split())
    return docs


def add_dataclass_options(parser: argparse.ArgumentParser, cls: type) -> None:
    """One option of ``parser`` per field of the dataclass ``cls`` (CleanRL's settings dataclass,
    read by ``argparse``): the field's docstring is the help (:func:`field_docs`), its default
    the default (none: a required option), its name the destination, ``metadata["flags"]`` the
    flags (default ``--<name>`` with dashes), ``metadata["metavar"]`` the metavar, and its
    annotation the kind of option (:func:`option_kind`).
    """
    docs = field_docs(cls)
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        flags = f.metadata.get("flags", ("--" + f.name.replace("_", "-"),))
        kwargs = option_kind(hints[f.name], f.metadata)
        kwargs.update(dest=f.name, help=docs.get(f.name, "").replace("%", "%%"))
        if "metavar" in f.metadata:
            kwargs["metavar"] = f.metadata["metavar"]
        if f.default is dataclasses.MISSING:
            kwargs["required"] = True
        else:  # a list, as argparse gives one or more values
            kwargs["default"] = list(f.default) if isinstance(f.default, tuple) else f.default
        parser.add_argument(*flags, **kwargs)


def option_kind(hint: Any, metadata: Any) -> dict[str, Any]:
    """The ``argparse`` keyword arguments of an option annotated ``hint``: ``bool`` a switch,
    ``bool | None`` a ``--x/--no-x`` pair, ``Literal[...]`` its values as choices, ``int`` a
    number (:data:`INT_TYPES` by ``metadata["minimum"]``; ``metadata["count"]``: counted, as
    ``-vv``), ``tuple[str, ...]`` one or more values, ``str`` a value; ``X | None``: as ``X``.

    :raises TypeError: an annotation with no kind of option (a programming error).
    """
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        (hint,) = [a for a in typing.get_args(hint) if a is not type(None)]
        if hint is bool:
            return {"action": argparse.BooleanOptionalAction}
    origin = typing.get_origin(hint)
    if hint is bool:
        return {"action": "store_true"}
    if hint is int:
        if metadata.get("count"):
            return {"action": "count"}
        return {"type": INT_TYPES[metadata.get("minimum")]}
    if origin is Literal:
        return {"choices": typing.get_args(hint)}
    if origin is tuple:
        return {"nargs": "+"}
    if hint is str:
        return {}
    raise TypeError(f"option_kind: no kind of option for {hint!r}")


def add_runner_arguments(parser: argparse.ArgumentParser, unit: str = "job") -> None:
    """``--jobs`` (default: the number of cores), ``--backend`` and ``--ray-address``: how a
    command's jobs run (:func:`auvbench.runner.run_graph`); ``None`` for ``--jobs`` means
    :func:`~auvbench.runner.available_cores`."""
    parser.add_argument(
        "--jobs",
        type=positive_int,
        default=None,
        help=f"worker processes, one {unit} each (default: the number of cores, "
        f"{available_cores()} here)",
    )
    parser.add_argument("--backend", choices=BACKENDS, default="local", help="job backend")
    parser.add_argument("--ray-address", default=None, help="Ray cluster address")


def check_task(name: str) -> str:
    """The short task name, or a :class:`CliError` listing the known ones."""
    from auvbench.envs.tasks import TASKS

    short = name.removeprefix("auvbench/").removesuffix("-v0")
    if short not in TASKS:
        raise CliError(f"unknown task {name!r}; known: {', '.join(sorted(TASKS))}")
    return short


def check_task_id(name: str) -> str:
    """A task name or any registered Gymnasium id whose env is an auvbench env (``my/Scene-v0``,
    ``my_pkg.scenes:my/Scene-v0`` to import the module that registers it): the short name of a
    built-in task, else the id; a :class:`CliError` (one line) otherwise."""
    from auvbench.envs.scenes import builtin_task_name, env_task

    short = builtin_task_name(name)
    if short is not None:
        return short
    try:
        env_task(name)
    except (KeyError, TypeError) as exc:
        raise CliError(str(exc.args[0] if isinstance(exc, KeyError) else exc)) from None
    return name


def check_planner(name: str) -> str:
    """The planner name, or a :class:`CliError` listing the registered ones."""
    from auvbench.experiments.registry import PLANNERS

    if name not in PLANNERS:
        raise CliError(f"unknown planner {name!r}; known: {', '.join(sorted(PLANNERS))}")
    return name


def agent_params(args: argparse.Namespace) -> dict[str, Any]:
    """The ``ppo`` planner's parameters from ``--model`` and ``--trust-pickle``.

    :raises CliError: no ``--model``, or nothing at its path.
    """
    if not args.model:
        raise CliError("--model is required for --planner ppo")
    if not Path(args.model).exists():
        raise CliError(f"model not found: --model {args.model}: no such file or folder")
    params: dict[str, Any] = {"model": args.model}
    if args.trust_pickle:
        params["trust_pickle"] = True
    return params


def add_episode_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of one planner episode (``plan``, ``video``): planner, vehicle, perception,
    seed, scene form and the agent to load."""
    parser.add_argument("--planner", default="mpf-vs", help="planner name (apf, mpf-vs, ...)")
    parser.add_argument(
        "--point-mass", action="store_true", help="the paper's point-mass vehicle (max_rate=None)"
    )
    parser.add_argument(
        "--obstacles", default="map", help="scripted planners' perception: map or sonar"
    )
    parser.add_argument("--seed", type=nonnegative_int, default=0, help="env and planner seed")
    parser.add_argument(
        "--randomize", action="store_true", help="a randomised scene (default: paper-exact)"
    )
    parser.add_argument("--model", default=None, help="PPO agent folder (with --planner ppo)")
    parser.add_argument(
        "--trust-pickle", action="store_true", help="allow loading a raw SB3 zip (runs its code)"
    )


def episode_planner(args: argparse.Namespace) -> tuple[str, Any]:
    """The planner of :func:`add_episode_arguments`'s options, and its name.

    :raises CliError: an unknown planner or perception mode, ``--obstacles sonar`` with the
        reference (which knows the whole map), or a missing ``--model``.
    """
    from auvbench.experiments.registry import make_planner

    name = check_planner(args.planner)
    if args.obstacles not in ("map", "sonar"):
        raise CliError(f"--obstacles must be map or sonar, got {args.obstacles!r}")
    params: dict[str, Any] = {}
    if name == "ppo":
        params = agent_params(args)
    elif name != "reference":
        params["obstacles"] = args.obstacles
    elif args.obstacles != "map":
        raise CliError(
            "the reference planner knows the whole map; --obstacles sonar does not apply"
        )
    return name, make_planner(name, **params)


def episode_env_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The task overrides of :func:`add_episode_arguments`'s ``--randomize`` and
    ``--point-mass``."""
    overrides: dict[str, Any] = {"randomize": bool(args.randomize)}
    if args.point_mass:
        overrides["max_rate"] = None
    return overrides


class Formatter(argparse.RawDescriptionHelpFormatter):
    """``--help`` shows each option's default (where it has one worth saying: not ``None``, not
    for a switch, which takes no value, nor where the help says it) and keeps the
    description's line breaks."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if (
            action.default is None
            or action.default is argparse.SUPPRESS
            or action.nargs == 0  # store_true, -v counts, --x/--no-x
            or "default" in text
        ):
            return text
        return f"{text} (default: %(default)s)"


def error_line(exc: BaseException) -> str:
    """The one line an error is reported as: the message of a user error (our own error types,
    which name the input), else the exception type and its message."""
    from auvbench.agents.config import ConfigError
    from auvbench.agents.safe_io import SafeFormatError
    from auvbench.experiments.jobs import RunConflictError
    from auvbench.experiments.runs import OutputPathError, RunDataError

    own = (CliError, RunDataError, OutputPathError, RunConflictError, SafeFormatError, ConfigError)
    if isinstance(exc, own):
        msg = str(exc)
    elif isinstance(exc, KeyError) and exc.args:
        msg = f"KeyError: {exc.args[0]}"
    elif isinstance(exc, OSError) and exc.strerror:
        msg = f"{exc.filename}: {exc.strerror}" if exc.filename else exc.strerror
    else:
        msg = f"{type(exc).__name__}: {exc}"
    return " ".join(msg.split())  # one line, whatever the message holds
