"""Reading, verifying and listing dataset versions (layout in :mod:`i2sl.data.manifest`).

Readers only ever look at committed ``v<k>-<hash12>`` dirs. Every data file is checked against
its manifest entry before it is parsed (size always, sha256 unless ``verify_files=False``), and
parquet page checksums are verified while decoding, so a truncated, corrupted or swapped file is
refused with a :class:`UserError` naming it instead of yielding wrong rows.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterator
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from i2sl.data.manifest import (
    LOCK,
    MANIFEST,
    TMP_PREFIX,
    check_name,
    file_sha256,
    load_manifest,
    manifest_problems,
    resolve,
    version_dirs,
    version_physics,
)
from i2sl.errors import UserError

_PARSE_ERRORS = (pa.ArrowException, OSError, ValueError)


def _one_line(e: BaseException) -> str:
    text = str(e).strip().splitlines()
    return text[0] if text else type(e).__name__


class DatasetVersion:
    """A committed, read-only dataset version.

    Attributes:
        path: the version directory ``<root>/<name>/v<k>-<hash12>``.
        manifest: its parsed ``_manifest.json`` (checked on open).
        verify_files: hash every data file before parsing it.
    """

    def __init__(self, path: Path, manifest: dict, *, verify_files: bool = True) -> None:
        self.path = path
        self.manifest = manifest
        self.verify_files = verify_files

    def __repr__(self) -> str:
        return f"DatasetVersion({str(self.path)!r})"

    @property
    def name(self) -> str:
        """Dataset name."""
        return self.manifest["name"]

    @property
    def version(self) -> str:
        """Version id ``v<k>-<hash12>``."""
        return self.manifest["version"]

    @property
    def tables(self) -> tuple[str, ...]:
        """Names of the tables this version holds."""
        return tuple(self.manifest["tables"])

    def _info(self, table: str) -> dict:
        try:
            return self.manifest["tables"][table]
        except KeyError:
            have = ", ".join(self.tables) or "none"
            raise UserError(f"{self.path / MANIFEST}: no table {table!r} (has: {have})") from None

    def rows(self, table: str) -> int:
        """Number of rows of ``table`` (from the manifest)."""
        return int(self._info(table)["rows"])

    def columns(self, table: str) -> list[str]:
        """Column names of ``table`` (from the manifest)."""
        return [c.split(":", 1)[0] for c in self._info(table)["schema"]["columns"]]

    def files(self, table: str) -> list[Path]:
        """Paths of the parquet files of ``table`` in read order (symlinks for shared files)."""
        return [self.path / e["path"] for e in self._info(table)["files"]]

    def schema(self, table: str) -> pa.Schema:
        """The arrow schema of ``table`` (read from its first file's footer)."""
        path = self.path / self._info(table)["files"][0]["path"]
        try:
            return pq.read_schema(path)
        except FileNotFoundError:
            raise UserError(f"{path}: data file is missing (listed in {self.path / MANIFEST})") from None
        except _PARSE_ERRORS as e:
            raise UserError(f"{path}: unreadable parquet file: {_one_line(e)}") from None

    def _check_columns(self, table: str, columns: list[str] | None) -> None:
        if columns is None:
            return
        unknown = [c for c in columns if c not in self.columns(table)]
        if unknown:
            raise UserError(f"{self.path / MANIFEST}: table {table} has no column(s) {unknown}")

    def _load(self, entry: dict) -> pa.Buffer:
        """The bytes of one data file after checking them against the manifest entry."""
        path = self.path / entry["path"]
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            raise UserError(f"{path}: data file is missing (listed in {self.path / MANIFEST})") from None
        except OSError as e:
            raise UserError(f"{path}: cannot read data file: {_one_line(e)}") from None
        if len(data) != entry["bytes"]:
            raise UserError(f"{path}: {len(data)} bytes, the manifest says {entry['bytes']} "
                            "(truncated or overwritten)")
        if self.verify_files and hashlib.sha256(data).hexdigest() != entry["sha256"]:
            raise UserError(f"{path}: sha256 does not match the manifest (corrupted file)")
        return pa.py_buffer(data)

    def _parse(self, entry: dict, parse: Callable[[pa.BufferReader], pa.Table]) -> pa.Table:
        path = self.path / entry["path"]
        try:
            return parse(pa.BufferReader(self._load(entry)))
        except UserError:
            raise
        except _PARSE_ERRORS as e:
            raise UserError(f"{path}: unreadable parquet file: {_one_line(e)}") from None

    def read_table(self, table: str, columns: list[str] | None = None) -> pa.Table:
        """All rows of ``table`` (optionally only ``columns``) as one arrow table.

        Raises:
            UserError: a file is missing, truncated, corrupted or has another row count.
        """
        self._check_columns(table, columns)
        parts = []
        for entry in self._info(table)["files"]:
            part = self._parse(entry, lambda src: pq.read_table(
                src, columns=columns, page_checksum_verification=True))
            if part.num_rows != entry["rows"]:
                raise UserError(f"{self.path / entry['path']}: {part.num_rows} rows, the manifest "
                                f"says {entry['rows']}")
            parts.append(part)
        return pa.concat_tables(parts)

    def iter_batches(self, table: str, columns: list[str] | None = None,
                     batch_size: int = 65_536) -> Iterator[pa.RecordBatch]:
        """Stream ``table`` in record batches of at most ``batch_size`` rows, file by file.

        Only one batch (plus the parquet reader's buffers) is in memory at a time; each file is
        hashed in a streaming pass before it is decoded.
        """
        self._check_columns(table, columns)
        for entry in self._info(table)["files"]:
            path = self.path / entry["path"]
            self._check_stream(entry)
            rows = 0
            try:
                reader = pq.ParquetFile(path, page_checksum_verification=True)
                for batch in reader.iter_batches(batch_size=batch_size, columns=columns):
                    rows += batch.num_rows
                    yield batch
            except _PARSE_ERRORS as e:
                raise UserError(f"{path}: unreadable parquet file: {_one_line(e)}") from None
            if rows != entry["rows"]:
                raise UserError(f"{path}: {rows} rows, the manifest says {entry['rows']}")

    def _check_stream(self, entry: dict) -> None:
        path = self.path / entry["path"]
        try:
            size = path.stat().st_size
            sha = file_sha256(path) if self.verify_files else entry["sha256"]
        except FileNotFoundError:
            raise UserError(f"{path}: data file is missing (listed in {self.path / MANIFEST})") from None
        except OSError as e:
            raise UserError(f"{path}: cannot read data file: {_one_line(e)}") from None
        if size != entry["bytes"]:
            raise UserError(f"{path}: {size} bytes, the manifest says {entry['bytes']} "
                            "(truncated or overwritten)")
        if sha != entry["sha256"]:
            raise UserError(f"{path}: sha256 does not match the manifest (corrupted file)")


def open_version(root_or_path: str | Path, name: str | None = None, version: str | None = None,
                 *, verify_files: bool = True) -> DatasetVersion:
    """Open a committed version (its manifest is checked now, data files when read).

    Args:
        root_or_path: datasets root (with ``name``), a dataset dir ``<root>/<name>`` or a
            version dir ``<root>/<name>/v<k>-<hash12>``.
        name: dataset name under ``root_or_path``.
        version: None/"latest", a full id, ``v<k>`` or a unique id prefix.
        verify_files: hash each data file before parsing it (off: size + page checksums only).

    Raises:
        UserError: no such version, missing or invalid manifest, another schema major version.
    """
    base = Path(root_or_path)
    if name is not None:
        path = resolve(base, name, version)
    elif (base / MANIFEST).exists() or not _is_dataset_dir(base):
        path = base  # a version dir (or something that is not one: load_manifest says so)
    else:
        path = resolve(base.parent, base.name, version)
    return DatasetVersion(path, load_manifest(path), verify_files=verify_files)


def _is_dataset_dir(path: Path) -> bool:
    """Whether ``path`` looks like ``<root>/<name>`` (has versions, temp dirs or a lock)."""
    return bool(version_dirs(path)) or (path / LOCK).exists() or any(path.glob(f"{TMP_PREFIX}*"))


def verify(path: str | Path) -> list[str]:
    """Everything wrong with a version dir; empty means intact.

    Recomputes every file's sha256 and the content hash, and checks the manifest checksum, sizes,
    row counts and parquet footers; reports missing, extra, truncated and corrupted files.
    """
    path = Path(path)
    manifest, problems = manifest_problems(path)
    if manifest is None:
        return problems
    listed = {"_manifest.json"}
    for table, info in manifest["tables"].items():
        rows = 0
        for entry in info["files"]:
            listed.add(entry["path"])
            rows += entry["rows"]
            problem = _file_problem(path / entry["path"], entry)
            if problem:
                problems.append(f"{path / entry['path']}: {problem}")
        if rows != info["rows"]:
            problems.append(f"{path / MANIFEST}: table {table} rows {info['rows']} != sum of files {rows}")
    for f in sorted(path.rglob("*")):
        rel = f.relative_to(path).as_posix()
        if (f.is_file() or f.is_symlink()) and rel not in listed:
            problems.append(f"{f}: extra file not listed in the manifest")
    return problems


def _file_problem(p: Path, entry: dict) -> str:
    """One line of what is wrong with a data file ('' if nothing)."""
    if not p.exists():
        return "missing" + (" (dangling symlink)" if p.is_symlink() else "")
    issues = []
    size = p.stat().st_size
    if size != entry["bytes"]:
        issues.append(f"{size} bytes, the manifest says {entry['bytes']} (truncated?)")
    if file_sha256(p) != entry["sha256"]:
        issues.append("sha256 mismatch (corrupted)")
    try:
        rows = pq.read_metadata(p).num_rows
        if rows != entry["rows"]:
            issues.append(f"{rows} rows, the manifest says {entry['rows']}")
    except _PARSE_ERRORS as e:
        issues.append(f"unreadable parquet: {_one_line(e)}")
    return "; ".join(issues)


def list_versions(root: str | Path, name: str | None = None) -> pd.DataFrame:
    """One row per committed version under ``root`` (of dataset ``name`` or of all datasets).

    Columns: name, version, k, created_at, rows_<table> for every table, bytes_own (files stored
    in the version), bytes_referenced (symlinked files of other versions), parents (comma
    separated), physics (the sim options or engines its rows were flown in), content_hash, seed, code_revision, problem ('' if the manifest is fine; data files
    are not hashed here, use :func:`verify`).
    """
    root = Path(root)
    if not root.is_dir():
        raise UserError(f"{root}: datasets root does not exist")
    if name is not None:
        if not (root / check_name(name)).is_dir():
            raise UserError(f"{root / name}: no dataset named {name!r} under {root}")
        dataset_dirs = [root / name]
    else:
        dataset_dirs = sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith("."))
    rows = []
    for d in dataset_dirs:
        for k, vid, path in version_dirs(d):
            manifest, problems = manifest_problems(path)
            row: dict = {"name": d.name, "version": vid, "k": k, "problem": problems[0] if problems else ""}
            if manifest is not None:
                files = [e for info in manifest["tables"].values() for e in info["files"]]
                row.update(
                    created_at=manifest["created_at"],
                    **{f"rows_{t}": int(info["rows"]) for t, info in manifest["tables"].items()},
                    bytes_own=sum(e["bytes"] for e in files if e["origin"] is None),
                    bytes_referenced=sum(e["bytes"] for e in files if e["origin"] is not None),
                    parents=",".join(manifest["parents"]),
                    content_hash=manifest["content_hash"], seed=manifest["seed"],
                    code_revision=manifest["code_revision"],
                    physics=",".join(e["sim"] or e["engine"] for e in version_physics(manifest)))
            rows.append(row)
    base = ["name", "version", "k", "created_at"]
    tail = ["bytes_own", "bytes_referenced", "parents", "physics", "content_hash", "seed", "code_revision",
            "problem"]
    table_cols = sorted({c for r in rows for c in r if c.startswith("rows_")})
    df = pd.DataFrame(rows, columns=base + table_cols + tail)
    for c in table_cols + ["bytes_own", "bytes_referenced"]:
        df[c] = df[c].fillna(0).astype("int64")
    df["seed"] = df["seed"].astype("Int64")  # aggregates have no seed
    return df
