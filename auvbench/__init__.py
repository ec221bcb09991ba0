"""auvbench: 3D AUV path planning in a time-varying current, after the MPF-VS paper.

``import auvbench`` registers the Gymnasium ids ``auvbench/GNRON-v0``, ``auvbench/UTrap-v0``,
``auvbench/Clutter-v0`` and ``auvbench/Random-v0``.
"""

from auvbench.envs import register_envs

__version__ = "0.1.0"

register_envs()

__all__ = ["__version__", "register_envs"]
