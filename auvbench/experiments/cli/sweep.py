"""``auvbench sweep``: train a grid of runs (tasks x seeds x algorithms x settings) as jobs on all
cores or a Ray cluster, resumable run by run."""

from __future__ import annotations

import argparse

from auvbench.experiments.cli.common import add_runner_arguments
from auvbench.runner import available_cores


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``sweep`` to the subcommands."""
    p = sub.add_parser(
        "sweep",
        help="train a grid of runs (tasks x seeds x algorithms x settings) as parallel jobs",
        description=(
            "Train every run of a sweep file (YAML: tasks, seeds, algos, quick, timesteps, "
            "hyperparams, vec, overrides, grid; see auvbench/experiments/sweep.py) as jobs of one "
            "runner: a local pool of --jobs processes or a Ray cluster, one torch thread per "
            "run. Each run trains in <runs>/<variant>/<task>__<algo>__<seed>/, named from its "
            "settings, so a rerun of the same file reuses the finished runs and resumes the "
            "interrupted ones from their latest checkpoint. One progress line counts the runs "
            "done, running and left and the steps/s; <runs>/sweep.csv lists every run at the end."
        ),
    )
    p.add_argument("grid", help="the sweep file (YAML)")
    p.add_argument("--runs", default="runs/sweep", help="runs folder")
    add_runner_arguments(p, unit="run")
    p.add_argument(
        "--dry-run", action="store_true", help="list the runs and their status; train nothing"
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> None:
    """Check the sweep file and the runs folder, then train what is not finished."""
    from auvbench.experiments.runs import check_output_dir
    from auvbench.experiments.sweep import read_sweep, run_sweep, summary_csv, sweep_status

    specs = read_sweep(args.grid)
    runs = check_output_dir(args.runs, "--runs")
    if args.dry_run:
        print(summary_csv(sweep_status(runs, specs)), end="")
        return
    rows = run_sweep(specs, runs, args.backend, args.jobs or available_cores(), args.ray_address)
    steps = sum(r["num_timesteps"] or 0 for r in rows)
    seconds = sum(r["seconds"] or 0.0 for r in rows)
    print(
        f"sweep: {len(rows)} runs finished, {steps:,} steps, {seconds / 60:.1f} run-minutes "
        f"in all -> {runs / 'sweep.csv'}"
    )
