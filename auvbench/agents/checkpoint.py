"""Training checkpoints that resume a run without unpickling anything.

SB3's ``CheckpointCallback`` writes an SB3 ``.zip`` (cloudpickled objects) and a
``VecNormalize`` pickle: resuming from a run folder someone else made would run their code.
A checkpoint here is a folder ``checkpoints/<N>/`` (``N`` = training steps) in the same spirit
as the safe agent format (:mod:`auvbench.agents.safe_io`, whose readers and manifest it uses)::

    policy.pt          the policy's state_dict (torch.save; read with torch.load(weights_only=True))
    optimizer.pt       the Adam optimizer's state_dict (moments, step counts, settings; likewise);
                       for SAC and TD3 a mapping of their optimizers' state_dicts by attribute
                       path (``actor.optimizer``, ``critic.optimizer``, SAC's
                       ``ent_coef_optimizer``)
    vecnormalize.npz   the training VecNormalize statistics, float64 (ObsNormalizer.arrays())
    state.json         the scalar training state that PPO.load restored: num_timesteps,
                       n_updates, episode_num, progress_remaining, the run seed, the
                       algorithm (``ppo`` if absent), SAC's learned log entropy coefficient,
                       the
                       normalisation settings, and the last episodes' records (SB3's
                       ep_info_buffer and ep_success_buffer; they feed the rollout/ logs only)
    curriculum.json    the curriculum state (runs with a curriculum only)
    manifest.json      format, version and the SHA-256 of every file above (written last)

A checkpoint is written under a temporary name (``<N>.tmp``) and renamed once complete, so a
folder named ``<N>`` with a manifest is complete (:func:`latest_checkpoint` takes only those).
Reading it (:func:`read_checkpoint`) checks the manifest, then every file by type, range and
finiteness, and refuses anything but tensors, JSON and plain arrays
(:class:`~auvbench.agents.safe_io.SafeFormatError`, naming the file and the field).

Resuming builds the PPO model exactly as a fresh run does (``PPO(..., seed=seed)``) and loads
the state into it (:meth:`SavedCheckpoint.restore`). SB3's ``PPO.load`` also constructs the
model and seeds it in ``_setup_model`` (``set_random_seed(seed)``, then the policy's
initialisation draws), and then loads the same state dicts, so a resumed run is the run that
``PPO.load`` of the same state would have given, bit for bit (tested). The same holds for
RecurrentPPO, SAC and TD3 (``SAC.load``, ...), except that SAC's and TD3's replay buffer is not
kept (SB3's ``CheckpointCallback`` does not keep it by default either): a resumed off-policy
run starts with an empty buffer.
"""

from __future__ import annotations

import json
import math
import re
import shutil
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from auvbench.agents.config import Curriculum
from auvbench.agents.curriculum import STATE_FILE, ToleranceCurriculum, save_state
from auvbench.agents.obs_normalizer import ObsNormalizer
from auvbench.agents.safe_files import (
    MANIFEST_FILE,
    NORM_FILE,
    POLICY_FILE,
    SafeFormatError,
    check_finite,
    check_manifest,
    read_arrays,
    read_json,
    read_state_dict,
    read_torch,
    write_manifest,
)

#: Format name and version of a checkpoint's ``manifest.json``.
CHECKPOINT_FORMAT = "auvbench-ppo-checkpoint"
CHECKPOINT_VERSION = 1
OPTIMIZER_FILE = "optimizer.pt"
STATE_JSON = "state.json"
#: Files a checkpoint may hold (the last only with a curriculum).
CHECKPOINT_FILES = (POLICY_FILE, OPTIMIZER_FILE, NORM_FILE, STATE_JSON, STATE_FILE)
REQUIRED_FILES = (POLICY_FILE, OPTIMIZER_FILE, NORM_FILE, STATE_JSON)
#: Most episode records in ``state.json`` (SB3 keeps ``stats_window_size``, 100 by default).
MAX_EPISODE_RECORDS = 10_000
#: Optimizer settings that are not compared with the run's own (the learning rate follows the
#: schedule and is set before every update).
_SCHEDULED = ("params", "lr", "initial_lr")
_STEPS = re.compile(r"[0-9]+")
#: The one optimizer of PPO and RecurrentPPO (``optimizer.pt`` holds its state_dict itself).
ON_POLICY_OPTIMIZER = "policy.optimizer"
#: The file names of SB3's ``CheckpointCallback`` (the format before this one; never read).
PICKLE_CHECKPOINTS = ("ppo_*_steps.zip", "ppo_vecnormalize_*_steps.pkl")


class Checkpoint(NamedTuple):
    """A complete checkpoint folder of a run."""

    steps: int
    """Training steps at the checkpoint."""
    folder: Path
    """``<run>/checkpoints/<steps>``."""


def latest_checkpoint(run_dir: str | Path) -> Checkpoint | None:
    """The newest complete checkpoint of a run (a ``checkpoints/<N>/`` folder with its
    manifest; a folder still being written has a temporary name), or ``None``."""
    folder = Path(run_dir) / "checkpoints"
    found = [
        Checkpoint(int(d.name), d)
        for d in (folder.iterdir() if folder.is_dir() else ())
        if _STEPS.fullmatch(d.name) and (d / MANIFEST_FILE).is_file()
    ]
    return max(found) if found else None


def pickle_checkpoints(run_dir: str | Path) -> list[Path]:
    """SB3 pickle checkpoints in a run folder (the old format, which is never loaded)."""
    folder = Path(run_dir) / "checkpoints"
    return sorted(p for pattern in PICKLE_CHECKPOINTS for p in folder.glob(pattern))


def _plain(value: Any) -> Any:
    """A Monitor record's value as JSON data (numpy scalars as Python ones)."""
    return value.item() if isinstance(value, np.generic) else value


def save_checkpoint(
    folder: str | Path, model: Any, venv: Any, curriculum: ToleranceCurriculum | None = None
) -> Path:
    """Write ``folder/<N>/`` (``N = model.num_timesteps``; see the module docstring) under a
    temporary name, then rename it (replacing an older one of the same step).

    :param folder: the run's ``checkpoints`` folder.
    :param model: the SB3 ``PPO`` being trained.
    :param venv: its training ``VecNormalize``.
    :param curriculum: the run's curriculum, or ``None``.
    :return: the checkpoint folder.
    """
    import torch

    from auvbench.agents.algos import algo_of, optimizers

    folder = Path(folder)
    steps = int(model.num_timesteps)
    algo = algo_of(model)
    final, tmp = folder / str(steps), folder / f"{steps}.tmp"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    policy = {k: v.detach().cpu().clone() for k, v in model.policy.state_dict().items()}
    torch.save(policy, tmp / POLICY_FILE)
    states = {name: opt.state_dict() for name, opt in optimizers(model).items()}
    single = list(states) == [ON_POLICY_OPTIMIZER]  # PPO's format: the one state_dict
    torch.save(states[ON_POLICY_OPTIMIZER] if single else states, tmp / OPTIMIZER_FILE)
    normalizer = ObsNormalizer.from_vec_normalize(venv)
    np.savez(tmp / NORM_FILE, **normalizer.arrays())
    state = {
        "num_timesteps": steps,
        "n_updates": int(model._n_updates),
        "episode_num": int(model._episode_num),
        "progress_remaining": float(model._current_progress_remaining),
        "seed": model.seed,
        "algo": algo,
        "normalization": normalizer.settings(),
        "ep_info_buffer": [
            {k: _plain(v) for k, v in info.items()} for info in (model.ep_info_buffer or ())
        ],
        "ep_success_buffer": [bool(s) for s in (model.ep_success_buffer or ())],
    }
    if getattr(model, "log_ent_coef", None) is not None:  # SAC's learned entropy coefficient
        state["log_ent_coef"] = float(model.log_ent_coef.detach().item())
    (tmp / STATE_JSON).write_text(json.dumps(state, indent=1) + "\n")
    files = list(REQUIRED_FILES)
    if curriculum is not None:
        save_state(tmp / STATE_FILE, curriculum)
        files.append(STATE_FILE)
    write_manifest(tmp, files, CHECKPOINT_FORMAT, CHECKPOINT_VERSION)
    old = folder / f"{steps}.old"
    if final.exists():
        shutil.rmtree(old, ignore_errors=True)
        final.rename(old)
    tmp.rename(final)
    shutil.rmtree(old, ignore_errors=True)
    return final


@dataclass
class SavedCheckpoint:
    """A checkpoint read and checked by :func:`read_checkpoint`, ready to :meth:`restore`."""

    folder: Path
    """The checkpoint folder."""
    steps: int
    """Training steps at the checkpoint."""
    policy: dict[str, Any]
    """The policy's state_dict."""
    optimizer: dict[str, Any]
    """The optimizers' state_dicts by attribute path (PPO: ``policy.optimizer`` only)."""
    normalizer: ObsNormalizer
    """The training ``VecNormalize`` statistics."""
    state: dict[str, Any]
    """The contents of ``state.json``."""
    curriculum: ToleranceCurriculum | None
    """The curriculum at the checkpoint, or ``None``."""

    def restore(self, model: Any, venv: Any) -> None:
        """Load the checkpoint into a model and a ``VecNormalize`` built as a fresh run builds
        them: what ``PPO.load`` (``set_parameters``) and ``VecNormalize.load`` restored.

        :raises SafeFormatError: the state does not fit the run's model (naming the file).
        """
        try:
            model.policy.load_state_dict(self.policy, strict=True)
        except RuntimeError as exc:
            raise SafeFormatError(
                f"{self.folder / POLICY_FILE}: does not fit the run's policy ({exc})"
            ) from None
        from auvbench.agents.algos import optimizers

        mine = optimizers(model)
        if set(mine) != set(self.optimizer):
            raise SafeFormatError(
                f"{self.folder / OPTIMIZER_FILE}: optimizers {sorted(self.optimizer)}; the run's "
                f"model has {sorted(mine)}"
            )
        for name, optimizer in mine.items():
            self._check_optimizer_settings(name, optimizer.state_dict()["param_groups"])
            try:
                optimizer.load_state_dict(self.optimizer[name])
            except (KeyError, TypeError, ValueError, RuntimeError, IndexError) as exc:
                raise SafeFormatError(
                    f"{self.folder / OPTIMIZER_FILE}: does not fit the run's {name} ({exc!r})"
                ) from None
        if "log_ent_coef" in self.state:
            import torch

            with torch.no_grad():
                model.log_ent_coef.fill_(self.state["log_ent_coef"])
        self.normalizer.restore(venv, self.folder / NORM_FILE)
        state = self.state
        model.num_timesteps = state["num_timesteps"]
        model._n_updates = state["n_updates"]
        model._episode_num = state["episode_num"]
        model._current_progress_remaining = state["progress_remaining"]
        window = model._stats_window_size
        model.ep_info_buffer = deque(state["ep_info_buffer"], maxlen=window)
        model.ep_success_buffer = deque(state["ep_success_buffer"], maxlen=window)
        model._last_obs = None  # the envs are new: reset them (as PPO.load does)

    def _check_optimizer_settings(self, name: str, groups: list[dict[str, Any]]) -> None:
        path = self.folder / OPTIMIZER_FILE
        saved = self.optimizer[name].get("param_groups")
        if not isinstance(saved, list) or len(saved) != len(groups):
            raise SafeFormatError(f"{path}: param_groups do not match the run's optimizer")
        for i, (theirs, mine) in enumerate(zip(saved, groups, strict=True)):
            if not isinstance(theirs, dict):
                raise SafeFormatError(f"{path}: param_groups[{i}]: expected a mapping")
            for key, value in mine.items():
                if key not in _SCHEDULED and key in theirs and theirs[key] != value:
                    raise SafeFormatError(
                        f"{path}: param_groups[{i}][{key!r}] is {theirs[key]!r}; the run's "
                        f"optimizer has {value!r}"
                    )


def _count(state: dict[str, Any], key: str, where: Path) -> int:
    value = state.get(key)
    if not isinstance(value, int) or isinstance(value, bool) or value < 0:
        raise SafeFormatError(f"{where}: {key}: expected an integer >= 0, got {value!r}")
    return value


def _check_state(state: dict[str, Any], steps: int, seed: int, algo: str, where: Path) -> None:
    """The fields of ``state.json``, by type and range."""
    if state.get("algo", "ppo") != algo:
        raise SafeFormatError(
            f"{where}: algo: {state.get('algo')!r}, but the run trains {algo} (a checkpoint of "
            "another run)"
        )
    if "log_ent_coef" in state:
        value = state["log_ent_coef"]
        if (
            not isinstance(value, (int, float))
            or isinstance(value, bool)
            or not math.isfinite(value)
        ):
            raise SafeFormatError(f"{where}: log_ent_coef: expected a finite number, got {value!r}")
    if _count(state, "num_timesteps", where) != steps:
        raise SafeFormatError(
            f"{where}: num_timesteps: {state['num_timesteps']} in the checkpoint of step {steps}"
        )
    _count(state, "n_updates", where)
    _count(state, "episode_num", where)
    progress = state.get("progress_remaining")
    if not isinstance(progress, (int, float)) or isinstance(progress, bool):
        raise SafeFormatError(f"{where}: progress_remaining: expected a number, got {progress!r}")
    if not math.isfinite(progress):
        raise SafeFormatError(f"{where}: progress_remaining: must be finite, got {progress!r}")
    state["progress_remaining"] = float(progress)
    if state.get("seed") != seed or isinstance(state.get("seed"), bool):
        raise SafeFormatError(
            f"{where}: seed: {state.get('seed')!r}, but the run's seed is {seed} (a checkpoint "
            "of another run)"
        )
    infos, successes = state.get("ep_info_buffer"), state.get("ep_success_buffer")
    scalar = (int, float, bool, str, type(None))
    if (
        not isinstance(infos, list)
        or len(infos) > MAX_EPISODE_RECORDS
        or not all(
            isinstance(info, dict) and all(isinstance(v, scalar) for v in info.values())
            for info in infos
        )
    ):
        raise SafeFormatError(
            f"{where}: ep_info_buffer: expected at most {MAX_EPISODE_RECORDS} records of "
            "scalar values"
        )
    if (
        not isinstance(successes, list)
        or len(successes) > MAX_EPISODE_RECORDS
        or not all(isinstance(s, bool) for s in successes)
    ):
        raise SafeFormatError(
            f"{where}: ep_success_buffer: expected at most {MAX_EPISODE_RECORDS} booleans"
        )


def read_checkpoint(
    folder: str | Path, seed: int, curriculum: Curriculum | None = None, algo: str = "ppo"
) -> SavedCheckpoint:
    """Read and check a checkpoint folder; nothing in it is unpickled.

    :param folder: ``<run>/checkpoints/<N>``.
    :param seed: the run's seed (the checkpoint must be of this run).
    :param algo: the run's algorithm (the checkpoint must be of it).
    :param curriculum: the run's curriculum settings, or ``None`` (then the checkpoint must
        have no curriculum state).
    :raises SafeFormatError: a missing or modified file (see
        :func:`~auvbench.agents.safe_io.check_manifest`), a pickled object, a damaged file,
        a value out of range or non-finite, naming the file and the field.
    :raises FileNotFoundError: the run has a curriculum, the checkpoint no curriculum state.
    """
    folder = Path(folder)
    if not _STEPS.fullmatch(folder.name):
        raise SafeFormatError(f"{folder}: a checkpoint folder is named by its step count")
    steps = int(folder.name)
    manifest = check_manifest(
        folder,
        fmt=CHECKPOINT_FORMAT,
        version=CHECKPOINT_VERSION,
        files=CHECKPOINT_FILES,
        required=REQUIRED_FILES,
        what="checkpoint folder",
    )
    state = read_json(folder / STATE_JSON)
    _check_state(state, steps, seed, algo, folder / STATE_JSON)
    policy = read_state_dict(folder / POLICY_FILE)
    optimizer = _read_optimizers(folder / OPTIMIZER_FILE, algo)
    normalizer = ObsNormalizer.from_arrays(
        state.get("normalization"),
        read_arrays(folder / NORM_FILE),
        folder / NORM_FILE,
        f"{folder / STATE_JSON}: normalization",
    )
    tolerance = None
    state_file = folder / STATE_FILE
    if curriculum is None:
        if STATE_FILE in manifest["sha256"]:
            raise SafeFormatError(f"{state_file}: a curriculum state, but the run has none")
    elif STATE_FILE not in manifest["sha256"]:
        raise FileNotFoundError(
            f"cannot resume: the run has a curriculum but {state_file} is missing"
        )
    else:
        try:
            tolerance = ToleranceCurriculum(curriculum, read_json(state_file))
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise SafeFormatError(f"{state_file}: invalid curriculum state ({exc!r})") from None
    return SavedCheckpoint(folder, steps, policy, optimizer, normalizer, state, tolerance)


def _read_optimizers(path: Path, algo: str) -> dict[str, Any]:
    """``optimizer.pt``: PPO's one optimizer state_dict, or SAC's and TD3's mapping of them,
    each checked to be a ``{state, param_groups}`` of finite tensors; by attribute path."""
    from auvbench.agents.algos import ALGORITHMS

    data = read_torch(path)
    names = ALGORITHMS[algo].optimizers
    single = names == (ON_POLICY_OPTIMIZER,)
    states = {ON_POLICY_OPTIMIZER: data} if single else data
    if not isinstance(states, dict) or not single and not set(states) <= set(names):
        raise SafeFormatError(f"{path}: expected a mapping of the optimizers {list(names)}")
    for name, value in states.items():
        if not isinstance(value, dict) or set(value) != {"state", "param_groups"}:
            which = "" if single else f"{name}: "
            raise SafeFormatError(
                f"{path}: {which}not an optimizer state_dict (state, param_groups)"
            )
    check_finite(data, path)
    return states


#: What a resumed model's ``_last_obs`` holds until its session starts: not ``None``, so SB3's
#: ``_setup_learn`` does not reset the envs (that reset would update the normalisation
#: statistics once more than the uninterrupted run did); :func:`start_session` resets them.
SESSION_PENDING = "session pending"


def start_session(model: Any, seed: int, steps: int) -> None:
    """Start the training session at ``steps``, in an uninterrupted run (right after its
    checkpoint at ``steps``) and in a run resumed from that checkpoint alike: global random
    streams re-seeded with :func:`~auvbench.agents.seeding.session_seed`, training seeds
    re-keyed on ``steps`` (:func:`~auvbench.agents.venvs.rekey_train_venv`, the envs seeded as
    SB3 seeds them at the start), every env reset, a recurrent policy's state cleared. After
    it, the run depends only on what the checkpoint holds, so a resume is the uninterrupted
    run, bit for bit (on-policy algorithms; an off-policy run's replay buffer is not kept).

    :param model: the SB3 model being trained (its ``env`` is the training ``VecNormalize``).
    :param seed: the run seed.
    :param steps: the step count the session starts at.
    """
    import torch
    from stable_baselines3.common.utils import set_random_seed

    from auvbench.agents.seeding import session_seed
    from auvbench.agents.venvs import rekey_train_venv

    env = model.env
    derived = session_seed(seed, steps)
    set_random_seed(derived)
    model.action_space.seed(derived)
    rekey_train_venv(env, seed, steps)
    env.seed(seed)  # as the model's construction seeds them (``set_random_seed(seed)``)
    model._last_obs = env.reset()
    model._last_episode_starts = np.ones((env.num_envs,), dtype=bool)
    normalizer = model.get_vec_normalize_env()
    if normalizer is not None:
        model._last_original_obs = normalizer.get_original_obs()
    lstm = getattr(model, "_last_lstm_states", None)
    if lstm is not None:  # RecurrentPPO: every env starts a new episode
        with torch.no_grad():
            for state in (*lstm.pi, *lstm.vf):
                state.zero_()


def checkpoint_callback_class() -> type:
    """The SB3 callback class (built on first use, so importing this module needs no SB3)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class SessionCallback(BaseCallback):
        """Checkpoints at session boundaries: at the first rollout start at or after every
        multiple of ``checkpoint_freq`` steps (with nothing collected and not trained on, so the
        checkpoint holds the whole state of an on-policy run), :func:`save_checkpoint` of the
        model, its ``VecNormalize`` and the curriculum, then :func:`start_session` there. A
        resumed run (``start > 0``) starts its session at its first rollout start, without
        saving. ``checkpoint_freq=0``: no checkpoints, only the resumed session's start.

        :param folder: the run's ``checkpoints`` folder.
        :param checkpoint_freq: steps (over all envs) between checkpoints, or 0.
        :param seed: the run seed.
        :param start: the step count the run (re)starts at: 0, or the checkpoint's.
        :param curriculum: the run's curriculum, or ``None``.
        :param verbose: 2: print each checkpoint's folder.
        """

        def __init__(
            self,
            folder: str | Path,
            checkpoint_freq: int,
            seed: int,
            start: int = 0,
            curriculum: ToleranceCurriculum | None = None,
            verbose: int = 0,
        ) -> None:
            super().__init__(verbose)
            self.folder = Path(folder)
            self.checkpoint_freq = checkpoint_freq
            self.seed = seed
            self.curriculum = curriculum
            self._pending = start > 0
            self._next = self._after(start)

        def _after(self, steps: int) -> int | None:
            freq = self.checkpoint_freq
            return None if freq <= 0 else (steps // freq + 1) * freq

        def _on_rollout_start(self) -> None:
            steps = self.model.num_timesteps
            if self._pending:
                self._pending = False
            elif self._next is not None and steps >= self._next:
                venv = self.model.get_vec_normalize_env()
                path = save_checkpoint(self.folder, self.model, venv, self.curriculum)
                if self.verbose >= 2:
                    print(f"Saving checkpoint to {path}")
            else:
                return
            self._next = self._after(steps)
            start_session(self.model, self.seed, steps)

        def _on_step(self) -> bool:
            return True

    return SessionCallback
