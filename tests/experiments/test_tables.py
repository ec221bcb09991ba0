"""Golden and error tests of the tables built from run folders."""

import shutil
from pathlib import Path

import pytest

from auvbench.experiments.runs import RunDataError
from auvbench.experiments.tables import build_tables, load_cells

GOLDEN = Path(__file__).parent / "golden"


def test_golden_markdown_and_csv() -> None:
    # Hand-checked: apf 1/4 -> Wilson [4.6%, 69.9%]; ppo over apf on success:
    # P(x > y) + P(x = y) / 2 = 9/16 + 6/32 = 0.75; over mpf-vs (all successes) 6/16 = 0.375.
    md, csv_text = build_tables(
        load_cells(GOLDEN / "runs"), ["GNRON"], ["apf", "mpf-vs", "ppo"], "Golden"
    )
    assert md == (GOLDEN / "expected.md").read_text()
    assert csv_text == (GOLDEN / "expected.csv").read_text()
    assert "| apf | 25% [5, 70] |" in md
    assert "apf: 0.75 [0.50, 1.00]; mpf-vs: 0.38 [0.25, 0.50]" in md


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
    md, csv_text = build_tables(load_cells(runs), ["GNRON"], ["mpf-vs", "reference"], "R")
    for method in ("mpf-vs", "reference"):  # 20 s against the claimed 16 s
        row = next(r for r in csv_text.splitlines() if r.startswith(f"GNRON,{method},"))
        assert ",1.25," in row
