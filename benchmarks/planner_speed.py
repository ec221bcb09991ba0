"""Planner compute per vehicle-step (microseconds in ``predict``) and success rate.

    .venv/bin/python benchmarks/planner_speed.py                      # speed, 8 episodes each
    .venv/bin/python benchmarks/planner_speed.py --episodes 100       # + the 100-episode rates
    .venv/bin/python benchmarks/planner_speed.py --obstacles sonar --point-mass
    .venv/bin/python benchmarks/planner_speed.py --num-envs 1 64 --episodes 64

Runs the randomised tasks on the first ``--episodes`` evaluation seeds (``EVAL_SEEDS``) through
:func:`auvbench.envs.rollout.rollout` with ``N`` vehicles at once, for each ``N`` of
``--num-envs``, and reports the time in ``predict`` per vehicle-step (a batched call's time
divided by its vehicles); the env's own step is not counted. The first episode of a process
compiles the numba kernels (or loads them from numba's cache); a warm-up episode runs first.
Targets: under 50 us per step for one vehicle, under 5 us per vehicle-step at N = 64.
"""

from __future__ import annotations

import argparse

import auvbench  # noqa: F401
from auvbench.baselines.potentials import HAVE_NUMBA
from auvbench.envs.rollout import rollout
from auvbench.envs.tasks import EVAL_SEEDS
from auvbench.experiments.registry import make_planner

TASKS = ("GNRON", "UTrap", "Clutter")
PLANNERS = ("apf", "mpf-vs")


def measure(
    planner_name: str, task: str, episodes: int, obstacles: str, point_mass: bool, num_envs: int
) -> dict[str, float]:
    """Success rate, collisions and planner microseconds per vehicle-step."""
    env_kw = {"max_rate": None} if point_mass else {}
    planner = make_planner(planner_name, obstacles=obstacles)
    rollout(planner, task, EVAL_SEEDS[:1], **env_kw)  # warm-up (numba compile or cache load)
    eps = rollout(planner, task, EVAL_SEEDS[:episodes], num_envs=num_envs, **env_kw)
    steps = sum(e.steps for e in eps)
    return {
        "success": sum(bool(e.info["success"]) for e in eps) / episodes,
        "collisions": sum(bool(e.info["collision"]) for e in eps),
        "us": 1e6 * sum(e.compute_s for e in eps) / steps,
        "steps": steps,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=8, help="episodes per task and planner")
    parser.add_argument("--num-envs", type=int, nargs="+", default=[1, 64], help="vehicles N")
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
    print(f"{'task':8s} {'planner':16s} {'N':>4s} {'success':>8s} {'coll.':>6s} "
          f"{'us/vehicle-step':>16s} {'steps':>7s}")  # fmt: skip
    for task in args.tasks:
        for name in args.planners:
            for n in args.num_envs:
                r = measure(name, task, args.episodes, args.obstacles, args.point_mass, n)
                print(
                    f"{task:8s} {name:16s} {n:4d} {r['success']:8.0%} {r['collisions']:6d} "
                    f"{r['us']:16.1f} {r['steps']:7d}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
