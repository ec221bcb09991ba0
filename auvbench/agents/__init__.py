"""auvbench.agents: PPO agents (stable-baselines3): settings, training, safe formats, planner.

Train with :func:`train` (or ``auvbench train``), load with :class:`PPOPlanner`::

    from auvbench.agents import PPOPlanner, train

    result = train("UTrap", seed=3, timesteps=300_000)
    planner = PPOPlanner(result.agent_dir)  # the safe format: nothing is unpickled

torch and stable-baselines3 are imported only when a function needs them.
"""

from auvbench.agents.checkpoint import latest_checkpoint
from auvbench.agents.config import ConfigError, Curriculum, PPOConfig, Schedule, load_config
from auvbench.agents.planner import PPOPlanner
from auvbench.agents.safe_io import (
    ObsNormalizer,
    SafeFormatError,
    UntrustedPickleError,
    load_safe,
    save_safe,
)
from auvbench.agents.train import (
    EvalSeeds,
    TrainResult,
    TrainSeeds,
    export_agent,
    read_curve,
    train,
    train_committed_agents,
)

__all__ = [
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
    "export_agent",
    "latest_checkpoint",
    "load_config",
    "load_safe",
    "read_curve",
    "save_safe",
    "train",
    "train_committed_agents",
]
