"""One evaluation function for every row of every table: episodes in, per-episode metrics out."""

from __future__ import annotations

import contextlib
import math
import sys
from collections.abc import Iterable, Iterator, Sequence
from contextvars import ContextVar
from typing import Any

import numpy as np
from tqdm import tqdm

from auvbench.baselines.base import Planner
from auvbench.envs.rollout import Episode, Policy, rollout
from auvbench.envs.scenes import env_task
from auvbench.envs.schema import SUCCESS_RADII
from auvbench.envs.tasks import Scene, Task
from auvbench.experiments.registry import make_planner

#: Whether :func:`evaluate` shows a progress bar when its caller does not say
#: (:func:`show_progress` sets it for the command line, whose evaluation runs inside a job).
_PROGRESS: ContextVar[bool] = ContextVar("auvbench_evaluate_progress", default=False)


@contextlib.contextmanager
def show_progress(enabled: bool = True) -> Iterator[None]:
    """Within the block, :func:`evaluate` calls that pass no ``progress`` show a labelled
    progress bar of episodes on stderr (``auvbench evaluate`` runs its job inside one)."""
    token = _PROGRESS.set(enabled)
    try:
        yield
    finally:
        _PROGRESS.reset(token)


#: Distance at which the vehicle-scale success is counted, m (``success_near``, from the closest
#: approach after the fact; ``success_50cm`` is the same radius judged by the env's swept test).
NEAR_DISTANCE = 0.5


def radius_label(radius: float) -> str:
    """The column suffix of a goal radius: ``0.02`` -> ``"2cm"``."""
    return f"{round(100 * radius)}cm"


#: Per radius of :data:`~auvbench.envs.schema.SUCCESS_RADII`: ``(radius m, success column,
#: first-passage time column)``, e.g. ``(0.02, "success_2cm", "time_to_2cm")``.
RADIUS_COLUMNS: tuple[tuple[float, str, str], ...] = tuple(
    (r, f"success_{radius_label(r)}", f"time_to_{radius_label(r)}") for r in SUCCESS_RADII
)

#: Per-episode metrics, in CSV column order (SPEC section 8). ``success`` is judged at the task's
#: tolerance (the env's termination); ``success_2cm`` ... ``success_50cm`` and ``time_to_2cm`` ...
#: ``time_to_50cm`` are the env's own record of success at each goal radius (``info["success_at"]``
#: and ``info["passage_time"]``: the swept path's first passage within r before any collision; time
#: NaN if never). ``success_near`` / ``time_to_near`` are the older form of the 0.5 m column, from
#: the closest approach after the fact (it also counts a segment's part beyond a collision point,
#: and its time is that of the step's end); ``success_50cm`` is the swept first-passage version.
METRICS: tuple[str, ...] = (
    "seed",
    "success",
    "collision",
    "timeout",
    "out_of_domain",
    "success_near",
    "time_to_near",
    *(success for _, success, _ in RADIUS_COLUMNS),
    *(time for _, _, time in RADIUS_COLUMNS),
    "travel_time",
    "path_length",
    "straight_line",
    "path_ratio",
    "time_ratio",
    "final_distance",
    "closest_approach",
    "min_clearance",
    "turning_per_m",
    "turn_sign_changes_per_m",
    "mean_turn_rate",
    "heading_effort",
    "energy_proxy",
    "steps",
    "compute_us_per_step",
    "vs_infeasible_steps",
)


def _turn_angles(directions: np.ndarray) -> np.ndarray:
    """Angles (rad) between successive unit direction vectors (T, 3)."""
    if len(directions) < 2:
        return np.zeros(0)
    cos = np.einsum("ij,ij->i", directions[:-1], directions[1:])
    return np.arccos(np.clip(cos, -1.0, 1.0))


def episode_metrics(
    episode: Episode, straight_line: float, speed: float, reference_time: float | None = None
) -> dict[str, float]:
    """Metrics of one finished episode of :func:`~auvbench.envs.rollout.rollout`.

    :param episode: the episode (its trajectory, last ``info``, compute time and record).
    :param straight_line: start-goal distance, m.
    :param speed: vehicle speed through the water, m/s.
    :param reference_time: the reference planner's time for this scene, s (None: unknown).
    :return: a dict with the keys of :data:`METRICS` (without ``seed``).
    """
    info = episode.info
    att, times = episode.attitudes, episode.times
    steps = len(times) - 1
    th, ps = att[:, 0], att[:, 1]
    heading = np.stack([np.cos(ps) * np.cos(th), np.sin(ps) * np.cos(th), -np.sin(th)], axis=1)
    turns = _turn_angles(heading)
    path = float(info["path_length"])
    d_psi = (np.diff(ps) + math.pi) % (2 * math.pi) - math.pi
    signs = np.sign(d_psi[np.abs(d_psi) > 1e-9])
    sign_changes = int(np.sum(signs[1:] != signs[:-1])) if len(signs) > 1 else 0
    dts = np.diff(times)
    rates = turns / np.where(dts > 0, dts, 1.0)
    near = np.flatnonzero(episode.closest <= NEAR_DISTANCE)
    success = bool(info["success"])
    travel = float(info["time"])
    reached, passage = info["success_at"], info["passage_time"]
    radii: dict[str, Any] = {}
    for k, (_, success_col, _) in enumerate(RADIUS_COLUMNS):
        radii[success_col] = bool(reached[k])
    for k, (_, _, time_col) in enumerate(RADIUS_COLUMNS):
        radii[time_col] = float(passage[k]) if reached[k] else math.nan
    return {
        "success": success,
        "collision": bool(info["collision"]),
        "timeout": episode.truncated and not bool(info.get("out_of_domain", False)),
        "out_of_domain": bool(info.get("out_of_domain", False)),
        "success_near": bool(len(near)),
        "time_to_near": float(times[near[0]]) if len(near) else math.nan,
        **radii,
        "travel_time": travel,
        "path_length": path,
        "straight_line": straight_line,
        "path_ratio": path / straight_line if straight_line > 0 else math.nan,
        "time_ratio": travel / reference_time if (reference_time and success) else math.nan,
        "final_distance": float(info["distance_to_goal"]),
        "closest_approach": float(info["closest_approach"]),
        "min_clearance": float(info["min_clearance"]),
        "turning_per_m": float(turns.sum() / path) if path > 0 else math.nan,
        "turn_sign_changes_per_m": sign_changes / path if path > 0 else math.nan,
        "mean_turn_rate": float(rates.mean()) if len(rates) else 0.0,
        "heading_effort": float(turns.sum()),
        "energy_proxy": travel * speed,
        "steps": steps,
        "compute_us_per_step": 1e6 * episode.compute_s / max(steps, 1),
        "vs_infeasible_steps": int(episode.record.get("vs_infeasible_steps", 0)),
    }


def episode_seeds(seeds: Iterable[int]) -> list[int]:
    """``seeds`` as a list of reset seeds, checked: an iterable (not a string) of integers >= 0.

    :raises TypeError: a string, a non-iterable or a non-integer seed (names it).
    :raises ValueError: a negative seed, or no seed at all.
    """
    if isinstance(seeds, str | bytes) or not isinstance(seeds, Iterable):
        raise TypeError(
            f"seeds: must be an iterable of integers (e.g. EVAL_SEEDS[:10]), got "
            f"{type(seeds).__name__} {seeds!r}"
        )
    out = []
    for i, seed in enumerate(seeds):
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
            raise TypeError(f"seeds[{i}]: must be an integer, got {type(seed).__name__} {seed!r}")
        if seed < 0:
            raise ValueError(f"seeds[{i}]: must be >= 0, got {seed}")
        out.append(int(seed))
    if not out:
        raise ValueError("seeds: no episode seeds given")
    return out


def evaluate(
    planner: Planner | Policy | str,
    task_id: str | Task,
    seeds: Iterable[int],
    reference_times: dict[int, float] | None = None,
    paths: dict[int, np.ndarray] | None = None,
    records: dict[int, dict[str, Any]] | None = None,
    num_envs: int = 16,
    progress: bool | str | None = None,
    scenes: Sequence[Scene] | None = None,
    **env_overrides: Any,
) -> list[dict[str, Any]]:
    """Evaluate ``planner`` on ``task_id`` over episodes reset with ``seeds``.

    The episodes run through :func:`~auvbench.envs.rollout.rollout` on a vector env of
    ``num_envs`` slots; a slot equals the single env on the same seed, so the rows do not depend
    on ``num_envs`` (but the measured ``compute_us_per_step``: a batched call's time is shared by
    its vehicles).

    :param planner: a :class:`Planner`, an SB3 model object (PPO, SAC, TD3, RecurrentPPO, ...,
        trained with SB3's own API on the raw Dict observations, or with a ``VecNormalize``,
        whose statistics are applied: it acts through
        :func:`~auvbench.agents.planner.as_policy`, as the equivalent
        :class:`~auvbench.agents.planner.AgentPlanner`), any object with SB3's ``predict``, or
        a registered planner name.
    :param task_id: ``"auvbench/GNRON-v0"`` or ``"GNRON"``, any registered Gymnasium id whose
        env is an auvbench env (``"my/Scene-v0"``; its ``max_episode_steps`` cuts the episodes,
        its wrappers are not applied), or a :class:`~auvbench.envs.tasks.Task`
        (:func:`~auvbench.envs.scenes.env_task`).
    :param seeds: reset seeds (use ``EVAL_SEEDS`` for tables).
    :param reference_times: reference time per seed, s, for the ``time_ratio`` column.
    :param paths: if given, filled with each episode's positions (T+1, 3) by seed.
    :param records: if given, filled with each episode's record by seed, for planners whose
        record holds more than ``vs_infeasible_steps`` (the reference planner's lattice and
        refined times).
    :param num_envs: vehicles run at once.
    :param progress: show a progress bar of episodes on stderr (a str: its label; ``None``:
        as :func:`show_progress` says, off by default).
    :param scenes: one scene per seed to play instead of the one the seed draws (e.g. the held-out
        scenes of a benchmark suite; the seed still seeds the episode's generator).
    :param env_overrides: task fields to override (e.g. ``randomize=False``, ``max_rate=None``).
    :return: one dict per episode with the keys of :data:`METRICS`.
    """
    seeds = episode_seeds(seeds)
    if isinstance(planner, str):
        planner = make_planner(planner)
    elif "stable_baselines3" in sys.modules:  # an SB3 model object: its policy, as a planner
        from auvbench.agents.planner import as_policy

        planner = as_policy(planner)
    task, max_steps = env_task(task_id, **env_overrides)
    if progress is None:
        progress = _PROGRESS.get()
    label = progress if isinstance(progress, str) else f"{task.name} {_name(planner)}"
    with tqdm(
        total=len(seeds), desc=label, unit="episode", file=sys.stderr, disable=not progress,
        dynamic_ncols=True,
    ) as bar:  # fmt: skip
        episodes = rollout(
            planner, task, seeds, num_envs=num_envs, max_steps=max_steps, scenes=scenes,
            on_episode=lambda _: bar.update(1),
        )  # fmt: skip
    rows = []
    for ep in episodes:
        if paths is not None:
            paths[ep.seed] = ep.positions
        extra = {k: v for k, v in ep.record.items() if k != "vs_infeasible_steps"}
        if records is not None and extra:
            records[ep.seed] = extra
        ref = (reference_times or {}).get(ep.seed)
        row = {"seed": ep.seed}
        row.update(episode_metrics(ep, ep.scene.straight_line, task.speed, ref))
        rows.append(row)
    return rows


def _name(planner: Any) -> str:
    """A planner's name for labels: its registry name, else its class name."""
    name = getattr(planner, "name", None)
    return name if isinstance(name, str) else type(planner).__name__
