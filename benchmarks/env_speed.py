"""Single-env speed: steps/s with random actions and the full 240-beam sonar, the bare sonar
kernel of the same beams and obstacles, and (``--base REV``) a git revision against this tree.

    .venv/bin/python benchmarks/env_speed.py [--steps 5000] [--tasks GNRON,UTrap,Clutter,Random]
    .venv/bin/python benchmarks/env_speed.py --base 6b460f8 [--rounds 5] [--tasks UTrap,Clutter]

Runs on the unwrapped env (as SB3's vector envs call it) and through ``gymnasium.make`` (with
Gymnasium's checker and order-enforcing wrappers). Each rate is per wall-clock second and per CPU
second of this process (``time.process_time``; on a shared machine the CPU figure is the one-core
speed). A short warm-up first loads the compiled kernels (numba backend; ``AUVBENCH_NUMBA=0`` for
pure numpy). ``kernel x`` is the step's time over one bare scan of the sonar kernel (same beams,
same obstacles, one vehicle): what the env adds to the ray-cast.

``--base REV`` checks the revision out in a temporary git worktree and times the unwrapped env of
both trees in subprocesses (each importing its own ``auvbench``), alternating which goes first
over ``--rounds`` rounds, so both see the same machine load; it prints each tree's CPU steps/s
(min-max over the rounds) and the median of the per-round ratios new / base.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

TASKS = ("GNRON", "UTrap", "Clutter", "Random")
ROOT = Path(__file__).resolve().parent.parent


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
    """Full 240-beam sonar scans per CPU second for one vehicle (the bare kernel)."""
    from auvbench.envs.kinematics import body_to_earth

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


def _worker(tasks: list[str], steps: int) -> None:
    """Print ``{task: CPU steps/s of the unwrapped env}`` as JSON (the tree's own auvbench)."""
    import auvbench  # noqa: F401  (registers the ids)

    rates = {t: steps_per_second(gym.make(f"auvbench/{t}-v0").unwrapped, steps)[1] for t in tasks}
    print(json.dumps(rates))


def _time_tree(tree: Path, tasks: list[str], steps: int) -> dict[str, float]:
    """The worker's rates with ``tree``'s auvbench first on the path."""
    env = {**os.environ, "PYTHONPATH": str(tree), "OMP_NUM_THREADS": "1"}
    out = subprocess.run(
        [sys.executable, __file__, "--worker", "--steps", str(steps), "--tasks", ",".join(tasks)],
        env=env, cwd=tree, check=True, capture_output=True, text=True,
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def compare(base: str, tasks: list[str], steps: int, rounds: int) -> None:
    """Time revision ``base`` against this tree, alternating, and print the ratios."""
    with tempfile.TemporaryDirectory(prefix="auvbench-base-") as tmp:
        worktree = Path(tmp) / "base"
        subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(worktree), base],
            check=True,
        )  # fmt: skip
        try:
            rates: dict[str, list[list[float]]] = {"base": [], "new": []}
            trees = {"base": worktree, "new": ROOT}
            for r in range(rounds):
                order = ("base", "new") if r % 2 == 0 else ("new", "base")
                for name in order:
                    got = _time_tree(trees[name], tasks, steps)
                    rates[name].append([got[t] for t in tasks])
                print(f"round {r + 1}/{rounds} done", file=sys.stderr, flush=True)
        finally:
            subprocess.run(
                ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(worktree)],
                check=False,
            )  # fmt: skip
    print(f"unwrapped env, CPU steps/s over {rounds} alternating rounds; base = {base}")
    print(f"{'task':8s} {'base':>17s} {'this tree':>17s} {'new / base':>11s}")
    for k, task in enumerate(tasks):
        old = [row[k] for row in rates["base"]]
        new = [row[k] for row in rates["new"]]
        ratio = statistics.median(n / o for n, o in zip(new, old, strict=True))
        print(
            f"{task:8s} {min(old):8,.0f}-{max(old):<8,.0f} {min(new):8,.0f}-{max(new):<8,.0f} "
            f"{ratio:10.2f}x"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--tasks", default=",".join(TASKS), help="comma-separated task names")
    parser.add_argument("--base", help="a git revision to time against this tree")
    parser.add_argument("--rounds", type=int, default=5, help="alternating rounds (--base)")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    tasks = [t for t in args.tasks.split(",") if t]
    if args.worker:
        _worker(tasks, args.steps)
        return
    if args.base:
        compare(args.base, tasks, args.steps, args.rounds)
        return
    import auvbench  # noqa: F401
    from auvbench.jit import get_backend

    print(f"backend {get_backend()}; steps/s as wall | CPU; kernel x = step time / bare scan")
    head = ("unwrapped", "gym.make")
    print(f"{'task':8s} {head[0]:>17s} {head[1]:>17s} {'scans/s (CPU)':>14s} {'kernel x':>9s}")
    for name in tasks:
        raw = steps_per_second(gym.make(f"auvbench/{name}-v0").unwrapped, args.steps)
        wrapped = steps_per_second(gym.make(f"auvbench/{name}-v0"), args.steps)
        scans = casts_per_second(name, args.steps)
        cells = " ".join(f"{w:8,.0f}|{c:8,.0f}" for w, c in (raw, wrapped))
        print(f"{name:8s} {cells} {scans:14,.0f} {scans / raw[1]:9.2f}", flush=True)


if __name__ == "__main__":
    main()
