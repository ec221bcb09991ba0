"""A suite's evaluation jobs: one run folder per method x cell, on the certified scenes."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from auvbench.agents.safe_io import MANIFEST_FILE, sha256_file
from auvbench.envs.families import OOD_LEVEL
from auvbench.envs.splits import (
    scene_hash,
)
from auvbench.experiments.evaluate import evaluate
from auvbench.experiments.jobs import eval_jobs, job_spec
from auvbench.experiments.suites.agents import suite_agents, suite_algorithm_agents
from auvbench.experiments.suites.blind import BLIND_DETOURS, detour_for, read_detours
from auvbench.experiments.suites.certification import (
    SCENES_KEY,
    CellScenes,
    cell_scenes,
    certified_cells,
    scene_of,
    train_digest,
)
from auvbench.experiments.suites.spec import (
    BLANKED_SUFFIX,
    CENTRE_REGIME,
    CERTIFIED_DIR,
    SUITE_MODELS,
    Suite,
    SuiteCell,
    SuiteError,
    SuiteMethod,
)
from auvbench.runner import Job


def play_cell(
    spec: dict[str, Any],
    planner: Any,
    paths: dict[int, Any] | None,
    records: dict[int, dict[str, Any]],
) -> list[dict[str, Any]]:
    """The evaluator of a suite job (:data:`~auvbench.experiments.jobs.Evaluator`): the scenes
    of ``spec["episodes"]`` (scene seeds of the spec's split) in the cell of ``spec["env"]``,
    each episode seeded with its scene seed."""
    env = dict(spec["env"])
    split = env.pop("split")
    pinned = env.pop(SCENES_KEY, None)
    cell = SuiteCell(**env)
    seeds = [int(s) for s in spec["episodes"]]
    scenes = [scene_of(*cell.scene_set, split, s) for s in seeds]
    hashes = {s: scene_hash(sc) for s, sc in zip(seeds, scenes, strict=True)}
    present = CellScenes(seeds, [], scene_hash=hashes).digest()
    if pinned is not None and pinned != present:
        raise SuiteError(
            f"{cell.name} {split}: the scenes hash to {present} here but the job pins {pinned} "
            "(another generator, or a host that draws other scenes); certify again: auvbench "
            "suites certify --recertify"
        )
    return evaluate(
        planner, cell.task(split), seeds, paths=paths, records=records, scenes=scenes,
        num_envs=min(len(seeds), SUITE_NUM_ENVS),
    )  # fmt: skip


#: Vehicles a suite job runs at once: all the scenes of its cell (up to this many), so a job of
#: 50 scenes costs about as many policy calls as one episode (the rows do not depend on it,
#: ``tests/envs/test_rollout.py``; suites report no compute time).
SUITE_NUM_ENVS = 100


def suite_specs(
    suite: Suite,
    root: Path = CERTIFIED_DIR,
    models: Path = SUITE_MODELS,
    detours: Path = BLIND_DETOURS,
) -> list[dict[str, Any]]:
    """The job specs of a suite: every method on every cell's certified test scenes; each suite
    agent likewise, and on the level cells (:func:`is_level_cell`: every family and level, the
    centre regimes) also with its sonar blanked (the perception probe) and on ``train_scenes``
    train scenes of the cell's scene set (the generalisation gap; not at level ``ood``, which
    has no train split). The algorithm comparison's agents (:func:`suite_algorithm_agents`)
    play the test scenes of their family's cells only.

    Cells whose certification is incomplete are left out (one line on stderr names them; the
    tables list them), so a partial certification still gives tables of the certified cells.
    The blind-detour row of a cell plays the route chosen on its train scenes (``detours``,
    :mod:`.blind`; a sensing cell its centre cell's); where the file has none for a cell, that
    row is left out likewise (one line on stderr names the cells).

    :raises SuiteError: a malformed ``detours`` file (names it).
    """
    specs = []
    routes = read_detours(detours) if _has_detour_rows(suite) else {}
    unchosen: list[str] = []
    for cell in certified_cells(suite, root, warn=True):
        played = cell_scenes(suite, cell, root)
        seeds = played.seeds
        if not seeds:
            continue
        env = {**cell.to_dict(), "split": "test", SCENES_KEY: played.digest()}
        for m in suite.methods:
            params = _method_params(m, cell, routes)
            if params is None:
                unchosen.append(cell.name)
                continue
            specs.append(job_spec(cell.name, m.planner, seeds, params=params, env=env,
                                  label=m.label))  # fmt: skip
        probe = is_level_cell(cell)
        agents = suite_agents(models, cell.family)
        train = list(range(suite.train_scenes)) if probe and cell.level != OOD_LEVEL else []
        # the train scenes are not certified, but pinned too: a changed generator redoes them
        train_env = (
            {**env, "split": "train", SCENES_KEY: train_digest(cell, train)}
            if train and agents
            else None
        )
        for label, runs in agents.items():
            for seed, path in runs.items():
                params = {"model": str(path), "manifest_sha256": sha256_file(path / MANIFEST_FILE)}
                variants = [(cell.name, label, env, seeds)]
                if probe:
                    variants.append((cell.name, label + BLANKED_SUFFIX,
                                     {**env, "sensing": "blanked"}, seeds))  # fmt: skip
                if train_env is not None:
                    variants.append((f"{cell.name}-train", label, train_env, train))
                for task, lab, e, eps in variants:
                    specs.append(job_spec(task, "ppo", eps, seed=seed, params=params, env=e,
                                          label=lab))  # fmt: skip
        # the algorithm comparison's agents: the test scenes only (no probe or gap rows)
        for label, runs in suite_algorithm_agents(models, cell.family).items():
            for seed, path in runs.items():
                params = {"model": str(path), "manifest_sha256": sha256_file(path / MANIFEST_FILE)}
                specs.append(job_spec(cell.name, "ppo", seeds, seed=seed, params=params, env=env,
                                      label=label))  # fmt: skip
    _warn_unchosen(detours, unchosen)
    return specs


def _warn_unchosen(detours: Path, cells: Sequence[str]) -> None:
    """One line on stderr naming the ``cells`` whose blind-detour row is left out (no route in
    ``detours``), as :func:`~.certification.certified_cells` names the uncertified ones."""
    if cells:
        names = ", ".join(dict.fromkeys(cells))
        print(
            f"auvbench: {len(set(cells))} suite cells have no blind-detour route in {detours}, "
            f"their blind-detour row left out ({names}); run `auvbench suites blind-detours`",
            file=sys.stderr,
            flush=True,
        )


def _has_detour_rows(suite: Suite) -> bool:
    """Whether a method of ``suite`` is a blind-detour row whose route the file gives."""
    return any(
        m.planner == "blind-detour" and "offset" not in dict(m.params) for m in suite.methods
    )


def _method_params(
    method: SuiteMethod, cell: SuiteCell, routes: dict[str, tuple[float, float]]
) -> dict[str, Any] | None:
    """The planner parameters of ``method`` on ``cell``: its own, and for a blind-detour row
    without a fixed route the cell's chosen ``offset`` and ``angle`` (:func:`detour_for`);
    ``None`` where that cell has no chosen route."""
    params = dict(method.params)
    if method.planner != "blind-detour" or "offset" in params:
        return params
    route = detour_for(cell, routes)
    if route is None:
        return None
    return {**params, "offset": float(route[0]), "angle": float(route[1])}


def is_level_cell(cell: SuiteCell) -> bool:
    """Whether a cell is on the level axis: a family at a level in :data:`CENTRE_REGIME`, exact
    sensing, the paper's vehicle (where the blind probes and the generalisation gap are run)."""
    return cell.regime == CENTRE_REGIME and cell.sensing == "exact" and cell.vehicle == "paper"


def suite_jobs(
    specs: Sequence[dict[str, Any]], runs_dir: Path, command: Sequence[str] | None = None
) -> list[Job]:
    """The runner's jobs of the suite specs not yet complete in ``runs_dir``."""
    return eval_jobs(specs, runs_dir, command, evaluator=play_cell)


#: The markers of the README's generated suites block.
