"""Performance-profile figure (rliable's ``plot_performance_profiles``, in plain matplotlib):
for each method, the fraction of its runs x tasks that score above tau, with the pointwise 95%
stratified-bootstrap band over runs from :func:`auvbench.experiments.stats.performance_profiles`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from auvbench.experiments.stats import (  # noqa: E402
    N_RESAMPLES,
    RandomLike,
    Scores,
    performance_profiles,
    task_columns,
)
from auvbench.records import atomic_file  # noqa: E402

#: Markers of :func:`method_styles`, one per method in turn (with a colour of its own).
MARKERS = ("o", "s", "^", "v", "D", "P", "X", "<", ">", "*", "h", "p", "d", "8", "H", "1", "2",
           "3", "4", "+")  # fmt: skip


def method_styles(names: list[str] | tuple[str, ...]) -> dict[str, dict[str, str]]:
    """A distinct colour and a distinct marker for each method, in the order given: matplotlib's
    ``tab20`` colours (20 distinct, the default cycle's ten first, then their light shades) and
    :data:`MARKERS`. Beyond 20 methods the pairs stay distinct (the markers shift by one per
    round of colours), the colours alone do not.

    :return: ``name -> {"color": hex, "marker": str}``, for ``plot(..., **style)``.
    """
    cmap = plt.get_cmap("tab20")
    order = [*range(0, 20, 2), *range(1, 20, 2)]  # the strong shades first
    styles = {}
    for i, name in enumerate(names):
        colour = matplotlib.colors.to_hex(cmap(order[i % 20]))
        styles[name] = {"color": colour, "marker": MARKERS[(i + i // 20) % len(MARKERS)]}
    return styles


def plot_performance_profiles(
    score_dict: Mapping[str, Scores],
    taus: np.ndarray | None = None,
    out: str | Path | None = None,
    rng: RandomLike = None,
    xlabel: str = "run score tau (success rate)",
    title: str | None = None,
    n_resamples: int = N_RESAMPLES,
) -> Figure:
    """Draw (and optionally save) the run-score distributions of several methods.

    :param score_dict: method -> ``(n_runs, n_tasks)`` run scores (a run's mean over the episodes
        of each task's split), or run scores per task (e.g. ``tables.score_columns``).
    :param taus: thresholds (default: 101 points over the observed range of scores).
    :param out: where to save (written atomically; the suffix picks the format); ``None``: not
        saved.
    :param rng: generator or seed of the bootstrap bands (same seed, same figure).
    :param xlabel: label of the threshold axis.
    :param title: axes title.
    :return: the figure (the caller closes it with ``plt.close(fig)``).
    """
    if taus is None:
        allv = np.concatenate([c for s in score_dict.values() for c in task_columns(s)])
        lo, hi = (0.0, 1.0) if allv.size == 0 else (min(0.0, allv.min()), max(1.0, allv.max()))
        taus = np.linspace(lo, hi, 101)
    profiles = performance_profiles(score_dict, taus, rng, n_resamples)
    styles = method_styles(list(profiles))
    fig, ax = plt.subplots(figsize=(4.8, 3.4))
    for name, p in profiles.items():
        every = max(1, len(p.taus) // 8)
        (line,) = ax.plot(p.taus, p.fraction, lw=1.6, label=name, ms=4, markevery=every,
                          **styles[name])  # fmt: skip
        if np.isfinite(p.low).all():
            ax.fill_between(p.taus, p.low, p.high, color=line.get_color(), alpha=0.18, lw=0)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("fraction of runs x tasks with score > tau")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    if title:
        ax.set_title(title)
    fig.tight_layout()
    if out is not None:
        with atomic_file(out) as tmp:
            fig.savefig(tmp, dpi=110)
    return fig
