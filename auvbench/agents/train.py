"""The old import path of the training entry point, kept until ``auvbench.experiments.cli``
imports from :mod:`auvbench.agents` (``cli/train.py`` and ``cli/reproduce.py`` still do
``from auvbench.agents.train import ...``); new code imports from the package or from the
modules named here, never from this one.

The code that was here is split by concern: :mod:`~auvbench.agents.training` (:func:`train`),
:mod:`~auvbench.agents.trainer` (the run's stages), :mod:`~auvbench.agents.run_folder` (the
folder, its record, :class:`TrainResult`), :mod:`~auvbench.agents.seeding`,
:mod:`~auvbench.agents.venvs`, :mod:`~auvbench.agents.callbacks`,
:mod:`~auvbench.agents.curves` and :mod:`~auvbench.agents.export`.

The module's name is also the name of the function :func:`auvbench.agents.train`: the package
imports this module before it binds the name to the function, so ``auvbench.agents.train`` is
the function whichever is imported first.
"""

from auvbench.agents.curves import NEAR_RADIUS, read_curve
from auvbench.agents.export import export_agent, train_committed_agents
from auvbench.agents.run_folder import TrainResult
from auvbench.agents.training import train

__all__ = [
    "NEAR_RADIUS",
    "TrainResult",
    "export_agent",
    "read_curve",
    "train",
    "train_committed_agents",
]
