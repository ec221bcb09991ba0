"""``train``: one PPO agent trained on the randomised form of a task, seeded, logged,
checkpointed, resumable, and exported in the safe format.

The run folder (``<out>/<task>__ppo__<seed>/``) is described in
:mod:`auvbench.agents.run_folder`; how a run goes (seeds, curriculum, resume) in
:mod:`auvbench.agents.trainer`. This module, like the package's ``__init__``, imports neither
torch nor stable-baselines3: they load when :func:`train` is first called.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from auvbench.agents.config import PPOConfig
from auvbench.agents.run_folder import TrainResult
from auvbench.envs.tasks import TRAIN_SEED_LIMIT, Task


def train(
    task: str | Task,
    seed: int = 0,
    *,
    config: PPOConfig | None = None,
    timesteps: int | None = None,
    quick: bool = False,
    out: str | Path = "runs",
    vec: str = "dummy",
    resume: bool = False,
    hyperparams: str | Path | None = None,
    command: Sequence[str] | None = None,
    progress_bar: bool | None = None,
    verbose: int = 1,
) -> TrainResult:
    """Train one PPO agent on the randomised form of ``task`` and export it in the safe format.

    :param task: a registered task name (``"UTrap"``, ``"auvbench/UTrap-v0"``) or a :class:`Task`.
    :param seed: run seed, ``0 <= seed < TRAIN_SEED_LIMIT``.
    :param config: the settings (default: :func:`~auvbench.agents.config.load_config` of the
        task, ``quick`` and ``timesteps``).
    :param timesteps: total training steps (overrides the config's ``total_timesteps``; with
        ``resume``, a larger value extends a finished run).
    :param quick: use the ``quick`` budget of the hyperparameter file.
    :param out: parent folder of the run folder ``<out>/<task>__ppo__<seed>``.
    :param vec: ``"dummy"`` (all envs in this process), ``"subproc"`` (a process per env) or
        ``"native"`` (one batched env, see :func:`~auvbench.agents.venvs.make_train_venv`).
    :param resume: continue the run in its folder from its latest checkpoint (the safe
        ``checkpoints/<N>/`` format; nothing is unpickled), with its saved config (``timesteps``
        may raise the total).
    :param hyperparams: a hyperparameter YAML file instead of the packaged one.
    :param command: the command line to record (default ``sys.argv``).
    :param progress_bar: SB3's progress bar (default: only when stderr is a terminal).
    :param verbose: SB3 verbosity (0 silent, 1 rollout tables and evaluations).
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
    session = {"vec": vec, "verbose": verbose, "progress_bar": progress_bar}
    if resume:
        trainer = Trainer.resume(
            task, seed, out=out, command=command, timesteps=timesteps, **session
        )
    else:
        trainer = Trainer.new(
            task, seed, out=out, command=command, config=config, timesteps=timesteps,
            quick=quick, hyperparams=hyperparams, **session,
        )  # fmt: skip
    return trainer.run()
