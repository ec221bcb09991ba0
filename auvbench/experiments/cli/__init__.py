"""The ``auvbench`` command line: demo, plan, train, evaluate, reproduce, plot, video.

One module per command (``auvbench/experiments/cli/<command>.py``, each with ``add_parser`` and
``run``); what they share is in :mod:`.common`. Errors are one line on stderr and exit status 2,
never a traceback and never a partial results folder (every file is written under a temporary
name and renamed). Output locations are checked before any work starts. ``AUVBENCH_DEBUG=1``
shows the traceback of an unexpected error.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from auvbench.experiments.cli import (
    demo,
    evaluate,
    plan,
    plot,
    reproduce,
    suites,
    sweep,
    train,
    video,
)
from auvbench.experiments.cli.common import (
    CliError,
    Formatter,
    OneLineParser,
    check_planner,
    check_task,
    error_line,
    nonnegative_int,
    positive_int,
)

#: The subcommands, in ``--help`` order.
COMMANDS = (demo, plan, train, sweep, evaluate, reproduce, suites, plot, video)

__all__ = [
    "COMMANDS",
    "CliError",
    "build_parser",
    "check_planner",
    "check_task",
    "main",
    "nonnegative_int",
    "positive_int",
]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    from auvbench.records import versions

    parser = OneLineParser(prog="auvbench", description=__doc__, formatter_class=Formatter)
    version = versions()["auvbench"]
    parser.add_argument("--version", action="version", version=f"auvbench {version}")
    sub = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    for action in sub.choices.values():
        action.formatter_class = Formatter
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``auvbench`` console script: exit status 0, 2 on any error (one line
    on stderr), 130 when interrupted."""
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except KeyboardInterrupt:
        print("auvbench: interrupted (finished jobs are kept; rerun to resume)", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the CLI reports every error as one line
        if os.environ.get("AUVBENCH_DEBUG"):
            raise
        print(f"auvbench: error: {error_line(exc)}", file=sys.stderr)
        return 2
    return 0
