"""``auvbench suites``: certify the suites' scenes with the reference, build the suite tables."""

from __future__ import annotations

import argparse
from pathlib import Path

from auvbench.experiments.cli.common import add_runner_arguments
from auvbench.runner import available_cores


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``suites certify`` and ``suites build`` to the subcommands."""
    p = sub.add_parser("suites", help="benchmark suites: certify scenes, build the tables")
    p.add_argument(
        "action",
        choices=("certify", "build"),
        help="certify: run the reference on every test and validation scene the suite uses "
        "(resumable, one CSV per family/level/regime); build: evaluate every method on the "
        "certified test scenes and write suites.md / suites.csv / figures/suites_profile.png",
    )
    p.add_argument("--quick", action="store_true", help="the quick suite (3 scenes per cell)")
    p.add_argument(
        "--recertify",
        action="store_true",
        help="certify: also run again the scenes whose hash is not the certified one (without "
        "it, such a scene stops the command, naming it)",
    )
    p.add_argument("--certified", default="suites/certified", help="certification folder")
    p.add_argument("--models", default="models/suites", help="suite agents")
    p.add_argument("--runs", default="runs/suites", help="runs folder of the evaluation")
    p.add_argument("--out", default="results", help="folder of the tables")
    p.add_argument("--readme", default=None, help="README whose suites block to regenerate")
    add_runner_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> None:
    """Certify or build the default suite."""
    from auvbench.experiments import suites
    from auvbench.experiments.runs import check_output_dir
    from auvbench.runner import run_graph

    suite = suites.default_suite(args.quick)
    root = check_output_dir(args.certified, "--certified")
    jobs = args.jobs or available_cores()
    if args.action == "certify":
        todo = suites.certification_jobs(suite, root, recertify=args.recertify)
        run_graph(todo, args.backend, jobs, args.ray_address, True, label="certify")
        print(f"suites certify: {len(todo)} scene sets certified now -> {root}")
        return
    specs = suites.suite_specs(suite, root, Path(args.models))
    runs = Path(args.runs)
    run_graph(suites.suite_jobs(specs, runs), args.backend, jobs, args.ray_address, True, "suite")
    out = check_output_dir(args.out, "--out")
    readme = Path(args.readme) if args.readme else None
    built = suites.build_suite_results(suite, runs, specs, out, root, readme=readme)
    print(f"suites build: {len(specs)} runs, {len(built.stats)} table cells -> {out}/suites.md")
