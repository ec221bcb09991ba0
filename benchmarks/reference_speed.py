"""Time-optimal reference: seconds per paper task for each stage, and the times it finds.

    .venv/bin/python benchmarks/reference_speed.py [--tasks GNRON UTrap Clutter] [--json out.json]

Runs :func:`auvbench.baselines.reference.reference_time` with its defaults (lattices of 0.5 m
and 0.25 m cells with the 26- and 98-direction stencils, then refinement of the 0.25 m path) on
the paper-exact form of each task, on one core: BLAS threads are set to 1 and, where the OS
allows, the process is pinned to one CPU. The numba kernels are compiled (or loaded from the
cache) by a warm-up run on a small scene first, so the seconds are those of a warm process.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

from auvbench.baselines.reference import reference_time  # noqa: E402
from auvbench.envs import NoCurrent, Sphere, Task, make_task  # noqa: E402

PAPER_TASKS = ("GNRON", "UTrap", "Clutter")


def warm_up() -> float:
    """Compile (or load) the numba kernels on a small scene; returns the seconds it took."""
    start = time.perf_counter()
    task = Task(
        name="WarmUp",
        goal=(6.0, 0.0, 0.0),
        obstacles=(Sphere((3.0, 0.2, 0.0), 1.0),),
        current=NoCurrent(),
        domain_low=(-2.0, -3.0, -3.0),
        domain_high=(8.0, 3.0, 3.0),
        randomize=False,
    )
    reference_time(task, cells=(0.5,), stencils=(26, 98))
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--tasks", nargs="+", default=list(PAPER_TASKS))
    parser.add_argument("--json", default=None, help="write the results to this file")
    parser.add_argument("--no-pin", action="store_true", help="do not pin to one CPU")
    args = parser.parse_args()
    if not args.no_pin and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    print(f"warm-up (numba compile or cache load): {warm_up():.2f} s")
    results = {}
    for name in args.tasks:
        task = make_task(name, randomize=False)
        result = reference_time(task)
        results[name] = result.to_dict()
        sec = result.seconds
        print(f"\n== {name} (paper-exact, speed {task.speed} m/s, margin {result.margin} m)")
        print("   lattice            time [s]   expanded      nodes   seconds")
        for r in result.lattice:
            print(
                f"   {r.cell:4.2f} m, {r.stencil:3d} dirs  {r.time:9.4f}  {r.expanded:9d}"
                f"  {r.nodes:9d}  {r.seconds:7.2f}"
            )
        print(f"   shortcut (Zermelo)     {result.shortcut_time:9.4f}")
        print(f"   optimised (Zermelo)    {result.path_time:9.4f}")
        print(
            f"   refined (env replay)   {result.time:9.4f}   success {result.success}, "
            f"min clearance {result.min_clearance:.3f} m, {len(result.waypoints)} waypoints"
        )
        if result.rate_limited is not None:
            rl = result.rate_limited
            print(
                f"   rate-limited replay    {rl['time']:9.4f}   success {rl['success']}, "
                f"collision {rl['collision']}, min clearance {rl['min_clearance']:.3f} m"
            )
        print(
            f"   lower estimate {result.lower_estimate:.4f} s, remaining error "
            f"{100 * result.remaining_error:.2f}%, max current {result.max_current_speed:.3f} m/s,"
            f" FIFO {result.fifo}"
        )
        stages = ("coarse", "lattice", "shortcut", "optimise", "replay", "total")
        print("   seconds: " + ", ".join(f"{k} {sec[k]:.2f}" for k in stages))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=1)


if __name__ == "__main__":
    main()
