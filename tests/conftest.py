"""Test-session set-up.

``python3 run.py test`` runs the suite with one pytest-xdist worker per core (``-n auto``), so
each worker computes with one torch thread: two processes with two threads each on the 2-core
machine ran several times slower than two with one.
"""

from __future__ import annotations

import os

import pytest

if os.environ.get("PYTEST_XDIST_WORKER"):
    import torch

    torch.set_num_threads(1)


@pytest.fixture(params=["default", "numpy"])
def backend(request: pytest.FixtureRequest):  # noqa: ANN201
    """The default backend (numba), and the numpy reference (the same kernels, interpreted)."""
    from auvbench import jit

    if request.param == "default":
        yield request.param
    else:
        with jit.use_backend("numpy"):
            yield request.param
