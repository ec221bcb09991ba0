"""``auvbench reproduce``: rebuild ``results/`` (tables, figures, README summary) from nothing.

Three conditions, each its own runs folder and table:

- ``paper``: the paper-exact scenes in the paper's point-mass setting (``randomize=False``,
  ``max_rate=None``), one episode each, trajectories saved for the figures;
- ``vehicle``: the paper-exact scenes with the default rate-limited vehicle;
- ``eval``: the randomised tasks on the fixed evaluation seeds with the default vehicle.

Every figure and table is built from the run folders only.
"""

from __future__ import annotations

import functools
import json
import sys
import time
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from auvbench.agents.export import (
    CURVE_JSON,
    TRAINING_JSON,
    VALIDATION_JSON,
    committed_agent_jobs,
)
from auvbench.agents.safe_io import MANIFEST_FILE, sha256_file
from auvbench.envs.tasks import EVAL_SEEDS, TRAIN_SEEDS
from auvbench.experiments import learning, suites
from auvbench.experiments.jobs import (
    check_conflict,
    deferred_eval_job,
    eval_jobs,
    job_dir,
    job_spec,
)
from auvbench.experiments.tables import build_tables, load_cells
from auvbench.records import (
    EVALUATION,
    atomic_file,
    git_commit,
    host,
    versions,
    write_atomic,
    write_block,
    write_json_atomic,
)
from auvbench.runner import Job, run_graph

PAPER_TASKS = ("GNRON", "UTrap", "Clutter")
#: The scripted rows; ``mpf-paper-b`` is MPF-VS with the paper's memoryless B(X) as printed.
SCRIPTED = (
    "apf", "apf-vs", "mpf-vs", "mpf-no-m", "mpf-no-rotation", "mpf-no-vs", "mpf-paper-b",
)  # fmt: skip
CONDITIONS = {
    "paper": {"randomize": False, "max_rate": None},
    "vehicle": {"randomize": False},
    "eval": {},
}
TITLES = {
    "paper": "Paper-exact scenes, point-mass vehicle (the paper's setting)",
    "vehicle": "Paper-exact scenes, rate-limited vehicle (max_rate = 1 rad/s)",
    "eval": "Randomised tasks on the evaluation seeds, rate-limited vehicle",
}
FIGURE_METHODS = {"apf": "APF", "mpf-vs": "MPF-VS", "ppo": "PPO"}
#: The row of the generalist agents (trained on ``GENERALIST_TASK``, evaluated on each task).
GENERALIST = "ppo-generalist"
GENERALIST_TASK = "Random"
#: Every method of a full reproduction, in table order.
METHODS = (*SCRIPTED, "ppo", GENERALIST, "reference")


@dataclass
class ReproduceConfig:
    """Settings of one reproduction."""

    out: Path = Path("results")
    """Folder of the tables and figures."""
    runs: Path = Path("runs")
    """Folder of the run data."""
    models: Path = Path("models")
    """Folder of the committed PPO agents (``<task>/seed<k>/``, safe format)."""
    quick: bool = False
    """Small budget: a few evaluation episodes."""
    episodes: int | None = None
    """Evaluation episodes per cell (default 100; 10 with ``quick``)."""
    tasks: Sequence[str] = PAPER_TASKS
    """Tasks."""
    planners: Sequence[str] = METHODS
    """Methods (``ppo`` and ``ppo-generalist`` rows appear when agents exist)."""
    jobs: int = 1
    """Worker processes (local backend)."""
    backend: str = "local"
    """``local`` or ``ray``."""
    ray_address: str | None = None
    """Ray cluster address (None: local Ray)."""
    readme: Path | None = None
    """README whose results block is regenerated (None: leave it)."""
    progress: bool = True
    """Show the progress line."""
    train: bool = False
    """Retrain the agents of the agent rows first (training jobs in the same job list, each
    agent's evaluations after its training job; runs in ``<runs>/agents``)."""
    suites: bool = False
    """Also rebuild the benchmark-suite tables (``results/suites.md``; the default suite, or the
    quick one with ``quick``) from the committed certification (``suites/certified/``), their
    evaluation jobs in the same job list (runs in ``<runs>/suites``)."""
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = self.episodes
        if n is not None and (
            isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= len(EVAL_SEEDS)
        ):
            raise ValueError(f"episodes: must be an integer in 1..{len(EVAL_SEEDS)}, got {n!r}")
        if isinstance(self.jobs, bool) or not isinstance(self.jobs, int) or self.jobs < 1:
            raise ValueError(f"jobs: must be an integer >= 1, got {self.jobs!r}")
        if self.backend not in ("local", "ray"):
            raise ValueError(f"backend: must be 'local' or 'ray', got {self.backend!r}")

    @property
    def n_episodes(self) -> int:
        if self.episodes is not None:
            return self.episodes
        return 10 if self.quick else 100


def ppo_models(models: Path, task: str) -> dict[int, Path]:
    """Committed safe-format agents of ``task`` by training seed."""
    found = {}
    for seed in TRAIN_SEEDS:
        d = Path(models) / task / f"seed{seed}"
        if (d / MANIFEST_FILE).is_file():
            found[seed] = d
    return found


#: The agent rows of the tables: label -> the task its agents train on (``None``: the task they
#: are evaluated on).
AGENT_ROWS = {"ppo": None, GENERALIST: GENERALIST_TASK}


def _condition(cfg: ReproduceConfig, cond: str) -> tuple[dict[str, Any], list[int], bool]:
    """A condition's env overrides, episode seeds and whether trajectories are saved."""
    episodes = [0] if cond != "eval" else list(EVAL_SEEDS[: cfg.n_episodes])
    return CONDITIONS[cond], episodes, cond != "eval"


def _agent_spec(
    cfg: ReproduceConfig, cond: str, task: str, label: str, seed: int, digest: bool = True
) -> dict[str, Any]:
    """The job of the agent ``label`` of training seed ``seed``, evaluated on ``task`` in
    ``cond``; the manifest's digest pins the agent, so a retrained one is evaluated again
    (``digest=False``: none yet, for the checks made before the agent is trained)."""
    env, episodes, save_paths = _condition(cfg, cond)
    path = cfg.models / (AGENT_ROWS[label] or task) / f"seed{seed}"
    sha = sha256_file(path / MANIFEST_FILE) if digest else None
    params = {"model": str(path), "manifest_sha256": sha}
    return job_spec(task, "ppo", episodes, seed=seed, params=params, env=env, label=label,
                    save_paths=save_paths)  # fmt: skip


def job_list(
    cfg: ReproduceConfig, retrained: Collection[tuple[str, int]] = ()
) -> dict[str, list[dict[str, Any]]]:
    """The job specs of every condition (one job per committed agent of an agent row, except
    the ``retrained`` ones, ``(training task, seed)``, whose jobs wait for their training)."""
    out: dict[str, list[dict[str, Any]]] = {}
    for cond in CONDITIONS:
        env, episodes, save_paths = _condition(cfg, cond)
        specs = []
        for task in cfg.tasks:
            for planner in cfg.planners:
                if planner not in AGENT_ROWS:
                    specs.append(job_spec(task, planner, episodes, env=env, save_paths=save_paths))
                    continue
                on = AGENT_ROWS[planner] or task
                for seed in sorted(ppo_models(cfg.models, on)):
                    if (on, seed) not in retrained:
                        specs.append(_agent_spec(cfg, cond, task, planner, seed))
        out[cond] = specs
    return out


def training_tasks(cfg: ReproduceConfig) -> list[str]:
    """The tasks whose agents ``reproduce --train`` trains: those of the agent rows asked for."""
    tasks = [AGENT_ROWS[p] or t for p in AGENT_ROWS if p in cfg.planners for t in cfg.tasks]
    return list(dict.fromkeys(tasks))


def job_graph(cfg: ReproduceConfig, command: Sequence[str] | None = None) -> list[Job]:
    """Every job of a reproduction, for one runner: with ``train``, the training jobs of the
    agents first and each agent's evaluations after its training job; every evaluation not yet
    complete (a complete one of an earlier run is reused).

    :raises RunConflictError: a folder holds a run of another spec; ``TrainConflictError``: a
        training folder holds a run of other settings (both before any job runs).
    """
    command = list(sys.argv if command is None else command)
    trained: dict[tuple[str, int], Job] = {}
    if cfg.train:
        trained, _ = committed_agent_jobs(
            cfg.models, training_tasks(cfg), cfg.quick, runs=cfg.runs / "agents", retrain=True,
            command=command,
        )  # fmt: skip
    graph: list[Job] = list(trained.values())
    for cond, specs in job_list(cfg, retrained=trained).items():
        graph += eval_jobs(specs, cfg.runs / cond, command)
    graph += eval_jobs(algorithm_specs(cfg), cfg.runs / ALGORITHM_RUNS, command)
    if cfg.suites:
        graph += suites.suite_jobs(suite_specs(cfg), cfg.runs / "suites", command)
    for cond in CONDITIONS:
        for task in cfg.tasks:
            for label in (p for p in AGENT_ROWS if p in cfg.planners):
                for (on, seed), training in trained.items():
                    if on == (AGENT_ROWS[label] or task):
                        job = _after_training(cfg, cond, task, label, seed, training, command)
                        graph.append(job)
    return graph


def _after_training(
    cfg: ReproduceConfig,
    cond: str,
    task: str,
    label: str,
    seed: int,
    training: Job,
    command: Sequence[str],
) -> Job:
    """The evaluation of an agent that the job ``training`` trains, made once it has finished
    (checked now against its folder, up to the agent's digest)."""
    runs_dir = cfg.runs / cond
    provisional = _agent_spec(cfg, cond, task, label, seed, digest=False)
    folder = job_dir(runs_dir, provisional)
    check_conflict(folder, provisional)
    make = functools.partial(_agent_spec, cfg, cond, task, label, seed)
    return deferred_eval_job(make, str(folder), runs_dir, (training.key,), command)


#: Trajectory figures: condition -> (file suffix, subtitle).
FIGURE_CONDITIONS = {
    "paper": (
        "",
        "point-mass vehicle (the paper's setting); PPO was trained on the rate-limited vehicle",
    ),
    "vehicle": ("_vehicle", "rate-limited vehicle (max_rate = 1 rad/s), which PPO was trained on"),
}


def trajectory_figure(cfg: ReproduceConfig, task: str, condition: str = "paper") -> Path | None:
    """APF vs MPF-VS vs PPO (training seed 0) on the paper-exact scene of ``task`` in
    ``condition`` (like the paper's Figs. 6-11), from the runs' saved paths."""
    from auvbench.envs.render import plot_paths
    from auvbench.envs.tasks import make_task

    runs_dir = cfg.runs / condition
    paths = {}
    for method, label in FIGURE_METHODS.items():
        d = runs_dir / f"{task}__{method}__0"
        if (d / "paths.npz").is_file():
            with np.load(d / "paths.npz", allow_pickle=False) as z:
                paths[label] = z["seed_0"]
    if not paths:
        return None
    t = make_task(task, **CONDITIONS[condition])
    scene = t.sample(np.random.default_rng(0))
    suffix, subtitle = FIGURE_CONDITIONS[condition]
    out = cfg.out / "figures" / f"trajectories_{task}{suffix}.png"
    title = f"{task}, paper-exact scene: {' vs '.join(paths)} (PPO: training seed 0)"
    plot_paths(t, scene, paths, out, title=title, subtitle=subtitle)
    return out


#: What the learning-curve figure's lines and band are.
CURVE_CAPTION = (
    "Thin lines: each training seed's success on the first 20 evaluation seeds (monitoring only: "
    "nothing in training reads it). Dashed: a seed that stopped early (two validations in a row "
    "at 100%) holds its last value. Black: the mean over seeds; grey band: min to max over seeds."
)


def learning_curves_figure(cfg: ReproduceConfig) -> Path | None:
    """Success on the first evaluation seeds vs training steps of the committed agents (their
    ``curve.json``, monitoring only), one panel per task (the generalist's on its own training
    task): each seed's curve and the mean over seeds with its min-max band. A run that stopped
    early holds its last value to the longest run's end (drawn dashed); the caption says so."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    curves: dict[str, list[tuple[int, np.ndarray, np.ndarray]]] = {}
    for task in (*cfg.tasks, GENERALIST_TASK):
        for seed in TRAIN_SEEDS:
            f = cfg.models / task / f"seed{seed}" / CURVE_JSON
            if f.is_file():
                data = json.loads(f.read_text())
                if data:
                    steps = np.array([p["timesteps"] for p in data], float)
                    succ = np.array([p["success_rate"] for p in data], float)
                    curves.setdefault(task, []).append((seed, steps, succ))
    if not curves:
        return None
    fig = Figure(figsize=(3.2 * len(curves), 3.9), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(curves), squeeze=False)[0]
    for ax, (task, runs) in zip(axes, curves.items(), strict=True):
        grid = np.unique(np.concatenate([s for _, s, _ in runs]))
        ys = []
        for k, (seed, steps, succ) in enumerate(runs):
            idx = np.searchsorted(steps, grid, side="right") - 1  # last evaluation at or before
            ys.append(np.where(idx >= 0, succ[np.clip(idx, 0, None)], 0.0))
            ax.plot(steps / 1e3, succ, lw=0.9, alpha=0.7, color=f"C{k}", label=f"seed {seed}")
            if steps[-1] < grid[-1]:
                ax.plot([steps[-1] / 1e3, grid[-1] / 1e3], [succ[-1]] * 2, lw=0.9, alpha=0.7,
                        color=f"C{k}", ls="--")  # fmt: skip
        y = np.stack(ys)
        ax.fill_between(grid / 1e3, y.min(0), y.max(0), color="k", alpha=0.12,
                        label="min-max over seeds")  # fmt: skip
        ax.plot(grid / 1e3, y.mean(0), color="k", lw=1.6, label=f"mean of {len(runs)} seeds")
        ax.set_title(task if task != GENERALIST_TASK else f"{task} (generalist)")
        ax.set_xlabel("training steps (thousands)")
        ax.set_ylim(-0.02, 1.02)
    axes[0].set_ylabel("success, 20 evaluation seeds")
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside right center", fontsize=8)
    fig.suptitle("PPO learning curves of the committed agents", fontsize=11)
    fig.text(0.5, 0.0, CURVE_CAPTION, ha="center", va="top", fontsize=8.5, wrap=True)
    out = cfg.out / "figures" / "learning_curves.png"
    with atomic_file(out) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight")
    return out


#: How the training table names each ``auvbench train --vec`` choice.
VEC_NAMES = {"dummy": "DummyVecEnv", "subproc": "SubprocVecEnv", "native": "AUVSB3VecEnv"}


def training_table(cfg: ReproduceConfig) -> str:
    """Markdown table of the committed agents' training (from each agent's ``training.json`` and
    ``validation_curve.json``): steps, early stop, the exported checkpoint and its validation
    success, time and throughput on the machine that trained it."""
    lines = []
    total_s = 0.0
    setups = set()
    for task in (*cfg.tasks, GENERALIST_TASK):
        for seed in TRAIN_SEEDS:
            d = cfg.models / task / f"seed{seed}"
            if not (d / TRAINING_JSON).is_file():
                continue
            tr = json.loads((d / TRAINING_JSON).read_text())
            vfile = d / VALIDATION_JSON
            curve = json.loads(vfile.read_text()) if vfile.is_file() else []
            sel = tr.get("selected_timesteps")
            at = [p for p in curve if p["timesteps"] == sel]
            val = f"{100 * at[0]['success_rate']:.0f}%" if at else "-"
            seconds = float(tr.get("seconds") or 0.0)
            total_s += seconds
            name = VEC_NAMES.get(tr.get("vec"), "?")
            article = "an" if name[0] in "AEIOU" else "a"
            setups.add(f"{tr.get('n_envs', '?')} envs in {article} {name}")
            lines.append(
                f"| {task} | {seed} | {tr['num_timesteps']:,} | "
                f"{'yes' if tr.get('stopped_early') else 'no'} | "
                f"{'-' if sel is None else f'{sel:,}'} | {val} | {seconds / 60:.1f} | "
                f"{tr['num_timesteps'] / seconds if seconds else float('nan'):,.0f} |"
            )
    if not lines:
        return ""
    head = [
        "#### PPO training (committed agents)",
        "",
        f"One process per run, one torch thread, {' / '.join(sorted(setups))}, evaluations and "
        f"validations included; {total_s / 3600:.1f} CPU-hours in all. The exported checkpoint "
        "is the one with the best success on the 20 validation episodes (seeds disjoint from the "
        "evaluation seeds of the tables); the generalist trains on Random-v0 and is evaluated on "
        "the paper tasks.",
        "",
        "| task | seed | steps trained | stopped early | exported checkpoint | validation success "
        "| minutes | steps/s |",
        "|---|---|---|---|---|---|---|---|",
    ]
    return "\n".join(head + lines) + "\n"


def reference_table(runs_dir: Path, tasks: Sequence[str]) -> str:
    """CSV of the reference planner's records: per task and seed, the reference time, its stated
    remaining error and the lattice times at each cell size and stencil."""
    lines = []
    for task in tasks:
        f = runs_dir / f"{task}__reference__0" / "records.json"
        if not f.is_file():
            continue
        for seed, rec in sorted(json.loads(f.read_text()).items(), key=lambda kv: int(kv[0])):
            lattice = {f"lattice_{r['cell']}_{r['stencil']}": r["time"] for r in rec["lattice"]}
            lines.append(
                {"task": task, "seed": int(seed), "time": rec["time"],
                 "remaining_error": rec["remaining_error"], **lattice}
            )  # fmt: skip
    if not lines:
        return ""
    keys = list(dict.fromkeys(k for row in lines for k in row))
    out = [",".join(keys)]
    out += [
        ",".join("" if row.get(k) is None else str(row.get(k, "")) for k in keys) for row in lines
    ]
    return "\n".join(out) + "\n"


#: Runs folder (under ``cfg.runs``) of the algorithm comparison's evaluations.
ALGORITHM_RUNS = "algorithms"


def algorithm_specs(cfg: ReproduceConfig) -> list[dict[str, Any]]:
    """The evaluation jobs of the algorithm comparison's agents
    (``models/algorithms/<task>/<algo>/seed<k>/``, :mod:`auvbench.experiments.learning`) on the
    ``eval`` condition's episodes; none while no such agent exists."""
    _, episodes, _ = _condition(cfg, "eval")
    return learning.algorithm_specs(cfg.models / learning.ALGORITHMS_DIR, cfg.tasks, episodes)


def algorithm_results(
    cfg: ReproduceConfig, eval_specs: Sequence[dict[str, Any]]
) -> tuple[str, list[Path]]:
    """Rebuild ``results/algorithms.md`` / ``.csv`` and the sample-efficiency figures from the
    comparison's agents and their evaluation folders (the ``eval`` condition's reference runs
    give time / reference); returns the table's Markdown (``""`` without agents) and the
    figures."""
    runs_dir = cfg.runs / ALGORITHM_RUNS
    specs = algorithm_specs(cfg)
    cells = load_cells(runs_dir, [job_dir(runs_dir, s) for s in specs]) if specs else {}
    refs = [job_dir(cfg.runs / "eval", s) for s in eval_specs if s["planner"] == "reference"]
    if specs and refs:
        cells.update(load_cells(cfg.runs / "eval", refs))
    return learning.build_algorithm_results(
        cfg.models / learning.ALGORITHMS_DIR, cells, cfg.tasks, cfg.out
    )


def suite_specs(cfg: ReproduceConfig) -> list[dict[str, Any]]:
    """The benchmark-suite jobs of a reproduction (:mod:`auvbench.experiments.suites`)."""
    suite = suites.default_suite(cfg.quick)
    return suites.suite_specs(suite, models=cfg.models / "suites")


def reproduce(cfg: ReproduceConfig) -> dict[str, Any]:
    """Run every missing job, then rebuild every table and figure. Returns a summary."""
    t0 = time.perf_counter()
    graph = job_graph(cfg)
    ran = run_graph(graph, cfg.backend, cfg.jobs, cfg.ray_address, cfg.progress, "reproduce")
    jobs = job_list(cfg)  # every agent now in place, with its digest
    summary: dict[str, Any] = {"conditions": {}}
    for kind in ("train", "evaluate"):  # the jobs that ran now (the rest reused earlier runs)
        summary[f"{kind}_jobs_run"] = sum(j.kind == kind and ran[j.key] is not None for j in graph)
    methods = list(cfg.planners)
    for cond, specs in jobs.items():
        runs_dir = cfg.runs / cond
        folders = [str(job_dir(runs_dir, s)) for s in specs]
        cells = load_cells(runs_dir, folders)  # this job list's folders only, never stale ones
        md, csv_text = build_tables(cells, cfg.tasks, methods, TITLES[cond])
        write_atomic(cfg.out / f"{cond}.md", md)
        write_atomic(cfg.out / f"{cond}.csv", csv_text)
        ref_csv = reference_table(runs_dir, cfg.tasks)
        if ref_csv:
            write_atomic(cfg.out / f"reference_{cond}.csv", ref_csv)
        summary["conditions"][cond] = [str(job_dir(runs_dir, s)) for s in specs]
    training_md = training_table(cfg)
    if training_md:
        write_atomic(cfg.out / "ppo_training.md", training_md)
    else:
        (cfg.out / "ppo_training.md").unlink(missing_ok=True)  # no agents: no stale table
    algorithms_md, algorithm_figures = algorithm_results(cfg, jobs["eval"])
    summary["conditions"][ALGORITHM_RUNS] = [
        str(job_dir(cfg.runs / ALGORITHM_RUNS, s)) for s in algorithm_specs(cfg)
    ]
    figures = [trajectory_figure(cfg, t, c) for c in FIGURE_CONDITIONS for t in cfg.tasks]
    figures.append(learning_curves_figure(cfg))
    figures += algorithm_figures
    summary["figures"] = [str(f) for f in figures if f is not None]
    report = ["# auvbench results", ""]
    report.append(
        f"Built by `auvbench reproduce{' --quick' if cfg.quick else ''}` from the run folders; "
        f"{cfg.n_episodes} evaluation episodes per cell."
    )
    for cond in CONDITIONS:
        report += ["", (cfg.out / f"{cond}.md").read_text().rstrip()]
    if training_md:
        report += ["", training_md.rstrip()]
    if algorithms_md:
        report += ["", algorithms_md.rstrip()]
    for f in summary["figures"]:
        report += ["", f"![{Path(f).stem}](figures/{Path(f).name})"]
    write_atomic(cfg.out / "summary.md", "\n".join(report) + "\n")
    if cfg.readme is not None and cfg.readme.is_file():
        update_readme(cfg.readme, cfg.out)
    if cfg.suites:
        suite = suites.default_suite(cfg.quick)
        built = suites.build_suite_results(
            suite, cfg.runs / "suites", suite_specs(cfg), cfg.out, readme=cfg.readme,
            models=cfg.models / "suites",
        )  # fmt: skip
        summary["figures"] += [str(f) for f in built.learning_figures]
        folders = [str(job_dir(cfg.runs / "suites", s)) for s in suite_specs(cfg)]
        summary["conditions"]["suites"] = folders
        summary["suite_tables"] = len(built.stats)
    summary["seconds"] = time.perf_counter() - t0
    write_json_atomic(cfg.out / "build.json", build_record(cfg, jobs, summary), indent=1)
    return summary


def build_record(
    cfg: ReproduceConfig, jobs: dict[str, list[dict[str, Any]]], summary: dict[str, Any]
) -> dict[str, Any]:
    """How long the tables took: this invocation's wall time, and the jobs' own wall seconds
    (from each run's ``done.json``; jobs made before timing was recorded are counted apart)."""
    job_seconds, untimed = 0.0, 0
    for cond, specs in jobs.items():
        for spec in specs:
            done = job_dir(cfg.runs / cond, spec) / EVALUATION.done
            seconds = json.loads(done.read_text()).get("seconds") if done.is_file() else None
            if seconds is None:
                untimed += 1
            else:
                job_seconds += float(seconds)
    return {
        "command": "auvbench reproduce" + (" --quick" if cfg.quick else ""),
        "jobs": sum(len(v) for v in jobs.values()),
        "job_seconds": round(job_seconds, 1),
        "jobs_untimed": untimed,
        "invocation_seconds": round(summary["seconds"], 1),
        "worker_processes": cfg.jobs,
        "git_commit": git_commit(),
        "versions": versions(),
        "host": host(),
    }


README_START = "<!-- results:start -->"
README_END = "<!-- results:end -->"


def update_readme(readme: Path, out: Path) -> None:
    """Replace the README's results block with the generated summary tables."""
    body = []
    for cond in CONDITIONS:
        md = (out / f"{cond}.md").read_text()
        # the summary table of each condition: heading, note and first table only
        body.append(md.split("\n### ")[0].strip().replace("## ", "#### ", 1))
    for name in ("ppo_training.md", learning.ALGORITHMS_MD):
        if (out / name).is_file():
            body.append((out / name).read_text().strip())
    write_block(readme, README_START, README_END, "\n\n".join(body))
