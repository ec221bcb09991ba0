"""Planner compute per vehicle-step (microseconds in ``predict``, CPU and wall) and success rate.

    .venv/bin/python benchmarks/planner_speed.py                      # paper tasks, N = 1 and 64
    .venv/bin/python benchmarks/planner_speed.py --repeat 3           # best of 3 (a busy machine)
    .venv/bin/python benchmarks/planner_speed.py --episodes 100       # + the 100-episode rates
    .venv/bin/python benchmarks/planner_speed.py --obstacles sonar --point-mass
    .venv/bin/python benchmarks/planner_speed.py --per-slot           # the per-slot reference

Runs the randomised tasks on the first ``--episodes`` evaluation seeds (``EVAL_SEEDS``) through
:func:`auvbench.envs.rollout.rollout` with ``N`` vehicles at once, for each ``N`` of
``--num-envs``, and reports the time in ``predict`` per vehicle-step: the batched calls' time
divided by the vehicle-steps of the recorded episodes (a slot that has no seed left idles on a
repeat of the first one, and its share counts too, as it does in an evaluation); the env's own
step is not counted. ``cpu`` is the process's CPU time in ``predict`` (what to compare on a
machine shared with other jobs), ``wall`` the rollout's own timing (``Episode.compute_s``); with
``--repeat R`` each is the smallest of R runs. The first episode of a process compiles the
numba kernels (or loads them from numba's cache); a warm-up episode runs first.

``--per-slot`` runs :meth:`Planner.predict`'s per-slot copies calling ``act`` (the reference the
vectorised ``PotentialFieldPlanner.predict`` is tested against, bit for bit) instead.
Targets: under 50 us per step for one vehicle, at most 5 us per vehicle-step at N = 64.

``--path-cost`` times the MPF's predicted path alone (:func:`predict_path`, the H-judging path of
``n_judge`` points each MPF-VS step integrates) from the states of one episode per task, in one
compiled loop: with the scene's obstacles, and with none (the floor: the attraction and the
step, which every point pays); and what a call from Python adds to one path (numba's dispatch,
which the batched planner pays once a step, not once a path).
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

import auvbench  # noqa: F401
from auvbench.baselines.potential_field import Field, FieldObstacles, predict_path
from auvbench.baselines.potentials import HAVE_NUMBA
from auvbench.envs.rollout import rollout
from auvbench.envs.tasks import EVAL_SEEDS
from auvbench.experiments.registry import make_planner
from auvbench.jit import jit

TASKS = ("GNRON", "UTrap", "Clutter")
PLANNERS = ("apf", "mpf-vs")


class CpuTimed:
    """A planner whose ``predict`` also counts the process's CPU seconds (:attr:`cpu_s`)."""

    def __init__(self, planner: Any) -> None:
        self.planner = planner
        self.uses_truth = planner.uses_truth
        self.cpu_s = 0.0

    def predict(self, *args: Any, **kwargs: Any) -> Any:
        t0 = time.process_time()
        out = self.planner.predict(*args, **kwargs)
        self.cpu_s += time.process_time() - t0
        return out

    def episode_record(self, slot: int) -> dict[str, Any]:
        return self.planner.episode_record(slot)  # type: ignore[no-any-return]


def measure(
    planner_name: str,
    task: str,
    episodes: int,
    obstacles: str,
    point_mass: bool,
    num_envs: int,
    per_slot: bool = False,
) -> dict[str, float]:
    """Success rate, collisions and planner microseconds (CPU and wall) per vehicle-step."""
    env_kw = {"max_rate": None} if point_mass else {}
    planner = make_planner(planner_name, obstacles=obstacles)
    if per_slot:
        planner.vectorised = False
    rollout(planner, task, EVAL_SEEDS[:1], **env_kw)  # warm-up (numba compile or cache load)
    timed = CpuTimed(planner)
    eps = rollout(timed, task, EVAL_SEEDS[:episodes], num_envs=num_envs, **env_kw)
    steps = sum(e.steps for e in eps)
    return {
        "success": sum(bool(e.info["success"]) for e in eps) / episodes,
        "collisions": sum(bool(e.info["collision"]) for e in eps),
        "wall_us": 1e6 * sum(e.compute_s for e in eps) / steps,
        "cpu_us": 1e6 * timed.cpu_s / steps,
        "steps": steps,
    }


@jit
def _judged_paths(
    positions: np.ndarray, path: np.ndarray, n: int, step: float, field: Field
) -> float:
    """MPF-VS's judged path from each of ``positions``, in one compiled loop (no call from
    Python per path); returns the sum of the H values (so nothing is optimised away)."""
    total = 0.0
    for i in range(positions.shape[0]):
        path[0, 0], path[0, 1], path[0, 2] = positions[i, 0], positions[i, 1], positions[i, 2]
        _, _, h = predict_path(path, n, step, n, field, 1.0, 0.0)
        total += h
    return total


def path_cost(task: str, repeats: int = 20) -> dict[str, float]:
    """Microseconds per predicted path of MPF-VS from the states of one episode of ``task``
    (``EVAL_SEEDS[1]``), with the scene's obstacles and with none, and its number of points.

    The paths run in one compiled loop; ``call_us`` is what one call of :func:`predict_path`
    from Python costs on top (numba's dispatch of its arguments), which the batched planner
    pays once per step for all its slots, not per path."""
    planner = make_planner("mpf-vs")
    episode = rollout(planner, task, EVAL_SEEDS[1:2])[0]
    slot = planner.slot_planner(0)
    field, settings = slot.field, slot.task_settings
    n, step = settings.n_judge, settings.step
    path = np.zeros((n + 1, 3))
    positions = np.ascontiguousarray(episode.positions, dtype=float)
    out = {"points": float(n)}
    for label, keep in (("obstacles", None), ("none", 0)):
        arrays = FieldObstacles(*(np.ascontiguousarray(a[:keep]) for a in field.obstacles))
        kept = field._replace(obstacles=arrays)
        args = (path, n, step, kept)
        _judged_paths(positions[:1], *args)  # compile (or load from the cache)
        t0 = time.process_time()
        for _ in range(repeats):
            _judged_paths(positions, *args)
        out[label] = 1e6 * (time.process_time() - t0) / (repeats * len(positions))
        if keep is None:
            t0 = time.process_time()
            for _ in range(repeats):
                for x in positions:
                    path[0] = x
                    predict_path(path, n, step, n, kept, 1.0, 0.0)
            per_call = 1e6 * (time.process_time() - t0) / (repeats * len(positions))
            out["call_us"] = per_call - out[label]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=64, help="episodes per task and planner")
    parser.add_argument("--num-envs", type=int, nargs="+", default=[1, 64], help="vehicles N")
    parser.add_argument("--obstacles", default="map", choices=("map", "sonar"))
    parser.add_argument("--point-mass", action="store_true", help="max_rate=None")
    parser.add_argument("--planners", nargs="+", default=list(PLANNERS), help="planner names")
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), help="task names")
    parser.add_argument("--repeat", type=int, default=1, help="runs per row (the best is shown)")
    parser.add_argument("--per-slot", action="store_true", help="the per-slot reference path")
    parser.add_argument("--path-cost", action="store_true", help="time MPF's predicted path")
    args = parser.parse_args()
    if args.path_cost:
        print("MPF-VS predicted path (the H-judging one), CPU us per path, one episode per task")
        for task in args.tasks:
            c = path_cost(task)
            print(f"{task:8s} {c['points']:.0f} points: {c['obstacles']:.2f} us with the "
                  f"obstacles, {c['none']:.2f} us with none "
                  f"({1e3 * c['none'] / c['points']:.0f} ns a point); a call from Python adds "
                  f"{c['call_us']:.2f} us", flush=True)  # fmt: skip
        return
    setting = "point mass" if args.point_mass else "vehicle (max_rate 1 rad/s)"
    path = "per-slot reference" if args.per_slot else "vectorised"
    print(
        f"{args.obstacles} mode, {setting}, numba={HAVE_NUMBA}, {path} predict, "
        f"{args.episodes} randomised episodes (EVAL_SEEDS) each, best of {args.repeat}"
    )
    print(f"{'task':8s} {'planner':16s} {'N':>4s} {'success':>8s} {'coll.':>6s} "
          f"{'cpu us/veh-step':>16s} {'wall us/veh-step':>17s} {'steps':>7s}")  # fmt: skip
    for task in args.tasks:
        for name in args.planners:
            for n in args.num_envs:
                runs = [
                    measure(
                        name, task, args.episodes, args.obstacles, args.point_mass, n, args.per_slot
                    )  # fmt: skip
                    for _ in range(max(1, args.repeat))
                ]
                r = runs[0]
                cpu = min(x["cpu_us"] for x in runs)
                wall = min(x["wall_us"] for x in runs)
                print(
                    f"{task:8s} {name:16s} {n:4d} {r['success']:8.0%} {r['collisions']:6d} "
                    f"{cpu:16.1f} {wall:17.1f} {r['steps']:7d}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
