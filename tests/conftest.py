"""Test-session set-up.

``python3 run.py test`` runs the suite with one pytest-xdist worker per core (``-n auto``), so
each worker computes with one torch thread: two processes with two threads each on the 2-core
machine ran several times slower than two with one.

Tests marked ``expensive`` (over ~10 s; ``pytest -m "not expensive"`` leaves them out) run
first, so that pytest-xdist, which hands out tests in order as workers free up, does not start
a long one last. Under xdist the distribution is ``loadgroup`` (``load``, except that the tests
of one ``xdist_group`` go to one worker): tests that draw the same costly scenes (cached per
process) share a group, so the scenes are drawn once, not once per worker.
"""

from __future__ import annotations

import os

import pytest

if os.environ.get("PYTEST_XDIST_WORKER"):
    import torch

    torch.set_num_threads(1)


def pytest_configure(config: pytest.Config) -> None:
    # -n without --dist is "load" (set by xdist before this hook): keep the xdist_group marks
    if getattr(config.option, "dist", "no") == "load":
        config.option.dist = "loadgroup"


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The expensive tests first (a stable sort: otherwise in collection order)."""
    items.sort(key=lambda item: item.get_closest_marker("expensive") is None)


@pytest.fixture(params=["default", "numpy"])
def backend(request: pytest.FixtureRequest):  # noqa: ANN201
    """The default backend (numba), and the numpy reference (the same kernels, interpreted)."""
    from auvbench import jit

    if request.param == "default":
        yield request.param
    else:
        with jit.use_backend("numpy"):
            yield request.param
