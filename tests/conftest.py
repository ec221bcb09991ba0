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
