"""Golden and error tests of the tables built from run folders."""

import shutil
from pathlib import Path

import pytest

from auvbench.experiments.runs import RunDataError
from auvbench.experiments.tables import build_tables, load_cells

GOLDEN = Path(__file__).parent / "golden"


def test_golden_markdown_and_csv() -> None:
    # Hand-checked: apf is one run of 4 episodes, 1 success -> Wilson [4.6%, 69.9%] over its
    # episodes, marked †. ppo is two runs, success rates 0.5 and 1.0: mean 0.75, and the run
    # bootstrap's resampled means are 0.5 (1/4), 0.75 (1/2), 1.0 (1/4) -> [50, 100]. Run
    # against run, ppo beats apf's 0.25 always (1.00 [1.00, 1.00]); against mpf-vs's 1.0 it
    # ties once and loses once: (0.5 + 0) / 2 = 0.25, resamples 0, 0.25, 0.5 -> [0.00, 0.50].
    md, csv_text = build_tables(
        load_cells(GOLDEN / "runs"), ["GNRON"], ["apf", "mpf-vs", "ppo"], "Golden"
    )
    assert md == (GOLDEN / "expected.md").read_text()
    assert csv_text == (GOLDEN / "expected.csv").read_text()
    assert "| apf | 25% [5, 70]† |" in md and "| ppo | 75% [50, 100] |" in md
    assert "apf: 1.00 [1.00, 1.00]; mpf-vs: 0.25 [0.00, 0.50]" in md
    assert "GNRON,ppo,2,4,runs,0.75,0.5,1.0," in csv_text
    # Success at 0.1, 0.25, 0.5 m (golden episodes: apf reaches them in 1, 2, 3 of its 4
    # episodes): Wilson 2/4 -> [15.0%, 85.0%], 3/4 -> [30.1%, 95.4%]; ppo's runs at 0.1 m are
    # 50% and 100%, as its success. Appended to the CSV, after the columns it had before.
    apf = "| apf | 1 | 4 | episodes† | 25% [5, 70] | 25% [5, 70] | 50% [15, 85] | 75% [30, 95] |"
    assert apf in md
    assert "| ppo | 2 | 4 | runs | 75% [50, 100] | 75% [50, 100] | 100% [100, 100] |" in md
    assert csv_text.splitlines()[0].endswith(
        "compute_us_per_step_high,success_10cm,success_10cm_low,success_10cm_high,success_25cm,"
        "success_25cm_low,success_25cm_high,success_50cm,success_50cm_low,success_50cm_high"
    )
    assert ",0.25,0.045587,0.699358,0.5,0.150039,0.849961,0.75,0.300642,0.954413\n" in csv_text


def test_corrupt_csv_names_the_file(tmp_path: Path) -> None:
    runs = tmp_path / "runs"
    shutil.copytree(GOLDEN / "runs", runs)
    bad = runs / "GNRON__apf__0" / "episodes.csv"
    lines = bad.read_text().splitlines()
    lines[2] = lines[2].replace(",0,", ",maybe,", 1)
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(RunDataError, match="GNRON__apf__0/episodes.csv:3"):
        load_cells(runs)
    bad.write_text("seed,success\n1,1\n")
    with pytest.raises(RunDataError, match="unexpected columns"):
        load_cells(runs)


def test_incomplete_runs_are_ignored(tmp_path: Path) -> None:
    runs = tmp_path / "runs"
    shutil.copytree(GOLDEN / "runs", runs)
    (runs / "GNRON__apf__0" / "done.json").unlink()
    cells = load_cells(runs)
    assert ("GNRON", "apf") not in cells and ("GNRON", "mpf-vs") in cells


def test_time_ratio_joins_the_reference_on_the_same_seed(tmp_path: Path) -> None:
    from auvbench.experiments.runs import read_episodes, write_run

    runs = tmp_path / "runs"
    shutil.copytree(GOLDEN / "runs", runs)
    ref = read_episodes(runs / "GNRON__mpf-vs__0" / "episodes.csv")
    for e in ref:
        e["travel_time"] = 10.0 if e["seed"] != 4 else 16.0
    ref[2]["success"] = False  # seed 3: no reference time, so no ratio
    write_run(runs, "GNRON__reference__0", ref, {})
    md, csv_text = build_tables(load_cells(runs), ["GNRON"], ["mpf-vs", "reference"], "R")
    # mpf-vs takes 20 s on seeds 1-4; reference 10, 10, -, 16 -> ratios 2, 2, 1.25: IQM of 3
    # values trims none, so 1.75
    mpf = next(line for line in md.splitlines() if line.startswith("| mpf-vs | 1 |"))
    assert "| 1.750 [" in mpf
    row = next(r for r in csv_text.splitlines() if r.startswith("GNRON,mpf-vs"))
    assert ",1.25," in row  # the smallest ratio, column time_ratio_min


def test_time_ratio_uses_the_reference_record_when_there_is_one(tmp_path: Path) -> None:
    import json

    from auvbench.experiments.runs import read_episodes, write_run

    runs = tmp_path / "runs"
    shutil.copytree(GOLDEN / "runs", runs)
    ref = read_episodes(runs / "GNRON__mpf-vs__0" / "episodes.csv")  # replays take 20 s
    records = {e["seed"]: {"time": 16.0, "success": True} for e in ref}
    write_run(runs, "GNRON__reference__0", ref, {}, records=records)
    saved = json.loads((runs / "GNRON__reference__0" / "records.json").read_text())
    assert saved["1"]["time"] == 16
    _, csv_text = build_tables(load_cells(runs), ["GNRON"], ["mpf-vs", "reference"], "R")
    for method in ("mpf-vs", "reference"):  # 20 s against the claimed 16 s
        row = next(r for r in csv_text.splitlines() if r.startswith(f"GNRON,{method},"))
        assert ",1.25," in row


def _runs_with_success(tmp_path: Path, method: str, rates: list[float], n: int) -> Path:
    """A runs folder with one run of ``method`` per rate, each of ``n`` GNRON episodes."""
    from auvbench.experiments.runs import read_episodes, write_run

    runs = tmp_path / "runs"
    template = read_episodes(GOLDEN / "runs" / "GNRON__mpf-vs__0" / "episodes.csv")[0]
    for seed, rate in enumerate(rates):
        k = round(rate * n)
        rows = [{**template, "seed": 1 + i, "success": i < k} for i in range(n)]
        write_run(runs, f"GNRON__{method}__{seed}", rows, {})
    return runs


def test_the_interval_widens_when_seeds_disagree(tmp_path: Path) -> None:
    """The 100/100/7 case of issue 12: three seeds at 100%, 100% and 7% of 100 episodes used to
    print 69% [64, 74] (episodes resampled inside each seed); over runs it is [7, 100]. Three
    seeds that agree at 69% give a zero-width interval."""
    split = _runs_with_success(tmp_path / "a", "ppo", [1.0, 1.0, 0.07], 100)
    md, csv_text = build_tables(load_cells(split), ["GNRON"], ["ppo"], "split")
    assert "| ppo | 69% [7, 100] |" in md
    assert "GNRON,ppo,3,300,runs,0.69,0.07,1.0," in csv_text
    agree = _runs_with_success(tmp_path / "b", "ppo", [0.69] * 3, 100)
    md, csv_text = build_tables(load_cells(agree), ["GNRON"], ["ppo"], "agree")
    assert "| ppo | 69% [69, 69] |" in md
    assert "GNRON,ppo,3,300,runs,0.69,0.69,0.69," in csv_text


def test_deterministic_cells_have_no_interval(tmp_path: Path) -> None:
    """One run of one episode (a paper-exact scripted cell) prints no interval, labelled det.;
    a run-level interval needs two runs even of one episode each."""
    runs = _runs_with_success(tmp_path, "mpf-vs", [1.0], 1)
    md, csv_text = build_tables(load_cells(runs), ["GNRON"], ["mpf-vs"], "det")
    assert "| mpf-vs | 100% det. |" in md
    row = next(line for line in md.splitlines() if line.startswith("| mpf-vs | 1 | 1 |"))
    # success, within 0.1 / 0.25 / 0.5 m (swept), within 0.5 m (closest approach), collision
    assert "| det. | 100% | 100% | 100% | 100% | 100% | 0% | 20.00 |" in row and "[" not in row
    assert "det.: a deterministic cell" in md and "†" not in md
    assert "GNRON,mpf-vs,1,1,none,1.0,,," in csv_text


def test_same_seed_same_intervals_and_cells_independent(tmp_path: Path) -> None:
    """Fixed seeds give the same tables; a cell's interval does not depend on the other cells
    (each cell has its own generator); the table seed moves no point estimate."""
    runs = tmp_path / "runs"
    shutil.copytree(GOLDEN / "runs", runs)
    for f in sorted(runs.glob("GNRON__ppo__*/episodes.csv")):  # give the runs spread times
        text = f.read_text().replace(",18.0,", f",{17 + int(f.parent.name[-1])}.5,")
        f.write_text(text)
    both = build_tables(load_cells(runs), ["GNRON"], ["apf", "ppo"], "T")
    assert build_tables(load_cells(runs), ["GNRON"], ["apf", "ppo"], "T") == both
    alone = build_tables(load_cells(runs), ["GNRON"], ["ppo"], "T")
    row = next(r for r in both[1].splitlines() if r.startswith("GNRON,ppo,"))
    assert row in alone[1].splitlines()
    ep = next(r for r in both[1].splitlines() if r.startswith("GNRON,apf,"))
    other = build_tables(load_cells(runs), ["GNRON"], ["apf", "ppo"], "T", seed=1)
    assert (
        row.split(",")[:6]
        == next(r for r in other[1].splitlines() if r.startswith("GNRON,ppo,")).split(",")[:6]
    )
    assert (
        ep.split(",")[:6]
        == next(r for r in other[1].splitlines() if r.startswith("GNRON,apf,")).split(",")[:6]
    )


def test_score_columns_are_run_success_rates() -> None:
    from auvbench.experiments.stats import aggregate_estimates
    from auvbench.experiments.tables import score_columns

    cells = load_cells(GOLDEN / "runs")
    (ppo,) = score_columns(cells, "ppo", ["GNRON"])
    assert ppo.tolist() == [0.5, 1.0]  # seed 0: 1 of 2 episodes, seed 1: 2 of 2
    est = aggregate_estimates(score_columns(cells, "ppo", ["GNRON"]), rng=0)
    assert est["mean"].value == 0.75 and (est["mean"].low, est["mean"].high) == (0.5, 1.0)
    assert est["optimality_gap"].value == 0.25
    with pytest.raises(KeyError, match="'ppo' on task 'UTrap'"):
        score_columns(cells, "ppo", ["GNRON", "UTrap"])
