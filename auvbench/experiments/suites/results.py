"""A suite's results from its run folders: tables, figures and the README block.

Each table says what its intervals resample (its ``interval over`` column): a cell's row is
:func:`~.scoring.summarise_cell` (seeds x scenes for an agent, scenes for a scripted planner),
an aggregate or a comparison over cells resamples the cells.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from auvbench.envs.current_regimes import REGIMES
from auvbench.envs.families import LEVELS, OOD_LEVEL
from auvbench.experiments.jobs import job_dir
from auvbench.experiments.profile_figure import method_styles, plot_performance_profiles
from auvbench.experiments.stats import (
    NO_INTERVAL,
    OVER_CELLS,
    OVER_SCENES,
    OVER_SEEDS,
    OVER_SEEDS_SCENES,
    Estimate,
    cells_bootstrap,
    compare_over_cells,
    iqm_over_cells,
    wilson_interval,
)
from auvbench.experiments.suites.certification import cell_scenes, certified_cells
from auvbench.experiments.suites.sample_efficiency import (
    build_suite_learning,
    suite_learning_figure,
)
from auvbench.experiments.suites.scoring import (
    HEADLINE,
    HEADLINE_RADIUS,
    PAPER_RADIUS,
    RADIUS_SUCCESS,
    SUITE_RESAMPLES,
    TRAIN_SUFFIX,
    newcombe_floor,
    success_difference,
    summarise_cell,
)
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
from auvbench.experiments.tables import cell_generator, format_estimate, load_cells, run_scores
from auvbench.records import atomic_file, write_atomic, write_block

SUITE_README_START = "<!-- suites:start -->"
SUITE_README_END = "<!-- suites:end -->"
#: A level "tests perception" from medium up when no blind row (the probes, the sonar-blanked
#: agents) solves more than this share: issue 27's bar for a level that needs perception (it was
#: one half until 2026-12-25).
PROBE_LIMIT = 0.2
#: The strong-current check: the reference differs from the still-water straight-line time by at
#: least this fraction.
STRONG_CURRENT_DIFFERENCE = 0.20
#: The paper's method, compared with every other ranked method (as the agents are).
PAPER_METHOD = "mpf-vs"
#: How the tables name what an interval resamples (``Estimate.over``).
OVER_LABELS = {OVER_SEEDS_SCENES: "seeds x scenes", OVER_SCENES: "scenes", OVER_SEEDS: "seeds",
               OVER_CELLS: "cells", NO_INTERVAL: "none"}  # fmt: skip


@dataclass
class SuiteResults:
    """What :func:`build_suite_results` wrote and measured."""

    markdown: str
    csv_text: str
    readme_block: str
    figure: Path | None
    stats: dict[tuple[str, str], dict[str, Any]]
    learning_figures: list[Path] = field(default_factory=list)
    """The sample-efficiency figures (with ``models``)."""


def build_suite_results(
    suite: Suite,
    runs_dir: Path,
    specs: Sequence[dict[str, Any]],
    out: Path,
    root: Path = CERTIFIED_DIR,
    readme: Path | None = None,
    seed: int = 0,
    models: Path | None = None,
) -> SuiteResults:
    """Build ``suites.md``, ``suites.csv`` and ``figures/suites_profile.png`` in ``out`` from the
    run folders of ``specs`` (only those) and the certification files.

    :param readme: a README whose suites block (between :data:`SUITE_README_START` and
        :data:`SUITE_README_END`) is regenerated.
    :param seed: table seed of every bootstrap (same seed, same tables).
    :param models: the suite agents' folder: the sample-efficiency section of its algorithm
        agents (:func:`build_suite_learning`, written in ``out`` too) is added to ``suites.md``
        and (without its figure links, with the figures' paths) to the README block; what
        ``auvbench reproduce`` and ``auvbench suites build`` both pass.
    """
    cells = load_cells(Path(runs_dir), [job_dir(Path(runs_dir), s) for s in specs])
    present = certified_cells(suite, root)
    scenes = {c.name: cell_scenes(suite, c, root) for c in present}
    for (task, _), cell in cells.items():
        ref = scenes[task].reference_time if task in scenes else {}
        for e in cell.episodes:
            if e["success"] and e["seed"] in ref:
                e["time_ratio"] = e["travel_time"] / ref[e["seed"]]
    stats = {key: summarise_cell(cell, seed) for key, cell in cells.items()}
    by_name = {c.name: c for c in suite.cells}
    blind_to_sensing = {m.label for m in suite.methods if not m.senses}
    for (task, m), row in stats.items():
        cell = by_name.get(task)
        row["as_centre"] = (cell is not None and cell.sensing != "exact"
                            and m in blind_to_sensing)  # fmt: skip
    labels = [m.label for m in suite.methods]
    labels += [a + s for a in AGENT_LABELS for s in ("", BLANKED_SUFFIX)]
    known = set(labels)
    labels += sorted({k[1] for k in stats if k[1] not in known})  # the algorithm rows
    labels = [m for m in labels if any(k[1] == m for k in stats)]
    figure = _profile(suite, {k: c for k, c in cells.items() if k in _counted(stats)}, labels,
                      out, seed)  # fmt: skip
    radius_figure = _radius_figure(suite, stats, labels, out)
    md = _report(suite, stats, scenes, labels, (figure, radius_figure))
    missing = [c.name for c in suite.cells if c.name not in scenes]
    if missing:
        md += (
            f"\nNot certified yet, so not in these tables ({len(missing)} cells): "
            + ", ".join(missing)
            + ".\n"
        )
    block = _readme_block(suite, stats, scenes, labels)
    learning_md, learning_figures = (
        ("", []) if models is None else build_suite_learning(Path(models), Path(out), seed)
    )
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
    return SuiteResults(md, csv_text, block, figure, stats, learning_figures)


def _percent(est: Estimate) -> str:
    return format_estimate(est, 0, percent=True)


def _points(est: Estimate) -> str:
    """A difference of rates in signed percentage points: ``+3 [-10, +16]``."""
    text = f"{100 * est.value:+.0f}"
    return text + (f" [{100 * est.low:+.0f}, {100 * est.high:+.0f}]" if est.has_interval else "")


def _over(*rows: dict[str, Any] | None) -> str:
    """The ``interval over`` entry of some table rows: what their intervals resample."""
    kinds = sorted({OVER_LABELS[r["interval"]] for r in rows if r is not None})
    return " / ".join(kinds) if kinds else "-"


def _ranked(suite: Suite, labels: Sequence[str]) -> list[str]:
    probes = {m.label for m in suite.methods if m.probe}
    return [m for m in labels if m not in probes and not m.endswith(BLANKED_SUFFIX)]


def _profile(suite: Suite, cells: dict, labels: Sequence[str], out: Path, seed: int) -> Path | None:
    """The performance profile of the ranked methods' success over every cell they ran."""
    names = [c.name for c in suite.cells]
    scores = {}
    for m in _ranked(suite, labels):
        cols = [run_scores(cells[(t, m)], HEADLINE) for t in names if (t, m) in cells]
        if cols:
            scores[m] = cols
    if not scores:
        return None
    path = Path(out) / "figures" / "suites_profile.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = plot_performance_profiles(
        scores, out=path, rng=np.random.default_rng(seed),
        title=f"Suite '{suite.name}': success within {HEADLINE_RADIUS:g} m, {len(names)} cells",
    )  # fmt: skip
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


RADIUS_FIGURE = "suites_radius.png"


def _radius_figure(suite: Suite, stats: dict, labels: Sequence[str], out: Path) -> Path | None:
    """Success against goal radius, one panel per family: for each ranked method, the mean over
    the family's test cells of its success at each recorded radius (point estimates; each cell's
    interval is in the long table). Each method has its own colour and marker."""
    import matplotlib.pyplot as plt

    families = sorted({c.family for c in suite.cells})
    ranked = _ranked(suite, labels)
    if not ranked or not families:
        return None
    styles = method_styles(ranked)
    radii = sorted(RADIUS_SUCCESS)
    fig, axes = plt.subplots(1, len(families), figsize=(3.6 * len(families), 3.4), sharey=True)
    axes = np.atleast_1d(axes)
    drawn = False
    for ax, family in zip(axes, families, strict=True):
        names = [c.name for c in suite.cells if c.family == family]
        for m in ranked:
            rows = [stats[(n, m)] for n in names if (n, m) in stats]
            if not rows:
                continue
            y = [100 * np.mean([r["radii"][rad].value for r in rows]) for rad in radii]
            ax.plot(radii, y, lw=1.4, ms=4, label=f"{m} ({len(rows)})", **styles[m])
            drawn = True
        ax.axvline(HEADLINE_RADIUS, color="0.5", lw=0.8, ls="--")
        ax.set_xscale("log")
        ax.set_xticks(radii, [f"{r:g}" for r in radii])
        ax.set_xlabel("goal radius (m)")
        ax.set_title(f"{family} ({len(names)} cells)", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, loc="lower right")
    axes[0].set_ylabel("success, mean over cells (%)")
    axes[0].set_ylim(-2, 102)
    fig.tight_layout()
    path = Path(out) / "figures" / RADIUS_FIGURE
    if drawn:
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_file(path) as tmp:
            fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return path if drawn else None


def _counted(stats: dict) -> dict:
    """The rows that count in figures over cells: all but those that replay their centre cell
    (a map-mode or blind row in a sensing cell: the same input, so the same episodes)."""
    return {k: v for k, v in stats.items() if not v.get("as_centre")}


def _cell_text(s: dict | None) -> str:
    if s is None:
        return "-"
    return "= centre" if s.get("as_centre") else _percent(s["success"])


def _pivot(
    stats: dict, labels: Sequence[str], columns: Sequence[tuple[str, SuiteCell]]
) -> list[str]:
    head = "| method | interval over | " + " | ".join(h for h, _ in columns) + " |"
    lines = [head, "|---|---|" + "---|" * len(columns)]
    for m in labels:
        rows = [stats.get((c.name, m)) for _, c in columns]
        if not any(rows):
            continue  # e.g. a blanked probe outside the level cells
        cols = [_cell_text(s) for s in rows]
        lines.append(f"| {m} | {_over(*rows)} | " + " | ".join(cols) + " |")
    return lines


def _axis_tables(suite: Suite, stats: dict, labels: Sequence[str]) -> list[str]:
    """Success pivots: levels (:data:`CENTRE_REGIME`), current regimes (medium), sensing and
    vehicle."""
    by = {c.name: c for c in suite.cells}
    centre = [c for c in suite.cells if c.sensing == "exact" and c.vehicle == "paper"]
    levels = [(f"{c.family} {c.level}", c) for c in centre if c.regime == CENTRE_REGIME]
    regimes = [(f"{c.family} {c.regime}", c) for c in centre if c.level == CENTRE_LEVEL]
    crossed = [(f"{c.family} {c.level} {c.regime}", c) for c in centre
               if c.level != CENTRE_LEVEL and c.regime != CENTRE_REGIME]  # fmt: skip
    other = [
        (f"{c.family}{'' if c.level == CENTRE_LEVEL else ' ' + c.level} "
         f"{c.sensing if c.sensing != 'exact' else c.vehicle}", c)
        for c in suite.cells
        if (c.sensing != "exact" or c.vehicle != "paper")
    ]  # fmt: skip
    md: list[str] = []
    for title, cols in (
        (f"Success by level (current regime {CENTRE_REGIME})", levels),
        (f"Success by current regime (level {CENTRE_LEVEL})", regimes),
        ("Success in the crossed current cells (exact sonar)", crossed),
        (
            f"Success by sensing and vehicle regime ({CENTRE_REGIME}; level {CENTRE_LEVEL} unless "
            "named: the crossed cells)",
            other,
        ),
    ):
        if cols and all(c.name in by for _, c in cols):
            md += ["", f"### {title}", "", *_pivot(stats, labels, cols)]
    return md


def _aggregates(suite: Suite, stats: dict, labels: Sequence[str], seed: int = 0) -> list[str]:
    """IQM, mean and optimality gap over cells of each ranked method's per-cell success (the
    point estimates), with a bootstrap over cells (:func:`~auvbench.experiments.stats.
    cells_bootstrap`)."""
    names = [c.name for c in suite.cells]
    lines = [
        f"| method | cells | interval over | IQM | mean | optimality gap | IQM at "
        f"{PAPER_RADIUS:g} m |",
        "|---|---|---|---|---|---|---|",
    ]
    for m in _ranked(suite, labels):
        values = [stats[(t, m)]["success"].value for t in names if (t, m) in stats]
        if not values:
            continue
        paper = [stats[(t, m)]["radii"][PAPER_RADIUS].value for t in names if (t, m) in stats]
        rng = cell_generator(seed, "cells", m)
        agg = [iqm_over_cells(values, rng, SUITE_RESAMPLES),
               cells_bootstrap(values, np.mean, rng, SUITE_RESAMPLES),
               cells_bootstrap(values, lambda x, axis: 1.0 - np.mean(np.minimum(x, 1.0), axis),
                               rng, SUITE_RESAMPLES),
               iqm_over_cells(paper, rng, SUITE_RESAMPLES)]  # fmt: skip
        lines.append(f"| {m} | {len(values)} | {OVER_LABELS[agg[0].over]} | "
                     + " | ".join(format_estimate(a, 2) for a in agg) + " |")  # fmt: skip
    return lines


def _comparisons(suite: Suite, stats: dict, labels: Sequence[str], seed: int = 0) -> list[str]:
    """Each agent row and the paper's MPF-VS against each other ranked method over the cells both
    ran: wins, ties and
    losses of the per-cell paired success differences (:func:`success_difference`) and their
    mean over cells with a bootstrap over cells."""
    names = [c.name for c in suite.cells]
    ranked = _ranked(suite, labels)
    lines = ["| method X | method Y | cells | wins | ties | losses | mean difference X - Y "
             "(points) | interval over |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for x in [m for m in ranked if m in (*AGENT_LABELS, PAPER_METHOD)]:
        for y in ranked:
            both = [t for t in names if (t, x) in stats and (t, y) in stats]
            if y == x or not both:
                continue
            diffs = [success_difference(stats[(t, x)], stats[(t, y)]) for t in both]
            res = compare_over_cells(diffs, cell_generator(seed, "compare", x, y), SUITE_RESAMPLES)
            lines.append(f"| {x} | {y} | {len(both)} | {res.wins} | {res.ties} | {res.losses} | "
                         f"{_points(res.mean)} | {OVER_LABELS[res.mean.over]} |")  # fmt: skip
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
    blind = [*probes, *(m for m in labels if m.endswith(BLANKED_SUFFIX))]
    verdicts = []
    for (f, lv), n in centre.items():
        scores = {b: stats[(n, b)]["success"].value for b in blind if (n, b) in stats}
        if lv == "easy" or not scores:
            continue
        best = max(scores, key=scores.__getitem__)
        v = scores[best]
        verdict = "tests perception" if v <= PROBE_LIMIT else "does NOT test perception"
        verdicts.append(f"{f} {lv}: {100 * v:.0f}% by {best} ({verdict})")
    text = ["", *lines]
    if verdicts:
        text += [
            "",
            f"Blind rows ({', '.join(probes)} and the agents with the sonar blanked) from medium "
            f"up, at {CENTRE_REGIME}, the best of them per cell (a level tests perception when "
            f"no blind row solves more than {100 * PROBE_LIMIT:.0f}% of its scenes within "
            f"{HEADLINE_RADIUS:g} m): " + "; ".join(verdicts) + ".",
        ]
    return text


def _still_ratio(suite: Suite, cell: SuiteCell, scenes: dict) -> tuple[str, str]:
    """The reference's time in ``cell`` over its time in still water on the same scenes (a
    seed's geometry is the same in every regime; paired by seed, on the scenes certified in
    both): the median ratio and the share of scenes where the current helps (ratio < 1)."""
    still = next((o for o in suite.cells if o.family == cell.family and o.level == cell.level
                  and o.regime == "still" and o.sensing == cell.sensing
                  and o.vehicle == cell.vehicle), None)  # fmt: skip
    if still is None or still.name not in scenes or cell.name not in scenes:
        return "-", "-"
    a, b = scenes[cell.name], scenes[still.name]
    both = [k for k in a.seeds if k in b.reference_time]
    if not both:
        return "-", "-"
    r = np.array([a.reference_time[k] / b.reference_time[k] for k in both])
    return f"{np.median(r):.3f}", f"{int((r < 1.0).sum())}/{len(r)}"


def _strong_current(suite: Suite, stats: dict, scenes: dict) -> list[str]:
    """Per current cell (level medium and the crossed current cells; exact sensing, paper
    vehicle): how far the reference is from the still-water straight-line time and from its own
    still-water time on the same scenes, and MPF-VS against MPF without velocity synthesis
    (paired by scene)."""
    lines = [
        "| cell | scenes | median abs(ref / straight - 1) | scenes >= 20% | median ref / "
        "ref(still) | scenes ref < ref(still) | interval over | mpf-vs success | mpf-no-vs "
        "success | mpf-vs - mpf-no-vs (points) | mpf-vs time / ref | mpf-no-vs time / ref |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in suite.cells:
        if c.sensing != "exact" or c.vehicle != "paper" or c.name not in scenes:
            continue
        if c.level != CENTRE_LEVEL and c.regime == CENTRE_REGIME:  # the level axis
            continue
        sc = scenes[c.name]
        d = np.array([abs(sc.reference_time[s] / sc.straight_time[s] - 1.0) for s in sc.seeds])
        if not len(d):
            continue
        row = [c.name, str(len(d)), f"{100 * np.median(d):.0f}%",
               f"{100 * np.mean(d >= STRONG_CURRENT_DIFFERENCE):.0f}%",
               *_still_ratio(suite, c, scenes)]  # fmt: skip
        vs, no_vs = (stats.get((c.name, m)) for m in ("mpf-vs", "mpf-no-vs"))
        row.append(_over(vs, no_vs))
        row += ["-" if s is None else _percent(s["success"]) for s in (vs, no_vs)]
        both = vs is not None and no_vs is not None
        row.append(_points(success_difference(vs, no_vs)) if both else "-")
        row += ["-" if s is None else format_estimate(s["time_ratio"], 3) for s in (vs, no_vs)]
        lines.append("| " + " | ".join(row) + " |")
    return lines


def _gap(suite: Suite, stats: dict) -> list[str]:
    """Train-vs-test success of the agent rows: train success minus test success, its interval
    a two-level bootstrap of the difference, paired by training seed (the same runs play both)
    and unpaired at the scene level (train and test scenes differ, each drawn on its own)."""
    lines = ["| method | cell | train success | test success | gap (points) | interval over |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for c in suite.cells:
        for m in AGENT_LABELS:
            tr, te = stats.get((f"{c.name}{TRAIN_SUFFIX}", m)), stats.get((c.name, m))
            if tr is None or te is None:
                continue
            gap = newcombe_floor(success_difference(tr, te), tr, te)
            lines.append(
                f"| {m} | {c.name} | {_percent(tr['success'])} | {_percent(te['success'])} | "
                f"{_points(gap)} | {OVER_LABELS[gap.over]} |"
            )
    return lines if len(lines) > 2 else []


def _long_table(suite: Suite, stats: dict, scenes: dict, labels: Sequence[str]) -> list[str]:
    others = [r for r in RADIUS_SUCCESS if r != HEADLINE_RADIUS]
    head = ["cell", "method", "n_runs", "scenes (dropped)", "interval over",
            f"success (<= {HEADLINE_RADIUS:g} m)", *(f"<= {r:g} m" for r in others),
            "collision", "time / ref", "min clear (m)"]  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in suite.cells:
        for m in labels:
            s = stats.get((c.name, m))
            if s is None:
                continue
            sc = scenes[c.name]
            lines.append(
                f"| {c.name} | {m} | {s['n_seeds']} | {len(sc.seeds)} ({len(sc.dropped)}) | "
                f"{_over(s)} | {_cell_text(s)} | "
                + "".join(f"{_percent(s['radii'][r])} | " for r in others)
                + f"{100 * s['collision']:.0f}% | {format_estimate(s['time_ratio'], 3)} | "
                f"{format_estimate(s['min_clearance'], 2)} |"
            )
    return lines


def _legend(suite: Suite, scenes: dict) -> str:
    kept = sum(len(s.seeds) for s in scenes.values())
    dropped = sum(len(s.dropped) for s in scenes.values())
    distinct = len({s.scene_hash[k] for s in scenes.values() for k in s.seeds})
    n = suite.test_scenes
    return (
        f"Suite `{suite.name}`: {len(suite.cells)} cells (family x level x current regime x "
        f"sensing x vehicle), the first {suite.test_scenes} test scenes of each, of which "
        f"{kept} cell-scenes are certified by the time-optimal reference and played "
        f"({distinct} distinct scenes by their hash: a sensing or vehicle cell replays its "
        f"centre cell's scenes); {dropped} uncertified (the reference found no path) are "
        f"dropped. **Success is judged within {HEADLINE_RADIUS:g} m of the goal** (the swept "
        "path's first passage within that radius before any collision, within the time limit; "
        f"the suites' headline radius); the paper's {PAPER_RADIUS:g} m and the other radii stand "
        "beside it in the long table, the CSV and the success-against-radius figure. Success is "
        "the mean over a cell's runs x "
        "scenes: an agent has one run per training seed, every seed playing the same scenes; a "
        "scripted planner is one run. [a, b] is a 95% percentile bootstrap, and each table's "
        "`interval over` column says what it resamples: **seeds x scenes** for an agent (each "
        "resample draws training seeds and, independently, scenes with replacement, one scene "
        "draw for every seed), **scenes** for a scripted planner, **cells** for a figure over "
        "cells (each cell's point estimate, the cells drawn with replacement). A success "
        "interval that reaches 0% or 100% is widened to hold the Wilson interval of the cell's "
        "scenes (successes: the sum over scenes of the runs' mean success on each): there a "
        f"bootstrap over {n} scenes sees only the rates its resamples show, and {n} scenes all "
        f"solved bound the rate only to >= {wilson_interval(n, n)[0]:.0%}, not to [100, 100]. "
        "time / ref: IQM over the episodes successful at the task's tolerance "
        f"({PAPER_RADIUS:g} m, the reference's own stop test) of travel time / the reference "
        "time of the same scene; min clear: IQM of the smallest clearance over all episodes; "
        "both with the same two-level bootstrap (resamples that draw no successful episode are "
        "left out of the time's interval)."
    )


def _report(
    suite: Suite,
    stats: dict,
    scenes: dict,
    labels: Sequence[str],
    figures: tuple[Path | None, Path | None],
) -> str:
    """``suites.md``; ``figures``: the profile and the success-against-radius figure (or None)."""
    figure, radius_figure = figures
    counted = _counted(stats)
    md = ["# Benchmark suites", "", _legend(suite, scenes), ""]
    md += _findings(suite, stats, scenes, labels)
    md += _axis_tables(suite, stats, labels)
    md += ["", "### Aggregates over all cells (success)", "",
           "IQM, mean and optimality gap (1 - mean) over the cells of each cell's success point "
           "estimate; [a, b] a 95% bootstrap over cells. A map-mode or blind row in a sensing "
           "cell (`= centre`: the same input as in its exact-sonar cell of the same level, so the "
           "same episodes) is counted once, in that cell.", "",
           *_aggregates(suite, counted, labels)]  # fmt: skip
    comparisons = _comparisons(suite, counted, labels)
    if comparisons:
        md += ["", "### Wins, ties and losses (success, paired by scene)", "",
               "Per cell, the difference X - Y of success with a 95% bootstrap paired by scene "
               "(one scene draw for both methods, each method's training seeds drawn on their "
               "own): a win when the interval lies above 0, a loss when it lies below, a tie "
               "when it holds 0. The mean difference is over the cells both ran, its interval a "
               "95% bootstrap over cells (their point differences).", "",
               *comparisons]  # fmt: skip
    md += ["", f"### Calibration of the levels (success at {CENTRE_REGIME}, mean of the families)"]
    md += _calibration(suite, stats, labels)
    md += ["", "### Strong currents: reference vs still-water straight line, MPF-VS vs MPF-no-VS"]
    md += ["", *_strong_current(suite, stats, scenes)]
    ablation = _ablation_table(suite, stats)
    if ablation:
        md += ["", "### Velocity synthesis and the approach guard in current (ablation)", "",
               "Over the cells with a current (exact sensing, paper vehicle): per cell the "
               "success difference X - Y with a bootstrap paired by scene (win: its interval "
               "above 0), and the mean over cells with a bootstrap over cells. The approach "
               "guard (not in the paper) holds the heading while the goal lies inside the turning "
               "circle; without it a vehicle can orbit the goal.", "", *ablation]  # fmt: skip
    gap = _gap(suite, stats)
    if gap:
        md += ["", "### Generalisation gap of the agents (train scenes vs test scenes)", "",
               "Gap: train success minus test success; its 95% bootstrap pairs the training "
               "seeds (the same runs play both) and draws the train and the test scenes each on "
               "their own (they differ); where either rate's interval reaches 0% or 100%, it is "
               "widened to hold Newcombe's interval of the two scene-level Wilson intervals (so "
               "two rates at 100% do not read as a certain zero gap).", "", *gap]  # fmt: skip
    else:
        md += ["", f"No suite agents under `{SUITE_MODELS}/` yet: no PPO, blanked-sonar or "
               "generalisation-gap rows."]  # fmt: skip
    if figure is not None:
        md += ["", f"![suites_profile](figures/{figure.name})"]
    if radius_figure is not None:
        md += ["", "### Success against goal radius", "",
               f"![suites_radius](figures/{radius_figure.name})"]  # fmt: skip
    md += ["", "### Every cell", "", *_long_table(suite, stats, scenes, labels)]
    return "\n".join(md) + "\n"


def _centre_cell(suite: Suite, family: str, level: str) -> SuiteCell | None:
    return next((c for c in suite.cells if c.family == family and c.level == level
                 and c.regime == CENTRE_REGIME and c.sensing == "exact"
                 and c.vehicle == "paper"), None)  # fmt: skip


def _leaders(suite: Suite, stats: dict, labels: Sequence[str], seed: int) -> list[str]:
    """Per family, the method with the highest mean success over the family's test cells (among
    those that ran all of them), against the runner-up, paired by scene."""
    out = []
    ranked = _ranked(suite, labels)
    for family in sorted({c.family for c in suite.cells}):
        names = [c.name for c in suite.cells if c.family == family and c.sensing == "exact"]
        scores = {m: [stats[(n, m)]["success"].value for n in names] for m in ranked
                  if all((n, m) in stats for n in names)}  # fmt: skip
        if not scores:
            continue
        order = sorted(scores, key=lambda m: -float(np.mean(scores[m])))
        rng = cell_generator(seed, "leader", family)
        means = {m: cells_bootstrap(scores[m], np.mean, rng, SUITE_RESAMPLES) for m in order[:2]}
        text = (f"**{family}** ({len(names)} cells of exact sensing): {order[0]} leads with a "
                f"mean of {_percent(means[order[0]])}")  # fmt: skip
        if len(order) > 1:
            a, b = order[:2]
            diffs = [success_difference(stats[(n, a)], stats[(n, b)]) for n in names]
            res = compare_over_cells(diffs, rng, SUITE_RESAMPLES)
            text += (
                f"; next {b} at {_percent(means[b])}; {a} - {b}: {res.wins} wins, "
                f"{res.ties} ties, {res.losses} losses, mean {_points(res.mean)} points"
            )
        out.append(text + ".")
    return out


#: The pairs of the current ablation (X, Y, what X - Y measures): velocity synthesis with and
#: without the approach guard, and the guard itself.
CURRENT_ABLATION = (
    ("mpf-vs", "mpf-no-vs", "velocity synthesis"),
    ("mpf-vs-no-guard", "mpf-no-vs-no-guard", "velocity synthesis without the approach guard"),
    ("mpf-vs", "mpf-vs-no-guard", "the approach guard (with synthesis)"),
    ("mpf-no-vs", "mpf-no-vs-no-guard", "the approach guard (without synthesis)"),
)


def _current_ablation(suite: Suite, stats: dict, seed: int) -> list[tuple[str, str, str, str]]:
    """Each pair of :data:`CURRENT_ABLATION` over the cells with a current (exact sensing, paper
    vehicle), paired by scene, within the headline radius and the paper's: ``(X - Y, what, cells,
    text)`` rows, the text "w wins, t ties, l losses, mean d [a, b] points"."""
    out = []
    for x, y, what in CURRENT_ABLATION:
        names = [c.name for c in suite.cells if c.regime != "still" and c.sensing == "exact"
                 and c.vehicle == "paper" and (c.name, x) in stats
                 and (c.name, y) in stats]  # fmt: skip
        if not names:
            continue
        parts = []
        for radius in (HEADLINE_RADIUS, PAPER_RADIUS):
            diffs = [success_difference(stats[(n, x)], stats[(n, y)], radius) for n in names]
            rng = cell_generator(seed, "current", x, y, str(radius))
            res = compare_over_cells(diffs, rng, SUITE_RESAMPLES)
            parts.append(f"within {radius:g} m {res.wins} wins, {res.ties} ties, {res.losses} "
                         f"losses, mean {_points(res.mean)} points")  # fmt: skip
        out.append((f"{x} - {y}", what, str(len(names)), "; ".join(parts)))
    return out


def _ablation_table(suite: Suite, stats: dict, seed: int = 0) -> list[str]:
    rows = _current_ablation(suite, stats, seed)
    lines = ["| X - Y | measures | cells | paired by scene, over cells |", "|---|---|---|---|"]
    return lines + [f"| {' | '.join(r)} |" for r in rows] if rows else []


def _synthesis_in_current(suite: Suite, stats: dict, seed: int) -> str:
    """The current ablation's first two pairs (synthesis with and without the guard), as one
    finding."""
    rows = {r[0]: r for r in _current_ablation(suite, stats, seed)}
    parts = [f"{k}, {rows[k][3]}" for k in ("mpf-vs - mpf-no-vs",
             "mpf-vs-no-guard - mpf-no-vs-no-guard") if k in rows]  # fmt: skip
    if not parts:
        return ""
    cells = rows.get("mpf-vs - mpf-no-vs", next(iter(rows.values())))[2]
    return (f"**Velocity synthesis in current** ({cells} cells with a current): "
            + " | ".join(parts) + ".")  # fmt: skip


def _helping_current(suite: Suite, stats: dict, scenes: dict, labels: Sequence[str]) -> list[str]:
    """Per cell of a regime whose current flows with the route (``along_route``; exact sensing,
    paper vehicle): how much the current speeds the reference (its median time over its
    still-water time on the same scenes), the best ranked row there, and velocity synthesis
    against none (paired by scene)."""
    out = []
    for c in suite.cells:
        if not REGIMES[c.regime].along_route or c.sensing != "exact" or c.vehicle != "paper":
            continue
        ratio, helped = _still_ratio(suite, c, scenes)
        own = {m: stats[(c.name, m)]["success"] for m in _ranked(suite, labels)
               if (c.name, m) in stats}  # fmt: skip
        if ratio == "-" or not own:
            continue
        best = max(own, key=lambda m: own[m].value)
        text = (f"**{c.family} {c.level} in {c.regime}** (the current helps): the reference "
                f"takes a median {ratio} of its still-water time on the same scenes (faster on "
                f"{helped}); the best method, {best}, solves {_percent(own[best])}")  # fmt: skip
        vs, no_vs = (stats.get((c.name, m)) for m in ("mpf-vs", "mpf-no-vs"))
        if vs is not None and no_vs is not None:
            text += (f"; mpf-vs - mpf-no-vs {_points(success_difference(vs, no_vs))} points, "
                     f"time to the {PAPER_RADIUS:g} m stop / ref "
                     f"{format_estimate(vs['time_ratio'], 2)} against "
                     f"{format_estimate(no_vs['time_ratio'], 2)}")  # fmt: skip
        out.append(text + ".")
    return out


def _perception_at_hard(suite: Suite, stats: dict, labels: Sequence[str]) -> list[str]:
    """Per family's hard centre cell: the best blind row (probes, sonar-blanked agents) against
    the best sighted method."""
    probes = {m.label for m in suite.methods if m.probe}
    blind = [m for m in labels if m in probes or m.endswith(BLANKED_SUFFIX)]
    out = []
    for family in sorted({c.family for c in suite.cells}):
        cell = _centre_cell(suite, family, "hard")
        if cell is None:
            continue
        seen = {m: stats[(cell.name, m)]["success"] for m in _ranked(suite, labels)
                if (cell.name, m) in stats}  # fmt: skip
        dark = {m: stats[(cell.name, m)]["success"] for m in blind if (cell.name, m) in stats}
        if not seen or not dark:
            continue
        b = max(dark, key=lambda m: dark[m].value)
        a = max(seen, key=lambda m: seen[m].value)
        needs = "needs perception" if dark[b].value <= PROBE_LIMIT else "can be passed blind"
        out.append(f"**{family} hard** {needs}: the best blind row, {b}, solves "
                   f"{_percent(dark[b])}; the best method, {a}, {_percent(seen[a])}.")  # fmt: skip
    return out


def _sensing_at_hard(suite: Suite, stats: dict, labels: Sequence[str]) -> list[str]:
    """Per crossed cell (a level other than the centre's under a sensing regime): the best
    row whose input the sonar regime changes, against the same row with the exact sonar."""
    out = []
    for cell in suite.cells:
        base = _centre_cell(suite, cell.family, cell.level)
        if cell.sensing == "exact" or cell.level == CENTRE_LEVEL or base is None:
            continue
        own = [m for m in _ranked(suite, labels) if (cell.name, m) in stats]
        rows = {m: stats[(cell.name, m)] for m in own if not stats[(cell.name, m)].get("as_centre")}
        if not rows:
            continue
        m = max(rows, key=lambda k: rows[k]["success"].value)
        exact = stats.get((base.name, m))
        out.append(f"**{cell.family} {cell.level} with the {cell.sensing} sonar**: the best row "
                   f"that reads the sonar, {m}, solves {_percent(rows[m]['success'])} (with "
                   f"the exact sonar {_percent(exact['success']) if exact else '-'}).")  # fmt: skip
    return out


def _findings(
    suite: Suite, stats: dict, scenes: dict, labels: Sequence[str], seed: int = 0
) -> list[str]:
    """The suite's answers, generated from its tables: which method leads each family, whether
    velocity synthesis helps in current, what a helping current gives, whether each family's
    hard level needs perception, and what its crossed cell's sensing costs (all at the headline
    radius; intervals as their tables say)."""
    lines = [
        f"What the tables show, within {HEADLINE_RADIUS:g} m (generated from them; [a, b] "
        "over cells for means over cells, over seeds x scenes or scenes for one cell):",
        "",
    ]
    items = [*_leaders(suite, stats, labels, seed), _synthesis_in_current(suite, stats, seed),
             *_helping_current(suite, stats, scenes, labels),
             *_perception_at_hard(suite, stats, labels),
             *_sensing_at_hard(suite, stats, labels)]  # fmt: skip
    return lines + [f"- {t}" for t in items if t]


def _readme_block(suite: Suite, stats: dict, scenes: dict, labels: Sequence[str]) -> str:
    md = [f"#### Suite `{suite.name}`: findings, success by level ({CENTRE_REGIME}), aggregates"]
    md += ["", *_findings(suite, stats, scenes, labels)]
    centre = [c for c in suite.cells if c.sensing == "exact" and c.vehicle == "paper"]
    levels = [(f"{c.family} {c.level}", c) for c in centre if c.regime == CENTRE_REGIME]
    md += ["", *_pivot(stats, labels, levels)]
    md += ["", *_aggregates(suite, _counted(stats), labels)]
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
                row.update(method=m, n_runs=s["n_seeds"], n_scenes=s["n_scenes"],
                           n_episodes=s["n_episodes"], interval_over=s["interval"],
                           collision=round(s["collision"], 6))  # fmt: skip
                row["headline_radius"] = HEADLINE_RADIUS
                ests = {key: s[key] for key in ("success", "time_ratio", "min_clearance")}
                ests.update({RADIUS_SUCCESS[r]: est for r, est in s["radii"].items()})
                for key, est in ests.items():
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
