"""``train``: one agent (PPO, SAC, TD3 or RecurrentPPO) trained on the randomised form of a task,
seeded, logged, checkpointed, resumable, and exported in the safe format.

The run folder (``<out>/<task>__<algo>__<seed>/``) is described in
:mod:`auvbench.agents.run_folder`; how a run goes (seeds, curriculum, resume) in
:mod:`auvbench.agents.trainer`. This module, like the package's ``__init__``, imports neither
torch nor stable-baselines3: they load when :func:`train` is first called.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from auvbench.agents.config import AgentConfig
from auvbench.agents.run_folder import TrainResult
from auvbench.envs.tasks import TRAIN_SEED_LIMIT, Task


def train(
    task: str | Task,
    seed: int = 0,
    *,
    config: AgentConfig | None = None,
    timesteps: int | None = None,
    quick: bool = False,
    out: str | Path = "runs",
    vec: str | None = None,
    resume: bool = False,
    hyperparams: str | Path | None = None,
    command: Sequence[str] | None = None,
    progress_bar: bool | None = None,
    verbose: int = 1,
    algo: str = "ppo",
    params: dict[str, Any] | None = None,
    tensorboard_log: str | Path | None = None,
    log: Callable[[str], None] | None = None,
) -> TrainResult:
    """Train one agent of ``algo`` on the randomised form of ``task`` and export it in the safe
    format. Every algorithm trains on the same episodes, with the same budget fields and the
    same evaluations (:class:`~auvbench.agents.trainer.Trainer`).

    :param task: a registered task name (``"UTrap"``, ``"auvbench/UTrap-v0"``) or a :class:`Task`.
    :param seed: run seed, ``0 <= seed < TRAIN_SEED_LIMIT``.
    :param config: the settings, a config of ``algo`` (default:
        :func:`~auvbench.agents.config.load_config` of the task, ``algo``, ``quick``, ``params``
        and ``timesteps``).
    :param timesteps: total training steps (overrides the config's ``total_timesteps``; with
        ``resume``, a larger value extends a finished run).
    :param quick: use the ``quick`` budget of the hyperparameter file.
    :param out: parent folder of the run folder ``<out>/<task>__<algo>__<seed>``.
    :param vec: ``"native"`` (one batched env, see
        :func:`~auvbench.agents.venvs.make_train_venv`; the default of a new run,
        :data:`~auvbench.agents.config.DEFAULT_VEC`), ``"dummy"`` (all envs in this process) or
        ``"subproc"`` (a process per env), all on the same episodes; a resume defaults to the
        run's own.
    :param resume: continue the run in its folder from its latest checkpoint (the safe
        ``checkpoints/<N>/`` format; nothing is unpickled), with its saved config (``timesteps``
        may raise the total; the run's recorded ``vec`` unless one is given).
    :param hyperparams: a hyperparameter YAML file instead of the packaged one of ``algo``.
    :param command: the command line to record (default ``sys.argv``).
    :param progress_bar: SB3's progress bar (default: only when stderr is a terminal).
    :param verbose: SB3 verbosity (0 silent, 1 rollout tables and evaluations).
    :param algo: ``"ppo"``, ``"sac"``, ``"td3"`` or ``"recurrentppo"``
        (:data:`~auvbench.agents.config.ALGOS`).
    :param params: hyperparameter overrides (field -> literal value), applied after the YAML
        layers, validated like them (a new run only).
    :param tensorboard_log: TensorBoard folder (default ``<run>/tb``).
    :param log: called with one line per evaluation and a last line saying why training ended
        (``print`` on the command line), or ``None``.
    :raises ConfigError: invalid settings; ``FileExistsError``: the run folder is taken (use
        ``resume``); ``FileNotFoundError``: nothing to resume; ``ValueError``: a bad seed or
        nothing left to train; :class:`~auvbench.agents.safe_io.SafeFormatError` (a
        ``ValueError``): the checkpoint to resume from is refused (modified, damaged, out of
        range, of another run, or only SB3 pickles), naming the file and the field.
    """
    # The learning stack (torch, SB3) loads here, on the first call, not on `import
    # auvbench.agents` (which the CLI's error handling and scripted-planner evaluation do).
    from auvbench.agents.trainer import Trainer

    if not (isinstance(seed, int) and 0 <= seed < TRAIN_SEED_LIMIT):
        raise ValueError(f"seed must be an integer in [0, {TRAIN_SEED_LIMIT}), got {seed!r}")
    command = list(sys.argv if command is None else command)
    session = {
        "verbose": verbose, "progress_bar": progress_bar, "tensorboard_log": tensorboard_log,
        "log": log,
    }  # fmt: skip
    if vec is not None:
        session["vec"] = vec
    if resume:
        trainer = Trainer.resume(
            task, seed, out=out, command=command, timesteps=timesteps, algo=algo, **session
        )
    else:
        trainer = Trainer.new(
            task, seed, out=out, command=command, config=config, timesteps=timesteps,
            quick=quick, hyperparams=hyperparams, algo=algo, params=params, **session,
        )  # fmt: skip
    return trainer.run()
