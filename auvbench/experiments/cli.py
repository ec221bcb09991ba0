"""The ``auvbench`` command line: demo, plan, train, evaluate, reproduce, plot.

Errors are one line on stderr and exit status 2, never a traceback and never a partial results
folder (every file is written under a temporary name and renamed). Output locations are checked
before any work starts. ``AUVBENCH_DEBUG=1`` shows the traceback of an unexpected error.
"""

from __future__ import annotations

import argparse
import os
import sys
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

import numpy as np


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


def check_task(name: str) -> str:
    """The short task name, or a :class:`CliError` listing the known ones."""
    from auvbench.envs.tasks import TASKS

    short = name.removeprefix("auvbench/").removesuffix("-v0")
    if short not in TASKS:
        raise CliError(f"unknown task {name!r}; known: {', '.join(sorted(TASKS))}")
    return short


def check_planner(name: str) -> str:
    """The planner name, or a :class:`CliError` listing the registered ones."""
    from auvbench.baselines.registry import PLANNERS

    if name not in PLANNERS:
        raise CliError(f"unknown planner {name!r}; known: {', '.join(sorted(PLANNERS))}")
    return name


def _cmd_demo(args: argparse.Namespace) -> None:
    """Build a task, run a short straight-line rollout and save a 3D picture."""
    import gymnasium as gym

    from auvbench.baselines.goal_seeker import GoalSeeker
    from auvbench.envs.render import plot_paths
    from auvbench.envs.rollout import rollout
    from auvbench.experiments.runs import check_output_file

    task_name = check_task(args.task)
    out = check_output_file(args.out, "--out")
    env = gym.make(f"auvbench/{task_name}-v0", randomize=False)
    # Head straight for the goal (no avoidance): a picture of the world, not a planner.
    (ep,) = rollout(GoalSeeker(velocity_synthesis=False), env, [args.seed], max_steps=args.steps)
    task, info = env.unwrapped.task, ep.info
    plot_paths(
        task, ep.scene, {"AUV": ep.positions}, out, title=f"{task.id}: straight-line steering"
    )
    print(
        f"{task.id}: {ep.steps} steps, t={info['time']:.1f} s, return={ep.ret:.2f}, "
        f"success={info['success']}, collision={info['collision']}, "
        f"distance to goal={info['distance_to_goal']:.2f} m -> {out}"
    )


def _cmd_evaluate(args: argparse.Namespace) -> None:
    """Evaluate one planner on one task and write a run folder."""
    from auvbench.envs.tasks import EVAL_SEEDS
    from auvbench.experiments.jobs import job_spec, run_jobs
    from auvbench.experiments.runs import check_output_dir, read_episodes
    from auvbench.experiments.stats import wilson_interval

    task = check_task(args.task)
    check_output_dir(args.runs, "--runs")
    planner = check_planner(args.planner)
    params = {}
    if planner == "ppo":
        if not args.model:
            raise CliError("--model is required for --planner ppo")
        if not Path(args.model).exists():
            raise CliError(f"model not found: {args.model}")
        params["model"] = args.model
        if args.trust_pickle:
            params["trust_pickle"] = True
    env: dict = {}
    if args.paper_exact:
        env["randomize"] = False
    if args.point_mass:
        env["max_rate"] = None
    if args.episodes < 1 or args.episodes > len(EVAL_SEEDS):
        raise CliError(f"--episodes must be in 1..{len(EVAL_SEEDS)}, got {args.episodes}")
    seeds = [0] if args.paper_exact else list(EVAL_SEEDS[: args.episodes])
    spec = job_spec(task, planner, seeds, seed=args.seed, params=params, env=env, label=args.label)
    (folder,) = run_jobs([spec], args.runs, progress=False)
    rows = read_episodes(Path(folder) / "episodes.csv")
    k, n = sum(r["success"] for r in rows), len(rows)
    lo, hi = wilson_interval(k, n)
    print(
        f"{task} {planner}: success {k}/{n} = {k / n:.0%} [95% CI {lo:.0%}, {hi:.0%}], "
        f"collisions {sum(r['collision'] for r in rows)} -> {folder}"
    )


def _cmd_reproduce(args: argparse.Namespace) -> None:
    """Rebuild results/ from the run folders (running the missing jobs)."""
    from auvbench.envs.tasks import EVAL_SEEDS
    from auvbench.experiments.reproduce import (
        GENERALIST,
        METHODS,
        PAPER_TASKS,
        ReproduceConfig,
        reproduce,
    )
    from auvbench.experiments.runs import check_output_dir

    tasks = [check_task(t) for t in (args.tasks or PAPER_TASKS)]
    planners = [p if p == GENERALIST else check_planner(p) for p in (args.planners or METHODS)]
    if args.episodes is not None and not 1 <= args.episodes <= len(EVAL_SEEDS):
        raise CliError(f"--episodes must be in 1..{len(EVAL_SEEDS)}, got {args.episodes}")
    # --quick writes beside the committed full-budget results, never over them
    out = check_output_dir(args.out or ("results/quick" if args.quick else "results"), "--out")
    runs = check_output_dir(args.runs or ("runs/quick" if args.quick else "runs"), "--runs")
    if args.readme and not Path(args.readme).is_file():
        raise CliError(f"--readme {args.readme}: no such file")
    if args.train:
        from auvbench.agents.train import train_committed_agents

        train_committed_agents(Path(args.models), tasks, quick=args.quick, retrain=True)
    cfg = ReproduceConfig(
        out=out,
        runs=runs,
        models=Path(args.models),
        quick=args.quick,
        episodes=args.episodes,
        tasks=tasks,
        planners=planners,
        jobs=args.jobs,
        backend=args.backend,
        ray_address=args.ray_address,
        readme=Path(args.readme) if args.readme else None,
    )
    summary = reproduce(cfg)
    print(
        f"reproduce: {sum(len(v) for v in summary['conditions'].values())} runs, "
        f"{len(summary['figures'])} figures, {summary['seconds']:.0f} s -> {cfg.out}"
    )


def _cmd_plot(args: argparse.Namespace) -> None:
    """Trajectory figures of one run folder, or tables and figures of a runs folder."""
    import json

    import gymnasium as gym
    import matplotlib.pyplot as plt

    from auvbench.envs.render import plot_paths
    from auvbench.experiments.runs import RunDataError, check_output_dir, is_complete
    from auvbench.experiments.tables import build_tables, load_cells

    folder = Path(args.folder)
    if not folder.is_dir():
        raise CliError(f"no such folder: {folder}")
    if args.out is not None:
        check_output_dir(args.out, "--out")
    runs = (
        [folder] if is_complete(folder) else [d for d in sorted(folder.iterdir()) if is_complete(d)]
    )
    if not runs:
        raise CliError(f"{folder}: no complete run folders")
    written = []
    for run in runs:
        if not (run / "paths.npz").is_file():
            continue
        try:
            spec = json.loads((run / "config.json").read_text())["spec"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise RunDataError(f"{run / 'config.json'}: not a run config ({exc})") from None
        env = gym.make(f"auvbench/{spec['task']}-v0", **spec["env"])
        try:
            with np.load(run / "paths.npz", allow_pickle=False) as z:
                paths = {key: z[key] for key in z.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            raise RunDataError(f"{run / 'paths.npz'}: unreadable ({exc})") from None
        for key, path in paths.items():
            if not key.startswith("seed_") or not key.removeprefix("seed_").isdigit():
                raise RunDataError(f"{run / 'paths.npz'}: unexpected entry {key!r}")
            env.reset(seed=int(key.removeprefix("seed_")))  # the episode's scene
            core = env.unwrapped
            out = Path(args.out or run) / f"{run.name}__{key}.png"
            fig = plot_paths(core.task, core.scene, {spec["label"]: path}, out, run.name)
            plt.close(fig)
            written.append(out)
    if not is_complete(folder):
        cells = load_cells(folder)
        tasks = sorted({t for t, _ in cells})
        methods = sorted({m for _, m in cells})
        md, _ = build_tables(cells, tasks, methods, str(folder))
        print(md)
    elif not written:
        raise CliError(
            f"{folder}: the run saved no trajectories (paths.npz); only runs of the paper-exact "
            "scenes (auvbench reproduce) keep them"
        )
    for w in written:
        print(f"wrote {w}")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = OneLineParser(
        prog="auvbench", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser("demo", help="short rollout on a task, saved as a 3D picture")
    demo.add_argument("--task", default="UTrap", help="task name (GNRON, UTrap, Clutter, Random)")
    demo.add_argument("--steps", type=positive_int, default=400, help="largest number of steps")
    demo.add_argument("--seed", type=nonnegative_int, default=0, help="reset seed")
    demo.add_argument("--out", default="results/demo.png", help="PNG to write")
    demo.set_defaults(func=_cmd_demo)

    try:
        from auvbench.experiments.plan import add_plan_parser

        add_plan_parser(sub)
    except ImportError:  # pragma: no cover - the baselines module is part of the package
        pass
    try:
        from auvbench.experiments.train_cli import add_train_parser

        add_train_parser(sub)
    except ImportError:  # pragma: no cover
        pass

    ev = sub.add_parser("evaluate", help="evaluate a planner on a task, write a run folder")
    ev.add_argument("--task", required=True, help="task name")
    ev.add_argument("--planner", required=True, help="planner name (apf, mpf-vs, ppo, ...)")
    ev.add_argument("--model", help="PPO agent folder (safe format) or SB3 zip")
    ev.add_argument("--trust-pickle", action="store_true", help="allow loading a raw SB3 zip")
    ev.add_argument(
        "--episodes", type=positive_int, default=100, help="evaluation episodes (seeds)"
    )
    ev.add_argument("--seed", type=nonnegative_int, default=0, help="run seed (PPO training seed)")
    ev.add_argument(
        "--label", default=None, help="planner part of the run folder's name (default: planner)"
    )
    ev.add_argument("--paper-exact", action="store_true", help="the paper-exact scene, 1 episode")
    ev.add_argument("--point-mass", action="store_true", help="the paper's point-mass vehicle")
    ev.add_argument("--runs", default="runs/evaluate", help="runs folder")
    ev.set_defaults(func=_cmd_evaluate)

    rep = sub.add_parser("reproduce", help="rebuild results/ (tables, figures)")
    rep.add_argument("--quick", action="store_true", help="small budget (minutes)")
    rep.add_argument("--train", action="store_true", help="retrain the PPO agents first")
    rep.add_argument(
        "--episodes", type=positive_int, default=None, help="evaluation episodes per cell"
    )
    rep.add_argument("--tasks", nargs="+", help="tasks (default: the three paper tasks)")
    rep.add_argument("--planners", nargs="+", help="methods (default: all)")
    rep.add_argument("--jobs", type=positive_int, default=1, help="worker processes")
    rep.add_argument("--backend", choices=("local", "ray"), default="local", help="job backend")
    rep.add_argument("--ray-address", default=None, help="Ray cluster address")
    rep.add_argument("--runs", default=None, help="runs folder (default runs/, runs/quick/)")
    rep.add_argument(
        "--out", default=None, help="results folder (default results/, results/quick/)"
    )
    rep.add_argument("--models", default="models", help="committed PPO agents")
    rep.add_argument("--readme", default=None, help="README whose results block to regenerate")
    rep.set_defaults(func=_cmd_reproduce)

    plot = sub.add_parser("plot", help="figures of a run folder or a runs folder")
    plot.add_argument("folder", help="a run folder or a folder of runs")
    plot.add_argument("--out", default=None, help="folder for the figures")
    plot.set_defaults(func=_cmd_plot)
    return parser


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


if __name__ == "__main__":
    # Run the importable module's main, so ``CliError`` raised by other modules (which import
    # ``auvbench.experiments.cli``) is the same class as the one caught here.
    from auvbench.experiments.cli import main as _main

    sys.exit(_main())
