"""Versioned datasets: write a new version by streaming chunks, or aggregate existing versions.

A version is immutable once committed. It is staged in ``<root>/<name>/.tmp-<uuid>/`` and becomes
visible in one atomic ``rename`` to ``v<k>-<hash12>`` after its manifest is written, so a crash
or a kill at any moment leaves either a complete version or nothing visible (see
:mod:`i2sl.data.manifest` for the layout and the content hash; reading is in
:mod:`i2sl.data.reading`, re-exported here).

Parquet files are written with fixed settings (zstd level 1, byte-stream-split float vectors, format
2.6, page checksums, arrow schema stored, no timestamps), so identical rows written in identical
chunks give byte-identical files and hence the same content hash (for the same pyarrow version: its name is in the footer).
Part files written elsewhere with the same settings (collection shards, :mod:`i2sl.data.parts`)
are adopted into a version by :meth:`VersionWriter.adopt`: hard-linked, never re-encoded.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import time
import uuid
from datetime import UTC, datetime
from pathlib import Path
from types import TracebackType

import pyarrow as pa

from i2sl.data.manifest import (
    TMP_PREFIX,
    WRITER_INFO,
    check_name,
    content_hash,
    dataset_lock,
    fsync_dir,
    jsonable,
    load_manifest,
    manifest_files,
    resolve,
    version_dirs,
    write_manifest,
)
from i2sl.data.parts import PARQUET_OPTIONS, PartWriter
from i2sl.data.reading import DatasetVersion, list_versions, open_version, verify
from i2sl.data.schema import SCHEMA_VERSION
from i2sl.errors import UserError

__all__ = ["VersionWriter", "aggregate", "clean_temp", "DatasetVersion", "open_version", "verify",
           "list_versions", "PARQUET_OPTIONS"]


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds").replace("+00:00", "Z")


class _Staging:
    """A temp dir that either becomes the next version of a dataset or disappears."""

    def __init__(self, dataset_dir: Path) -> None:
        self.dataset_dir = dataset_dir
        dataset_dir.mkdir(parents=True, exist_ok=True)
        self.path = dataset_dir / f"{TMP_PREFIX}{uuid.uuid4().hex}"
        self.path.mkdir()
        info = {"pid": os.getpid(), "host": socket.gethostname(), "started_at": time.time()}
        (self.path / WRITER_INFO).write_text(json.dumps(info))

    def publish(self, manifest: dict, files: list[tuple[str, str]]) -> str:
        """Hash ``files`` (relative path, sha256), write the manifest, rename; the version id."""
        chash = content_hash(SCHEMA_VERSION, files)
        manifest = {"schema_version": SCHEMA_VERSION, "name": self.dataset_dir.name, "version": None,
                    "content_hash": chash, "created_at": _now(), **manifest}
        (self.path / WRITER_INFO).unlink()
        with dataset_lock(self.dataset_dir):  # two writers must not pick the same k
            k = 1 + max((k for k, _, _ in version_dirs(self.dataset_dir)), default=0)
            version = f"v{k}-{chash[:12]}"
            manifest["version"] = version
            write_manifest(self.path, manifest)
            fsync_dir(self.path)
            os.rename(self.path, self.dataset_dir / version)
            fsync_dir(self.dataset_dir)
        return version

    def discard(self) -> None:
        shutil.rmtree(self.path, ignore_errors=True)


class VersionWriter:
    """Stream tables into a new, atomically committed version of dataset ``name``.

    Example::

        with VersionWriter(root, "dagger", config=cfg, seed=0, code_revision=rev) as w:
            for batch in batches:
                w.write("samples", batch)
            version = w.commit()

    Leaving the ``with`` block normally commits (if :meth:`commit` was not called); leaving it by
    an exception removes the temp dir. Only the chunk passed to :meth:`write` is ever in memory.

    Args:
        root: datasets root; the version goes to ``<root>/<name>/v<k>-<hash12>``.
        name: dataset name (one path component).
        config: the resolved config that produced the data (JSON serialisable).
        seed: the collection seed.
        code_revision: revision of the code that produced the data.
        parents: ids of versions this one was derived from (recorded only).
        extra: any other JSON-serialisable facts, recorded verbatim.
        rows_per_file: a part file is closed once it holds at least this many rows.
    """

    def __init__(self, root: str | Path, name: str, *, config: dict, seed: int | None,
                 code_revision: str, parents: list[str] | tuple[str, ...] = (),
                 extra: dict | None = None, rows_per_file: int = 500_000) -> None:
        if rows_per_file < 1:
            raise ValueError(f"rows_per_file={rows_per_file}: must be >= 1")
        self._dataset_dir = Path(root) / check_name(name)
        # fail now (not after hours of collection) if the config cannot go into the manifest
        self._meta = jsonable({"code_revision": code_revision, "seed": seed, "config": config,
                               "parents": list(parents), "extra": extra or {}})
        self._rows_per_file = rows_per_file
        self._staging: _Staging | None = None
        self._parts: PartWriter | None = None
        self._done = False
        self.version: str | None = None  # set by commit

    @property
    def path(self) -> Path | None:
        """The committed version's directory (None before commit)."""
        return self._dataset_dir / self.version if self.version else None

    def __enter__(self) -> VersionWriter:
        self._ensure_open()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is not None:
            self.abort()
        elif not self._done:
            self.commit()

    def _ensure_open(self) -> PartWriter:
        if self._done:
            raise RuntimeError("VersionWriter already committed or aborted")
        if self._staging is None:
            self._staging = _Staging(self._dataset_dir)
            self._parts = PartWriter(self._staging.path, self._rows_per_file)
        assert self._parts is not None
        return self._parts

    def write(self, table: str, batch: pa.RecordBatch | pa.Table) -> None:
        """Append rows to ``table`` (written to disk before this returns).

        Args:
            table: table name, e.g. ``"samples"``; known tables must match their declared schema.
            batch: rows; every batch of a table must have the same schema.
        """
        self._ensure_open().write(table, batch)

    def adopt(self, table: str, path: str | Path, *, sha256: str | None = None) -> dict:
        """Add an already-written parquet file as the next part of ``table``, without re-writing it.

        The file is hard-linked into the staged version (copied only across file systems), its
        footer checked against the table's (declared) schema, and its rows, bytes and sha256
        recorded. Parts keep the order of :meth:`write` and :meth:`adopt` calls, so adopting the
        same files in the same order gives the same content hash. The source file is left in place
        (remove it after :meth:`commit`), so a kill before the commit loses nothing.

        Args:
            table: table name, e.g. ``"samples"``.
            path: a finished parquet file, e.g. a collection shard's part.
            sha256: its expected sha256; a mismatch is refused (a damaged file never enters).

        Returns:
            the file's manifest entry.

        Raises:
            UserError: the file is unreadable, has another schema or does not match ``sha256``.
        """
        return self._ensure_open().adopt(table, Path(path), sha256=sha256)

    def commit(self) -> str:
        """Close all files, write the manifest and make the version visible; its id."""
        parts = self._ensure_open()
        assert self._staging is not None
        staging = self._staging
        try:
            tables = parts.close()
            files = [(e["path"], e["sha256"]) for info in tables.values() for e in info["files"]]
            self.version = staging.publish({**self._meta, "tables": tables}, files)
        except BaseException:
            self.abort()
            raise
        self._done = True
        return self.version

    def abort(self) -> None:
        """Throw away everything written so far (no version appears)."""
        if self._parts is not None:
            self._parts.abort()
        if self._staging is not None:
            self._staging.discard()
        self._done = True


def aggregate(root: str | Path, name: str, parent_versions: list[str], *, config: dict,
              code_revision: str, extra: dict | None = None) -> str:
    """A new version of ``name`` holding every data file of its parents exactly once.

    Files are not copied: the new version's table dirs hold relative symlinks to the version that
    owns the bytes (``origin``), so it still reads as plain parquet. A file reachable through
    several parents (e.g. two aggregates that share E_1) is listed once. Hashes come from the
    parent manifests, so no big file is re-read.

    Args:
        root: datasets root.
        name: dataset name; parents are versions of the same dataset.
        parent_versions: parent ids (anything :func:`i2sl.data.manifest.resolve` accepts).
        config: config of the aggregation step (recorded).
        code_revision: revision of the code that aggregated.
        extra: other facts to record.

    Returns:
        The new version id.
    """
    if not parent_versions:
        raise UserError(f"{Path(root) / name}: aggregate needs at least one parent version")
    dataset_dir = Path(root) / check_name(name)
    parents: dict[str, dict] = {}
    for v in parent_versions:
        path = resolve(Path(root), name, v)
        parents.setdefault(path.name, load_manifest(path))
    meta = jsonable({"code_revision": code_revision, "seed": None, "config": config,
                     "parents": list(parents), "extra": extra or {}})
    tables: dict[str, dict] = {}
    seen: set[str] = set()
    links: list[tuple[str, str]] = []  # (own relative path, origin)
    for pid, manifest in parents.items():
        for table, entry in manifest_files(manifest):
            origin = entry["origin"] or f"{pid}/{entry['path']}"
            if origin in seen:
                continue
            seen.add(origin)
            target = dataset_dir / origin
            if not target.is_file() or target.stat().st_size != entry["bytes"]:
                raise UserError(f"{target}: missing or changed data file of parent {pid}; run verify")
            info = tables.setdefault(table, {"rows": 0, "bytes": 0, "schema": manifest["tables"][table]["schema"],
                                             "files": []})
            _check_compatible(table, info["schema"], manifest["tables"][table]["schema"], pid)
            own_origin, _, file_name = origin.partition("/")
            path = f"{table}/{own_origin}_{Path(file_name).name}"
            info["files"].append({**entry, "path": path, "origin": origin})
            info["rows"] += entry["rows"]
            info["bytes"] += entry["bytes"]
            links.append((path, origin))
    staging = _Staging(dataset_dir)
    try:
        for path, origin in links:
            link = staging.path / path
            link.parent.mkdir(exist_ok=True)
            # relative, so the whole root can be moved; staging and final dir are siblings
            os.symlink(os.path.relpath(dataset_dir / origin, link.parent), link)
        files = [(e["path"], e["sha256"]) for info in tables.values() for e in info["files"]]
        return staging.publish({**meta, "tables": tables}, files)
    except BaseException:
        staging.discard()
        raise


def _check_compatible(table: str, first: dict, other: dict, pid: str) -> None:
    """UserError unless a parent's table has the same columns and F as the first parent's."""
    def key(s: dict) -> tuple:
        meta = {k: v for k, v in s["metadata"].items() if k != "i2sl.schema_version"}
        return tuple(s["columns"]), tuple(sorted(meta.items()))

    if key(first) != key(other):
        raise UserError(f"{pid}: table {table} has other columns or metadata than the first "
                        "parent; only versions with the same schema can be aggregated")


def clean_temp(root: str | Path, name: str | None = None) -> list[Path]:
    """Remove temp dirs left by writers that died (killed, power loss) on this host.

    A temp dir is removed when its writer's pid is no longer alive on this host, or when it has
    no writer info and is older than an hour. Temp dirs are never visible to readers, so this
    only reclaims space.

    Returns:
        The removed directories.
    """
    root = Path(root)
    dataset_dirs = [root / check_name(name)] if name else [p for p in root.iterdir() if p.is_dir()]
    removed = []
    for d in dataset_dirs:
        for tmp in d.glob(f"{TMP_PREFIX}*") if d.is_dir() else ():
            if writer_gone(tmp):
                shutil.rmtree(tmp, ignore_errors=True)
                removed.append(tmp)
    return removed


def writer_gone(tmp: Path) -> bool:
    """Whether the writer of a temp dir (pid and host in its ``_writer.json``) is gone."""
    try:
        info = json.loads((tmp / WRITER_INFO).read_text())
    except (OSError, ValueError):
        return time.time() - tmp.stat().st_mtime > 3600
    if info.get("host") != socket.gethostname():
        return False  # cannot tell whether a writer on another host is alive
    try:
        os.kill(int(info["pid"]), 0)
    except ProcessLookupError:
        return True
    except (PermissionError, KeyError, ValueError):
        return False
    return False
