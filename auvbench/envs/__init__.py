"""World model (current, obstacles, sonar, kinematics), tasks and the Gymnasium environments."""

from auvbench.envs.auv_env import AUVEnv
from auvbench.envs.current import MeanderingJet, NoCurrent, UniformCurrent
from auvbench.envs.kinematics import Vehicle
from auvbench.envs.obstacles import Cuboid, Sphere, UShape
from auvbench.envs.sonar import Sonar
from auvbench.envs.tasks import (
    EVAL_SEEDS,
    TASKS,
    TRAIN_SEED_LIMIT,
    TRAIN_SEEDS,
    RandomTask,
    RewardWeights,
    Scene,
    Task,
    make_task,
)

__all__ = [
    "AUVEnv",
    "Cuboid",
    "EVAL_SEEDS",
    "MeanderingJet",
    "NoCurrent",
    "RandomTask",
    "RewardWeights",
    "Scene",
    "Sonar",
    "Sphere",
    "TASKS",
    "TRAIN_SEEDS",
    "TRAIN_SEED_LIMIT",
    "Task",
    "UShape",
    "UniformCurrent",
    "Vehicle",
    "make_task",
    "register_envs",
]


def register_envs() -> None:
    """Register every task as ``auvbench/<name>-v0`` (idempotent)."""
    import gymnasium as gym

    for name in TASKS:
        env_id = f"auvbench/{name}-v0"
        if env_id in gym.registry:
            continue
        gym.register(id=env_id, entry_point="auvbench.envs.auv_env:AUVEnv", kwargs={"task": name})
