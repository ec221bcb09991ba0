"""Checks over the committed results/ tables (built by `auvbench reproduce` from runs)."""

import csv
from pathlib import Path

import pytest

RESULTS = Path(__file__).resolve().parents[2] / "results"
CONDITIONS = ("paper", "vehicle", "eval")


def _rows(name: str) -> list[dict[str, str]]:
    path = RESULTS / name
    assert path.is_file(), f"{path} is missing: run `auvbench reproduce`"
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _cell(rows: list[dict[str, str]], task: str, method: str) -> dict[str, str]:
    (row,) = [r for r in rows if r["task"] == task and r["method"] == method]
    return row


@pytest.mark.parametrize("condition", CONDITIONS)
def test_no_planner_beats_the_reference_by_more_than_its_remaining_error(condition: str) -> None:
    ref = _rows(f"reference_{condition}.csv")
    worst = {}
    for r in ref:
        worst[r["task"]] = max(worst.get(r["task"], 0.0), float(r["remaining_error"]))
    checked = 0
    for row in _rows(f"{condition}.csv"):
        if row["time_ratio_min"] == "":
            continue
        checked += 1
        assert float(row["time_ratio_min"]) >= 1.0 - worst[row["task"]], row
    assert checked > 0


def test_the_paper_findings_at_the_paper_tolerance() -> None:
    paper = _rows("paper.csv")
    for task in ("GNRON", "UTrap"):
        assert float(_cell(paper, task, "apf")["success"]) == 0.0
        assert float(_cell(paper, task, "mpf-vs")["success"]) == 1.0
    assert float(_cell(paper, "UTrap", "mpf-no-rotation")["success"]) == 0.0
    assert float(_cell(paper, "Clutter", "mpf-no-m")["success"]) == 0.0
    assert float(_cell(paper, "Clutter", "mpf-vs")["success"]) == 1.0
    evaluation = _rows("eval.csv")
    for task in ("GNRON", "UTrap", "Clutter"):
        mpf = _cell(evaluation, task, "mpf-vs")
        assert int(mpf["n_episodes"]) == 100 and float(mpf["success"]) >= 0.95
    for task in ("GNRON", "UTrap"):
        apf = _cell(evaluation, task, "apf")
        # APF's Wilson upper bound lies below MPF-VS's lower bound: a real difference
        assert float(apf["success_high"]) < float(_cell(evaluation, task, "mpf-vs")["success_low"])


def test_ppo_rows_cover_every_task_with_three_seeds_and_intervals() -> None:
    evaluation = _rows("eval.csv")
    for task in ("GNRON", "UTrap", "Clutter"):
        for method in ("ppo", "ppo-generalist"):
            row = _cell(evaluation, task, method)
            assert int(row["n_seeds"]) == 3 and int(row["n_episodes"]) == 300, row
            lo, p, hi = (float(row[k]) for k in ("success_low", "success", "success_high"))
            assert 0.0 <= lo <= p <= hi <= 1.0


def test_readme_results_block_is_the_generated_one(tmp_path: Path) -> None:
    """The README's results block is what `reproduce --readme` writes from results/ (nobody
    typed it in or left it stale)."""
    import shutil

    from auvbench.experiments.reproduce import update_readme

    readme = RESULTS.parent / "README.md"
    copy = tmp_path / "README.md"
    shutil.copyfile(readme, copy)
    update_readme(copy, RESULTS)
    assert copy.read_text() == readme.read_text()
