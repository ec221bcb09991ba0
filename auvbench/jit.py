"""The one JIT switch of the package, which its numba-compiled functions go through.

Every hot function is written once, in the subset of Python and numpy that numba compiles
(scalar loops, array expressions, no Python objects), and decorated here:

- :func:`dual` for array code (the physics core, the current, the obstacle geometry of
  :mod:`auvbench.envs.geometry`, the sonar, the reference planner's kernels): numpy's semantics
  for floating-point errors (x / 0 is inf or NaN, no exception), in both executions;
- :func:`jit` for scalar code (the potential-field formulas and kernels of
  :mod:`auvbench.baselines`): Python's semantics (x / 0 of floats raises ``ZeroDivisionError``),
  in both executions.

Either way the decorated function runs compiled by numba under the ``numba`` backend (the
default) and as the very same source, interpreted as plain Python/numpy, under the ``numpy``
backend, which the environment variable ``AUVBENCH_NUMBA=0`` (or ``false``/``no``/``off``)
selects, as does numba's own ``NUMBA_DISABLE_JIT=1``; :func:`set_backend` switches at run time,
for the whole package at once. numba is a dependency of the package (``pyproject.toml``), not an
option: the ``numpy`` backend is the reference execution of the same source (for debugging and
for the tests), not a fallback for a missing numba, and it is slow (the geometry kernels are
loops over vehicles x beams x primitives).

Both executions evaluate the same IEEE operations in the same order (no fast-math, no FMA
contraction), so they agree bit for bit, except in the last bit of the transcendental functions
that numpy evaluates with its own SIMD code and numba with libm (``tanh`` in the meandering jet,
``log`` in the log-progress reward term; ``sin``, ``cos``, ``sqrt`` agree).

The first use on a machine compiles the kernels (some tens of seconds of CPU); numba caches them
next to the sources (``__pycache__``), so later processes load them in well under a second.
A compiled function may call other decorated functions, but should call only those of its own
file: numba's cache does not notice edits in other files. Every compiled function of the package
goes through this switch, the reference lattice's search too.
"""

from __future__ import annotations

import contextlib
import functools
import os
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

import numba
import numpy as np
from numba.core.errors import TypingError
from numba.extending import overload

F = TypeVar("F", bound=Callable[..., Any])

BACKENDS = ("numba", "numpy")
_OFF = ("0", "false", "no", "off")


def _default_is_numba() -> bool:
    """``numba`` unless ``AUVBENCH_NUMBA`` is off or numba's ``NUMBA_DISABLE_JIT`` is set."""
    wanted = os.environ.get("AUVBENCH_NUMBA", "1").strip().lower() not in _OFF
    return wanted and not numba.config.DISABLE_JIT


class _State:
    """The selected backend (a module-level flag read on every call of a decorated function)."""

    numba: bool = _default_is_numba()
    #: Inside an interpreted :func:`dual` function (whose ``np.errstate`` is on).
    interpreting: bool = False


def numba_available() -> bool:
    """Whether the ``numba`` backend can be selected (numba is a dependency, so unless
    ``NUMBA_DISABLE_JIT`` is set)."""
    return not numba.config.DISABLE_JIT


def get_backend() -> str:
    """The active backend: ``"numba"`` (compiled) or ``"numpy"`` (the same source, interpreted)."""
    return "numba" if _State.numba else "numpy"


def set_backend(name: str) -> str:
    """Select the execution of every decorated function of the package, for the whole process.

    :param name: ``"numba"`` or ``"numpy"``.
    :return: the previously active backend.
    :raises ValueError: an unknown name.
    :raises RuntimeError: ``"numba"`` while ``NUMBA_DISABLE_JIT`` is set (numba then compiles
        nothing).
    """
    if name not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {name!r}")
    if name == "numba" and not numba_available():
        raise RuntimeError("the numba backend is off while NUMBA_DISABLE_JIT is set")
    previous = get_backend()
    _State.numba = name == "numba"
    return previous


@contextlib.contextmanager
def use_backend(name: str) -> Iterator[None]:
    """Context manager: run the block with backend ``name``, then restore the previous one."""
    previous = set_backend(name)
    try:
        yield
    finally:
        set_backend(previous)


def numba_enabled() -> bool:
    """True when the numba backend is active."""
    return _State.numba


def njit(fn: F, error_model: str = "numpy") -> F:
    """``numba.njit`` with the project's options: cached on disk, no fast-math (IEEE results are
    kept bit for bit), the GIL released, and ``error_model`` (``"numpy"``: x / 0 is inf or NaN;
    ``"python"``: it raises)."""
    return numba.njit(cache=True, error_model=error_model, nogil=True)(fn)  # type: ignore[no-any-return]


def _decorate(fn: F, error_model: str) -> F:
    compiled: list[Any] = []
    quiet = error_model == "numpy"

    @functools.wraps(fn)
    def wrapper(*args: Any) -> Any:  # positional only: keywords would cost every call
        if _State.numba:
            if not compiled:
                compiled.append(njit(fn, error_model))
            try:
                return compiled[0](*args)
            except TypingError:
                pass
        if not quiet or _State.interpreting:
            return fn(*args)
        # numpy's error model, as compiled: x / 0 and sqrt(-1) give inf / NaN without a warning
        _State.interpreting = True
        try:
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                return fn(*args)
        finally:
            _State.interpreting = False

    wrapper.py_func = fn  # type: ignore[attr-defined]
    wrapper.compiled = compiled  # type: ignore[attr-defined]
    # Inside other compiled code, a call of the wrapper compiles ``fn`` in place (what
    # numba.extending.register_jitable does for a plain function).
    overload(wrapper, jit_options={"error_model": error_model}, strict=False)(
        lambda *args, **kwargs: fn
    )
    return wrapper  # type: ignore[return-value]


def dual(fn: F) -> F:
    """Run array code ``fn`` compiled by numba under the numba backend, interpreted otherwise.

    ``fn`` must be written in the subset of numpy that numba compiles; it may call other
    decorated functions. It is compiled on its first call (or loaded from numba's cache) and
    takes positional arguments only. Arguments numba cannot type (lists, objects) fall back to
    the interpreted execution. Floating-point errors follow numpy in both executions: x / 0 and
    sqrt(-1) give inf and NaN, without a warning (interpreted, the outermost call runs under
    ``np.errstate``). The plain function is ``wrapper.py_func``; ``wrapper.compiled`` holds the
    numba dispatcher once the function has been compiled (or loaded) for a call from Python.
    """
    return _decorate(fn, "numpy")


def jit(fn: F) -> F:
    """:func:`dual` for scalar Python code: floating-point errors follow Python (x / 0 of floats
    raises ``ZeroDivisionError``) compiled as interpreted, so both executions fail alike."""
    return _decorate(fn, "python")
