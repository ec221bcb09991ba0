"""Training sweeps: the sweep file is checked field by field, run folders are named from the spec,
Ray trains the same agents as one process, a sweep killed in the middle of a run and rerun
finishes with the same agents,
and reproduce --train evaluates each agent after its training job."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from auvbench.agents.train_job import TrainConflictError, train_dir, train_spec, variant_name
from auvbench.experiments.sweep import SweepError, read_sweep, run_sweep, sweep_specs

#: Two tiny runs: 768 steps of the quick settings (three PPO updates), checkpoints at 256 and
#: 512 (a run killed after one resumes from it), one evaluation at the end.
GRID = {
    "tasks": ["GNRON"],
    "seeds": [0, 1],
    "quick": True,
    "timesteps": 768,
    "overrides": {"n_eval_episodes": 1, "eval_freq": 768, "checkpoint_freq": 256},
}


def _policies(runs: Path, specs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    import torch

    out = []
    for spec in specs:
        agent = train_dir(runs, spec) / "agent"
        with np.load(agent / "vecnormalize.npz") as z:
            norm = {k: z[k] for k in z.files}
        out.append({"policy": torch.load(agent / "policy.pt", weights_only=True), "norm": norm})
    return out


def _same(a: list[dict[str, Any]], b: list[dict[str, Any]]) -> bool:
    import torch

    for x, y in zip(a, b, strict=True):
        if x["policy"].keys() != y["policy"].keys() or x["norm"].keys() != y["norm"].keys():
            return False
        if not all(torch.equal(x["policy"][k], y["policy"][k]) for k in x["policy"]):
            return False
        if not all(np.array_equal(x["norm"][k], y["norm"][k]) for k in x["norm"]):
            return False
    return True


@pytest.fixture(scope="module")
def serial(tmp_path_factory: pytest.TempPathFactory) -> list[dict[str, Any]]:
    """The two runs trained one after the other in this process."""
    runs = tmp_path_factory.mktemp("serial")
    specs = sweep_specs(GRID)
    rows = run_sweep(specs, runs, jobs=1, progress=False)
    assert [r["status"] for r in rows] == ["finished", "finished"]
    assert [r["num_timesteps"] for r in rows] == [768, 768]
    policies = _policies(runs, specs)
    assert not _same(policies[:1], policies[1:])  # two seeds, two agents: the check can fail
    return policies


# --------------------------------------------------------------------------- the sweep file


def test_a_sweep_is_every_combination_in_folders_named_from_the_spec() -> None:
    grid = {**GRID, "seeds": 2, "algos": ["ppo"], "grid": {"learning_rate": [1e-4, 3e-4],
            "n_epochs": [4]}}  # fmt: skip
    specs = sweep_specs(grid)
    assert len(specs) == 1 * 2 * 2 * 1  # tasks x seeds x learning rates x epochs
    names = sorted(str(train_dir("runs", s)) for s in specs)
    v = "checkpoint_freq=256__eval_freq=768__learning_rate={}__n_epochs=4__n_eval_episodes=1"
    assert names == sorted(
        f"runs/{v.format(lr)}/GNRON__ppo__{seed}" for lr in ("0.0001", "0.0003") for seed in (0, 1)
    )
    assert variant_name({}) == ""  # no overrides: the layout of `auvbench train`
    assert str(train_dir("runs", train_spec("UTrap", 3))) == "runs/UTrap__ppo__3"
    nested = variant_name({"net_arch": {"pi": [32], "vf": [32]}})
    assert nested.startswith("overrides-") and nested != variant_name({"net_arch": {"pi": [64]}})


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        ({"sead": 2}, "sead: unknown key"),
        ({"tasks": ["Maze"]}, "tasks: unknown task 'Maze'"),
        ({"tasks": []}, "tasks: expected a non-empty list"),
        ({"seeds": [0, 0]}, "seeds: repeated seeds"),
        ({"seeds": [-1]}, r"seeds: each seed must be an integer in \[0, 1000000\)"),
        ({"seeds": "all"}, "seeds: expected a count or a non-empty list"),
        ({"quick": "yes"}, "quick: expected true or false"),
        ({"timesteps": 0}, "timesteps: expected an integer >= 1"),
        ({"vec": "threads"}, "vec: expected one of"),
        ({"grid": {"learning_rate": 1e-4}}, "grid.learning_rate: expected a non-empty list"),
        ({"grid": {"n_eval_episodes": [2]}}, "grid.n_eval_episodes: also in overrides"),
        ({"grid": {"learning_rte": [1e-4]}}, "override.learning_rte: unknown field"),
        ({"overrides": {"n_envs": 0}}, "n_envs"),
        ({"hyperparams": "missing.yaml"}, "hyperparams: .*missing.yaml: no such file"),
    ],
)
def test_every_bad_field_of_a_sweep_file_is_named(
    tmp_path: Path, change: dict[str, Any], needle: str
) -> None:
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump({**GRID, **change}))
    with pytest.raises(SweepError, match=f"{path}: .*{needle}"):
        read_sweep(path)


def test_a_folder_of_other_settings_is_refused_before_any_run(tmp_path: Path) -> None:
    specs = sweep_specs(GRID)
    folder = train_dir(tmp_path, specs[1])
    folder.mkdir(parents=True)
    other = train_spec("GNRON", 1, quick=True, overrides={**GRID["overrides"], "n_epochs": 3})
    from auvbench.agents.train_job import resolve_config

    (folder / "run.json").write_text(json.dumps({"config": resolve_config(other).to_dict()}))
    with pytest.raises(TrainConflictError, match="n_epochs: 3 there, 10 asked"):
        run_sweep(specs, tmp_path, progress=False)
    assert not train_dir(tmp_path, specs[0]).exists()  # nothing ran


# --------------------------------------------------------------------------- backends, resume


@pytest.mark.expensive
@pytest.mark.xdist_group("sweep-serial")  # the module's serial runs, trained once
def test_ray_trains_the_same_agents_as_one_process(
    tmp_path: Path, serial: list[dict[str, Any]]
) -> None:
    ray = pytest.importorskip("ray", reason="the Ray backend is an optional extra")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        specs = sweep_specs(GRID)
        rows = run_sweep(specs, tmp_path, backend="ray", progress=False)
    finally:
        ray.shutdown()
    assert [r["num_timesteps"] for r in rows] == [768, 768]
    assert _same(_policies(tmp_path, specs), serial)


@pytest.mark.expensive
@pytest.mark.xdist_group("sweep-serial")
def test_a_sweep_killed_in_a_run_and_rerun_finishes_with_the_same_agents(
    tmp_path: Path, serial: list[dict[str, Any]]
) -> None:
    grid = tmp_path / "grid.yaml"
    grid.write_text(yaml.safe_dump(GRID))
    runs = tmp_path / "runs"
    specs = read_sweep(grid)
    first, second = (train_dir(runs, s) / "run.json" for s in specs)
    checkpoint = second.parent / "checkpoints" / "256" / "manifest.json"
    cmd = [sys.executable, "-m", "auvbench.experiments.cli", "sweep", str(grid), "--runs",
           str(runs), "--jobs", "1"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)  # fmt: skip
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None and not checkpoint.is_file():
        time.sleep(0.01)
    # killed with the first run done and the second in its session at 256
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert json.loads(first.read_text())["finished"], "the first run never finished"
    assert checkpoint.is_file(), "the second run never reached its first checkpoint"
    assert not json.loads(second.read_text())["finished"]
    stamp = first.stat().st_mtime_ns
    res = subprocess.run([*cmd[:-2], "--jobs", "2"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "1 of 2 runs reused" in res.stderr
    assert first.stat().st_mtime_ns == stamp  # the finished run was not trained again
    resumes = json.loads(second.read_text())["resumes"]
    assert [r["from_timesteps"] for r in resumes] in ([256], [512])  # resumed mid-run
    assert _same(_policies(runs, specs), serial)
    rows = (runs / "sweep.csv").read_text().splitlines()
    assert len(rows) == 3 and all(",finished,768," in r for r in rows[1:])


# --------------------------------------------------------------------------- reproduce --train


def test_reproduce_train_evaluates_each_agent_after_its_training_job(tmp_path: Path) -> None:
    from auvbench.experiments.reproduce import GENERALIST, ReproduceConfig, job_graph

    cfg = ReproduceConfig(
        out=tmp_path / "out", runs=tmp_path / "runs", models=tmp_path / "models", quick=True,
        tasks=("GNRON", "UTrap"), planners=("apf", "ppo", GENERALIST), train=True,
    )  # fmt: skip
    graph = job_graph(cfg)
    training = {j.key: j for j in graph if j.kind == "train"}
    agents = cfg.runs / "agents"
    assert sorted(training) == sorted(
        str(agents / f"{t}__ppo__{s}") for t in ("GNRON", "UTrap", "Random") for s in (0, 1, 2)
    )
    waits = {j.key: j.after for j in graph if j.kind == "evaluate"}
    for cond in ("paper", "vehicle", "eval"):
        for task in ("GNRON", "UTrap"):
            assert waits[str(cfg.runs / cond / f"{task}__apf__0")] == ()
            for s in (0, 1, 2):
                own = waits[str(cfg.runs / cond / f"{task}__ppo__{s}")]
                general = waits[str(cfg.runs / cond / f"{task}__{GENERALIST}__{s}")]
                assert own == (str(agents / f"{task}__ppo__{s}"),)
                assert general == (str(agents / f"Random__ppo__{s}"),)
    assert len(waits) == 3 * 2 * (1 + 3 + 3)  # conditions x tasks x (apf, ppo, generalist)
