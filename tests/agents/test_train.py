"""PPO training: it learns at all, seeds stay disjoint, runs record and resume themselves."""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import shutil
import typing
from pathlib import Path

import numpy as np
import pytest

from auvbench.agents import (
    EvalSeeds,
    PPOConfig,
    PPOPlanner,
    TrainSeeds,
    latest_checkpoint,
    load_config,
    read_curve,
    train,
    train_committed_agents,
)
from auvbench.agents.config import ALGOS, DEFAULT_VEC, VecLayout
from auvbench.agents.safe_io import verify
from auvbench.agents.trainer import Trainer
from auvbench.agents.venvs import make_train_venv
from auvbench.envs import (
    EVAL_SEEDS,
    TRAIN_SEED_LIMIT,
    VALIDATION_SEEDS,
    AUVEnv,
)
from auvbench.experiments.cli import CliError
from auvbench.experiments.cli.train import add_parser as add_train_parser
from auvbench.records import RECORD_KEYS, versions
from tests.helpers import majority_of_three, quick_config, success_rate, tiny_task

#: PPO settings that learn the tiny task in a few thousand steps (the oracle's).
ORACLE = {
    "n_envs": 4,
    "n_steps": 256,
    "batch_size": 256,
    "learning_rate": 1e-3,
    "gamma": 0.98,
    "checkpoint_freq": 0,
}


@pytest.mark.expensive
def test_training_reaches_the_goal_and_the_untrained_policy_does_not(tmp_path: Path) -> None:
    """The oracle that PPO learns at all (fails if rewards, observations, normalisation, the
    policy wiring or the export are broken): >= 80% success for at least 2 of 3 training
    seeds (tuned on seeds 0-7: every one reached >= 0.9)."""
    from stable_baselines3 import PPO

    cfg = PPOConfig(**ORACLE, n_epochs=10, total_timesteps=16_384, eval_freq=0)
    task, seeds = tiny_task(), EVAL_SEEDS[:20]
    untrained = PPOPlanner.from_model(PPO("MultiInputPolicy", AUVEnv(task), seed=0, device="cpu"))
    assert success_rate(untrained, task, seeds) <= 0.2

    def trained(seed: int) -> tuple[bool, float]:
        result = train(task, seed, config=cfg, out=tmp_path / str(seed), verbose=0,
                       progress_bar=False)  # fmt: skip
        rate = success_rate(PPOPlanner(result.agent_dir), task, seeds)
        return rate >= 0.8, rate

    majority_of_three(trained)


@pytest.mark.expensive
def test_best_validated_agent_is_exported_and_training_stops_early(tmp_path: Path) -> None:
    """``select: best`` exports the policy of the best validation evaluation (success, then
    reward) bit for bit, and ``stop_success`` stops at the first run of ``stop_patience``
    evaluations at that success rate. The run must learn to stop early: the first of training
    seeds 0-2 that does is checked (a seed's bytes differ from host to host)."""
    import torch

    cfg = PPOConfig(
        **ORACLE,
        total_timesteps=40_960,
        eval_freq=2048,
        n_eval_episodes=5,
        select="best",
        stop_success=0.8,
        stop_patience=2,
    )
    tried = []
    for seed in range(3):
        result = train(tiny_task(), seed, config=cfg, out=tmp_path / str(seed), verbose=0,
                       progress_bar=False)  # fmt: skip
        record = json.loads((result.run_dir / "run.json").read_text())
        tried.append([row["success_rate"] for row in result.validation_curve])
        if record["stopped_early"]:
            break
    else:
        raise AssertionError(f"no seed of 0-2 stopped early: validation curves {tried}")
    curve = result.validation_curve
    ok = [row["success_rate"] >= 0.8 for row in curve]
    first_pair = next(i for i in range(1, len(ok)) if ok[i] and ok[i - 1])  # it must learn
    assert len(curve) == first_pair + 1 and record["stopped_early"]
    assert result.num_timesteps == curve[-1]["timesteps"] < cfg.total_timesteps
    scores = [(row["success_rate"], row["mean_reward"]) for row in curve]
    best_step = curve[scores.index(max(scores))]["timesteps"]
    assert record["selected_timesteps"] == best_step
    best = PPOPlanner(result.run_dir / "best" / str(best_step))
    exported, last = PPOPlanner(result.agent_dir), PPOPlanner(result.run_dir / "last")
    assert exported.meta["training"]["timesteps"] == best_step
    same = [
        torch.equal(a, b)
        for a, b in zip(
            exported.policy.state_dict().values(), best.policy.state_dict().values(), strict=True
        )
    ]
    assert all(same)
    if best_step != result.num_timesteps:
        assert not all(
            torch.equal(a, b)
            for a, b in zip(
                exported.policy.state_dict().values(),
                last.policy.state_dict().values(),
                strict=True,
            )
        )


@pytest.fixture(scope="module")
def run_with_evaluations(tmp_path_factory: pytest.TempPathFactory):  # noqa: ANN201
    """A short run (seed 1, 2,048 steps) with an evaluation and a validation of 3 episodes every
    512 steps: trained once for the two tests that read it (neither changes it)."""
    cfg = quick_config(total_timesteps=2048, eval_freq=512, n_eval_episodes=3)
    out = tmp_path_factory.mktemp("run_with_evaluations")
    return train(tiny_task(), 1, config=cfg, out=out, verbose=0, progress_bar=False)


@pytest.mark.expensive
@pytest.mark.xdist_group("run_with_evaluations")  # one worker trains it
def test_evaluations_do_not_change_what_is_trained(tmp_path: Path, run_with_evaluations) -> None:
    """The evaluation and validation runs during training touch none of the training's random
    streams: with or without them, the final policy is the same bit for bit."""
    import torch

    cfg = quick_config(total_timesteps=2048, eval_freq=0, n_eval_episodes=3)
    plain = train(tiny_task(), 1, config=cfg, out=tmp_path, verbose=0, progress_bar=False)
    assert len(plain.eval_curve) == 0 and len(run_with_evaluations.eval_curve) == 4
    policies = [r.model.policy.state_dict() for r in (plain, run_with_evaluations)]
    assert all(torch.equal(a, b) for a, b in zip(*(p.values() for p in policies), strict=True))


@pytest.mark.parametrize("n,n_envs", [(20, 10), (3, 3), (7, 4), (1, 1)])
def test_eval_seed_chunks_follow_sb3_episode_targets(n: int, n_envs: int) -> None:
    from auvbench.agents.venvs import eval_seed_chunks

    seeds = VALIDATION_SEEDS[:n]
    chunks = eval_seed_chunks(seeds, n_envs)
    targets = [(n + i) // n_envs for i in range(n_envs)]  # stable_baselines3 evaluate_policy
    assert [s for chunk, t in zip(chunks, targets, strict=True) for s in chunk[:t]] == list(seeds)
    assert all(len(c) == max(t, 1) for c, t in zip(chunks, targets, strict=True))


def test_bad_selection_settings_name_the_field() -> None:
    from auvbench.agents.config import ConfigError

    with pytest.raises(ConfigError, match="select"):
        quick_config(select="median")
    with pytest.raises(ConfigError, match="stop_success"):
        quick_config(stop_success=1.5)
    with pytest.raises(ConfigError, match="select"):
        quick_config(select="best", eval_freq=0)


def test_train_seeds_are_below_the_limit_and_deterministic() -> None:
    def draws(entropy, reseed=None, n=300):
        env = TrainSeeds(AUVEnv(tiny_task()), entropy)
        out = [env.reset(seed=reseed)[1]["episode_seed"]]
        out += [env.reset()[1]["episode_seed"] for _ in range(n - 1)]
        return out

    a = draws((0, 0, 0))
    assert all(0 <= s < TRAIN_SEED_LIMIT for s in a)
    assert not set(a) & set(EVAL_SEEDS)
    assert a == draws((0, 0, 0))
    assert a != draws((0, 1, 0))  # another rank
    assert draws((0, 0, 0), reseed=5) == draws((0, 0, 0), reseed=5) != a


def test_eval_seeds_cycle_in_order_and_rewind() -> None:
    env = EvalSeeds(AUVEnv(tiny_task()), EVAL_SEEDS[:3])
    got = [env.reset()[1]["episode_seed"] for _ in range(4)]
    assert got == [*EVAL_SEEDS[:3], EVAL_SEEDS[0]]
    env.rewind()
    assert env.reset(seed=123)[1]["episode_seed"] == EVAL_SEEDS[0]  # a passed seed is ignored


@pytest.mark.expensive
@pytest.mark.xdist_group("run_with_evaluations")  # one worker trains it
def test_seed_sets_used_by_a_real_run_are_disjoint(run_with_evaluations) -> None:
    """What the envs actually used, from the run's own records: every training episode's seed
    (Monitor CSVs) is a training seed; every evaluation ran EVAL_SEEDS[:n] in order (the
    learning curve) and every validation VALIDATION_SEEDS[:n] (the checkpoint choice)."""
    result = run_with_evaluations
    train_seeds = []
    for path in sorted((result.run_dir / "monitor").glob("*.monitor.csv")):
        with open(path) as f:
            next(f)  # the Monitor's JSON header line
            train_seeds += [int(row["episode_seed"]) for row in csv.DictReader(f)]
    assert len(train_seeds) >= 10
    assert all(0 <= s < TRAIN_SEED_LIMIT for s in train_seeds)
    assert not set(train_seeds) & (set(EVAL_SEEDS) | set(VALIDATION_SEEDS))
    assert not set(VALIDATION_SEEDS) & set(EVAL_SEEDS)
    curve = read_curve(result.run_dir / "eval" / "eval_curve.csv")
    assert [row["timesteps"] for row in curve] == [512, 1024, 1536, 2048]
    assert all(row["seeds"] == list(EVAL_SEEDS[:3]) for row in curve)
    assert curve == result.eval_curve
    validation = read_curve(result.run_dir / "validation" / "eval_curve.csv")
    assert [row["timesteps"] for row in validation] == [512, 1024, 1536, 2048]
    assert all(row["seeds"] == list(VALIDATION_SEEDS[:3]) for row in validation)
    assert validation == result.validation_curve


def test_same_seed_gives_the_same_training_episodes(tmp_path: Path) -> None:
    cfg = quick_config(n_envs=2)
    a = make_train_venv(tiny_task(), cfg, seed=3)
    b = make_train_venv(tiny_task(), cfg, seed=3)
    c = make_train_venv(tiny_task(), cfg, seed=4)
    for venv in (a, b, c):
        venv.seed(3)
    oa, ob, oc = a.reset(), b.reset(), c.reset()
    assert all(np.array_equal(oa[k], ob[k]) for k in oa)
    assert not np.array_equal(oa["goal"], oc["goal"])


def test_native_training_env_matches_dummy_envs() -> None:
    """``--vec native`` trains on the same episodes as ``--vec dummy``: same seeds, same
    observations, rewards and ends over several autoresets (slot i = env i bit for bit)."""
    cfg = quick_config(n_envs=3)
    dummy = make_train_venv(tiny_task(), cfg, seed=5)
    native = make_train_venv(tiny_task(), cfg, seed=5, vec="native")
    for venv in (dummy, native):
        venv.seed(5)  # what SB3 does with PPO(seed=5)
    od, on = dummy.reset(), native.reset()
    assert all(np.array_equal(od[k], on[k]) for k in od)
    rng, ends = np.random.default_rng(0), 0
    for _ in range(400):
        actions = rng.uniform(-1, 1, (3, 2)).astype(np.float32)
        od, rd, dd, infd = dummy.step(actions)
        on, rn, dn, infn = native.step(actions)
        assert all(np.array_equal(od[k], on[k]) for k in od)
        assert np.array_equal(rd, rn) and np.array_equal(dd, dn)
        for i in np.flatnonzero(dd):
            ends += 1
            for key in ("episode_seed", "is_success", "goal_tolerance"):
                assert infd[i][key] == infn[i][key], key
            assert infd[i]["episode"]["r"] == pytest.approx(infn[i]["episode"]["r"], abs=1e-5)
            td, tn = infd[i]["terminal_observation"], infn[i]["terminal_observation"]
            assert all(np.array_equal(td[k], tn[k]) for k in td)
    assert ends >= 6


def test_native_evaluation_env_plays_the_episodes_of_the_dummy_one() -> None:
    """``make_eval_venv(vec="native")`` (one batched env, :class:`NativeEvalSeeds`) plays the
    episodes of the DummyVecEnv of ``EvalSeeds`` envs: the same seeds per env, in order, and
    after a rewind the same again; observations, rewards and ends bit for bit."""
    from auvbench.agents.venvs import (
        MAX_EVAL_ENVS,
        eval_seed_chunks,
        make_eval_venv,
        rewind_eval_venv,
    )

    seeds = tuple(range(100, 112))  # 10 envs: eight run one seed, two run two
    cfg = quick_config(n_eval_episodes=len(seeds))
    chunks = eval_seed_chunks(seeds, MAX_EVAL_ENVS)
    assert [len(c) for c in chunks] == [1] * 8 + [2, 2]
    venvs = [make_eval_venv(tiny_task(), cfg, vec, seeds) for vec in ("dummy", "native")]
    for venv in venvs:  # raw observations (no statistics synced from a training env)
        venv.norm_obs = False
    rng = np.random.default_rng(1)
    for _ in range(2):  # a rewind starts every env over
        for venv in venvs:
            rewind_eval_venv(venv)
        od, on = (v.reset() for v in venvs)
        assert all(np.array_equal(od[k], on[k]) for k in od)
        ended: list[tuple[int, int]] = []
        for _ in range(300):
            actions = rng.uniform(-1, 1, (MAX_EVAL_ENVS, 2)).astype(np.float32)
            (od, rd, dd, infd), (on, rn, dn, infn) = (v.step(actions) for v in venvs)
            assert all(np.array_equal(od[k], on[k]) for k in od)
            assert np.array_equal(rd, rn) and np.array_equal(dd, dn)
            for i in np.flatnonzero(dd):
                assert infd[i]["episode_seed"] == infn[i]["episode_seed"]
                assert infd[i]["is_success"] == infn[i]["is_success"]
                ended.append((int(i), int(infn[i]["episode_seed"])))
        # env i runs its chunk of the seeds in order, cycling
        for i, chunk in enumerate(chunks):
            mine = [s for j, s in ended if j == i]
            assert len(mine) >= 2 and mine == [chunk[k % len(chunk)] for k in range(len(mine))]


@pytest.mark.expensive
def test_native_training_runs_with_the_curriculum(tmp_path: Path) -> None:
    """The curriculum reaches a native vector env: it starts at 10 m (the goal is 6 m away, so
    every episode succeeds at once and the tolerance must tighten), and every ended episode
    records the tolerance it was judged at, never loosening."""
    cfg = quick_config(
        curriculum={"start": 10.0, "end": 0.5, "factor": 0.5, "promote_at": 0.5, "window": 2},
        total_timesteps=2048,
    )
    result = train(
        tiny_task(), 0, config=cfg, out=tmp_path, vec="native", verbose=0, progress_bar=False
    )
    record = json.loads((result.run_dir / "run.json").read_text())
    assert record["finished"] and record["vec"] == "native" and result.num_timesteps == 2048
    monitor = next((result.run_dir / "monitor").glob("*native*.monitor.csv"))
    with open(monitor) as f:
        next(f)
        rows = list(csv.DictReader(f))
    assert rows and all(0 <= int(r["episode_seed"]) < TRAIN_SEED_LIMIT for r in rows)
    rows.sort(key=lambda r: float(r["t"]))
    tolerances = [float(r["goal_tolerance"]) for r in rows]
    assert tolerances[0] == 10.0 and 5.0 in tolerances and record["curriculum"]["promotions"]
    assert all(a >= b for a, b in zip(tolerances, tolerances[1:], strict=False))
    assert min(tolerances) >= record["curriculum"]["tolerance"]


@pytest.mark.expensive
def test_subproc_envs_match_dummy_envs() -> None:
    cfg = quick_config(n_envs=2)
    dummy = make_train_venv(tiny_task(), cfg, seed=2, vec="dummy")
    sub = make_train_venv(tiny_task(), cfg, seed=2, vec="subproc")
    try:
        od, osub = dummy.reset(), sub.reset()
        assert all(np.array_equal(od[k], osub[k]) for k in od)
        action = np.full((2, 2), 0.3, dtype=np.float32)
        for _ in range(5):
            od, rd, _, _ = dummy.step(action)
            osub, rs, _, _ = sub.step(action)
        # (DummyVecEnv stores rewards as float32, SubprocVecEnv passes float64 through.)
        assert np.array_equal(rd, rs.astype(np.float32))
        assert all(np.array_equal(od[k], osub[k]) for k in od)
    finally:
        sub.close()
        dummy.close()


@pytest.mark.expensive
def test_run_folder_records_config_command_commit_and_resumes(tmp_path: Path) -> None:
    cfg = quick_config(total_timesteps=512, eval_freq=256, checkpoint_freq=256)
    first = train(
        tiny_task(), 2, config=cfg, out=tmp_path, verbose=0, progress_bar=False,
        command=["auvbench", "train", "--task", "Tiny"], vec="dummy",  # a monitor file per env
    )  # fmt: skip
    run = first.run_dir
    assert run == tmp_path / "Tiny__ppo__2"
    record = json.loads((run / "run.json").read_text())
    assert record["config"] == cfg.to_dict() and record["finished"] is True
    assert record["command"] == ["auvbench", "train", "--task", "Tiny"]
    assert record["git_commit"] == "unknown" or len(record["git_commit"]) == 40
    assert record["num_timesteps"] == 512
    # the record every run folder holds (auvbench/records.py), as evaluation folders do
    assert set(RECORD_KEYS) <= set(record) and record["versions"] == versions()
    # the record holds the session's seconds rounded to 0.01 s (a first session: nothing before)
    assert first.seconds > 0 and record["seconds"] == round(first.seconds, 2)
    assert record["started"] <= record["finished_at"]
    assert any((run / "tb").rglob("events.out.tfevents.*"))
    assert latest_checkpoint(run)[0] == 512
    # A crash after the last checkpoint leaves evaluations the resumed run must not duplicate.
    shutil.rmtree(run / "checkpoints" / "512")
    assert latest_checkpoint(run)[0] == 256
    with pytest.raises(FileExistsError):
        train(tiny_task(), 2, config=cfg, out=tmp_path, verbose=0, progress_bar=False)
    with pytest.raises(ValueError, match="already has 256 steps"):
        train(tiny_task(), 2, out=tmp_path, resume=True, timesteps=256, verbose=0)
    # No layout given: a resume keeps the run's recorded one (not DEFAULT_VEC).
    assert record["vec"] == "dummy" != DEFAULT_VEC
    assert Trainer.resume(tiny_task(), 2, out=tmp_path, command=[], timesteps=1024).vec == "dummy"
    assert Trainer.new(tiny_task(), 2, out=tmp_path / "new", command=[], config=cfg).vec == (
        DEFAULT_VEC  # and a new run the one default
    )

    second = train(
        tiny_task(), 2, timesteps=1024, out=tmp_path, resume=True, verbose=0, progress_bar=False
    )
    assert second.num_timesteps == 1024
    record = json.loads((run / "run.json").read_text())
    assert record["resumes"][0]["from_timesteps"] == 256
    assert record["config"]["total_timesteps"] == 1024
    steps = [row["timesteps"] for row in read_curve(run / "eval" / "eval_curve.csv")]
    assert steps == [256, 512, 768, 1024]
    with np.load(run / "eval" / "evaluations.npz") as npz:
        assert npz["timesteps"].tolist() == steps

    # Each session draws its own training seeds, keyed on its first step: the resumed session
    # at 256 runs the episodes of the first run's session at 256 (the end of its monitor file),
    # none of the session at 0.
    def seeds(name: str) -> list[int]:
        lines = (run / "monitor" / name).read_text().splitlines()[2:]
        return [int(line.split(",")[3]) for line in lines]

    first, resumed = seeds("train_0_0.monitor.csv"), seeds("train_256_0.monitor.csv")
    at = first.index(resumed[0])  # where the first run's session at 256 begins
    assert 0 < at < len(first) and first[at:] == resumed[: len(first) - at]
    assert set(first[:at]).isdisjoint(resumed)
    assert PPOPlanner(second.agent_dir).meta["training"]["timesteps"] == 1024


def test_monitor_seconds_is_the_latest_episode_end_of_a_session(tmp_path: Path) -> None:
    from auvbench.agents.run_folder import monitor_seconds

    header = '#{"t_start": 0, "env_id": "None"}\nr,l,t,episode_seed\n'
    (tmp_path / "train_0_0.monitor.csv").write_text(header + "1,5,3.5,1\n2,5,7.25,2\n")
    (tmp_path / "train_0_1.monitor.csv").write_text(header + "1,5,9.0,3\n")
    (tmp_path / "train_512_0.monitor.csv").write_text(header + "1,5,99.0,4\n")
    assert monitor_seconds(tmp_path, 0) == 9.0
    assert monitor_seconds(tmp_path, 512) == 99.0
    assert monitor_seconds(tmp_path, 7) == 0.0


def test_resume_without_a_run_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="nothing to resume"):
        train("GNRON", 0, out=tmp_path, resume=True)
    with pytest.raises(ValueError, match="seed"):
        train("GNRON", TRAIN_SEED_LIMIT, out=tmp_path)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="auvbench")
    add_train_parser(parser.add_subparsers(dest="command", required=True))
    return parser


def test_cli_parses_the_documented_command() -> None:
    args = _parser().parse_args(
        "train --task UTrap --seed 3 --timesteps 300000 --quick --out runs/ --vec subproc "
        "--resume".split()
    )
    assert (args.task, args.seed, args.n_timesteps, args.quick) == ("UTrap", 3, 300_000, True)
    assert (args.out, args.vec, args.resume) == ("runs/", "subproc", True)
    defaults = _parser().parse_args(["train", "--task", "GNRON"])
    assert (defaults.seed, defaults.n_timesteps, defaults.vec, defaults.resume) == (
        0,
        None,
        None,  # DEFAULT_VEC for a new run, the run's own for a resume (chosen by the Trainer)
        False,
    )
    assert (defaults.algo, defaults.params, defaults.verbose) == ("ppo", [], 0)
    with pytest.raises(SystemExit):
        _parser().parse_args(["train", "--task", "GNRON", "--vec", "ray"])
    args = _parser().parse_args(
        "train --task GNRON --n-timesteps 5 -params gamma=0.9 n_epochs=2 -vv --no-progress".split()
    )
    assert (args.n_timesteps, args.params, args.verbose, args.progress) == (
        5,
        ["gamma=0.9", "n_epochs=2"],
        2,
        False,
    )


def test_cli_options_are_the_fields_of_train_args() -> None:
    """``auvbench train``'s options are generated from :class:`TrainArgs`: one per field, with
    the field's docstring as its help and the field's default; the choices are the config's."""
    from auvbench.experiments.cli.common import field_docs
    from auvbench.experiments.cli.train import TrainArgs

    parser = add_train_parser(argparse.ArgumentParser(prog="auvbench").add_subparsers())
    actions = {a.dest: a for a in parser._actions if a.dest != "help"}
    docs = field_docs(TrainArgs)
    assert list(actions) == [f.name for f in dataclasses.fields(TrainArgs)] == list(docs)
    for f in dataclasses.fields(TrainArgs):
        action = actions[f.name]
        assert action.help == docs[f.name] and len(docs[f.name]) > 5, f.name
        if f.default is dataclasses.MISSING:
            assert action.required, f.name
        else:
            default = list(f.default) if isinstance(f.default, tuple) else f.default
            assert action.default == default, f.name
    assert "--timesteps" in actions["n_timesteps"].option_strings
    assert "-params" in actions["params"].option_strings
    assert tuple(actions["algo"].choices) == ALGOS
    assert tuple(actions["vec"].choices) == typing.get_args(VecLayout)
    assert DEFAULT_VEC in actions["vec"].choices and DEFAULT_VEC in actions["vec"].help


def test_cli_errors_are_cli_errors(tmp_path: Path) -> None:
    parser = _parser()
    for argv in (
        ["train", "--task", "Pong"],
        ["train", "--task", "GNRON", "--resume", "--out", str(tmp_path)],
    ):
        args = parser.parse_args(argv)
        with pytest.raises(CliError):
            args.func(args)
    with pytest.raises(SystemExit):  # refused by the argument parser itself (one line)
        parser.parse_args(["train", "--task", "GNRON", "--timesteps", "0"])
    bad = tmp_path / "hp.yaml"
    bad.write_text("GNRON: {n_stesp: 5}\n")
    args = parser.parse_args(["train", "--task", "GNRON", "--hyperparams", str(bad)])
    with pytest.raises(CliError, match="GNRON.n_stesp"):
        args.func(args)


@pytest.mark.expensive
def test_cli_quick_run_on_a_paper_task(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    args = _parser().parse_args(["train", "--task", "GNRON", "--quick", "--out", str(tmp_path)])
    args.func(args)
    assert "trained 1024 steps" in capsys.readouterr().out
    agent = PPOPlanner(tmp_path / "GNRON__ppo__0" / "agent")
    assert agent.meta["training"]["task"] == "GNRON"
    # the agent's provenance names the host it was trained on (CPU, SIMD, BLAS, numba)
    from auvbench.records import host

    assert agent.meta["training"]["host"] == json.loads(json.dumps(host()))


@pytest.mark.expensive
def test_committed_agents_are_trained_once_resumed_and_exported(tmp_path: Path) -> None:
    models, runs = tmp_path / "models", tmp_path / "runs"
    out = train_committed_agents(models, ["auvbench/GNRON-v0"], quick=True, runs=runs, seeds=(0,))
    dest = models / "GNRON" / "seed0"
    assert out == {"GNRON": {0: dest}}
    verify(dest)  # every file listed and matching its SHA-256
    curve = json.loads((dest / "curve.json").read_text())
    run = runs / "GNRON__ppo__0"
    assert [p["timesteps"] for p in curve] == [r["timesteps"] for r in read_curve(
        run / "eval" / "eval_curve.csv")] == [512, 1024]  # fmt: skip
    assert all(type(p["timesteps"]) is int and type(p["success_rate"]) is float for p in curve)
    # Too few episodes in 1024 steps to fill the window: still at the curriculum's start.
    start = load_config("GNRON", quick=True).curriculum.start
    assert all(p["train_goal_tolerance"] == start for p in curve)
    agent = PPOPlanner(dest)
    assert agent.meta["training"]["timesteps"] == 1024
    # A finished run is not trained again.
    stamp = (run / "run.json").read_text()
    train_committed_agents(models, ["GNRON"], quick=True, runs=runs, seeds=(0,))
    assert (run / "run.json").read_text() == stamp
    # An interrupted run (last checkpoint at 512) resumes from it.
    record = json.loads(stamp)
    record["finished"] = False
    (run / "run.json").write_text(json.dumps(record))
    shutil.rmtree(run / "checkpoints" / "1024")
    train_committed_agents(models, ["GNRON"], quick=True, runs=runs, seeds=(0,))
    record = json.loads((run / "run.json").read_text())
    assert record["finished"] and [r["from_timesteps"] for r in record["resumes"]] == [512]
    # the interrupted session's time comes from its Monitor CSVs
    from auvbench.agents.run_folder import monitor_seconds

    lost = monitor_seconds(run / "monitor", 0)
    assert lost > 0 and record["interrupted_seconds"] == pytest.approx(lost, abs=0.01)
    assert [p["timesteps"] for p in json.loads((dest / "curve.json").read_text())] == [512, 1024]
    totals = json.loads((dest / "training.json").read_text())
    assert totals["num_timesteps"] == 1024 and totals["seed"] == 0 and totals["seconds"] > 0
    # Without its run folder a committed agent is kept; retrain=True trains it again.
    shutil.rmtree(runs)
    before = (dest / "manifest.json").read_text()
    train_committed_agents(models, ["GNRON"], quick=True, runs=runs, seeds=(0,))
    assert not runs.exists() and (dest / "manifest.json").read_text() == before
    train_committed_agents(models, ["GNRON"], quick=True, runs=runs, seeds=(0,), retrain=True)
    assert (runs / "GNRON__ppo__0" / "run.json").is_file()
    verify(dest)
