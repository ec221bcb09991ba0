"""The learning side of the suite algorithm comparison: sample-efficiency figures and table."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from auvbench.envs.families import FAMILIES
from auvbench.experiments import learning
from auvbench.experiments.stats import OVER_RUNS, Estimate
from auvbench.experiments.suites.agents import suite_algorithm_agents
from auvbench.experiments.tables import format_percent
from auvbench.records import write_atomic

SUITE_LEARNING_MD = "suites_learning.md"
SUITE_LEARNING_CSV = "suites_learning.csv"


def suite_learning_figure(family: str) -> str:
    """The file name of a family's sample-efficiency figure under ``results/figures/``."""
    return f"sample_efficiency_{family}-suite.png"


def build_suite_learning(models: Path, out: Path, seed: int = 0) -> tuple[str, list[Path]]:
    """The learning side of the suite algorithm comparison: for each family, the validation
    curves of its algorithm agents (:func:`suite_algorithm_agents`; success on the family's
    validation scenes against environment steps) as a sample-efficiency figure and as a table of
    the validation success at the budget and the steps to 90%, both IQM over the training seeds
    with 95% bootstrap intervals over seeds
    (:func:`~auvbench.experiments.learning.sample_efficiency`,
    :func:`~auvbench.experiments.learning.steps_estimate`). Writes :data:`SUITE_LEARNING_MD`,
    :data:`SUITE_LEARNING_CSV` and the figures in ``out``; removes the figure of a family with
    no agents, and the tables when there is no agent at all (nothing stale is left).

    :param seed: table seed of every bootstrap (same seed, same tables).
    :return: ``(markdown, figures)``; ``("", [])`` without agents.
    """
    out = Path(out)
    family_of: dict[str, str] = {}
    runs = []
    for family in FAMILIES:
        for agents in suite_algorithm_agents(models, family).values():
            for path in agents.values():
                run = learning.read_learning_run(path)
                family_of[run.task] = family
                runs.append(run)
    for family in set(FAMILIES) - set(family_of.values()):  # no agents: no stale figure
        (out / "figures" / suite_learning_figure(family)).unlink(missing_ok=True)
    if not runs:
        for name in (SUITE_LEARNING_MD, SUITE_LEARNING_CSV):
            (out / name).unlink(missing_ok=True)
        return "", []
    curves = learning.sample_efficiency(runs, seed)
    rows = learning.algorithm_rows(runs, None, seed)
    budgets = sorted({r["budget"] for r in rows})
    hours = sum(r["seconds"] or 0.0 for r in rows) / 3600
    md = [
        "### Sample efficiency on the suites (learning algorithms at equal budgets)",
        "",
        f"Budget {' / '.join(f'{b:,}' for b in budgets)} environment steps per run, the same for "
        "every algorithm, each trained on its family's mixed task (every level of the family's "
        f"train split); {hours:.1f} hours of training in all. Validation success: on the "
        "family's validation scenes (the curve each run chose its checkpoint on), at the "
        "budget, IQM over training seeds with a 95% bootstrap interval over seeds. Steps to "
        "90%: as in the algorithm table of the paper tasks (a seed that never reaches 90% counts "
        'as later than the budget; "> budget": not reached). Test-scene success: the '
        "`<algo>-200k` rows above.",
        "",
        "| family | algorithm | seeds | validation success at the budget | steps to 90% | "
        "seeds at 90% |",
        "|---|---|---|---|---|---|",
    ]
    table = _learning_rows(rows, curves, family_of)
    for t, final, steps in table:
        md.append(
            f"| {t['family']} | {t['algo']} | {t['n_seeds']} | "
            f"{format_percent(final, OVER_RUNS)} | "
            f"{learning.format_steps(steps)} | {t['seeds_at_90']}/{t['n_seeds']} |"
        )
    figures = []
    for task, family in family_of.items():
        fig = learning.sample_efficiency_figure(
            curves, task, out / "figures" / suite_learning_figure(family)
        )
        if fig is not None:
            figures.append(fig)
            md += ["", f"![{fig.stem}](figures/{fig.name})"]
    text = "\n".join(md) + "\n"
    buf = io.StringIO()
    csv_rows = [t for t, _, _ in table]
    writer = csv.DictWriter(buf, fieldnames=list(csv_rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(csv_rows)
    write_atomic(out / SUITE_LEARNING_MD, text)
    write_atomic(out / SUITE_LEARNING_CSV, buf.getvalue())
    return text, figures


def _learning_rows(
    rows: Sequence[dict[str, Any]], curves: dict[tuple[str, str], Any], family_of: dict[str, str]
) -> list[tuple[dict[str, Any], Any, Any]]:
    """One row per (family, algorithm) of :func:`build_suite_learning`: ``(CSV columns,
    validation success at the budget, steps to 90%)``, the last two as estimates
    (:class:`~auvbench.experiments.stats.Estimate`, ``learning.StepsEstimate``)."""
    table = []
    for r in rows:
        c = curves[r["task"], r["algo"]]
        steps = r["steps_to_90"]
        final = Estimate(float(c.iqm[-1]), float(c.low[-1]), float(c.high[-1]), OVER_RUNS)
        e = steps.estimate
        table.append((
            {"family": family_of[r["task"]], "task": r["task"], "algo": r["algo"],
             "n_seeds": r["n_seeds"], "budget": r["budget"],
             "validation_success": round(final.value, 6),
             "validation_success_low": "" if math.isnan(final.low) else round(final.low, 6),
             "validation_success_high": "" if math.isnan(final.high) else round(final.high, 6),
             **{f"steps_to_90{k}": int(v) if steps.reached(v) else ""
                for k, v in (("", e.value), ("_low", e.low), ("_high", e.high))},
             "seeds_at_90": steps.n_reached, "steps_trained": r["trained"],
             "seconds": "" if r["seconds"] is None else round(r["seconds"], 2)},
            final, steps,
        ))  # fmt: skip
    return table
