"""The potential-field formulas of the MPF-VS paper, eq. (2)-(5) and (8)-(16), one function each.

All functions take scalar distances (m) and gains and return scalars (or a pair of scalars): the
caller builds vectors from unit vectors, with the paper's conventions

- ``n_XG``: unit vector from the vehicle X towards the goal G (``d_xg = |G - X|``);
- ``n_OX``: unit vector from the obstacle's nearest surface point towards X (``d_xo`` is the
  shortest distance from X to the obstacle, paper Assumption 2 and the text under eq. 4);
- ``n_in``: the same direction in the inner "maximum repulsion" regime of eq. (8).

A force magnitude ``f`` returned here is the component along the unit vector named in its
docstring; every force is the negative gradient of the potential of the same equation (the tests
check this by finite differences).

The functions are compiled by numba under the package's one JIT switch
(:mod:`auvbench.jit`: ``AUVBENCH_NUMBA=0`` or ``NUMBA_DISABLE_JIT=1`` runs them as plain
Python); it is the same source either way (:func:`~auvbench.jit.jit`).
"""

from __future__ import annotations

import math

from auvbench.jit import jit, numba_enabled

#: Whether the kernels run compiled: the backend of :mod:`auvbench.jit` when this
#: module was imported (a read-only snapshot for reports; ``set_backend`` is the switch).
HAVE_NUMBA: bool = numba_enabled()


# ----------------------------------------------------------------------------------------------
# Traditional APF, eq. (2)-(5)
# ----------------------------------------------------------------------------------------------


@jit
def total_potential(u_att: float, u_rep: float) -> float:
    """Total potential ``U_total = U_att + U_rep``, eq. (2) (repulsions of several obstacles
    superpose, paper Assumption 1)."""
    return u_att + u_rep


@jit
def attractive_potential(d_xg: float, l1: float) -> float:
    """Attractive potential ``U_att = 1/2 lambda_1 |d_XG|^2``, eq. (3).

    :param d_xg: distance from X to the goal, m.
    :param l1: attractive gain lambda_1.
    """
    return 0.5 * l1 * d_xg * d_xg


@jit
def repulsive_potential(d_xo: float, l2: float, d_o: float) -> float:
    """Repulsive potential ``U_rep = 1/2 lambda_2 (1/|d_XO| - 1/d_o)^2`` for ``|d_XO| < d_o``,
    else 0, eq. (4).

    :param d_xo: shortest distance from X to the obstacle, m (> 0).
    :param l2: repulsive gain lambda_2.
    :param d_o: influence distance, m.
    """
    if d_xo >= d_o:
        return 0.0
    w = 1.0 / d_xo - 1.0 / d_o
    return 0.5 * l2 * w * w


@jit
def attractive_force(d_xg: float, l1: float) -> float:
    """Attractive force ``F_att = -grad U_att = lambda_1 |d_XG| n_XG``, eq. (5) of eq. (3).

    :return: the component along ``n_XG``.
    """
    return l1 * d_xg


@jit
def repulsive_force(d_xo: float, l2: float, d_o: float) -> float:
    """Repulsive force ``F_rep = -grad U_rep = lambda_2 (1/|d_XO| - 1/d_o) |d_XO|^-2 n_OX``
    for ``|d_XO| < d_o``, else 0, eq. (5) of eq. (4).

    :return: the component along ``n_OX`` (away from the obstacle).
    """
    if d_xo >= d_o:
        return 0.0
    return l2 * (1.0 / d_xo - 1.0 / d_o) / (d_xo * d_xo)


# ----------------------------------------------------------------------------------------------
# MPF: modified repulsion for GNRON, eq. (8)-(10)
# ----------------------------------------------------------------------------------------------


@jit
def modified_repulsive_potential(
    d_xo: float, d_xg: float, l2: float, d_o: float, a: float
) -> float:
    """Modified repulsive potential ``1/2 lambda_2 (1/|d_XO| - 1/d_o)^2 |d_XG|^a`` for
    ``|d_XO| < d_o``, else 0: eq. (8), first two cases (the factor ``|d_XG|^a`` makes the goal
    the global minimum when it lies inside the obstacle's influence, the GNRON fix).

    :param d_xo: shortest distance from X to the obstacle, m (> 0).
    :param d_xg: distance from X to the goal, m.
    :param a: the positive exponent a.
    """
    if d_xo >= d_o:
        return 0.0
    w = 1.0 / d_xo - 1.0 / d_o
    return 0.5 * l2 * w * w * d_xg**a


@jit
def modified_repulsive_force(
    d_xo: float, d_xg: float, l2: float, d_o: float, a: float
) -> tuple[float, float]:
    """Modified repulsive force ``F_rep1 + F_rep2``, eq. (9)-(10) (the negative gradient of eq. 8):

    ``F_rep1 = lambda_2 (1/|d_XO| - 1/d_o) |d_XO|^-2 |d_XG|^a n_OX`` and
    ``F_rep2 = a/2 lambda_2 (1/|d_XO| - 1/d_o)^2 |d_XG|^(a-1) n_XG``.

    Typo fixed: the paper prints ``n/2`` in ``F_rep2``; the gradient of eq. (8) gives ``a/2``.
    ``F_rep2`` pulls towards the goal, so near G the repulsion no longer holds the vehicle off.

    :param d_xg: distance from X to the goal, m (> 0 when ``a < 1``).
    :return: ``(component along n_OX, component along n_XG)``; ``(0, 0)`` for ``d_xo >= d_o``.
    """
    if d_xo >= d_o:
        return 0.0, 0.0
    w = 1.0 / d_xo - 1.0 / d_o
    return l2 * w / (d_xo * d_xo) * d_xg**a, 0.5 * a * l2 * w * w * d_xg ** (a - 1.0)


@jit
def max_repulsive_potential(d_in: float, u_repmax: float) -> float:
    """Inner "maximum repulsion" potential ``U_repmax / (2 (1 + |d_in|^2))``, eq. (8), third case
    (inside radius R of an open obstacle's centroid; see docs/paper-notes.md).

    :param d_in: shortest distance from X to the obstacle, m.
    :param u_repmax: the maximum repulsive potential U_repmax (the value at ``d_in = 0`` is
        ``U_repmax / 2``).
    """
    return u_repmax / (2.0 * (1.0 + d_in * d_in))


@jit
def max_repulsive_force(d_in: float, u_repmax: float) -> float:
    """Inner repulsive force ``F_rep3 = |d_in| U_repmax (1 + |d_in|^2)^-2 n_in``, eq. (10).

    Typo fixed: the paper prints ``(1 + |d_in|)^-2``; the gradient of eq. (8)'s third case has
    ``(1 + |d_in|^2)^-2``.

    :return: the component along ``n_in`` (away from the nearest obstacle point).
    """
    q = 1.0 + d_in * d_in
    return d_in * u_repmax / (q * q)


# ----------------------------------------------------------------------------------------------
# MPF: rotated attraction for the U-shaped trap, eq. (11)-(14); distance factor, eq. (15)-(16)
# ----------------------------------------------------------------------------------------------


@jit
def attenuation(h: float, m: float) -> float:
    """Strict attenuation function ``B(X) = exp(-H(X)^m)``, eq. (13).

    :param h: magnitude of the total force H(X) (>= 0).
    :param m: decay rate m.
    :return: B in (0, 1]: 1 where the total force vanishes, -> 0 as it grows.
    """
    return math.exp(-(h**m))


@jit
def rotation(b: float, theta: float) -> tuple[float, float]:
    """The rotation matrix F(X) of eq. (12), as ``(cos, sin)`` of its angle.

    Eq. (12) is ``Rz(-theta) Rz(B theta) Rz(theta)``; rotations about one axis commute, so
    ``F(X) = Rz(B(X) theta)``: the identity for ``B = 0`` and ``Rz(theta)`` for ``B = 1``, as
    the text under eq. (14) says. Applied to ``(x, y, z)`` it gives
    ``(c x - s y, s x + c y, z)``.

    :param b: attenuation B(X), eq. (13).
    :param theta: the random angle theta, rad.
    """
    angle = b * theta
    return math.cos(angle), math.sin(angle)


@jit
def distance_factor(d_xg: float) -> float:
    """Distance factor ``M(X) = 1 / |d_XG|^2 + 1``, eq. (15) (~1 far from the goal, grows as
    ``|d_XG|^-2`` near it, so the attraction ``lambda_1 (|d_XG| + 1/|d_XG|)`` never decays to 0).

    :param d_xg: distance from X to the goal, m (> 0).
    """
    return 1.0 / (d_xg * d_xg) + 1.0


@jit
def modified_attractive_force(d_xg: float, l1: float, m_factor: float) -> float:
    """Magnitude of the modified attraction ``lambda_1 |d_XG| M(X)``, eq. (16) (eq. 14 for
    ``M = 1``); its direction is ``F(X) n_XG``, the goal direction rotated by eq. (12).

    Eq. (14) prints ``-lambda_1 |d_XG| n_XG F(X)``: with ``n_XG`` towards the goal the force must
    attract, so the sign is read as part of the direction (``n_GX = -n_XG``), and the row-vector
    product ``n F`` as ``F^T n``, a rotation by ``-B theta``; theta's sign is random, so the two
    readings give the same planner.

    :param m_factor: ``M(X)`` of eq. (15), or 1 without the distance factor.
    """
    return l1 * d_xg * m_factor
