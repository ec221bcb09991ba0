"""``auvbench suites``: certify the suites' scenes with the reference, choose the blind-detour
routes on train scenes, build the suite tables."""

from __future__ import annotations

import argparse
from pathlib import Path

from auvbench.experiments.cli.common import add_runner_arguments, positive_int
from auvbench.runner import available_cores


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``suites certify``, ``suites blind-detours`` and ``suites build`` to the
    subcommands."""
    p = sub.add_parser("suites", help="benchmark suites: certify scenes, build the tables")
    p.add_argument(
        "action",
        choices=("certify", "blind-detours", "build"),
        help="certify: run the reference on every test and validation scene the suite uses "
        "(resumable, one CSV per family/level/regime); blind-detours: choose each cell's "
        "blind-detour route on its train scenes (resumable, --detours); build: evaluate every "
        "method on the certified test scenes and write suites.md / suites.csv / "
        "figures/suites_profile.png",
    )
    p.add_argument("--quick", action="store_true", help="the quick suite (3 scenes per cell)")
    p.add_argument(
        "--recertify",
        action="store_true",
        help="certify: also run again the scenes whose hash is not the certified one (without "
        "it, such a scene stops the command, naming it)",
    )
    p.add_argument("--certified", default="suites/certified", help="certification folder")
    p.add_argument(
        "--detours",
        default="suites/blind_detours.csv",
        help="the blind-detour routes per cell (blind-detours writes it, build reads it)",
    )
    p.add_argument(
        "--train-scenes",
        type=positive_int,
        default=None,
        help="blind-detours: train scenes per cell each candidate route is played on (default: 20)",
    )
    p.add_argument("--models", default="models/suites", help="suite agents")
    p.add_argument("--runs", default="runs/suites", help="runs folder of the evaluation")
    p.add_argument("--out", default="results", help="folder of the tables")
    p.add_argument("--readme", default=None, help="README whose suites block to regenerate")
    add_runner_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> None:
    """Certify, choose the blind detours of or build the default suite."""
    from auvbench.experiments import suites
    from auvbench.experiments.cli.common import CliError
    from auvbench.experiments.runs import check_output_dir
    from auvbench.experiments.suites import blind
    from auvbench.runner import run_graph

    suite = suites.default_suite(args.quick)
    if args.train_scenes is not None and args.action != "blind-detours":
        raise CliError(f"--train-scenes: only for `suites blind-detours`, not `{args.action}`")
    if args.action == "blind-detours":
        detours = Path(args.detours)
        if detours.is_dir():
            raise CliError(f"--detours: {detours} is a folder, not a CSV file")
        check_output_dir(detours.parent, "the folder of --detours")
        n = args.train_scenes or blind.DETOUR_TRAIN_SCENES
        try:
            rows = blind.choose_detours(suite, detours, train_scenes=n, progress=True)
        except suites.SuiteError as exc:
            raise CliError(str(exc)) from None
        print(f"suites blind-detours: {len(rows)} cells, {n} train scenes each -> {detours}")
        return
    root = check_output_dir(args.certified, "--certified")
    jobs = args.jobs or available_cores()
    if args.action == "certify":
        todo = suites.certification_jobs(suite, root, recertify=args.recertify)
        run_graph(todo, args.backend, jobs, args.ray_address, True, label="certify")
        print(f"suites certify: {len(todo)} scene sets certified now -> {root}")
        return
    specs = suites.suite_specs(suite, root, Path(args.models), Path(args.detours))
    runs = Path(args.runs)
    run_graph(suites.suite_jobs(specs, runs), args.backend, jobs, args.ray_address, True, "suite")
    out = check_output_dir(args.out, "--out")
    readme = Path(args.readme) if args.readme else None
    # the tables `auvbench reproduce` builds, the agents' sample-efficiency section included
    built = suites.build_suite_results(
        suite, runs, specs, out, root, readme=readme, models=Path(args.models)
    )
    print(f"suites build: {len(specs)} runs, {len(built.stats)} table cells -> {out}/suites.md")
