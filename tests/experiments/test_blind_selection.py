"""The blind-detour row: choosing the route on train scenes, its file, and its suite jobs.

The choice rules are checked on hand-made episode rows (the oracle is the rule itself, worked
by hand), the composition on real evaluations of a few train scenes, the guard by planting a
test-split draw inside the selection, and the committed file against the default suite.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from auvbench.envs.splits import (
    TEST_GUARD,
    SplitGuardError,
    held_out_hashes,
    no_test_scenes,
    scene_hash,
    split_scenes,
)
from auvbench.experiments import suites
from auvbench.experiments.evaluate import evaluate
from auvbench.experiments.registry import make_planner
from auvbench.experiments.suites import Suite, SuiteCell, SuiteError, SuiteMethod, blind
from auvbench.experiments.suites.blind import (
    BLIND_DETOURS,
    DETOUR_CANDIDATES,
    DETOUR_COLUMNS,
    DETOUR_TRAIN_SCENES,
    choose_cell,
    choose_detours,
    detour_for,
    read_detour_rows,
    read_detours,
    train_scenes,
    write_detours,
)
from tests.experiments.test_suites import _fake_rows

EASY = SuiteCell("GNRON", "easy", "still")
PI = math.pi


def test_the_candidate_family() -> None:
    assert len(DETOUR_CANDIDATES) == 33 and len(set(DETOUR_CANDIDATES)) == 33
    assert DETOUR_CANDIDATES[0] == (0.0, 0.0)
    rest = set(DETOUR_CANDIDATES[1:])
    assert rest == {(o, k * PI / 4) for o in (3.0, 5.0, 7.0, 10.0) for k in range(8)}
    assert all(type(o) is float and type(a) is float for o, a in DETOUR_CANDIDATES)


def _rows(successes: list[bool], travel: list[float]) -> list[dict[str, Any]]:
    # the time to 0.25 m is the rule's; the travel time to the 0.02 m stop is planted in the
    # opposite order (the later passage within 0.25 m arrives first at 0.02 m), so a rule on
    # the travel time would choose otherwise
    return [{"success_25cm": s, "success_2cm": s and t < 26, "time_to_25cm": t,
             "travel_time": 200.0 - t} for s, t in zip(successes, travel, strict=True)]  # fmt: skip


# per candidate: 4 episodes; the failures' times differ (1 s, 100 s), so that a mean over
# all episodes instead of the successful ones would pick (7, 0) over (5, pi)
FAKE = {
    (0.0, 0.0): _rows([True, False, False, False], [10, 1, 1, 1]),
    (7.0, 0.0): _rows([True, True, False, False], [30, 30, 1, 1]),
    (5.0, PI): _rows([True, True, False, False], [20, 30, 100, 100]),
    (5.0, 0.5): _rows([False, True, True, False], [1, 30, 20, 1]),
    (3.0, 2.0): _rows([True, False, False, True], [25, 1, 1, 25]),
}


@pytest.mark.parametrize(
    ("candidates", "expected"),
    [
        ([(0.0, 0.0), (7.0, 0.0)], (7.0, 0.0)),  # higher success
        ([(7.0, 0.0), (5.0, PI)], (5.0, PI)),  # equal success: sooner within 0.25 m
        ([(5.0, PI), (5.0, 0.5)], (5.0, 0.5)),  # and equal travel: the smaller angle
        ([(5.0, 0.5), (3.0, 2.0), (5.0, PI)], (3.0, 2.0)),  # the smaller offset before angle
        (list(FAKE)[::-1], (3.0, 2.0)),  # the order of the list does not count
    ],
)
def test_the_choice_rule_on_hand_made_rows(monkeypatch, candidates, expected) -> None:
    calls = []

    def fake(task, offset, angle, seeds, scenes):
        calls.append((offset, angle))
        assert task.split == "train" and len(seeds) == len(scenes) == 4
        return FAKE[(offset, angle)]

    monkeypatch.setattr(blind, "candidate_rows", fake)
    row = choose_cell(EASY, 4, candidates)
    assert (row["offset"], row["angle"]) == expected and calls == list(candidates)
    assert row["n_train"] == 4 and row["train_success_25cm"] == 0.5
    assert row["train_success_2cm"] == np.mean([r["success_2cm"] for r in FAKE[expected]])


def test_no_success_anywhere_chooses_the_straight_line(monkeypatch) -> None:
    monkeypatch.setattr(blind, "candidate_rows", lambda *a: _rows([False] * 3, [5, 1, 9]))
    row = choose_cell(EASY, 3, [(10.0, 1.0), (3.0, 0.0), (0.0, 0.0), (3.0, -1.0)])
    assert (row["offset"], row["angle"]) == (0.0, 0.0) and row["train_success_25cm"] == 0.0


def test_the_choice_on_real_train_scenes_is_what_evaluate_gives() -> None:
    # GNRON medium: the straight line meets the obstacles, a 10 m detour clears some scenes
    cell = SuiteCell("GNRON", "medium", "paper-jet")
    candidates = [(0.0, 0.0), (10.0, 7 * PI / 4), (3.0, PI)]
    with no_test_scenes("test"):
        row = choose_cell(cell, 4, candidates)
    seeds, scenes = train_scenes(cell, 4)
    results = {}
    for offset, angle in candidates:
        planner = make_planner("blind-detour", offset=offset, angle=angle)
        rows = evaluate(planner, cell.task("train"), seeds, scenes=scenes)
        ok = [r for r in rows if r["success_25cm"]]
        travel = np.mean([r["time_to_25cm"] for r in ok]) if ok else math.inf
        results[(offset, angle)] = (-len(ok), travel, offset, angle, rows)
    best = min(results.values(), key=lambda v: v[:4])
    assert (row["offset"], row["angle"]) == best[2:4]
    assert row["train_success_25cm"] == np.mean([r["success_25cm"] for r in best[4]])
    assert row["train_success_2cm"] == np.mean([r["success_2cm"] for r in best[4]])
    assert -results[(0.0, 0.0)][0] < -best[0]  # the detour beats the goal-seeker here


def test_the_selection_plays_train_scenes_only(monkeypatch) -> None:
    seeds, scenes = train_scenes(EASY, 5)
    assert seeds == [0, 1, 2, 3, 4]
    held = held_out_hashes(*EASY.scene_set)
    assert not {scene_hash(s) for s in scenes} & held
    # a seed whose scene is a held-out one is skipped, not played
    real = blind.train_scene
    monkeypatch.setattr(blind, "train_scene", lambda *a: None if a[-1] == 1 else real(*a))
    assert train_scenes(EASY, 3)[0] == [0, 2, 3]
    # level ood has no train split: it chooses on the hard level's train scenes
    ood = SuiteCell("GNRON", "ood", "still")
    assert blind.train_cell(ood) == SuiteCell("GNRON", "hard", "still")
    with pytest.raises(SuiteError, match="train_scenes"):
        train_scenes(EASY, 0)


def test_a_test_scene_drawn_inside_the_selection_raises(tmp_path: Path, monkeypatch) -> None:
    seeds = [1_000_000, 1_000_001]
    test = list(split_scenes(*EASY.scene_set, "test")[:2])
    # outside a selection a candidate plays test scenes (the suite's evaluation does) ...
    assert len(blind.candidate_rows(EASY.task("test"), 5.0, 0.0, seeds, test)) == 2
    # ... inside the guard it refuses them
    with no_test_scenes(blind.SELECTION), pytest.raises(SplitGuardError, match="blind-detour"):
        blind.candidate_rows(EASY.task("test"), 5.0, 0.0, seeds, test)
    # a selection whose cells handed it test-split tasks stops, and writes nothing
    task = SuiteCell.task
    monkeypatch.setattr(SuiteCell, "task", lambda self, split="test", sensing=None: task(self))
    path = tmp_path / "detours.csv"
    with pytest.raises(SplitGuardError, match="blind-detour selection"):
        choose_detours(Suite("one", (EASY,)), path, train_scenes=2)
    assert not path.exists() and TEST_GUARD not in os.environ  # the guard is lifted after


def test_selection_file_round_trip_and_resume(tmp_path: Path, monkeypatch) -> None:
    noisy = SuiteCell("GNRON", "easy", "still", sensing="noisy")  # its centre is not in it
    hard, ood = SuiteCell("GNRON", "hard", "still"), SuiteCell("GNRON", "ood", "still")
    suite = Suite("tiny", (noisy, hard, ood), test_scenes=2)
    calls: list[tuple[str, float]] = []
    real = blind.candidate_rows

    def counting(task, offset, angle, seeds, scenes):
        calls.append((task.name, offset))
        return real(task, offset, angle, seeds, scenes)

    monkeypatch.setattr(blind, "candidate_rows", counting)
    path = tmp_path / "suites" / "detours.csv"
    candidates = [(0.0, 0.0), (5.0, 0.0)]
    rows = choose_detours(suite, path, train_scenes=2, candidates=candidates)
    # easy (for the noisy cell) and hard are played; ood takes hard's train scenes' choice
    assert sorted(calls) == sorted((f"GNRONFamily-{lv}", o) for lv in ("easy", "hard")
                                   for o in (0.0, 5.0))  # fmt: skip
    assert set(rows) == {"GNRON-easy-still", "GNRON-hard-still", "GNRON-ood-still"}
    assert path.read_text().splitlines()[0] == ",".join(DETOUR_COLUMNS)
    assert rows["GNRON-ood-still"] == {**rows["GNRON-hard-still"], "cell": "GNRON-ood-still",
                                       "level": "ood"}  # fmt: skip
    assert read_detour_rows(path) == rows  # the round trip is exact
    detours = read_detours(path)
    assert detour_for(noisy, detours) == detours["GNRON-easy-still"]
    assert detour_for(SuiteCell("UTrap", "easy", "still"), detours) is None
    # resume: nothing to redo, the file unchanged
    text, calls[:] = path.read_text(), []
    assert choose_detours(suite, path, train_scenes=2, candidates=candidates) == rows
    assert calls == [] and path.read_text() == text
    # a cell missing from the file is redone, and only it
    write_detours(path, [r for k, r in rows.items() if k != "GNRON-easy-still"])
    assert choose_detours(suite, path, train_scenes=2, candidates=candidates) == rows
    assert sorted(calls) == [("GNRONFamily-easy", 0.0), ("GNRONFamily-easy", 5.0)]
    # other settings (train scenes) redo every cell
    calls[:] = []
    choose_detours(suite, path, train_scenes=3, candidates=candidates)
    assert len(calls) == 4 and {r["n_train"] for r in read_detour_rows(path).values()} == {3}


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda t: t.replace("n_train", "n"), "unexpected columns"),
        (lambda t: t.replace(",paper,5.0,", ",paper,abc,", 1), ":2: could not convert"),
        (lambda t: t.replace("GNRON-easy-still,", "GNRON-easy-gyre,", 1), "not the name"),
        (lambda t: t + t.splitlines()[1] + "\n", "appears twice"),
        (lambda t: t.replace(",paper,5.0,", ",paper,-5.0,", 1), "offset must be >= 0"),
        (lambda t: t.replace(",paper,5.0,", ",paper,nan,", 1), "finite"),
        (lambda t: t.rsplit(",", 1)[0] + "\n", "wrong number of fields"),
    ],
)
def test_a_malformed_file_names_it(tmp_path: Path, edit, match) -> None:
    path = tmp_path / "bad.csv"
    row = {"cell": EASY.name, "family": "GNRON", "level": "easy", "regime": "still",
           "vehicle": "paper", "offset": 5.0, "angle": 0.25, "n_train": 20,
           "train_success_25cm": 0.5, "train_success_2cm": 0.25}  # fmt: skip
    write_detours(path, [row])
    assert read_detours(path) == {EASY.name: (5.0, 0.25)}
    path.write_text(edit(path.read_text()))
    with pytest.raises(SuiteError, match=match) as err:
        read_detours(path)
    assert "bad.csv" in str(err.value)


def _certified(tmp_path: Path, monkeypatch, cells: tuple[SuiteCell, ...]) -> tuple[Suite, Path]:
    methods = (SuiteMethod("goal-seeker", "goal-seeker", probe=True),
               SuiteMethod("blind-detour", "blind-detour", probe=True))  # fmt: skip
    suite = Suite("tiny", cells, methods, test_scenes=2)
    root = tmp_path / "certified"
    _fake_rows(monkeypatch)
    for c in suite.cells:
        suites.certify(*c.scene_set, suite.certified_splits(c.family, c.level), str(root))
    return suite, root


def test_the_suite_row_plays_each_cell_s_route(tmp_path: Path, monkeypatch, capsys) -> None:
    noisy = SuiteCell("GNRON", "easy", "still", sensing="noisy")
    utrap = SuiteCell("UTrap", "medium", "jet-0.7")
    suite, root = _certified(tmp_path, monkeypatch, (EASY, noisy, utrap))
    path = tmp_path / "detours.csv"
    write_detours(path, [{"cell": EASY.name, "family": "GNRON", "level": "easy",
                          "regime": "still", "vehicle": "paper", "offset": 5.0,
                          "angle": PI / 4, "n_train": 2, "train_success_25cm": 1.0,
                          "train_success_2cm": 1.0}])  # fmt: skip
    capsys.readouterr()
    specs = suites.suite_specs(suite, root, tmp_path / "no-models", detours=path)
    err = capsys.readouterr().err.strip().splitlines()
    got = {(s["task"], s["label"]): s["params"] for s in specs}
    assert got == {(EASY.name, "goal-seeker"): {}, (noisy.name, "goal-seeker"): {},
                   (utrap.name, "goal-seeker"): {},
                   (EASY.name, "blind-detour"): {"offset": 5.0, "angle": PI / 4},
                   (noisy.name, "blind-detour"): {"offset": 5.0, "angle": PI / 4}}  # fmt: skip
    assert len(err) == 1 and "UTrap-medium-jet-0.7" in err[0] and "blind-detours" in err[0]
    assert json.loads(json.dumps(specs)) == specs  # plain JSON data
    # the job plays the route: what evaluate gives with it on the same certified scenes
    spec = next(s for s in specs if s["label"] == "blind-detour" and s["task"] == EASY.name)
    played = suites.play_cell(spec, make_planner("blind-detour", **spec["params"]), None, {})
    scenes = list(split_scenes(*EASY.scene_set, "test")[:2])
    expected = evaluate(make_planner("blind-detour", offset=5.0, angle=PI / 4), EASY.task(),
                        spec["episodes"], scenes=scenes)  # fmt: skip
    strip = [[{k: v for k, v in r.items() if "compute" not in k} for r in rs]
             for rs in (played, expected)]  # fmt: skip
    assert repr(strip[0]) == repr(strip[1])
    # no file at all: every blind-detour row is left out, named once; the others stay
    specs = suites.suite_specs(suite, root, tmp_path / "no-models", detours=tmp_path / "none")
    err = capsys.readouterr().err.strip().splitlines()
    assert {s["label"] for s in specs} == {"goal-seeker"} and len(specs) == 3
    assert len(err) == 1 and "3 suite cells" in err[0]


def test_the_cli_rebuilds_the_file(tmp_path: Path, monkeypatch, capsys) -> None:
    from auvbench.experiments.cli import main

    seen = {}

    def fake(suite, path, train_scenes, progress):
        seen.update(cells=len(suite.cells), path=path, n=train_scenes)
        return {}

    monkeypatch.setattr(blind, "choose_detours", fake)
    out = tmp_path / "d.csv"
    assert main(["suites", "blind-detours", "--train-scenes", "7", "--detours", str(out)]) == 0
    assert seen == {"cells": len(suites.default_suite().cells), "path": out, "n": 7}
    assert main(["suites", "blind-detours", "--detours", str(out)]) == 0
    assert seen["n"] == DETOUR_TRAIN_SCENES
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_:
        main(["suites", "blind-detours", "--train-scenes", "0"])
    err = capsys.readouterr().err.strip().splitlines()
    assert exit_.value.code == 2 and len(err) == 1 and "--train-scenes" in err[0]
    assert main(["suites", "build", "--train-scenes", "3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--train-scenes" in err[0]
    monkeypatch.undo()
    bad = tmp_path / "bad.csv"
    bad.write_text("cell\nx\n")
    assert main(["suites", "blind-detours", "--detours", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.csv" in err[0]


def test_committed_file_covers_every_exact_cell_of_the_default_suite() -> None:
    suite = suites.default_suite()
    rows = read_detour_rows(BLIND_DETOURS)
    exact = [c for c in suite.cells if c.sensing == "exact"]
    assert len(exact) == 42 and {c.name for c in exact} <= set(rows)
    routes = read_detours(BLIND_DETOURS)
    for cell in exact:
        row = rows[cell.name]
        assert (row["family"], row["level"], row["regime"], row["vehicle"]) == (
            cell.family, cell.level, cell.regime, cell.vehicle)  # fmt: skip
        assert (row["offset"], row["angle"]) in DETOUR_CANDIDATES
        assert row["n_train"] == DETOUR_TRAIN_SCENES
    for cell in suite.cells:  # the sensing cells play their centre's route
        assert detour_for(cell, routes) == routes[blind.centre_of(cell).name]
    # the committed numbers are what the chosen route gives on the train scenes (one cell)
    cell = SuiteCell("GNRON", "easy", "paper-jet")
    seeds, scenes = train_scenes(cell, rows[cell.name]["n_train"])
    planner = make_planner("blind-detour", offset=routes[cell.name][0], angle=routes[cell.name][1])
    played = evaluate(planner, cell.task("train"), seeds, scenes=scenes)
    assert rows[cell.name]["train_success_25cm"] == np.mean([r["success_25cm"] for r in played])
    assert rows[cell.name]["train_success_2cm"] == np.mean([r["success_2cm"] for r in played])
