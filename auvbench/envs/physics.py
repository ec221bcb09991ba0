"""The one physics core: N vehicles stepped together, shared by the single and the vector env.

:class:`Batch` holds the state of N episodes (one scene each) and advances them with the batched
kernels: :func:`~auvbench.envs.kinematics.integrate` (eq. 1 + current), the swept collision and
goal tests, the clearance and the sonar ray-cast. :class:`~auvbench.envs.auv_env.AUVEnv` is a
``Batch`` of one.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from auvbench.envs.current import MeanderingJet
from auvbench.envs.kinematics import body_to_earth, integrate, segment_point_distance
from auvbench.envs.obstacles import PackedObstacles, raycast, signed_distance, stack_packed
from auvbench.envs.tasks import Scene, Task

FloatArray = NDArray[np.float64]

#: Names of the reward terms, in the order they are summed.
REWARD_TERMS = ("progress", "success", "collision", "clearance", "time")
#: Scale of the near-goal distance feature exp(-d / GOAL_NEAR_SCALE), m.
GOAL_NEAR_SCALE = 1.0
#: Bound of the body-frame current / speed feature.
CURRENT_OBS_BOUND = 3.0


def observation_space(task: Task) -> spaces.Dict:
    """The Dict observation space of ``task`` (see :class:`AUVEnv`)."""
    f32 = np.float32
    return spaces.Dict(
        {
            "sonar": spaces.Box(0.0, 1.0, task.sonar.shape, f32),
            "goal": spaces.Box(-1.0, 1.0, (5,), f32),
            "current": spaces.Box(-CURRENT_OBS_BOUND, CURRENT_OBS_BOUND, (3,), f32),
            "attitude": spaces.Box(-1.0, 1.0, (4,), f32),
        }
    )


def domain_diagonal(task: Task) -> float:
    """Length of the domain box's diagonal, m (the scale of the goal-distance feature)."""
    return float(np.linalg.norm(np.subtract(task.domain_high, task.domain_low)))


@dataclass
class StepResult:
    """What one batched step returns."""

    reward: FloatArray
    terminated: NDArray[np.bool_]
    truncated: NDArray[np.bool_]


class Batch:
    """State and dynamics of N episodes of one task (one :class:`Scene` per slot)."""

    def __init__(self, task: Task, n: int) -> None:
        """Allocate ``n`` slots; call :meth:`reset_slots` before stepping."""
        self.task = task
        self.n = n
        self.vehicle = task.vehicle
        self.scenes: list[Scene | None] = [None] * n
        self.rngs: list[np.random.Generator | None] = [None] * n
        self.state = np.zeros((n, 5))
        self.time = np.zeros(n)
        self.steps = np.zeros(n, dtype=np.int64)
        self.goal = np.zeros((n, 3))
        self.time_limit = np.zeros(n)
        self.phase: FloatArray | None = None
        self.path_length = np.zeros(n)
        self.min_clearance = np.full(n, np.inf)
        self.closest_approach = np.full(n, np.inf)
        self.clipped = np.zeros(n, dtype=np.int64)
        self.success = np.zeros(n, dtype=bool)
        self.collision = np.zeros(n, dtype=bool)
        self.out_of_domain = np.zeros(n, dtype=bool)
        self.terms = {k: np.zeros(n) for k in REWARD_TERMS}
        self.ranges = np.zeros((n, *task.sonar.shape))
        self.rotation = np.zeros((n, 3, 3))
        self.current_here = np.zeros((n, 3))
        self._lo = np.asarray(task.domain_low)
        self._hi = np.asarray(task.domain_high)
        self._diag = domain_diagonal(task)
        self.packed: PackedObstacles | None = None

    @classmethod
    def start(
        cls, task: Task, scenes: Sequence[Scene], rngs: Sequence[np.random.Generator]
    ) -> Batch:
        """A batch whose slot i starts ``scenes[i]`` with generator ``rngs[i]``."""
        batch = cls(task, len(scenes))
        batch.reset_slots(np.arange(len(scenes)), scenes, rngs)
        return batch

    def reset_slots(
        self,
        slots: NDArray[np.int64],
        scenes: Sequence[Scene],
        rngs: Sequence[np.random.Generator],
    ) -> None:
        """Start new episodes in ``slots`` (the rest keep running)."""
        for i, scene, rng in zip(slots, scenes, rngs, strict=True):
            self.scenes[i] = scene
            self.rngs[i] = rng
            self.state[i] = (*scene.start, scene.theta0, scene.psi0)
            self.goal[i] = scene.goal
            self.time_limit[i] = self.task.episode_time_limit(scene)
        self.time[slots] = 0.0
        self.steps[slots] = 0
        self.path_length[slots] = 0.0
        self.clipped[slots] = 0
        self.success[slots] = False
        self.collision[slots] = False
        self.out_of_domain[slots] = False
        for v in self.terms.values():
            v[slots] = 0.0
        self._refresh_world()
        pos = self.state[:, :3]
        clearance = signed_distance(self.packed, pos[slots])
        self.min_clearance[slots] = clearance
        self.closest_approach[slots] = np.linalg.norm(self.goal[slots] - pos[slots], axis=1)
        self._sense()

    def _refresh_world(self) -> None:
        """Pack the obstacles and the current's phases of the slots' scenes."""
        scenes = self.scenes
        if self.n == 1 or all(s is scenes[0] for s in scenes):
            self.packed = scenes[0].packed
        else:
            self.packed = stack_packed([s.packed for s in scenes])
        self.field = scenes[0].current
        if isinstance(self.field, MeanderingJet):
            phases = np.array([s.current.phase for s in scenes])
            base = dataclasses.replace(self.field, phase=0.0)
            for s in scenes:
                if dataclasses.replace(s.current, phase=0.0) != base:
                    raise ValueError("all slots of a batch need the same current up to its phase")
            self.phase = phases
        else:
            for s in scenes:
                if s.current != self.field:
                    raise ValueError("all slots of a batch need the same current field")
            self.phase = None

    def _sense(self) -> None:
        """Attitude rotation, current at the vehicle and the sonar scan at the present state."""
        self.rotation = body_to_earth(self.state[:, 3], self.state[:, 4])
        self.current_here = self.field.velocity(self.state[:, :3], self.time, self.phase)
        self.ranges, self.true_ranges = self.task.sonar.scan(
            self.packed, self.state[:, :3], self.rotation, self.rngs
        )

    def step(self, action: FloatArray) -> StepResult:
        """Advance every slot by ``dt`` with ``action`` (N, 2).

        :raises ValueError: a non-finite action.
        """
        action = np.asarray(action, dtype=np.float64).reshape(self.n, 2)
        if not np.all(np.isfinite(action)):
            raise ValueError(f"action must be finite, got {action.tolist()}")
        over = np.any(np.abs(action) > 1.0, axis=1)
        self.clipped += over
        action = np.clip(action, -1.0, 1.0)
        task, dt = self.task, self.task.dt
        p0 = self.state[:, :3].copy()
        d_prev = np.linalg.norm(self.goal - p0, axis=1)
        new = integrate(self.state, action, self.field, self.time, dt, self.vehicle, self.phase)
        p1 = new[:, :3]
        seg = p1 - p0
        seg_len = np.linalg.norm(seg, axis=1)
        safe_len = np.where(seg_len > 0, seg_len, 1.0)
        dirs = np.where(seg_len[:, None] > 0, seg / safe_len[:, None], np.array([1.0, 0.0, 0.0]))
        reach = float(seg_len.max()) * (1.0 + 1e-9) + 1e-12
        hit = raycast(self.packed, p0, dirs[:, None, :], reach)[:, 0]
        collision = hit <= seg_len
        goal_dist, s = segment_point_distance(p0, p1, self.goal)
        success = (goal_dist <= task.goal_tolerance) & ~(collision & (hit < s * seg_len))
        collision &= ~success
        # An episode ends at the contact or closest-approach point, at the fraction of dt taken.
        frac = np.where(success, s, np.where(collision, hit / safe_len, 1.0))
        frac = np.clip(frac, 0.0, 1.0)
        new[:, :3] = p0 + frac[:, None] * seg
        self.state = new
        self.time = self.time + frac * dt
        self.steps += 1
        self.path_length += frac * seg_len
        self.closest_approach = np.minimum(self.closest_approach, goal_dist)
        pos = new[:, :3]
        d_new = np.linalg.norm(self.goal - pos, axis=1)
        clearance = signed_distance(self.packed, pos)
        self.min_clearance = np.minimum(self.min_clearance, clearance)
        out = np.any((pos < self._lo) | (pos > self._hi), axis=1) & ~success & ~collision
        timeout = self.time >= self.time_limit - 1e-9
        self.success |= success
        self.collision |= collision
        self.out_of_domain |= out
        w = task.reward
        near = np.clip(1.0 - clearance / w.clearance_distance, 0.0, 1.0)
        self.terms = {
            "progress": w.progress * (d_prev - d_new),
            "success": w.success * success,
            "collision": w.collision * collision,
            "clearance": w.clearance * near,
            "time": w.time * frac * dt,
        }
        reward = sum(self.terms[k] for k in REWARD_TERMS)
        self._sense()
        terminated = success | collision
        return StepResult(reward, terminated, (out | timeout) & ~terminated)

    def observation(self, i: int | None = None) -> dict[str, np.ndarray]:
        """Observation of slot ``i`` (or of all slots, stacked, when ``i`` is None)."""
        sl = slice(None) if i is None else slice(i, i + 1)
        rot_t = np.swapaxes(self.rotation[sl], 1, 2)
        vec = np.einsum("nij,nj->ni", rot_t, self.goal[sl] - self.state[sl, :3])
        dist = np.linalg.norm(vec, axis=1)
        unit = vec / np.where(dist > 0, dist, 1.0)[:, None]
        goal = np.concatenate(
            [
                unit,
                np.minimum(dist / self._diag, 1.0)[:, None],
                np.exp(-dist / GOAL_NEAR_SCALE)[:, None],
            ],
            axis=1,
        )
        cur = np.einsum("nij,nj->ni", rot_t, self.current_here[sl]) / self.vehicle.speed
        th, ps = self.state[sl, 3], self.state[sl, 4]
        obs = {
            "sonar": (self.ranges[sl] / self.task.sonar.max_range).astype(np.float32),
            "goal": goal.astype(np.float32),
            "current": np.clip(cur, -CURRENT_OBS_BOUND, CURRENT_OBS_BOUND).astype(np.float32),
            "attitude": np.stack([np.sin(th), np.cos(th), np.sin(ps), np.cos(ps)], 1).astype(
                np.float32
            ),
        }
        return obs if i is None else {k: v[0] for k, v in obs.items()}

    def info(self, i: int) -> dict[str, Any]:
        """The ``info`` dict of slot ``i`` (keys: SPEC section 9, plus the true state)."""
        pos = self.state[i, :3].copy()
        return {
            "success": bool(self.success[i]),
            "is_success": bool(self.success[i]),
            "collision": bool(self.collision[i]),
            "out_of_domain": bool(self.out_of_domain[i]),
            "position": pos,
            "time": float(self.time[i]),
            "steps": int(self.steps[i]),
            "distance_to_goal": float(np.linalg.norm(self.goal[i] - pos)),
            "closest_approach": float(self.closest_approach[i]),
            "min_clearance": float(self.min_clearance[i]),
            "path_length": float(self.path_length[i]),
            "reward_terms": {k: float(v[i]) for k, v in self.terms.items()},
            "action_clipped": int(self.clipped[i]),
            "state": self.state[i].copy(),
            "current": self.current_here[i].copy(),
            "sonar_points": self.task.sonar.hit_points(
                self.state[i, :3], self.rotation[i], self.true_ranges[i]
            ),
        }
