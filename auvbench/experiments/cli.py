"""The ``auvbench`` command line. Errors are one line on stderr and a non-zero exit."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np


class CliError(Exception):
    """A user error: printed as one line, exit status 2."""


def _cmd_demo(args: argparse.Namespace) -> None:
    """Build a task, run a short goal-seeking rollout and save a 3D picture."""
    import gymnasium as gym

    import auvbench  # noqa: F401  (registers the ids)
    from auvbench.baselines.steering import steering_action
    from auvbench.envs.render import plot_paths
    from auvbench.envs.tasks import make_task

    try:
        make_task(args.task)
    except KeyError as exc:
        raise CliError(str(exc.args[0])) from None
    env = gym.make(f"auvbench/{args.task}-v0", randomize=False)
    core = env.unwrapped
    obs, info = env.reset(seed=args.seed)
    task = core.task
    steps, ret = 0, 0.0
    while steps < args.steps:
        steps += 1
        # Head straight for the goal (no avoidance): a picture of the world, not a planner.
        direction = np.asarray(core.scene.goal) - info["position"]
        action = steering_action(
            info["state"], direction, task.vehicle.max_change(task.dt), task.max_pitch
        )[0]
        obs, reward, terminated, truncated, info = env.step(action.astype(np.float32))
        ret += reward
        if terminated or truncated:
            break
    out = Path(args.out)
    plot_paths(
        task, core.scene, {"AUV": core.path}, out, title=f"{task.id}: straight-line steering"
    )
    print(
        f"{task.id}: {steps} steps, t={info['time']:.1f} s, return={ret:.2f}, "
        f"success={info['success']}, collision={info['collision']}, "
        f"distance to goal={info['distance_to_goal']:.2f} m -> {out}"
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = argparse.ArgumentParser(prog="auvbench", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="short rollout on a task, saved as a 3D picture")
    demo.add_argument("--task", default="UTrap", help="task name (GNRON, UTrap, Clutter, Random)")
    demo.add_argument("--steps", type=int, default=400, help="largest number of steps")
    demo.add_argument("--seed", type=int, default=0, help="reset seed")
    demo.add_argument("--out", default="results/demo.png", help="PNG to write")
    demo.set_defaults(func=_cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``auvbench`` console script."""
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except CliError as exc:
        print(f"auvbench: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
