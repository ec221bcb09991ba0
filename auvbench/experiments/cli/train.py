"""``auvbench train``: one training run (task x algorithm x seed) into
``<out>/<task>__<algo>__<seed>/``, with rl-zoo's flags (``--algo``, ``--n-timesteps``,
``-params key=value``, ``--tensorboard-log``, ``-v``).

Wired into the console script by :func:`add_parser`; errors become
:class:`~auvbench.experiments.cli.common.CliError` (one line, exit status 2).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from auvbench.agents.config import Algo, VecLayout
from auvbench.experiments.cli.common import CliError, add_dataclass_options


@dataclass(frozen=True)
class TrainArgs:
    """The options of ``auvbench train``, from which :func:`add_parser` generates the parser
    (:func:`~auvbench.experiments.cli.common.add_dataclass_options`): each field's annotation
    is the kind of option (the choices of ``--algo`` and ``--vec`` are
    :data:`~auvbench.agents.config.Algo` and :data:`~auvbench.agents.config.VecLayout`), its
    default the option's, its docstring the ``--help`` line (so written as argparse's own,
    lower case), its ``metadata`` the flags where they are not ``--<name>``."""

    task: str
    """task name: GNRON, UTrap, Clutter (the paper tasks) or Random, a suite family's level
    (e.g. UTrapFamily-hard) or mixed task (GNRONFamily-mixed, AllFamilies-mixed)"""
    algo: Algo = "ppo"
    """learning algorithm"""
    seed: int = field(default=0, metadata={"minimum": 0})
    """run seed"""
    n_timesteps: int | None = field(
        default=None, metadata={"flags": ("--n-timesteps", "--timesteps"), "minimum": 1}
    )
    """total training steps, summed over envs (default: from YAML; --timesteps is an alias)"""
    params: tuple[str, ...] = field(
        default=(), metadata={"flags": ("-params", "--params"), "metavar": "KEY=VALUE"}
    )
    """hyperparameter overrides, YAML literals (e.g. -params learning_rate=1e-3
    'net_arch={pi: [64, 64], qf: [64, 64]}'); each key is checked against the algorithm's
    settings"""
    tensorboard_log: str | None = field(default=None, metadata={"metavar": "DIR"})
    """TensorBoard folder (default <run folder>/tb)"""
    quick: bool = False
    """a small budget (smoke runs, tests)"""
    out: str = "runs"
    """parent folder of the run folder"""
    vec: VecLayout | None = None
    """native: one batched AUVSB3VecEnv (the default of a new run; the same training episodes
    as dummy, faster); dummy: all envs in this process; subproc: one process per env (a resume
    keeps the run's own unless given)"""
    verbose: int = field(default=0, metadata={"flags": ("-v", "--verbose"), "count": True})
    """SB3's output too (-v: rollout tables and evaluations, -vv: more)"""
    progress: bool | None = None
    """SB3's progress bar (default: on when stderr is a terminal)"""
    resume: bool = False
    """continue the run from its latest checkpoint"""
    hyperparams: str | None = None
    """a hyperparameter YAML file to use instead"""


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``train`` subcommand (the options of :class:`TrainArgs`) to an ``argparse``
    subparsers object.

    :param subparsers: what ``ArgumentParser.add_subparsers()`` returned.
    :return: the ``train`` parser.
    """
    p = subparsers.add_parser(
        "train",
        help="train an agent (PPO, SAC, TD3, RecurrentPPO) on the randomised form of a task",
        description=(
            "Train one agent (stable-baselines3 PPO, SAC or TD3, sb3-contrib RecurrentPPO; "
            "MultiInputPolicy, CPU, one torch thread) on the randomised form of a task; "
            "hyperparameters come from the packaged YAML file of the algorithm "
            "(hyperparams.yaml for PPO, hyperparams_<algo>.yaml for the others; or "
            "--hyperparams), then -params overrides, including the goal-tolerance curriculum of "
            "the training episodes (evaluation always uses the task's tolerance). The run "
            "folder <out>/<task>__<algo>__<seed>/ holds run.json (config, command, git commit), "
            "TensorBoard logs, checkpoints (with the curriculum state, so --resume continues at "
            "the tolerance reached), the learning curve (evaluation seeds), the validation curve "
            "(validation seeds), and the exported agent in the safe "
            "format (agent/: the best validated checkpoint with select: best). The console "
            "shows a progress bar (on a terminal) and one line per evaluation; -v adds SB3's "
            "tables."
        ),
    )
    add_dataclass_options(p, TrainArgs)
    p.set_defaults(func=run)
    return p


def parse_params(pairs: list[str], algo: str) -> dict[str, Any]:
    """``-params KEY=VALUE ...`` as overrides: each value a YAML literal (``yaml.safe_load``,
    never ``eval``; a number written ``1e-3`` is a number), each key and value checked against
    the settings of ``algo``.

    :raises CliError: no ``=``, a value that is not YAML, or a key or value the settings
        refuse (the message names the key).
    """
    import yaml

    from auvbench.agents.config import ConfigError, check_field, config_class

    cls, out = config_class(algo), {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        if not sep or not key:
            raise CliError(f"-params {pair!r}: expected KEY=VALUE")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise CliError(f"-params {key}: not a YAML literal ({exc})") from None
        if isinstance(value, str):  # YAML 1.1 reads 1e-3 (no dot) as a string
            try:
                value = float(value)
            except ValueError:
                pass
        try:
            check_field(key, value, "-params", cls)
        except ConfigError as exc:
            raise CliError(str(exc)) from None
        out[key] = value
    return out


def run(args: argparse.Namespace) -> None:
    """Handler of ``auvbench train`` (one line per evaluation, why it ended, and the run folder
    with the throughput)."""
    from auvbench.agents.config import ConfigError
    from auvbench.agents.curves import NEAR_RADIUS
    from auvbench.agents.training import train
    from auvbench.envs.tasks import make_task
    from auvbench.experiments.runs import check_output_dir

    try:
        make_task(args.task)
    except KeyError as exc:
        raise CliError(str(exc.args[0])) from None
    if args.hyperparams is not None and not Path(args.hyperparams).is_file():
        raise CliError(f"--hyperparams {args.hyperparams}: no such file")
    params = parse_params(args.params, args.algo)
    if params and args.resume:
        raise CliError("-params: a resumed run keeps its recorded settings")
    check_output_dir(args.out, "--out")  # before the envs are built
    try:
        result = train(
            args.task,
            args.seed,
            timesteps=args.n_timesteps,
            quick=args.quick,
            out=args.out,
            vec=args.vec,  # None: DEFAULT_VEC for a new run, the run's own for a resume
            resume=args.resume,
            hyperparams=args.hyperparams,
            algo=args.algo,
            params=params,
            tensorboard_log=args.tensorboard_log,
            verbose=args.verbose,
            progress_bar=args.progress,
            log=lambda line: print(line, flush=True),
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
