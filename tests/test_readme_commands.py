"""Every shell command of the README's bash blocks runs, as a new user would run it.

Each command (a line of a ```bash block, without its trailing comment) must be a key of
:data:`COMMANDS`, which says how the test runs it: as written, or with its smallest options
appended (a long command: training, the reproduce), and which files it must write; or why it is
not run here. A README line that is not a key fails :func:`test_every_readme_command_is_covered`,
so a new command is picked up. Each command is a test of its own (so pytest-xdist spreads them),
run in a fresh working folder with ``auvbench`` as ``python -m auvbench``, after the README
commands it reads the output of (:attr:`Run.after`: ``plot`` reads the folder ``evaluate``
wrote), which run first in that folder, in README order.
"""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Run:
    """How the test runs one README command."""

    writes: tuple[str, ...] = ()
    """Files (glob patterns, relative to the working folder) it must write."""
    extra: tuple[str, ...] = ()
    """Options appended to make a long command small (later options win in argparse)."""
    count: int = 1
    """Files each pattern must match."""
    skip: str = ""
    """Why it is not run here (not run when non-empty)."""
    after: tuple[str, ...] = ()
    """README commands (keys of :data:`COMMANDS`, earlier in the README) whose files it reads:
    they run first in its folder, in this process (``main(argv)``; each is a test of its own as
    written), their files checked too."""


COMMANDS: dict[str, Run] = {
    # the two set-up commands: `run.py main` is `auvbench reproduce --quick` (run below with its
    # smallest options) after installing; `run.py test` is the suite this test is part of
    "python3 run.py main": Run(skip="auvbench reproduce --quick after the install, run below"),
    "python3 run.py test": Run(skip="the whole test suite, which contains this test"),
    "auvbench demo --task UTrap --out demo.png": Run(writes=("demo.png",)),
    "auvbench plan --task UTrap --planner mpf-vs --point-mass --plot utrap.png": Run(
        writes=("utrap.png",)
    ),
    "auvbench plan --scene examples/scene.yaml --planner mpf-vs --plot mine.png": Run(
        writes=("mine.png",)
    ),
    "auvbench evaluate --task GNRON --planner apf --episodes 10 --save-paths": Run(
        writes=(
            "runs/evaluate/GNRON__apf__0/episodes.csv",
            "runs/evaluate/GNRON__apf__0/paths.npz",
            "runs/evaluate/GNRON__apf__0/done.json",
        )
    ),
    "auvbench plot runs/evaluate/GNRON__apf__0 --out figures": Run(
        writes=("figures/GNRON__apf__0__seed_*.png",),
        count=10,
        after=("auvbench evaluate --task GNRON --planner apf --episodes 10 --save-paths",),
    ),
    "auvbench video --task UTrap --planner mpf-vs --out utrap.mp4": Run(
        writes=("utrap.mp4",), extra=("--max-steps", "20")
    ),
    "auvbench train --task UTrap --seed 3 --timesteps 300000": Run(
        writes=("runs/UTrap__ppo__3/run.json", "runs/UTrap__ppo__3/agent/manifest.json"),
        extra=("--quick", "--timesteps", "2048"),
    ),
    "auvbench sweep sweeps/algorithms.yaml --dry-run": Run(),  # lists the 60 runs, trains none
    "auvbench reproduce --quick": Run(
        writes=("results/quick/summary.md",),
        extra=("--tasks", "GNRON", "--planners", "apf", "mpf-vs", "--episodes", "1"),
    ),
}


def readme_commands() -> list[str]:
    """The command lines of the README's bash blocks, trailing comments dropped, in order."""
    blocks = re.findall(r"```bash\n(.*?)```", (ROOT / "README.md").read_text(), re.S)
    lines = [line.split("  #")[0].strip() for block in blocks for line in block.splitlines()]
    return [line for line in lines if line and not line.startswith("#")]


def test_every_readme_command_is_covered() -> None:
    commands = readme_commands()
    assert len(commands) >= 8
    missing = [c for c in commands if c not in COMMANDS]
    assert not missing, f"README commands not in tests/test_readme_commands.py COMMANDS: {missing}"
    stale = [c for c in COMMANDS if c not in commands]
    assert not stale, f"COMMANDS no longer in the README: {stale}"
    # a command's prerequisites are run README commands before it
    for command, run in COMMANDS.items():
        for first in run.after:
            assert first in commands[: commands.index(command)], (command, first)
            assert not COMMANDS[first].skip, (command, first)
    # every command not skipped is a case of test_readme_command_runs_in_a_fresh_folder
    assert RUN == [c for c in commands if not COMMANDS[c].skip]


#: The README commands that run (one test each), in README order; a command not in
#: :data:`COMMANDS` is left to :func:`test_every_readme_command_is_covered`.
RUN = [c for c in readme_commands() if c in COMMANDS and not COMMANDS[c].skip]


def run_readme_command(command: str, folder: Path, in_process: bool = False) -> None:
    """Run one README command in ``folder`` (as ``python -m auvbench``, or through the console
    script's ``main(argv)`` in this process) and check the files it must write."""
    run = COMMANDS[command]
    argv = shlex.split(command)
    assert argv[0] == "auvbench", command
    if in_process:
        from auvbench.experiments.cli import main

        with pytest.MonkeyPatch.context() as mp:
            mp.chdir(folder)
            assert main([*argv[1:], *run.extra]) == 0, command
    else:
        argv = [sys.executable, "-m", "auvbench", *argv[1:], *run.extra]
        res = subprocess.run(argv, cwd=folder, capture_output=True, text=True, timeout=600)
        assert res.returncode == 0, (command, res.stderr[-2000:])
    for pattern in run.writes:
        found = [p for p in folder.glob(pattern) if p.stat().st_size > 0]
        assert len(found) == run.count, (command, pattern, found)


@pytest.mark.expensive
@pytest.mark.parametrize("command", RUN, ids=[c.split()[1] + f"-{i}" for i, c in enumerate(RUN)])
def test_readme_command_runs_in_a_fresh_folder(tmp_path: Path, command: str) -> None:
    for shipped in ("examples", "sweeps"):  # files of the repository the commands read
        shutil.copytree(ROOT / shipped, tmp_path / shipped)
    for first in COMMANDS[command].after:  # in this process: its own test runs it as written
        run_readme_command(first, tmp_path, in_process=True)
    run_readme_command(command, tmp_path)


@pytest.mark.parametrize("folder", ["evaluate", "empty"])
def test_plot_of_a_folder_without_paths_exits_2_with_one_line(
    tmp_path: Path, folder: str, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    # the commands through the console script's main(argv), in this process (the script's own
    # start-up is what the README commands above run)
    from auvbench.experiments.cli import main

    monkeypatch.chdir(tmp_path)
    runs = tmp_path / "runs"
    if folder == "evaluate":
        argv = ["evaluate", "--task", "GNRON", "--planner", "apf", "--episodes", "1"]
        assert main([*argv, "--runs", str(runs)]) == 0
        target = runs / "GNRON__apf__0"
    else:
        target = runs
        target.mkdir()
    capsys.readouterr()
    code = main(["plot", str(target)])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert ("--save-paths" if folder == "evaluate" else "no complete run folders") in err
    assert not list(tmp_path.rglob("*.png"))
