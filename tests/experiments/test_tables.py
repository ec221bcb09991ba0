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
