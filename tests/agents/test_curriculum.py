"""The goal-tolerance curriculum: the promotion rule by hand, in training, and across a resume."""

from __future__ import annotations

import csv
import dataclasses
import json
import shutil
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auvbench.agents import Curriculum, PPOConfig, load_config, read_curve, train
from auvbench.agents.config import ConfigError
from auvbench.agents.curriculum import STATE_FILE, GoalTolerance, ToleranceCurriculum
from auvbench.agents.safe_io import MANIFEST_FILE, SafeFormatError
from auvbench.envs import AUVEnv, Task
from auvbench.envs.tasks import TASKS, make_task
from tests.helpers import tiny_task

S, F = True, False


def spec(**kw) -> Curriculum:
    return Curriculum(**{"start": 0.5, "end": 0.02, "factor": 0.5, "promote_at": 0.75, **kw})


def test_tightens_exactly_when_the_window_rate_reaches_the_threshold() -> None:
    """By hand: window 4, promote at 3/4 = 0.75, tolerances 0.5 -> 0.25 -> ... -> 0.02."""
    cur = ToleranceCurriculum(spec(window=4))
    # Three episodes do not fill the window, however good they are.
    assert [cur.record(x, 0.5, t) for t, x in enumerate([S, S, S])] == [F, F, F]
    assert cur.tolerance == 0.5 and cur.success_rate == 1.0
    assert cur.record(F, 0.5, 3) is True  # [S S S F]: 3/4 = 0.75 >= 0.75
    assert cur.tolerance == 0.25 and len(cur.window) == 0
    # An episode that started before the promotion finishes at 0.5: it does not count.
    assert cur.record(S, 0.5, 4) is False and len(cur.window) == 0
    # [F F S S] = 0.5 < 0.75; then the window slides: [F S S S] = 0.75.
    assert [cur.record(x, 0.25) for x in [F, F, S, S]] == [F, F, F, F]
    assert cur.tolerance == 0.25 and cur.success_rate == 0.5
    assert cur.record(S, 0.25, 9) is True and cur.tolerance == 0.125
    # A sliding window of 2/4 successes never promotes.
    for x in [S, F] * 10:
        assert cur.record(x, 0.125) is False
    assert cur.tolerance == 0.125
    # All successes: 0.0625, 0.03125, then 0.02 (0.015625 is below end), then it stays.
    seen = []
    for _ in range(5 * 4):
        if cur.record(S, cur.tolerance):
            seen.append(cur.tolerance)
    assert seen == [0.0625, 0.03125, 0.02]
    assert cur.tolerance == 0.02 and cur.finished
    assert cur.promotions[:2] == [(3, 0.25), (9, 0.125)]


def test_threshold_is_inclusive_and_one_below_it_does_not_promote() -> None:
    at = ToleranceCurriculum(spec(window=5, promote_at=0.8))
    assert [at.record(x, 0.5) for x in [S, S, F, S, S]] == [F, F, F, F, True]  # 4/5 = 0.8
    below = ToleranceCurriculum(spec(window=5, promote_at=0.8))
    assert [below.record(x, 0.5) for x in [S, F, F, S, S]] == [F] * 5  # 3/5
    strict = ToleranceCurriculum(spec(window=3, promote_at=1.0))
    assert [strict.record(x, 0.5) for x in [S, S, F, S, S, S]] == [F, F, F, F, F, True]


@settings(max_examples=200, deadline=None)
@given(
    outcomes=st.lists(st.booleans(), max_size=300),
    stale=st.lists(st.booleans(), max_size=300),
    window=st.integers(1, 12),
    promote_at=st.sampled_from([0.25, 0.5, 0.8, 1.0]),
    factor=st.sampled_from([0.3, 0.5, 0.9]),
)
def test_matches_a_reference_over_any_episode_sequence(
    outcomes: list[bool], stale: list[bool], window: int, promote_at: float, factor: float
) -> None:
    """Against a reference that recounts from the full history: a promotion happens exactly when
    the last ``window`` episodes since the previous promotion reach the rate; the tolerance is
    the geometric sequence clipped at ``end`` and never below it. Stale episodes (run at the
    previous tolerance) never count."""
    sp = spec(window=window, promote_at=promote_at, factor=factor, end=0.02)
    cur = ToleranceCurriculum(sp)
    since: list[bool] = []  # episodes at the current tolerance since the last promotion
    level, tol, previous = 0, 0.5, None
    for i, success in enumerate(outcomes):
        if i < len(stale) and stale[i] and previous is not None:
            assert cur.record(success, previous) is False
        since.append(success)
        last = since[-window:]
        expect = tol > 0.02 and len(last) == window and sum(last) / window >= promote_at
        before = cur.tolerance
        assert cur.record(success, before) is expect
        if expect:
            level, previous, since = level + 1, before, []
            tol = max(0.02, 0.5 * factor**level)
        assert cur.tolerance == pytest.approx(tol, rel=1e-12)
        assert 0.02 <= cur.tolerance <= 0.5


def test_state_round_trip_continues_identically() -> None:
    cur = ToleranceCurriculum(spec(window=4))
    for x in [S, S, S, S, S, F]:
        cur.record(x, cur.tolerance, 7)
    again = ToleranceCurriculum(spec(window=4), json.loads(json.dumps(cur.state())))
    assert again.state() == cur.state()
    for x in [S, S, S, F, S, S, S, S]:
        assert again.record(x, again.tolerance) == cur.record(x, cur.tolerance)
    assert again.state() == cur.state()
    with pytest.raises(ValueError, match="saved for"):
        ToleranceCurriculum(spec(window=5), cur.state())


@pytest.mark.parametrize(
    ("curriculum", "named"),
    [
        ({"start": 0.01, "end": 0.02}, "curriculum.start: must be >= end"),
        ({"start": 0.5, "end": 0.0}, "curriculum.end: must be > 0"),
        ({"start": 0.5, "end": 0.02, "factor": 1.0}, "curriculum.factor: must be in"),
        ({"start": 0.5, "end": 0.02, "promote_at": 0.0}, "curriculum.promote_at: must be in"),
        ({"start": 0.5, "end": 0.02, "window": 0}, "curriculum.window: must be >= 1"),
        ({"start": 0.5, "end": 0.02, "window": 10.5}, "curriculum.window: expected an integer"),
        ({"start": 0.5, "end": 0.02, "windw": 10}, "curriculum.windw: unknown field"),
        ({"end": 0.02}, "curriculum"),
        (0.5, "curriculum: expected a curriculum"),
    ],
)
def test_bad_curriculum_is_refused_naming_the_field(curriculum: object, named: str) -> None:
    with pytest.raises(ConfigError, match=named):
        load_config("GNRON", overrides={"curriculum": curriculum})


@pytest.mark.parametrize("task", sorted(TASKS))
def test_packaged_curriculum_ends_at_each_tasks_tolerance(task: str) -> None:
    cfg = load_config(task)
    assert cfg.curriculum is not None
    assert cfg.curriculum.end == make_task(task).goal_tolerance == 0.02
    assert cfg.curriculum.start > cfg.curriculum.end


def test_curriculum_round_trips_through_plain_data() -> None:
    cfg = load_config("GNRON")
    assert cfg.curriculum == Curriculum(1.5, 0.02, 0.7, 0.8, 50)
    assert load_config("GNRON", overrides=cfg.to_dict()) == cfg
    assert load_config("GNRON", overrides={"curriculum": None}).curriculum is None


def near_task() -> Task:
    """The tiny still-water task (goal 6 m ahead, 0.5 m tolerance). At a curriculum tolerance of
    8 m every episode succeeds on its first step (the start is within 6.9 m of G); at 0.5 m none
    can succeed in under 30 steps (5.5 m at 0.15 m per step)."""
    return dataclasses.replace(tiny_task(), name="Near")


def near_config(**overrides) -> PPOConfig:
    curriculum = {"start": 8.0, "end": 0.5, "factor": 0.5, "promote_at": 1.0, "window": 8}
    return load_config(
        "Near",
        quick=True,
        overrides={"curriculum": curriculum, "total_timesteps": 512, "eval_freq": 256, **overrides},
    )


def monitor_rows(path: Path) -> list[dict[str, str]]:
    with open(path) as f:
        next(f)  # the Monitor's JSON header
        return list(csv.DictReader(f))


def test_goal_tolerance_wrapper_changes_only_the_next_episode() -> None:
    env = GoalTolerance(AUVEnv(near_task().replace(goal_tolerance=8.0)))
    _, info = env.reset(seed=0)
    assert info["goal_tolerance"] == 8.0
    env.set_goal_tolerance(0.5)
    _, _, terminated, _, info = env.step([0.0, 0.0])
    assert terminated and info["success"] and info["goal_tolerance"] == 8.0  # still 8 m
    _, info = env.reset(seed=1)
    assert info["goal_tolerance"] == 0.5 and env.unwrapped.task.goal_tolerance == 0.5
    _, _, terminated, _, info = env.step([0.0, 0.0])
    assert not terminated and info["goal_tolerance"] == 0.5


def test_training_tightens_the_training_envs_but_never_the_evaluation(tmp_path: Path) -> None:
    # dummy: a monitor file per env, and a tolerance change reaches each env's next episode
    result = train(
        near_task(), 0, config=near_config(), out=tmp_path, vec="dummy", verbose=0,
        progress_bar=False,
    )  # fmt: skip
    for rank in range(2):
        rows = monitor_rows(result.run_dir / "monitor" / f"train_0_{rank}.monitor.csv")
        tolerances = [float(r["goal_tolerance"]) for r in rows]
        # Two envs, one-step successes at 8 m: the window of 8 is full after 4 steps of each
        # env; the episodes already started (the 5th of each) finish at 8 m and do not count;
        # then 4 m (and maybe tighter later), never below the end, 0.5 m.
        assert tolerances[:6] == [8.0] * 5 + [4.0]
        assert all(r["is_success"] == "True" and r["l"] == "1" for r in rows[:5])
        assert min(tolerances) >= 0.5
    state = json.loads((result.run_dir / "run.json").read_text())["curriculum"]
    assert state["promotions"][0][1] == 4.0 and state["tolerance"] <= 4.0
    curve = read_curve(result.run_dir / "eval" / "eval_curve.csv")
    assert [row["train_goal_tolerance"] <= 4.0 for row in curve] == [True, True]
    # Evaluation at the task's 0.5 m: an episode takes many steps (at 8 m it would take one).
    assert all(row["mean_ep_length"] > 30 for row in curve)
    assert result.config.curriculum is not None


def test_resume_continues_at_the_saved_tolerance(tmp_path: Path) -> None:
    cfg = near_config(checkpoint_freq=256)
    first = train(
        near_task(), 1, config=cfg, out=tmp_path, vec="dummy", verbose=0, progress_bar=False
    )  # dummy: a monitor file per env (the resume keeps the layout)
    ckpt = first.run_dir / "checkpoints"
    saved = json.loads((ckpt / "256" / STATE_FILE).read_text())
    shutil.rmtree(ckpt / "512")
    second = train(
        near_task(), 1, timesteps=768, out=tmp_path, resume=True, verbose=0, progress_bar=False
    )
    resumed = monitor_rows(first.run_dir / "monitor" / "train_256_0.monitor.csv")
    assert float(resumed[0]["goal_tolerance"]) == saved["tolerance"] < 8.0
    record = json.loads((second.run_dir / "run.json").read_text())
    assert record["curriculum"]["episodes"] > saved["episodes"]
    assert record["curriculum"]["promotions"][: len(saved["promotions"])] == saved["promotions"]
    # A checkpoint without its curriculum state cannot be resumed silently at the start:
    # neither one whose manifest lists the state (the file was lost) ...
    (ckpt / "768" / STATE_FILE).unlink()
    with pytest.raises(SafeFormatError, match="curriculum.json is listed in manifest.json"):
        train(near_task(), 1, timesteps=1024, out=tmp_path, resume=True, verbose=0)
    # ... nor one written without it.
    manifest = json.loads((ckpt / "768" / MANIFEST_FILE).read_text())
    del manifest["sha256"][STATE_FILE]
    (ckpt / "768" / MANIFEST_FILE).write_text(json.dumps(manifest))
    with pytest.raises(FileNotFoundError, match="curriculum"):
        train(near_task(), 1, timesteps=1024, out=tmp_path, resume=True, verbose=0)


def test_curriculum_must_end_at_the_evaluation_tolerance(tmp_path: Path) -> None:
    cfg = near_config(curriculum={"start": 1.0, "end": 0.25})
    with pytest.raises(ConfigError, match=r"curriculum.end: must equal the task's goal_tolerance"):
        train(near_task(), 0, config=cfg, out=tmp_path, verbose=0)
    assert not (tmp_path / "Near__ppo__0").exists()
