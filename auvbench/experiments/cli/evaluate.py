"""``auvbench evaluate``: evaluate one planner on one task and write a run folder."""

from __future__ import annotations

import argparse
from pathlib import Path

from auvbench.experiments.cli.common import (
    CliError,
    agent_params,
    check_planner,
    check_task_id,
    nonnegative_int,
    positive_int,
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``evaluate`` to the subcommands."""
    ev = sub.add_parser("evaluate", help="evaluate a planner on a task, write a run folder")
    ev.add_argument(
        "--task",
        required=True,
        help="task name (GNRON, UTrap, Clutter, Random) or a registered env id of an auvbench "
        "env (my_pkg.scenes:my/Scene-v0 imports the module that registers it)",
    )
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
    ev.add_argument(
        "--save-paths", action="store_true", help="keep each episode's path (for auvbench plot)"
    )
    ev.add_argument("--runs", default="runs/evaluate", help="runs folder")
    ev.set_defaults(func=run)


def run(args: argparse.Namespace) -> None:
    """Evaluate one planner on one task and write a run folder."""
    import sys

    from auvbench.envs.tasks import EVAL_SEEDS
    from auvbench.experiments.evaluate import show_progress
    from auvbench.experiments.jobs import job_spec, run_jobs
    from auvbench.experiments.runs import EVALUATIONS, check_output_dir, read_episodes
    from auvbench.experiments.stats import wilson_interval

    task = check_task_id(args.task)
    check_output_dir(args.runs, "--runs")
    planner = check_planner(args.planner)
    params = agent_params(args) if planner == "ppo" else {}
    env: dict = {}
    if args.paper_exact:
        env["randomize"] = False
    if args.point_mass:
        env["max_rate"] = None
    if args.episodes < 1 or args.episodes > len(EVAL_SEEDS):
        raise CliError(f"--episodes must be in 1..{len(EVAL_SEEDS)}, got {args.episodes}")
    seeds = [0] if args.paper_exact else list(EVAL_SEEDS[: args.episodes])
    spec = job_spec(
        task, planner, seeds, seed=args.seed, params=params, env=env, label=args.label,
        save_paths=args.save_paths,
    )  # fmt: skip
    run = EVALUATIONS.folder(args.runs, spec)
    if EVALUATIONS.unfinished(run, spec) is None:
        print(
            f"auvbench: reusing {run.path}: finished earlier with the same "
            "spec (remove it, or use another --runs or --label, to run again)",
            file=sys.stderr,
        )
    with show_progress():  # the job runs in this process: a bar of its episodes
        (folder,) = run_jobs([spec], args.runs, progress=False)
    rows = read_episodes(Path(folder) / "episodes.csv")
    k, n = sum(r["success"] for r in rows), len(rows)
    lo, hi = wilson_interval(k, n)
    print(
        f"{task} {planner}: success {k}/{n} = {k / n:.0%} [95% CI {lo:.0%}, {hi:.0%}], "
        f"collisions {sum(r['collision'] for r in rows)} -> {folder}"
    )
