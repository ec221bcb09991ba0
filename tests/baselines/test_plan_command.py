"""``auvbench plan``: one episode, a one-line summary and a 3D picture; bad names fail cleanly."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from auvbench.experiments.cli import CliError
from auvbench.experiments.cli.plan import add_parser as add_plan_parser


def parse(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="auvbench")
    add_plan_parser(parser.add_subparsers(dest="command", required=True))
    return parser.parse_args(["plan", *argv])


def test_plan_runs_one_episode_and_saves_a_picture(tmp_path: Path, capsys) -> None:
    out = tmp_path / "gnron.png"
    args = parse("--task", "GNRON", "--planner", "mpf-vs", "--point-mass", "--plot", str(out))
    summary = args.func(args)
    line = capsys.readouterr().out.strip()
    assert summary["outcome"] == "success" and summary["task"] == "auvbench/GNRON-v0"
    assert len(line.splitlines()) == 1 and "success" in line and str(out) in line
    assert out.is_file() and out.stat().st_size > 10_000


def test_plan_randomised_sonar_episode_without_picture(capsys) -> None:
    args = parse("--task", "UTrap", "--planner", "apf", "--obstacles", "sonar", "--randomize")
    summary = args.func(args)
    assert summary["planner"] == "apf"
    assert summary["outcome"] in ("success", "collision", "timeout", "out of domain")
    assert "randomised seed 0" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (("--task", "Nope"), "unknown task"),
        (("--planner", "mpf"), "unknown planner"),
        (("--obstacles", "lidar"), "--obstacles"),
        (("--planner", "ppo"), "--model"),
    ],
)
def test_plan_rejects_bad_names_with_one_line(argv: tuple[str, ...], message: str) -> None:
    args = parse(*argv)
    with pytest.raises(CliError, match=message) as err:
        args.func(args)
    assert "\n" not in str(err.value)
