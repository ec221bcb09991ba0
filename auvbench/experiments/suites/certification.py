"""Reference certification of a suite's scenes: one CSV per scene set, checked by scene hash."""

from __future__ import annotations

import csv
import hashlib
import io
import math
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from auvbench.baselines.reference import reference_time
from auvbench.envs.splits import (
    family_task,
    make_scene,
    scene_hash,
    split_seeds,
    train_scene,
)
from auvbench.envs.tasks import Scene
from auvbench.experiments.suites.spec import Suite, SuiteCell, SuiteError, read_checked_csv
from auvbench.records import write_atomic
from auvbench.runner import Job

#: Columns of a certification file, in order.
CERT_COLUMNS = (
    "family",
    "level",
    "regime",
    "split",
    "scene_seed",
    "scene_hash",
    "solved",
    "reference_time",
    "straight_time",
    "remaining_error",
)
#: Scenes certified between two atomic rewrites of a certification file.
CERT_CHUNK = 5


#: Key of a suite job's ``env`` that pins the digest of its scenes (:meth:`CellScenes.digest`).
SCENES_KEY = "scenes_sha256"


def cert_path(root: Path, family: str, level: str, regime: str) -> Path:
    """The certification file of a scene set."""
    return Path(root) / f"{family}__{level}__{regime}.csv"


def read_certification(path: Path) -> dict[tuple[str, int], dict[str, Any]]:
    """The rows of a certification file by ``(split, scene_seed)`` (none if it does not exist).

    :raises SuiteError: unexpected columns or a malformed value (names the file and line).
    """
    rows = read_checked_csv(path, CERT_COLUMNS, _parse_cert)
    return {(row["split"], row["scene_seed"]): row for _, row in rows}


def _parse_cert(raw: dict[str, str]) -> dict[str, Any]:
    if raw["solved"] not in ("0", "1"):
        raise ValueError(f"solved must be 0 or 1, got {raw['solved']!r}")
    ref = math.inf if raw["reference_time"] == "" else float(raw["reference_time"])
    row: dict[str, Any] = {k: raw[k] for k in ("family", "level", "regime", "split", "scene_hash")}
    row.update(
        scene_seed=int(raw["scene_seed"]),
        solved=raw["solved"] == "1",
        reference_time=ref,
        straight_time=float(raw["straight_time"]),
        remaining_error=float(raw["remaining_error"]),
    )
    if row["solved"] != math.isfinite(ref):
        raise ValueError("a solved scene needs a finite reference time, an unsolved one none")
    return row


def write_certification(path: Path, rows: Iterable[dict[str, Any]]) -> None:
    """Write certification rows atomically, sorted by split and scene seed."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(CERT_COLUMNS), lineterminator="\n")
    writer.writeheader()
    for row in sorted(rows, key=lambda r: (r["split"], r["scene_seed"])):
        out = dict(row)
        out["solved"] = "1" if row["solved"] else "0"
        out["reference_time"] = repr(row["reference_time"]) if row["solved"] else ""
        out["straight_time"] = repr(float(row["straight_time"]))
        out["remaining_error"] = repr(float(row["remaining_error"]))
        writer.writerow({k: out[k] for k in CERT_COLUMNS})
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_atomic(Path(path), buf.getvalue())


def scene_of(family: str, level: str, regime: str, split: str, seed: int) -> Scene:
    """The scene of ``seed`` in a split (a train seed whose scene is a held-out one raises).

    :raises SuiteError: a seed outside the split, or a held-out train draw.
    """
    if split == "train":
        scene = train_scene(family, level, regime, seed)
        if scene is None:
            raise SuiteError(f"scene seed {seed}: its scene is held out, not a train scene")
        return scene
    seeds = split_seeds(family, level, split)
    if not seeds[0] <= seed <= seeds[-1]:
        raise SuiteError(f"scene seed {seed} is not a {split} seed ({seeds[0]}..{seeds[-1]})")
    return make_scene(family, level, regime, seed)


def certify_scene(family: str, level: str, regime: str, split: str, seed: int) -> dict[str, Any]:
    """Run the reference on one scene: its certification row."""
    task = family_task(family, level, regime, split)
    scene = scene_of(family, level, regime, split, seed)
    try:
        result = reference_time(task, scene)
    except RuntimeError as err:  # the reference's own failure: the scene stays uncertified
        print(
            f"auvbench: reference failed on {family}-{level}-{regime} {split} scene {seed} "
            f"({err}); not certified",
            file=sys.stderr,
            flush=True,
        )
        result = None
    solved = bool(result is not None and result.success and math.isfinite(result.time))
    return {
        "family": family,
        "level": level,
        "regime": regime,
        "split": split,
        "scene_seed": int(seed),
        "scene_hash": scene_hash(scene),
        "solved": solved,
        "reference_time": float(result.time) if solved else math.inf,
        "straight_time": float(scene.straight_line / task.speed),
        "remaining_error": float(result.remaining_error) if result is not None else math.inf,
    }


def certify(
    family: str,
    level: str,
    regime: str,
    splits: dict[str, Sequence[int]],
    root: str,
    chunk: int = CERT_CHUNK,
) -> str:
    """Certify the scenes of a scene set (a job: module-level, plain arguments), resumable.

    Scenes already in the file with the generator's present hash are kept; the others are run
    and the file is rewritten atomically every ``chunk`` scenes.

    :param splits: scene seeds per split.
    :param root: folder of the certification files.
    :return: the file.
    """
    path = cert_path(Path(root), family, level, regime)
    rows = read_certification(path)
    todo = outdated_certification(Path(root), (family, level, regime), splits)
    for k, (split, seed) in enumerate(todo, start=1):
        rows[(split, seed)] = certify_scene(family, level, regime, split, seed)
        if k % chunk == 0 or k == len(todo):
            write_certification(path, rows.values())
    return str(path)


def stale_certification(
    root: Path, scene_set: tuple[str, str, str], splits: dict[str, Sequence[int]]
) -> list[tuple[dict[str, Any], str]]:
    """The certified rows of ``splits`` whose scene hash is not the one the generator gives
    here, each with the present hash (scenes without a row are not listed)."""
    rows = read_certification(cert_path(root, *scene_set))
    out = []
    for split, seeds in splits.items():
        for seed in seeds:
            row = rows.get((split, int(seed)))
            if row is not None:
                present = scene_hash(scene_of(*scene_set, split, int(seed)))
                if row["scene_hash"] != present:
                    out.append((row, present))
    return out


def outdated_certification(
    root: Path, scene_set: tuple[str, str, str], splits: dict[str, Sequence[int]]
) -> list[tuple[str, int]]:
    """The ``(split, seed)`` of ``splits`` without a certification row or whose row's scene
    hash is not the generator's present one (:func:`stale_certification`)."""
    stale = {
        (row["split"], row["scene_seed"]) for row, _ in stale_certification(root, scene_set, splits)
    }
    todo = stale | set(missing_certification(root, scene_set, splits))
    return [(s, int(x)) for s, seeds in splits.items() for x in seeds if (s, int(x)) in todo]


def hash_mismatch(path: Path, row: dict[str, Any], present: str) -> SuiteError:
    """The one-line error for a certified scene whose generator now gives another hash: it names
    the scene set, the split and seed, both hashes and what to do."""
    where = f"{row['family']}/{row['level']}/{row['regime']}"
    return SuiteError(
        f"{path}: {where} {row['split']} scene {row['scene_seed']} hashes {present} here but "
        f"{row['scene_hash']} in the certification (another generator, or a host that draws "
        "another scene); certify again: auvbench suites certify --recertify"
    )


def check_certified_hashes(
    root: Path, scene_set: tuple[str, str, str], splits: dict[str, Sequence[int]]
) -> None:
    """Raise :func:`hash_mismatch` for the first certified scene of ``splits`` whose present
    hash is not the certified one (:func:`stale_certification`).

    :raises SuiteError: a certified scene hashes otherwise here.
    """
    stale = stale_certification(root, scene_set, splits)
    if stale:
        raise hash_mismatch(cert_path(root, *scene_set), *stale[0])


def certification_jobs(suite: Suite, root: Path, recertify: bool = False) -> list[Job]:
    """One runner job per scene set of ``suite`` whose certification is incomplete (scenes
    without a row) or, with ``recertify``, stale (a scene hash that the generator no longer
    gives).

    :raises SuiteError: without ``recertify``, a certified scene that hashes otherwise here
        (:func:`hash_mismatch`): a certification is never silently redone.
    """
    jobs = []
    for family, level, regime in suite.scene_sets():
        splits = suite.certified_splits(family, level, regime)
        if not recertify:
            check_certified_hashes(root, (family, level, regime), splits)
        if not outdated_certification(root, (family, level, regime), splits):
            continue
        args = (family, level, regime, {k: list(v) for k, v in splits.items()}, str(root))
        key = str(cert_path(root, family, level, regime))
        jobs.append(Job(key=key, fn=certify, args=args, kind="certify"))
    return jobs


def missing_certification(
    root: Path, scene_set: tuple[str, str, str], splits: dict[str, Sequence[int]]
) -> list[tuple[str, int]]:
    """The ``(split, seed)`` of ``splits`` without a certification row (hashes not checked;
    :func:`certify` checks them)."""
    rows = read_certification(cert_path(root, *scene_set))
    return [(s, int(x)) for s, seeds in splits.items() for x in seeds if (s, int(x)) not in rows]


@dataclass
class CellScenes:
    """The certified test scenes of one cell."""

    seeds: list[int]
    """Certified test scene seeds, in order."""
    dropped: list[int]
    """Test scene seeds the reference did not solve (left out of the evaluation)."""
    reference_time: dict[int, float] = field(default_factory=dict)
    straight_time: dict[int, float] = field(default_factory=dict)
    scene_hash: dict[int, str] = field(default_factory=dict)

    def digest(self) -> str:
        """SHA-256 of the played scenes' seeds and hashes: a job spec pins it, so a changed
        generator or certification redoes the cell's evaluation (as a retrained agent does)."""
        text = ",".join(f"{s}:{self.scene_hash[s]}" for s in self.seeds)
        return hashlib.sha256(text.encode()).hexdigest()


def cell_scenes(suite: Suite, cell: SuiteCell, root: Path) -> CellScenes:
    """The certified test scenes of ``cell``.

    :raises SuiteError: a scene of the suite is not certified yet (run :func:`certify`), or a
        certified scene hashes otherwise here (:func:`hash_mismatch`): it is never played
        against another scene's reference time.
    """
    splits = {"test": suite.certified_splits(cell.family, cell.level)["test"]}
    missing = missing_certification(root, cell.scene_set, splits)
    if missing:
        raise SuiteError(
            f"{cert_path(root, *cell.scene_set)}: {len(missing)} test scenes of {cell.name} not "
            "certified yet; run `auvbench suites certify`"
        )
    check_certified_hashes(root, cell.scene_set, splits)
    rows = read_certification(cert_path(root, *cell.scene_set))
    out = CellScenes([], [])
    for seed in splits["test"]:
        row = rows[("test", int(seed))]
        (out.seeds if row["solved"] else out.dropped).append(int(seed))
        out.reference_time[int(seed)] = row["reference_time"]
        out.straight_time[int(seed)] = row["straight_time"]
        out.scene_hash[int(seed)] = row["scene_hash"]
    return out


def train_digest(cell: SuiteCell, seeds: Sequence[int]) -> str:
    """:meth:`CellScenes.digest` of the train scenes of ``seeds`` in ``cell``'s scene set (the
    scenes as drawn: a held-out draw among them is refused when it is played)."""
    hashes = {int(s): scene_hash(make_scene(*cell.scene_set, int(s))) for s in seeds}
    return CellScenes(list(hashes), [], scene_hash=hashes).digest()


def certified_cells(suite: Suite, root: Path, warn: bool = False) -> list[SuiteCell]:
    """The cells of ``suite`` whose test scenes are all certified (``warn``: name the others on
    stderr)."""
    done, missing = [], []
    for cell in suite.cells:
        splits = {"test": suite.certified_splits(cell.family, cell.level)["test"]}
        (missing if missing_certification(root, cell.scene_set, splits) else done).append(cell)
    if warn and missing:
        names = ", ".join(c.name for c in missing)
        print(
            f"auvbench: {len(missing)} suite cells not certified yet, left out ({names}); run "
            "`auvbench suites certify`",
            file=sys.stderr,
            flush=True,
        )
    return done
