"""Wall time of a full ``auvbench reproduce`` from an empty runs folder (target: 300 s on 2 cores).

    .venv/bin/python benchmarks/reproduce_speed.py             # full budget, --jobs 2
    .venv/bin/python benchmarks/reproduce_speed.py --quick     # the README's main job
    .venv/bin/python benchmarks/reproduce_speed.py --no-suites # without the suite tables

Runs the real command in a fresh temporary runs and results folder (the committed ``results/``
is not touched) and prints the wall seconds of the invocation and the job seconds that
``results/build.json`` records.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes")
    parser.add_argument("--quick", action="store_true", help="the small budget")
    parser.add_argument("--no-suites", action="store_true", help="skip the suite tables")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "auvbench.experiments.cli", "reproduce", "--jobs",
               str(args.jobs), "--runs", f"{tmp}/runs", "--out", f"{tmp}/results"]  # fmt: skip
        if args.quick:
            cmd.append("--quick")
        if args.no_suites:
            cmd.append("--no-suites")
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, env={**os.environ, "CI": "1"})  # CI: no progress bars
        wall = time.perf_counter() - t0
        build = json.loads((Path(tmp) / "results" / "build.json").read_text())
    print(
        f"reproduce{' --quick' if args.quick else ''}{' --no-suites' if args.no_suites else ''} "
        f"--jobs {args.jobs}: {build['jobs']} jobs, "
        f"{wall:.0f} s wall, {build['job_seconds']:.0f} s of job time"
    )


if __name__ == "__main__":
    main()
