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
        if theirs is None or mine == "top":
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
        ("auvbench.agents.training", "from ..experiments import runs", True),
        ("auvbench.agents.training", "from auvbench import experiments", True),
        ("auvbench.baselines.base", "from auvbench.envs.rollout import Truth", False),
        ("auvbench.experiments.jobs", "from auvbench.agents import train", False),
        ("auvbench.agents.training", "from .config import load_config", False),
        ("auvbench.agents.training", "import numpy as np\nimport stable_baselines3", False),
    ],
)  # fmt: skip
def test_the_rule_catches_what_it_should(module: str, source: str, broken: bool) -> None:
    assert bool(violations(source, module)) is broken


# --------------------------------------------------------------------------- import-time cycles


def _module_level_imports(tree: ast.Module, module: str) -> list[str]:
    """The imports that run when ``module`` is imported: its top-level statements, also inside a
    top-level ``try``/``if`` (except ``if TYPE_CHECKING:``), not those inside functions."""
    found: list[str] = []

    def visit(body: list[ast.stmt]) -> None:
        for node in body:
            if isinstance(node, ast.ImportFrom):  # "from a import b": the module a.b, or a
                base = imports(ast.unparse(node), module)[0]
                found.extend(f"{base}.{a.name}" for a in node.names)
            elif isinstance(node, ast.Import):
                found.extend(imports(ast.unparse(node), module))
            elif isinstance(node, ast.If):
                if "TYPE_CHECKING" not in ast.unparse(node.test):
                    visit(node.body)
                visit(node.orelse)
            elif isinstance(node, ast.Try):
                for part in (node.body, node.orelse, node.finalbody):
                    visit(part)
                for handler in node.handlers:
                    visit(handler.body)

    visit(tree.body)
    return found


def import_graph(sources: dict[str, str]) -> dict[str, set[str]]:
    """Module -> the package modules it imports at import time (``from a import b`` counts as
    ``a.b`` when that is a module, else as ``a``)."""
    graph: dict[str, set[str]] = {}
    for module, source in sources.items():
        edges = set()
        for name in _module_level_imports(ast.parse(source), module):
            target = name
            while target and target not in sources:
                target = target.rpartition(".")[0]
            if target and target != module:
                edges.add(target)
        graph[module] = edges
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The import-time cycles of ``graph``: one list of modules per strongly connected component
    of two or more modules (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out: list[list[str]] = []

    def strong(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            strong(v)
    return out


def test_no_module_level_import_cycle() -> None:
    sources = {module: path.read_text() for module, path in modules()}
    assert cycles(import_graph(sources)) == []


def test_the_cycle_check_finds_a_planted_cycle() -> None:
    sources = {module: path.read_text() for module, path in modules()}
    planted = dict(sources)
    # the circle this test was written for: the episode loop's Truth imported by the single env
    # while the episode loop imports the env
    planted["auvbench.envs.auv_env"] += "\nfrom auvbench.envs.rollout import rollout\n"
    found = cycles(import_graph(planted))
    assert any({"auvbench.envs.auv_env", "auvbench.envs.rollout"} <= set(c) for c in found)
    # a function-local import or one under TYPE_CHECKING does not run at import time
    lazy = dict(sources)
    lazy["auvbench.envs.auv_env"] += (
        "\ndef f():\n    from auvbench.envs.rollout import rollout\n"
        "\nif TYPE_CHECKING:\n    from auvbench.envs.rollout import rollout\n"
    )
    assert cycles(import_graph(lazy)) == []
