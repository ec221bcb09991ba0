"""Planner compute per step (microseconds in ``predict``) and success rate, per task and planner.

    .venv/bin/python benchmarks/planner_speed.py                      # speed, 5 episodes each
    .venv/bin/python benchmarks/planner_speed.py --episodes 100       # + the 100-episode rates
    .venv/bin/python benchmarks/planner_speed.py --obstacles sonar --point-mass

Runs the randomised tasks on the first ``--episodes`` evaluation seeds (``EVAL_SEEDS``) and
times every ``predict`` call; the env's own step is not counted. The first reset of a process
compiles the numba kernels (or loads them from numba's cache) and is not counted either. Target:
under 50 us per step (the paper's case for potential fields is real-time cheapness). Without
numba (or with ``NUMBA_DISABLE_JIT=1``) the same kernels run as plain Python, much slower.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import auvbench  # noqa: F401
from auvbench.baselines.potentials import HAVE_NUMBA
from auvbench.baselines.registry import make_planner
from auvbench.envs.tasks import EVAL_SEEDS

TASKS = ("GNRON", "UTrap", "Clutter")
PLANNERS = ("apf", "mpf-vs")


def measure(
    planner_name: str, task: str, episodes: int, obstacles: str, point_mass: bool
) -> dict[str, float]:
    """Success rate, collisions and planner microseconds per step over ``episodes`` episodes."""
    env = gym.make(f"auvbench/{task}-v0", **({"max_rate": None} if point_mass else {}))
    planner = make_planner(planner_name, obstacles=obstacles)
    times: list[float] = []
    wins = crashes = 0
    for seed in EVAL_SEEDS[:episodes]:
        obs, info = env.reset(seed=seed)
        planner.reset(env.unwrapped.task, seed=seed, scene=env.unwrapped.scene)
        while True:
            t0 = time.perf_counter()
            action, _ = planner.predict(obs, info=info)
            times.append(time.perf_counter() - t0)
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        wins += bool(info["success"])
        crashes += bool(info["collision"])
    us = 1e6 * np.asarray(times)
    return {
        "success": wins / episodes,
        "collisions": crashes,
        "mean_us": float(us.mean()),
        "median_us": float(np.median(us)),
        "steps": len(us),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=5, help="episodes per task and planner")
    parser.add_argument("--obstacles", default="map", choices=("map", "sonar"))
    parser.add_argument("--point-mass", action="store_true", help="max_rate=None")
    parser.add_argument("--planners", nargs="+", default=list(PLANNERS), help="planner names")
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), help="task names")
    args = parser.parse_args()
    setting = "point mass" if args.point_mass else "vehicle (max_rate 1 rad/s)"
    print(
        f"{args.obstacles} mode, {setting}, numba={HAVE_NUMBA}, "
        f"{args.episodes} randomised episodes (EVAL_SEEDS) each"
    )
    print(f"{'task':8s} {'planner':16s} {'success':>8s} {'coll.':>6s} {'mean us':>8s} "
          f"{'median us':>10s} {'steps':>7s}")  # fmt: skip
    for task in args.tasks:
        for name in args.planners:
            r = measure(name, task, args.episodes, args.obstacles, args.point_mass)
            print(
                f"{task:8s} {name:16s} {r['success']:8.0%} {r['collisions']:6d} "
                f"{r['mean_us']:8.1f} {r['median_us']:10.1f} {r['steps']:7d}",
                flush=True,
            )


if __name__ == "__main__":
    main()
