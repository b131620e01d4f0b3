"""On-disk layout of versioned datasets: names, content hashes and the ``_manifest.json``.

Layout::

    <root>/<name>/v<k>-<hash12>/_manifest.json
    <root>/<name>/v<k>-<hash12>/<table>/part-<nnnnn>.parquet     (own files)
    <root>/<name>/v<k>-<hash12>/<table>/<origin-version>_part-<nnnnn>.parquet -> ../../<origin>/...
    <root>/<name>/.tmp-<uuid>/     (a version being written: invisible to every reader)
    <root>/<name>/.staging-<key>/  (finished shards waiting to be adopted into one version;
                                    see i2sl.data.staging: invisible to every reader)
    <root>/<name>/.lock            (serialises the choice of k between concurrent writers)

The content hash is ``sha256`` of the text ``"i2sl-dataset <schema_version>\\n"`` followed by one
line ``"<relative path> <file sha256>\\n"`` per data file in sorted path order, so it depends on
the bytes of the data and where they sit in the version, never on config, time or host.
``hash12`` is its first 12 hex digits.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import re
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from i2sl.data.schema import check_schema_version
from i2sl.errors import UserError

MANIFEST = "_manifest.json"
TMP_PREFIX = ".tmp-"
WRITER_INFO = "_writer.json"  # inside a temp dir only: who is writing it (see clean_temp)
LOCK = ".lock"
CHECKSUM_KEY = "manifest_sha256"
REQUIRED_KEYS = ("schema_version", "name", "version", "content_hash", "created_at",
                 "code_revision", "seed", "config", "parents", "tables", "extra")

_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
_TABLE_RE = re.compile(r"^[a-z][a-z0-9_]*$")
_VERSION_RE = re.compile(r"^v([1-9][0-9]*)-([0-9a-f]{12})$")


def check_name(name: str) -> str:
    """Return ``name`` if it is a valid dataset name (one path component), else UserError."""
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise UserError(f"dataset name {name!r}: use letters, digits, '_', '-', '.' (no '/')")
    return name


def check_table(table: str) -> str:
    """Return ``table`` if it is a valid table name (lower snake case), else ValueError."""
    if not isinstance(table, str) or not _TABLE_RE.match(table):
        raise ValueError(f"table name {table!r}: must be lower snake case")
    return table


def parse_version_id(text: str) -> tuple[int, str] | None:
    """``(k, hash12)`` of a version id ``v<k>-<hash12>``, or None if ``text`` is not one."""
    m = _VERSION_RE.match(text)
    return (int(m.group(1)), m.group(2)) if m else None


def version_dirs(dataset_dir: Path) -> list[tuple[int, str, Path]]:
    """Committed versions ``(k, id, path)`` of a dataset sorted by k; temp dirs never match."""
    if not dataset_dir.is_dir():
        return []
    found = []
    for p in dataset_dir.iterdir():
        parsed = parse_version_id(p.name)
        if parsed is not None and p.is_dir():
            found.append((parsed[0], p.name, p))
    return sorted(found)


def file_sha256(path: Path, *, fsync: bool = False) -> str:
    """Hex sha256 of a file's bytes (follows symlinks); ``fsync`` also flushes it to disk."""
    with open(path, "rb") as f:
        digest = hashlib.file_digest(f, "sha256").hexdigest()
        if fsync:
            os.fsync(f.fileno())
    return digest


def content_hash(schema_version: str, files: Iterable[tuple[str, str]]) -> str:
    """The content hash of a version from ``(relative path, file sha256)`` pairs (any order)."""
    h = hashlib.sha256(f"i2sl-dataset {schema_version}\n".encode())
    for path, sha in sorted(files):
        h.update(f"{path} {sha}\n".encode())
    return h.hexdigest()


def manifest_files(manifest: dict) -> Iterator[tuple[str, dict]]:
    """``(table, file entry)`` of every data file listed in a manifest, in manifest order."""
    for table, info in manifest["tables"].items():
        for entry in info["files"]:
            yield table, entry


def to_json(obj: Any) -> Any:
    """``json.dumps`` default: numpy scalars/arrays and paths, everything else is an error."""
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable: {obj!r}")


def _canonical(manifest: dict) -> bytes:
    body = {k: v for k, v in manifest.items() if k != CHECKSUM_KEY}
    return json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()


def jsonable(obj: Any) -> Any:
    """``obj`` as plain JSON types (raises TypeError/ValueError early for bad config values)."""
    return json.loads(json.dumps(obj, default=to_json, allow_nan=False))


def write_manifest(version_dir: Path, manifest: dict) -> None:
    """Write ``_manifest.json`` with its own checksum (so any later edit is detected), fsynced."""
    manifest = jsonable(manifest)
    manifest[CHECKSUM_KEY] = hashlib.sha256(_canonical(manifest)).hexdigest()
    path = version_dir / MANIFEST
    with open(path, "w", encoding="utf-8") as f:
        json.dump(manifest, f, indent=2, sort_keys=False)
        f.write("\n")
        f.flush()
        os.fsync(f.fileno())


def manifest_problems(version_dir: Path) -> tuple[dict | None, list[str]]:
    """Read and check a version's manifest without touching data files.

    Returns:
        ``(manifest, problems)``; manifest is None when it cannot be used at all. Each problem is
        one line naming the file.
    """
    path = version_dir / MANIFEST
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None, [f"{path}: missing manifest ({version_dir} is not a dataset version)"]
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        return None, [f"{path}: invalid manifest: {e}"]
    if not isinstance(manifest, dict):
        return None, [f"{path}: invalid manifest: not a JSON object"]
    missing = [k for k in (*REQUIRED_KEYS, CHECKSUM_KEY) if k not in manifest]
    if missing:
        return None, [f"{path}: invalid manifest: missing {', '.join(missing)}"]
    try:
        check_schema_version(manifest["schema_version"], str(path))
    except UserError as e:
        return None, [str(e)]
    problems = []
    if hashlib.sha256(_canonical(manifest)).hexdigest() != manifest[CHECKSUM_KEY]:
        problems.append(f"{path}: manifest checksum mismatch (the manifest was edited or corrupted)")
    try:
        pairs = [(e["path"], e["sha256"]) for _, e in manifest_files(manifest)]
    except (AttributeError, KeyError, TypeError) as e:
        return None, [*problems, f"{path}: invalid manifest: bad tables entry ({e!r})"]
    expected = content_hash(str(manifest["schema_version"]), pairs)
    if expected != manifest["content_hash"]:
        problems.append(f"{path}: content_hash does not match the listed files")
    parsed = parse_version_id(version_dir.name)
    if manifest["version"] != version_dir.name or parsed is None or parsed[1] != expected[:12]:
        problems.append(f"{path}: version {manifest['version']!r} does not match the directory "
                        f"name {version_dir.name!r} and content hash {expected[:12]}")
    return manifest, problems


def load_manifest(version_dir: Path) -> dict:
    """The manifest of a version dir; UserError (the first problem, one line) if unusable."""
    manifest, problems = manifest_problems(version_dir)
    if problems:
        raise UserError(problems[0])
    assert manifest is not None
    return manifest


def resolve(root: Path, name: str, version: str | None) -> Path:
    """The directory of ``version`` of dataset ``name`` under ``root``.

    Args:
        root: datasets root.
        name: dataset name.
        version: None or "latest" (highest k), a full id ``v3-1a2b3c4d5e6f``, ``v3``, or a unique
            prefix of an id.
    """
    dataset_dir = Path(root) / check_name(name)
    if not dataset_dir.is_dir():
        raise UserError(f"{dataset_dir}: no dataset named {name!r} under {root}")
    versions = version_dirs(dataset_dir)
    if not versions:
        raise UserError(f"{dataset_dir}: dataset {name!r} has no committed version")
    if version is None or version == "latest":
        return versions[-1][2]
    exact = [p for _, vid, p in versions if vid == version]
    by_k = [p for k, _, p in versions if re.fullmatch(r"v[0-9]+", version) and f"v{k}" == version]
    prefix = [p for _, vid, p in versions if vid.startswith(version)]
    for matches in (exact, by_k, prefix):
        if len(matches) == 1:
            return matches[0]
        if len(matches) > 1:
            names = ", ".join(p.name for p in matches[:5])
            raise UserError(f"{dataset_dir}: version {version!r} is ambiguous ({names})")
    have = ", ".join(vid for _, vid, _ in versions[-5:])
    raise UserError(f"{dataset_dir}: no version {version!r} (latest: {have})")


@contextmanager
def dataset_lock(dataset_dir: Path) -> Iterator[None]:
    """Exclusive lock of a dataset dir (held only while a version number is chosen)."""
    dataset_dir.mkdir(parents=True, exist_ok=True)
    with open(dataset_dir / LOCK, "a") as f:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f.fileno(), fcntl.LOCK_UN)


def fsync_dir(path: Path) -> None:
    """Flush a directory entry (a rename) to disk; best effort."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


PHYSICS_KEY = "physics"  # extra.physics: the physics the rows were flown in (from issue 11 on)


def version_physics(manifest: dict) -> list[dict]:
    """The physics a version's rows were flown in, one entry per distinct physics.

    Each entry is ``{"sim": option name or None, "engine": "reduced" | "rotorpy", "recorded": bool}``.
    A collected version records its own (``extra.physics``), an aggregate the union of its
    parents'. Versions written before physics was recorded still read: their entry comes from the
    ``sim.engine`` of the config in the manifest (``"reduced"`` where that key is absent, as every
    version before ``sim.engine`` existed was flown in the reduced model), with ``recorded`` False.
    """
    found = manifest.get("extra", {}).get(PHYSICS_KEY)
    if found is not None:
        entries = found if isinstance(found, list) else [found]
        return [{"sim": e.get("sim"), "engine": e.get("engine"), "recorded": True} for e in entries]
    engine = ((manifest.get("config") or {}).get("sim") or {}).get("engine", "reduced")
    return [{"sim": None, "engine": engine, "recorded": False}]


def merge_physics(manifests: Iterable[dict]) -> list[dict]:
    """The distinct physics of several versions (an aggregate's parents), in first-seen order."""
    out: list[dict] = []
    for m in manifests:
        for e in version_physics(m):
            entry = {"sim": e["sim"], "engine": e["engine"]}
            if entry not in out:
                out.append(entry)
    return out
