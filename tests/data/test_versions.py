"""Versioned datasets: deterministic hashes, integrity checks, aggregation, crash safety."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest

from i2sl.data.manifest import MANIFEST, content_hash, file_sha256, write_manifest
from i2sl.data.schema import SAMPLES, SCHEMA_VERSION, flight_batch, samples_batch
from i2sl.data.versions import (
    VersionWriter,
    aggregate,
    clean_temp,
    list_versions,
    open_version,
    verify,
)
from i2sl.errors import UserError

F = 3
REPO = Path(__file__).resolve().parents[2]


def batch(episode: int, rows: int = 300, followers: int = F) -> pa.RecordBatch:
    """Deterministic samples of one episode (row keys: episode, step, agent)."""
    rng = np.random.default_rng(episode)
    return samples_batch(
        followers, iteration=0, episode=episode, step=np.arange(rows) // followers,
        t=0.1 * (np.arange(rows) // followers), agent=np.arange(rows) % followers + 1,
        leader_obs=rng.standard_normal((rows, 4)),
        neighbor_obs=rng.standard_normal((rows, followers - 1, 4)),
        label_migration=rng.standard_normal((rows, 3)), label_reynolds=rng.standard_normal((rows, 3)), label_reynolds_sum=rng.standard_normal((rows, 3)),
        label_command=rng.standard_normal((rows, 3)), action=rng.standard_normal((rows, 3)),
        executed_by=rng.integers(0, 3, rows), beta=0.5)


def write(root: Path, episodes: list[int], name: str = "d", **kw: object) -> str:
    """Commit a version with one chunk per episode (and a small flight table)."""
    with VersionWriter(root, name, config={"episodes": episodes, **kw}, seed=1, code_revision="abc",
                       rows_per_file=500) as w:
        for e in episodes:
            w.write(SAMPLES, batch(e))
            n = 4
            w.write("flight", flight_batch(iteration=1, episode=e, step=0, t=0.0, agent=np.arange(n),
                                           pos=np.zeros((n, 3)), vel=np.zeros((n, 3)),
                                           cmd=np.zeros((n, 3)), controller="oracle"))
    assert w.version is not None
    return w.version


def keys(table: pa.Table) -> list[tuple[int, int, int]]:
    df = table.select(["episode", "step", "agent"]).to_pandas()
    return sorted(map(tuple, df.to_numpy().tolist()))


def visible(root: Path, name: str = "d") -> list[str]:
    d = root / name
    return sorted(p.name for p in d.iterdir() if not p.name.startswith(".")) if d.exists() else []


def hidden_tmp(root: Path, name: str = "d") -> list[str]:
    d = root / name
    return sorted(p.name for p in d.glob(".tmp-*")) if d.exists() else []


# --- writing and hashing ---------------------------------------------------------------------


def test_same_data_same_hash_and_bytes(tmp_path: Path) -> None:
    a = write(tmp_path, [1, 2, 3], note="first")
    b = write(tmp_path, [1, 2, 3], note="other config, same rows")
    c = write(tmp_path, [1, 2, 4])
    assert a.startswith("v1-") and b.startswith("v2-") and c.startswith("v3-")
    assert a[3:] == b[3:] != c[3:]
    va, vb = open_version(tmp_path, "d", a), open_version(tmp_path, "d", b)
    assert va.manifest["content_hash"] == vb.manifest["content_hash"]
    for fa, fb in zip(va.files(SAMPLES), vb.files(SAMPLES), strict=True):
        assert fa.read_bytes() == fb.read_bytes()


def test_hash_is_reproducible_in_another_process(tmp_path: Path) -> None:
    here = write(tmp_path / "here", [5, 6])
    code = textwrap.dedent(f"""
        import sys; sys.path.insert(0, {str(Path(__file__).parent)!r})
        from pathlib import Path
        from test_versions import write
        print(write(Path({str(tmp_path / 'there')!r}), [5, 6]))
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=REPO)
    assert out.stdout.strip() == here


def test_manifest_matches_files_and_verify_is_clean(tmp_path: Path) -> None:
    v = open_version(tmp_path, "d", write(tmp_path, [1, 2, 3]))
    m = v.manifest
    assert m["schema_version"] == SCHEMA_VERSION and m["name"] == "d" and m["seed"] == 1
    assert m["config"]["episodes"] == [1, 2, 3] and m["parents"] == [] and m["code_revision"] == "abc"
    pairs = []
    for table, info in m["tables"].items():
        assert info["rows"] == sum(f["rows"] for f in info["files"])
        for f in info["files"]:
            p = v.path / f["path"]
            assert file_sha256(p) == f["sha256"] and p.stat().st_size == f["bytes"]
            assert f["origin"] is None and f["path"].startswith(f"{table}/part-")
            pairs.append((f["path"], f["sha256"]))
    assert content_hash(SCHEMA_VERSION, pairs) == m["content_hash"]
    assert v.path.name == f"v1-{m['content_hash'][:12]}"
    assert len(v.files(SAMPLES)) == 2  # 900 rows, rolled after >= 500 rows
    assert v.rows(SAMPLES) == 900 and v.read_table(SAMPLES).num_rows == 900
    assert verify(v.path) == []


def test_iter_batches_and_columns(tmp_path: Path) -> None:
    v = open_version(tmp_path, "d", write(tmp_path, [1, 2, 3]))
    batches = list(v.iter_batches(SAMPLES, columns=["episode", "action"], batch_size=128))
    assert all(b.num_rows <= 128 for b in batches) and sum(b.num_rows for b in batches) == 900
    assert batches[0].schema.names == ["episode", "action"]
    assert v.read_table(SAMPLES, columns=["t"]).num_columns == 1
    with pytest.raises(UserError, match="no column"):
        v.read_table(SAMPLES, columns=["nope"])
    with pytest.raises(UserError, match="no table 'nope'"):
        v.read_table("nope")


def test_wrong_schema_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="schema"):
        with VersionWriter(tmp_path, "d", config={}, seed=0, code_revision="x") as w:
            w.write(SAMPLES, batch(1))
            w.write(SAMPLES, batch(2, followers=4))
    with pytest.raises(ValueError, match="samples_batch"):
        with VersionWriter(tmp_path, "d", config={}, seed=0, code_revision="x") as w:
            w.write(SAMPLES, pa.RecordBatch.from_pydict({"x": [1]}))
    assert visible(tmp_path) == [] and hidden_tmp(tmp_path) == []


# --- integrity -------------------------------------------------------------------------------


@pytest.mark.parametrize("damage", ["flip", "truncate", "delete"])
def test_damaged_file_is_reported_and_refused(tmp_path: Path, damage: str) -> None:
    v = open_version(tmp_path, "d", write(tmp_path, [1, 2, 3]))
    target = v.files(SAMPLES)[1]
    data = bytearray(target.read_bytes())
    if damage == "flip":
        data[len(data) // 2] ^= 0xFF
        target.write_bytes(bytes(data))
    elif damage == "truncate":
        target.write_bytes(bytes(data[: len(data) // 2]))
    else:
        target.unlink()
    problems = verify(v.path)
    assert len(problems) == 1 and str(target) in problems[0]
    with pytest.raises(UserError, match=target.name):
        open_version(tmp_path, "d").read_table(SAMPLES)
    with pytest.raises(UserError, match=target.name):
        list(open_version(tmp_path, "d").iter_batches(SAMPLES))


def test_flipped_byte_caught_by_page_checksums_without_hashing(tmp_path: Path) -> None:
    v = open_version(tmp_path, "d", write(tmp_path, [1]), verify_files=False)
    target = v.files(SAMPLES)[0]
    data = bytearray(target.read_bytes())
    data[len(data) // 3] ^= 0x01  # inside the column chunks, far from the footer
    target.write_bytes(bytes(data))
    with pytest.raises(UserError, match=target.name):
        v.read_table(SAMPLES)


@pytest.mark.parametrize("edit", ["rows", "config", "sha256"])
def test_edited_manifest_is_reported_and_refused(tmp_path: Path, edit: str) -> None:
    v = open_version(tmp_path, "d", write(tmp_path, [1, 2]))
    path = v.path / MANIFEST
    m = json.loads(path.read_text())
    entry = m["tables"][SAMPLES]["files"][0]
    if edit == "rows":
        entry["rows"] += 1
    elif edit == "config":
        m["config"]["episodes"] = [7]
    else:
        entry["sha256"] = "0" * 64
    path.write_text(json.dumps(m))
    problems = verify(v.path)
    assert str(path) in problems[0] and "checksum" in problems[0]
    if edit != "config":  # the data file no longer matches its entry either
        assert any(entry["path"] in p for p in problems[1:])
    with pytest.raises(UserError, match=MANIFEST):
        open_version(v.path).read_table(SAMPLES)


def test_extra_file_and_missing_manifest(tmp_path: Path) -> None:
    v = open_version(tmp_path, "d", write(tmp_path, [1]))
    (v.path / SAMPLES / "stray.parquet").write_bytes(b"x")
    assert verify(v.path) == [f"{v.path / SAMPLES / 'stray.parquet'}: extra file not listed in the manifest"]
    (v.path / MANIFEST).unlink()
    assert "missing manifest" in verify(v.path)[0]
    with pytest.raises(UserError, match="missing manifest"):
        open_version(v.path)
    (v.path / MANIFEST).write_text("{not json")
    with pytest.raises(UserError, match="invalid manifest"):
        open_version(v.path)


def test_other_schema_major_is_refused(tmp_path: Path) -> None:
    v = open_version(tmp_path, "d", write(tmp_path, [1]))
    m = dict(v.manifest, schema_version="2.0")
    write_manifest(v.path, m)  # a consistent manifest, only the major differs
    with pytest.raises(UserError, match=r"schema version 2\.0"):
        open_version(tmp_path, "d")
    assert "schema version 2.0" in verify(v.path)[0]


def test_resolving_versions(tmp_path: Path) -> None:
    a, b = write(tmp_path, [1]), write(tmp_path, [2])
    assert open_version(tmp_path, "d").version == b
    assert open_version(tmp_path, "d", "latest").version == b
    assert open_version(tmp_path, "d", "v1").version == a
    assert open_version(tmp_path, "d", a[:6]).version == a
    assert open_version(tmp_path / "d").version == b  # a dataset dir
    assert open_version(tmp_path / "d" / a).version == a  # a version dir
    with pytest.raises(UserError, match="no version 'v9'"):
        open_version(tmp_path, "d", "v9")
    with pytest.raises(UserError, match="no dataset named 'e'"):
        open_version(tmp_path, "e")
    with pytest.raises(UserError, match="ambiguous"):
        open_version(tmp_path, "d", "v")


# --- aggregation -----------------------------------------------------------------------------


def test_aggregate_keeps_every_row_once_and_copies_nothing(tmp_path: Path) -> None:
    e1, e2, e3 = write(tmp_path, [1, 2]), write(tmp_path, [3]), write(tmp_path, [4, 5])
    a12 = aggregate(tmp_path, "d", [e1, e2], config={"iteration": 1}, code_revision="abc")
    a13 = aggregate(tmp_path, "d", [e1, e3], config={"iteration": 2}, code_revision="abc")
    top = aggregate(tmp_path, "d", [a12, a13], config={}, code_revision="abc")
    rows = {v: open_version(tmp_path, "d", v).read_table(SAMPLES) for v in (e1, e2, e3, a12, top)}
    assert keys(rows[a12]) == sorted(keys(rows[e1]) + keys(rows[e2]))
    assert keys(rows[top]) == sorted(keys(rows[e1]) + keys(rows[e2]) + keys(rows[e3]))
    assert len(set(keys(rows[top]))) == rows[top].num_rows == 5 * 300
    v = open_version(tmp_path, "d", top)
    assert v.manifest["parents"] == [a12, a13] and v.manifest["seed"] is None
    assert verify(v.path) == []
    for table in v.tables:
        origins = [f["origin"] for f in v.manifest["tables"][table]["files"]]
        assert len(origins) == len(set(origins))
        assert all(o.split("/")[0] in (e1, e2, e3) for o in origins)  # the owner, not a12/a13
        for p in v.files(table):
            assert p.is_symlink() and not os.path.isabs(os.readlink(p))
            assert p.resolve().parent.parent.name in (e1, e2, e3)
    listing = list_versions(tmp_path, "d").set_index("version")
    assert listing.loc[top, "bytes_own"] == 0
    assert listing.loc[top, "bytes_referenced"] == sum(listing.loc[[e1, e2, e3], "bytes_own"])
    assert listing.loc[top, "rows_samples"] == 1500
    # the hash names the set of files: same as the flat aggregate, independent of parent order
    flat = aggregate(tmp_path, "d", [e3, e2, e1], config={}, code_revision="abc")
    assert flat[-12:] == top[-12:]


def test_aggregate_survives_moving_the_root(tmp_path: Path) -> None:
    e1, e2 = write(tmp_path / "a", [1]), write(tmp_path / "a", [2])
    agg = aggregate(tmp_path / "a", "d", [e1, e2], config={}, code_revision="abc")
    (tmp_path / "a").rename(tmp_path / "b")
    assert open_version(tmp_path / "b", "d", agg).read_table(SAMPLES).num_rows == 600


def test_aggregate_refuses_bad_parents(tmp_path: Path) -> None:
    e1 = write(tmp_path, [1])
    with pytest.raises(UserError, match="no version"):
        aggregate(tmp_path, "d", [e1, "v7"], config={}, code_revision="abc")
    with pytest.raises(UserError, match="at least one"):
        aggregate(tmp_path, "d", [], config={}, code_revision="abc")
    with VersionWriter(tmp_path, "d", config={}, seed=0, code_revision="x") as w:
        w.write(SAMPLES, batch(9, followers=5))
    with pytest.raises(UserError, match="same schema"):
        aggregate(tmp_path, "d", [e1, w.version], config={}, code_revision="abc")
    next(open_version(tmp_path, "d", e1).path.glob("samples/*.parquet")).unlink()
    with pytest.raises(UserError, match="part-00000.parquet"):
        aggregate(tmp_path, "d", [e1], config={}, code_revision="abc")
    assert hidden_tmp(tmp_path) == []


def test_dangling_link_is_reported(tmp_path: Path) -> None:
    e1, e2 = write(tmp_path, [1]), write(tmp_path, [2])
    agg = aggregate(tmp_path, "d", [e1, e2], config={}, code_revision="abc")
    v = open_version(tmp_path, "d", agg)
    victim = v.files(SAMPLES)[0]
    victim.resolve().unlink()
    assert any(str(victim) in p and "dangling" in p for p in verify(v.path))
    with pytest.raises(UserError, match=victim.name):
        v.read_table(SAMPLES)


# --- crash safety ----------------------------------------------------------------------------


def test_exception_leaves_no_version_and_no_temp(tmp_path: Path) -> None:
    with pytest.raises(RuntimeError, match="boom"):
        with VersionWriter(tmp_path, "d", config={}, seed=0, code_revision="x") as w:
            w.write(SAMPLES, batch(1))
            raise RuntimeError("boom")
    assert visible(tmp_path) == [] and hidden_tmp(tmp_path) == []
    assert list_versions(tmp_path).empty


def test_sigkill_leaves_no_visible_version(tmp_path: Path) -> None:
    code = textwrap.dedent(f"""
        import os, sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from test_versions import batch
        from i2sl.data.versions import VersionWriter
        w = VersionWriter({str(tmp_path)!r}, "d", config={{}}, seed=0, code_revision="x",
                          rows_per_file=400)
        w.__enter__()
        for e in range(4):
            w.write("samples", batch(e))
        os.kill(os.getpid(), 9)
    """)
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True)
    assert proc.returncode == -9, proc.stderr
    assert visible(tmp_path) == [] and len(hidden_tmp(tmp_path)) == 1
    assert list_versions(tmp_path).empty
    with pytest.raises(UserError, match="no committed version"):
        open_version(tmp_path, "d")
    assert write(tmp_path, [1]).startswith("v1-")  # the dead writer's temp dir is ignored
    assert len(clean_temp(tmp_path, "d")) == 1 and hidden_tmp(tmp_path) == []


def test_concurrent_commits_get_distinct_numbers(tmp_path: Path) -> None:
    out: list[str] = []
    threads = [threading.Thread(target=lambda e=e: out.append(write(tmp_path, [e]))) for e in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(int(v.split("-")[0][1:]) for v in out) == [1, 2, 3, 4, 5, 6]


# --- other readers ---------------------------------------------------------------------------


def test_plain_parquet_readers(tmp_path: Path) -> None:
    e1, e2 = write(tmp_path, [1, 2]), write(tmp_path, [3])
    agg = aggregate(tmp_path, "d", [e1, e2], config={}, code_revision="abc")
    df = pd.read_parquet(tmp_path / "d" / agg / SAMPLES)
    assert len(df) == 900 and df["executed_by"].isin(["expert", "learner", "hold"]).all()
    duckdb = pytest.importorskip("duckdb")
    n = duckdb.sql(f"SELECT count(*) FROM '{tmp_path}/d/v1-*/samples/*.parquet'").fetchall()[0][0]
    assert n == 600
    n, k = duckdb.sql(f"SELECT count(*), max(len(neighbor_obs)) FROM "
                      f"'{tmp_path}/d/{agg}/samples/*.parquet'").fetchall()[0]
    assert (n, k) == (900, (F - 1) * 4)


def test_list_versions(tmp_path: Path) -> None:
    e1 = write(tmp_path, [1])
    write(tmp_path, [2], name="other")
    df = list_versions(tmp_path)
    assert list(df["name"]) == ["d", "other"] and list(df["problem"]) == ["", ""]
    assert {"created_at", "rows_samples", "rows_flight", "bytes_own", "bytes_referenced",
            "parents"} <= set(df.columns)
    assert list_versions(tmp_path, "d")["version"].tolist() == [e1]
    with pytest.raises(UserError, match="no dataset"):
        list_versions(tmp_path, "nope")
