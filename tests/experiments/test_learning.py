"""Sample-efficiency curves, steps to 90% with censored seeds, the algorithm table, and the
readers of training run folders and exported agents (``auvbench.experiments.learning``)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as sps

from auvbench.envs import EVAL_SEEDS
from auvbench.experiments import learning
from auvbench.experiments.learning import LearningRun
from auvbench.experiments.tables import Cell, build_tables, load_cells, summarise

GOLDEN = Path(__file__).parent / "golden"


def run(
    seed: int,
    success,
    *,
    algo: str = "sac",
    task: str = "GNRON",
    budget: int = 100_000,
    every: int = 20_000,
    early: bool = False,
    seconds: float | None = 10.0,
) -> LearningRun:
    """A hand-made run evaluated every ``every`` steps."""
    steps = every * np.arange(1, len(success) + 1)
    return LearningRun(
        task, algo, seed, steps, np.array(success, float), budget, int(steps[-1]), early, seconds
    )


def test_success_is_held_after_the_last_evaluation_and_zero_before_the_first() -> None:
    r = run(0, [0.2, 1.0, 1.0], early=True)  # stopped early at 60k of 100k
    got = learning.success_at(r, np.array([10_000, 20_000, 39_999, 40_000, 100_000]))
    assert got.tolist() == [0.0, 0.2, 0.2, 1.0, 1.0]


def test_steps_to_threshold_is_the_first_evaluation_at_90_percent() -> None:
    assert learning.steps_to_threshold(run(0, [0.5, 0.85, 0.9, 0.7, 1.0])) == 60_000
    assert learning.steps_to_threshold(run(0, [0.5, 0.85, 0.89, 0.7, 0.8])) is None
    assert learning.steps_to_threshold(run(0, [0.5, 0.85, 0.89, 0.95]), threshold=0.95) == 80_000


def test_curve_is_the_iqm_over_seeds_with_a_band_over_seeds() -> None:
    # 5 seeds; IQM over 5 = mean of the middle 3 (trim_mean 0.25 trims one at each end)
    curves = [[0.0, 0.5, 1.0], [0.1, 0.6, 0.9], [0.2, 0.2, 0.2], [0.3, 0.9, 1.0], [0.4, 1.0]]
    runs = [run(s, c) for s, c in enumerate(curves)]
    ((key, curve),) = learning.sample_efficiency(runs).items()
    assert key == ("GNRON", "sac") and curve.steps.tolist() == [20_000, 40_000, 60_000]
    # seed 4 stopped after 40k: held at 1.0 at 60k
    assert curve.per_seed[:, 2].tolist() == [1.0, 0.9, 0.2, 1.0, 1.0]
    assert curve.iqm[0] == pytest.approx(0.2)  # middle three of 0..0.4
    assert curve.iqm[2] == pytest.approx(np.mean([0.9, 1.0, 1.0]))
    for j in range(3):
        assert curve.iqm[j] == pytest.approx(sps.trim_mean(curve.per_seed[:, j], 0.25))
        assert curve.per_seed[:, j].min() <= curve.low[j] <= curve.iqm[j] <= curve.high[j]
        assert curve.high[j] <= curve.per_seed[:, j].max()
    assert curve.low[0] < curve.high[0]  # seeds differ: a real interval
    one = learning.sample_efficiency([run(0, [0.1, 0.5])])["GNRON", "sac"]
    assert np.isnan(one.low).all() and one.iqm.tolist() == [0.1, 0.5]  # one seed: no interval


def test_steps_to_90_all_seeds_reaching() -> None:
    # reach at 20k, 40k, 60k, 80k, 100k: IQM = mean(40k, 60k, 80k) = 60k
    runs = [run(s, [0.0] * s + [0.95]) for s in range(5)]
    est = learning.steps_estimate(runs)
    assert est.n_reached == 5 and est.estimate.value == pytest.approx(60_000)
    assert 20_000 <= est.estimate.low < 60_000 < est.estimate.high <= 100_000
    assert learning.format_steps(est) == (
        f"60k [{est.estimate.low / 1e3:.0f}k, {est.estimate.high / 1e3:.0f}k]"
    )


def test_a_seed_that_never_reaches_90_is_censored_beyond_the_budget() -> None:
    reach = [run(s, [0.0] * s + [0.95]) for s in range(4)]  # 20k, 40k, 60k, 80k
    never = run(4, [0.5, 0.6, 0.7, 0.8, 0.8])
    est = learning.steps_estimate([*reach, never])
    # one censored seed of 5 is trimmed by the IQM: mean(40k, 60k, 80k)
    assert est.n_reached == 4 and est.estimate.value == pytest.approx(60_000)
    # a resample drawing it twice (26% of them) puts it in the middle: upper bound not reached
    assert est.reached(est.estimate.low) and not est.reached(est.estimate.high)
    text = learning.format_steps(est)
    assert text.startswith("60k [") and text.endswith(", > 100k]")
    # two censored seeds of 5: the IQM itself is not reached
    two = learning.steps_estimate([*reach[:3], never, run(5, [0.1])])
    assert two.n_reached == 3 and not two.reached(two.estimate.value)
    assert learning.format_steps(two) == "not reached (> 100k)"
    # all censored
    none = learning.steps_estimate([run(s, [0.1, 0.2]) for s in range(3)])
    assert none.n_reached == 0 and learning.format_steps(none) == "not reached (> 100k)"


def test_runs_of_one_comparison_must_share_one_budget_and_seeds_are_unique() -> None:
    with pytest.raises(ValueError, match="GNRON/sac: total_timesteps"):
        learning.group_runs([run(0, [0.1]), run(1, [0.1], budget=200_000)])
    with pytest.raises(ValueError, match="GNRON/sac: seed"):
        learning.group_runs([run(0, [0.1]), run(0, [0.2])])
    groups = learning.group_runs(
        [
            run(1, [0.1], algo="td3"),
            run(0, [0.1], algo="ppo"),
            run(2, [0.1], algo="sac"),
            run(0, [0.1], algo="sac"),
        ]
    )
    assert list(groups) == [("GNRON", "ppo"), ("GNRON", "sac"), ("GNRON", "td3")]
    assert [r.seed for r in groups["GNRON", "sac"]] == [0, 2]
    with pytest.raises(ValueError, match="timesteps: not increasing"):
        LearningRun("GNRON", "sac", 0, np.array([2, 1]), np.array([0.0, 0.0]), 10, 2, False)


def test_algorithm_table_success_and_time_ratio_equal_the_main_tables(tmp_path: Path) -> None:
    """The evaluation columns come from the same cells as the main tables (golden runs: ppo's
    two runs at 50% and 100% -> 75% [50, 100]); mpf-vs stands in for the reference."""
    cells = load_cells(GOLDEN / "runs")
    ref = cells.pop(("GNRON", "mpf-vs"))
    cells["GNRON", "reference"] = Cell("GNRON", "reference", ref.runs, ref.records)
    runs = [run(0, [0.5, 0.9], algo="ppo"), run(1, [0.95, 1.0], algo="ppo", early=True)]
    rows = learning.algorithm_rows(runs, cells)
    (row,) = rows
    assert (row["n_seeds"], row["n_episodes"]) == (2, 2)  # runs x episodes per run
    s = row["success"]
    assert (s.value, s.low, s.high) == (0.75, 0.5, 1.0)
    fresh = load_cells(GOLDEN / "runs")
    fresh["GNRON", "reference"] = Cell("GNRON", "reference", ref.runs, ref.records)
    build_tables(fresh, ["GNRON"], ["ppo", "reference"], "x")  # fills time_ratio as reproduce
    want = summarise(fresh["GNRON", "ppo"])["time_ratio"]
    assert row["time_ratio"] == want and np.isfinite(want.value)
    table = learning.algorithm_table(rows)
    assert "| GNRON | ppo | 2 | 75% [50, 100] |" in table
    # seeds reach 90% at 40k and 20k: IQM of two = their mean
    assert "| 30k [20k, 40k] | 2/2 |" in table
    text = learning.algorithm_csv(rows)
    assert text.splitlines()[1].startswith("GNRON,ppo,2,2,0.75,0.5,1.0,")
    assert ",30000,20000,40000,True,2,100000," in text
    # no evaluation yet: those columns empty, the training columns still there
    bare = learning.algorithm_table(learning.algorithm_rows(runs))
    assert "| GNRON | ppo | 2 | - | - | 30k [20k, 40k] | 2/2 |" in bare
    # the algorithms without agents are named, not silently left out
    assert (
        "Not in this table yet (no agents under `models/algorithms/`): recurrentppo, sac, td3."
        in bare
    )


def test_same_seed_same_table_and_curves() -> None:
    runs = [run(s, np.clip(np.linspace(0.1 * s, 1.0, 5), 0, 1)) for s in range(5)]
    a = learning.algorithm_table(learning.algorithm_rows(runs, seed=3))
    assert a == learning.algorithm_table(learning.algorithm_rows(runs, seed=3))
    c1, c2 = learning.sample_efficiency(runs, 3), learning.sample_efficiency(runs, 3)
    assert np.array_equal(c1["GNRON", "sac"].low, c2["GNRON", "sac"].low)


def test_figure_has_one_line_per_algorithm(tmp_path: Path) -> None:
    from matplotlib.image import imread

    runs = [run(s, [0.1 * s, 0.5, 1.0], algo=a) for a in ("ppo", "td3") for s in range(3)]
    curves = learning.sample_efficiency(runs)
    out = learning.sample_efficiency_figure(curves, "GNRON", tmp_path / "f" / "se.png")
    img = imread(out)
    assert img.shape[0] > 300 and img.std() > 0.05
    assert learning.sample_efficiency_figure(curves, "UTrap", tmp_path / "u.png") is None


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, dict]:
    """A quick PPO run of a sweep spec, trained once for the reader and export tests."""
    import torch

    from auvbench.agents.export import run_train_job
    from auvbench.agents.train_job import train_dir, train_spec

    torch.set_num_threads(1)
    runs = tmp_path_factory.mktemp("runs")
    spec = train_spec(
        "GNRON", 0, quick=True, vec="native", overrides={"net_arch": {"pi": [8], "vf": [8]}}
    )
    run_train_job(spec, str(runs), ["test"])
    return runs, train_dir(runs, spec), spec


def test_run_folder_and_exported_agent_read_the_same(trained, tmp_path: Path) -> None:
    runs, run_dir, spec = trained
    from_run = learning.read_learning_run(run_dir)
    assert (from_run.task, from_run.algo, from_run.seed, from_run.budget) == (
        "GNRON",
        "ppo",
        0,
        1024,
    )
    assert from_run.timesteps.tolist() == [512, 1024] and from_run.trained == 1024
    (dest,) = learning.export_sweep_agents(runs, [spec], tmp_path / "models")
    assert dest == tmp_path / "models" / "GNRON" / "ppo" / "seed0"
    from_agent = learning.read_learning_run(dest)
    assert np.array_equal(from_agent.timesteps, from_run.timesteps)
    assert np.array_equal(from_agent.success, from_run.success)
    assert (from_agent.algo, from_agent.budget, from_agent.trained, from_agent.seconds) == (
        from_run.algo,
        from_run.budget,
        from_run.trained,
        from_run.seconds,
    )
    assert learning.algorithm_agents(tmp_path / "models") == {("GNRON", "ppo"): {0: dest}}
    (job,) = learning.algorithm_specs(tmp_path / "models", ["GNRON"], [1, 2])
    assert (job["label"], job["seed"], job["episodes"], job["params"]["model"]) == (
        "ppo",
        0,
        [1, 2],
        str(dest),
    )
    assert learning.algorithm_specs(tmp_path / "models", ["UTrap"], [1]) == []
    with pytest.raises(FileNotFoundError, match="neither a training run"):
        learning.read_learning_run(tmp_path)
    unfinished = tmp_path / "unfinished"
    shutil.copytree(run_dir, unfinished)
    rec = (unfinished / "run.json").read_text().replace('"finished": true', '"finished": false')
    (unfinished / "run.json").write_text(rec)
    with pytest.raises(ValueError, match="has not finished"):
        learning.read_learning_run(unfinished)


def test_reproduce_evaluates_the_comparison_agents_and_builds_their_table(
    trained, tmp_path: Path
) -> None:
    """An agent under models/algorithms/ gets an evaluation job in reproduce's graph; its table
    row's success is evaluate()'s on the same episodes (oracle), the figure and the README block
    are written, and a rerun reuses the evaluation and writes the same table."""
    import auvbench
    from auvbench.agents import AgentPlanner
    from auvbench.experiments.reproduce import ReproduceConfig, reproduce

    runs, _, spec = trained
    models = tmp_path / "models"
    (dest,) = learning.export_sweep_agents(runs, [spec], models / "algorithms")
    readme = tmp_path / "README.md"
    readme.write_text("x\n<!-- results:start -->\nold\n<!-- results:end -->\ny\n")
    cfg = ReproduceConfig(
        out=tmp_path / "results",
        runs=tmp_path / "runs",
        models=models,
        tasks=("GNRON",),
        planners=("reference",),
        episodes=3,
        progress=False,
        readme=readme,
    )
    first = reproduce(cfg)
    md = (tmp_path / "results" / "algorithms.md").read_text()
    rows = auvbench.evaluate(AgentPlanner(dest), "auvbench/GNRON-v0", seeds=EVAL_SEEDS[:3])
    want = 100 * np.mean([r["success"] for r in rows])
    assert f"| GNRON | ppo | 1 | {want:.0f}% [" in md and "]† |" in md  # one seed: episodes
    assert "| 0/1 |" in md  # a 1024-step run never reaches 90%
    assert (tmp_path / "results" / "figures" / "sample_efficiency_GNRON.png").is_file()
    assert md.strip() in readme.read_text() and "old" not in readme.read_text()
    assert first["evaluate_jobs_run"] == 4  # reference x 3 conditions + the agent
    again = reproduce(cfg)
    assert again["evaluate_jobs_run"] == 0
    assert (tmp_path / "results" / "algorithms.md").read_text() == md
