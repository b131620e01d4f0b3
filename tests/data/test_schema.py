"""The one schema module: declared schemas, batch builders, version checks, column docs."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from i2sl.data import schema as S
from i2sl.errors import UserError


def _samples(followers: int = 4, rows: int = 6, **over: object) -> pa.RecordBatch:
    rng = np.random.default_rng(0)
    kw: dict[str, object] = dict(
        iteration=2, episode=np.arange(rows) // followers, step=np.arange(rows), t=0.1 * np.arange(rows),
        agent=np.arange(rows) % followers + 1, leader_obs=rng.standard_normal((rows, 4)),
        neighbor_obs=rng.standard_normal((rows, followers - 1, 4)),
        label_migration=rng.standard_normal((rows, 3)), label_reynolds=rng.standard_normal((rows, 3)), label_reynolds_sum=rng.standard_normal((rows, 3)),
        label_command=rng.standard_normal((rows, 3)), action=rng.standard_normal((rows, 3)),
        executed_by=np.array(["expert", "learner", "hold"] * (rows // 3)), beta=0.5,
    )
    kw.update(over)
    return S.samples_batch(followers, **kw)


def test_samples_batch_has_declared_schema_and_metadata() -> None:
    b = _samples(followers=5)
    assert b.schema.equals(S.samples_schema(5), check_metadata=True)
    assert S.followers_of(b.schema) == 5
    assert b.schema.metadata[S.META_VERSION.encode()] == S.SCHEMA_VERSION.encode()
    assert b.schema.field(S.NEIGHBOR_OBS).type.list_size == 4 * 4
    assert b.schema.field(S.LEADER_OBS).type.list_size == 4
    assert b.column(S.EXECUTED_BY).to_pylist() == ["expert", "learner", "hold"] * 2
    assert b.column(S.BETA).to_pylist() == [0.5] * 6  # scalar broadcast


def test_samples_batch_values_round_trip_and_flat_neighbors() -> None:
    rows, f = 6, 3
    nb = np.arange(rows * (f - 1) * 4, dtype=np.float32).reshape(rows, f - 1, 4)
    a = _samples(followers=f, neighbor_obs=nb)
    b = _samples(followers=f, neighbor_obs=nb.reshape(rows, -1), executed_by=np.array([0, 1, 2] * 2))
    assert a.equals(b)
    got = a.column(S.NEIGHBOR_OBS).flatten().to_numpy().reshape(rows, f - 1, 4)
    np.testing.assert_array_equal(got, nb)


def test_samples_batch_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="executed_by"):
        _samples(executed_by="pilot")
    with pytest.raises(ValueError, match="neighbor_obs"):
        _samples(neighbor_obs=np.zeros((6, 2, 4)))
    with pytest.raises(ValueError, match="step"):
        _samples(step=np.arange(5))
    with pytest.raises(ValueError, match="followers"):
        S.samples_schema(1)


def test_flight_batch_has_declared_schema() -> None:
    n = 4
    b = S.flight_batch(iteration=1, episode=7, step=np.zeros(n), t=0.0, agent=np.arange(n), pos=np.ones((n, 3)),
                       vel=np.zeros((n, 3)), cmd=np.full((n, 3), 2.0), controller="oracle")
    assert b.schema.equals(S.flight_schema(), check_metadata=True)
    assert b.column(S.ROLE).to_pylist() == ["leader", "follower", "follower", "follower"]
    assert b.column(S.CONTROLLER).to_pylist() == ["oracle"] * n
    assert b.column(S.CMD_VZ).to_pylist() == [2.0] * n
    with pytest.raises(ValueError, match="pos"):
        S.flight_batch(iteration=1, episode=0, step=0, t=0.0, agent=0, pos=np.ones((1, 2)), vel=np.zeros((1, 3)),
                       cmd=np.zeros((1, 3)), controller="oracle")


def test_types_survive_parquet(tmp_path) -> None:
    b = _samples()
    pq.write_table(pa.Table.from_batches([b]), tmp_path / "s.parquet")
    back = pq.read_table(tmp_path / "s.parquet")
    assert back.schema.equals(b.schema, check_metadata=True)
    assert back.to_batches()[0].equals(b)


def test_column_docs_cover_every_column() -> None:
    assert [d.column for d in S.COLUMN_DOCS[S.SAMPLES]] == S.samples_schema(3).names
    assert [d.column for d in S.COLUMN_DOCS[S.FLIGHT]] == S.flight_schema().names
    assert [d.column for d in S.COLUMN_DOCS[S.READINGS]] == S.readings_schema(messages=True).names == [
        *S.READINGS_COLUMNS, *S.READINGS_STATE_COLUMNS]
    assert S.readings_schema().names == list(S.READINGS_COLUMNS)  # the state columns are optional
    assert [d.column for d in S.COLUMN_DOCS[S.SETPOINTS]] == S.setpoints_schema().names
    md = S.column_docs_markdown(S.SAMPLES)
    assert md.count("\n") == len(S.COLUMN_DOCS[S.SAMPLES]) + 1 and "`leader_obs`" in md


def test_schema_version_check() -> None:
    major = S.schema_major(S.SCHEMA_VERSION)
    S.check_schema_version(f"{major}.99", "x.json")  # another minor is fine
    with pytest.raises(UserError, match=r"x\.json: schema version 9\.0"):
        S.check_schema_version("9.0", "x.json")
    with pytest.raises(UserError, match="x.json: invalid schema version"):
        S.check_schema_version("one", "x.json")
