"""The files of a safe folder (an agent or a training checkpoint): readers that never unpickle,
and the SHA-256 manifest.

Each reader takes one file format that cannot hold code (JSON, torch tensors through
``torch.load(weights_only=True)``, ``.npz`` arrays through ``numpy.load(allow_pickle=False)``)
and turns anything else, and any damaged file, into a :class:`SafeFormatError` that names the
file. :func:`write_manifest` records the SHA-256 of a folder's files once they are complete;
:func:`check_manifest` checks them before anything is read. The safe agent format
(:mod:`auvbench.agents.safe_io`) and the training checkpoints (:mod:`auvbench.agents.checkpoint`)
both use them.
"""

from __future__ import annotations

import hashlib
import json
import pickle
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

#: Format name and version written into ``agent.json`` and ``manifest.json``.
FORMAT = "auvbench-ppo-safe"
VERSION = 1
POLICY_FILE = "policy.pt"
AGENT_FILE = "agent.json"
NORM_FILE = "vecnormalize.npz"
MANIFEST_FILE = "manifest.json"


class SafeFormatError(ValueError):
    """A safe folder (agent or checkpoint) is incomplete, modified, out of bounds or not in the
    expected format; the message names the file and the field."""


class UntrustedPickleError(SafeFormatError):
    """A file that only unpickling can read (an SB3 ``.zip``, a ``VecNormalize`` ``.pkl``) was
    given without ``trust_pickle=True`` (CLI: ``--trust-pickle``); unpickling can run code."""


def sha256_file(path: Path) -> str:
    """Hex SHA-256 of a file."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


# --------------------------------------------------------------------------- safe readers


def read_json(path: Path) -> dict[str, Any]:
    """A JSON object from ``path``.

    :raises SafeFormatError: not valid JSON, or not an object, naming the file.
    """
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise SafeFormatError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise SafeFormatError(f"{path}: expected a JSON object, got {type(data).__name__}")
    return data


def read_torch(path: Path) -> Any:
    """``torch.load(path, weights_only=True)`` on the CPU: tensors and plain containers only.

    :raises SafeFormatError: the file holds anything else (a pickled object is refused before it
        is built), or torch cannot read it (empty, truncated, not a torch file), naming the file.
    """
    import torch

    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:  # anything but tensors and plain containers
        # torch's message is a page long and suggests weights_only=False: keep only the reason.
        reason = _one_line(str(exc).partition("WeightsUnpickler error:")[2] or str(exc))
        raise SafeFormatError(
            f"{path}: not a plain state_dict (tensors and containers only); refusing to load "
            f"({reason.split('. ')[0]})"
        ) from None
    except Exception as exc:  # a damaged file raises EOFError, KeyError, ...: all "unreadable"
        raise SafeFormatError(
            f"{path}: not a readable torch file (empty, truncated or corrupt: "
            f"{type(exc).__name__}: {_one_line(str(exc))})"
        ) from None


def _one_line(text: str, limit: int = 200) -> str:
    """The first non-empty line of ``text``, at most ``limit`` characters (messages are printed
    as one line)."""
    line = next((x.strip() for x in text.splitlines() if x.strip()), "")
    return line if len(line) <= limit else line[: limit - 3] + "..."


def check_finite(tensors: Any, path: Path, field: str = "") -> None:
    """Every floating-point tensor in ``tensors`` (nested dicts, lists and tuples) is finite.

    :raises SafeFormatError: naming the file and the tensor (e.g. ``state[3]['exp_avg']``).
    """
    import torch

    if isinstance(tensors, dict):
        for key, value in tensors.items():
            check_finite(value, path, f"{field}[{key!r}]" if field else str(key))
    elif isinstance(tensors, (list, tuple)):
        for i, value in enumerate(tensors):
            check_finite(value, path, f"{field}[{i}]")
    elif isinstance(tensors, torch.Tensor) and tensors.is_floating_point():
        if not bool(torch.isfinite(tensors).all()):
            raise SafeFormatError(f"{path}: tensor {field!r} has non-finite values (NaN or inf)")


def read_state_dict(path: Path) -> dict[str, Any]:
    """A module's ``state_dict`` (name -> float tensor, all finite), read by :func:`read_torch`.

    :raises SafeFormatError: see :func:`read_torch`; not a flat mapping of float tensors, or a
        non-finite value, naming the file and the tensor.
    """
    import torch

    state = read_torch(path)
    if not isinstance(state, dict) or not all(
        isinstance(k, str) and isinstance(v, torch.Tensor) and v.is_floating_point()
        for k, v in state.items()
    ):
        raise SafeFormatError(f"{path}: not a state_dict of float tensors")
    check_finite(state, path)
    return state


def read_arrays(path: Path) -> dict[str, np.ndarray]:
    """Every array of an ``.npz`` file, read with ``allow_pickle=False``.

    :raises SafeFormatError: an object array (refused unread), or a file numpy cannot read
        (empty, truncated, corrupt), naming the file.
    """
    try:
        with np.load(path, allow_pickle=False) as npz:
            return {name: npz[name] for name in npz.files}
    except Exception as exc:  # a damaged file raises BadZipFile, EOFError, ...: all "unreadable"
        raise SafeFormatError(
            f"{path}: not a readable .npz of plain arrays ({type(exc).__name__}: "
            f"{_one_line(str(exc))})"
        ) from None


# --------------------------------------------------------------------------- manifest


def write_manifest(
    folder: Path, files: Sequence[str], fmt: str = FORMAT, version: int = VERSION
) -> Path:
    """Write ``folder/manifest.json``: ``fmt``, ``version`` and the SHA-256 of each of ``files``
    (call it last, once the files are complete)."""
    folder = Path(folder)
    manifest = {
        "format": fmt,
        "version": version,
        "sha256": {name: sha256_file(folder / name) for name in files},
    }
    path = folder / MANIFEST_FILE
    path.write_text(json.dumps(manifest, indent=2) + "\n")
    return path


def check_manifest(
    folder: str | Path,
    *,
    fmt: str = FORMAT,
    version: int = VERSION,
    files: Sequence[str] = (POLICY_FILE, AGENT_FILE, NORM_FILE),
    required: Sequence[str] = (POLICY_FILE, AGENT_FILE),
    manifest_sha256: str | None = None,
    what: str = "safe agent folder",
) -> dict[str, Any]:
    """Check a folder's manifest (written by :func:`write_manifest`) and every listed file's
    SHA-256; return the manifest.

    :param fmt: the format name the manifest must carry.
    :param version: the format version it must carry.
    :param files: the file names it may list.
    :param required: the file names it must list.
    :param manifest_sha256: if given, the manifest file itself must have this SHA-256.
    :param what: what the folder is, for the messages.
    :raises SafeFormatError: a missing file, a checksum mismatch (naming the file) or a foreign
        format.
    """
    folder = Path(folder)
    mpath = folder / MANIFEST_FILE
    if not mpath.is_file():
        raise SafeFormatError(f"{folder}: no {MANIFEST_FILE}; not a {what}")
    if manifest_sha256 is not None and sha256_file(mpath) != manifest_sha256.lower():
        raise SafeFormatError(
            f"{mpath}: SHA-256 mismatch for {MANIFEST_FILE} (expected {manifest_sha256}, got "
            f"{sha256_file(mpath)}); refusing to load"
        )
    manifest = read_json(mpath)
    if manifest.get("format") != fmt:
        raise SafeFormatError(f"{mpath}: not an {fmt} manifest")
    if manifest.get("version") != version:
        raise SafeFormatError(f"{mpath}: format version {manifest.get('version')!r} != {version}")
    hashes = manifest.get("sha256")
    if not isinstance(hashes, dict):
        raise SafeFormatError(f"{mpath}: no 'sha256' table")
    for name in required:
        if name not in hashes:
            raise SafeFormatError(f"{mpath}: {name} is not listed")
    for name, expected in hashes.items():
        if name not in files:
            raise SafeFormatError(f"{mpath}: unexpected file {name!r} listed")
        path = folder / name
        if not path.is_file():
            raise SafeFormatError(f"{folder}: {name} is listed in {MANIFEST_FILE} but missing")
        actual = sha256_file(path)
        if actual != expected:
            raise SafeFormatError(
                f"{path}: SHA-256 mismatch for {name} (manifest {expected}, file {actual}); "
                "the file was modified or corrupted; refusing to load"
            )
    return manifest
