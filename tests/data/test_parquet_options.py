"""The parquet writer settings change how tables are encoded, never what a reader gets back."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from i2sl.data.parts import PARQUET_OPTIONS, PartWriter, parquet_options
from i2sl.data.schema import (
    FLIGHT,
    SAMPLES,
    flight_batch,
    flight_schema,
    samples_batch,
    samples_schema,
)

F = 4


def _samples(rows: int = 2000) -> pa.RecordBatch:
    """Readings with lost (NaN, floor) and infinite values, labels at random: every float bit pattern kind."""
    rng = np.random.default_rng(3)
    nb = rng.standard_normal((rows, F - 1, 4)).astype(np.float32)
    nb[::7, 0, :] = np.nan
    nb[::11, 1, 0] = -np.inf
    nb[::13, 2, 0] = -100.0
    return samples_batch(
        F, iteration=1, episode=rng.integers(0, 9, rows), step=np.arange(rows) // F,
        t=0.1 * (np.arange(rows) // F), agent=np.arange(rows) % F + 1,
        leader_obs=rng.standard_normal((rows, 4)), neighbor_obs=nb,
        label_migration=rng.standard_normal((rows, 3)), label_reynolds=rng.standard_normal((rows, 3)),
        label_reynolds_sum=rng.standard_normal((rows, 3)), label_command=rng.standard_normal((rows, 3)),
        action=rng.standard_normal((rows, 3)), executed_by=rng.integers(0, 3, rows), beta=0.5)


def _flight(rows: int = 700) -> pa.RecordBatch:
    rng = np.random.default_rng(4)
    return flight_batch(iteration=1, episode=0, step=np.arange(rows) // 7, t=0.1 * (np.arange(rows) // 7),
                        agent=np.arange(rows) % 7, pos=rng.standard_normal((rows, 3)),
                        vel=rng.standard_normal((rows, 3)), cmd=rng.standard_normal((rows, 3)), controller="oracle")


def _same(a: pa.Table, b: pa.Table) -> bool:
    """Equal schema and equal bits in every column (NaN included, which Table.equals calls unequal)."""
    if not a.schema.equals(b.schema, check_metadata=True) or a.num_rows != b.num_rows:
        return False
    for x, y in zip(a.columns, b.columns, strict=True):
        x, y = x.combine_chunks(), y.combine_chunks()
        if pa.types.is_fixed_size_list(x.type):
            x, y = x.flatten(), y.flatten()
        if pa.types.is_floating(x.type):
            if not np.array_equal(x.to_numpy().view(np.uint32), y.to_numpy().view(np.uint32)):
                return False
        elif not x.equals(y):
            return False
    return True


def test_the_float_vectors_of_samples_are_byte_stream_split_and_flight_has_none() -> None:
    split = parquet_options(samples_schema(F))["use_byte_stream_split"]
    vectors = [f.name for f in samples_schema(F) if pa.types.is_fixed_size_list(f.type)]
    assert split == [f"{v}.list.element" for v in vectors] and "neighbor_obs.list.element" in split
    assert "use_byte_stream_split" not in parquet_options(flight_schema())
    assert "use_byte_stream_split" not in PARQUET_OPTIONS  # the shared settings are not changed in place


def test_written_parts_read_back_as_written_and_as_the_previous_settings_wrote_them(tmp_path: Path) -> None:
    samples, flight = _samples(), _flight()
    w = PartWriter(tmp_path / "new", rows_per_file=10_000)
    w.write(SAMPLES, samples)
    w.write(FLIGHT, flight)
    w.close()
    before = dict(PARQUET_OPTIONS, compression_level=3)  # the settings before issue 27's last wave
    for table, batch in ((SAMPLES, samples), (FLIGHT, flight)):
        new = pq.read_table(tmp_path / "new" / table / "part-00000.parquet")
        old_path = tmp_path / f"old-{table}.parquet"
        with pq.ParquetWriter(old_path, batch.schema, **before) as old_writer:
            old_writer.write_batch(batch)
        assert _same(new, pa.Table.from_batches([batch]))
        assert _same(new, pq.read_table(old_path))
    meta = pq.ParquetFile(tmp_path / "new" / SAMPLES / "part-00000.parquet").metadata.row_group(0)
    enc = {meta.column(i).path_in_schema: meta.column(i).encodings for i in range(meta.num_columns)}
    assert "BYTE_STREAM_SPLIT" in enc["neighbor_obs.list.element"]
    assert "BYTE_STREAM_SPLIT" not in enc["step"]


def test_the_bit_check_sees_a_changed_float() -> None:
    a = pa.Table.from_batches([_samples(50)])
    nb = a.column("neighbor_obs").combine_chunks()
    vals = nb.flatten().to_numpy().copy()
    vals[5] = np.nextafter(vals[5], np.float32(np.inf))
    b = a.set_column(a.schema.get_field_index("neighbor_obs"), a.schema.field("neighbor_obs"),
                     pa.FixedSizeListArray.from_arrays(pa.array(vals), nb.type.list_size))
    assert _same(a, a) and not _same(a, b)
