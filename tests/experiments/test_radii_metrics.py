"""Success at several goal radii in the per-episode metrics and the paper tables: the columns are
the env's own first-passage record (``info["success_at"]``, ``info["passage_time"]``), not the
closest approach after the fact."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from auvbench.envs.auv_env import AUVEnv
from auvbench.envs.current import NoCurrent
from auvbench.envs.obstacles import Cuboid, Sphere
from auvbench.envs.tasks import Scene, Task
from auvbench.experiments.evaluate import METRICS, RADIUS_COLUMNS, evaluate
from auvbench.experiments.runs import read_episodes, write_run
from auvbench.experiments.tables import build_tables, load_cells

RADII_SUCCESS = ["success_2cm", "success_10cm", "success_25cm", "success_50cm"]
RADII_TIME = ["time_to_2cm", "time_to_10cm", "time_to_25cm", "time_to_50cm"]

#: Still water, 1.5 m/s, dt 0.1 s: flying straight along +x, step k ends at x = 0.15 k.
TASK = Task(name="Line", current=NoCurrent(), randomize=False, max_rate=None,
            start=(0.0, 0.0, 0.0), goal=(3.05, 0.3, 0.0), time_limit=6.0)  # fmt: skip


class Straight:
    """Flies straight on (SB3's ``predict``: zero actions)."""

    def predict(self, observation, state=None, episode_start=None, deterministic=False):  # noqa: ANN001, ANN201
        return np.zeros((len(observation["goal"]), 2), np.float32), None


def _scene(goal: tuple, obstacles: tuple = ()) -> Scene:
    """A flight from the origin heading +x; a sphere 7 m aside keeps min_clearance finite."""
    far = Sphere((0.0, 8.0, 0.0), 1.0)
    return Scene((0.0, 0.0, 0.0), goal, 0.0, 0.0, (far, *obstacles), NoCurrent())


#: 1: a pass 0.3 m from the goal (within 0.5 m from step 18, never 0.25 m);
#: 2: the same flight into a wall at x = 2.60 on step 18, before the segment's closest point
#: (x = 2.70, 0.461 m from the goal): the closest approach counts it, the swept test does not;
#: 3: a goal 0.05 m off the line: 0.5, 0.25, 0.1 m on steps 18, 19, 20, never 0.02 m.
SCENES = [
    _scene((3.05, 0.3, 0.0)),
    _scene((3.05, 0.3, 0.0), (Cuboid((2.61, 0.0, 0.0), (0.01, 1.0, 1.0)),)),
    _scene((3.05, 0.05, 0.0)),
]


def test_the_columns_follow_time_to_near() -> None:
    assert [c for _, c, _ in RADIUS_COLUMNS] == RADII_SUCCESS
    assert [c for _, _, c in RADIUS_COLUMNS] == RADII_TIME
    i = METRICS.index("time_to_near")
    assert list(METRICS[i + 1 : i + 9]) == RADII_SUCCESS + RADII_TIME


def test_episode_metrics_report_the_env_s_first_passage() -> None:
    rows = evaluate(Straight(), TASK, [0, 1, 2], scenes=SCENES, num_envs=3)
    for row, scene in zip(rows, SCENES, strict=True):  # the env's own record, flown again
        env = AUVEnv(TASK)
        env.reset(seed=0, options={"scene": scene})
        term = trunc = False
        while not (term or trunc):
            *_, term, trunc, info = env.step(np.zeros(2, np.float32))
        assert [row[c] for c in RADII_SUCCESS] == info["success_at"].tolist()
        want = np.where(info["success_at"], info["passage_time"], np.nan)
        np.testing.assert_array_equal([row[c] for c in RADII_TIME], want)
    free, wall, near = rows
    assert [free[c] for c in RADII_SUCCESS] == [False, False, False, True]
    assert free["time_to_50cm"] == pytest.approx(1.8) and math.isnan(free["time_to_25cm"])
    assert free["success_near"] and free["time_to_near"] == free["time_to_50cm"]
    # into the wall before the 0.5 m point: the after-the-fact column counts it, ours does not
    assert wall["collision"] and wall["success_near"]
    assert not wall["success_50cm"] and math.isnan(wall["time_to_50cm"])
    assert [near[c] for c in RADII_SUCCESS] == [False, True, True, True]
    assert [near[c] for c in RADII_TIME[1:]] == pytest.approx([2.0, 1.9, 1.8])
    assert not near["success"]  # the task's 0.02 m


def test_the_paper_table_has_the_radii_columns(tmp_path: Path) -> None:
    rows = evaluate(Straight(), TASK, [0, 1, 2], scenes=SCENES, num_envs=3)
    write_run(tmp_path / "runs", "Line__straight__0", rows, {})
    back = read_episodes(tmp_path / "runs" / "Line__straight__0" / "episodes.csv")
    assert all(type(e[c]) is bool for e in back for c in RADII_SUCCESS)
    assert [e["success_50cm"] for e in back] == [True, False, True]
    md, csv_text = build_tables(load_cells(tmp_path / "runs"), ["Line"], ["straight"], "Line")
    # one run of 3 scenes: Wilson intervals over the episodes; success 0/3, 0.1 m 1/3,
    # 0.25 m 1/3, 0.5 m 2/3, within 0.5 m (closest approach) 3/3
    assert "| method | Line success |" in md  # the headline stays the task's success
    header = next(line for line in md.splitlines() if line.startswith("| method | n_runs"))
    assert "| success | ≤ 0.1 m | ≤ 0.25 m | ≤ 0.5 m | within 0.5 m | collision |" in header
    line = next(line for line in md.splitlines() if line.startswith("| straight | 1 | 3"))
    assert "| 0% [0, 56] | 33% [6, 79] | 33% [6, 79] | 67% [21, 94] | 100% [44, 100] |" in line
    head, row = csv_text.splitlines()
    values = dict(zip(head.split(","), row.split(","), strict=True))
    assert float(values["success_10cm"]) == pytest.approx(1 / 3, abs=1e-6)
    assert float(values["success_50cm"]) == pytest.approx(2 / 3, abs=1e-6)
    assert "success_2cm" not in values  # 0.02 m is the task's success column
