"""Parquet part files: written with fixed settings, or adopted whole from elsewhere.

A table's data is a sequence of part files ``<dir>/<table>/part-<nnnnn>.parquet``. A
:class:`TableSink` writes them by streaming record batches (rolling to a new file at
``rows_per_file`` rows), or *adopts* a part file that something else already wrote (a collection
shard): the file is hard-linked (copied only across file systems) into place, its footer checked
against the table's schema, and its rows, bytes and sha256 recorded, so no row is re-encoded.

:class:`PartWriter` holds one sink per table of a directory; it is what a collection shard writes
with, and what a :class:`~i2sl.data.versions.VersionWriter` stages a version with.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from i2sl.data.manifest import check_table, file_sha256
from i2sl.data.schema import (
    FLIGHT,
    SAMPLES,
    channels_of,
    flight_schema,
    followers_of,
    samples_schema,
)
from i2sl.errors import UserError

# Fixed writer settings: part of what makes the bytes (and so the content hash) reproducible.
PARQUET_OPTIONS: dict[str, object] = dict(
    compression="zstd",
    # level 1, not 3: 30 % less encoding time for files within 0.3 % of the size (a 300k-row samples
    # chunk of the chain; the collection waits for its writer, issue 27)
    compression_level=1,
    version="2.6",
    data_page_version="1.0",
    # dictionary pages only for the key and name columns: on float columns they cost 1.6x the
    # write time and 13 % more bytes (measured on a 303k-row chunk)
    use_dictionary=["iteration", "episode", "step", "agent", "executed_by", "role", "controller"],
    write_statistics=True,
    write_page_checksum=True,  # lets readers catch a flipped byte in a data page
    store_schema=True,  # keeps fixed_size_list and dictionary types on read
)


def parquet_options(schema: pa.Schema) -> dict[str, object]:
    """:data:`PARQUET_OPTIONS` for a table of ``schema``: with byte-stream-split encoding of the float
    vectors (fixed-size lists of float32: the readings and labels of ``samples``).

    Splitting the bytes of each float into four streams lets zstd compress the slowly varying exponent
    and sign bytes apart from the noisy mantissas: the ``samples`` table encodes in about half the time
    (``neighbor_obs`` alone 246 ms -> 122 ms per 300k rows) into 3 % smaller files. Only the encoding
    changes: a reader gets the same table (tests/data/test_parquet_options.py).
    """
    split = [f"{f.name}.list.element" for f in schema
             if pa.types.is_fixed_size_list(f.type) and pa.types.is_floating(f.type.value_type)]
    return {**PARQUET_OPTIONS, "use_byte_stream_split": split} if split else dict(PARQUET_OPTIONS)


def schema_summary(schema: pa.Schema) -> dict:
    """What a manifest records of a table's schema (compared when aggregating)."""
    meta = {k.decode(): v.decode() for k, v in (schema.metadata or {}).items()}
    return {"columns": [f"{f.name}: {f.type}" for f in schema], "metadata": meta}


def expected_schema(table: str, schema: pa.Schema) -> pa.Schema | None:
    """The schema i2sl.data.schema declares for a known table (None for other tables)."""
    if table == SAMPLES:
        try:
            return samples_schema(followers_of(schema), channels_of(schema))
        except ValueError as e:
            raise ValueError(f"table samples: {e}; build batches with samples_batch") from None
    return flight_schema() if table == FLIGHT else None


def check_declared(table: str, schema: pa.Schema) -> None:
    """ValueError unless a known table's ``schema`` is exactly the declared one."""
    expected = expected_schema(table, schema)
    if expected is not None and not schema.equals(expected, check_metadata=True):
        raise ValueError(f"table {table}: batch schema is not the declared one\n"
                         f"got: {schema}\nexpected: {expected}")


def link_or_copy(src: Path, dst: Path) -> None:
    """Hard-link ``src`` to ``dst`` (same bytes, no copy); copy if linking is impossible."""
    try:
        os.link(src, dst)
    except OSError:  # another file system, or one without hard links
        shutil.copyfile(src, dst)


class TableSink:
    """The part files of one table under ``<root>/<table>/``.

    Args:
        root: directory that holds the table's directory (created here).
        table: table name (lower snake case).
        schema: arrow schema every part must have.
        rows_per_file: a written part is closed once it holds at least this many rows.
    """

    def __init__(self, root: Path, table: str, schema: pa.Schema, rows_per_file: int) -> None:
        self.table, self.schema, self.rows_per_file = check_table(table), schema, rows_per_file
        self.dir = Path(root) / table
        self.dir.mkdir(parents=True, exist_ok=True)
        self.files: list[dict] = []  # manifest entries: path, rows, bytes, sha256, origin
        self._writer: pq.ParquetWriter | None = None
        self._path: Path | None = None
        self._rows = 0

    def _next_path(self) -> Path:
        return self.dir / f"part-{len(self.files):05d}.parquet"

    def write(self, data: pa.RecordBatch | pa.Table) -> None:
        """Append rows (on disk before this returns, up to the open file's buffers)."""
        if not data.schema.equals(self.schema, check_metadata=True):
            raise ValueError(f"table {self.table}: batch schema differs from the table's schema\n"
                             f"got: {data.schema}\nexpected: {self.schema}")
        if data.num_rows == 0:
            return  # no empty part files
        if self._writer is None:
            self._path = self._next_path()
            self._writer = pq.ParquetWriter(self._path, self.schema, **parquet_options(self.schema))
            self._rows = 0
        if isinstance(data, pa.Table):
            self._writer.write_table(data)
        else:
            self._writer.write_batch(data)
        self._rows += data.num_rows
        if self._rows >= self.rows_per_file:
            self.close()

    def adopt(self, path: Path, *, sha256: str | None = None) -> dict:
        """Take over an already-written part file as this table's next part.

        The open part (if any) is closed first, so parts keep their order. The file is
        hard-linked, never re-encoded; its footer must carry this table's schema.

        Args:
            path: a finished parquet file (e.g. a collection shard's part).
            sha256: its expected sha256 (e.g. recorded when the shard finished); a mismatch
                is refused, so a damaged shard never enters a version.

        Returns:
            the manifest entry recorded for it (path, rows, bytes, sha256, origin).

        Raises:
            UserError: the file is unreadable, has another schema or does not match ``sha256``.
        """
        path = Path(path)
        self.close()
        try:
            meta = pq.read_metadata(path)
            schema = meta.schema.to_arrow_schema()
        except (pa.ArrowException, OSError) as e:
            raise UserError(f"{path}: unreadable part file: {str(e).splitlines()[0]}") from None
        if not schema.equals(self.schema, check_metadata=True):
            raise UserError(f"{path}: part file has another schema than table {self.table}")
        digest = file_sha256(path, fsync=True)
        if sha256 is not None and digest != sha256:
            raise UserError(f"{path}: sha256 does not match the one recorded when it was written "
                            "(damaged; remove its shard directory to collect it again)")
        dst = self._next_path()
        link_or_copy(path, dst)
        entry = {"path": f"{self.table}/{dst.name}", "rows": int(meta.num_rows),
                 "bytes": dst.stat().st_size, "sha256": digest, "origin": None}
        self.files.append(entry)
        return entry

    def close(self) -> None:
        """Finish the open part file (hash it now, while it is still in the page cache)."""
        if self._writer is None:
            return
        self._writer.close()
        self._writer = None
        assert self._path is not None
        self.files.append({
            "path": f"{self.table}/{self._path.name}",
            "rows": self._rows,
            "bytes": self._path.stat().st_size,
            "sha256": file_sha256(self._path, fsync=True),
            "origin": None,
        })

    def abort(self) -> None:
        """Close the open file without recording it (its directory is about to be removed)."""
        if self._writer is not None:
            try:
                self._writer.close()
            except Exception:  # noqa: BLE001 - the directory is removed anyway
                pass
            self._writer = None

    def info(self) -> dict | None:
        """The table's manifest entry (rows, bytes, schema, files), None if it has no file."""
        self.close()
        if not self.files:
            return None
        return {"rows": sum(f["rows"] for f in self.files), "bytes": sum(f["bytes"] for f in self.files),
                "schema": schema_summary(self.schema), "files": list(self.files)}


class PartWriter:
    """One :class:`TableSink` per table, all under one directory.

    Args:
        root: directory of the tables (``<root>/<table>/part-*.parquet``).
        rows_per_file: roll written parts at this many rows.
    """

    def __init__(self, root: Path, rows_per_file: int = 500_000) -> None:
        if rows_per_file < 1:
            raise ValueError(f"rows_per_file={rows_per_file}: must be >= 1")
        self.root = Path(root)
        self.rows_per_file = rows_per_file
        self.sinks: dict[str, TableSink] = {}

    def _sink(self, table: str, schema: pa.Schema) -> TableSink:
        sink = self.sinks.get(check_table(table))
        if sink is None:
            check_declared(table, schema)
            sink = self.sinks[table] = TableSink(self.root, table, schema, self.rows_per_file)
        return sink

    def write(self, table: str, batch: pa.RecordBatch | pa.Table) -> None:
        """Append rows to ``table``; a known table must match its declared schema."""
        self._sink(table, batch.schema).write(batch)

    def adopt(self, table: str, path: Path, *, sha256: str | None = None) -> dict:
        """Take over a finished part file of ``table`` (see :meth:`TableSink.adopt`)."""
        try:
            schema = pq.read_schema(path)
        except (pa.ArrowException, OSError) as e:
            raise UserError(f"{path}: unreadable part file: {str(e).splitlines()[0]}") from None
        try:
            sink = self._sink(table, schema)
        except ValueError as e:
            raise UserError(f"{path}: {str(e).splitlines()[0]}") from None
        return sink.adopt(path, sha256=sha256)

    def close(self) -> dict[str, dict]:
        """Close every table; their manifest entries (tables without files are left out)."""
        out = {}
        for table, sink in self.sinks.items():
            info = sink.info()
            if info is not None:
                out[table] = info
        return out

    def abort(self) -> None:
        """Close open files without recording them."""
        for sink in self.sinks.values():
            sink.abort()
