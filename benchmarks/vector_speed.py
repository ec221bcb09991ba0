"""Batched-env speed: env-steps/s of the native vector env vs SB3's DummyVecEnv, PPO training
steps/s with each, and the compute floor of the sonar ray-cast.

    .venv/bin/python benchmarks/vector_speed.py [--task Clutter] [--sizes 1,16,64,256]
        [--seconds 2] [--ppo-steps 4096] [--ppo-envs 16,64] [--skip-ppo]

Random actions, full 240-beam sonar, autoresets included (the randomised task: every reset draws
a new scene). Rows:

- ``native``: :class:`~auvbench.envs.vector_env.AUVVectorEnv` (Gymnasium API, NEXT_STEP);
- ``native-sb3``: :class:`~auvbench.agents.sb3_vec_env.AUVSB3VecEnv` (SB3 API, what
  ``--vec native`` trains on);
- ``dummy``: SB3 ``DummyVecEnv`` of N single :class:`~auvbench.envs.auv_env.AUVEnv`.

Rates are printed per wall-clock second and per CPU second of this process
(``time.process_time``): on a shared machine the second is the one-core figure; the ratios use
it. One thread for everything (BLAS and torch are pinned to one thread below).

The compute floor: an env step casts 240 beams against every sphere of the scene (11 in
Clutter); one ray-sphere test is about 10 flops (dot product 5, discriminant 2, sqrt 1, root 1,
compare 1). This core's flop rate is measured with a one-thread float64 matmul; the floor is
tests x flops / rate, and the printed fraction is floor time / measured time per env step. The
sonar kernel's own time (all spheres tested, no range culling) is printed too: the floor of this
implementation.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402

import numpy as np  # noqa: E402

import auvbench  # noqa: E402, F401
from auvbench import jit  # noqa: E402
from auvbench.agents.sb3_vec_env import AUVSB3VecEnv  # noqa: E402
from auvbench.envs.auv_env import AUVEnv  # noqa: E402
from auvbench.envs.tasks import make_task  # noqa: E402
from auvbench.envs.vector_env import AUVVectorEnv  # noqa: E402

FLOPS_PER_TEST = 10
#: A ray-box test (slab method): 3 rotated components 15, 6 divisions, 6 min/max, 4 compares.
FLOPS_PER_BOX = 31


def _timed(step: Callable[[np.ndarray], None], n: int, seconds: float, seed: int = 0) -> tuple:
    """``(env-steps per wall s, per CPU s)`` of ``step`` over at least ``seconds``."""
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, (64, n, 2)).astype(np.float32)
    for k in range(5):  # warm up (compiled kernels loaded, caches filled)
        step(actions[k])
    calls, wall0, cpu0 = 0, time.perf_counter(), time.process_time()
    while time.perf_counter() - wall0 < seconds:
        for k in range(8):
            step(actions[(calls + k) % 64])
        calls += 8
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    return calls * n / wall, calls * n / cpu


def env_rates(task: str, n: int, seconds: float) -> dict[str, tuple[float, float]]:
    """Env-steps/s of the three layouts with ``n`` envs."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    out = {}
    native = AUVVectorEnv(task, n)
    native.reset(seed=0)
    out["native"] = _timed(lambda a: native.step(a), n, seconds)
    sb3 = AUVSB3VecEnv(task, n, seed=0)
    sb3.reset()
    out["native-sb3"] = _timed(lambda a: sb3.step(a), n, seconds)
    dummy = DummyVecEnv([lambda: AUVEnv(task) for _ in range(n)])
    dummy.seed(0)
    dummy.reset()
    out["dummy"] = _timed(lambda a: dummy.step(a), n, seconds)
    return out


def ppo_rates(task: str, vec: str, n: int, steps: int, seed: int = 0) -> tuple[float, float]:
    """``(PPO learn steps/s, rollout-only steps/s)``, CPU seconds, ``steps`` env steps."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    torch.set_num_threads(1)
    if vec == "native":
        venv = AUVSB3VecEnv(task, n, seed=seed)
    else:
        venv = DummyVecEnv([lambda: AUVEnv(task) for _ in range(n)])
        venv.seed(seed)
    model = PPO(
        "MultiInputPolicy",
        venv,
        n_steps=max(steps // n, 8),
        batch_size=256,
        n_epochs=4,
        seed=seed,
        device="cpu",
        policy_kwargs={"net_arch": [64, 64]},
    )
    cpu0 = time.process_time()
    model.learn(total_timesteps=steps)
    learn = model.num_timesteps / (time.process_time() - cpu0)
    obs, done, cpu0 = venv.reset(), 0, time.process_time()
    while done < steps:
        action, _ = model.predict(obs, deterministic=False)
        obs, *_ = venv.step(action)
        done += n
    return learn, done / (time.process_time() - cpu0)


def flop_rate(size: int = 384, repeats: int = 20) -> float:
    """float64 flops per CPU second of a one-thread matmul (this core's practical peak)."""
    a = np.random.default_rng(0).normal(size=(size, size))
    a @ a
    cpu0 = time.process_time()
    for _ in range(repeats):
        a @ a
    return 2.0 * size**3 * repeats / (time.process_time() - cpu0)


def kernel_floor(task_name: str, n: int = 256, repeats: int = 50) -> float:
    """CPU seconds per vehicle of the sonar kernel alone, every primitive tested (no range or
    cone culling: ``limit = inf``, ``cull=False``)."""
    from auvbench.envs.geometry import beam_hits
    from auvbench.envs.kinematics import body_to_earth
    from auvbench.envs.obstacles import stack_packed

    task = make_task(task_name)
    rngs = [np.random.default_rng(i) for i in range(n)]
    scenes = [task.sample(r) for r in rngs]
    spheres, boxes = stack_packed([s.packed for s in scenes]).kernel_arrays
    pos = np.array([s.start for s in scenes])
    rot = body_to_earth(np.array([s.theta0 for s in scenes]), np.array([s.psi0 for s in scenes]))
    body = task.sonar._body_t
    beam_hits(spheres, boxes, pos, rot, body, np.inf, False)
    cpu0 = time.process_time()
    for _ in range(repeats):
        beam_hits(spheres, boxes, pos, rot, body, np.inf, False)
    return (time.process_time() - cpu0) / (repeats * n)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--task", default="Clutter")
    parser.add_argument("--sizes", default="1,16,64,256")
    parser.add_argument("--seconds", type=float, default=2.0, help="per measurement")
    parser.add_argument("--ppo-steps", type=int, default=4096)
    parser.add_argument("--ppo-envs", default="16,64")
    parser.add_argument("--skip-ppo", action="store_true")
    args = parser.parse_args()
    task = make_task(args.task)
    print(f"task {args.task}, backend {jit.get_backend()}, {os.cpu_count()} CPUs, 1 thread")
    print("env-steps/s (wall | CPU)")
    print(
        f"{'N':>5s} {'native':>17s} {'native-sb3':>17s} {'dummy':>17s}"
        f" {'native/dummy':>13s} {'sb3/dummy':>10s}"
    )
    last = None
    for n in (int(s) for s in args.sizes.split(",")):
        r = env_rates(args.task, n, args.seconds)
        cells = " ".join(f"{w:8,.0f}|{c:8,.0f}" for w, c in r.values())
        ratio = r["native"][1] / r["dummy"][1]
        ratio_sb3 = r["native-sb3"][1] / r["dummy"][1]
        print(f"{n:5d} {cells} {ratio:12.1f}x {ratio_sb3:9.1f}x", flush=True)
        last = (n, r)
    # compute floor (the scene of the first evaluation-free draw; Clutter: 11 spheres, no box)
    packed = task.sample(np.random.default_rng(0)).packed
    beams = task.sonar.n_beams
    tests = beams * (packed.num_spheres + packed.num_boxes)
    flops = beams * (packed.num_spheres * FLOPS_PER_TEST + packed.num_boxes * FLOPS_PER_BOX)
    rate = flop_rate()
    floor_s = flops / rate
    print(
        f"\ncompute floor: {beams} beams x ({packed.num_spheres} spheres + {packed.num_boxes}"
        f" boxes) = {tests:,} ray tests/step, {flops:,} flops; one-thread matmul"
        f" {rate / 1e9:.1f} GFLOP/s -> {floor_s * 1e6:.2f} us/step = {1 / floor_s:,.0f}"
        " env-steps/s"
    )
    if jit.numba_enabled():
        k = kernel_floor(args.task)
        print(
            f"sonar kernel alone (no culling): {k * 1e6:.2f} us/vehicle = {1 / k:,.0f} scans/s,"
            f" {tests / k / 1e9:.2f} G tests/s ({flops / k / rate:.0%} of the matmul rate)"
        )
    if last is not None:
        n, r = last
        for name, (_, cpu) in r.items():
            print(f"N={n} {name}: {cpu:,.0f} env-steps/s = {cpu * floor_s:.1%} of the floor")
    if args.skip_ppo:
        return
    print(f"\nPPO ({args.ppo_steps} steps, MultiInputPolicy [64, 64], 4 epochs; CPU s)")
    print(f"{'vec':>8s} {'N':>4s} {'learn steps/s':>14s} {'rollout steps/s':>16s}")
    for n in (int(s) for s in args.ppo_envs.split(",")):
        for vec in ("native", "dummy"):
            learn, roll = ppo_rates(args.task, vec, n, args.ppo_steps)
            print(f"{vec:>8s} {n:4d} {learn:14,.0f} {roll:16,.0f}", flush=True)


if __name__ == "__main__":
    main()
