"""Ocean current fields: the paper's time-varying meandering jet, the time-dependent double gyre,
a straight steady jet, still water and a uniform flow.

Every field is a frozen dataclass with one batched method,
``velocity(positions: (N, 3), t: float | (N,)) -> (N, 3)`` in m/s, earth frame (x north, y east,
z down). The current is horizontal and the same at every depth, as in the paper.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from auvbench.envs._validate import Interval, check_fields, check_positive
from auvbench.jit import dual

FloatArray = NDArray[np.float64]

#: Speed of a current field, m/s: a uniform current's speed, a jet's peak speed U (the paper:
#: 1 m/s; the strongest tidal races run at about 5 m/s).
CURRENT_SPEED_BOUNDS = Interval(0.0, 10.0, "m/s", "current.CURRENT_SPEED_BOUNDS")


@runtime_checkable
class CurrentField(Protocol):
    """Anything with a batched ``velocity(positions, t)``."""

    def velocity(
        self, positions: FloatArray, t: ArrayLike, phase: ArrayLike | None = None
    ) -> FloatArray:
        """Current velocity (m/s) at ``positions`` (N, 3), times ``t`` (scalar or (N,)) and,
        for fields that have one, per-point phases (vector envs)."""
        ...


@dataclass(frozen=True)
class NoCurrent:
    """Still water."""

    def velocity(
        self, positions: FloatArray, t: ArrayLike, phase: ArrayLike | None = None
    ) -> FloatArray:
        """Zero velocity at every point.

        :param positions: (N, 3) points, m.
        :param t: time, s (unused).
        :param phase: unused (the field has no phase).
        :return: (N, 3) zeros.
        """
        return np.zeros((np.shape(positions)[0], 3))


@dataclass(frozen=True)
class UniformCurrent:
    """A steady, uniform current."""

    vector: tuple[float, float, float] = (0.5, 0.0, 0.0)
    """Current velocity, m/s, earth frame."""

    def __post_init__(self) -> None:
        check_fields(self)
        object.__setattr__(self, "vector", tuple(float(v) for v in self.vector))
        CURRENT_SPEED_BOUNDS.check("UniformCurrent.vector (speed)", np.linalg.norm(self.vector))

    def velocity(
        self, positions: FloatArray, t: ArrayLike, phase: ArrayLike | None = None
    ) -> FloatArray:
        """The same velocity at every point.

        :param positions: (N, 3) points, m.
        :param t: time, s (unused).
        :param phase: unused (the field has no phase).
        :return: (N, 3) copies of ``vector``.
        """
        return np.broadcast_to(np.asarray(self.vector), (np.shape(positions)[0], 3)).copy()


@dual
def _amplitude(t: NDArray, b0: float, delta: float, omega: float, phase: NDArray) -> NDArray:
    """``B(t) = B0 + delta cos(omega t + phase)``, paper eq. (18) (see :func:`jet_amplitude`)."""
    return b0 + delta * np.cos(omega * t + phase)


def jet_amplitude(t: ArrayLike, b0: float, delta: float, omega: float, phase: ArrayLike) -> NDArray:
    """Meander amplitude ``B(t) = B0 + delta cos(omega t + phase)``, paper eq. (18).

    The paper does not print the phase; it is a parameter here (see docs/paper-notes.md).

    :param t: time, s (scalar or (N,)).
    :param b0: mean amplitude B0 (dimensionless, in units of L).
    :param delta: amplitude of the oscillation.
    :param omega: angular frequency, rad/s.
    :param phase: phase, rad (scalar or (N,)).
    :return: B(t), broadcast shape of ``t`` and ``phase``.
    """
    return _amplitude.py_func(np.asarray(t, dtype=float), b0, delta, omega, phase)


@dual
def jet_velocity(
    positions: FloatArray,
    t: FloatArray,
    phase: FloatArray,
    c: float,
    k: float,
    g: float,
    b0: float,
    delta: float,
    omega: float,
    x0: float,
    y0: float,
    length_scale: float,
    peak_speed: float,
) -> FloatArray:
    """Current velocity from the analytic gradient of the stream function of eq. (17)-(18).

    With ``s = (y' - B cos T) / D``, ``T = k (x' - c t)``, ``D = sqrt(1 + g^2 B^2 sin^2 T)``:
    ``u = U sech^2(s) / D`` and ``v = -U sech^2(s) ds/dx'`` where
    ``ds/dx' = B k sin T / D - (y' - B cos T) g^2 B^2 k sin T cos T / D^3``.

    The one implementation of the formula, for both backends (numba compiles this source).

    :param positions: (N, 3) points, m.
    :param t: (N,) times, s.
    :param phase: (N,) phases of B(t), rad.
    :param c: phase speed, L/s.  :param k: wavenumber.  :param g: denominator coefficient gamma.
    :param b0: mean amplitude.  :param delta: amplitude oscillation.  :param omega: rad/s.
    :param x0: offset along x, m.  :param y0: offset along y, m.  :param length_scale: L, m.
    :param peak_speed: U, m/s.
    :return: (N, 3) velocity, m/s (vertical component 0).
    """
    xs = (positions[:, 0] - x0) / length_scale
    ys = (positions[:, 1] - y0) / length_scale
    b = _amplitude(t, b0, delta, omega, phase)
    big_t = k * (xs - c * t)
    sin_t = np.sin(big_t)
    cos_t = np.cos(big_t)
    gbs = g * b * sin_t
    d2 = 1.0 + gbs * gbs
    d = np.sqrt(d2)
    num = ys - b * cos_t
    s = num / d
    th = np.tanh(s)
    sech2 = 1.0 - th * th
    ds_dx = b * k * sin_t / d - num * g * g * b * b * k * sin_t * cos_t / (d2 * d)
    out = np.zeros((positions.shape[0], 3))
    out[:, 0] = peak_speed * sech2 / d
    out[:, 1] = -peak_speed * sech2 * ds_dx
    return out


def jet_stream_function(
    x: ArrayLike,
    y: ArrayLike,
    t: ArrayLike,
    *,
    c: float,
    k: float,
    gamma: float,
    b0: float,
    delta: float,
    omega: float,
    phase: ArrayLike,
) -> NDArray:
    """Meandering-jet stream function in scaled coordinates, paper eq. (17).

    ``phi = 1 - tanh((y - B cos(k(x - c t))) / sqrt(1 + gamma^2 B^2 sin^2(k(x - c t))))``.

    :param x: scaled x' = (x - x0) / L.
    :param y: scaled y' = (y - y0) / L.
    :param t: time, s.
    :return: phi, broadcast shape of the inputs.
    """
    b = jet_amplitude(t, b0, delta, omega, phase)
    theta = k * (np.asarray(x) - c * np.asarray(t))
    den = np.sqrt(1.0 + (gamma * b * np.sin(theta)) ** 2)
    return 1.0 - np.tanh((np.asarray(y) - b * np.cos(theta)) / den)


@dataclass(frozen=True)
class MeanderingJet:
    """The paper's time-varying meandering jet, eq. (17)-(18), with analytic velocities.

    ``current = U * (-d phi / d y', d phi / d x', 0)`` with ``x' = (x - x0) / L`` and
    ``y' = (y - y0) / L``, so ``U`` is the jet's peak speed whatever ``L`` is.
    """

    c: float = 0.15
    """Phase speed of the meander, in units of L per second (paper: 0.15)."""
    k: float = 1.0
    """Wavenumber of the meander, rad per unit L (paper: 1)."""
    gamma: float | None = 0.88
    """Coefficient in the denominator of eq. (17) (paper: 0.88); ``None`` uses ``k`` as in the
    meandering-jet literature (it comes from the slope of the jet axis)."""
    b0: float = 0.15
    """Mean meander amplitude B0, units of L (paper: 0.15)."""
    delta: float = 0.3
    """Oscillation of the amplitude, units of L (paper: 0.3; B changes sign since B0 < delta)."""
    omega: float = 0.4
    """Angular frequency of the amplitude oscillation, rad/s (paper: 0.4)."""
    phase: float = math.pi / 2
    """Phase of the amplitude oscillation, rad (not given by the paper; pi/2 after Samelson)."""
    x0: float = 0.0
    """Offset of the jet along x, m."""
    y0: float = 0.0
    """Offset of the jet axis along y, m."""
    length_scale: float = 1.0
    """Length scale L, m (paper: 1)."""
    peak_speed: float = 1.0
    """Peak jet speed U, m/s (paper: 1)."""

    def __post_init__(self) -> None:
        check_fields(self)  # every field a finite real number (gamma: or None)
        check_positive("MeanderingJet.length_scale", self.length_scale)
        CURRENT_SPEED_BOUNDS.check("MeanderingJet.peak_speed", self.peak_speed)

    @property
    def gamma_value(self) -> float:
        """The denominator coefficient actually used (``k`` when ``gamma`` is None)."""
        return self.k if self.gamma is None else self.gamma

    def stream_function(self, positions: FloatArray, t: ArrayLike) -> FloatArray:
        """Stream function phi (dimensionless) at ``positions`` (N, 3), eq. (17).

        :param positions: (N, 3) points, m.
        :param t: time, s (scalar or (N,)).
        :return: (N,) phi.
        """
        p = np.asarray(positions, dtype=float)
        return jet_stream_function(
            (p[:, 0] - self.x0) / self.length_scale,
            (p[:, 1] - self.y0) / self.length_scale,
            t,
            c=self.c,
            k=self.k,
            gamma=self.gamma_value,
            b0=self.b0,
            delta=self.delta,
            omega=self.omega,
            phase=self.phase,
        )

    def velocity(
        self, positions: FloatArray, t: ArrayLike, phase: ArrayLike | None = None
    ) -> FloatArray:
        """Current velocity from the analytic gradient of eq. (17), vectorised
        (:func:`jet_velocity`).

        :param positions: (N, 3) points, m.
        :param t: time, s (scalar or (N,)).
        :param phase: optional per-point phase (N,) overriding ``self.phase`` (vector envs).
        :return: (N, 3) velocity, m/s (vertical component 0).
        """
        return _phased_velocity(jet_velocity, self, positions, t, phase)

    def same_but_phase(self, other: object) -> bool:
        """Whether ``other`` is this field up to its ``phase`` (a vector env's slots may differ
        in the phase only)."""
        return isinstance(other, MeanderingJet) and other._params == self._params

    @cached_property
    def _params(self) -> tuple[float, ...]:
        """The scalar arguments of :func:`jet_velocity` after ``phase``, as floats."""
        names = ("c", "k", "gamma_value", "b0", "delta", "omega", "x0", "y0", "length_scale")
        return (*(float(getattr(self, n)) for n in names), float(self.peak_speed))


def _phased_velocity(
    kernel: Callable[..., FloatArray],
    field: MeanderingJet | DoubleGyre | StraightJet,
    positions: FloatArray,
    t: ArrayLike,
    phase: ArrayLike | None,
) -> FloatArray:
    """``kernel(positions, t, phase, *field._params)`` with ``t`` and ``phase`` (default: the
    field's own) per point: the ``velocity`` of every phased field."""
    p = np.asarray(positions, dtype=float)
    n = p.shape[0]
    phase = _per_point(field.phase if phase is None else phase, n)
    return kernel(p, _per_point(t, n), phase, *field._params)


def _per_point(value: ArrayLike, n: int) -> FloatArray:
    """``value`` as a contiguous float array of shape (n,) (a scalar is repeated)."""
    if type(value) is np.ndarray and value.shape == (n,) and value.dtype == np.float64:
        return value
    arr = np.asarray(value, dtype=float)
    if arr.shape == (n,):
        return np.ascontiguousarray(arr)
    return np.full(n, arr) if arr.ndim == 0 else np.ascontiguousarray(np.broadcast_to(arr, (n,)))


@runtime_checkable
class PhasedField(Protocol):
    """A field whose scenes may differ in a ``phase`` only (the jet, the double gyre): a vector
    env's slots then share the field and pass their phases per point."""

    phase: float

    def same_but_phase(self, other: object) -> bool:
        """Whether ``other`` is this field up to its ``phase``."""
        ...


@dual
def gyre_velocity(
    positions: FloatArray,
    t: FloatArray,
    phase: FloatArray,
    eps: float,
    omega: float,
    x0: float,
    y0: float,
    length_scale: float,
    peak_speed: float,
) -> FloatArray:
    """Current velocity of the time-dependent double gyre from its analytic stream function.

    Shadden, Lekien and Marsden (2005), scaled: with ``x' = (x - x0) / L``, ``y' = (y - y0) / L``,
    ``a = eps sin(omega t + phase)``, ``f = a x'^2 + (1 - 2a) x'`` and the stream function
    ``psi = (U L / pi) sin(pi f) sin(pi y')`` (m^2/s), the velocity is
    ``u = -d psi/dy = -U sin(pi f) cos(pi y')`` and
    ``v = d psi/dx = U cos(pi f) sin(pi y') df/dx'`` with ``df/dx' = 2 a x' + 1 - 2a``.

    The one implementation of the formula, for both backends (numba compiles this source).

    :param positions: (N, 3) points, m.
    :param t: (N,) times, s.
    :param phase: (N,) phases of the oscillation, rad.
    :param eps: amplitude of the oscillation of the dividing line (Shadden: 0.25).
    :param omega: angular frequency, rad/s.
    :param x0: x of the gyres' corner, m.  :param y0: y of that corner, m.
    :param length_scale: L, m (one gyre is L x L; the pair spans 2L in x).
    :param peak_speed: U, m/s.
    :return: (N, 3) velocity, m/s (vertical component 0).
    """
    xs = (positions[:, 0] - x0) / length_scale
    ys = (positions[:, 1] - y0) / length_scale
    a = eps * np.sin(omega * t + phase)
    f = a * xs * xs + (1.0 - 2.0 * a) * xs
    dfdx = 2.0 * a * xs + 1.0 - 2.0 * a
    out = np.zeros((positions.shape[0], 3))
    out[:, 0] = -peak_speed * np.sin(np.pi * f) * np.cos(np.pi * ys)
    out[:, 1] = peak_speed * np.cos(np.pi * f) * np.sin(np.pi * ys) * dfdx
    return out


@dataclass(frozen=True)
class DoubleGyre:
    """The time-dependent double gyre (Shadden et al. 2005), the usual second benchmark flow of
    ocean path planning, with analytic velocities (:func:`gyre_velocity`).

    Two counter-rotating gyres fill ``[x0, x0 + 2L] x [y0, y0 + L]``; the line between them
    sways by ``eps`` (in units of L) with period ``2 pi / omega``. The formula continues
    beyond that rectangle (the next gyre row in y, growing speeds in x outside ``[0, 2L]``), so
    a task keeps its domain within about ``[x0 - L/2, x0 + 5L/2]`` in x.
    """

    eps: float = 0.25
    """Oscillation of the dividing line, units of L (Shadden: 0.25)."""
    omega: float = 2.0 * math.pi / 20.0
    """Angular frequency, rad/s (Shadden: 2 pi / 10 in units of time; here a 20 s period)."""
    phase: float = 0.0
    """Phase of the oscillation, rad (drawn per scene by the task families)."""
    x0: float = 0.0
    """x of the gyres' corner, m."""
    y0: float = 0.0
    """y of the gyres' corner, m."""
    length_scale: float = 1.0
    """L, m: one gyre is L x L."""
    peak_speed: float = 1.0
    """U, m/s: the speed on the gyres' edges at ``eps = 0`` (up to ``(1 + 2 eps) U`` in v)."""

    def __post_init__(self) -> None:
        check_fields(self)  # every field a finite real number
        check_positive("DoubleGyre.length_scale", self.length_scale)
        check_positive("DoubleGyre.eps", self.eps, allow_zero=True)
        CURRENT_SPEED_BOUNDS.check("DoubleGyre.peak_speed", self.peak_speed)

    def stream_function(self, positions: FloatArray, t: ArrayLike) -> FloatArray:
        """Stream function psi (m^2/s) at ``positions`` (N, 3): ``u = -dpsi/dy``,
        ``v = dpsi/dx``.

        :param positions: (N, 3) points, m.
        :param t: time, s (scalar or (N,)).
        :return: (N,) psi.
        """
        p = np.asarray(positions, dtype=float)
        xs = (p[:, 0] - self.x0) / self.length_scale
        ys = (p[:, 1] - self.y0) / self.length_scale
        a = self.eps * np.sin(self.omega * np.asarray(t, dtype=float) + self.phase)
        f = a * xs * xs + (1.0 - 2.0 * a) * xs
        scale = self.peak_speed * self.length_scale / math.pi
        return scale * np.sin(math.pi * f) * np.sin(math.pi * ys)

    def velocity(
        self, positions: FloatArray, t: ArrayLike, phase: ArrayLike | None = None
    ) -> FloatArray:
        """Current velocity from the analytic gradient of the stream function, vectorised.

        :param positions: (N, 3) points, m.
        :param t: time, s (scalar or (N,)).
        :param phase: optional per-point phase (N,) overriding ``self.phase`` (vector envs).
        :return: (N, 3) velocity, m/s (vertical component 0).
        """
        return _phased_velocity(gyre_velocity, self, positions, t, phase)

    def same_but_phase(self, other: object) -> bool:
        """Whether ``other`` is this field up to its ``phase``."""
        return isinstance(other, DoubleGyre) and other._params == self._params

    @cached_property
    def _params(self) -> tuple[float, ...]:
        """The scalar arguments of :func:`gyre_velocity` after ``phase``, as floats."""
        names = ("eps", "omega", "x0", "y0", "length_scale", "peak_speed")
        return tuple(float(getattr(self, n)) for n in names)


@dual
def straight_jet_velocity(
    positions: FloatArray,
    t: FloatArray,
    phase: FloatArray,
    x0: float,
    y0: float,
    length_scale: float,
    peak_speed: float,
) -> FloatArray:
    """Current velocity of a straight, steady jet: ``U sech^2(d / L)`` along its axis.

    The axis runs through ``(x0, y0)`` in the horizontal direction ``phase`` (rad from +x);
    ``d = -(x - x0) sin(phase) + (y - y0) cos(phase)`` is the signed distance from it, so the
    velocity is ``U sech^2(d / L) (cos phase, sin phase, 0)``: divergence-free (it varies across
    the flow only), the profile of the meandering jet without its meander.

    The one implementation of the formula, for both backends (numba compiles this source).

    :param positions: (N, 3) points, m.
    :param t: (N,) times, s (the field is steady; kept for the phased fields' signature).
    :param phase: (N,) directions of the flow, rad.
    :param x0: x of a point on the axis, m.  :param y0: y of that point, m.
    :param length_scale: L, m (the half width at sech^2 = 0.42).
    :param peak_speed: U, m/s, on the axis.
    :return: (N, 3) velocity, m/s (vertical component 0).
    """
    c = np.cos(phase)
    s = np.sin(phase)
    d = (positions[:, 1] - y0) * c - (positions[:, 0] - x0) * s
    th = np.tanh(d / length_scale)
    speed = peak_speed * (1.0 - th * th)
    out = np.zeros((positions.shape[0], 3))
    out[:, 0] = speed * c
    out[:, 1] = speed * s
    return out


@dataclass(frozen=True)
class StraightJet:
    """A straight, steady jet ``U sech^2(d / L)`` along an axis through ``(x0, y0)`` in the
    horizontal direction ``phase`` (:func:`straight_jet_velocity`).

    Its ``phase`` is the direction of the flow, so scenes (a vector env's slots) may differ in
    it as in the other phased fields' phase: the ``tail-jet`` current regime
    (:mod:`auvbench.envs.current_regimes`) sets it to each scene's route heading, a current
    that helps a route riding it downstream.
    """

    phase: float = 0.0
    """Direction of the flow in the horizontal plane, rad from +x."""
    x0: float = 0.0
    """x of a point on the axis, m."""
    y0: float = 0.0
    """y of that point, m."""
    length_scale: float = 5.0
    """L, m: the speed is ``U sech^2(d / L)`` at distance ``d`` from the axis."""
    peak_speed: float = 1.0
    """U, m/s, on the axis."""

    def __post_init__(self) -> None:
        check_fields(self)  # every field a finite real number
        check_positive("StraightJet.length_scale", self.length_scale)
        CURRENT_SPEED_BOUNDS.check("StraightJet.peak_speed", self.peak_speed)

    def velocity(
        self, positions: FloatArray, t: ArrayLike, phase: ArrayLike | None = None
    ) -> FloatArray:
        """Current velocity (:func:`straight_jet_velocity`), vectorised.

        :param positions: (N, 3) points, m.
        :param t: time, s (scalar or (N,); the field is steady).
        :param phase: optional per-point direction (N,) overriding ``self.phase`` (vector envs).
        :return: (N, 3) velocity, m/s (vertical component 0).
        """
        return _phased_velocity(straight_jet_velocity, self, positions, t, phase)

    def same_but_phase(self, other: object) -> bool:
        """Whether ``other`` is this field up to its ``phase`` (its direction)."""
        return isinstance(other, StraightJet) and other._params == self._params

    @cached_property
    def _params(self) -> tuple[float, ...]:
        """The scalar arguments of :func:`straight_jet_velocity` after ``phase``, as floats."""
        return tuple(float(getattr(self, n)) for n in ("x0", "y0", "length_scale", "peak_speed"))
