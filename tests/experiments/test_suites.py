"""Benchmark suites: definition, reference certification, jobs through the runner, tables."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from auvbench.envs.splits import scene_hash, split_scenes
from auvbench.experiments import suites
from auvbench.experiments.evaluate import evaluate
from auvbench.experiments.registry import make_planner
from auvbench.experiments.suites import (
    CERT_COLUMNS,
    CERTIFIED_DIR,
    Suite,
    SuiteCell,
    SuiteError,
    SuiteMethod,
    build_suite_results,
    cell_scenes,
    certification_jobs,
    certify,
    default_suite,
    read_certification,
    suite_jobs,
    suite_specs,
    write_certification,
)
from auvbench.runner import run_graph

TINY_METHODS = (
    SuiteMethod("mpf-vs", "mpf-vs"),
    SuiteMethod("goal-seeker", "goal-seeker", probe=True),
)
TINY_CELLS = (SuiteCell("GNRON", "easy", "still"), SuiteCell("UTrap", "medium", "jet-0.7"))


def test_default_suite_is_valid_and_covers_the_axes() -> None:
    suite = default_suite()
    names = [c.name for c in suite.cells]
    assert len(names) == len(set(names)) == 51
    for fam in ("GNRON", "UTrap", "Clutter"):
        mine = [c for c in suite.cells if c.family == fam]
        assert {c.level for c in mine} == {"easy", "medium", "hard", "ood"}
        assert {c.regime for c in mine} == {"still", "paper-jet", "jet-0.3", "jet-0.7", "jet-1.1",
                                            "gyre", "tail-jet"}  # fmt: skip
        assert {c.sensing for c in mine} == {"exact", "noisy", "degraded"}
        assert {c.vehicle for c in mine} == {"paper", "rate-0.5", "rate-2"}
    task = SuiteCell("Clutter", "medium", "jet-0.7", sensing="noisy", vehicle="rate-0.5").task()
    assert task.max_rate == 0.5 and task.sonar.noise_std > 0 and task.split == "test"
    assert len(suite.scene_sets()) == 36  # sensing and vehicle cells share their scene set
    # one crossed cell per family, off the axes: level hard under the noisy sonar, which plays
    # the hard level's certified scenes (its scene set)
    crossed = [c for c in suite.cells if c.level != "medium" and c.sensing != "exact"]
    assert [(c.family, c.level, c.regime, c.sensing, c.vehicle) for c in crossed] == [
        (fam, "hard", "paper-jet", "noisy", "paper") for fam in ("GNRON", "UTrap", "Clutter")
    ]
    for c in crossed:
        assert c.scene_set == SuiteCell(c.family, "hard", "paper-jet").scene_set
    # and two crossed current cells per family: level hard where the current helps, and in
    # still water (the pair of its reference time)
    off = [c for c in suite.cells if c.level == "hard" and c.regime != "paper-jet"]
    assert [(c.family, c.regime, c.sensing, c.vehicle) for c in off] == [
        (fam, r, "exact", "paper") for fam in ("GNRON", "UTrap", "Clutter")
        for r in ("tail-jet", "still")
    ]  # fmt: skip
    assert default_suite(quick=True).test_scenes == 3


@pytest.mark.parametrize(
    ("kwargs", "named"),
    [
        ({"cells": ()}, "Suite.cells"),
        ({"cells": TINY_CELLS[:1] * 2}, "Suite.cells"),
        ({"test_scenes": 0}, "test_scenes"),
        ({"test_scenes": 51}, "test_scenes"),
        ({"validation_scenes": -1}, "validation_scenes"),
        ({"methods": (SuiteMethod("ppo", "mpf-vs"),)}, "Suite.methods"),
        ({"methods": (SuiteMethod("a__b", "mpf-vs"),)}, "Suite.methods"),
    ],
)
def test_invalid_suites_name_the_field(kwargs: dict[str, Any], named: str) -> None:
    args = {"name": "t", "cells": TINY_CELLS, **kwargs}
    with pytest.raises(SuiteError, match=named):
        Suite(**args)


def test_invalid_cell_names_the_field() -> None:
    with pytest.raises(SuiteError, match="SuiteCell.regime"):
        SuiteCell("GNRON", "easy", "jet-9")
    with pytest.raises(SuiteError, match="SuiteCell.sensing"):
        SuiteCell("GNRON", "easy", "still", sensing="foggy")


def _fake_rows(monkeypatch: pytest.MonkeyPatch, unsolved: set[int] = frozenset()) -> list:
    """Replace the reference run by a fast fake row (real scene hash and straight time)."""
    calls: list[tuple[str, int]] = []

    def fake(family: str, level: str, regime: str, split: str, seed: int) -> dict[str, Any]:
        calls.append((split, seed))
        scene = suites.scene_of(family, level, regime, split, seed)
        solved = seed not in unsolved
        straight = scene.straight_line / 1.5
        return {"family": family, "level": level, "regime": regime, "split": split,
                "scene_seed": seed, "scene_hash": scene_hash(scene), "solved": solved,
                "reference_time": 0.9 * straight if solved else math.inf,
                "straight_time": straight, "remaining_error": 0.01}  # fmt: skip

    monkeypatch.setattr(suites.certification, "certify_scene", fake)
    return calls


def test_certification_round_trip_and_resume(tmp_path: Path, monkeypatch) -> None:
    calls = _fake_rows(monkeypatch, unsolved={1_000_001})
    splits = {"test": [1_000_000, 1_000_001, 1_000_002], "validation": [2_000_000]}
    path = Path(certify("GNRON", "easy", "still", splits, str(tmp_path), chunk=2))
    assert path.name == "GNRON__easy__still.csv" and len(calls) == 4
    assert path.read_text().splitlines()[0] == ",".join(CERT_COLUMNS)
    rows = read_certification(path)
    assert set(rows) == {("test", 1_000_000), ("test", 1_000_001), ("test", 1_000_002),
                         ("validation", 2_000_000)}  # fmt: skip
    assert rows[("test", 1_000_001)]["solved"] is False
    assert rows[("test", 1_000_001)]["reference_time"] == math.inf
    first = rows[("test", 1_000_000)]
    assert first["solved"] and first["reference_time"] == pytest.approx(
        0.9 * first["straight_time"]
    )
    # written back as read: the round trip is exact
    write_certification(tmp_path / "copy.csv", rows.values())
    assert read_certification(tmp_path / "copy.csv") == rows
    # resume: nothing to do; a stale hash (the generator changed) is redone, only that scene
    calls.clear()
    certify("GNRON", "easy", "still", splits, str(tmp_path))
    assert calls == []
    text = path.read_text().replace(first["scene_hash"], "0" * 64)
    path.write_text(text)
    # the job list sees the stale hash too (not only missing rows): it stops, naming it, unless
    # asked to certify again
    one = Suite("one", (SuiteCell("GNRON", "easy", "still"),), test_scenes=3)
    with pytest.raises(suites.SuiteError, match="test scene 1000000 hashes"):
        certification_jobs(one, tmp_path)
    assert certification_jobs(one, tmp_path, recertify=True) != []
    certify("GNRON", "easy", "still", splits, str(tmp_path))
    assert calls == [("test", 1_000_000)]
    assert read_certification(path) == rows
    assert certification_jobs(one, tmp_path) == []


def test_an_interrupted_certification_keeps_its_finished_chunks(
    tmp_path: Path, monkeypatch
) -> None:
    calls = _fake_rows(monkeypatch)
    real = suites.certification.certify_scene

    def dies_on_the_fourth(*args: Any) -> dict[str, Any]:
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(suites.certification, "certify_scene", dies_on_the_fourth)
    splits = {"test": list(range(1_000_000, 1_000_005))}
    with pytest.raises(KeyboardInterrupt):
        certify("UTrap", "easy", "still", splits, str(tmp_path), chunk=2)
    path = suites.cert_path(tmp_path, "UTrap", "easy", "still")
    assert len(read_certification(path)) == 2  # the first chunk was written
    monkeypatch.setattr(suites.certification, "certify_scene", real)
    certify("UTrap", "easy", "still", splits, str(tmp_path), chunk=2)
    assert len(read_certification(path)) == 5 and len(calls) == 6  # 3 + the 3 missing


def test_malformed_certification_names_the_file(tmp_path: Path) -> None:
    bad = tmp_path / "x.csv"
    bad.write_text("family,level\nGNRON,easy\n")
    with pytest.raises(SuiteError, match="x.csv"):
        read_certification(bad)


def _tiny_suite(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[Suite, Path]:
    suite = Suite("tiny", TINY_CELLS, TINY_METHODS, test_scenes=3)
    root = tmp_path / "certified"
    _fake_rows(monkeypatch, unsolved={1_000_002})
    for c in suite.cells:
        certify(*c.scene_set, suite.certified_splits(c.family, c.level), str(root))
    return suite, root


def test_tiny_suite_through_the_job_runner(tmp_path: Path, monkeypatch) -> None:
    suite, root = _tiny_suite(tmp_path, monkeypatch)
    scenes = cell_scenes(suite, suite.cells[0], root)
    assert scenes.seeds == [1_000_000, 1_000_001] and scenes.dropped == [1_000_002]
    specs = suite_specs(suite, root, models=tmp_path / "no-models")
    assert len(specs) == 4 and all(s["episodes"] == scenes.seeds for s in specs)
    runs = tmp_path / "runs"
    jobs = suite_jobs(specs, runs)
    assert len(jobs) == 4
    run_graph(jobs, "local", 1, None, False)
    assert suite_jobs(specs, runs) == []  # resume: every run is complete
    res = build_suite_results(suite, runs, specs, tmp_path / "out", root)
    assert (tmp_path / "out" / "suites.md").read_text() == res.markdown
    assert (tmp_path / "out" / "figures" / "suites_profile.png").is_file()
    assert (tmp_path / "out" / "figures" / "suites_radius.png").is_file()
    assert "2 uncertified" in res.markdown and "4 cell-scenes are certified" in res.markdown
    distinct = {cell_scenes(suite, c, root).scene_hash[k] for c in suite.cells
                for k in cell_scenes(suite, c, root).seeds}  # fmt: skip
    assert f"({len(distinct)} distinct scenes by their hash" in res.markdown
    # the table's success is what evaluate gives on the same certified scenes (an oracle run):
    # the headline within 0.25 m, and the paper's 0.02 m (the task's tolerance) beside it
    for cell in suite.cells:
        seeds = cell_scenes(suite, cell, root).seeds
        all_scenes = split_scenes(*cell.scene_set, "test")
        chosen = [all_scenes[s - 1_000_000] for s in seeds]
        for m in TINY_METHODS:
            rows = evaluate(m.planner, cell.task(), seeds, scenes=chosen)
            row = res.stats[(cell.name, m.label)]
            assert row["success"].value == np.mean([r["success_25cm"] for r in rows])
            assert row["radii"][0.02].value == np.mean([r["success"] for r in rows])
            for radius, column in ((0.1, "success_10cm"), (0.5, "success_50cm")):
                assert row["radii"][radius].value == np.mean([r[column] for r in rows])
            ratios = [r["travel_time"] / (0.9 * r["straight_line"] / 1.5) for r in rows
                      if r["success"]]  # fmt: skip
            got = res.stats[(cell.name, m.label)]["time_ratio"].value
            assert (not ratios and math.isnan(got)) or got == pytest.approx(
                suites_iqm(ratios), rel=1e-9
            )
    lines = res.csv_text.splitlines()
    assert len(lines) == 1 + 4 and lines[1].startswith("tiny,GNRON-easy-still,GNRON,easy,still")


def suites_iqm(values: list[float]) -> float:
    from scipy import stats

    return float(stats.trim_mean(values, 0.25))


def test_same_seeds_give_the_same_table(tmp_path: Path, monkeypatch) -> None:
    suite, root = _tiny_suite(tmp_path, monkeypatch)
    specs = suite_specs(suite, root, models=tmp_path / "no-models")
    texts = []
    for k in range(2):
        runs = tmp_path / f"runs{k}"
        run_graph(suite_jobs(specs, runs), "local", 1, None, False)
        res = build_suite_results(suite, runs, specs, tmp_path / f"out{k}", root)
        texts.append((res.markdown, res.csv_text))
    assert texts[0] == texts[1]


def test_committed_certification_covers_the_default_suite() -> None:
    suite = default_suite()
    for cell in suite.cells:
        scenes = cell_scenes(suite, cell, CERTIFIED_DIR)
        assert len(scenes.seeds) + len(scenes.dropped) == suite.test_scenes
        rows = read_certification(suites.cert_path(CERTIFIED_DIR, *cell.scene_set))
        held = {scene_hash(s) for s in split_scenes(*cell.scene_set, "test")}
        assert {r["scene_hash"] for r in rows.values() if r["split"] == "test"} <= held
    # every validation scene the suite agents choose their checkpoints on is certified
    from auvbench.envs.splits import MIXED_REGIME, VALIDATION_SCENE_BASE

    validated = 0
    for family, level, regime in suite.scene_sets():
        val = suite.certified_splits(family, level, regime).get("validation", ())
        assert bool(val) == (regime == MIXED_REGIME and level != "ood")
        if not val:
            continue
        rows = read_certification(suites.cert_path(CERTIFIED_DIR, family, level, regime))
        scenes = split_scenes(family, level, regime, "validation")
        for seed in val:
            row = rows[("validation", seed)]
            assert row["scene_hash"] == scene_hash(scenes[seed - VALIDATION_SCENE_BASE])
        validated += len(val)
    assert validated == 3 * 3 * 50  # families x levels x the whole validation split


def test_the_helping_current_meets_its_bound_on_the_certified_scenes() -> None:
    """tail-jet (issue 27): in every family's medium and hard tail-jet cell the reference's median
    time is at most 0.85 of its still-water time on the same scenes (committed certification,
    paired by seed: a seed's geometry is the same in every regime), and the current speeds it on
    nearly every scene."""
    suite = default_suite()
    for family in ("GNRON", "UTrap", "Clutter"):
        for level in ("medium", "hard"):
            jet = cell_scenes(suite, SuiteCell(family, level, "tail-jet"), CERTIFIED_DIR)
            still = cell_scenes(suite, SuiteCell(family, level, "still"), CERTIFIED_DIR)
            both = [s for s in jet.seeds if s in still.reference_time and s not in still.dropped]
            assert len(both) >= 45, (family, level, len(both))
            r = np.array([jet.reference_time[s] / still.reference_time[s] for s in both])
            assert np.median(r) <= 0.85, (family, level, np.median(r))
            assert np.mean(r < 1.0) >= 0.9, (family, level, r)


def test_strong_currents_change_the_optimum_and_velocity_synthesis_matters() -> None:
    """In jet-1.1 the reference differs from the still-water straight-line time by >= 20% on
    most certified scenes of every family (committed data; measured medians 51% GNRON, 38%
    U-trap, 57% Clutter), and velocity synthesis changes which scenes MPF solves."""
    suite = default_suite()
    for family in ("GNRON", "UTrap", "Clutter"):
        cell = SuiteCell(family, "medium", "jet-1.1")
        sc = cell_scenes(suite, cell, CERTIFIED_DIR)
        d = np.array([abs(sc.reference_time[s] / sc.straight_time[s] - 1) for s in sc.seeds])
        assert np.median(d) >= 0.20, (family, d)
    # velocity synthesis changes the outcome: on Clutter medium in jet-1.1 (whose core the
    # vehicle cannot cross upstream, where synthesis is infeasible) MPF without it reaches the
    # goal on at least 3 more of the certified scenes than MPF-VS (measured: 5 of 9 against 0)
    cell = SuiteCell("Clutter", "medium", "jet-1.1")
    seeds = cell_scenes(suite, cell, CERTIFIED_DIR).seeds
    scenes = [suites.scene_of(*cell.scene_set, "test", s) for s in seeds]
    a = evaluate("mpf-vs", cell.task(), seeds, scenes=scenes)
    b = evaluate("mpf-no-vs", cell.task(), seeds, scenes=scenes)
    wins = sum(y["success"] for y in b) - sum(x["success"] for x in a)
    assert wins >= 3, ([x["success"] for x in a], [y["success"] for y in b])


def test_a_reference_failure_leaves_the_scene_uncertified(monkeypatch, capsys) -> None:
    def raises(*args: Any, **kwargs: Any) -> Any:
        raise RuntimeError("lattice edge infeasible on re-integration")

    monkeypatch.setattr(suites.certification, "reference_time", raises)
    row = suites.certify_scene("GNRON", "easy", "still", "test", 1_000_000)
    assert row["solved"] is False and row["reference_time"] == math.inf
    assert row["scene_hash"] == scene_hash(suites.scene_of("GNRON", "easy", "still", "test",
                                                           1_000_000))  # fmt: skip
    assert "test scene 1000000" in capsys.readouterr().err


def test_suite_agents_train_on_mixed_tasks_export_and_get_their_rows(
    tmp_path: Path, monkeypatch
) -> None:
    """The suite agents' path end to end: a sweep of two tiny runs on ``GNRONFamily-mixed`` and
    one on ``AllFamilies-mixed``, exported to ``<models>/GNRON/`` and ``<models>/all/``; the
    suite then evaluates each agent on the test scenes, with its sonar blanked and on train
    scenes, and the tables hold those rows with intervals over the training seeds."""
    from auvbench.experiments.sweep import run_sweep, sweep_specs

    grid = {"tasks": ["GNRONFamily-mixed", "AllFamilies-mixed"], "seeds": [0, 1], "quick": True,
            "timesteps": 256, "overrides": {"n_eval_episodes": 1, "eval_freq": 256}}  # fmt: skip
    specs = [s for s in sweep_specs(grid) if not (s["task"] == "AllFamilies-mixed" and s["seed"])]
    run_sweep(specs, tmp_path / "train", jobs=1, progress=False)
    models = tmp_path / "models"
    done = suites.export_suite_agents(tmp_path / "train", specs, models)
    assert sorted(str(p.relative_to(models)) for p in done) == [
        "GNRON/seed0", "GNRON/seed1", "all/seed0"
    ]  # fmt: skip
    assert suites.suite_agent_dir("auvbench/UTrapFamily-mixed-v0") == "UTrap"
    with pytest.raises(SuiteError, match="task"):
        suites.suite_agent_dir("GNRON")
    suite, root = _tiny_suite(tmp_path, monkeypatch)
    # a level cell (paper-jet, exact sensing, paper vehicle) and one off the level axis (still)
    level = SuiteCell("GNRON", "easy", "paper-jet")
    certify(*level.scene_set, suite.certified_splits("GNRON", "easy"), str(root))
    suite = Suite("tiny", (level, suite.cells[0]), TINY_METHODS[:1], test_scenes=3,
                  train_scenes=2)  # fmt: skip
    specs = suite_specs(suite, root, models=models)
    rows = {(s["label"], s["task"], s["env"]["sensing"], s.get("seed")) for s in specs}
    cell, off_axis = level.name, suite.cells[1].name
    for label, seeds in (("ppo", (0, 1)), ("ppo-generalist", (0,))):
        for seed in seeds:
            assert (label, cell, "exact", seed) in rows
            assert (label + "-blanked", cell, "blanked", seed) in rows
            assert (label, f"{cell}-train", "exact", seed) in rows
            # off the level axis: the agent's test row only, no probe or gap rows
            assert (label, off_axis, "exact", seed) in rows
            assert (label + "-blanked", off_axis, "blanked", seed) not in rows
            assert (label, f"{off_axis}-train", "exact", seed) not in rows
    # the train-gap runs pin their (uncertified) train scenes as the test runs pin theirs
    pinned = {s["env"][suites.SCENES_KEY] for s in specs if s["task"] == f"{cell}-train"}
    assert pinned == {suites.train_digest(level, [0, 1])}
    runs = tmp_path / "runs"
    run_graph(suite_jobs(specs, runs), "local", 1, None, False)
    res = build_suite_results(suite, runs, specs, tmp_path / "out", root)
    assert "ppo-generalist-blanked" in res.markdown
    # two training seeds: the two-level bootstrap (seeds x scenes); a scripted planner's one run
    # resamples its scenes
    from auvbench.experiments.stats import OVER_SCENES, OVER_SEEDS_SCENES

    assert res.stats[(cell, "ppo")]["interval"] == OVER_SEEDS_SCENES
    assert res.stats[(cell, "ppo")]["n_seeds"] == 2
    assert res.stats[(cell, "mpf-vs")]["interval"] == OVER_SCENES
    assert (f"{cell}-train", "ppo") in res.stats
    # wins, ties and losses over the two cells both ran, and the mean paired difference of
    # success (ppo - mpf-vs) over them, in points
    diffs = [res.stats[(c, "ppo")]["success"].value - res.stats[(c, "mpf-vs")]["success"].value
             for c in (cell, off_axis)]  # fmt: skip
    line = next(ln for ln in res.markdown.splitlines() if ln.startswith("| ppo | mpf-vs | 2 |"))
    cols = [c.strip() for c in line.split("|")[1:-1]]
    assert sum(int(c) for c in cols[3:6]) == 2
    assert cols[6].split()[0] == f"{100 * np.mean(diffs):+.0f}" and cols[7] == "cells"


def test_suite_algorithm_agents_export_and_get_test_rows_only(tmp_path: Path, monkeypatch) -> None:
    """The algorithm comparison on the suites end to end: tiny PPO and SAC runs on
    ``GNRONFamily-mixed`` at the comparison's budget, exported to
    ``<models>/GNRON/algorithms/<algo>/seed<k>/``, play the family's test scenes under labels
    that name the budget, and the tables rank them; a run of another budget is refused."""
    from auvbench.experiments.sweep import run_sweep, sweep_specs

    monkeypatch.setattr(suites.agents, "ALGORITHM_BUDGET", 1000)
    grid = {"tasks": ["GNRONFamily-mixed"], "seeds": [0, 1], "algos": ["ppo", "sac"],
            "quick": True, "timesteps": 1000,
            "overrides": {"n_eval_episodes": 1, "eval_freq": 1000}}  # fmt: skip
    specs = [s for s in sweep_specs(grid) if not (s["algo"] == "sac" and s["seed"])]
    run_sweep(specs, tmp_path / "train", jobs=1, progress=False)
    models = tmp_path / "models"
    done = suites.export_suite_algorithm_agents(tmp_path / "train", specs, models)
    assert sorted(str(p.relative_to(models)) for p in done) == [
        "GNRON/algorithms/ppo/seed0", "GNRON/algorithms/ppo/seed1", "GNRON/algorithms/sac/seed0"
    ]  # fmt: skip
    with pytest.raises(SuiteError, match="timesteps"):
        suites.export_suite_algorithm_agents(tmp_path / "train", [{**specs[0], "timesteps": 5}])
    found = suites.suite_algorithm_agents(models, "GNRON")
    assert {k: sorted(v) for k, v in found.items()} == {"ppo-1k": [0, 1], "sac-1k": [0]}
    assert suites.suite_algorithm_agents(models, "UTrap") == {}
    suite, root = _tiny_suite(tmp_path, monkeypatch)
    level = SuiteCell("GNRON", "easy", "paper-jet")
    certify(*level.scene_set, suite.certified_splits("GNRON", "easy"), str(root))
    suite = Suite("tiny", (level, suite.cells[1]), TINY_METHODS[:1], test_scenes=3,
                  train_scenes=2)  # fmt: skip
    specs = suite_specs(suite, root, models=models)
    rows = sorted((s["label"], s["task"], s["env"]["sensing"], s["seed"]) for s in specs
                  if s["label"].endswith("-1k"))  # fmt: skip
    # the GNRON cell only (not UTrap's), its test scenes only: no blanked or train-scene rows
    assert rows == [("ppo-1k", level.name, "exact", 0), ("ppo-1k", level.name, "exact", 1),
                    ("sac-1k", level.name, "exact", 0)]  # fmt: skip
    runs = tmp_path / "runs"
    run_graph(suite_jobs(specs, runs), "local", 1, None, False)
    res = build_suite_results(suite, runs, specs, tmp_path / "out", root)
    assert res.stats[(level.name, "ppo-1k")]["n_seeds"] == 2
    assert "| sac-1k |" in res.markdown and "sac-1k" in res.csv_text
    # the learning side: one sample-efficiency figure for the family, and per algorithm its
    # seeds and how many reached 90% validation success (read here from the agents' curves)
    md, figures = suites.build_suite_learning(models, tmp_path / "out")
    assert [f.name for f in figures] == ["sample_efficiency_GNRON-suite.png"]
    assert figures[0].stat().st_size > 0
    for algo, seeds in (("ppo", [0, 1]), ("sac", [0])):
        curves = [json.loads((models / "GNRON" / "algorithms" / algo / f"seed{k}" /
                              "validation_curve.json").read_text()) for k in seeds]  # fmt: skip
        reached = sum(any(r["success_rate"] >= 0.9 for r in c) for c in curves)
        row = next(ln for ln in md.splitlines() if ln.startswith(f"| GNRON | {algo} |"))
        cols = [c.strip() for c in row.split("|")[1:-1]]
        assert cols[2] == str(len(seeds)) and cols[5] == f"{reached}/{len(seeds)}"
    rows = list(csv.DictReader((tmp_path / "out" / suites.SUITE_LEARNING_CSV).open()))
    assert sorted((r["algo"], r["n_seeds"]) for r in rows) == [("ppo", "2"), ("sac", "1")]
    res = build_suite_results(suite, runs, specs, tmp_path / "out", root, models=models)
    assert res.learning_figures == figures and md in res.markdown
    # `auvbench suites build` writes the same tables as `reproduce`: the section included
    from auvbench.experiments.cli import main

    monkeypatch.setattr(suites, "default_suite", lambda quick=False: suite)
    cli_out = tmp_path / "cli-out"
    assert main(["suites", "build", "--certified", str(root), "--models", str(models),
                 "--runs", str(runs), "--out", str(cli_out), "--jobs", "1"]) == 0  # fmt: skip
    assert (cli_out / "suites.md").read_text() == res.markdown
    assert "| GNRON | sac | 1 |" in res.readme_block and "![" not in res.readme_block
    assert "![sample_efficiency_GNRON-suite]" in res.markdown
    stale = tmp_path / "out" / "figures" / "sample_efficiency_UTrap-suite.png"
    stale.write_bytes(b"an old figure")  # a family whose agents are gone
    suites.build_suite_learning(models, tmp_path / "out")
    assert not stale.exists() and figures[0].exists()
    assert suites.build_suite_learning(tmp_path / "none", tmp_path / "out") == ("", [])
    assert not (tmp_path / "out" / suites.SUITE_LEARNING_MD).exists()
    assert not figures[0].exists()


def test_the_suite_algorithm_sweep_file_trains_what_the_export_accepts() -> None:
    # every run of sweeps/suites-algorithms.yaml is of a family's mixed task at the budget its
    # row labels name, with every algorithm on every family and 5 seeds
    from auvbench.experiments.sweep import read_sweep

    specs = read_sweep(Path(__file__).parents[2] / "sweeps" / "suites-algorithms.yaml")
    assert {s["timesteps"] for s in specs} == {suites.ALGORITHM_BUDGET}
    assert {suites.suite_agent_dir(s["task"]) for s in specs} == {"GNRON", "UTrap", "Clutter"}
    assert {s["algo"] for s in specs} == {"ppo", "recurrentppo", "sac", "td3"}
    assert len(specs) == 3 * 4 * 5


def test_train_digest_follows_the_generator(monkeypatch) -> None:
    """The train scenes' digest is that of their hashes, and a changed generator changes it (so
    a train-gap run of the old scenes is redone, not reused)."""
    import dataclasses

    from auvbench.envs import families
    from auvbench.envs.splits import make_scene, scene_hash

    cell = SuiteCell("GNRON", "easy", "paper-jet")
    hashes = {s: scene_hash(make_scene("GNRON", "easy", "paper-jet", s)) for s in (0, 1)}
    before = suites.train_digest(cell, [0, 1])
    assert before == suites.CellScenes([0, 1], [], scene_hash=hashes).digest()
    assert before != suites.train_digest(cell, [0, 2])
    easy = families.PARAMS["GNRON"]["easy"]
    monkeypatch.setitem(families.PARAMS["GNRON"], "easy",
                        dataclasses.replace(easy, clearance=(0.2, 0.4)))  # fmt: skip
    assert suites.train_digest(cell, [0, 1]) != before


def _tampered(tmp_path: Path, seed: int = 1000003) -> tuple[Path, str, str]:
    """A copy of the committed certification whose GNRON easy paper-jet file holds another
    hash for test scene ``seed``: (folder, the committed hash, the planted one)."""
    import shutil

    root = tmp_path / "certified"
    shutil.copytree(CERTIFIED_DIR, root)
    path = suites.cert_path(root, "GNRON", "easy", "paper-jet")
    rows = read_certification(path)
    good = rows[("test", seed)]["scene_hash"]
    planted = "0" * 64
    rows[("test", seed)]["scene_hash"] = planted
    suites.write_certification(path, rows.values())
    return root, good, planted


def test_a_scene_that_hashes_otherwise_stops_the_suite_naming_it(tmp_path: Path, capsys) -> None:
    """A certified scene whose present hash is not the certified one is never played against
    that row's reference time: the suite's specs, the certification and the CLI stop with one
    line naming the scene set, the seed, both hashes and what to do; ``--recertify`` redoes it."""
    from auvbench.experiments.cli import main

    root, good, planted = _tampered(tmp_path)
    cell = SuiteCell("GNRON", "easy", "paper-jet")
    suite = suites.Suite("one", (cell,), validation_scenes=0)
    for call in (
        lambda: cell_scenes(suite, cell, root),
        lambda: suites.certification_jobs(suite, root),
    ):
        with pytest.raises(suites.SuiteError) as err:
            call()
        text = str(err.value)
        assert "\n" not in text and "GNRON/easy/paper-jet test scene 1000003" in text
        assert good in text and planted in text and "--recertify" in text
    jobs = suites.certification_jobs(suite, root, recertify=True)
    assert [Path(j.key).name for j in jobs] == ["GNRON__easy__paper-jet.csv"]
    code = main(["suites", "certify", "--certified", str(root), "--jobs", "1"])
    err_lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err_lines) == 1 and "test scene 1000003" in err_lines[0]
    # a job whose pinned scenes hash otherwise (built on another host) refuses to play
    spec = {"env": {**cell.to_dict(), "split": "test", suites.SCENES_KEY: "f" * 64},
            "episodes": [1000000]}  # fmt: skip
    with pytest.raises(suites.SuiteError, match="pins f{64}"):
        suites.play_cell(spec, None, None, {})


def test_map_and_blind_rows_replay_their_centre_cell_in_a_sensing_cell(
    tmp_path: Path, monkeypatch
) -> None:
    """A map-mode planner and the blind probe have the same input under any sonar regime, so
    their episodes in a sensing cell are their centre cell's (an oracle run on the same scenes),
    and the tables show them as ``= centre`` and count them once; the sonar row is its own."""
    suite = default_suite()
    senses = {m.label for m in suite.methods if m.senses}
    assert senses == {"mpf-vs-sonar"}
    centre = SuiteCell("GNRON", "medium", "paper-jet")
    noisy = SuiteCell("GNRON", "medium", "paper-jet", sensing="noisy")
    chosen = split_scenes(*centre.scene_set, "test")[:2]
    seeds = [1_000_000, 1_000_001]
    for m in suite.methods:
        a = evaluate(make_planner(m.planner, **dict(m.params)), centre.task(), seeds,
                     scenes=chosen)  # fmt: skip
        b = evaluate(make_planner(m.planner, **dict(m.params)), noisy.task(), seeds,
                     scenes=chosen)  # fmt: skip
        same = [{k: v for k, v in r.items() if "compute" not in k} for r in a] == [
            {k: v for k, v in r.items() if "compute" not in k} for r in b
        ]
        assert same == (m.label not in senses), m.label
    # the tables: a two-cell suite, centre and noisy
    tiny = Suite("sensing", (centre, noisy), TINY_METHODS, test_scenes=3)
    root = tmp_path / "certified"
    _fake_rows(monkeypatch, unsolved=set())
    certify(*centre.scene_set, tiny.certified_splits("GNRON", "medium"), str(root))
    specs = suite_specs(tiny, root, models=tmp_path / "no-models")
    runs = tmp_path / "runs"
    run_graph(suite_jobs(specs, runs), "local", 1, None, False)
    res = build_suite_results(tiny, runs, specs, tmp_path / "out", root)
    assert res.stats[(noisy.name, "mpf-vs")]["as_centre"]
    assert not res.stats[(centre.name, "mpf-vs")]["as_centre"]
    row = next(ln for ln in res.markdown.splitlines() if ln.startswith(f"| {noisy.name} | mpf-vs"))
    assert "= centre" in row
    after = res.markdown.split("### Aggregates over all cells")[1].splitlines()
    agg = next(ln for ln in after if ln.startswith("| mpf-vs | "))
    assert agg.split("|")[2].strip() == "1"  # one cell counted, not two


def test_the_crossed_cell_finding_reads_its_own_rows_against_the_exact_cell() -> None:
    """The crossed-cell finding names, per hard x sensing cell, the best row that reads the
    sonar there (rows that replay the exact cell, ``= centre``, and probes never count) and the
    same row's score with the exact sonar."""
    from auvbench.experiments.stats import Estimate
    from auvbench.experiments.suites.results import _sensing_at_hard

    hard = SuiteCell("UTrap", "hard", "paper-jet")
    crossed = SuiteCell("UTrap", "hard", "paper-jet", sensing="noisy")
    medium_noisy = SuiteCell("UTrap", "medium", "paper-jet", sensing="noisy")
    suite = Suite("x", (hard, crossed, medium_noisy), TINY_METHODS)

    def row(p: float, as_centre: bool = False) -> dict:
        est = Estimate(p, max(p - 0.1, 0.0), min(p + 0.1, 1.0))
        return {"success": est, "as_centre": as_centre}

    stats = {
        (crossed.name, "mpf-vs"): row(0.9, as_centre=True),  # replays the hard cell
        (crossed.name, "goal-seeker"): row(1.0),  # a probe
        (crossed.name, "ppo"): row(0.6),
        (crossed.name, "mpf-vs-sonar"): row(0.4),
        (hard.name, "ppo"): row(0.7),
        (medium_noisy.name, "ppo"): row(1.0),  # not a crossed cell
    }
    labels = ["mpf-vs", "mpf-vs-sonar", "goal-seeker", "ppo"]
    (line,) = _sensing_at_hard(suite, stats, labels)
    assert line.startswith("**UTrap hard with the noisy sonar**: the best row that reads the "
                           "sonar, ppo, solves 60%")  # fmt: skip
    assert line.endswith(" solves 60% (with the exact sonar 70%).")
