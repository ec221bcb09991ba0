"""The committed agents: a finished run exported to ``models/<task>/seed<k>/``
(:func:`export_agent`), and every committed agent trained, resumed or kept
(:func:`train_committed_agents`).

An exported agent folder holds the run's safe agent (:data:`AGENT_FILES`), ``curve.json`` (the
learning curve, evaluation seeds), ``validation_curve.json`` (the checkpoint choice) and
``training.json`` (the run's totals, :data:`TRAINING_KEYS` of its record and the config's
``n_envs``). The committed folders were written this way; their files are read as they are.
"""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from pathlib import Path

from auvbench.agents.config import load_config
from auvbench.agents.curves import CURVE_FILE, curve_json, read_curve
from auvbench.agents.run_folder import (
    AGENT_DIR,
    EVAL_DIR,
    RUN_FILE,
    VALIDATION_DIR,
    run_dir_for,
    run_status,
    short_name,
)
from auvbench.agents.safe_io import MANIFEST_FILE, read_json, verify
from auvbench.agents.training import train
from auvbench.envs.tasks import TRAIN_SEEDS
from auvbench.records import write_json_atomic

#: Safe-format files copied from a run's ``agent/`` folder into ``models/<task>/seed<k>/``.
AGENT_FILES = ("policy.pt", "agent.json", "vecnormalize.npz", MANIFEST_FILE)
#: The learning curve (evaluation seeds) exported beside each committed agent.
CURVE_JSON = "curve.json"
#: The validation curve (the checkpoint choice) exported beside each committed agent.
VALIDATION_JSON = "validation_curve.json"
#: The run's totals exported beside each committed agent (steps, seconds, stop, selection).
TRAINING_JSON = "training.json"
#: Keys of ``run.json`` copied into ``training.json``.
TRAINING_KEYS = (
    "task",
    "seed",
    "num_timesteps",
    "seconds",
    "steps_per_second_last_session",
    "stopped_early",
    "selected_timesteps",
    "vec",
    "command_line",
    "git_commit",
)


def export_agent(run_dir: str | Path, dest: str | Path) -> Path:
    """Copy a finished run's safe agent and its evaluation curve into ``dest``.

    ``dest`` gets the files of ``run_dir/agent`` (checked against their manifest before and
    after the copy), ``curve.json``: the evaluation rows (evaluation seeds), in order, as a list of
    ``{"timesteps": int, "success_rate": float, "near_rate": ..., "train_goal_tolerance": ...,
    ...}`` (the ``seeds`` column left out; a missing value as ``null``),
    ``validation_curve.json``: the validation rows alike, and ``training.json``:
    the run's totals from ``run.json`` (:data:`TRAINING_KEYS`, and the config's ``n_envs``).

    :param run_dir: a run folder written by :func:`~auvbench.agents.training.train`.
    :param dest: the agent folder to (re)write, e.g. ``models/GNRON/seed0``.
    :return: ``dest``.
    :raises FileNotFoundError: the run has no exported agent.
    """
    run_dir, dest = Path(run_dir), Path(dest)
    agent = run_dir / AGENT_DIR
    if not (agent / MANIFEST_FILE).is_file():
        raise FileNotFoundError(f"{run_dir} has no exported agent ({agent / MANIFEST_FILE})")
    manifest = verify(agent)
    dest.mkdir(parents=True, exist_ok=True)
    (dest / MANIFEST_FILE).unlink(missing_ok=True)  # invalid until the copy is complete
    for name in AGENT_FILES:
        if name != MANIFEST_FILE and name in manifest["sha256"]:
            shutil.copyfile(agent / name, dest / name)
        elif name != MANIFEST_FILE:
            (dest / name).unlink(missing_ok=True)
    for folder, name in ((EVAL_DIR, CURVE_JSON), (VALIDATION_DIR, VALIDATION_JSON)):
        curve_csv = run_dir / folder / CURVE_FILE
        rows = read_curve(curve_csv) if curve_csv.is_file() else []
        write_json_atomic(dest / name, curve_json(rows), indent=1)
    run_file = run_dir / RUN_FILE
    record = read_json(run_file) if run_file.is_file() else {}
    totals = {k: record.get(k) for k in TRAINING_KEYS}
    totals["n_envs"] = record.get("config", {}).get("n_envs")
    write_json_atomic(dest / TRAINING_JSON, totals, indent=1)
    shutil.copyfile(agent / MANIFEST_FILE, dest / MANIFEST_FILE)
    verify(dest)
    return dest


def train_committed_agents(
    models: Path,
    tasks: Sequence[str],
    quick: bool = False,
    *,
    runs: str | Path | None = None,
    seeds: Sequence[int] = TRAIN_SEEDS,
    hyperparams: str | Path | None = None,
    vec: str = "dummy",
    verbose: int = 0,
    retrain: bool = False,
) -> dict[str, dict[int, Path]]:
    """Train the committed agents (every seed of ``TRAIN_SEEDS`` for each task) and export them.

    Each run trains in ``<runs>/<task>__ppo__<seed>/`` with the task's settings from the
    hyperparameter file; a finished run is skipped, an interrupted one resumes from its latest
    checkpoint (one started but without a checkpoint starts again). Every agent is then exported
    by :func:`export_agent` to ``models/<task>/seed<k>/`` (safe format + ``curve.json``). Runs
    are trained one after the other in this process (one torch thread); train different tasks
    in different processes to use more cores.

    :param models: folder of the committed agents.
    :param tasks: task names (``"GNRON"`` or ``"auvbench/GNRON-v0"``).
    :param quick: the ``quick`` budget (smoke runs); its runs go to their own folder.
    :param runs: folder of the run folders (default ``runs/agents``, ``runs/agents-quick`` with
        ``quick``).
    :param seeds: training seeds (default :data:`~auvbench.envs.tasks.TRAIN_SEEDS`).
    :param hyperparams: a hyperparameter YAML file instead of the packaged one.
    :param vec: ``"dummy"``, ``"subproc"`` or ``"native"`` (see
        :func:`~auvbench.agents.training.train`).
    :param verbose: SB3 verbosity.
    :param retrain: train even where ``models/<task>/seed<k>/`` already holds an agent (by
        default a committed agent with no run folder beside it is kept as it is).
    :return: task -> seed -> exported agent folder.
    """
    if runs is None:
        runs = Path("runs") / ("agents-quick" if quick else "agents")
    runs, models = Path(runs), Path(models)
    out: dict[str, dict[int, Path]] = {}
    for name in tasks:
        short = short_name(name)
        cfg = load_config(short, hyperparams, quick=quick)
        for seed in seeds:
            run_dir = run_dir_for(runs, short, seed)
            dest = models / short / f"seed{seed}"
            status = run_status(run_dir, cfg.total_timesteps)
            if status == "new" and not retrain and (dest / MANIFEST_FILE).is_file():
                verify(dest)  # a committed agent: keep it (its checksums must hold)
                print(f"{short} seed {seed}: committed ({dest})", flush=True)
                out.setdefault(short, {})[seed] = dest
                continue
            print(f"{short} seed {seed}: {status} ({run_dir})", flush=True)
            if status == "stale":
                shutil.rmtree(run_dir)  # nothing to resume from: start again
                status = "new"
            if status != "finished":
                train(
                    short,
                    seed,
                    config=None if status == "resume" else cfg,
                    timesteps=cfg.total_timesteps if status == "resume" else None,
                    out=runs,
                    vec=vec,
                    resume=status == "resume",
                    verbose=verbose,
                )
            out.setdefault(short, {})[seed] = export_agent(run_dir, dest)
    return out
