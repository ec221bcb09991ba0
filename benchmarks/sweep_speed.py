"""Wall time of retraining a set of agents as a sweep: ``--jobs N`` side by side vs one after the
other (serial), same runs, fresh temporary runs folders.

    .venv/bin/python benchmarks/sweep_speed.py                  # the committed set: 4 tasks x
                                                                # seeds 0-2, full budget (about
                                                                # 47 CPU-minutes each way)
    .venv/bin/python benchmarks/sweep_speed.py --quick --tasks GNRON UTrap --seeds 0 1
                                                                # a small quick set (a minute)

Each side runs the real ``auvbench sweep`` command (one process, the sweep's runs as jobs of
the runner) on the same sweep file: ``--jobs 1`` (every run in that one process) and ``--jobs N``
(a pool of N worker processes, one torch thread each). Prints both wall times, the speed-up and
whether both sides trained the same agents (their ``policy.pt`` files, byte for byte), with the
CPU seconds of each side (the command and its workers). The committed ``models/`` and ``runs/``
are not touched (unless ``--keep`` names a folder there). On a shared machine the numbers vary
with the load, which is printed before and after.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

#: The committed agents: the paper tasks and the generalist's Random, seeds 0-2.
COMMITTED_TASKS = ("GNRON", "UTrap", "Clutter", "Random")


def sweep(grid: Path, runs: Path, jobs: int) -> tuple[float, float]:
    """Wall seconds and CPU seconds (the command and its workers) of ``auvbench sweep grid
    --runs runs --jobs jobs``."""
    cmd = [sys.executable, "-m", "auvbench.experiments.cli", "sweep", str(grid), "--runs",
           str(runs), "--jobs", str(jobs)]  # fmt: skip
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env={**os.environ, "CI": "1"})  # CI: no progress line
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    return wall, cpu


def policies(runs: Path) -> dict[str, bytes]:
    """Every exported policy under ``runs``, by run folder."""
    return {str(p.parent.parent.relative_to(runs)): p.read_bytes()
            for p in sorted(runs.rglob("agent/policy.pt"))}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(COMMITTED_TASKS), help="tasks")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2], help="seeds")
    parser.add_argument("--quick", action="store_true", help="the quick budget")
    parser.add_argument("--timesteps", type=int, default=None, help="steps per run")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes of the parallel side")
    parser.add_argument(
        "--keep", type=Path, default=None,
        help="copy the parallel side's runs folder here (e.g. runs/agents, where reproduce "
        "--train finds them finished and exports them)",
    )  # fmt: skip
    args = parser.parse_args()
    grid = {"tasks": args.tasks, "seeds": args.seeds, "quick": args.quick}
    if args.timesteps is not None:
        grid["timesteps"] = args.timesteps
    print(f"load before: {os.getloadavg()[0]:.1f}", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "grid.yaml"
        path.write_text(yaml.safe_dump(grid))
        serial, serial_cpu = sweep(path, Path(tmp) / "serial", 1)
        parallel, parallel_cpu = sweep(path, Path(tmp) / "parallel", args.jobs)
        same = policies(Path(tmp) / "serial") == policies(Path(tmp) / "parallel")
        if args.keep is not None:
            shutil.copytree(Path(tmp) / "parallel", args.keep, dirs_exist_ok=True)
    n = len(args.tasks) * len(args.seeds)
    print(f"load after: {os.getloadavg()[0]:.1f}")
    print(
        f"{n} runs ({' '.join(args.tasks)} x seeds {' '.join(map(str, args.seeds))}"
        f"{', quick' if args.quick else ''}{f', {args.timesteps} steps' if args.timesteps else ''})"
        f": serial {serial:.0f} s wall ({serial_cpu:.0f} CPU s), --jobs {args.jobs} "
        f"{parallel:.0f} s wall ({parallel_cpu:.0f} CPU s), {serial / parallel:.2f}x; "
        f"same agents: {same}"
    )


if __name__ == "__main__":
    main()
