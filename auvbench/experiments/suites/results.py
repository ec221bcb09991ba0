"""A suite's results from its run folders: tables, figures and the README block."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from auvbench.envs.families import LEVELS, OOD_LEVEL
from auvbench.experiments.jobs import job_dir
from auvbench.experiments.profile_figure import plot_performance_profiles
from auvbench.experiments.stats import aggregate_estimates, probability_of_improvement_runs
from auvbench.experiments.suites.certification import cell_scenes, certified_cells
from auvbench.experiments.suites.sample_efficiency import suite_learning_figure
from auvbench.experiments.suites.spec import (
    AGENT_LABELS,
    BLANKED_SUFFIX,
    CENTRE_LEVEL,
    CENTRE_REGIME,
    CERTIFIED_DIR,
    SUITE_MODELS,
    Suite,
    SuiteCell,
)
from auvbench.experiments.tables import (
    KIND_LABELS,
    format_estimate,
    format_percent,
    load_cells,
    run_scores,
    summarise,
)
from auvbench.records import write_atomic, write_block

SUITE_README_START = "<!-- suites:start -->"
SUITE_README_END = "<!-- suites:end -->"
#: A level "tests perception" from medium up when the blind goal-seeker solves at most this share.
PROBE_LIMIT = 0.5
#: The strong-current check: the reference differs from the still-water straight-line time by at
#: least this fraction.
STRONG_CURRENT_DIFFERENCE = 0.20


@dataclass
class SuiteResults:
    """What :func:`build_suite_results` wrote and measured."""

    markdown: str
    csv_text: str
    readme_block: str
    figure: Path | None
    stats: dict[tuple[str, str], dict[str, Any]]


def build_suite_results(
    suite: Suite,
    runs_dir: Path,
    specs: Sequence[dict[str, Any]],
    out: Path,
    root: Path = CERTIFIED_DIR,
    readme: Path | None = None,
    seed: int = 0,
    learning_md: str = "",
) -> SuiteResults:
    """Build ``suites.md``, ``suites.csv`` and ``figures/suites_profile.png`` in ``out`` from the
    run folders of ``specs`` (only those) and the certification files.

    :param readme: a README whose suites block (between :data:`SUITE_README_START` and
        :data:`SUITE_README_END`) is regenerated.
    :param seed: table seed of every bootstrap (same seed, same tables).
    :param learning_md: the sample-efficiency section of :func:`build_suite_learning`, added to
        ``suites.md`` and (without its figure links, with the figures' paths) to the README
        block.
    """
    cells = load_cells(Path(runs_dir), [job_dir(Path(runs_dir), s) for s in specs])
    present = certified_cells(suite, root)
    scenes = {c.name: cell_scenes(suite, c, root) for c in present}
    for (task, _), cell in cells.items():
        ref = scenes[task].reference_time if task in scenes else {}
        for e in cell.episodes:
            if e["success"] and e["seed"] in ref:
                e["time_ratio"] = e["travel_time"] / ref[e["seed"]]
    stats = {key: summarise(cell, seed) for key, cell in cells.items()}
    for key, cell in cells.items():
        stats[key]["run_scores"] = run_scores(cell)
    labels = [m.label for m in suite.methods]
    labels += [a + s for a in AGENT_LABELS for s in ("", BLANKED_SUFFIX)]
    known = set(labels)
    labels += sorted({k[1] for k in stats if k[1] not in known})  # the algorithm rows
    labels = [m for m in labels if any(k[1] == m for k in stats)]
    figure = _profile(suite, cells, labels, out, seed)
    md = _report(suite, stats, scenes, labels, figure)
    missing = [c.name for c in suite.cells if c.name not in scenes]
    if missing:
        md += (
            f"\nNot certified yet, so not in these tables ({len(missing)} cells): "
            + ", ".join(missing)
            + ".\n"
        )
    block = _readme_block(suite, stats, labels)
    if learning_md:
        md += "\n" + learning_md
        kept = [ln for ln in learning_md.strip().splitlines() if not ln.startswith("![")]
        block += "\n" + "\n".join(kept).strip().replace("### ", "#### ", 1) + "\n"
        block += f"\nFigures: `results/figures/{suite_learning_figure('<family>')}`.\n"
    csv_text = _csv(suite, stats, scenes, labels)
    write_atomic(Path(out) / "suites.md", md)
    write_atomic(Path(out) / "suites.csv", csv_text)
    if readme is not None and Path(readme).is_file():
        update_readme(Path(readme), block)
    return SuiteResults(md, csv_text, block, figure, stats)


def _ranked(suite: Suite, labels: Sequence[str]) -> list[str]:
    probes = {m.label for m in suite.methods if m.probe}
    return [m for m in labels if m not in probes and not m.endswith(BLANKED_SUFFIX)]


def _profile(suite: Suite, cells: dict, labels: Sequence[str], out: Path, seed: int) -> Path | None:
    """The performance profile of the ranked methods' success over every cell they ran."""
    names = [c.name for c in suite.cells]
    scores = {}
    for m in _ranked(suite, labels):
        cols = [run_scores(cells[(t, m)]) for t in names if (t, m) in cells]
        if cols:
            scores[m] = cols
    if not scores:
        return None
    path = Path(out) / "figures" / "suites_profile.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = plot_performance_profiles(
        scores, out=path, rng=np.random.default_rng(seed),
        title=f"Suite '{suite.name}': success over {len(names)} cells",
    )  # fmt: skip
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


def _pivot(
    stats: dict, labels: Sequence[str], columns: Sequence[tuple[str, SuiteCell]]
) -> list[str]:
    head = "| method | " + " | ".join(h for h, _ in columns) + " |"
    lines = [head, "|---|" + "---|" * len(columns)]
    for m in labels:
        if not any((c.name, m) in stats for _, c in columns):
            continue  # e.g. a blanked probe outside the level cells
        cols = []
        for _, c in columns:
            s = stats.get((c.name, m))
            cols.append("-" if s is None else format_percent(s["success"], s["interval"]))
        lines.append(f"| {m} | " + " | ".join(cols) + " |")
    return lines


def _axis_tables(suite: Suite, stats: dict, labels: Sequence[str]) -> list[str]:
    """Success pivots: levels (:data:`CENTRE_REGIME`), current regimes (medium), sensing and
    vehicle."""
    by = {c.name: c for c in suite.cells}
    centre = [c for c in suite.cells if c.sensing == "exact" and c.vehicle == "paper"]
    levels = [(f"{c.family} {c.level}", c) for c in centre if c.regime == CENTRE_REGIME]
    regimes = [(f"{c.family} {c.regime}", c) for c in centre if c.level == CENTRE_LEVEL]
    other = [
        (f"{c.family} {c.sensing if c.sensing != 'exact' else c.vehicle}", c)
        for c in suite.cells
        if (c.sensing != "exact" or c.vehicle != "paper")
    ]
    md: list[str] = []
    for title, cols in (
        (f"Success by level (current regime {CENTRE_REGIME})", levels),
        (f"Success by current regime (level {CENTRE_LEVEL})", regimes),
        (f"Success by sensing and vehicle regime (level {CENTRE_LEVEL}, {CENTRE_REGIME})", other),
    ):
        if cols and all(c.name in by for _, c in cols):
            md += ["", f"### {title}", "", *_pivot(stats, labels, cols)]
    return md


def _aggregates(suite: Suite, stats: dict, labels: Sequence[str], seed: int = 0) -> list[str]:
    """IQM, mean and optimality gap of success over cells x runs for each ranked method."""
    names = [c.name for c in suite.cells]
    lines = [
        "| method | cells | IQM | mean | optimality gap |",
        "|---|---|---|---|---|",
    ]
    for m in _ranked(suite, labels):
        cols = [stats[(t, m)]["run_scores"] for t in names if (t, m) in stats]
        if not cols:
            continue
        agg = aggregate_estimates(cols, np.random.default_rng(seed), n_resamples=2000)
        lines.append(
            f"| {m} | {len(cols)} | {format_estimate(agg['iqm'], 2)} | "
            f"{format_estimate(agg['mean'], 2)} | "
            f"{format_estimate(agg['optimality_gap'], 2)} |"
        )
    return lines


def _improvement(suite: Suite, stats: dict, labels: Sequence[str], seed: int = 0) -> list[str]:
    """Probability of improvement of each agent row over each other ranked method (success,
    run level, over the cells both ran; rliable's stratified independent bootstrap)."""
    names = [c.name for c in suite.cells]
    ranked = _ranked(suite, labels)
    agents = [m for m in ranked if m in AGENT_LABELS]
    lines = ["| method X | method Y | cells | P(X > Y) |", "|---|---|---|---|"]
    for x in agents:
        for y in ranked:
            if y == x:
                continue
            both = [t for t in names if (t, x) in stats and (t, y) in stats]
            if not both:
                continue
            est = probability_of_improvement_runs(
                [stats[(t, x)]["run_scores"] for t in both],
                [stats[(t, y)]["run_scores"] for t in both],
                np.random.default_rng(seed),
                n_resamples=2000,
            )
            lines.append(f"| {x} | {y} | {len(both)} | {format_estimate(est, 2)} |")
    return lines if len(lines) > 2 else []


def _calibration(suite: Suite, stats: dict, labels: Sequence[str]) -> list[str]:
    """Success per method per level (mean over families) and the blind probe's verdicts."""
    levels = [lv for lv in (*LEVELS, OOD_LEVEL)]
    centre = {
        (c.family, c.level): c.name
        for c in suite.cells
        if c.regime == CENTRE_REGIME and c.sensing == "exact" and c.vehicle == "paper"
    }
    lines = ["| method | " + " | ".join(levels) + " |", "|---|" + "---|" * len(levels)]
    for m in labels:
        cols = []
        for lv in levels:
            vals = [stats[(n, m)]["success"].value for (f, level), n in centre.items()
                    if level == lv and (n, m) in stats]  # fmt: skip
            cols.append(f"{100 * np.mean(vals):.0f}%" if vals else "-")
        lines.append(f"| {m} | " + " | ".join(cols) + " |")
    probes = [m.label for m in suite.methods if m.probe]
    verdicts = []
    for p in probes:
        for (f, lv), n in centre.items():
            if lv == "easy" or (n, p) not in stats:
                continue
            v = stats[(n, p)]["success"].value
            verdict = "tests perception" if v <= PROBE_LIMIT else "does NOT test perception"
            verdicts.append(f"{f} {lv}: {100 * v:.0f}% ({verdict})")
    text = ["", *lines]
    if verdicts:
        text += [
            "",
            f"Blind probe ({', '.join(probes)}) from medium up, at {CENTRE_REGIME} (a level tests "
            f"perception when the probe solves at most {100 * PROBE_LIMIT:.0f}% of its scenes): "
            + "; ".join(verdicts)
            + ".",
        ]
    return text


def _strong_current(suite: Suite, stats: dict, scenes: dict) -> list[str]:
    """Per current regime (level medium, exact sensing, paper vehicle): how far the reference is
    from the still-water straight-line time, and MPF-VS against MPF without velocity synthesis."""
    lines = [
        "| cell | scenes | median abs(ref / straight - 1) | scenes >= 20% | mpf-vs success | "
        "mpf-no-vs success | mpf-vs time / ref | mpf-no-vs time / ref |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in suite.cells:
        if c.level != CENTRE_LEVEL or c.sensing != "exact" or c.vehicle != "paper":
            continue
        if c.name not in scenes:
            continue
        sc = scenes[c.name]
        d = np.array([abs(sc.reference_time[s] / sc.straight_time[s] - 1.0) for s in sc.seeds])
        if not len(d):
            continue
        row = [c.name, str(len(d)), f"{100 * np.median(d):.0f}%",
               f"{100 * np.mean(d >= STRONG_CURRENT_DIFFERENCE):.0f}%"]  # fmt: skip
        for m in ("mpf-vs", "mpf-no-vs"):
            s = stats.get((c.name, m))
            row.append("-" if s is None else format_percent(s["success"], s["interval"]))
        for m in ("mpf-vs", "mpf-no-vs"):
            s = stats.get((c.name, m))
            row.append("-" if s is None else format_estimate(s["time_ratio"], 3))
        lines.append("| " + " | ".join(row) + " |")
    return lines


def _gap(suite: Suite, stats: dict) -> list[str]:
    """Train-vs-test success of the agent rows (train success minus test success)."""
    lines = ["| method | cell | train success | test success | gap |", "|---|---|---|---|---|"]
    for c in suite.cells:
        for m in AGENT_LABELS:
            tr, te = stats.get((f"{c.name}-train", m)), stats.get((c.name, m))
            if tr is None or te is None:
                continue
            gap = tr["success"].value - te["success"].value
            lines.append(
                f"| {m} | {c.name} | {format_percent(tr['success'], tr['interval'])} | "
                f"{format_percent(te['success'], te['interval'])} | {100 * gap:+.0f} points |"
            )
    return lines if len(lines) > 2 else []


def _long_table(suite: Suite, stats: dict, scenes: dict, labels: Sequence[str]) -> list[str]:
    head = ["cell", "method", "n_runs", "scenes (dropped)", "interval", "success", "collision",
            "time / ref", "min clear (m)"]  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in suite.cells:
        for m in labels:
            s = stats.get((c.name, m))
            if s is None:
                continue
            sc = scenes[c.name]
            lines.append(
                f"| {c.name} | {m} | {s['n_seeds']} | {len(sc.seeds)} ({len(sc.dropped)}) | "
                f"{KIND_LABELS[s['interval']]} | {format_percent(s['success'], s['interval'])} | "
                f"{100 * s['collision']:.0f}% | {format_estimate(s['time_ratio'], 3)} | "
                f"{format_estimate(s['min_clearance'], 2)} |"
            )
    return lines


def _legend(suite: Suite, scenes: dict) -> str:
    kept = sum(len(s.seeds) for s in scenes.values())
    dropped = sum(len(s.dropped) for s in scenes.values())
    return (
        f"Suite `{suite.name}`: {len(suite.cells)} cells (family x level x current regime x "
        f"sensing x vehicle), the first {suite.test_scenes} test scenes of each, of which "
        f"{kept} are certified by the time-optimal reference and played; {dropped} uncertified "
        "(the reference found no path) are dropped. Success is the mean of the runs' success "
        "rates; a scripted planner is one run, so its interval (†) is a Wilson interval over its "
        "scenes (scene sampling only); agents' [a, b] are 95% bootstrap intervals over training "
        "seeds. time / ref: IQM over successful episodes of travel time / the reference time of "
        "the same scene; min clear: IQM of the smallest clearance over all episodes."
    )


def _report(
    suite: Suite, stats: dict, scenes: dict, labels: Sequence[str], figure: Path | None
) -> str:
    md = ["# Benchmark suites", "", _legend(suite, scenes)]
    md += _axis_tables(suite, stats, labels)
    md += ["", "### Aggregates over all cells (success)", "", *_aggregates(suite, stats, labels)]
    improvement = _improvement(suite, stats, labels)
    if improvement:
        md += ["", "### Probability of improvement (success, run level)", "",
               "P(X > Y): the probability that a run of X scores higher than a run of Y on a "
               "cell (ties count half), averaged over the cells both ran; [a, b] a 95% "
               "bootstrap over the runs of each, within each cell.", "", *improvement]  # fmt: skip
    md += ["", f"### Calibration of the levels (success at {CENTRE_REGIME}, mean of the families)"]
    md += _calibration(suite, stats, labels)
    md += ["", "### Strong currents: reference vs still-water straight line, MPF-VS vs MPF-no-VS"]
    md += ["", *_strong_current(suite, stats, scenes)]
    gap = _gap(suite, stats)
    if gap:
        md += ["", "### Generalisation gap of the agents (train scenes vs test scenes)", "", *gap]
    else:
        md += ["", f"No suite agents under `{SUITE_MODELS}/` yet: no PPO, blanked-sonar or "
               "generalisation-gap rows."]  # fmt: skip
    if figure is not None:
        md += ["", f"![suites_profile](figures/{figure.name})"]
    md += ["", "### Every cell", "", *_long_table(suite, stats, scenes, labels)]
    return "\n".join(md) + "\n"


def _readme_block(suite: Suite, stats: dict, labels: Sequence[str]) -> str:
    md = [f"#### Suite `{suite.name}`: success by level ({CENTRE_REGIME}), aggregates"]
    centre = [c for c in suite.cells if c.sensing == "exact" and c.vehicle == "paper"]
    levels = [(f"{c.family} {c.level}", c) for c in centre if c.regime == CENTRE_REGIME]
    md += ["", *_pivot(stats, labels, levels)]
    md += ["", *_aggregates(suite, stats, labels)]
    md += _calibration(suite, stats, labels)[-1:]
    return "\n".join(md).strip() + "\n"


def _csv(suite: Suite, stats: dict, scenes: dict, labels: Sequence[str]) -> str:
    rows = []
    for c in suite.cells:
        for task in (c.name, f"{c.name}-train"):
            for m in labels:
                s = stats.get((task, m))
                if s is None:
                    continue
                row = {"suite": suite.name, "cell": c.name, **c.to_dict()}
                row["split"] = "train" if task.endswith("-train") else "test"
                row["dropped"] = len(scenes[c.name].dropped)
                row.update(method=m, n_runs=s["n_seeds"], n_episodes=s["n_episodes"],
                           interval=s["interval"], collision=round(s["collision"], 6))  # fmt: skip
                for key in ("success", "time_ratio", "min_clearance"):
                    est = s[key]
                    for part in ("value", "low", "high"):
                        v = getattr(est, part)
                        row[f"{key}_{part}"] = "" if math.isnan(v) else round(v, 6)
                rows.append(row)
    buf = io.StringIO()
    if rows:
        writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    return buf.getvalue()


def update_readme(readme: Path, block: str) -> None:
    """Replace the README's suites block (left alone if the markers are missing)."""
    write_block(readme, SUITE_README_START, SUITE_README_END, block)
