"""auvbench.agents: learning agents (stable-baselines3 PPO, SAC, TD3; sb3-contrib RecurrentPPO):
settings, training, safe formats, planner.

Train with :func:`train` (or ``auvbench train --algo NAME``), load with :class:`AgentPlanner`
(also named ``PPOPlanner``)::

    from auvbench.agents import AgentPlanner, train

    result = train("UTrap", seed=3, timesteps=300_000, algo="sac")
    planner = AgentPlanner(result.agent_dir)  # the safe format: nothing is unpickled

The modules, by concern: ``config`` (settings, ``hyperparams*.yaml``), ``algos`` (what differs
between the algorithms), ``training`` (:func:`train`)
and ``trainer`` (a run's stages), ``run_folder`` (the run folder and its record), ``seeding``
(training and evaluation seeds), ``venvs`` (the envs of a run), ``callbacks`` (SB3 callbacks),
``curves`` (evaluation logs), ``curriculum``, ``checkpoint`` (safe resume points), ``export``
(the committed agents), ``safe_io`` (the safe agent format), ``planner``, ``sb3_vec_env``.

torch and stable-baselines3 are imported only when a function needs them: this package imports
neither (``trainer``, ``venvs``, ``callbacks`` and ``sb3_vec_env`` do, and load on the first
:func:`train`).
"""

from auvbench.agents.checkpoint import latest_checkpoint
from auvbench.agents.config import ConfigError, Curriculum, PPOConfig, Schedule, load_config
from auvbench.agents.curves import read_curve
from auvbench.agents.export import export_agent, train_committed_agents
from auvbench.agents.planner import AgentPlanner, PPOPlanner, as_policy
from auvbench.agents.run_folder import TrainResult
from auvbench.agents.safe_io import (
    ObsNormalizer,
    SafeFormatError,
    UntrustedPickleError,
    load_safe,
    save_safe,
)
from auvbench.agents.seeding import EvalSeeds, TrainSeeds
from auvbench.agents.training import train

__all__ = [
    "AgentPlanner",
    "ConfigError",
    "Curriculum",
    "EvalSeeds",
    "ObsNormalizer",
    "PPOConfig",
    "PPOPlanner",
    "SafeFormatError",
    "Schedule",
    "TrainResult",
    "TrainSeeds",
    "UntrustedPickleError",
    "as_policy",
    "export_agent",
    "latest_checkpoint",
    "load_config",
    "load_safe",
    "read_curve",
    "save_safe",
    "train",
    "train_committed_agents",
]
