"""The suite agents: where their exported folders live, by family, algorithm and seed."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from auvbench.agents.export import export_finished_runs
from auvbench.agents.safe_io import MANIFEST_FILE
from auvbench.envs.splits import ALL_FAMILIES, MIXED_TASKS
from auvbench.experiments.suites.spec import (
    ALGORITHMS_SUBDIR,
    GENERALIST_DIR,
    SUITE_MODELS,
    SuiteError,
)

#: The comparison's one budget (environment steps), named in its row labels (``sac-200k``): the
#: family PPO agents (row ``ppo``) trained up to 1,000,000 steps, so PPO is trained again at
#: the comparison's budget (row ``ppo-200k``) beside the other algorithms.
ALGORITHM_BUDGET = 200_000


def suite_agents(models: Path, family: str) -> dict[str, dict[int, Path]]:
    """The suite agents that act in ``family``'s cells, by row label and training seed."""

    out: dict[str, dict[int, Path]] = {}
    for label, sub in (("ppo", family), ("ppo-generalist", GENERALIST_DIR)):
        found = _seed_folders(Path(models) / sub)
        if found:
            out[label] = found
    return out


def _seed_folders(folder: Path) -> dict[int, Path]:
    """The exported agents ``folder/seed<k>/`` (with a manifest), by training seed."""
    return {
        int(d.name[4:]): d
        for d in (sorted(folder.glob("seed*")) if folder.is_dir() else [])
        if (d / MANIFEST_FILE).is_file() and d.name[4:].isdigit()
    }


def algorithm_label(algo: str) -> str:
    """The row label of an algorithm's suite agents at :data:`ALGORITHM_BUDGET` (``sac-200k``)."""
    return f"{algo}-{ALGORITHM_BUDGET // 1000}k"


def suite_algorithm_agents(models: Path, family: str) -> dict[str, dict[int, Path]]:
    """The algorithm comparison's agents of ``family`` (``<models>/<family>/algorithms/<algo>/
    seed<k>/``), by row label (:func:`algorithm_label`) and training seed."""
    out: dict[str, dict[int, Path]] = {}
    root = Path(models) / family / ALGORITHMS_SUBDIR
    for folder in sorted(root.iterdir()) if root.is_dir() else []:
        found = _seed_folders(folder)
        if found:
            out[algorithm_label(folder.name)] = found
    return out


def export_suite_algorithm_agents(
    runs_dir: str | Path, specs: Sequence[dict[str, Any]], models: str | Path = SUITE_MODELS
) -> list[Path]:
    """Export each finished run of the suite algorithm sweep (``sweep.read_sweep`` of
    ``sweeps/suites-algorithms.yaml``, trained in ``runs_dir``) to
    ``<models>/<family>/algorithms/<algo>/seed<k>/``; unfinished runs are skipped.

    :raises SuiteError: a run not of a family's mixed task, or of another budget than
        :data:`ALGORITHM_BUDGET` (its row label would misname it).
    """
    for s in specs:
        family = suite_agent_dir(s["task"])
        if family == GENERALIST_DIR or s.get("timesteps") != ALGORITHM_BUDGET:
            raise SuiteError(
                f"timesteps/task: the suite algorithm agents train {ALGORITHM_BUDGET} steps on a "
                f"family's mixed task; got {s.get('timesteps')} steps on {s['task']!r}"
            )
    return export_finished_runs(
        runs_dir,
        specs,
        lambda s: (
            Path(models)
            / suite_agent_dir(s["task"])
            / ALGORITHMS_SUBDIR
            / s["algo"]
            / f"seed{s['seed']}"
        ),
    )


#: Files of the suite algorithm comparison's learning side under ``results/``; its figures are
#: ``figures/sample_efficiency_<family>-suite.png``.
def suite_agent_dir(task: str) -> str:
    """The folder under :data:`SUITE_MODELS` of the agents trained on a mixed task: the family
    of ``<Family>Family-mixed``, :data:`GENERALIST_DIR` for ``AllFamilies-mixed``.

    :raises SuiteError: not a suite agent's training task.
    """
    short = task.removeprefix("auvbench/").removesuffix("-v0")
    if short not in MIXED_TASKS:
        raise SuiteError(
            f"task: {task!r} is not a suite agent's task; known: {sorted(MIXED_TASKS)}"
        )
    return GENERALIST_DIR if short == ALL_FAMILIES else short.removesuffix("Family-mixed")


def export_suite_agents(
    runs_dir: str | Path, specs: Sequence[dict[str, Any]], models: str | Path = SUITE_MODELS
) -> list[Path]:
    """Export each finished run of the suite agents' sweep (``sweep.read_sweep`` of
    ``sweeps/suites.yaml``, trained in ``runs_dir``) to ``<models>/<family>/seed<k>/`` or
    ``<models>/all/seed<k>/`` (:func:`~auvbench.agents.export.export_agent`); unfinished runs
    are skipped. Returns the folders written."""
    return export_finished_runs(
        runs_dir, specs, lambda s: Path(models) / suite_agent_dir(s["task"]) / f"seed{s['seed']}"
    )
