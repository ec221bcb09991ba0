"""No test scene in any tuning (issue 27): inside ``no_test_scenes`` a family task refuses to
play its test split, in this process and in the processes it starts, and a training run, its
learning curve and its checkpoint choice included, runs inside that guard."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from auvbench.envs import splits
from auvbench.envs.splits import (
    TEST_GUARD,
    FamilyTask,
    MixedFamilyTask,
    SplitGuardError,
    no_test_scenes,
)


def test_the_guard_refuses_test_scenes_only_while_it_holds() -> None:
    rng = np.random.default_rng(0)
    fam = FamilyTask(family="GNRON", level="easy", split="test")
    mixed = MixedFamilyTask(split="test")
    assert fam.sample(rng) is not None  # outside the guard: the final evaluation plays them
    with no_test_scenes("level calibration"):
        seed = splits.split_seeds("GNRON", "easy", "test")[0]
        for task in (fam, mixed, fam.replace(scene_seed=seed)):
            with pytest.raises(SplitGuardError, match="during level calibration"):
                task.sample(rng)
        assert fam.replace(split="validation").sample(rng) is not None
        assert mixed.replace(split="train").sample(rng) is not None
        with no_test_scenes("training"):  # nested: the inner name, then the outer again
            assert os.environ[TEST_GUARD] == "training"
        assert os.environ[TEST_GUARD] == "level calibration"
    assert TEST_GUARD not in os.environ
    assert fam.sample(rng) is not None


def test_the_guard_reaches_the_processes_it_starts() -> None:
    # a SubprocVecEnv's envs live in child processes: they inherit the guard
    code = (
        "import numpy as np\n"
        "from auvbench.envs.splits import FamilyTask\n"
        "FamilyTask(family='UTrap', level='easy', split='test').sample(np.random.default_rng(0))\n"
    )
    with no_test_scenes("training"):
        child = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert child.returncode != 0 and "SplitGuardError" in child.stderr
    free = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert free.returncode == 0, free.stderr


def test_a_training_run_never_draws_a_test_scene(tmp_path: Path, monkeypatch) -> None:
    from auvbench.agents.training import train

    drawn: list[tuple[str, str | None]] = []
    real = splits.check_test_guard

    def spy(name: str, split: str) -> None:
        drawn.append((split, os.environ.get(TEST_GUARD)))
        real(name, split)

    monkeypatch.setattr(splits, "check_test_guard", spy)
    params = {"n_eval_episodes": 2, "eval_freq": 256, "n_envs": 2}
    train("GNRONFamily-mixed", 0, timesteps=512, quick=True, out=tmp_path, vec="dummy",
          verbose=0, progress_bar=False, params=params)  # fmt: skip
    splits_drawn = {split for split, _ in drawn}
    assert splits_drawn == {"train", "validation"}  # the curve and the choice: validation
    assert {guard for _, guard in drawn} == {"training"}  # every draw inside the guard
