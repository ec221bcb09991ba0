"""auvbench: 3D AUV path planning in a time-varying current, after the MPF-VS paper.

``import auvbench`` registers the Gymnasium ids ``auvbench/GNRON-v0``, ``auvbench/UTrap-v0``,
``auvbench/Clutter-v0`` and ``auvbench/Random-v0``.
"""

import importlib.metadata
from typing import Any

from auvbench.envs import register_envs

try:  # one source of the version: the installed distribution's metadata (pyproject.toml)
    __version__ = importlib.metadata.version("auvbench")
except importlib.metadata.PackageNotFoundError:  # pragma: no cover - run from a bare checkout
    __version__ = "0+unknown"

register_envs()


def make_planner(name: str, **params: Any) -> Any:
    """Build a registered planner (see :mod:`auvbench.experiments.registry`)."""
    from auvbench.experiments.registry import make_planner as _make

    return _make(name, **params)


def evaluate(planner: Any, task_id: str, seeds: Any, **env_overrides: Any) -> list[dict]:
    """Evaluate a planner on a task (see :func:`auvbench.experiments.evaluate.evaluate`)."""
    from auvbench.experiments.evaluate import evaluate as _evaluate

    return _evaluate(planner, task_id, seeds, **env_overrides)


__all__ = ["__version__", "evaluate", "make_planner", "register_envs"]
