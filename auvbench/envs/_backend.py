"""Backend switch of the physics core: numba-compiled kernels, or the pure-numpy reference.

Every hot function of the world model exists once, as numpy code. Two kinds of numba kernels
speed it up:

- *one-source* functions (decorated with :func:`dual`): the numpy source itself is compiled by
  numba (array expressions, no Python objects), so the equation is written once and runs on
  either engine;
- loop kernels (:mod:`auvbench.envs._numba_kernels`) for the ray-casts and signed distances, whose
  numpy form broadcasts and reduces in ways numba cannot compile; they evaluate the same
  floating-point operations in the same order as the numpy functions they replace, and the tests
  check them against each other bit for bit.

The numba backend is used when ``import numba`` works and the environment variable
``AUVBENCH_NUMBA`` is not ``0`` (or ``false``/``no``/``off``); :func:`set_backend` switches at run
time. Numba is optional: without it everything runs on numpy, with identical results except in the
last bit of the transcendental functions that numpy evaluates with its own SIMD code and numba
with libm (``tanh`` in the current, ``log`` in the log-progress reward term; ``sin``, ``cos``,
``sqrt`` agree, and the observation's ``exp`` is taken in numpy on both backends), so trajectories
of the two backends agree to round-off, not bit for bit, in the meandering jet.

The first use on a machine compiles the kernels (about 20 s of CPU); numba caches them next to
the sources (``__pycache__``), so later processes load them in well under a second.
"""

from __future__ import annotations

import contextlib
import functools
import os
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

try:  # numba is optional: any failure to import it selects the numpy backend
    import numba as _numba
except Exception:  # pragma: no cover - depends on the installation
    _numba = None

F = TypeVar("F", bound=Callable[..., Any])

BACKENDS = ("numba", "numpy")
_OFF = ("0", "false", "no", "off")


def numba_available() -> bool:
    """Whether numba imported (the ``numba`` backend can be selected)."""
    return _numba is not None


class _State:
    """The selected backend (a module-level flag read on every kernel call)."""

    numba: bool = numba_available() and os.environ.get("AUVBENCH_NUMBA", "1").lower() not in _OFF


def get_backend() -> str:
    """The active backend: ``"numba"`` or ``"numpy"``."""
    return "numba" if _State.numba else "numpy"


def set_backend(name: str) -> str:
    """Select the backend of the physics kernels for the whole process.

    :param name: ``"numba"`` or ``"numpy"``.
    :return: the previously active backend.
    :raises ValueError: an unknown name.
    :raises RuntimeError: ``"numba"`` when numba is not installed.
    """
    if name not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {name!r}")
    if name == "numba" and not numba_available():
        raise RuntimeError("the numba backend needs numba (pip install numba)")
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


def njit(fn: F) -> F:
    """``numba.njit`` with the project's options (cached on disk, numpy error model: x / 0 is
    inf or NaN as in numpy, no exception; no fast-math, so IEEE results are kept bit for bit).

    Without numba, returns ``fn`` unchanged (it is then never called by the dispatchers).
    """
    if _numba is None:  # pragma: no cover - depends on the installation
        return fn
    return _numba.njit(cache=True, error_model="numpy", nogil=True)(fn)  # type: ignore[no-any-return]


def dual(fn: F) -> F:
    """Run ``fn`` compiled by numba under the numba backend, as plain numpy otherwise.

    ``fn`` must be written in the subset of numpy that numba compiles (array expressions, no
    Python objects); it may call other ``dual`` functions. It is compiled on its first call (or
    loaded from numba's cache). Arguments numba cannot type (lists, objects) fall back to the
    numpy execution. The plain function stays available as ``wrapper.py_func``.
    """
    compiled: list[Any] = []

    @functools.wraps(fn)
    def wrapper(*args: Any) -> Any:
        if _State.numba:
            if not compiled:
                compiled.append(njit(fn))
            try:
                return compiled[0](*args)
            except _numba.core.errors.TypingError:
                pass
        return fn(*args)

    wrapper.py_func = fn  # type: ignore[attr-defined]
    if _numba is not None:
        # Inside other compiled code, a call of the wrapper compiles ``fn`` in place (what
        # numba.extending.register_jitable does for a plain function).
        from numba.extending import overload

        overload(wrapper, jit_options={"error_model": "numpy"}, strict=False)(
            lambda *args, **kwargs: fn
        )
    return wrapper  # type: ignore[return-value]


def numba_enabled() -> bool:
    """True when the numba backend is active (the kernels' dispatch test)."""
    return _State.numba
