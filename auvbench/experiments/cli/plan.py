"""``auvbench plan``: run one planner episode on a task and save a 3D picture of it.

    auvbench plan --task UTrap --planner mpf-vs --point-mass --plot utrap.png

prints one line (outcome, time, path length, closest approach, clearance, planner compute per
step) and draws the obstacles, the path, start and goal and the current arrows like the paper's
Figs. 6-11. By default the scene is the task's paper-exact form (``--randomize`` draws one from
``--seed``) in the default vehicle setting (``--point-mass``: the paper's ``max_rate=None``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from auvbench.experiments.cli.common import (
    CliError,
    add_episode_arguments,
    check_task_id,
    episode_env_overrides,
    episode_planner,
)

#: Labels of the paths in the picture (the keys of ``auvbench.envs.render.PATH_COLOURS``).
LABELS = {"apf": "APF", "mpf-vs": "MPF-VS", "ppo": "PPO"}


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``plan`` subcommand to an ``argparse`` subparsers object.

    :param subparsers: what ``ArgumentParser.add_subparsers()`` returned.
    :return: the new subparser.
    """
    plan = subparsers.add_parser(
        "plan", help="run one planner episode on a task and save a 3D picture"
    )
    plan.add_argument(
        "--task", default="GNRON", help="task name (GNRON, UTrap, Clutter, Random) or env id"
    )
    plan.add_argument(
        "--scene", default=None, help="a YAML scene file instead of --task (auvbench.envs.scenes)"
    )
    add_episode_arguments(plan)
    plan.add_argument("--plot", default=None, help="PNG to write (default: no picture)")
    plan.set_defaults(func=run)
    return plan


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Run the episode that ``args`` describe; print the summary line and save the picture.

    :raises CliError: an unknown task, planner or perception mode, or a missing ``--model``.
    :return: the summary (also printed).
    """
    from auvbench.envs.auv_env import AUVEnv
    from auvbench.envs.rollout import rollout
    from auvbench.envs.scenes import env_task, task_from_yaml
    from auvbench.experiments.runs import check_output_file

    if args.scene is not None:
        try:
            task = task_from_yaml(args.scene)
        except OSError as exc:
            raise CliError(f"--scene {args.scene}: {exc.strerror or exc}") from None
    else:
        task = env_task(check_task_id(args.task))[0]
    if args.plot:
        check_output_file(args.plot, "--plot")  # before the episode runs
    planner_name, planner = episode_planner(args)
    env = AUVEnv(task, **episode_env_overrides(args))
    core = env.unwrapped
    (ep,) = rollout(planner, env, [args.seed])
    info, steps, compute = ep.info, ep.steps, ep.compute_s
    outcome = "success" if info["success"] else "collision" if info["collision"] else "timeout"
    if info["out_of_domain"]:
        outcome = "out of domain"
    summary = {
        "task": core.task.id,
        "planner": planner_name,
        "outcome": outcome,
        "time": info["time"],
        "path_length": info["path_length"],
        "closest_approach": info["closest_approach"],
        "min_clearance": info["min_clearance"],
        "us_per_step": 1e6 * compute / max(steps, 1),
    }
    vehicle = "point mass" if args.point_mass else f"max_rate {core.task.max_rate} rad/s"
    line = (
        f"{core.task.id} {planner_name} ({args.obstacles}, {vehicle}, "
        f"{'randomised seed ' + str(args.seed) if args.randomize else 'paper-exact'}): "
        f"{outcome} at t={info['time']:.1f} s, path {info['path_length']:.1f} m, "
        f"closest {info['closest_approach']:.3f} m, clearance {info['min_clearance']:.2f} m, "
        f"{summary['us_per_step']:.0f} us/step"
    )
    if args.plot:
        import matplotlib.pyplot as plt

        from auvbench.envs.render import plot_paths

        out = Path(args.plot)
        label = LABELS.get(planner_name, planner_name)
        fig = plot_paths(
            core.task, ep.scene, {label: ep.positions}, out,
            title=f"{core.task.id}: {planner_name}, {outcome}",
        )  # fmt: skip
        plt.close(fig)
        line += f" -> {out}"
    print(line)
    env.close()
    return summary
