"""``auvbench plot``: trajectory figures of a run folder, or the tables of a runs folder."""

from __future__ import annotations

import argparse
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from auvbench.experiments.cli.common import CliError
from auvbench.experiments.cli.plan import LABELS


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``plot`` to the subcommands."""
    plot = sub.add_parser("plot", help="figures of a run folder or a runs folder")
    plot.add_argument("folder", help="a run folder or a folder of runs")
    plot.add_argument("--out", default=None, help="folder for the figures")
    plot.set_defaults(func=run)


def run_conditions(task: Any) -> str:
    """The scene and vehicle of a run's task in words (a figure's subtitle)."""
    scene = "randomised scene" if task.randomize else "paper-exact scene"
    if task.max_rate is None:
        return f"{scene}, point-mass vehicle"
    return f"{scene}, rate-limited vehicle (max_rate {task.max_rate:g} rad/s)"


def run(args: argparse.Namespace) -> None:
    """Trajectory figures of one run folder, or tables and figures of a runs folder."""
    import json

    from auvbench.envs.auv_env import AUVEnv
    from auvbench.envs.render import plot_paths
    from auvbench.envs.scenes import env_task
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
        env = AUVEnv(env_task(spec["task"], **spec["env"])[0])  # a task name or an env id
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
            seed = int(key.removeprefix("seed_"))
            title = f"{spec['task']}: {spec['label']}, episode seed {seed}"
            subtitle = f"{run_conditions(core.task)}; run folder {run.name}"
            label = LABELS.get(spec["planner"], spec["label"])  # the figures' colours
            plot_paths(core.task, core.scene, {label: path}, out, title, subtitle=subtitle)
            written.append(out)
    if not is_complete(folder):
        cells = load_cells(folder)
        tasks = sorted({t for t, _ in cells})
        methods = sorted({m for _, m in cells})
        md, _ = build_tables(cells, tasks, methods, str(folder))
        print(md)
    elif not written:
        raise CliError(
            f"{folder}: the run saved no trajectories (paths.npz): run auvbench evaluate with "
            "--save-paths (auvbench reproduce keeps those of the paper-exact scenes)"
        )
    for w in written:
        print(f"wrote {w}")
