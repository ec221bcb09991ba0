"""Run folders, for training and evaluation alike: the record each holds, how it is written, and
when it counts as done.

Every run folder holds a **record** (a JSON object) with the resolved configuration of the run
and its provenance, the same keys for every kind of run (:data:`RECORD_KEYS`, built by
:func:`start_record` and :func:`finish_record`)::

    command         the command line, as a list (sys.argv by default)
    command_line    the same, as one shell-quoted string
    git_commit      the commit of the code that runs (:func:`git_commit`)
    versions        Python and the packages that compute the result (:func:`versions`)
    host            the CPU, numpy's SIMD dispatch and the BLAS kernels (:func:`host`): what
                    can make two hosts' last bits differ
    started         local time the run started, ISO 8601
    finished_at     local time it finished (absent until then)
    seconds         wall-clock seconds of the work (summed over the sessions of a resumed run)

beside the run's own content: a training run's ``config`` (the resolved PPO settings), ``task``,
``seed``, ``resumes`` ...; an evaluation job's ``spec``. Two layouts hold it (:class:`Layout`):

- :data:`TRAINING` (``<task>__ppo__<seed>/``, :mod:`auvbench.agents`): one ``run.json``, written
  when the run starts and rewritten as it goes; its ``finished`` flag says the run is complete.
- :data:`EVALUATION` (``<task>__<planner>__<seed>/``, :mod:`auvbench.experiments.runs`): the
  folder is written whole under a temporary name and renamed (:func:`atomic_folder`); the
  record is ``config.json``, and ``done.json`` (episode count, seconds) is written last.

Files are replaced atomically (:func:`write_atomic`, :func:`write_json_atomic`,
:func:`atomic_file`: a temporary name unique to the call, then a rename), so a reader sees the
old file or the new one, never a part. A folder is trusted by its content
(:meth:`RunFolder.unfinished`: the record says it finished, and the run's own check of its data
agrees).

**One run-folder protocol.** :class:`RunFolder` is a run folder of either layout: its path, its
lock (``<parent>/.locks/<name>.lock``, :func:`file_lock`), its record (read once) and whether it
holds a finished run. A kind of job (:class:`RunKind`: the evaluation job,
:class:`auvbench.experiments.runs.EvaluationRuns`, and the training run,
:class:`auvbench.agents.train_job.TrainingRuns`) says which folder a spec names, whether the
folder holds another spec's run, and whether it holds this spec's finished run.

This module is below :mod:`auvbench.agents` and :mod:`auvbench.experiments`, and imports neither.
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import importlib.metadata
import json
import os
import platform
import re
import shlex
import shutil
import subprocess
import sys
import time
import uuid
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

#: Keys of the record that every run folder holds (see the module docstring).
RECORD_KEYS = (
    "command",
    "command_line",
    "git_commit",
    "versions",
    "host",
    "started",
    "finished_at",
    "seconds",
)
#: Distributions whose versions a record holds (besides Python and auvbench).
VERSIONED = ("numpy", "numba", "torch", "stable_baselines3", "sb3_contrib", "gymnasium")
#: A temporary folder beside ``<name>``: ``.tmp-<name>-<32 hex digits>``.
_TEMP_FOLDER = re.compile(r"\.tmp-(.+)-[0-9a-f]{32}")


@dataclass(frozen=True)
class Layout:
    """Where a kind of run folder keeps its record and how it says it is done."""

    record: str
    """File of the record."""
    done: str | None
    """File written last, whose presence says the run finished; ``None``: the record's own
    ``finished`` flag says it."""


#: A training run: ``run.json``, rewritten as the run goes, ``finished`` when done.
TRAINING = Layout(record="run.json", done=None)
#: An evaluation job: ``config.json`` (the record) and ``done.json`` (written last).
EVALUATION = Layout(record="config.json", done="done.json")


# --------------------------------------------------------------------------- provenance


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """``git rev-parse HEAD`` of the source tree when first asked in this process (the code that
    runs, even if the checkout moves on meanwhile), or ``"unknown"``."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    commit = out.stdout.strip()
    return commit if out.returncode == 0 and re.fullmatch(r"[0-9a-f]{40}", commit) else "unknown"


def versions() -> dict[str, str | None]:
    """Versions of Python, auvbench and :data:`VERSIONED` (``None`` for one not installed), read
    from the installed distributions, so nothing heavy is imported to ask."""
    found: dict[str, str | None] = {"python": platform.python_version()}
    for name in (*VERSIONED, "auvbench"):
        try:
            found[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            found[name] = None
    return found


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux, else ``platform.processor()``)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                key, _, value = line.partition(":")
                if key.strip() in ("model name", "Model", "Hardware"):
                    return value.strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def cpu_features() -> dict[str, bool]:
    """numpy's CPU-feature table (``__cpu_features__``: what it detected and dispatches to), from
    ``numpy._core`` (numpy >= 2) or ``numpy.core`` (numpy 1.x)."""
    try:
        from numpy._core._multiarray_umath import __cpu_features__
    except ImportError:  # numpy 1.x
        from numpy.core._multiarray_umath import __cpu_features__
    return dict(__cpu_features__)


@functools.lru_cache(maxsize=1)
def host() -> dict[str, Any]:
    """What can make this host's floating-point last bits differ from another's: the CPU
    (model, architecture), the SIMD features numpy sees, and numpy's BLAS with the kernels it
    chose for this CPU (``threadpoolctl``: e.g. OpenBLAS ``SkylakeX`` or ``Haswell``, the
    source of the scene hashes' former host dependence), plus numba's version (its code is
    compiled for the host CPU)."""
    blas: dict[str, Any] | None = None
    try:  # numpy's own BLAS (other packages' copies load or not, by what was imported)
        import threadpoolctl

        for lib in threadpoolctl.threadpool_info():
            if lib.get("user_api") == "blas" and "numpy" in str(lib.get("filepath")):
                blas = {k: lib.get(k) for k in ("internal_api", "version", "architecture")}
    except Exception:  # noqa: BLE001 - provenance is best effort, never a failure
        blas = None
    try:
        numba_version: str | None = importlib.metadata.version("numba")
    except importlib.metadata.PackageNotFoundError:
        numba_version = None
    return {
        "cpu": cpu_model(),
        "machine": platform.machine(),
        "numpy_simd": sorted(k for k, on in cpu_features().items() if on),
        "blas": blas,
        "numba": numba_version,
    }


def now() -> str:
    """The local time, ISO 8601 with the UTC offset (how records stamp times)."""
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")


def start_record(command: Sequence[str] | None = None, **content: Any) -> dict[str, Any]:
    """A new record: ``content`` (the run's resolved config and its own keys) and the provenance
    (command, git commit, versions, host, start time).

    :param command: the command line to record (default ``sys.argv``).
    :param content: the run's own keys, e.g. ``spec=...`` or ``task=..., config=...``.
    """
    command = [str(c) for c in (sys.argv if command is None else command)]
    return {
        **content,
        "command": command,
        "command_line": shlex.join(command),
        "git_commit": git_commit(),
        "versions": versions(),
        "host": host(),
        "started": now(),
    }


def finish_record(record: dict[str, Any], seconds: float, **results: Any) -> dict[str, Any]:
    """Mark ``record`` finished (in place, and return it): ``finished_at`` now, ``seconds`` the
    work's wall-clock seconds, and the run's ``results``."""
    record.update(results, finished_at=now(), seconds=seconds)
    return record


# --------------------------------------------------------------------------- atomic writes


@contextlib.contextmanager
def atomic_file(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (unique to this call, same suffix, so a writer
    that goes by the suffix, e.g. ``savefig``, still can); once the block has written it, it is
    renamed to ``path``. If the block raises, the temporary file is removed and ``path`` is
    left as it was."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_atomic(path: str | Path, data: str | bytes) -> Path:
    """Write ``data`` (text, UTF-8, or bytes) to ``path`` through a temporary file and a rename.

    :return: ``path``.
    """
    with atomic_file(path) as tmp:
        if isinstance(data, bytes):
            tmp.write_bytes(data)
        else:
            tmp.write_text(data, encoding="utf-8")
    return Path(path)


def write_json_atomic(
    path: str | Path,
    data: Any,
    *,
    indent: int | None = 2,
    sort_keys: bool = False,
    default: Callable[[Any], Any] | None = None,
) -> Path:
    """Write ``data`` as JSON (and a final newline) to ``path`` atomically (:func:`write_atomic`).

    :return: ``path``.
    """
    text = json.dumps(data, indent=indent, sort_keys=sort_keys, default=default)
    return write_atomic(path, text + "\n")


def temp_folder(final: str | Path) -> Path:
    """A fresh temporary name beside the folder ``final``: ``.tmp-<name>-<hex>``."""
    final = Path(final)
    return final.parent / f".tmp-{final.name}-{uuid.uuid4().hex}"


def temp_folder_owner(path: str | Path) -> str | None:
    """The name of the folder that the temporary folder ``path`` (:func:`temp_folder`) was
    made for, or ``None`` if ``path`` is not one."""
    m = _TEMP_FOLDER.fullmatch(Path(path).name)
    return m.group(1) if m else None


def replace_folder(new: str | Path, final: str | Path) -> Path:
    """Rename the complete folder ``new`` to ``final``; a folder already at ``final`` is moved
    aside under a temporary name first and removed once the new one is in place, so ``final``
    is at every moment either the old folder or the new one, whole.

    :return: ``final``.
    """
    final = Path(final)
    old = None
    if final.exists():
        old = temp_folder(final)
        os.replace(final, old)
    os.replace(new, final)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return final


@contextlib.contextmanager
def atomic_folder(final: str | Path) -> Iterator[Path]:
    """Yield an empty temporary folder beside ``final`` (:func:`temp_folder`); when the block has
    filled it, it replaces ``final`` whole (:func:`replace_folder`). If the block raises, the
    temporary folder is removed and ``final`` is left as it was."""
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_folder(final)
    tmp.mkdir()
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    replace_folder(tmp, final)


def write_block(path: str | Path, start: str, end: str, body: str) -> bool:
    """Replace the text between the markers ``start`` and ``end`` of the file ``path`` (the
    markers kept) by ``body``, atomically (:func:`write_atomic`): the one writer of the
    README's generated blocks. A file without both markers is left alone.

    :return: whether the block was written.
    """
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    if start not in text or end not in text:
        return False
    block = f"{start}\n{body.strip()}\n{end}"
    pattern = re.compile(re.escape(start) + ".*?" + re.escape(end), re.S)
    write_atomic(path, pattern.sub(lambda _: block, text))
    return True


@contextlib.contextmanager
def file_lock(path: str | Path, blocking: bool = True) -> Iterator[bool]:
    """Hold an exclusive ``flock`` on ``path`` (made if missing; released however the holder
    exits, also when it is killed): the one lock of the package's run folders and jobs.

    :param blocking: wait for the lock (the default), or yield ``False`` at once if another
        process holds it.
    :return: (yields) whether the lock is held (always ``True`` when ``blocking``).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        try:
            yield True
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


# --------------------------------------------------------------------------- the run folder


def read_record(folder: str | Path, layout: Layout) -> dict[str, Any]:
    """The record of the run in ``folder``.

    :raises OSError: no record file; ``ValueError``: not a JSON object.
    """
    record = json.loads((Path(folder) / layout.record).read_text())
    if not isinstance(record, dict):
        raise ValueError(f"expected a JSON object, got {type(record).__name__}")
    return record


class RunFolder:
    """One run folder of a :class:`Layout`: where it is, its lock, its record (read from disk
    once, on first use) and whether it holds a finished run.

    The one protocol of both kinds of run folder, evaluation jobs
    (:class:`auvbench.experiments.runs.EvaluationRuns`) and training runs
    (:class:`auvbench.agents.train_job.TrainingRuns`); each kind adds only what its record
    must hold (:class:`RunKind`). Make a new one to see a folder's files after they change.
    """

    def __init__(self, path: str | Path, layout: Layout) -> None:
        self.path = Path(path)
        self.layout = layout

    def __repr__(self) -> str:
        return f"RunFolder({str(self.path)!r}, {self.layout.record})"

    @property
    def name(self) -> str:
        """The folder's name (``<task>__<planner>__<seed>``)."""
        return self.path.name

    @property
    def record_file(self) -> Path:
        """The record's file (it may not exist)."""
        return self.path / self.layout.record

    def has_record(self) -> bool:
        """Whether the record's file exists (readable or not)."""
        return self.record_file.is_file()

    @functools.cached_property
    def _read(self) -> tuple[dict[str, Any] | None, str | None]:
        try:
            return read_record(self.path, self.layout), None
        except (OSError, ValueError) as exc:
            return None, f"{self.layout.record} unreadable ({exc})"

    @property
    def record(self) -> dict[str, Any] | None:
        """The record (``None``: no record file, or not a JSON object)."""
        return self._read[0]

    def lock(self, blocking: bool = True) -> contextlib.AbstractContextManager[bool]:
        """The run's exclusive lock (:func:`file_lock` on ``<parent>/.locks/<name>.lock``),
        held while a job checks, runs and writes the folder."""
        return file_lock(self.path.parent / ".locks" / f"{self.name}.lock", blocking)

    def unfinished(
        self, content: Callable[[Path, Mapping[str, Any]], str | None] | None = None
    ) -> str | None:
        """Why the folder is not a finished run (``None`` if it is one).

        In order: the folder exists; it finished (``layout.done`` exists, or the record's
        ``finished`` flag is set); its record is readable; and ``content(folder, record)``, the
        run's own check of its data (the right spec, every episode, valid values, ...), finds
        nothing wrong.
        """
        if not self.path.is_dir():
            return "no such folder"
        done = self.layout.done
        if done is not None and not (self.path / done).is_file():
            return f"no {done} (the job did not finish)"
        record, error = self._read
        if record is None:
            return error
        if done is None and record.get("finished") is not True:
            return f"{self.layout.record} does not say finished (the run did not finish)"
        return None if content is None else content(self.path, record)


@runtime_checkable
class RunKind(Protocol):
    """A kind of job that writes run folders (an evaluation job, a training run): the folder a
    spec names, and what its record must hold. The runner's callers ask the three questions of
    every job in this order before it runs: which folder, does it hold another spec's run
    (refuse, naming what differs), is it this spec's finished run (skip)."""

    layout: Layout

    def folder(self, runs_dir: str | Path, spec: Mapping[str, Any]) -> RunFolder:
        """The run folder of ``spec`` in ``runs_dir``."""
        ...

    def conflict(self, run: RunFolder, spec: Mapping[str, Any]) -> str | None:
        """How the run in ``run`` differs from ``spec`` in a way that replacing or continuing
        it would lose a result (``None``: none there, or the same spec)."""
        ...

    def unfinished(self, run: RunFolder, spec: Mapping[str, Any]) -> str | None:
        """Why ``run`` does not hold the finished run of ``spec`` (``None``: it does)."""
        ...


def check_done(
    folder: str | Path,
    layout: Layout,
    content: Callable[[Path, Mapping[str, Any]], str | None] | None = None,
) -> str | None:
    """Why ``folder`` is not a finished run (``None`` if it is one): :meth:`RunFolder.unfinished`.

    :param folder: the run folder.
    :param layout: :data:`TRAINING` or :data:`EVALUATION`.
    :param content: returns why the folder's data is not the complete run, or ``None``.
    """
    return RunFolder(folder, layout).unfinished(content)
