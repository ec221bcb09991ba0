"""The SB3 callbacks of a training run: the seeded evaluations (learning curve and validation,
:class:`SeededEvalCallback`) and the goal-tolerance curriculum (:class:`CurriculumCallback`).

(The checkpoint callback belongs to the checkpoint format:
:func:`auvbench.agents.checkpoint.checkpoint_callback_class`.)
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

from auvbench.agents.curriculum import ToleranceCurriculum
from auvbench.agents.curves import NEAR_RADIUS, append_curve_row, read_curve
from auvbench.agents.venvs import rewind_eval_venv

#: One evaluation episode as :class:`SeededEvalCallback` keeps it:
#: ``(seed, success, collision, closest approach)``.
Episode = tuple[int, bool, bool, float]


class PrefixLogger:
    """An SB3 logger view that records ``eval/<name>`` as ``<prefix>/<name>`` (two evaluation
    callbacks share one logger).

    :param logger: the model's logger.
    :param prefix: the TensorBoard section, e.g. ``"validation"``.
    """

    def __init__(self, logger: Any, prefix: str) -> None:
        self._logger, self._prefix = logger, prefix

    def record(self, key: str, value: Any, exclude: Any = None) -> None:
        """Record ``value`` under ``key``, ``eval/`` renamed to the prefix."""
        if key.startswith("eval/"):
            key = f"{self._prefix}/{key.removeprefix('eval/')}"
        self._logger.record(key, value, exclude)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._logger, name)


class SeededEvalCallback(EvalCallback):
    """``EvalCallback`` whose every evaluation runs the same evaluation seeds, in order, and that
    also records collisions and the closest approach to the goal in ``eval_curve.csv`` (one row
    per evaluation, appended, so a resumed run extends it) and TensorBoard.

    With ``on_new_best`` it keeps the best evaluation so far (highest success rate, then highest
    mean reward) and calls ``on_new_best(score)`` when an evaluation beats it; with
    ``stop_success`` it stops training once ``stop_patience`` consecutive evaluations reach that
    success rate (:attr:`stopped_early`).

    :param eval_env: the evaluation ``VecEnv`` (:func:`~auvbench.agents.venvs.make_eval_venv`).
    :param curve_path: the CSV to append to.
    :param train_tolerance: returns the goal tolerance of the training episodes now (the
        curriculum's), recorded in each row.
    :param on_new_best: called with ``(success_rate, mean_reward)`` of a new best evaluation.
    :param best_score: the best score of the run so far (a resumed run), or ``None``.
    :param stop_success: early-stop success rate, or ``None``.
    :param stop_patience: consecutive evaluations for ``stop_success``.
    :param log_prefix: TensorBoard section of its figures (``eval/`` renamed to it).
    :param on_row: called with each evaluation's curve row (after ``on_new_best``), e.g. to
        print it.
    :param kwargs: ``EvalCallback`` arguments.
    """

    def __init__(
        self,
        eval_env: Any,
        curve_path: Path,
        train_tolerance: Callable[[], float],
        on_new_best: Callable[[tuple[float, float]], None] | None = None,
        best_score: tuple[float, float] | None = None,
        stop_success: float | None = None,
        stop_patience: int = 2,
        log_prefix: str = "eval",
        on_row: Callable[[dict[str, Any]], None] | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(eval_env, **kwargs)
        self.on_row = on_row
        self.log_prefix = log_prefix
        self.curve_path = Path(curve_path)
        self.train_tolerance = train_tolerance
        self.on_new_best = on_new_best
        self.best_score = best_score
        self.stop_success = stop_success
        self.stop_patience = stop_patience
        self.stopped_early = False
        self.rows: list[dict[str, Any]] = []
        # consecutive evaluations at stop_success so far (a resumed run continues its count)
        self._streak = 0
        if stop_success is not None and self.curve_path.is_file():
            for row in read_curve(self.curve_path):
                ok = row["success_rate"] >= stop_success
                self._streak = self._streak + 1 if ok else 0
        self._episodes: list[Episode] = []
        self._load_evaluations()

    def _on_training_start(self) -> None:
        # Count calls from the run's first step, so a resumed run evaluates at the steps the
        # uninterrupted run does (SB3 counts from the session's first step).
        self.n_calls = self.model.num_timesteps // self.training_env.num_envs

    def _load_evaluations(self) -> None:
        """Continue SB3's ``evaluations.npz`` of a resumed run (rewound to its checkpoint)."""
        if self.log_path is None or not Path(self.log_path + ".npz").is_file():
            return
        with np.load(self.log_path + ".npz", allow_pickle=False) as old:
            self.evaluations_timesteps = old["timesteps"].tolist()
            self.evaluations_results = old["results"].tolist()
            self.evaluations_length = old["ep_lengths"].tolist()
            if "successes" in old:
                self.evaluations_successes = old["successes"].tolist()

    @property
    def logger(self) -> Any:
        """The model's logger, its ``eval/`` section renamed to :attr:`log_prefix`."""
        base = self.model.logger
        return base if self.log_prefix == "eval" else PrefixLogger(base, self.log_prefix)

    def _log_success_callback(self, locals_: dict[str, Any], globals_: dict[str, Any]) -> None:
        super()._log_success_callback(locals_, globals_)
        if not locals_["done"]:
            return
        info = locals_["info"]
        self._episodes.append(
            (
                int(info.get("episode_seed", -1)),
                bool(info.get("is_success", False)),
                bool(info.get("collision", False)),
                float(info.get("closest_approach", math.nan)),
            )
        )
        if len(self._episodes) == self.n_eval_episodes:
            closest = np.array([e[3] for e in self._episodes])
            # Recorded before EvalCallback dumps the logger, so it lands at this step.
            self.logger.record("eval/mean_closest_approach", float(np.mean(closest)))
            self.logger.record("eval/near_rate", float(np.mean(closest <= NEAR_RADIUS)))
            self.logger.record("curriculum/goal_tolerance", self.train_tolerance())
            self.logger.record(
                "eval/collision_rate", float(np.mean([e[2] for e in self._episodes]))
            )

    def _on_step(self) -> bool:
        if not (self.eval_freq > 0 and self.n_calls % self.eval_freq == 0):
            return super()._on_step()
        rewind_eval_venv(self.eval_env)
        self._episodes = []
        start = time.perf_counter()
        keep_going = super()._on_step()
        row = self._row(time.perf_counter() - start)
        self.rows.append(row)
        append_curve_row(self.curve_path, row)
        go_on = self._judge((row["success_rate"], float(row["mean_reward"])))
        if self.on_row is not None:
            self.on_row(row)
        return go_on and keep_going

    def _row(self, seconds: float) -> dict[str, Any]:
        """The curve row of the evaluation just made (its episodes by seed)."""
        episodes = sorted(self._episodes[: self.n_eval_episodes])
        closest = np.array([e[3] for e in episodes])
        return {
            "timesteps": self.num_timesteps,
            "success_rate": float(np.mean([e[1] for e in episodes])),
            "near_rate": float(np.mean(closest <= NEAR_RADIUS)),
            "train_goal_tolerance": float(self.train_tolerance()),
            "collision_rate": float(np.mean([e[2] for e in episodes])),
            "mean_reward": self.last_mean_reward,
            "mean_ep_length": float(np.mean(self.evaluations_length[-1])),
            "mean_closest_approach": float(np.mean(closest)),
            "median_closest_approach": float(np.median(closest)),
            "eval_seconds": round(seconds, 3),
            "seeds": [e[0] for e in episodes],
        }

    def _judge(self, score: tuple[float, float]) -> bool:
        """Keep a new best (``on_new_best``); return ``False`` to stop early."""
        if self.on_new_best is not None and (self.best_score is None or score > self.best_score):
            self.best_score = score
            self.on_new_best(score)
        if self.stop_success is not None:
            self._streak = self._streak + 1 if score[0] >= self.stop_success else 0
            if self._streak >= self.stop_patience:
                self.stopped_early = True
                return False
        return True


class CurriculumCallback(BaseCallback):
    """Feeds finished training episodes to a
    :class:`~auvbench.agents.curriculum.ToleranceCurriculum` and hands every new tolerance to
    the training envs (``env_method("set_goal_tolerance")``); logs ``curriculum/goal_tolerance``
    and ``curriculum/success_rate`` to TensorBoard.

    :param curriculum: the rule and its state.
    :param verbose: 1: print each promotion.
    """

    def __init__(self, curriculum: ToleranceCurriculum, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.curriculum = curriculum

    def _on_training_start(self) -> None:
        self.training_env.env_method("set_goal_tolerance", self.curriculum.tolerance)

    def _on_step(self) -> bool:
        for done, info in zip(self.locals["dones"], self.locals["infos"], strict=True):
            if not done:
                continue
            promoted = self.curriculum.record(
                bool(info.get("is_success", False)),
                float(info["goal_tolerance"]),
                self.num_timesteps,
            )
            if promoted:
                tol = self.curriculum.tolerance
                self.training_env.env_method("set_goal_tolerance", tol)
                if self.verbose:
                    print(f"curriculum: goal tolerance -> {tol:g} m at {self.num_timesteps}")
        return True

    def _on_rollout_end(self) -> None:
        self.logger.record("curriculum/goal_tolerance", self.curriculum.tolerance)
        self.logger.record("curriculum/success_rate", self.curriculum.success_rate)
