"""Sensing and vehicle regimes: the tables apply as stated, and an agent trained at one action
scale runs at another with the same spaces and proportionally scaled turns."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

import auvbench  # noqa: F401
from auvbench.envs import AUVEnv, NoCurrent, Sonar, make_task
from auvbench.envs.regimes import SENSING_REGIMES, VEHICLE_REGIMES, with_regimes
from auvbench.envs.tasks import TASKS
from auvbench.experiments.registry import make_planner

MODELS = Path(__file__).resolve().parents[2] / "models"
PAPER_TASKS = ("GNRON", "UTrap", "Clutter", "Random")


@pytest.mark.parametrize("name", PAPER_TASKS)
def test_every_regime_applies_to_every_task(name: str) -> None:
    assert name in TASKS
    task = make_task(name)
    for sensing, sonar_kw in SENSING_REGIMES.items():
        for vehicle, vehicle_kw in VEHICLE_REGIMES.items():
            t = with_regimes(task, sensing, vehicle)
            for key, value in sonar_kw.items():
                assert getattr(t.sonar, key) == value, (sensing, key)
            for key, value in vehicle_kw.items():
                assert getattr(t, key) == value, (vehicle, key)
            # nothing else changes
            untouched = {"noise_std", "dropout", "blank"} - set(sonar_kw)
            assert all(getattr(t.sonar, k) == getattr(task.sonar, k) for k in untouched)
            assert t.replace(sonar=task.sonar, **{k: getattr(task, k) for k in vehicle_kw}) == task
    assert with_regimes(task) is task


def test_regime_values_are_the_documented_ones() -> None:
    t = make_task("GNRON")
    assert with_regimes(t, "exact").sonar.exact and with_regimes(t, "blanked").sonar.blank
    noisy, degraded = with_regimes(t, "noisy").sonar, with_regimes(t, "degraded").sonar
    assert (noisy.noise_std, noisy.dropout) == (0.2, 0.1)
    assert (degraded.noise_std, degraded.dropout) == (0.5, 0.3)
    radius = {v: with_regimes(t, vehicle=v) for v in VEHICLE_REGIMES}
    assert {v: task.speed / task.max_rate for v, task in radius.items()} == {
        "paper": 1.5, "rate-0.5": 3.0, "rate-2": 0.75, "speed-1": 1.0, "speed-2": 2.0,
    }  # fmt: skip


def test_a_regime_keeps_the_tasks_own_sonar_layout() -> None:
    task = make_task("GNRON").replace(sonar=Sonar(n_azimuth=8, n_elevation=4, max_range=6.0))
    s = with_regimes(task, "degraded").sonar
    assert (s.n_azimuth, s.n_elevation, s.max_range, s.noise_std) == (8, 4, 6.0, 0.5)


@pytest.mark.parametrize(
    ("kw", "arg"),
    [({"sensing": "noisey"}, "sensing"), ({"vehicle": "rate-3"}, "vehicle"),
     ({"sensing": None}, "sensing")],
)  # fmt: skip
def test_unknown_regime_names_the_argument(kw: dict, arg: str) -> None:
    with pytest.raises(ValueError, match=f"^{arg}: unknown regime"):
        with_regimes(make_task("GNRON"), **kw)


def _first_step(task, action=None, agent=None) -> tuple[dict, np.ndarray, np.ndarray]:
    """Reset ``task`` (seed 0), act (``action``, or the ``agent``'s), step once: the first
    observation, the action and the change of ``[theta, psi]``."""
    env = AUVEnv(task)
    obs, info = env.reset(seed=0)
    if agent is not None:
        assert env.action_space == agent.policy.action_space  # Box([-1, 1]^2) in every regime
        agent.check_task(task)  # the same observation space: no refusal
        action = agent.act(obs)
    before = info["state"][3:].copy()
    _, *_, info = env.step(action)
    return obs, action, info["state"][3:] - before


STILL = make_task("GNRON", current=NoCurrent(), randomize=False)


@pytest.mark.parametrize("vehicle", ["paper", "rate-0.5", "rate-2"])
def test_an_action_turns_in_proportion_to_the_rate_limit(vehicle: str) -> None:
    task = with_regimes(STILL, vehicle=vehicle)
    _, _, turn = _first_step(task, np.array([0.5, -0.75], np.float32))
    # pitch rate q = a0 * max_rate, heading rate psi' = a1 * max_rate (one step of dt)
    rate, dt = task.max_rate, task.dt
    assert turn == pytest.approx([0.5 * rate * dt, -0.75 * rate * dt], rel=1e-12)


def test_an_agent_trained_at_one_rate_runs_at_others_with_scaled_turns() -> None:
    torch.set_num_threads(1)
    agent = make_planner("ppo", model=str(MODELS / "GNRON" / "seed0"))  # trained at 1 rad/s
    _, a1, d1 = _first_step(STILL, agent=agent)
    assert np.all(np.abs(a1) <= 1.0) and np.abs(d1).min() > 1e-4
    # the same observation gives the same action; the turn it makes scales with max_rate
    for vehicle, scale in (("rate-0.5", 0.5), ("rate-2", 2.0)):
        _, a, d = _first_step(with_regimes(STILL, vehicle=vehicle), agent=agent)
        assert np.array_equal(a, a1)
        assert d == pytest.approx(scale * d1, rel=1e-9)
    # the current feature is current / speed: 1.5x at 1 m/s, 0.75x at 2 m/s (paper: 1.5 m/s)
    jet = make_task("GNRON", randomize=False)
    c = _first_step(jet, agent=agent)[0]["current"]
    assert np.abs(c).max() > 0.01
    for vehicle, scale in (("speed-1", 1.5), ("speed-2", 0.75)):
        obs, a, _ = _first_step(with_regimes(jet, vehicle=vehicle), agent=agent)
        assert obs["current"] == pytest.approx(scale * c, rel=1e-5)
        assert np.all(np.abs(a) <= 1.0)
