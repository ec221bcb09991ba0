"""The import rule that keeps the architecture: envs <- baselines, agents <- experiments.

``envs`` (the world model and the one rollout) imports no other part of the package;
``baselines`` and ``agents`` import ``envs`` and not each other; ``experiments`` (registry,
evaluation, CLI) may import all three; the package's top level may import anything. Modules at
the top of the package other than ``__init__``/``__main__`` (shared bookkeeping) import none of
the four. ``envs`` and ``baselines`` never import stable-baselines3 (so the world model and the
scripted planners run without the learning stack). Every import counts, also one inside a
function.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "auvbench"
PARTS = ("envs", "baselines", "agents", "experiments")
#: The parts each part may import (besides itself).
ALLOWED = {
    "envs": set(),
    "baselines": {"envs"},
    "agents": {"envs"},
    "experiments": {"envs", "baselines", "agents"},
}
#: Third-party packages a part must not import.
FORBIDDEN_LIBS = {"envs": {"stable_baselines3", "sb3_contrib"},
                  "baselines": {"stable_baselines3", "sb3_contrib"}}  # fmt: skip


def part_of(module: str) -> str | None:
    """``envs``/``baselines``/``agents``/``experiments``, ``base`` for another top-level module,
    ``top`` for the package itself, ``None`` outside the package."""
    names = module.split(".")
    if names[0] != "auvbench":
        return None
    if len(names) == 1 or names[1] in ("__init__", "__main__"):
        return "top"
    return names[1] if names[1] in PARTS else "base"


def imports(source: str, module: str) -> list[str]:
    """Every module that ``source`` (of ``module``) imports, relative imports resolved."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")[: -node.level]
                name = ".".join([*base, node.module] if node.module else base)
            else:
                name = node.module or ""
            out.append(name)
            out += [f"{name}.{a.name}" for a in node.names]  # "from auvbench import envs"
    return out


def violations(source: str, module: str) -> list[str]:
    """The imports of ``module`` that break the rule, as ``"module -> imported"``."""
    mine = part_of(module)
    bad = []
    for name in imports(source, module):
        theirs = part_of(name)
        lib = name.split(".")[0]
        if mine in FORBIDDEN_LIBS and lib in FORBIDDEN_LIBS[mine]:
            bad.append(f"{module} -> {name}")
        if theirs is None or theirs == "top" and name == "auvbench" or mine == "top":
            continue
        if mine == "base":
            ok = theirs == "base"
        else:
            ok = theirs in (mine, "base") or theirs in ALLOWED[mine]
        if not ok:
            bad.append(f"{module} -> {name}")
    return bad


def modules() -> list[tuple[str, Path]]:
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out.append((".".join(parts), path))
    return out


def test_every_module_follows_the_import_rule() -> None:
    bad = [v for module, path in modules() for v in violations(path.read_text(), module)]
    assert bad == []


@pytest.mark.parametrize(
    ("module", "source", "broken"),
    [
        ("auvbench.envs.physics", "from auvbench.baselines import base", True),
        ("auvbench.envs.physics", "def f():\n    import auvbench.experiments.jobs", True),
        ("auvbench.envs.physics", "from stable_baselines3 import PPO", True),
        ("auvbench.baselines.base", "from auvbench.agents.planner import PPOPlanner", True),
        ("auvbench.agents.planner", "from auvbench.baselines.base import Planner", True),
        ("auvbench.agents.train", "from ..experiments import runs", True),
        ("auvbench.agents.train", "from auvbench import experiments", True),
        ("auvbench.baselines.base", "from auvbench.envs.rollout import Truth", False),
        ("auvbench.experiments.jobs", "from auvbench.agents import train", False),
        ("auvbench.agents.train", "from .config import load_config", False),
        ("auvbench.agents.train", "import numpy as np\nimport stable_baselines3", False),
    ],
)  # fmt: skip
def test_the_rule_catches_what_it_should(module: str, source: str, broken: bool) -> None:
    assert bool(violations(source, module)) is broken
