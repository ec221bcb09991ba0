#!/usr/bin/env python3
"""The project's single entry script: set-up plus the two jobs the README names.

    python3 run.py main     # the main job (see README)
    python3 run.py test     # the whole test suite (one pytest-xdist worker per core)
    python3 run.py bench    # the speed benchmarks

It creates (or reuses) the virtual environment ``.venv`` beside this file, installs the CPU build
of torch first (a bare ``torch`` requirement would pull a multi-GB CUDA build), then the package
with its test, ray, rliable and video extras (so the backend, cross-check and video tests run),
and reinstalls only when ``pyproject.toml`` changed. Standard library only.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = Path(os.environ.get("AUVBENCH_VENV", ROOT / ".venv"))
TORCH = "torch==2.13.0"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
PY = BIN / ("python.exe" if os.name == "nt" else "python")


def _run(*cmd: str | Path) -> None:
    print("+", " ".join(str(c) for c in cmd), flush=True)
    subprocess.run([str(c) for c in cmd], check=True, cwd=ROOT)


def setup() -> None:
    """Create or reuse the venv and install what the project needs."""
    if not PY.exists():
        venv.EnvBuilder(with_pip=True).create(VENV)
    stamp = VENV / ".auvbench-installed"
    digest = hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()
    if stamp.exists() and stamp.read_text() == digest:
        return
    pip = [PY, "-m", "pip", "install", "--disable-pip-version-check", "-q"]
    _run(*pip, TORCH)
    _run(*pip, "-e", f"{ROOT}[test,ray,rliable,video]")
    stamp.write_text(digest)


def main(argv: list[str]) -> int:
    """Dispatch ``main``, ``test`` or ``bench``; extra arguments go to the job."""
    if not argv or argv[0] not in {"main", "test", "bench"}:
        print("usage: python3 run.py {main|test|bench} [args...]", file=sys.stderr)
        return 2
    job, rest = argv[0], argv[1:]
    try:
        setup()
        if job == "main":
            _run(BIN / "auvbench", "reproduce", "--quick", "--jobs", "2", *rest)
        elif job == "test":
            _run(PY, "-m", "ruff", "check", "auvbench", "tests", "benchmarks", "run.py")
            # one worker per core (pytest-xdist), unless the caller chose (-n / -p no:xdist)
            chose = any(a.startswith(("-n", "--numprocesses")) or "no:xdist" in a for a in rest)
            workers = [] if chose else ["-n", "auto"]
            _run(PY, "-m", "pytest", *workers, *rest)
        else:
            for script in sorted((ROOT / "benchmarks").glob("*.py")):
                _run(PY, script, *rest)
    except subprocess.CalledProcessError as exc:
        return exc.returncode or 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
