"""Single-env speed: steps/s with random actions and the full 240-beam sonar, and sonar casts/s.

    .venv/bin/python benchmarks/env_speed.py [--steps 5000]

Runs on the unwrapped env (as SB3's vector envs call it) and through ``gymnasium.make`` (with
Gymnasium's checker and order-enforcing wrappers).
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import auvbench  # noqa: F401
from auvbench.envs.kinematics import body_to_earth

TASKS = ("GNRON", "UTrap", "Clutter", "Random")


def steps_per_second(env: gym.Env, steps: int, seed: int = 0) -> float:
    """Random-action steps per second, resets included."""
    actions = np.random.default_rng(seed).uniform(-1, 1, (steps, 2)).astype(np.float32)
    env.reset(seed=seed)
    start = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - start)


def casts_per_second(task_name: str, repeats: int) -> float:
    """Full 240-beam sonar scans per second for one vehicle."""
    env = gym.make(f"auvbench/{task_name}-v0", randomize=False).unwrapped
    env.reset(seed=0)
    scene, sonar = env.scene, env.task.sonar
    pos = np.asarray([scene.start]) + 0.5
    rot = body_to_earth(np.array([0.0]), np.array([0.8]))
    start = time.perf_counter()
    for _ in range(repeats):
        sonar.scan(scene.packed, pos, rot)
    return repeats / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=5000)
    args = parser.parse_args()
    print(f"{'task':8s} {'steps/s (unwrapped)':>20s} {'steps/s (gym.make)':>19s} {'scans/s':>9s}")
    for name in TASKS:
        raw = steps_per_second(gym.make(f"auvbench/{name}-v0").unwrapped, args.steps)
        wrapped = steps_per_second(gym.make(f"auvbench/{name}-v0"), args.steps)
        scans = casts_per_second(name, args.steps)
        print(f"{name:8s} {raw:20,.0f} {wrapped:19,.0f} {scans:9,.0f}")


if __name__ == "__main__":
    main()
