"""Which agents folder ``auvbench reproduce`` reads and writes."""

from __future__ import annotations

from pathlib import Path

import pytest

import auvbench.experiments.reproduce as reproduce_module
from auvbench.experiments.cli import main


@pytest.mark.parametrize(
    ("argv", "models"),
    [
        (["--quick"], "models"),  # evaluates the committed agents
        (["--quick", "--train"], "runs/quick/models"),  # smoke-trained: never over models/
        (["--train"], "models"),  # the full budget retrains the committed agents
        (["--quick", "--train", "--models", "mine"], "mine"),
    ],
)
def test_quick_training_never_replaces_the_committed_agents(
    argv: list[str], models: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    seen = {}

    def fake(cfg):  # the configuration the command builds; no work
        seen["cfg"] = cfg
        return {"conditions": {}, "train_jobs_run": 0, "evaluate_jobs_run": 0, "figures": [],
                "seconds": 0.0}  # fmt: skip

    monkeypatch.setattr(reproduce_module, "reproduce", fake)
    monkeypatch.chdir(tmp_path)
    assert main(["reproduce", *argv]) == 0
    assert seen["cfg"].models == Path(models)
