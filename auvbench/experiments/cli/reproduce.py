"""``auvbench reproduce``: rebuild ``results/`` (tables, figures, README block) from run folders."""

from __future__ import annotations

import argparse
from pathlib import Path

from auvbench.experiments.cli.common import (
    CliError,
    add_runner_arguments,
    check_planner,
    check_task,
    positive_int,
)
from auvbench.runner import available_cores


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``reproduce`` to the subcommands."""
    rep = sub.add_parser("reproduce", help="rebuild results/ (tables, figures)")
    rep.add_argument("--quick", action="store_true", help="small budget (minutes)")
    rep.add_argument(
        "--train",
        action="store_true",
        help="retrain the PPO agents first, in the same job list (runs in <runs>/agents; "
        "finished runs are reused, interrupted ones resume; each agent's evaluations start when "
        "its training ends)",
    )
    rep.add_argument(
        "--episodes", type=positive_int, default=None, help="evaluation episodes per cell"
    )
    rep.add_argument("--tasks", nargs="+", help="tasks (default: the three paper tasks)")
    rep.add_argument("--planners", nargs="+", help="methods (default: all)")
    add_runner_arguments(rep)
    rep.add_argument("--runs", default=None, help="runs folder (default runs/, runs/quick/)")
    rep.add_argument(
        "--out", default=None, help="results folder (default results/, results/quick/)"
    )
    rep.add_argument(
        "--models",
        default=None,
        help="agents folder (default models/, the committed agents; with --quick --train "
        "runs/quick/models/, so smoke-trained agents never replace the committed ones)",
    )
    rep.add_argument(
        "--no-suites",
        action="store_true",
        help="skip the benchmark-suite tables (results/suites.md; their evaluation plays the "
        "committed certified scenes of suites/certified/; also skipped with --tasks or "
        "--planners)",
    )
    rep.add_argument("--readme", default=None, help="README whose results block to regenerate")
    rep.set_defaults(func=run)


def run(args: argparse.Namespace) -> None:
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
    cfg = ReproduceConfig(
        out=out,
        runs=runs,
        models=Path(args.models or (f"{runs}/models" if args.quick and args.train else "models")),
        quick=args.quick,
        episodes=args.episodes,
        tasks=tasks,
        planners=planners,
        jobs=args.jobs or available_cores(),
        backend=args.backend,
        ray_address=args.ray_address,
        readme=Path(args.readme) if args.readme else None,
        train=args.train,
        # the suite tables with a full reproduction (every task and method), not with a subset
        suites=not args.no_suites and args.tasks is None and args.planners is None,
    )
    summary = reproduce(cfg)
    runs_total = sum(len(v) for v in summary["conditions"].values())
    trained = summary["train_jobs_run"]
    print(
        f"reproduce: {runs_total} evaluation runs ({summary['evaluate_jobs_run']} run now, the "
        f"rest reused from earlier runs){f', {trained} agents trained' if trained else ''}, "
        f"{len(summary['figures'])} figures, {summary['seconds']:.0f} s -> {cfg.out}"
    )
