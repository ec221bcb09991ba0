"""Training throughput per algorithm: steps/s of ``model.learn`` (rollouts + updates), one torch
thread.

    .venv/bin/python benchmarks/train_speed.py [--algo ppo,sac,td3,recurrentppo] [--task GNRON]
        [--steps 16384] [--layouts 1,8,16,s2,n16]

``--algo`` takes a comma-separated list; each algorithm trains with its own YAML settings
(``n_envs`` overridden by the layout; PPO's and RecurrentPPO's rollout kept at 2048 steps).
Layout ``nN`` = N envs in the native batched adapter (``--vec native``).

Each layout trains a fresh PPO (the task's hyperparameters from ``hyperparams.yaml``, with
``n_envs`` and a rollout of ``2048`` steps overridden) for ``--steps`` steps on the randomised
task, without evaluation or checkpoints. Layouts: ``N`` = N envs in one process
(``DummyVecEnv``), ``sN`` = N envs in N subprocesses (``SubprocVecEnv``). The rollout-only rate
(policy inference + env steps, no gradient updates) is reported too, so the update share shows,
and so is the rate per CPU second of this process (what one dedicated core would give; it
ignores the work of subprocesses). On a shared machine numbers vary with the load, which is
printed before and after.
"""

from __future__ import annotations

import argparse
import os
import time


def measure(
    task: str, layout: str, steps: int, seed: int = 0, algo: str = "ppo"
) -> tuple[float, float, float]:
    """``(learn steps/s, learn steps per CPU second, rollout-only steps/s)`` of one layout.

    Steps per CPU second (this process's CPU time) is what a dedicated core would give; it is
    the fairer number on a busy machine (not meaningful for subprocess layouts)."""
    import torch
    from stable_baselines3.common.utils import set_random_seed

    from auvbench.agents.algos import ALGORITHMS, build_model
    from auvbench.agents.config import load_config
    from auvbench.agents.venvs import build_task, make_train_venv, vec_normalize

    vec = {"s": "subproc", "n": "native"}.get(layout[0], "dummy")
    n_envs = int(layout.lstrip("sn"))
    rollout = 2048
    overrides: dict = {"n_envs": n_envs, "total_timesteps": steps}
    if not ALGORITHMS[algo].off_policy:
        overrides.update(n_steps=rollout // n_envs, batch_size=min(256, rollout))
    cfg = load_config(task, overrides=overrides, algo=algo)
    torch.set_num_threads(1)
    set_random_seed(seed)
    venv = vec_normalize(make_train_venv(build_task(task, cfg), cfg, seed, vec), cfg, True)
    model = build_model(venv, cfg, seed)
    start, cpu = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=steps)
    learn_rate = model.num_timesteps / (time.perf_counter() - start)
    cpu_rate = model.num_timesteps / (time.process_time() - cpu)
    # Rollout only: the same policy acting in the same envs, no updates.
    obs = venv.reset()
    n = 0
    start = time.perf_counter()
    state, starts = None, None
    while n < min(steps, 8192):
        action, state = model.predict(obs, state, starts, deterministic=False)
        obs, _, starts, _ = venv.step(action)
        n += n_envs
    rollout_rate = n / (time.perf_counter() - start)
    venv.close()
    return learn_rate, cpu_rate, rollout_rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--algo", default="ppo", help="comma-separated: ppo,sac,td3,recurrentppo")
    parser.add_argument("--task", default="GNRON")
    parser.add_argument("--steps", type=int, default=16384)
    parser.add_argument("--layouts", default="1,8,16,s2", help="comma-separated layouts")
    args = parser.parse_args()
    print(f"task {args.task}, {args.steps} steps per layout, {os.cpu_count()} CPUs, 1 torch thread")
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    head = ("algo", "layout", "learn steps/s", "per CPU s", "rollout steps/s", "1M steps")
    widths = (12, 8, 14, 10, 16, 9)
    print(" ".join(f"{h:>{w}s}" for h, w in zip(head, widths, strict=True)))
    for algo in args.algo.split(","):
        for layout in args.layouts.split(","):
            learn, cpu, roll = measure(args.task, layout.strip(), args.steps, algo=algo.strip())
            hours = 1e6 / learn / 3600
            print(f"{algo:>12s} {layout:>8s} {learn:14,.0f} {cpu:10,.0f} {roll:16,.0f} "
                  f"{hours:8.2f}h", flush=True)  # fmt: skip
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
