"""PPO training throughput: steps/s of ``model.learn`` (rollouts + updates), one torch thread.

    .venv/bin/python benchmarks/train_speed.py [--task GNRON] [--steps 16384] [--layouts 1,8,16,s2]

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


def measure(task: str, layout: str, steps: int, seed: int = 0) -> tuple[float, float, float]:
    """``(learn steps/s, learn steps per CPU second, rollout-only steps/s)`` of one layout.

    Steps per CPU second (this process's CPU time) is what a dedicated core would give; it is
    the fairer number on a busy machine (not meaningful for subprocess layouts)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.utils import set_random_seed

    from auvbench.agents.config import activation_class, load_config
    from auvbench.agents.venvs import build_task, make_train_venv, vec_normalize

    vec = "subproc" if layout.startswith("s") else "dummy"
    n_envs = int(layout.removeprefix("s"))
    rollout = 2048
    cfg = load_config(
        task,
        overrides={
            "n_envs": n_envs,
            "n_steps": rollout // n_envs,
            "batch_size": min(256, rollout),
            "total_timesteps": steps,
        },
    )
    torch.set_num_threads(1)
    set_random_seed(seed)
    venv = vec_normalize(make_train_venv(build_task(task, cfg), cfg, seed, vec), cfg, True)
    kwargs = cfg.policy_kwargs()
    kwargs["activation_fn"] = activation_class(cfg.activation)
    model = PPO(
        "MultiInputPolicy", venv, policy_kwargs=kwargs, seed=seed, device="cpu", **cfg.sb3_kwargs()
    )
    start, cpu = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=steps)
    learn_rate = model.num_timesteps / (time.perf_counter() - start)
    cpu_rate = model.num_timesteps / (time.process_time() - cpu)
    # Rollout only: the same policy acting in the same envs, no updates.
    obs = venv.reset()
    n = 0
    start = time.perf_counter()
    while n < min(steps, 8192):
        action, _ = model.predict(obs, deterministic=False)
        obs, _, _, _ = venv.step(action)
        n += n_envs
    rollout_rate = n / (time.perf_counter() - start)
    venv.close()
    return learn_rate, cpu_rate, rollout_rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--task", default="GNRON")
    parser.add_argument("--steps", type=int, default=16384)
    parser.add_argument("--layouts", default="1,8,16,s2", help="comma-separated layouts")
    args = parser.parse_args()
    print(f"task {args.task}, {args.steps} steps per layout, {os.cpu_count()} CPUs, 1 torch thread")
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    head = ("layout", "learn steps/s", "per CPU s", "rollout steps/s", "1M steps")
    print(f"{head[0]:>8s} {head[1]:>14s} {head[2]:>10s} {head[3]:>16s} {head[4]:>9s}")
    for layout in args.layouts.split(","):
        learn, cpu, roll = measure(args.task, layout.strip(), args.steps)
        hours = 1e6 / learn / 3600
        print(f"{layout:>8s} {learn:14,.0f} {cpu:10,.0f} {roll:16,.0f} {hours:8.2f}h", flush=True)
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
