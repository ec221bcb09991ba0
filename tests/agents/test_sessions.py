"""A run killed anywhere and resumed gives the agent of the uninterrupted run, bit for bit
(on-policy algorithms): checkpoints start training sessions
(:func:`auvbench.agents.checkpoint.start_session`) that depend only on what the checkpoint
holds, and a resumed run evaluates at the steps the uninterrupted run does."""

from __future__ import annotations

import importlib
import json
from pathlib import Path

import numpy as np
import pytest
import torch
from stable_baselines3.common.callbacks import BaseCallback

from auvbench.agents import train
from auvbench.agents.config import load_config
from auvbench.agents.curves import read_curve
from auvbench.agents.seeding import session_seed
from tests.helpers import tiny_task

trainer_mod = importlib.import_module("auvbench.agents.trainer")
SEED = 3
#: 1280 steps of 2 envs x 128 steps (rollouts of 256): sessions start at 512 and 1024;
#: evaluations every 384 steps, i.e. in the middle of rollouts and of sessions.
BUDGET = {"total_timesteps": 1280, "checkpoint_freq": 500, "eval_freq": 384, "n_eval_episodes": 2}
#: Where the killed run dies: in the middle of a rollout, after the checkpoint at 1024 and
#: the evaluation at 1152 (which a resume must not repeat or lose).
KILL_AT = 1200
#: (the dummy layout steps the same episodes as native: tests/agents/test_train.py)
CASES = {
    "ppo-native": ("ppo", "native", {}),
    "recurrentppo": (
        "recurrentppo",
        "native",
        {"lstm_hidden_size": 8, "net_arch": {"pi": [16], "vf": [16]}},
    ),
}


class Killed(Exception):
    """What the test raises where a process would be killed."""


class Kill(BaseCallback):
    """Raises :class:`Killed` at the first step at or after ``at``."""

    def __init__(self, at: int) -> None:
        super().__init__()
        self.at = at

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.at:
            raise Killed(self.num_timesteps)
        return True


def _config(algo: str, extra: dict):
    overrides = {"curriculum": None, **BUDGET, **extra}
    return load_config("Tiny", quick=True, algo=algo, overrides=overrides)


def _train(out: Path, algo: str, vec: str, extra: dict, kill_at: int | None = None, **kw):
    if kill_at is None:
        return train(tiny_task(), SEED, config=_config(algo, extra), out=out, vec=vec, algo=algo,
                     verbose=0, progress_bar=False, **kw)  # fmt: skip
    build = trainer_mod.Trainer.build_model

    def build_and_arm(self) -> None:
        build(self)
        self.callbacks.append(Kill(kill_at))

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(trainer_mod.Trainer, "build_model", build_and_arm)
        with pytest.raises(Killed):
            _train(out, algo, vec, extra, **kw)
    return None


def _agent(run_dir: Path) -> tuple[dict, dict]:
    agent = run_dir / "agent"
    with np.load(agent / "vecnormalize.npz") as z:
        norm = {k: z[k] for k in z.files}
    return torch.load(agent / "policy.pt", weights_only=True), norm


def _same_agent(a: Path, b: Path) -> bool:
    (pa, na), (pb, nb) = _agent(a), _agent(b)
    return (
        pa.keys() == pb.keys()
        and all(torch.equal(pa[k], pb[k]) for k in pa)
        and na.keys() == nb.keys()
        and all(np.array_equal(na[k], nb[k]) for k in na)
    )


def _curve(run_dir: Path, folder: str) -> list[dict]:
    rows = read_curve(run_dir / folder / "eval_curve.csv")
    return [{k: v for k, v in r.items() if k != "eval_seconds"} for r in rows]


#: Each case's uninterrupted run is trained once (a module fixture), on one worker (its
#: ``xdist_group``); both cases take over 10 s.
SESSION_CASES = [
    pytest.param(c, marks=[pytest.mark.expensive, pytest.mark.xdist_group(f"sessions-{c}")])
    for c in sorted(CASES)
]


@pytest.fixture(scope="module", params=SESSION_CASES)
def uninterrupted(request, tmp_path_factory: pytest.TempPathFactory) -> tuple[str, Path]:
    algo, vec, extra = CASES[request.param]
    out = tmp_path_factory.mktemp(request.param)
    result = _train(out, algo, vec, extra)
    assert result.num_timesteps == 1280
    assert sorted(int(p.name) for p in (result.run_dir / "checkpoints").iterdir()) == [
        512, 1024, 1280
    ]  # fmt: skip
    return request.param, result.run_dir


def test_a_run_killed_mid_way_and_resumed_is_the_uninterrupted_run(
    uninterrupted: tuple[str, Path], tmp_path: Path
) -> None:
    case, whole = uninterrupted
    algo, vec, extra = CASES[case]
    _train(tmp_path, algo, vec, extra, kill_at=KILL_AT)
    run_dir = tmp_path / whole.name
    assert not json.loads((run_dir / "run.json").read_text())["finished"]
    assert sorted(int(p.name) for p in (run_dir / "checkpoints").iterdir()) == [512, 1024]
    result = _train(tmp_path, algo, vec, extra, resume=True)
    resumes = json.loads((run_dir / "run.json").read_text())["resumes"]
    assert [r["from_timesteps"] for r in resumes] == [1024]
    assert result.num_timesteps == 1280
    assert _same_agent(run_dir, whole)
    for folder in ("eval", "validation"):
        assert _curve(run_dir, folder) == _curve(whole, folder) != []
    assert [r["timesteps"] for r in _curve(run_dir, "validation")] == [384, 768, 1152]


@pytest.mark.expensive
@pytest.mark.xdist_group("sessions-ppo-native")  # the uninterrupted run of the test above
@pytest.mark.parametrize("uninterrupted", ["ppo-native"], indirect=True)
def test_sessions_are_not_vacuous(uninterrupted: tuple[str, Path], tmp_path: Path) -> None:
    """The control: with another session seed the agent differs, so the equality above is one
    that can fail (the sessions' draws reach the policy)."""
    case, whole = uninterrupted
    algo, vec, extra = CASES[case]
    seeding = importlib.import_module("auvbench.agents.seeding")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(seeding, "session_seed", lambda seed, steps: session_seed(seed + 1, steps))
        result = _train(tmp_path, algo, vec, extra)
    assert not _same_agent(result.run_dir, whole)
