"""Hardening: a run or agent folder never runs code, and a forged safe folder is refused by type
and size before anything is built, naming the file and the field.

A resume reads the safe checkpoint format (``checkpoints/<N>/``) and gives, bit for bit, the run
that ``PPO.load`` + ``VecNormalize.load`` of an SB3 zip and pickle of the same state gave (the
pickle checkpoints of earlier versions, computed here from files this test writes itself).
"""

from __future__ import annotations

import ast
import importlib
import json
import math
import pickle
import re
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

from auvbench.agents import SafeFormatError, TrainResult, latest_checkpoint, load_safe, train
from auvbench.agents.checkpoint import (
    CHECKPOINT_FILES,
    OPTIMIZER_FILE,
    STATE_JSON,
    read_checkpoint,
)
from auvbench.agents.config import MAX_LAYER_UNITS, MAX_NET_LAYERS, ConfigError
from auvbench.agents.safe_io import (
    AGENT_FILE,
    MANIFEST_FILE,
    MAX_POLICY_PARAMETERS,
    NORM_FILE,
    POLICY_FILE,
    policy_parameter_count,
    read_json,
    space_from_json,
    write_manifest,
)
from auvbench.experiments.cli import main as cli_main
from tests.helpers import quick_config, tiny_task

trainer_mod = importlib.import_module("auvbench.agents.trainer")
checkpoint_mod = importlib.import_module("auvbench.agents.checkpoint")
SEED = 2
#: 1024 steps of 2 envs x 128 steps: checkpoints at 512 (after one update, before the second)
#: and at the end; evaluations at 512 and 1024.
CFG = quick_config(total_timesteps=1024, checkpoint_freq=512, eval_freq=512, n_eval_episodes=2)


class _Payload:
    """Creates ``marker`` when unpickled (what a crafted pickle could do instead)."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (self.marker,))


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A finished tiny run, and beside it (``sb3/``) the SB3 zip and VecNormalize pickle of the
    model at each checkpoint, saved at the same moment as the safe checkpoint (what SB3's
    ``CheckpointCallback`` wrote before)."""
    out = tmp_path_factory.mktemp("runs")
    sb3 = out / "sb3"
    sb3.mkdir()
    save = checkpoint_mod.save_checkpoint

    def save_also_as_sb3(folder, model, venv, curriculum=None):
        model.save(sb3 / f"ppo_{model.num_timesteps}_steps.zip")
        venv.save(str(sb3 / f"ppo_vecnormalize_{model.num_timesteps}_steps.pkl"))
        return save(folder, model, venv, curriculum)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(checkpoint_mod, "save_checkpoint", save_also_as_sb3)
        result = train(tiny_task(), SEED, config=CFG, out=out / "first", verbose=0,
                       progress_bar=False)  # fmt: skip
    assert (sb3 / "ppo_512_steps.zip").is_file()
    return result.run_dir, sb3


def _copy_run(run_dir: Path, out: Path, drop: tuple[str, ...] = ("1024",)) -> Path:
    """A copy of the run in ``out``, without the checkpoints ``drop`` (a crash before them)."""
    copy = out / run_dir.name
    shutil.copytree(run_dir, copy)
    for steps in drop:
        shutil.rmtree(copy / "checkpoints" / steps)
    return copy


def _resume(out: Path) -> TrainResult:
    return train(tiny_task(), SEED, out=out, resume=True, verbose=0, progress_bar=False)


def _equal_state(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def _equal_optimizer(a: dict, b: dict) -> bool:
    return a["param_groups"] == b["param_groups"] and all(
        _equal_state(a["state"][i], b["state"][i]) for i in a["state"]
    )


def _untimed(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in row.items() if k != "eval_seconds"} for row in rows]


def _naming(path: Path, message: str) -> str:
    """The pattern of a refusal that names ``path`` and says ``message``."""
    return f"{re.escape(str(path))}: {re.escape(message)}"


def _forge_manifest(folder: Path) -> None:
    """Recompute the manifest of ``folder`` for the files it lists (what a forger does)."""
    manifest = json.loads((folder / MANIFEST_FILE).read_text())
    write_manifest(folder, list(manifest["sha256"]), manifest["format"], manifest["version"])


# --------------------------------------------------------------------------- genuine resume


def test_checkpoint_holds_what_the_sb3_zip_holds(run) -> None:
    """The safe checkpoint at 512 against the SB3 zip and pickle of the same moment."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    run_dir, sb3 = run
    saved = read_checkpoint(run_dir / "checkpoints" / "512", SEED)
    model = PPO.load(sb3 / "ppo_512_steps.zip", device="cpu")
    assert _equal_state(saved.policy, model.policy.state_dict())
    assert list(saved.optimizer) == ["policy.optimizer"]  # PPO's one optimizer
    optimizer = saved.optimizer["policy.optimizer"]
    assert _equal_optimizer(optimizer, model.policy.optimizer.state_dict())
    assert optimizer["state"][0]["exp_avg"].abs().sum() > 0  # one update was made
    state = saved.state
    assert state["num_timesteps"] == model.num_timesteps == 512
    assert (state["n_updates"], state["episode_num"]) == (model._n_updates, model._episode_num)
    assert state["progress_remaining"] == model._current_progress_remaining
    assert state["ep_info_buffer"] == list(model.ep_info_buffer) != []
    assert state["ep_success_buffer"] == list(model.ep_success_buffer)
    with open(sb3 / "ppo_vecnormalize_512_steps.pkl", "rb") as f:
        vec: VecNormalize = pickle.load(f)  # written by this test
    norm = saved.normalizer
    for k in norm.keys:
        assert norm.mean[k].dtype == np.float64 and np.array_equal(
            norm.mean[k], vec.obs_rms[k].mean
        )
        assert np.array_equal(norm.var[k], vec.obs_rms[k].var)
        assert norm.count[k] == vec.obs_rms[k].count
    assert (norm.ret_mean, norm.ret_var, norm.ret_count) == (
        float(vec.ret_rms.mean), float(vec.ret_rms.var), vec.ret_rms.count
    )  # fmt: skip


def test_resume_equals_the_pickle_resume_bit_for_bit(run, tmp_path: Path, monkeypatch) -> None:
    """Resumed from the safe checkpoint at 512, twice, and from the SB3 zip + VecNormalize pickle
    of the same moment the way ``train`` resumed before (``VecNormalize.load``, ``PPO.load``):
    the same policy, optimizer, statistics and evaluations, bit for bit."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    run_dir, sb3 = run
    results = []
    for name in ("a", "b"):
        _copy_run(run_dir, tmp_path / name)
        results.append(_resume(tmp_path / name))

    def pickle_resume(venv, cfg, seed, tensorboard_log=None, verbose=0, checkpoint=None):
        steps = checkpoint.steps
        loaded = VecNormalize.load(str(sb3 / f"ppo_vecnormalize_{steps}_steps.pkl"), venv.venv)
        venv.obs_rms, venv.ret_rms = loaded.obs_rms, loaded.ret_rms
        model = PPO.load(sb3 / f"ppo_{steps}_steps.zip", env=venv, device="cpu",
                         tensorboard_log=tensorboard_log)  # fmt: skip
        model.verbose = verbose
        model._last_obs = None
        return model

    monkeypatch.setattr(trainer_mod, "make_model", pickle_resume)
    _copy_run(run_dir, tmp_path / "pickle")
    results.append(_resume(tmp_path / "pickle"))
    a, b, old = results
    assert a.num_timesteps == old.num_timesteps == 1024
    assert json.loads((a.run_dir / "run.json").read_text())["resumes"][0]["from_timesteps"] == 512
    policies = [r.model.policy.state_dict() for r in results]
    assert _equal_state(policies[0], policies[1]) and _equal_state(policies[0], policies[2])
    optimizers = [r.model.policy.optimizer.state_dict() for r in results]
    assert _equal_optimizer(optimizers[0], optimizers[2])
    assert a.model._n_updates == old.model._n_updates
    for k in a.vec_normalize.obs_rms:
        assert np.array_equal(a.vec_normalize.obs_rms[k].mean, old.vec_normalize.obs_rms[k].mean)
        assert np.array_equal(a.vec_normalize.obs_rms[k].var, old.vec_normalize.obs_rms[k].var)
    assert float(a.vec_normalize.ret_rms.var) == float(old.vec_normalize.ret_rms.var)
    assert _untimed(a.eval_curve) == _untimed(old.eval_curve) != []
    # Not vacuous: training went on after the checkpoint.
    at_512 = read_checkpoint(run_dir / "checkpoints" / "512", SEED).policy
    assert not _equal_state(policies[0], at_512)


def test_checkpoints_are_written_whole_and_only_complete_ones_are_taken(run, tmp_path) -> None:
    run_dir = _copy_run(run[0], tmp_path, drop=())
    ckpt = run_dir / "checkpoints"
    assert sorted(p.name for p in ckpt.iterdir()) == ["1024", "512"]
    assert sorted(p.name for p in (ckpt / "512").iterdir()) == sorted(
        [MANIFEST_FILE, *(f for f in CHECKPOINT_FILES if f != "curriculum.json")]
    )
    # a folder being written, and one whose manifest never came, are not checkpoints
    shutil.copytree(ckpt / "1024", ckpt / "2048.tmp")
    shutil.copytree(ckpt / "1024", ckpt / "4096")
    (ckpt / "4096" / MANIFEST_FILE).unlink()
    assert latest_checkpoint(run_dir) == (1024, ckpt / "1024")
    # a resume that reaches a step again replaces that checkpoint whole
    shutil.rmtree(ckpt / "2048.tmp")
    shutil.rmtree(ckpt / "4096")
    before = read_json(ckpt / "1024" / MANIFEST_FILE)
    shutil.rmtree(ckpt / "1024")
    (ckpt / "1024").mkdir()  # debris of an interrupted write, without a manifest
    (ckpt / "1024" / POLICY_FILE).write_bytes(b"")
    _resume(tmp_path)
    assert sorted(p.name for p in ckpt.iterdir()) == ["1024", "512"]
    read_checkpoint(ckpt / "1024", SEED)  # complete and valid
    assert read_json(ckpt / "1024" / MANIFEST_FILE)["format"] == before["format"]


# --------------------------------------------------------------------------- pickles never run


def _write_pickle_checkpoints(ckpt: Path, marker: Path, steps: int = 512) -> None:
    """Crafted SB3 checkpoint files where ``CheckpointCallback`` put them: a zip whose ``data``
    holds a cloudpickled payload, and a VecNormalize pickle that is one."""
    from stable_baselines3.common.save_util import data_to_json

    with zipfile.ZipFile(ckpt / f"ppo_{steps}_steps.zip", "w") as z:
        z.writestr("data", data_to_json({"policy_class": _Payload(marker)}))
    (ckpt / f"ppo_vecnormalize_{steps}_steps.pkl").write_bytes(pickle.dumps(_Payload(marker)))


def _poison(folder: Path, name: str, marker: Path) -> None:
    """Replace ``folder/name`` with a pickled payload and forge the manifest."""
    path = folder / name
    if name.endswith(".npz"):
        np.savez(path, **{"obs_mean.goal": np.array([_Payload(marker)], dtype=object)})
    else:
        torch.save({"weights": _Payload(marker)}, path)
    _forge_manifest(folder)


def test_crafted_files_really_are_code(tmp_path: Path) -> None:
    """The control: what the tests below refuse does run code when loaded the SB3 way."""
    from stable_baselines3.common.save_util import load_from_zip_file

    marker = tmp_path / "code_ran"
    _write_pickle_checkpoints(tmp_path, marker)
    load_from_zip_file(tmp_path / "ppo_512_steps.zip", device="cpu")
    assert marker.exists()
    marker.unlink()
    with open(tmp_path / "ppo_vecnormalize_512_steps.pkl", "rb") as f:
        pickle.load(f)
    assert marker.exists()
    marker.unlink()
    _poison_target = tmp_path / "folder"
    _poison_target.mkdir()
    torch.save({"weights": _Payload(marker)}, _poison_target / POLICY_FILE)
    torch.load(_poison_target / POLICY_FILE, weights_only=False)
    assert marker.exists()


def test_resume_never_loads_pickle_checkpoints(run, tmp_path: Path) -> None:
    marker = tmp_path / "code_ran"
    run_dir = _copy_run(run[0], tmp_path, drop=("512", "1024"))
    _write_pickle_checkpoints(run_dir / "checkpoints", marker)
    assert latest_checkpoint(run_dir) is None
    with pytest.raises(SafeFormatError, match=r"ppo_512_steps.zip.* are SB3 pickles.*never loaded"):
        _resume(tmp_path)
    assert not marker.exists()


@pytest.mark.parametrize("name", [POLICY_FILE, OPTIMIZER_FILE, NORM_FILE])
def test_resume_refuses_a_pickle_in_a_checkpoint_with_a_forged_manifest(
    run, tmp_path: Path, name: str
) -> None:
    marker = tmp_path / "code_ran"
    run_dir = _copy_run(run[0], tmp_path, drop=())
    ckpt = run_dir / "checkpoints"
    _write_pickle_checkpoints(ckpt, marker, steps=1024)  # the old layout beside it, too
    _poison(ckpt / "1024", name, marker)
    pattern = "not a plain state_dict" if name.endswith(".pt") else "not a readable .npz"
    with pytest.raises(SafeFormatError, match=rf"1024/{re.escape(name)}: {pattern}") as exc:
        train(tiny_task(), SEED, timesteps=2048, out=tmp_path, resume=True, verbose=0)
    assert exc.type is SafeFormatError
    assert not marker.exists()


@pytest.mark.parametrize("layout", ["pickle_only", "forged_folder"])
def test_cli_resume_refuses_crafted_checkpoints_in_one_line(
    run, tmp_path: Path, capsys: pytest.CaptureFixture, layout: str
) -> None:
    """``auvbench train --resume`` on a crafted run folder (of a registered task): exit status
    2, one line naming the refusal, and no code run."""
    marker = tmp_path / "code_ran"
    crafted = tmp_path / f"GNRON__ppo__{SEED}"
    shutil.copytree(run[0], crafted)
    ckpt = crafted / "checkpoints"
    if layout == "pickle_only":
        for steps in ("512", "1024"):
            shutil.rmtree(ckpt / steps)
        expected = "are SB3 pickles"
    else:
        _poison(ckpt / "1024", POLICY_FILE, marker)
        expected = "not a plain state_dict"
    _write_pickle_checkpoints(ckpt, marker, steps=1024)
    argv = ["train", "--task", "GNRON", "--seed", str(SEED), "--resume", "--timesteps", "2048"]
    assert cli_main([*argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if line.startswith("auvbench: error: ")]
    assert len(errors) == 1 and expected in errors[0] and "Traceback" not in err
    assert not marker.exists()


# --------------------------------------------------------------------------- bounded safe folders


def _agent_copy(run, tmp_path: Path) -> Path:
    folder = tmp_path / "agent"
    shutil.copytree(run[0] / "agent", folder)
    return folder


def _set(path: tuple, value):
    def edit(meta: dict) -> None:
        node = meta
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value

    return edit


BIG = [MAX_LAYER_UNITS] * MAX_NET_LAYERS  # each layer in bounds, the whole far too big


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (_set(("policy_kwargs", "net_arch", "pi"), [64] * 9), "net_arch.pi: at most 8 layers"),
        (
            _set(("policy_kwargs", "net_arch", "vf"), [64, 100_000]),
            "net_arch.vf[1]: must be at most 4096 units, got 100000",
        ),
        (_set(("policy_kwargs", "net_arch", "pi"), [64, 0]), "net_arch.pi[1]: must be > 0"),
        (_set(("policy_kwargs", "net_arch", "pi"), [64, True]), "pi[1]: expected an integer"),
        (_set(("policy_kwargs", "net_arch", "pi"), [64.0]), "pi[0]: expected an integer"),
        (_set(("policy_kwargs", "net_arch", "qf"), [64]), "net_arch key 'qf': unknown key"),
        (_set(("policy_kwargs", "net_arch"), "huge"), "net_arch: expected a list"),
        (_set(("policy_kwargs", "net_arch"), BIG), "net_arch: the policy would have"),
        (_set(("policy_kwargs", "net_arch"), {"pi": BIG, "vf": []}), "more than 10000000"),
        (_set(("policy_kwargs", "log_std_init"), math.nan), "policy_kwargs.log_std_init: must"),
        (_set(("policy_kwargs", "log_std_init"), 1e6), "policy_kwargs.log_std_init: must"),
        (_set(("policy_kwargs", "log_std_init"), "0"), "policy_kwargs.log_std_init: must"),
        (_set(("policy_kwargs", "ortho_init"), 1), "policy_kwargs.ortho_init: expected a bool"),
        (_set(("policy_kwargs", "activation_fn"), 3), "policy_kwargs.activation_fn: expected"),
        (_set(("policy_kwargs", "features_extractor_class"), "x"), "unknown policy_kwargs key"),
        (
            _set(("observation_space", "spaces", "goal", "shape"), [100_000, 100_000]),
            "observation_space.spaces.goal.shape: [100000, 100000] holds 10000000000 values",
        ),
        (
            _set(("observation_space", "spaces", "goal", "shape"), [1, 1, 1, 5]),
            "observation_space.spaces.goal.shape: expected a list of at most 3",
        ),
        (
            _set(("observation_space", "spaces", "goal", "shape"), [4]),
            "observation_space.spaces.goal.low: shape [5] does not match the shape [4]",
        ),
        (
            _set(("observation_space", "spaces", "goal", "dtype"), "object"),
            "observation_space.spaces.goal.dtype: expected one of",
        ),
        (
            _set(("observation_space", "spaces", "goal", "low"), [math.nan] * 5),
            "observation_space.spaces.goal.low: NaN bound",
        ),
        (
            _set(("observation_space", "spaces", "goal", "type"), "Dict"),
            "observation_space.spaces.goal: expected a Box space",
        ),
        (_set(("action_space", "shape"), [2, 1]), "action_space.low: shape [2] does not match"),
        (_set(("observation_space",), {"type": "Tuple"}), "observation_space: unknown space"),
    ],
)
def test_agent_description_out_of_bounds_is_refused(run, tmp_path: Path, edit, field) -> None:
    """A regenerated manifest does not get an unbounded or ill-typed agent.json built: refused
    before the policy is allocated, naming the file and the field."""
    folder = _agent_copy(run, tmp_path)
    meta = json.loads((folder / AGENT_FILE).read_text())
    edit(meta)
    (folder / AGENT_FILE).write_text(json.dumps(meta))
    _forge_manifest(folder)
    where = re.escape(str(folder / AGENT_FILE))
    with pytest.raises(SafeFormatError, match=f"{where}: .*{re.escape(field)}") as exc:
        load_safe(folder)
    assert exc.type is SafeFormatError


def _nan_weight(state: dict) -> None:
    state["action_net.weight"][0, 0] = math.nan


def _inf_log_std(state: dict) -> None:
    state["log_std"][:] = math.inf


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (_nan_weight, "tensor 'action_net.weight' has non-finite values"),
        (_inf_log_std, "tensor 'log_std' has non-finite values"),
        ("truncate", "not a readable torch file"),
        ("empty", "not a readable torch file"),
        ("junk", "not a plain state_dict"),  # read as a (legacy) pickle stream, refused
        ("int_tensor", "not a state_dict of float tensors"),
    ],
)
def test_damaged_policy_is_refused_naming_the_file(run, tmp_path, damage, message) -> None:
    folder = _agent_copy(run, tmp_path)
    path = folder / POLICY_FILE
    data = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "empty":
        path.write_bytes(b"")
    elif damage == "junk":
        path.write_bytes(b"not a tensor file" * 8)
    elif damage == "int_tensor":
        state = torch.load(path, weights_only=True)
        state["log_std"] = torch.zeros(2, dtype=torch.int64)
        torch.save(state, path)
    else:
        state = torch.load(path, weights_only=True)
        damage(state)
        torch.save(state, path)
    _forge_manifest(folder)
    with pytest.raises(
        SafeFormatError, match=f"{re.escape(str(path))}: {re.escape(message)}"
    ) as exc:
        load_safe(folder)
    assert exc.type is SafeFormatError


@pytest.mark.parametrize(
    ("array", "value", "message"),
    [
        ("obs_mean.goal", [math.nan] + [0.0] * 4, "array 'obs_mean.goal' has non-finite values"),
        ("obs_var.goal", [1.0, -0.5, 1.0, 1.0, 1.0], "array 'obs_var.goal' has negative values"),
        ("obs_var.attitude", math.inf, "array 'obs_var.attitude' has non-finite values"),
        ("obs_count.goal", -3.0, "array 'obs_count.goal' has negative values"),
        ("ret_var", math.nan, "array 'ret_var' has non-finite values"),
        ("ret_count", [1.0, 2.0], "array 'ret_count' must be a scalar"),
        ("obs_mean.goal", [0.0, 0.0], "array 'obs_mean.goal' has shape [2], the observation"),
        ("obs_mean.goal", "abc", "array 'obs_mean.goal' is not numeric"),
        ("truncate", None, "not a readable .npz"),
        ("empty", None, "not a readable .npz"),
        ("junk", None, "not a readable .npz"),
    ],
)
def test_damaged_statistics_are_refused_naming_the_file(run, tmp_path, array, value, message):
    folder = _agent_copy(run, tmp_path)
    path = folder / NORM_FILE
    data = path.read_bytes()
    if array == "truncate":
        path.write_bytes(data[: len(data) // 2])
    elif array == "empty":
        path.write_bytes(b"")
    elif array == "junk":
        path.write_bytes(b"PK\x03\x04" + b"junk" * 20)
    else:
        with np.load(path) as npz:
            arrays = dict(npz)
        original = arrays[array]
        scalar = isinstance(value, float) and original.ndim > 0
        arrays[array] = np.full_like(original, value) if scalar else np.asarray(value)
        np.savez(path, **arrays)
    _forge_manifest(folder)
    with pytest.raises(
        SafeFormatError, match=f"{re.escape(str(path))}: {re.escape(message)}"
    ) as exc:
        load_safe(folder)
    assert exc.type is SafeFormatError


@pytest.mark.parametrize(
    ("name", "damage", "message"),
    [
        (STATE_JSON, ("seed", SEED + 1), "seed: 3, but the run's seed is 2"),
        (STATE_JSON, ("num_timesteps", 64), "num_timesteps: 64 in the checkpoint of step 512"),
        (STATE_JSON, ("n_updates", -1), "n_updates: expected an integer >= 0"),
        (STATE_JSON, ("progress_remaining", math.inf), "progress_remaining: must be finite"),
        (STATE_JSON, ("ep_success_buffer", [1]), "ep_success_buffer: expected"),
        (STATE_JSON, ("normalization", None), "normalization: expected a mapping"),
        (OPTIMIZER_FILE, "nan", "tensor \"state[0]['exp_avg']\" has non-finite values"),
        (OPTIMIZER_FILE, "truncate", "not a readable torch file"),
        (OPTIMIZER_FILE, "list", "not an optimizer state_dict"),
        (NORM_FILE, "negative", "array 'ret_var' has negative values"),
        (POLICY_FILE, "empty", "not a readable torch file"),
    ],
)
def test_damaged_checkpoint_is_refused_naming_the_file(run, tmp_path, name, damage, message):
    folder = tmp_path / "512"
    shutil.copytree(run[0] / "checkpoints" / "512", folder)
    path = folder / name
    if name == STATE_JSON:
        state = json.loads(path.read_text())
        state[damage[0]] = damage[1]
        path.write_text(json.dumps(state))
    elif damage == "nan":
        optimizer = torch.load(path, weights_only=True)
        optimizer["state"][0]["exp_avg"][0] = math.nan
        torch.save(optimizer, path)
    elif damage == "truncate":
        path.write_bytes(path.read_bytes()[:100])
    elif damage == "list":
        torch.save([torch.zeros(1)], path)
    elif damage == "negative":
        with np.load(path) as npz:
            arrays = dict(npz)
        arrays["ret_var"] = np.asarray(-1.0)
        np.savez(path, **arrays)
    else:
        path.write_bytes(b"")
    _forge_manifest(folder)
    with pytest.raises(
        SafeFormatError, match=f"{re.escape(str(path))}: {re.escape(message)}"
    ) as exc:
        read_checkpoint(folder, SEED)
    assert exc.type is SafeFormatError


def test_unforged_damage_is_a_checksum_mismatch(run, tmp_path: Path) -> None:
    folder = tmp_path / "512"
    shutil.copytree(run[0] / "checkpoints" / "512", folder)
    (folder / OPTIMIZER_FILE).write_bytes(b"")
    with pytest.raises(SafeFormatError, match="SHA-256 mismatch for optimizer.pt"):
        read_checkpoint(folder, SEED)


@pytest.mark.parametrize(
    "net_arch",
    [None, [], [32], [16, 8], {"pi": [64, 64], "vf": [64, 64]}, {"pi": [7]}, {"vf": [5, 3]}],
)
def test_parameter_count_is_that_of_the_built_policy(net_arch) -> None:
    """The bound is checked on a count made without building the policy: it is exact."""
    from stable_baselines3.common.policies import MultiInputActorCriticPolicy

    from auvbench.envs import AUVEnv

    env = AUVEnv(tiny_task())
    kwargs = {} if net_arch is None else {"net_arch": net_arch}
    policy = MultiInputActorCriticPolicy(
        env.observation_space, env.action_space, lambda _: 0.0, **kwargs
    )
    expected = sum(p.numel() for p in policy.parameters())
    assert policy_parameter_count(env.observation_space, env.action_space, kwargs) == expected
    big = policy_parameter_count(env.observation_space, env.action_space, {"net_arch": BIG})
    assert big > MAX_POLICY_PARAMETERS


def test_config_bounds_the_network_too() -> None:
    """A run.json or hyperparameter file cannot ask for an unbounded network either."""
    with pytest.raises(ConfigError, match=r"net_arch.pi\[0\]: must be at most 4096 units"):
        quick_config(net_arch={"pi": [5000], "vf": [64]})
    with pytest.raises(ConfigError, match="net_arch.vf: at most 8 layers"):
        quick_config(net_arch={"pi": [64], "vf": [8] * 9})
    with pytest.raises(ConfigError, match="log_std_init: must be in"):
        quick_config(log_std_init=-50.0)


def test_space_json_of_the_env_round_trips_within_bounds() -> None:
    from auvbench.agents.safe_io import space_to_json
    from auvbench.envs import AUVEnv

    env = AUVEnv(tiny_task())
    for space in (env.observation_space, env.action_space):
        assert space_from_json(json.loads(json.dumps(space_to_json(space)))) == space


def test_nothing_in_the_package_unpickles_without_the_trust_flag() -> None:
    """Every unpickling call in ``auvbench/`` sits in the one function behind ``trust_pickle``."""
    import auvbench

    root = Path(auvbench.__file__).parent
    risky = re.compile(
        r"pickle\.loads?\(|\b(PPO|SAC|TD3|RecurrentPPO|A2C|DQN)\.load\(|model_class\(.*\)\.load\(|"
        r"VecNormalize\.load\(|load_from_zip_file|"
        r"allow_pickle=True|weights_only=False|joblib\.load|torch\.load\("
    )
    found = []
    for path in sorted(root.rglob("*.py")):
        for number, line in enumerate(path.read_text().splitlines(), 1):
            code = line.split("#")[0]
            if risky.search(code) and "weights_only=True" not in code:
                found.append(f"{path.relative_to(root)}:{number}")
    tree = ast.parse((root / "agents" / "planner.py").read_text())
    (trusted,) = [n for n in ast.walk(tree) if getattr(n, "name", None) == "_load_trusted_zip"]
    assert len(found) == 2  # model_class(algo).load (SB3's PPO.load, ...) and pickle.load
    for where in found:
        name, number = where.rsplit(":", 1)
        assert name == "agents/planner.py" and trusted.lineno <= int(number) <= trusted.end_lineno
    callers = [n for n in ast.walk(tree) if isinstance(n, ast.Call)
               and getattr(n.func, "id", None) == "_load_trusted_zip"]  # fmt: skip
    assert len(callers) == 1  # in PPOPlanner, right after the trust_pickle check
