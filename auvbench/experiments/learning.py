"""Sample efficiency of the learning algorithms: curves, steps to 90% and the algorithm table.

The data are the **validation curves** of training runs (success of the deterministic policy on
the validation seeds, every ``eval_freq`` environment steps; the curve a run's checkpoint choice
and early stop read), one curve per training seed, read from a training run folder
(``run.json`` + ``validation/eval_curve.csv``) or from an exported agent folder
(``agent.json`` + ``training.json`` + ``validation_curve.json``; :func:`read_learning_run`).
Runs are grouped by (task, algorithm); a group's runs must share one environment-step budget
(``total_timesteps``), since the comparison is only fair at equal budgets.

Statistics are run-level, as in :mod:`auvbench.experiments.stats` (a training seed is one run):

- **sample-efficiency curve** (:func:`sample_efficiency`): at each evaluation step, the IQM over
  seeds of their validation success with its 95% percentile bootstrap over seeds
  (:func:`~auvbench.experiments.stats.bootstrap_runs` of
  :func:`~auvbench.experiments.stats.aggregate_iqm`). A seed's success at a step is its last
  evaluation at or before that step: a run that stopped early (two validations in a row at
  100%) holds its last value up to the budget, the value its exported agent was chosen at.
- **steps to 90%** (:func:`steps_to_threshold`): the first evaluation step at which a seed's
  validation success reaches 90% (18 of 20 episodes). A seed that never does within the budget
  is *censored*: it counts as reaching 90% later than every seed that did (a finite stand-in,
  :data:`CENSOR_FACTOR` x the budget, so the bootstrap of
  :mod:`~auvbench.experiments.stats` takes it). The IQM over seeds and each bound of its 95%
  bootstrap interval is therefore either a step count within the budget or larger than the
  budget, read "not reached" (``> budget``): with 5 seeds the IQM trims one seed at each end,
  so one seed that never reaches 90% leaves the IQM finite, two make it "not reached", and the
  upper bound is "not reached" as soon as a resample can draw the censored seeds into the
  middle. The table also gives how many seeds reached 90%.
- **algorithm table** (:func:`algorithm_table`): per task and algorithm, the success on the
  evaluation seeds and the time / reference (from evaluation run folders, summarised by
  :func:`auvbench.experiments.tables.summarise`: run-level intervals), and steps to 90%.

The agents that the committed table uses live in ``models/algorithms/<task>/<algo>/seed<k>/``
(:func:`algorithm_agents`; exported from a sweep's runs by :func:`export_sweep_agents`), and are
evaluated like the PPO agents (:func:`algorithm_specs`).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from auvbench.agents.curves import CURVE_FILE, read_curve
from auvbench.agents.export import TRAINING_JSON, VALIDATION_JSON, export_finished_runs
from auvbench.agents.run_folder import RUN_FILE, VALIDATION_DIR
from auvbench.agents.safe_io import MANIFEST_FILE, read_json, sha256_file
from auvbench.experiments.jobs import job_spec
from auvbench.experiments.stats import OVER_EPISODES, Estimate, aggregate_iqm, bootstrap_runs
from auvbench.experiments.tables import (
    Cell,
    attach_reference,
    cell_generator,
    format_estimate,
    summarise,
)
from auvbench.records import atomic_file, write_atomic

#: Validation success that counts as "reached" for steps-to-threshold.
THRESHOLD = 0.9
#: A seed that never reaches the threshold enters the bootstrap at this many budgets (a finite
#: stand-in for "never": every statistic that draws it in exceeds the budget).
CENSOR_FACTOR = 1e6
#: Algorithms in table and legend order.
ALGO_ORDER = ("ppo", "recurrentppo", "sac", "td3")
#: Folder (under ``models/``) of the agents of the algorithm comparison:
#: ``<task>/<algo>/seed<k>/``.
ALGORITHMS_DIR = "algorithms"
#: The agent file that names the algorithm (absent key: PPO).
AGENT_JSON = "agent.json"


@dataclass(frozen=True)
class LearningRun:
    """The validation curve of one training run (one seed of one algorithm on one task)."""

    task: str
    """Task name (``"GNRON"``)."""
    algo: str
    """Learning algorithm (``"ppo"``, ``"sac"``, ...)."""
    seed: int
    """Training seed."""
    timesteps: np.ndarray
    """Environment steps of each validation evaluation, increasing (int)."""
    success: np.ndarray
    """Validation success rate at each evaluation, in [0, 1]."""
    budget: int
    """The run's environment-step budget (``total_timesteps``)."""
    trained: int
    """Environment steps actually trained (less than ``budget`` after an early stop)."""
    stopped_early: bool
    """Whether the run stopped before its budget (validation success held at the stop value)."""
    seconds: float | None = None
    """Wall seconds of the training (evaluations included), if recorded."""

    def __post_init__(self) -> None:
        steps = np.asarray(self.timesteps)
        if steps.ndim != 1 or len(steps) != len(np.asarray(self.success)):
            raise ValueError(f"{self.task}/{self.algo}/{self.seed}: timesteps: one per success")
        if np.any(np.diff(steps) <= 0):
            raise ValueError(f"{self.task}/{self.algo}/{self.seed}: timesteps: not increasing")


def read_learning_run(folder: str | Path) -> LearningRun:
    """The validation curve of a finished training run folder (``run.json``) or of an exported
    agent folder (``training.json`` beside ``agent.json``).

    :raises FileNotFoundError: neither kind of folder; ``ValueError``: an unfinished run.
    """
    folder = Path(folder)
    if (folder / RUN_FILE).is_file():
        record = read_json(folder / RUN_FILE)
        if not record.get("finished"):
            raise ValueError(f"{folder}: the run has not finished")
        curve = folder / VALIDATION_DIR / CURVE_FILE
        rows = read_curve(curve) if curve.is_file() else []
        budget = record["config"]["total_timesteps"]
        algo = record.get("algo", "ppo")
    elif (folder / TRAINING_JSON).is_file():
        record = read_json(folder / TRAINING_JSON)
        agent = read_json(folder / AGENT_JSON)
        rows = json.loads((folder / VALIDATION_JSON).read_text())
        budget = agent["training"]["config"]["total_timesteps"]
        algo = agent.get("algo", "ppo")
    else:
        raise FileNotFoundError(
            f"{folder}: neither a training run ({RUN_FILE}) nor an exported agent ({TRAINING_JSON})"
        )
    return LearningRun(
        task=str(record["task"]),
        algo=str(algo),
        seed=int(record["seed"]),
        timesteps=np.array([int(r["timesteps"]) for r in rows], dtype=np.int64),
        success=np.array([float(r["success_rate"]) for r in rows], dtype=float),
        budget=int(budget),
        trained=int(record["num_timesteps"]),
        stopped_early=bool(record.get("stopped_early")),
        seconds=None if record.get("seconds") is None else float(record["seconds"]),
    )


def group_runs(runs: Iterable[LearningRun]) -> dict[tuple[str, str], list[LearningRun]]:
    """Runs by (task, algorithm), seeds in order; ``ALGO_ORDER`` within a task.

    :raises ValueError: two runs of one seed, or runs of one group with different budgets
        (names the group and the budgets).
    """
    groups: dict[tuple[str, str], list[LearningRun]] = {}
    for run in runs:
        groups.setdefault((run.task, run.algo), []).append(run)
    for (task, algo), members in groups.items():
        seeds = [r.seed for r in members]
        if len(set(seeds)) != len(seeds):
            raise ValueError(f"{task}/{algo}: seed: two runs of one seed in {sorted(seeds)}")
        budgets = sorted({r.budget for r in members})
        if len(budgets) > 1:
            raise ValueError(
                f"{task}/{algo}: total_timesteps: runs of one comparison must share "
                f"one budget, got {budgets}"
            )
        members.sort(key=lambda r: r.seed)
    rank = {a: i for i, a in enumerate(ALGO_ORDER)}
    return dict(sorted(groups.items(), key=lambda kv: (kv[0][0], rank.get(kv[0][1], 99), kv[0][1])))


def success_at(run: LearningRun, steps: np.ndarray) -> np.ndarray:
    """The run's validation success at each of ``steps``: its last evaluation at or before the
    step (held after the last one, e.g. after an early stop); 0 before its first evaluation."""
    idx = np.searchsorted(run.timesteps, np.asarray(steps), side="right") - 1
    held = run.success[np.clip(idx, 0, None)] if len(run.success) else np.zeros(len(idx))
    return np.where(idx >= 0, held, 0.0)


@dataclass(frozen=True)
class Curve:
    """The sample-efficiency curve of one (task, algorithm): IQM over seeds at each step with
    its pointwise 95% bootstrap interval over seeds (NaN bounds with one seed)."""

    task: str
    algo: str
    steps: np.ndarray
    iqm: np.ndarray
    low: np.ndarray
    high: np.ndarray
    per_seed: np.ndarray
    """``(n_seeds, n_steps)``: each seed's held success."""
    seeds: tuple[int, ...]


def curve_steps(runs: Sequence[LearningRun]) -> np.ndarray:
    """The evaluation steps of a group: every step any of its runs evaluated at, up to the
    budget (a run that stopped early is held to the others' last evaluation)."""
    steps = np.unique(np.concatenate([r.timesteps for r in runs]))
    return steps[steps <= runs[0].budget]


def sample_efficiency(runs: Iterable[LearningRun], seed: int = 0) -> dict[tuple[str, str], Curve]:
    """The curve of every (task, algorithm) of ``runs`` (see the module docstring).

    :param seed: table seed; each group's bootstrap draws from its own generator
        (:func:`~auvbench.experiments.tables.cell_generator` of the seed and its names).
    """
    out = {}
    for (task, algo), members in group_runs(runs).items():
        steps = curve_steps(members)
        y = np.stack([success_at(r, steps) for r in members])
        rng = cell_generator(seed, "curve", task, algo)
        ests = [bootstrap_runs([y[:, j]], aggregate_iqm, rng) for j in range(len(steps))]
        out[task, algo] = Curve(
            task,
            algo,
            steps,
            np.array([e.value for e in ests]),
            np.array([e.low for e in ests]),
            np.array([e.high for e in ests]),
            y,
            tuple(r.seed for r in members),
        )
    return out


def steps_to_threshold(run: LearningRun, threshold: float = THRESHOLD) -> int | None:
    """The first evaluation step at which the run's validation success reaches ``threshold``
    (``None``: never within its budget)."""
    hit = np.flatnonzero(run.success >= threshold - 1e-12)
    return int(run.timesteps[hit[0]]) if len(hit) else None


@dataclass(frozen=True)
class StepsEstimate:
    """Steps to the threshold over the seeds of one (task, algorithm): the IQM over seeds with
    its 95% bootstrap interval, a value above ``budget`` meaning "not reached"."""

    estimate: Estimate
    n_reached: int
    n_runs: int
    budget: int

    def reached(self, value: float) -> bool:
        """Whether ``value`` (the estimate or a bound) is a step count within the budget."""
        return math.isfinite(value) and value <= self.budget


def steps_estimate(
    runs: Sequence[LearningRun], threshold: float = THRESHOLD, rng: Any = None
) -> StepsEstimate:
    """Steps to ``threshold`` of one group's runs (censored seeds as the module docstring says).

    :param runs: the runs of one (task, algorithm), one budget.
    :param rng: generator (or seed) of the bootstrap.
    """
    budget = runs[0].budget
    reached = [steps_to_threshold(r, threshold) for r in runs]
    censored = float(budget) * CENSOR_FACTOR
    values = np.array([censored if s is None else float(s) for s in reached])
    est = bootstrap_runs([values], aggregate_iqm, rng)
    return StepsEstimate(est, sum(s is not None for s in reached), len(runs), budget)


def format_steps(steps: StepsEstimate) -> str:
    """``"60k [40k, 100k]"``; a value beyond the budget as ``"> 200k"`` (not reached)."""

    def one(v: float) -> str:
        return f"{v / 1e3:,.0f}k" if steps.reached(v) else f"> {steps.budget / 1e3:,.0f}k"

    est = steps.estimate
    if not steps.reached(est.value):
        return f"not reached (> {steps.budget / 1e3:,.0f}k)"
    text = one(est.value)
    if est.has_interval:
        text += f" [{one(est.low)}, {one(est.high)}]"
    return text


# --------------------------------------------------------------------------- tables


def _fmt_estimate(est: Estimate | None, digits: int, percent: bool = False) -> str:
    """The main tables' format, ``-`` for no evaluation, ``†`` for an interval over one run's
    episodes (a single seed)."""
    if est is None:
        return "-"
    mark = "†" if est.over == OVER_EPISODES and est.has_interval else ""
    return format_estimate(est, digits, percent) + mark


def algorithm_rows(
    runs: Iterable[LearningRun],
    cells: Mapping[tuple[str, str], Cell] | None = None,
    seed: int = 0,
) -> list[dict[str, Any]]:
    """One row per (task, algorithm): seeds, evaluation success and time / reference (from
    ``cells``, keyed (task, algo), where present), steps to 90% and training totals.

    :param cells: evaluation cells of the algorithms' agents (``tables.load_cells``), with the
        reference's cell of each task for the time / reference column; ``None``: no evaluation.
    :param seed: table seed of every bootstrap.
    """
    cells = dict(cells or {})
    attach_reference(cells)
    rows = []
    for (task, algo), members in group_runs(runs).items():
        cell = cells.get((task, algo))
        summary = summarise(cell, seed) if cell is not None else None
        steps = steps_estimate(members, rng=cell_generator(seed, "steps", task, algo))
        seconds = [r.seconds for r in members if r.seconds]
        rows.append(
            {
                "task": task,
                "algo": algo,
                "n_seeds": len(members),
                "n_episodes": 0 if summary is None else summary["n_episodes"] // len(cell.runs),
                "success": None if summary is None else summary["success"],
                "time_ratio": None if summary is None else summary["time_ratio"],
                "steps_to_90": steps,
                "budget": members[0].budget,
                "trained": sum(r.trained for r in members),
                "seconds": sum(seconds) if seconds else None,
            }
        )
    return rows


def algorithm_table(rows: Sequence[Mapping[str, Any]], heading: str = "####") -> str:
    """The Markdown table of :func:`algorithm_rows`, with a legend."""
    if not rows:
        return ""
    budgets = sorted({r["budget"] for r in rows})
    hours = sum(r["seconds"] or 0.0 for r in rows) / 3600
    lines = [
        f"{heading} Learning algorithms at equal budgets",
        "",
        f"Budget {' / '.join(f'{b:,}' for b in budgets)} environment steps per run (the same for "
        "every algorithm; a run stops early after two validations in a row at 100%); "
        f"{hours:.1f} hours of training in all (the runs' wall clock, evaluations included). "
        "Success and time / reference: the seeds' "
        "agents (each its best validated checkpoint) on the evaluation seeds of the randomised "
        "task, with 95% bootstrap intervals over seeds. Steps to 90%: the first evaluation at "
        "which a seed's validation success reaches 90%, IQM over seeds with a 95% bootstrap "
        "interval over seeds; a seed that never reaches 90% counts as later than the budget, "
        'so an IQM or bound it enters reads "> budget" (not reached). †: one seed, its interval '
        "is over its own evaluation episodes (Wilson), scene sampling only.",
        "",
        "| task | algorithm | seeds | success | time / ref | steps to 90% | seeds at 90% |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        steps: StepsEstimate = r["steps_to_90"]
        lines.append(
            f"| {r['task']} | {r['algo']} | {r['n_seeds']} | "
            f"{_fmt_estimate(r['success'], 0, True)} | {_fmt_estimate(r['time_ratio'], 3)} | "
            f"{format_steps(steps)} | {steps.n_reached}/{steps.n_runs} |"
        )
    missing = [a for a in ALGO_ORDER if a not in {r["algo"] for r in rows}]
    if missing:
        lines += ["", f"Not in this table yet (no agents under `models/{ALGORITHMS_DIR}/`): "
                  + ", ".join(missing) + "."]  # fmt: skip
    return "\n".join(lines) + "\n"


def algorithm_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    """The rows of :func:`algorithm_rows` as CSV (value, low, high of each estimate; a steps
    value beyond the budget written empty, with ``steps_to_90_reached`` saying which)."""

    def num(v: float) -> Any:
        return "" if v is None or math.isnan(v) else round(v, 6)

    out = []
    for r in rows:
        steps: StepsEstimate = r["steps_to_90"]
        row: dict[str, Any] = {k: r[k] for k in ("task", "algo", "n_seeds", "n_episodes")}
        for key in ("success", "time_ratio"):
            est = r[key] or Estimate(math.nan)
            row[key], row[f"{key}_low"], row[f"{key}_high"] = map(
                num, (est.value, est.low, est.high)
            )
        e = steps.estimate
        for name, v in (("", e.value), ("_low", e.low), ("_high", e.high)):
            row[f"steps_to_90{name}"] = int(v) if steps.reached(v) else ""
        row["steps_to_90_reached"] = steps.reached(e.value)
        row["seeds_at_90"] = steps.n_reached
        row["budget"] = r["budget"]
        row["steps_trained"] = r["trained"]
        row["seconds"] = num(r["seconds"])
        out.append(row)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(out[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(out)
    return buf.getvalue()


# --------------------------------------------------------------------------- figures

#: What the sample-efficiency figure's lines and bands are.
CURVE_CAPTION = (
    "Each line: the IQM over training seeds of the validation success (20 validation episodes, "
    "deterministic policy) against environment steps; band: its 95% bootstrap interval over "
    "seeds. A seed that stopped early (two validations in a row at 100%) holds its last value."
)


def sample_efficiency_figure(
    curves: Mapping[tuple[str, str], Curve], task: str, out: str | Path
) -> Path | None:
    """One task's curves, one line and band per algorithm, written to ``out`` (PNG); ``None``
    when the task has no curve."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    mine = [c for (t, _), c in curves.items() if t == task]
    if not mine:
        return None
    fig = Figure(figsize=(6.4, 4.4), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for k, c in enumerate(mine):
        color = f"C{ALGO_ORDER.index(c.algo) if c.algo in ALGO_ORDER else k}"
        x = np.concatenate([[0], c.steps]) / 1e3  # every run starts untrained, before any success
        ax.plot(
            x,
            np.concatenate([[0.0], c.iqm]),
            color=color,
            lw=1.8,
            label=f"{c.algo} ({len(c.seeds)} seeds)",
        )
        if np.isfinite(c.low).any():
            lo, hi = np.concatenate([[0.0], c.low]), np.concatenate([[0.0], c.high])
            ax.fill_between(x, lo, hi, color=color, alpha=0.18, lw=0)
    ax.axhline(THRESHOLD, color="0.5", ls=":", lw=1)
    ax.set_xlabel("environment steps (thousands)")
    ax.set_ylabel("validation success (IQM over seeds)")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlim(left=0)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(f"{task}: sample efficiency at equal budgets", fontsize=11)
    fig.text(0.5, 0.0, CURVE_CAPTION, ha="center", va="top", fontsize=8, wrap=True)
    out = Path(out)
    with atomic_file(out) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
    return out


# --------------------------------------------------------------------------- the agents


def algorithm_agents(models: str | Path) -> dict[tuple[str, str], dict[int, Path]]:
    """The exported agents of the comparison, ``<models>/<task>/<algo>/seed<k>/`` (complete
    ones: with a manifest), by (task, algo) and seed."""
    found: dict[tuple[str, str], dict[int, Path]] = {}
    root = Path(models)
    for manifest in sorted(root.glob(f"*/*/seed*/{MANIFEST_FILE}")):
        d = manifest.parent
        task, algo = d.parent.parent.name, d.parent.name
        found.setdefault((task, algo), {})[int(d.name.removeprefix("seed"))] = d
    return found


def algorithm_specs(
    models: str | Path, tasks: Sequence[str], episodes: Sequence[int]
) -> list[dict[str, Any]]:
    """Evaluation job specs of every agent of :func:`algorithm_agents` on ``tasks`` (the
    randomised task on ``episodes``), labelled by algorithm; the manifest's digest pins each."""
    specs = []
    for (task, algo), seeds in algorithm_agents(models).items():
        if task not in tasks:
            continue
        for seed, path in sorted(seeds.items()):
            params = {"model": str(path), "manifest_sha256": sha256_file(path / MANIFEST_FILE)}
            specs.append(job_spec(task, "ppo", episodes, seed=seed, params=params, label=algo))
    return specs


def export_sweep_agents(
    runs_dir: str | Path, specs: Sequence[Mapping[str, Any]], models: str | Path
) -> list[Path]:
    """Export each finished run of a sweep (``sweep.read_sweep`` specs, trained in
    ``runs_dir``) to ``<models>/<task>/<algo>/seed<k>/`` (:func:`export_agent`: the safe agent,
    its curves and totals); unfinished runs are skipped. Returns the folders written."""
    return export_finished_runs(
        runs_dir, specs, lambda s: Path(models) / s["task"] / s["algo"] / f"seed{s['seed']}"
    )


#: Files of the algorithm comparison under ``results/``.
ALGORITHMS_MD = "algorithms.md"
ALGORITHMS_CSV = "algorithms.csv"


def build_algorithm_results(
    models: str | Path,
    cells: Mapping[tuple[str, str], Cell],
    tasks: Sequence[str],
    out: str | Path,
    seed: int = 0,
) -> tuple[str, list[Path]]:
    """The algorithm table and the sample-efficiency figures of the agents in ``models``
    (:func:`algorithm_agents`) on ``tasks``: writes ``<out>/algorithms.md``, ``algorithms.csv``
    and ``<out>/figures/sample_efficiency_<task>.png``; with no agent, removes a stale table.

    :param cells: their evaluation cells keyed (task, algo) and the reference's cells
        (``tables.load_cells`` of the invocation's folders).
    :return: ``(markdown, figures)``; ``("", [])`` without agents.
    """
    out = Path(out)
    runs = [
        read_learning_run(path)
        for (task, _), seeds in algorithm_agents(models).items()
        if task in tasks
        for path in seeds.values()
    ]
    if not runs:
        for name in (ALGORITHMS_MD, ALGORITHMS_CSV):
            (out / name).unlink(missing_ok=True)
        return "", []
    rows = algorithm_rows(runs, cells, seed)
    md = algorithm_table(rows)
    write_atomic(out / ALGORITHMS_MD, md)
    write_atomic(out / ALGORITHMS_CSV, algorithm_csv(rows))
    curves = sample_efficiency(runs, seed)
    figures = [
        sample_efficiency_figure(curves, task, out / "figures" / f"sample_efficiency_{task}.png")
        for task in tasks
    ]
    return md, [f for f in figures if f is not None]
