"""Evaluation speed through the one rollout: a PPO agent's compute per vehicle-step, and the
whole evaluation (env + policy) per vehicle-step, for N vehicles at once.

    .venv/bin/python benchmarks/eval_speed.py                     # N = 1, 16, 100
    .venv/bin/python benchmarks/eval_speed.py --num-envs 1 100 --episodes 100

Runs the committed agent ``models/<task>/seed0`` on the first ``--episodes`` evaluation seeds
with :func:`auvbench.envs.rollout.rollout` on an ``AUVVectorEnv`` of N slots (one torch thread)
and prints the policy's microseconds per vehicle-step (time in ``predict`` divided by the
vehicles it served) and the wall microseconds per vehicle-step of the whole rollout.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch

import auvbench  # noqa: F401
from auvbench.envs.rollout import rollout
from auvbench.envs.tasks import EVAL_SEEDS
from auvbench.experiments.registry import make_planner

MODELS = Path(__file__).resolve().parents[1] / "models"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="UTrap", help="paper task whose seed-0 agent runs")
    parser.add_argument("--episodes", type=int, default=100, help="evaluation episodes")
    parser.add_argument("--num-envs", type=int, nargs="+", default=[1, 16, 100], help="N")
    args = parser.parse_args()
    torch.set_num_threads(1)
    policy = make_planner("ppo", model=str(MODELS / args.task / "seed0"))
    rollout(policy, args.task, EVAL_SEEDS[:2])  # warm-up
    print(f"PPO agent {args.task}/seed0, {args.episodes} episodes, one torch thread")
    print(f"{'N':>4s} {'policy us/vehicle-step':>24s} {'rollout us/vehicle-step':>25s} "
          f"{'success':>8s}")  # fmt: skip
    for n in args.num_envs:
        t0 = time.perf_counter()
        eps = rollout(policy, args.task, EVAL_SEEDS[: args.episodes], num_envs=n)
        wall = time.perf_counter() - t0
        steps = sum(e.steps for e in eps)
        policy_us = 1e6 * sum(e.compute_s for e in eps) / steps
        success = sum(bool(e.info["success"]) for e in eps) / len(eps)
        print(f"{n:4d} {policy_us:24.1f} {1e6 * wall / steps:25.1f} {success:8.0%}", flush=True)


if __name__ == "__main__":
    main()
