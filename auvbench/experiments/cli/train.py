"""``auvbench train``: one PPO training run (task x seed) into ``<out>/<task>__ppo__<seed>/``.

Wired into the console script by :func:`add_train_parser`; errors become
:class:`~auvbench.experiments.cli.common.CliError` (one line, exit status 2).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from auvbench.experiments.cli.common import CliError, nonnegative_int, positive_int


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``train`` subcommand to an ``argparse`` subparsers object.

    :param subparsers: what ``ArgumentParser.add_subparsers()`` returned.
    :return: the ``train`` parser.
    """
    p = subparsers.add_parser(
        "train",
        help="train a PPO agent on the randomised form of a task",
        description=(
            "Train one PPO agent (stable-baselines3, MultiInputPolicy, CPU, one torch thread) on "
            "the randomised form of a task; hyperparameters come from the packaged "
            "hyperparams.yaml (or --hyperparams), including the goal-tolerance curriculum of "
            "the training episodes (evaluation always uses the task's tolerance). The run "
            "folder <out>/<task>__ppo__<seed>/ holds run.json (config, command, git commit), "
            "TensorBoard logs, checkpoints (with the curriculum state, so --resume continues at "
            "the tolerance reached), the learning curve (evaluation seeds), the validation curve "
            "(validation seeds), and the exported agent in the safe "
            "format (agent/: the best validated checkpoint with select: best)."
        ),
    )
    p.add_argument("--task", required=True, help="task name: GNRON, UTrap, Clutter or Random")
    p.add_argument("--seed", type=nonnegative_int, default=0, help="run seed (default 0)")
    p.add_argument(
        "--timesteps",
        type=positive_int,
        default=None,
        help="total training steps (default: from YAML)",
    )
    p.add_argument("--quick", action="store_true", help="a small budget (smoke runs, tests)")
    p.add_argument("--out", default="runs", help="parent folder of the run folder (default runs)")
    p.add_argument(
        "--vec",
        choices=("dummy", "subproc", "native"),
        default="dummy",
        help="dummy: all envs in this process (default); subproc: one process per env; "
        "native: one batched AUVSB3VecEnv (same training episodes, faster)",
    )
    p.add_argument(
        "--resume", action="store_true", help="continue the run from its latest checkpoint"
    )
    p.add_argument("--hyperparams", default=None, help="a hyperparameter YAML file to use instead")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> None:
    """Handler of ``auvbench train`` (prints the run folder and the final throughput)."""
    from auvbench.agents.config import ConfigError
    from auvbench.agents.train import NEAR_RADIUS, train
    from auvbench.envs.tasks import make_task
    from auvbench.experiments.runs import check_output_dir

    try:
        make_task(args.task)
    except KeyError as exc:
        raise CliError(str(exc.args[0])) from None
    if args.hyperparams is not None and not Path(args.hyperparams).is_file():
        raise CliError(f"--hyperparams {args.hyperparams}: no such file")
    check_output_dir(args.out, "--out")  # before the envs are built
    try:
        result = train(
            args.task,
            args.seed,
            timesteps=args.timesteps,
            quick=args.quick,
            out=args.out,
            vec=args.vec,
            resume=args.resume,
            hyperparams=args.hyperparams,
        )
    except (ConfigError, FileExistsError, FileNotFoundError, ValueError) as exc:
        raise CliError(str(exc)) from None
    last = result.eval_curve[-1] if result.eval_curve else None
    summary = (
        f"trained {result.num_timesteps} steps in {result.seconds:.0f} s "
        f"({result.steps_per_second:.0f} steps/s) -> {result.run_dir}"
    )
    if last is not None:
        summary += (
            f"; last evaluation: success {last['success_rate']:.0%}, "
            f"within {NEAR_RADIUS:g} m {last['near_rate']:.0%}, "
            f"mean closest approach {last['mean_closest_approach']:.3f} m, "
            f"training goal tolerance {last['train_goal_tolerance']:g} m"
        )
    print(summary)
