"""The performance-profile figure draws the run-score distributions and their bands."""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from auvbench.experiments.profile_figure import method_styles, plot_performance_profiles
from auvbench.experiments.stats import performance_profiles


def test_profile_figure_draws_each_method_and_saves(tmp_path: Path) -> None:
    scores = {
        "ppo": np.array([[1.0, 0.9], [1.0, 0.2], [0.07, 1.0]]),  # three runs: a band
        "mpf-vs": np.array([[1.0, 0.5]]),  # one run: no band
    }
    taus = np.linspace(0, 1, 21)
    out = tmp_path / "figures" / "profile.png"
    fig = plot_performance_profiles(scores, taus, out, rng=0, n_resamples=500)
    try:
        ax = fig.axes[0]
        lines = {line.get_label(): line for line in ax.get_lines()}
        assert set(lines) == {"ppo", "mpf-vs"}
        # mpf-vs: scores 1.0 and 0.5 -> 1 below tau 0.5, 0.5 up to 1.0, 0 at 1.0
        y = lines["mpf-vs"].get_ydata()
        assert y[0] == 1.0 and y[10] == 0.5 and y[-1] == 0.0
        expected = performance_profiles(scores, taus, rng=0, n_resamples=500)
        np.testing.assert_array_equal(lines["ppo"].get_ydata(), expected["ppo"].fraction)
        assert len(ax.collections) == 1  # the band of the method with several runs only
        assert out.is_file() and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert not list(out.parent.glob(".*tmp*"))  # written through a temporary name
    finally:
        plt.close(fig)


def test_profile_figure_takes_run_scores_per_task() -> None:
    """Tasks with different numbers of runs (tables.score_columns' shape) and default taus."""
    scores = {"a": [np.array([0.2, 0.9, 1.0]), np.array([0.5])], "b": np.array([[0.0, 1.0]])}
    fig = plot_performance_profiles(scores, rng=1, n_resamples=200)
    try:
        lines = {line.get_label(): line for line in fig.axes[0].get_lines()}
        taus = lines["a"].get_xdata()
        assert taus[0] == 0.0 and taus[-1] == 1.0 and len(taus) == 101
        assert lines["a"].get_ydata()[0] == 1.0  # all four run scores exceed tau = 0
    finally:
        plt.close(fig)


def test_every_method_gets_its_own_colour_and_marker() -> None:
    names = [f"m{k}" for k in range(20)]
    styles = method_styles(names)
    assert len({s["color"] for s in styles.values()}) == 20
    assert len({s["marker"] for s in styles.values()}) == 20
    # beyond 20 the (colour, marker) pairs stay distinct
    many = method_styles([f"m{k}" for k in range(60)])
    assert len({(s["color"], s["marker"]) for s in many.values()}) == 60
    # a figure's lines carry them (the profile's first two methods: apf and sac-200k once
    # shared a colour)
    fig = plot_performance_profiles({"apf": np.ones((2, 3)), "sac-200k": np.zeros((2, 3))}, rng=0)
    lines = fig.axes[0].get_lines()
    assert lines[0].get_color() != lines[1].get_color()
    assert lines[0].get_marker() != lines[1].get_marker()
    plt.close(fig)
