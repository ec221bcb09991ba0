"""Single-env speed: steps/s with random actions and the full 240-beam sonar, and sonar casts/s.

    .venv/bin/python benchmarks/env_speed.py [--steps 5000]

Runs on the unwrapped env (as SB3's vector envs call it) and through ``gymnasium.make`` (with
Gymnasium's checker and order-enforcing wrappers). Each rate is per wall-clock second and per CPU
second of this process (``time.process_time``; on a shared machine the CPU figure is the one-core
speed). A short warm-up first loads the compiled kernels (numba backend; ``AUVBENCH_NUMBA=0`` for
pure numpy).
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import auvbench  # noqa: F401
from auvbench.envs.kinematics import body_to_earth
from auvbench.jit import get_backend

TASKS = ("GNRON", "UTrap", "Clutter", "Random")


def steps_per_second(env: gym.Env, steps: int, seed: int = 0) -> tuple[float, float]:
    """Random-action ``(steps per wall s, per CPU s)``, resets included."""
    actions = np.random.default_rng(seed).uniform(-1, 1, (steps, 2)).astype(np.float32)
    env.reset(seed=seed)
    for a in actions[:50]:  # warm-up
        env.step(a)
    env.reset(seed=seed)
    wall, cpu = time.perf_counter(), time.process_time()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - wall), steps / (time.process_time() - cpu)


def casts_per_second(task_name: str, repeats: int) -> float:
    """Full 240-beam sonar scans per CPU second for one vehicle."""
    env = gym.make(f"auvbench/{task_name}-v0", randomize=False).unwrapped
    env.reset(seed=0)
    scene, sonar = env.scene, env.task.sonar
    pos = np.asarray([scene.start]) + 0.5
    rot = body_to_earth(np.array([0.0]), np.array([0.8]))
    sonar.scan(scene.packed, pos, rot)
    start = time.process_time()
    for _ in range(repeats):
        sonar.scan(scene.packed, pos, rot)
    return repeats / (time.process_time() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=5000)
    args = parser.parse_args()
    print(f"backend {get_backend()}; steps/s as wall | CPU")
    print(f"{'task':8s} {'unwrapped':>17s} {'gym.make':>17s} {'scans/s (CPU)':>14s}")
    for name in TASKS:
        raw = steps_per_second(gym.make(f"auvbench/{name}-v0").unwrapped, args.steps)
        wrapped = steps_per_second(gym.make(f"auvbench/{name}-v0"), args.steps)
        scans = casts_per_second(name, args.steps)
        cells = " ".join(f"{w:8,.0f}|{c:8,.0f}" for w, c in (raw, wrapped))
        print(f"{name:8s} {cells} {scans:14,.0f}", flush=True)


if __name__ == "__main__":
    main()
