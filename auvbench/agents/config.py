"""Agent settings: one dataclass per algorithm (PPO, SAC, TD3, RecurrentPPO) over the fields they
share, loaded from YAML with literal values only and strict validation.

Each algorithm has its YAML file beside this module, shipped as package data
(``hyperparams.yaml`` for PPO, ``hyperparams_<algo>.yaml`` for the others;
:func:`hyperparams_file`).
A file has a
``default`` section, one optional section per task name (``GNRON``, ``UTrap``, ``Clutter``,
``Random``) and a ``quick`` section (a small budget for tests and smoke runs). The settings of a
task are ``default``, then the task's section, then (with ``quick=True``) ``quick``, then explicit
overrides; each layer replaces whole values (a nested ``net_arch`` is replaced, not merged).

Values are YAML literals (``yaml.safe_load``, never ``eval``). A schedule is data::

    learning_rate: {schedule: linear, start: 3.0e-4, end: 0.0}

and so is the goal-tolerance curriculum (see :class:`Curriculum`)::

    curriculum: {start: 0.5, end: 0.02, factor: 0.5, promote_at: 0.8, window: 100}

An unknown key, a wrong type or an out-of-range value raises :class:`ConfigError` naming the
field, e.g. ``GNRON.learning_rte: unknown field``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Literal, get_args

import yaml

from auvbench.envs._validate import FieldTypeError, TypeChecker, field_types

#: The hyperparameter file shipped with the package.
DEFAULT_HYPERPARAMS = Path(__file__).with_name("hyperparams.yaml")
#: Section names that are not task names.
SPECIAL_SECTIONS = ("default", "quick")
#: Activation functions a config may name (the names are also used by the safe model format).
ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu")
#: Observation keys of the environment (``norm_obs_keys`` must be a subset).
OBS_KEYS = ("sonar", "goal", "current", "attitude")
#: Most hidden layers of the actor or the critic (``net_arch``), in a config or a safe agent.
MAX_NET_LAYERS = 8
#: Most units of one hidden layer. With :data:`MAX_NET_LAYERS` these bound what a config or a
#: downloaded ``agent.json`` can make torch allocate (the total is bounded too, see
#: :data:`auvbench.agents.safe_io.MAX_POLICY_PARAMETERS`).
MAX_LAYER_UNITS = 4096
#: ``log_std_init`` must lie in ``[-MAX_ABS_LOG_STD_INIT, MAX_ABS_LOG_STD_INIT]`` (a standard
#: deviation of the actions between 4.5e-5 and 2.2e4).
MAX_ABS_LOG_STD_INIT = 10.0


class ConfigError(ValueError):
    """A hyperparameter file or override is invalid; the message names the field."""


@dataclass(frozen=True)
class Schedule:
    """A value that changes over training, written as data (SB3 calls it with the remaining
    progress, 1 at the start of training and 0 at the end)."""

    schedule: Literal["linear", "constant"]
    """``linear``: from ``start`` to ``end``; ``constant``: always ``start``."""
    start: float
    """Value at the start of training."""
    end: float = 0.0
    """Value at the end of training (``linear`` only)."""

    def __call__(self, progress_remaining: float) -> float:
        """The value at ``progress_remaining`` (1 -> 0)."""
        if self.schedule == "constant":
            return float(self.start)
        return float(self.end + (self.start - self.end) * progress_remaining)

    def to_dict(self) -> dict[str, Any]:
        """The YAML/JSON form."""
        return {"schedule": self.schedule, "start": self.start, "end": self.end}


@dataclass(frozen=True)
class Curriculum:
    """A goal-tolerance curriculum, written as data.

    Training episodes start with ``goal_tolerance = start``. Whenever the success rate of the
    last ``window`` training episodes run at the current tolerance reaches ``promote_at``, the
    tolerance becomes ``max(end, tolerance * factor)`` and the window starts empty again; at
    ``end`` it stays. Evaluation always uses the task's own tolerance, which must equal ``end``
    (checked when training starts). Logic: :class:`auvbench.agents.curriculum.ToleranceCurriculum`.
    """

    start: float
    """Goal tolerance of the first training episodes, m."""
    end: float
    """Final goal tolerance, m (the task's evaluation tolerance)."""
    factor: float = 0.5
    """Each promotion multiplies the tolerance by this, in (0, 1)."""
    promote_at: float = 0.8
    """Promote when the window's success rate is at least this, in (0, 1]."""
    window: int = 100
    """Training episodes (at the current tolerance) the success rate is taken over."""

    def __post_init__(self) -> None:
        if not self.end > 0.0:
            raise ConfigError(f"end: must be > 0, got {self.end!r}")
        if not self.start >= self.end:
            raise ConfigError(f"start: must be >= end ({self.end!r}), got {self.start!r}")
        if not 0.0 < self.factor < 1.0:
            raise ConfigError(f"factor: must be in (0, 1), got {self.factor!r}")
        if not 0.0 < self.promote_at <= 1.0:
            raise ConfigError(f"promote_at: must be in (0, 1], got {self.promote_at!r}")
        if self.window < 1:
            raise ConfigError(f"window: must be >= 1, got {self.window!r}")

    def to_dict(self) -> dict[str, Any]:
        """The YAML/JSON form."""
        return dataclasses.asdict(self)


#: A learning algorithm, by the name ``--algo`` and the run folders use.
Algo = Literal["ppo", "sac", "td3", "recurrentppo"]
#: The learning algorithms (the values of :data:`Algo`).
ALGOS: tuple[str, ...] = get_args(Algo)
#: A training ``VecEnv`` layout (:func:`~auvbench.agents.venvs.make_train_venv`; all three step
#: the same episodes): ``native`` one batched :class:`~auvbench.agents.sb3_vec_env.AUVSB3VecEnv`,
#: ``dummy`` all envs in this process, ``subproc`` one process per env.
VecLayout = Literal["native", "dummy", "subproc"]
#: The layout of a new run that names none (``auvbench train`` and
#: :func:`~auvbench.agents.training.train` alike); a resumed run keeps its recorded one.
DEFAULT_VEC = "native"


@dataclass(frozen=True)
class AgentConfig:
    """The settings every algorithm shares: learning rate and discount, the policy network, the
    observation normalisation and the run's budget and evaluation protocol (the same fields, so
    algorithms are compared at equal budgets). One subclass per algorithm adds its own (SB3
    names where SB3 has one); :data:`CONFIGS` maps ``--algo`` names to them."""

    algo: ClassVar[str] = ""
    """The ``--algo`` name of the subclass."""
    #: Keys ``net_arch`` must have (actor ``pi`` and critic ``vf`` or ``qf``).
    NET_KEYS: ClassVar[tuple[str, ...]] = ("pi", "vf")
    #: Fields passed to the SB3 class as they are.
    SB3_NAMES: ClassVar[tuple[str, ...]] = ("learning_rate", "gamma")
    #: Fields that go into ``policy_kwargs`` (besides ``net_arch`` and ``activation``).
    POLICY_NAMES: ClassVar[tuple[str, ...]] = ()

    # --- common to every algorithm ---
    learning_rate: float | Schedule = 3e-4
    """Adam step size, or a schedule."""
    gamma: float = 0.99
    """Discount factor."""
    # --- policy network (MultiInputPolicy) ---
    net_arch: dict[str, list[int]] = field(default_factory=lambda: {"pi": [64, 64], "vf": [64, 64]})
    """Hidden layer sizes of the actor (``pi``) and critic (``vf``, or ``qf`` for SAC and TD3):
    at most :data:`MAX_NET_LAYERS` layers of at most :data:`MAX_LAYER_UNITS` units."""
    activation: Literal["tanh", "relu", "elu", "leaky_relu"] = "tanh"
    """Activation function of the hidden layers."""
    # --- VecNormalize ---
    norm_obs: bool = True
    """Normalise observations with running statistics."""
    norm_obs_keys: list[str] | None = field(default_factory=lambda: ["goal", "current", "attitude"])
    """Observation keys to normalise (``None``: all). The sonar is left out by default: it is
    already in [0, 1] and most beams read 1 most of the time, so their running variance is
    near zero and normalisation would turn a rare echo into a clipped spike."""
    norm_reward: bool = True
    """Scale rewards by the running standard deviation of the discounted return."""
    clip_obs: float = 10.0
    """Clip normalised observations to +-this."""
    clip_reward: float = 10.0
    """Clip normalised rewards to +-this."""
    # --- run ---
    n_envs: int = 16
    """Parallel envs (in one process with ``vec="dummy"``)."""
    total_timesteps: int = 1_000_000
    """Training steps (summed over envs)."""
    eval_freq: int = 20_000
    """Evaluate every this many training steps (summed over envs; divided by ``n_envs`` for
    SB3's per-env callback count)."""
    n_eval_episodes: int = 20
    """Episodes per evaluation during training, on each of two seed lists: the first
    ``n_eval_episodes`` of ``EVAL_SEEDS`` (the learning curve, read by nothing in training) and
    of ``VALIDATION_SEEDS`` (the checkpoint choice and the early stop)."""
    select: str = "final"
    """Which agent a run exports: ``"final"`` (the last policy) or ``"best"`` (the checkpoint
    with the highest validation success rate, ties broken by mean validation reward)."""
    stop_success: float | None = None
    """Stop training early once the validation success rate is at least this in
    ``stop_patience`` consecutive evaluations (``None``: train for ``total_timesteps``)."""
    stop_patience: int = 2
    """Consecutive evaluations for ``stop_success``."""
    checkpoint_freq: int = 50_000
    """Save a checkpoint every this many training steps (summed over envs)."""
    env: dict[str, Any] = field(default_factory=dict)
    """Task overrides for training and evaluation (literal values; ``reward`` may be a mapping
    of :class:`~auvbench.envs.tasks.RewardWeights` fields)."""
    curriculum: Curriculum | None = None
    """Goal-tolerance curriculum of the training episodes (``None``: train at the task's
    tolerance throughout)."""

    def __post_init__(self) -> None:
        _check_values(self)
        self._check_algo()

    def _check_algo(self) -> None:
        """Range checks of the algorithm's own fields (message starts with the field name)."""

    def to_dict(self) -> dict[str, Any]:
        """JSON/YAML-ready form (schedules as mappings)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            out[f.name] = (
                value.to_dict() if isinstance(value, (Schedule, Curriculum)) else _plain(value)
            )
        return out

    def replace(self, **overrides: Any) -> Any:
        """A validated copy with ``overrides`` (same checks as the YAML file)."""
        return from_mapping({**self.to_dict(), **overrides}, where="override", algo=self.algo)

    def sb3_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of the SB3 class (without policy, env, seed, device, noise)."""
        return {n: getattr(self, n) for n in self.SB3_NAMES}

    def policy_kwargs(self) -> dict[str, Any]:
        """``policy_kwargs`` in JSON form (activation by name; see :func:`activation_class`)."""
        kwargs: dict[str, Any] = {
            "net_arch": {k: list(v) for k, v in self.net_arch.items()},
            "activation_fn": self.activation,
        }
        kwargs.update({n: getattr(self, n) for n in self.POLICY_NAMES})
        return kwargs


@dataclass(frozen=True)
class PPOConfig(AgentConfig):
    """Every setting of a PPO training run (``stable_baselines3.PPO``)."""

    algo: ClassVar[str] = "ppo"
    SB3_NAMES: ClassVar[tuple[str, ...]] = (
        "learning_rate", "n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda",
        "clip_range", "ent_coef", "vf_coef", "max_grad_norm", "target_kl",
    )  # fmt: skip
    POLICY_NAMES: ClassVar[tuple[str, ...]] = ("log_std_init", "ortho_init")

    n_steps: int = 128
    """Rollout length per env (the rollout buffer holds ``n_steps * n_envs`` transitions)."""
    batch_size: int = 256
    """Minibatch size."""
    n_epochs: int = 10
    """Passes over each rollout buffer."""
    gae_lambda: float = 0.95
    """GAE lambda."""
    clip_range: float | Schedule = 0.2
    """PPO clipping parameter, or a schedule."""
    ent_coef: float = 0.0
    """Entropy bonus coefficient."""
    vf_coef: float = 0.5
    """Value loss coefficient."""
    max_grad_norm: float = 0.5
    """Gradient clipping norm."""
    target_kl: float | None = None
    """Early stop of an update's epochs above this KL divergence (``None``: off)."""
    log_std_init: float = 0.0
    """Initial log standard deviation of the Gaussian actions (at most
    :data:`MAX_ABS_LOG_STD_INIT` in magnitude)."""
    ortho_init: bool = True
    """Orthogonal initialisation of the layers (SB3 default)."""

    def _check_algo(self) -> None:
        for name in ("n_steps", "batch_size", "n_epochs"):
            _positive(name, getattr(self, name))
        for name in ("vf_coef", "max_grad_norm"):
            _positive(name, getattr(self, name))
        _positive("ent_coef", self.ent_coef, allow_zero=True)
        _unit_interval("gae_lambda", self.gae_lambda)
        _positive_or_schedule("clip_range", self.clip_range)
        if self.target_kl is not None:
            _positive("target_kl", self.target_kl)
        if self.n_steps * self.n_envs < 2:
            raise ConfigError("n_steps: n_steps * n_envs must be > 1 (advantage normalisation)")
        if self.batch_size > self.n_steps * self.n_envs:
            raise ConfigError(
                f"batch_size: {self.batch_size} exceeds the rollout buffer "
                f"n_steps * n_envs = {self.n_steps * self.n_envs}"
            )
        _check_log_std(self.log_std_init)


@dataclass(frozen=True)
class RecurrentPPOConfig(PPOConfig):
    """PPO with an LSTM in the actor and the critic (``sb3_contrib.RecurrentPPO``,
    ``MultiInputLstmPolicy``): the policy carries a memory per vehicle, for the partially
    observed sonar setting (the sonar sees only what is ahead)."""

    algo: ClassVar[str] = "recurrentppo"
    POLICY_NAMES: ClassVar[tuple[str, ...]] = (
        "log_std_init", "ortho_init", "lstm_hidden_size", "n_lstm_layers", "shared_lstm",
        "enable_critic_lstm",
    )  # fmt: skip

    lstm_hidden_size: int = 64
    """Units of the LSTM state (at most :data:`MAX_LAYER_UNITS`)."""
    n_lstm_layers: int = 1
    """Stacked LSTM layers (at most :data:`MAX_NET_LAYERS`)."""
    shared_lstm: bool = False
    """One LSTM for the actor and the critic (then ``enable_critic_lstm`` must be false)."""
    enable_critic_lstm: bool = True
    """The critic has its own LSTM."""

    def _check_algo(self) -> None:
        super()._check_algo()
        if not 1 <= self.lstm_hidden_size <= MAX_LAYER_UNITS:
            raise ConfigError(
                f"lstm_hidden_size: must be in [1, {MAX_LAYER_UNITS}], got {self.lstm_hidden_size}"
            )
        if not 1 <= self.n_lstm_layers <= MAX_NET_LAYERS:
            raise ConfigError(
                f"n_lstm_layers: must be in [1, {MAX_NET_LAYERS}], got {self.n_lstm_layers}"
            )
        if self.shared_lstm and self.enable_critic_lstm:
            raise ConfigError("shared_lstm: a shared LSTM needs enable_critic_lstm: false")


#: Most transitions of a replay buffer (SAC, TD3): about 2 GB of float32 observations.
MAX_BUFFER_SIZE = 2_000_000


@dataclass(frozen=True)
class OffPolicyConfig(AgentConfig):
    """The replay-buffer settings SAC and TD3 share (``OffPolicyAlgorithm`` arguments). The
    replay buffer holds raw observations; ``VecNormalize`` normalises the samples."""

    NET_KEYS: ClassVar[tuple[str, ...]] = ("pi", "qf")
    net_arch: dict[str, list[int]] = field(
        default_factory=lambda: {"pi": [256, 256], "qf": [256, 256]}
    )
    """Hidden layer sizes of the actor (``pi``) and of each Q-network (``qf``)."""
    activation: Literal["tanh", "relu", "elu", "leaky_relu"] = "relu"
    """Activation function of the hidden layers (SB3's default for SAC and TD3)."""
    buffer_size: int = 200_000
    """Replay buffer size, transitions (at most :data:`MAX_BUFFER_SIZE`)."""
    learning_starts: int = 1_000
    """Steps of random actions before the first update (summed over envs)."""
    batch_size: int = 256
    """Minibatch size of each gradient step."""
    tau: float = 0.005
    """Soft update coefficient of the target networks, in (0, 1]."""
    train_freq: int = 1
    """Update every this many steps per env."""
    gradient_steps: int = 1
    """Gradient steps per update."""

    def _check_algo(self) -> None:
        for name in ("buffer_size", "batch_size", "train_freq", "gradient_steps"):
            _positive(name, getattr(self, name))
        _positive("learning_starts", self.learning_starts, allow_zero=True)
        _unit_interval("tau", self.tau)
        if self.buffer_size > MAX_BUFFER_SIZE:
            raise ConfigError(f"buffer_size: at most {MAX_BUFFER_SIZE}, got {self.buffer_size}")


@dataclass(frozen=True)
class SACConfig(OffPolicyConfig):
    """Every setting of a SAC training run (``stable_baselines3.SAC``)."""

    algo: ClassVar[str] = "sac"
    SB3_NAMES: ClassVar[tuple[str, ...]] = (
        "learning_rate", "gamma", "buffer_size", "learning_starts", "batch_size", "tau",
        "train_freq", "gradient_steps", "ent_coef", "target_update_interval", "target_entropy",
    )  # fmt: skip
    POLICY_NAMES: ClassVar[tuple[str, ...]] = ("log_std_init",)

    ent_coef: float | Literal["auto"] = "auto"
    """Entropy coefficient, or ``"auto"``: learned, starting at 1."""
    target_entropy: float | Literal["auto"] = "auto"
    """Entropy target of the learned coefficient (``"auto"``: minus the action dimension)."""
    target_update_interval: int = 1
    """Gradient steps between target-network updates."""
    log_std_init: float = -3.0
    """Initial log standard deviation of the actions (SB3's default)."""

    def _check_algo(self) -> None:
        super()._check_algo()
        if self.ent_coef != "auto":
            _positive("ent_coef", self.ent_coef)
        _positive("target_update_interval", self.target_update_interval)
        _check_log_std(self.log_std_init)


@dataclass(frozen=True)
class TD3Config(OffPolicyConfig):
    """Every setting of a TD3 training run (``stable_baselines3.TD3``)."""

    algo: ClassVar[str] = "td3"
    SB3_NAMES: ClassVar[tuple[str, ...]] = (
        "learning_rate", "gamma", "buffer_size", "learning_starts", "batch_size", "tau",
        "train_freq", "gradient_steps", "policy_delay", "target_policy_noise",
        "target_noise_clip",
    )  # fmt: skip

    policy_delay: int = 2
    """Critic updates per actor (and target) update."""
    target_policy_noise: float = 0.2
    """Standard deviation of the smoothing noise on target actions."""
    target_noise_clip: float = 0.5
    """Clip of the target smoothing noise."""
    action_noise: float | None = 0.1
    """Standard deviation of the Gaussian exploration noise on each action (the action space
    is [-1, 1]); ``None``: none."""

    def _check_algo(self) -> None:
        super()._check_algo()
        _positive("policy_delay", self.policy_delay)
        _positive("target_policy_noise", self.target_policy_noise, allow_zero=True)
        _positive("target_noise_clip", self.target_noise_clip, allow_zero=True)
        if self.action_noise is not None:
            _positive("action_noise", self.action_noise)


#: The settings class of each algorithm.
CONFIGS: dict[str, type[AgentConfig]] = {
    c.algo: c for c in (PPOConfig, SACConfig, TD3Config, RecurrentPPOConfig)
}


def config_class(algo: str) -> type[AgentConfig]:
    """The settings class of ``algo`` (one of :data:`ALGOS`).

    :raises ConfigError: an unknown algorithm, naming the valid ones.
    """
    if algo not in CONFIGS:
        raise ConfigError(f"algo: unknown algorithm {algo!r}; valid: {list(ALGOS)}")
    return CONFIGS[algo]


def hyperparams_file(algo: str) -> Path:
    """The packaged hyperparameter file of ``algo`` (``hyperparams.yaml`` for PPO,
    ``hyperparams_<algo>.yaml`` for the others)."""
    config_class(algo)
    return (
        DEFAULT_HYPERPARAMS
        if algo == "ppo"
        else DEFAULT_HYPERPARAMS.with_name(f"hyperparams_{algo}.yaml")
    )


def activation_class(name: str) -> type:
    """The torch module class of an activation named in :data:`ACTIVATIONS`."""
    from torch import nn

    classes = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU, "leaky_relu": nn.LeakyReLU}
    if name not in classes:
        raise ConfigError(f"activation: unknown activation {name!r}; valid: {list(classes)}")
    return classes[name]


def net_arch_problem(net_arch: Any, keys: tuple[str, ...] = ("pi", "vf")) -> tuple[str, str] | None:
    """What is wrong with an SB3 ``net_arch`` (a list of layer sizes for both the actor and the
    critic, or ``{"pi": [...], "vf": [...]}``; ``keys`` are the valid mapping keys, ``pi`` and
    ``qf`` for SAC and TD3), or ``None`` if it is a bounded one: at most
    :data:`MAX_NET_LAYERS` layers of 1 to :data:`MAX_LAYER_UNITS` units each.

    :return: ``(field, message)``, e.g. ``(".pi[2]", "must be at most 4096 units, got 10000")``;
        ``field`` is relative to ``net_arch``.
    """
    if isinstance(net_arch, dict):
        for key in net_arch:
            if key not in keys:
                return f" key {key!r}", "unknown key; valid: " + ", ".join(map(repr, keys))
        branches = [(f".{key}", sizes) for key, sizes in net_arch.items()]
    else:
        branches = [("", net_arch)]
    for where, sizes in branches:
        if not isinstance(sizes, list):
            return where, f"expected a list of layer sizes, got {sizes!r}"
        if len(sizes) > MAX_NET_LAYERS:
            return where, f"at most {MAX_NET_LAYERS} layers, got {len(sizes)}"
        for i, size in enumerate(sizes):
            if not isinstance(size, int) or isinstance(size, bool):
                return f"{where}[{i}]", f"expected an integer, got {size!r}"
            if size <= 0:
                return f"{where}[{i}]", f"must be > 0, got {size!r}"
            if size > MAX_LAYER_UNITS:
                return f"{where}[{i}]", f"must be at most {MAX_LAYER_UNITS} units, got {size}"
    return None


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


# --------------------------------------------------------------------------- type checks


def _convert(value: Any, tp: Any, where: str) -> Any:
    """``value`` checked against the annotation ``tp`` (by :data:`SETTINGS_TYPES`) and in its
    dataclass form (a float for ``float``, a :class:`Schedule` or :class:`Curriculum` for a
    mapping), or a :class:`ConfigError` naming the field in YAML's words (``expected an
    integer, got 1.5``)."""
    try:
        return SETTINGS_TYPES.check(where, value, tp)
    except FieldTypeError as exc:
        raise ConfigError(f"{exc.field}: expected {exc.expected}, got {exc.value!r}") from None
    except ValueError as exc:  # out of range, or a nested section's ConfigError
        raise ConfigError(str(exc)) from None


def _dataclass_from(cls: type, mapping: Mapping[str, Any], where: str) -> Any:
    if not isinstance(mapping, Mapping):
        raise ConfigError(f"{where}: expected a mapping, got {mapping!r}")
    hints = dict(field_types(cls))
    for key in mapping:
        if key not in hints:
            raise ConfigError(f"{where}.{key}: unknown field; valid: {sorted(hints)}")
    kwargs = {k: _convert(v, hints[k], f"{where}.{k}") for k, v in mapping.items()}
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f"{where}.{exc}") from None
    except TypeError as exc:  # a missing required field
        raise ConfigError(f"{where}: {exc}") from None


#: How a setting is checked against its annotation: the world model's one checker
#: (:class:`~auvbench.envs._validate.TypeChecker`) with a settings file's rules: any finite
#: number (``max_grad_norm: 1e9``: no clipping in effect), and a schedule or a curriculum written as
#: a mapping of its fields.
SETTINGS_TYPES = TypeChecker(bounded=False, build=_dataclass_from)


def _positive(name: str, value: float, allow_zero: bool = False) -> None:
    if value < 0 or (value == 0 and not allow_zero):
        raise ConfigError(f"{name}: must be {'>= 0' if allow_zero else '> 0'}, got {value!r}")


def _unit_interval(name: str, value: float) -> None:
    if not 0.0 < value <= 1.0:
        raise ConfigError(f"{name}: must be in (0, 1], got {value!r}")


def _positive_or_schedule(name: str, value: float | Schedule) -> None:
    if isinstance(value, Schedule):
        _positive(f"{name}.start", value.start)
        _positive(f"{name}.end", value.end, allow_zero=True)
    else:
        _positive(name, value)


def _check_log_std(value: float) -> None:
    if abs(value) > MAX_ABS_LOG_STD_INIT:
        raise ConfigError(
            f"log_std_init: must be in [-{MAX_ABS_LOG_STD_INIT:g}, {MAX_ABS_LOG_STD_INIT:g}], "
            f"got {value!r}"
        )


def _check_values(cfg: AgentConfig) -> None:
    """Range checks of the common fields; the message starts with the field name (the caller
    prefixes the section)."""
    for name in ("n_envs", "total_timesteps"):
        _positive(name, getattr(cfg, name))
    for name in ("eval_freq", "n_eval_episodes", "checkpoint_freq"):
        _positive(name, getattr(cfg, name), allow_zero=True)
    for name in ("clip_obs", "clip_reward"):
        _positive(name, getattr(cfg, name))
    _unit_interval("gamma", cfg.gamma)
    _positive_or_schedule("learning_rate", cfg.learning_rate)
    from auvbench.envs.tasks import EVAL_SEEDS, VALIDATION_SEEDS

    most = min(len(EVAL_SEEDS), len(VALIDATION_SEEDS))
    if cfg.n_eval_episodes > most:
        raise ConfigError(
            f"n_eval_episodes: at most {most} (the evaluation and validation seeds), "
            f"got {cfg.n_eval_episodes}"
        )
    if cfg.select not in ("final", "best"):
        raise ConfigError(f"select: must be 'final' or 'best', got {cfg.select!r}")
    if cfg.stop_success is not None and not 0.0 < cfg.stop_success <= 1.0:
        raise ConfigError(f"stop_success: must be in (0, 1] or null, got {cfg.stop_success!r}")
    _positive("stop_patience", cfg.stop_patience)
    if (cfg.select == "best" or cfg.stop_success is not None) and not (
        cfg.eval_freq > 0 and cfg.n_eval_episodes > 0
    ):
        raise ConfigError("select: 'best' and stop_success need evaluations (eval_freq > 0)")
    if set(cfg.net_arch) != set(cfg.NET_KEYS):
        keys = " and ".join(repr(k) for k in cfg.NET_KEYS)
        raise ConfigError(f"net_arch: needs exactly the keys {keys}, got {list(cfg.net_arch)}")
    problem = net_arch_problem(cfg.net_arch, cfg.NET_KEYS)
    if problem is not None:
        raise ConfigError(f"net_arch{problem[0]}: {problem[1]}")
    if cfg.norm_obs_keys is not None:
        for i, key in enumerate(cfg.norm_obs_keys):
            if key not in OBS_KEYS:
                raise ConfigError(
                    f"norm_obs_keys[{i}]: unknown observation key {key!r}; valid: {list(OBS_KEYS)}"
                )
    if cfg.env.get("randomize", True) is not True:
        raise ConfigError("env.randomize: training uses the randomised task form; must be true")


def from_mapping(mapping: dict[str, Any], where: str = "config", algo: str = "ppo") -> Any:
    """A validated config of ``algo`` (:class:`PPOConfig` by default) from a plain mapping
    (e.g. one YAML section, merged).

    :param mapping: field -> literal value.
    :param where: prefix of error messages (the section name).
    :param algo: one of :data:`ALGOS`.
    :raises ConfigError: unknown key, wrong type or out-of-range value, naming the field.
    """
    return _dataclass_from(config_class(algo), mapping, where)


def read_yaml(path: str | Path) -> dict[str, dict[str, Any]]:
    """Parse a hyperparameter file with ``yaml.safe_load`` and check its section names.

    :raises ConfigError: not a mapping of sections, or an unknown section.
    """
    from auvbench.envs.tasks import TASKS

    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of sections, got {type(data).__name__}")
    valid = [*SPECIAL_SECTIONS, *TASKS]
    for section, body in data.items():
        if section not in valid:
            raise ConfigError(f"{path}: {section}: unknown section; valid: {valid}")
        if not isinstance(body, dict):
            raise ConfigError(f"{path}: {section}: expected a mapping, got {body!r}")
    return data


def load_config(
    task: str,
    path: str | Path | None = None,
    quick: bool = False,
    overrides: dict[str, Any] | None = None,
    algo: str = "ppo",
) -> Any:
    """The resolved settings of ``task``: ``default`` < task section < ``quick`` < overrides.

    :param task: task name (``"UTrap"`` or ``"auvbench/UTrap-v0"``; a name without a section
        gets the defaults).
    :param path: hyperparameter YAML file (default: the packaged file of ``algo``,
        :func:`hyperparams_file`).
    :param quick: apply the ``quick`` section (a small budget).
    :param overrides: field -> value, applied last.
    :param algo: one of :data:`ALGOS` (the config class, :data:`CONFIGS`).
    :raises ConfigError: an invalid file, section or value (the message names the field).
    """
    cls = config_class(algo)
    path = hyperparams_file(algo) if path is None else Path(path)
    data = read_yaml(path)
    short = task.removeprefix("auvbench/").removesuffix("-v0")
    merged: dict[str, Any] = {}
    layers = [("default", data.get("default", {})), (short, data.get(short, {}))]
    if quick:
        layers.append(("quick", data.get("quick", {})))
    layers.append(("override", overrides or {}))
    for name, layer in layers:
        # Validate each layer on its own so the message names the section that is wrong.
        for key, value in layer.items():
            check_field(key, value, name, cls)
        merged.update(layer)
    return _dataclass_from(cls, merged, short)


def check_field(key: str, value: Any, where: str, cls: type = PPOConfig) -> None:
    """Check one ``key: value`` against the fields of the config class ``cls`` (a YAML line or
    a command-line override).

    :raises ConfigError: an unknown key or a value of the wrong type, naming ``where.key``.
    """
    hints = dict(field_types(cls))
    if key not in hints:
        raise ConfigError(f"{where}.{key}: unknown field; valid: {sorted(hints)}")
    _convert(value, hints[key], f"{where}.{key}")
