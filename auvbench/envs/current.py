"""Ocean current fields: the paper's time-varying meandering jet, still water and a uniform flow.

Every field is a frozen dataclass with one batched method,
``velocity(positions: (N, 3), t: float | (N,)) -> (N, 3)`` in m/s, earth frame (x north, y east,
z down). The current is horizontal and the same at every depth, as in the paper.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from auvbench.envs._validate import check_finite, check_positive

FloatArray = NDArray[np.float64]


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
        object.__setattr__(self, "vector", check_finite("UniformCurrent.vector", self.vector, 3))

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
    return b0 + delta * np.cos(omega * np.asarray(t, dtype=float) + phase)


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
        for name in ("c", "k", "b0", "delta", "omega", "phase", "x0", "y0"):
            check_finite(f"MeanderingJet.{name}", getattr(self, name))
        if self.gamma is not None:
            check_finite("MeanderingJet.gamma", self.gamma)
        check_positive("MeanderingJet.length_scale", self.length_scale)
        check_finite("MeanderingJet.peak_speed", self.peak_speed)
        if self.peak_speed < 0:
            raise ValueError(f"MeanderingJet.peak_speed must be >= 0, got {self.peak_speed}")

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
        """Current velocity from the analytic gradient of eq. (17), vectorised.

        With ``s = (y' - B cos T) / D``, ``T = k (x' - c t)``, ``D = sqrt(1 + g^2 B^2 sin^2 T)``:
        ``u = U sech^2(s) / D`` and ``v = -U sech^2(s) ds/dx'`` where
        ``ds/dx' = B k sin T / D - (y' - B cos T) g^2 B^2 k sin T cos T / D^3``.

        :param positions: (N, 3) points, m.
        :param t: time, s (scalar or (N,)).
        :param phase: optional per-point phase (N,) overriding ``self.phase`` (vector envs).
        :return: (N, 3) velocity, m/s (vertical component 0).
        """
        p = np.asarray(positions, dtype=float)
        t = np.asarray(t, dtype=float)
        xs = (p[:, 0] - self.x0) / self.length_scale
        ys = (p[:, 1] - self.y0) / self.length_scale
        b = jet_amplitude(
            t, self.b0, self.delta, self.omega, self.phase if phase is None else phase
        )
        g = self.gamma_value
        big_t = self.k * (xs - self.c * t)
        sin_t = np.sin(big_t)
        cos_t = np.cos(big_t)
        d2 = 1.0 + (g * b * sin_t) ** 2
        d = np.sqrt(d2)
        num = ys - b * cos_t
        s = num / d
        sech2 = 1.0 - np.tanh(s) ** 2
        ds_dx = b * self.k * sin_t / d - num * g * g * b * b * self.k * sin_t * cos_t / (d2 * d)
        out = np.zeros((p.shape[0], 3))
        out[:, 0] = self.peak_speed * sech2 / d
        out[:, 1] = -self.peak_speed * sech2 * ds_dx
        return out
