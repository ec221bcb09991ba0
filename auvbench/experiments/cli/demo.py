"""``auvbench demo``: a short straight-line rollout on a task, saved as a 3D picture."""

from __future__ import annotations

import argparse

from auvbench.experiments.cli.common import check_task, nonnegative_int, positive_int


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``demo`` to the subcommands."""
    demo = sub.add_parser("demo", help="short rollout on a task, saved as a 3D picture")
    demo.add_argument("--task", default="UTrap", help="task name (GNRON, UTrap, Clutter, Random)")
    demo.add_argument("--steps", type=positive_int, default=400, help="largest number of steps")
    demo.add_argument("--seed", type=nonnegative_int, default=0, help="reset seed")
    demo.add_argument("--out", default="results/demo.png", help="PNG to write")
    demo.set_defaults(func=run)


def run(args: argparse.Namespace) -> None:
    """Build a task, run a short straight-line rollout and save a 3D picture."""
    import gymnasium as gym

    from auvbench.baselines.goal_seeker import GoalSeeker
    from auvbench.envs.render import plot_paths
    from auvbench.envs.rollout import rollout
    from auvbench.experiments.runs import check_output_file

    task_name = check_task(args.task)
    out = check_output_file(args.out, "--out")
    env = gym.make(f"auvbench/{task_name}-v0", randomize=False)
    # Head straight for the goal (no avoidance): a picture of the world, not a planner.
    (ep,) = rollout(GoalSeeker(velocity_synthesis=False), env, [args.seed], max_steps=args.steps)
    task, info = env.unwrapped.task, ep.info
    plot_paths(
        task, ep.scene, {"AUV": ep.positions}, out, title=f"{task.id}: straight-line steering"
    )
    print(
        f"{task.id}: {ep.steps} steps, t={info['time']:.1f} s, return={ep.ret:.2f}, "
        f"success={info['success']}, collision={info['collision']}, "
        f"distance to goal={info['distance_to_goal']:.2f} m -> {out}"
    )
