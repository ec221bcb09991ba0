"""The Gymnasium environment: one AUV, the paper's world, a 240-beam sonar as observation."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from auvbench.envs import physics
from auvbench.envs._validate import (
    FieldTypeError,
    ResetNeededError,
    check_action,
    check_options,
)
from auvbench.envs.tasks import Scene, Task, resolve_task
from auvbench.envs.truth import Truth

FloatArray = NDArray[np.float64]

#: The keys of ``reset(options=...)``.
RESET_OPTIONS = ("scene",)


class AUVEnv(gym.Env[dict[str, np.ndarray], np.ndarray]):
    """3D path planning of an AUV in a time-varying current (the MPF-VS paper's world).

    ## Description
    A vehicle moving at constant speed through the water must reach the goal G from the start
    X through static obstacles while a meandering jet (paper eq. 17-18) carries it sideways. The
    agent steers pitch and heading; it sees the world through a multi-beam forward-looking sonar.

    ## Action space
    ``Box(-1, 1, (2,), float32)``: ``[pitch change, heading change]`` as fractions of the largest
    change per step, ``max_rate * dt`` (pi per step when ``max_rate=None``). Out-of-range actions
    are clipped (counted in ``info["action_clipped"]``); a non-finite action or one of another
    shape than (2,) raises ``ValueError``.

    ## Observation space (``Dict``, all float32)
    | key | shape | meaning | range |
    |---|---|---|---|
    | ``sonar`` | (10, 24) | beam range / 10 m; rows top to bottom, port to starboard | [0, 1] |
    | ``goal`` | (5,) | unit vector to G, body frame (3); distance / domain diagonal; | [-1, 1] |
    |  |  | exp(-distance / 1 m) |  |
    | ``current`` | (3,) | current in the body frame / speed (measured by DVL/ADCP) | [-3, 3] |
    | ``attitude`` | (4,) | sin theta, cos theta, sin psi, cos psi | [-1, 1] |

    ## Dynamics
    Paper eq. (1) with its typo fixed: ``x' = u cos psi cos theta``, ``y' = u sin psi cos theta``,
    ``z' = -u sin theta`` (w = 0 by default), plus the current; pitch limited to 60 deg; rates to
    ``max_rate``. Each step is a straight segment integrated with the midpoint rule for the
    current (:func:`auvbench.envs.kinematics.integrate`); goal and collision tests are swept
    along that segment, so nothing tunnels at any speed or ``dt``.

    ## Reward
    Sum of the named terms in ``info["reward_terms"]`` (weights in :class:`RewardWeights`;
    the formulas: :func:`auvbench.envs.reward.step_reward`): ``progress`` (+1 per metre closer
    to G, plus +1 per unit decrease of ``log(d + 0.05 m)``: potential-based, so it cannot be
    farmed by circling), ``success`` (+50 once), ``collision`` (-50 once), ``clearance`` (-0.1
    per step at zero clearance, linear to 0 at 0.5 m), ``time`` (-0.1 per s).

    ## Info
    Every step and reset report the keys of :data:`auvbench.envs.schema.INFO_FIELDS` (each
    declared there with its dtype, shape and units): ``success`` (also as ``is_success``),
    ``collision``, ``out_of_domain``, ``position``, ``time``, ``steps``, ``distance_to_goal``,
    ``closest_approach``, ``min_clearance``, ``path_length``, ``goal_tolerance``,
    ``reward_terms``, ``action_clipped``, the true state ``state``, ``current``,
    ``sonar_ranges``, and success at several goal radii; numbers as Python scalars, arrays of
    their own.

    | key | shape | meaning |
    |---|---|---|
    | ``success_at`` | (4,) bool | per radius of ``SUCCESS_RADII`` (0.02, 0.1, 0.25, 0.5 m): a |
    |  |  | swept step passed within it of G before any collision (first passage, kept) |
    | ``passage_time`` | (4,) float | episode time of that first passage, s; inf before |

    A radius is judged with the success test itself (the goal's distance to the step's segment,
    and whether the step's obstacle hit comes before the segment's closest point to G), so at
    ``goal_tolerance`` it is ``success``. As the episode terminates at ``goal_tolerance``, a
    smaller radius counts only where the terminating step's segment passes within it.

    ## Starting state
    The task's start (jittered by up to 0.5 m per axis in the randomised form), pointing at G
    (heading jitter up to 0.3 rad), with the current's phase drawn uniformly in [0, 2 pi).

    ## Episode end
    Terminated: the swept step passes within ``goal_tolerance`` of G (success; 0.02 m for the
    paper tasks), or touches an obstacle (collision; whichever comes first along the segment).
    Truncated: the time limit (3x the straight-line time + 20 s by default) or leaving the
    domain box. Stepping after either without ``reset()`` raises Gymnasium's ``ResetNeeded``
    (:class:`~auvbench.envs._validate.ResetNeededError`), as its order-enforcing wrapper does
    for a step before the first reset.

    ## Arguments
    ``gymnasium.make("auvbench/GNRON-v0", render_mode=None, **overrides)``: ``overrides`` replace
    fields of the task dataclass (:class:`auvbench.envs.tasks.Task`; an unknown key raises
    ``TypeError``), e.g. ``randomize=False`` for the paper-exact form, ``max_rate=None`` for the
    paper's point-mass setting. A value of the wrong type (``speed="1.5"``) raises ``TypeError``,
    one outside its bounds (``speed=1e300``, docs/paper-notes.md "Input bounds") ``ValueError``,
    both naming the field. ``reset(options={"scene": Scene})`` replays a scene; another key
    raises ``ValueError``.

    ## Version history
    * v0: initial release.
    """

    #: ``render_fps`` is real time at the default ``dt`` of 0.1 s (an instance with another
    #: ``dt`` sets its own), read by ``gymnasium.wrappers.RecordVideo``.
    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    def __init__(
        self, task: Task | str = "GNRON", render_mode: str | None = None, **overrides: Any
    ) -> None:
        """:param task: a :class:`Task` or a registered task name.
        :param render_mode: ``None``, ``"rgb_array"`` (``render()`` returns a 640 x 480 frame:
            the 3D scene, the path so far, the vehicle, its sonar echoes, the current) or
            ``"human"`` (the same frame in a matplotlib window, drawn after every reset and
            step at ``render_fps``).
        :param overrides: task fields to replace.
        """
        task = resolve_task(task, overrides)
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(
                f"render_mode must be None, 'human' or 'rgb_array', got {render_mode!r}"
            )
        self.task = task
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": max(1, round(1.0 / task.dt))}
        self._renderer: Any = None  # a SceneRenderer of the present scene, made on first render
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.observation_space = physics.observation_space(task)
        self.scene: Scene | None = None
        self._core: physics.Batch | None = None
        self._ended: str | None = None  # "terminated" or "truncated" once the episode ended

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode.

        :param seed: seed of the env's generator (``None`` keeps it running).
        :param options: ``{"scene": Scene}`` replays a given scene (``None``: draw one).
        :raises ValueError: an unknown option, a scene outside the domain box.
        :raises FieldTypeError: ``options["scene"]`` is not a :class:`Scene`.
        """
        options = check_options(options, RESET_OPTIONS)
        scene = options.get("scene")
        if scene is not None:
            scene = self.task.check_scene(scene, "options['scene']")
        super().reset(seed=seed)
        if scene is None:
            scene = self.task.sample(self.np_random)
        self.scene = scene
        seeds = None if seed is None else [int(seed)]
        self._core = physics.Batch.start(self.task, [scene], [self.np_random], seeds)
        self._ended = None
        self._path = [self._core.state[0, :3].copy()]
        obs = self._core.observation(0)
        if self.render_mode == "human":
            self.render()
        return obs, self._core.info(0)

    def truth(self) -> Truth:
        """The privileged state of the vehicle now, for scripted planners (a
        :class:`~auvbench.envs.rollout.Truth` of one row).

        :raises ResetNeededError: before the first :meth:`reset`.
        """
        if self._core is None:
            raise ResetNeededError("truth() called before reset(); call reset() first")
        return self._core.truth()

    def step(
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Advance one ``dt``.

        :param action: shape (2,), finite (out-of-range values are clipped).
        :raises ResetNeededError: before the first :meth:`reset` or after the episode ended
            (Gymnasium's ``ResetNeeded``).
        :raises ValueError: another shape than (2,), or a non-finite action.
        :raises FieldTypeError: not an array of real numbers.
        """
        if self._core is None:
            raise ResetNeededError("step() called before reset(); call reset() first")
        if self._ended is not None:
            raise ResetNeededError(
                f"step() called after the episode ended ({self._ended}); call reset() first"
            )
        a = check_action("action", action, (2,)).reshape(1, 2)
        result = self._core.step(a)
        self._path.append(self._core.state[0, :3].copy())
        terminated, truncated = bool(result.terminated[0]), bool(result.truncated[0])
        if terminated or truncated:
            self._ended = "terminated" if terminated else "truncated"
        if self.render_mode == "human":
            self.render()
        return (
            self._core.observation(0),
            float(result.reward[0]),
            terminated,
            truncated,
            self._core.info(0),
        )

    def set_task(self, task: Task) -> None:
        """Use ``task`` from the next reset on (e.g. a goal-tolerance curriculum).

        :raises FieldTypeError: not a :class:`Task`.
        :raises ValueError: the new task changes the observation space.
        """
        if not isinstance(task, Task):
            raise FieldTypeError(f"set_task: task must be a Task, got {type(task).__name__}")
        if physics.observation_space(task) != self.observation_space:
            raise ValueError("set_task: the new task changes the observation space")
        self.task = task

    @property
    def path(self) -> FloatArray:
        """Positions visited this episode, (T + 1, 3)."""
        return np.asarray(self._path)

    def render(self) -> np.ndarray | None:
        """The frame of the present state (see ``render_mode``): an (480, 640, 3) uint8 array
        in ``"rgb_array"`` mode, ``None`` (the window is drawn) in ``"human"`` mode or without
        a render mode or before the first reset. The figure of a scene is built once and reused
        (only the moving parts are redrawn), so a frame takes milliseconds."""
        if self.render_mode is None or self.scene is None or self._core is None:
            return None
        from auvbench.envs.render import SceneRenderer

        if self._renderer is None or self._renderer.scene is not self.scene:
            self.close()
            self._renderer = SceneRenderer(
                self.task, self.scene, window=self.render_mode == "human"
            )
        t = float(self._core.time[0])
        attitude = self._core.state[0, 3:]
        if self.render_mode == "human":
            self._renderer.show(self.path, attitude, t, self.metadata["render_fps"])
            return None
        return self._renderer.frame(self.path, attitude, t)

    def close(self) -> None:
        """Close the render figure (and its window), if any."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
