"""World model (current, obstacles, sonar, kinematics), tasks and the Gymnasium environments."""

from auvbench.envs.auv_env import AUVEnv
from auvbench.envs.current import DoubleGyre, MeanderingJet, NoCurrent, UniformCurrent
from auvbench.envs.current_regimes import REGIMES
from auvbench.envs.kinematics import Vehicle
from auvbench.envs.obstacles import Cuboid, Sphere, UShape
from auvbench.envs.scenes import (
    env_task,
    task_from_dict,
    task_from_yaml,
    task_to_dict,
    task_to_yaml,
)
from auvbench.envs.sonar import Sonar
from auvbench.envs.splits import (
    FAMILY_TASKS,
    MIXED_TASKS,
    FamilyTask,
    MixedFamilyTask,
    family_task,
    scene_hash,
    split_seeds,
)
from auvbench.envs.tasks import (
    EVAL_SEEDS,
    TASKS,
    TRAIN_SEED_LIMIT,
    TRAIN_SEEDS,
    VALIDATION_SEEDS,
    RandomTask,
    RewardWeights,
    Scene,
    Task,
    make_task,
)
from auvbench.envs.vector_env import AUVVectorEnv
from auvbench.jit import get_backend, set_backend, use_backend

__all__ = [
    "AUVEnv",
    "AUVVectorEnv",
    "Cuboid",
    "DoubleGyre",
    "FAMILY_TASKS",
    "MIXED_TASKS",
    "MixedFamilyTask",
    "FamilyTask",
    "EVAL_SEEDS",
    "MeanderingJet",
    "NoCurrent",
    "REGIMES",
    "RandomTask",
    "RewardWeights",
    "Scene",
    "Sonar",
    "Sphere",
    "TASKS",
    "TRAIN_SEEDS",
    "TRAIN_SEED_LIMIT",
    "VALIDATION_SEEDS",
    "Task",
    "UShape",
    "UniformCurrent",
    "Vehicle",
    "family_task",
    "env_task",
    "get_backend",
    "make_task",
    "register_envs",
    "scene_hash",
    "set_backend",
    "split_seeds",
    "task_from_dict",
    "task_from_yaml",
    "task_to_dict",
    "task_to_yaml",
    "use_backend",
]


def register_envs() -> None:
    """Register every task, the family tasks included, as ``auvbench/<name>-v0`` (idempotent),
    with the natively batched :class:`~auvbench.envs.vector_env.AUVVectorEnv` as its
    ``vector_entry_point``."""
    import gymnasium as gym

    for name in (*TASKS, *FAMILY_TASKS, *MIXED_TASKS):
        env_id = f"auvbench/{name}-v0"
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point="auvbench.envs.auv_env:AUVEnv",
            vector_entry_point="auvbench.envs.vector_env:AUVVectorEnv",
            kwargs={"task": name},
        )
