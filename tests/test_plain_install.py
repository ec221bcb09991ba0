"""What a plain ``pip install -e .`` (no extras) runs: every module imports, the README's commands
run, and the one that needs an extra (``video``) says which in one line and exits 2.

The extras' packages are installed in the test environment, so a subprocess hides them: every
import finder is wrapped at start-up so that ``ray`` (and the others of :data:`EXTRAS`) is found
nowhere, as where it is not installed.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Top-level modules of the optional extras (``ray``, ``rliable`` with its ``pandas<3`` pin,
#: ``video``) and of the test tools.
EXTRAS = (
    "ray",
    "rliable",
    "pandas",
    "imageio",
    "imageio_ffmpeg",
    "moviepy",
    "pytest",
    "hypothesis",
)

_HIDE = f"""
import sys
class _Hidden:
    def __init__(self, finder):
        self.finder = finder
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {EXTRAS!r}:
            return None  # as where it is not installed: find_spec None, import fails
        return self.finder.find_spec(name, path, target)
    def __getattr__(self, attr):
        return getattr(self.finder, attr)
sys.meta_path[:] = [_Hidden(f) for f in sys.meta_path]
"""


def plain(code: str, cwd: Path) -> subprocess.CompletedProcess:
    """Run Python ``code`` with the extras hidden."""
    return subprocess.run(
        [sys.executable, "-c", _HIDE + code],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
    )


def cli(*argv: str) -> str:
    return (
        f"import sys\nfrom auvbench.experiments.cli import main\nsys.exit(main({list(argv)!r}))\n"
    )


def test_every_module_imports_without_the_extras(tmp_path: Path) -> None:
    code = """
import importlib, pkgutil, auvbench
names = [m.name for m in pkgutil.walk_packages(auvbench.__path__, "auvbench.")
         if not m.name.endswith("__main__")]
for name in names:
    importlib.import_module(name)
print(len(names))
"""
    res = plain(code, tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    assert int(res.stdout.split()[-1]) > 50
    hidden = plain("import ray", tmp_path)  # the hook does hide them
    assert hidden.returncode != 0 and "No module named 'ray'" in hidden.stderr


def test_video_without_its_extra_says_which_in_one_line(tmp_path: Path) -> None:
    argv = ("video", "--task", "UTrap", "--planner", "mpf-vs", "--out", "u.mp4", "--max-steps", "5")
    res = plain(cli(*argv), tmp_path)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1, res.stderr[-2000:]
    assert "auvbench[video]" in lines[0]


@pytest.mark.expensive
def test_the_quick_reproduce_and_the_committed_agents_run_without_the_extras(
    tmp_path: Path,
) -> None:
    """The main job's command at its smallest, and a committed RecurrentPPO agent (which needs
    sb3-contrib, a core dependency) playing an episode."""
    argv = ("reproduce", "--quick", "--tasks", "GNRON", "--planners", "apf", "--episodes", "1",
            "--jobs", "1")  # fmt: skip
    res = plain(cli(*argv), tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    assert (tmp_path / "results" / "quick" / "summary.md").is_file()
    agent = ROOT / "models" / "algorithms" / "GNRON" / "recurrentppo" / "seed0"
    code = f"""
from auvbench.agents import AgentPlanner
from auvbench.envs.rollout import rollout
planner = AgentPlanner({str(agent)!r})
(episode,) = rollout(planner, "GNRON", seeds=[0])
print(planner.meta["training"]["algo"], len(episode.positions))
"""
    res = plain(code, tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    algo, steps = res.stdout.split()[-2:]
    assert algo == "recurrentppo" and int(steps) > 1
