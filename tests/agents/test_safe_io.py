"""The safe model format: same actions after save and load, tampering refused, nothing unpickled."""

from __future__ import annotations

import json
import math
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from auvbench.agents import (
    PPOPlanner,
    SafeFormatError,
    UntrustedPickleError,
    load_config,
    load_safe,
    train,
)
from auvbench.agents.planner import _pad_rows
from auvbench.agents.safe_io import (
    MANIFEST_FILE,
    NORM_FILE,
    POLICY_FILE,
    ObsNormalizer,
    sha256_file,
    space_from_json,
    space_to_json,
)
from auvbench.envs import AUVEnv, NoCurrent, Sonar, Sphere, Task


def small_task() -> Task:
    """A small still-water scene with one obstacle in view (so the sonar input varies)."""
    return Task(
        name="Small",
        start=(0.0, 0.0, 0.0),
        goal=(8.0, 0.0, 0.0),
        obstacles=(Sphere((4.0, 1.5, 0.0), 0.8),),
        current=NoCurrent(),
        goal_tolerance=0.5,
        time_limit=10.0,
        attitude_jitter=math.pi / 2,
        domain_low=(-10.0, -10.0, -10.0),
        domain_high=(18.0, 10.0, 10.0),
        sonar=Sonar(n_azimuth=6, n_elevation=3),
    )


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory):
    cfg = load_config(
        "Small", quick=True, overrides={"eval_freq": 0, "checkpoint_freq": 0, "curriculum": None}
    )
    out = tmp_path_factory.mktemp("runs")
    return train(small_task(), 4, config=cfg, out=out, verbose=0, progress_bar=False)


def _observations(n: int = 60, seed: int = 0) -> list[dict[str, np.ndarray]]:
    """Observations from a random-action rollout of the small task."""
    env, rng = AUVEnv(small_task()), np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    while len(out) < n:
        obs, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        out.append(obs)
        if term or trunc:
            obs, _ = env.reset(seed=int(rng.integers(1000)))
            out.append(obs)
    return out


def test_normaliser_equals_vecnormalize(trained) -> None:
    vec = trained.vec_normalize
    assert vec.obs_rms["goal"].count > 100  # statistics were actually accumulated
    norm = ObsNormalizer.from_vec_normalize(vec)
    for obs in _observations(20):
        batched = {k: v[None] for k, v in obs.items()}
        mine, theirs = norm.normalize(batched), vec.normalize_obs(batched)
        for k in obs:
            assert mine[k].dtype == theirs[k].dtype
            assert np.array_equal(mine[k], theirs[k]), k


def test_safe_load_gives_identical_actions(trained) -> None:
    planner = PPOPlanner(trained.agent_dir)
    planner.reset(small_task(), seed=0)
    model, vec = trained.model, trained.vec_normalize
    for obs in _observations():
        # the planner computes deterministic actions on blocks of BLOCK_ROWS rows (so N vehicles
        # act as N single envs); the same computation through the SB3 model:
        block = {k: _pad_rows(v[None]) for k, v in vec.normalize_obs(obs).items()}
        expected = model.predict(block, deterministic=True)[0][0]
        action, state = planner.predict(obs)
        assert state is None and action.shape == (2,) and action.dtype == np.float32
        assert np.array_equal(action, expected.astype(np.float32))
    # Same weights, bit for bit, and the same action distribution (stochastic draws too).
    loaded = load_safe(trained.agent_dir).policy.state_dict()
    for k, v in model.policy.state_dict().items():
        assert torch.equal(loaded[k], v), k
    obs = _observations(1)[0]
    torch.manual_seed(11)
    a, _ = model.predict(vec.normalize_obs(obs), deterministic=False)
    torch.manual_seed(11)
    b, _ = planner.predict(obs, deterministic=False)
    assert np.array_equal(a.astype(np.float32), b)


def test_actions_differ_from_a_fresh_policy(trained) -> None:
    """The comparison above is not vacuous: another policy acts differently."""
    from stable_baselines3.common.policies import MultiInputActorCriticPolicy

    fresh = MultiInputActorCriticPolicy(
        trained.model.observation_space, trained.model.action_space, lambda _: 0.0
    )
    obs = trained.vec_normalize.normalize_obs(_observations(1)[0])
    a, _ = fresh.predict(obs, deterministic=True)
    b, _ = trained.model.predict(obs, deterministic=True)
    assert not np.array_equal(a, b)


@pytest.mark.parametrize("name", [POLICY_FILE, "agent.json", NORM_FILE])
def test_tampered_file_is_refused_naming_it(trained, tmp_path: Path, name: str) -> None:
    folder = tmp_path / "agent"
    shutil.copytree(trained.agent_dir, folder)
    data = bytearray((folder / name).read_bytes())
    data[len(data) // 2] ^= 0x01
    (folder / name).write_bytes(bytes(data))
    with pytest.raises(SafeFormatError, match=f"SHA-256 mismatch for {name}"):
        PPOPlanner(folder)


def test_missing_or_pinned_manifest(trained, tmp_path: Path) -> None:
    folder = tmp_path / "agent"
    shutil.copytree(trained.agent_dir, folder)
    good = sha256_file(folder / MANIFEST_FILE)
    PPOPlanner(folder, manifest_sha256=good)
    with pytest.raises(SafeFormatError, match="SHA-256 mismatch for manifest.json"):
        PPOPlanner(folder, manifest_sha256="0" * 64)
    (folder / NORM_FILE).unlink()
    with pytest.raises(SafeFormatError, match="vecnormalize.npz is listed .* but missing"):
        PPOPlanner(folder)
    (folder / MANIFEST_FILE).unlink()
    with pytest.raises(SafeFormatError, match="no manifest.json"):
        PPOPlanner(folder)


class _Payload:
    """Would create a file when unpickled."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (self.marker,))


def test_pickled_code_is_refused_even_with_a_forged_manifest(trained, tmp_path: Path) -> None:
    """Safety does not rest on the checksums: policy.pt is read with weights_only=True."""
    folder, marker = tmp_path / "agent", tmp_path / "code_ran"
    shutil.copytree(trained.agent_dir, folder)
    torch.save({"weights": _Payload(marker)}, folder / POLICY_FILE)
    manifest = json.loads((folder / MANIFEST_FILE).read_text())
    manifest["sha256"][POLICY_FILE] = sha256_file(folder / POLICY_FILE)
    (folder / MANIFEST_FILE).write_text(json.dumps(manifest))
    with pytest.raises(SafeFormatError, match="not a plain state_dict"):
        PPOPlanner(folder)
    assert not marker.exists()
    # The same holds for the statistics: numpy refuses object arrays without allow_pickle.
    np.save(tmp_path / "x.npy", np.array([_Payload(marker)], dtype=object), allow_pickle=True)
    with pytest.raises(ValueError, match="allow_pickle"):
        np.load(tmp_path / "x.npy", allow_pickle=False)
    assert not marker.exists()


def test_sb3_zip_needs_trust_pickle_and_then_matches(trained) -> None:
    zip_path = trained.run_dir / "model.zip"
    with pytest.raises(UntrustedPickleError, match=r"trust_pickle=True \(CLI: --trust-pickle\)"):
        PPOPlanner(zip_path)
    assert issubclass(UntrustedPickleError, ValueError)  # the CLI prints it as one line
    raw = PPOPlanner(zip_path, trust_pickle=True)
    safe = PPOPlanner(trained.agent_dir)
    for obs in _observations(20):
        assert np.array_equal(raw.predict(obs)[0], safe.predict(obs)[0])
    with pytest.raises(FileNotFoundError, match="vecnormalize"):
        copy = trained.run_dir / "alone" / "model.zip"
        copy.parent.mkdir(exist_ok=True)
        shutil.copy(zip_path, copy)
        PPOPlanner(copy, trust_pickle=True)
    with open(trained.run_dir / "vecnormalize.pkl", "rb") as f:
        assert pickle.load(f).norm_obs  # the trusted form really is a pickle (hence the flag)


def test_planner_refuses_a_task_with_other_observations(trained) -> None:
    planner = PPOPlanner(trained.agent_dir)
    with pytest.raises(ValueError, match="observation space"):
        planner.reset(small_task().replace(sonar=Sonar()), seed=0)


def test_space_json_round_trip() -> None:
    space = AUVEnv(small_task()).observation_space
    again = space_from_json(json.loads(json.dumps(space_to_json(space))))
    assert again == space
