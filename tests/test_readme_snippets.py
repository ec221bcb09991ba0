"""The README's Python snippets run as written (in order, in one fresh interpreter)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.expensive
def test_readme_python_snippets_run(tmp_path: Path) -> None:
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)
    assert len(blocks) >= 2
    script = tmp_path / "snippets.py"
    script.write_text("\n".join(blocks))
    res = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                         text=True, timeout=600)  # fmt: skip
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.startswith("True ")  # the paper's planner solves the paper-exact U-trap
    lines = res.stdout.splitlines()
    # the two own planners of the README (predict-only and a Planner subclass) steer alike: the
    # same straight-at-the-goal law, one from the observation, one from the true state
    own = [line.split(" success ") for line in lines if " success [" in line]
    assert [name for name, _ in own] == ["TowardsGoal", "Straight"]
    assert own[0][1] == own[1][1] and "True" in own[0][1]
    assert any(line.startswith("MyScene True ") for line in lines)  # the custom scene is solved
