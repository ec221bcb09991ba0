"""Time-optimal reference: CPU seconds per scene and per stage, and the times it finds.

    .venv/bin/python benchmarks/reference_speed.py [--tasks GNRON UTrap Clutter]
        [--random 10] [--first-seed 1000000] [--repeat 1] [--json out.json]

Runs :func:`auvbench.baselines.reference.reference_time` with its defaults (what the
``reference`` planner computes for every evaluation scene) on the paper-exact form of each paper
task (with its default, rate-limited vehicle, so the flyability check runs) and on the first
``--random`` evaluation scenes of Random-v0 (reset seeds from ``--first-seed``), on one core:
BLAS threads are set to 1 and, where the OS allows, the process is pinned to one CPU. The numba
kernels are compiled (or loaded from the cache) by a warm-up run first, so the seconds are those
of a warm process. Seconds are CPU seconds of this process (``time.process_time``, the least of
``--repeat`` runs), robust to other jobs on a shared machine; the per-stage split is wall time of
the last run.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from auvbench.baselines.reference import ReferenceResult, reference_time  # noqa: E402
from auvbench.envs import AUVEnv, NoCurrent, Scene, Sphere, Task, make_task  # noqa: E402
from auvbench.envs.tasks import EVAL_SEEDS  # noqa: E402

PAPER_TASKS = ("GNRON", "UTrap", "Clutter")
STAGES = ("lattice", "shortcut", "optimise", "replay", "total")


def warm_up() -> float:
    """Compile (or load) the numba kernels on a small scene; returns the CPU seconds it took."""
    start = time.process_time()
    task = Task(
        name="WarmUp",
        goal=(6.0, 0.0, 0.0),
        obstacles=(Sphere((3.0, 0.2, 0.0), 1.0),),
        current=NoCurrent(),
        domain_low=(-2.0, -3.0, -3.0),
        domain_high=(8.0, 3.0, 3.0),
        randomize=False,
    )
    reference_time(task)
    for name in PAPER_TASKS[:1]:
        reference_time(make_task(name, randomize=False))
    return time.process_time() - start


def scenes(tasks: list[str], n_random: int, first_seed: int) -> list[tuple[str, Task, Scene]]:
    """The benchmark's scenes: the paper-exact scene of each task, then Random-v0 scenes."""
    out = []
    for name in tasks:
        task = make_task(name, randomize=False)
        out.append((f"{name} (paper-exact)", task, task.sample(np.random.default_rng(0))))
    env = AUVEnv(make_task("Random"))
    for seed in range(first_seed, first_seed + n_random):
        env.reset(seed=seed)
        out.append((f"Random-v0 seed {seed}", env.task, env.scene))
    return out


def timed(task: Task, scene: Scene, repeat: int) -> tuple[ReferenceResult, float]:
    """The reference of one scene and the least CPU seconds of ``repeat`` runs."""
    best, result = float("inf"), None
    for _ in range(repeat):
        start = time.process_time()
        result = reference_time(task, scene)
        best = min(best, time.process_time() - start)
    assert result is not None
    return result, best


def report(label: str, result: ReferenceResult, cpu: float) -> None:
    """Print one scene's lattices, refined and rate-limited times and seconds."""
    print(f"\n== {label}: {cpu:.3f} CPU s (margin {result.margin} m)")
    print("   lattice            time [s]   expanded      nodes   seconds")
    for r in [*result.lattice, *result.tubes]:
        kind = " (tube)" if r in result.tubes else ""
        print(
            f"   {r.cell:4.2f} m, {r.stencil:3d} dirs  {r.time:9.4f}  {r.expanded:9d}"
            f"  {r.nodes:9d}  {r.seconds:7.3f}{kind}"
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
    print("   wall seconds: " + ", ".join(f"{k} {result.seconds[k]:.3f}" for k in STAGES))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--tasks", nargs="+", default=list(PAPER_TASKS))
    parser.add_argument("--random", type=int, default=10, help="Random-v0 evaluation scenes")
    parser.add_argument("--first-seed", type=int, default=EVAL_SEEDS[0])
    parser.add_argument("--repeat", type=int, default=1, help="runs per scene (least CPU)")
    parser.add_argument("--json", default=None, help="write the results to this file")
    parser.add_argument("--no-pin", action="store_true", help="do not pin to one CPU")
    args = parser.parse_args()
    if not args.no_pin and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    print(f"warm-up (numba compile or cache load): {warm_up():.2f} CPU s")
    results, cpu = {}, {}
    for label, task, scene in scenes(args.tasks, args.random, args.first_seed):
        result, cpu[label] = timed(task, scene, args.repeat)
        results[label] = {**result.to_dict(), "cpu_seconds": cpu[label]}
        report(label, result, cpu[label])
    print("\n== CPU seconds per scene")
    for group in ("paper-exact", "Random-v0"):
        values = [v for k, v in cpu.items() if group in k]
        if values:
            print(
                f"   {group:12s} n = {len(values):3d}  mean {statistics.mean(values):.3f}  "
                f"median {statistics.median(values):.3f}  max {max(values):.3f}"
            )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=1)


if __name__ == "__main__":
    main()
