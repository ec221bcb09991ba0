"""Test-session set-up.

``python3 run.py test`` runs the suite with one pytest-xdist worker per core (``-n auto``), so
each worker computes with one torch thread: two processes with two threads each on the 2-core
machine ran several times slower than two with one.
"""

from __future__ import annotations

import os

if os.environ.get("PYTEST_XDIST_WORKER"):
    import torch

    torch.set_num_threads(1)


def majority_of_three(check) -> list:  # noqa: ANN001
    """A learning oracle with margin over training seeds: ``check(seed)`` (a training run of
    that seed, judged) returns ``(passed, what)``; seeds 0, 1 and 2 are tried in turn until two
    pass (the oracle holds) or two fail (it fails, showing every seed's ``what``). One seed's
    bytes differ from host to host (torch's and the BLAS's kernels), so no single seed decides.

    :return: the ``(seed, passed, what)`` of the seeds tried.
    """
    tried = []
    for seed in range(3):
        passed, what = check(seed)
        tried.append((seed, bool(passed), what))
        wins = sum(p for _, p, _ in tried)
        if wins >= 2:
            return tried
        if len(tried) - wins >= 2:
            break
    raise AssertionError(f"fewer than 2 of 3 training seeds passed: {tried}")
