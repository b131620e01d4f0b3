"""The staged-version transaction of the data layer, without any simulator: shards, resume, reuse."""

from __future__ import annotations

import numpy as np
import pytest

from i2sl.data.manifest import load_manifest, version_dirs
from i2sl.data.reading import verify
from i2sl.data.schema import SAMPLES, samples_batch
from i2sl.data.staging import Staging, discard_staging, material_key, stage_version
from i2sl.errors import UserError

MATERIAL = {"what": "test rows", "seed": 0}
KEY = material_key(MATERIAL)


def _batch(shard: int, rows: int = 30, followers: int = 3):
    rng = np.random.default_rng(shard)
    return samples_batch(followers, iteration=1, episode=shard, step=np.arange(rows) // followers,
                         t=0.1 * (np.arange(rows) // followers), agent=np.arange(rows) % followers + 1,
                         leader_obs=rng.standard_normal((rows, 4)),
                         neighbor_obs=rng.standard_normal((rows, followers - 1, 4)),
                         label_migration=rng.standard_normal((rows, 3)),
                         label_reynolds=rng.standard_normal((rows, 3)), label_reynolds_sum=rng.standard_normal((rows, 3)),
                         label_command=rng.standard_normal((rows, 3)), action=rng.standard_normal((rows, 3)),
                         executed_by=0, beta=1.0)


def _write(staging: Staging, shard: int) -> dict:
    with staging.write_shard(shard) as out:
        out.write(SAMPLES, _batch(shard))
        out.record(episodes=[shard, shard + 1])
    assert out.done is not None
    return out.done


def _collect(root, order, *, resume: bool = False, shards: int = 3) -> str:
    with stage_version(root, "d", KEY, shards=shards, material=MATERIAL, resume=resume) as st:
        if st.version is None:
            for s in order:
                if s in st.missing:
                    st.done[s] = _write(st.staging, s)
            st.commit(config={}, seed=0, code_revision="x", extra={"kind": "test"})
    discard_staging(st.path)
    return load_manifest(st.version_path)["content_hash"]


def test_material_key_is_canonical() -> None:
    assert material_key({"a": 1, "b": [2]}) == material_key({"b": [2], "a": 1}) != material_key({"a": 2, "b": [2]})
    assert len(KEY) == 16


def test_shard_order_does_not_change_the_hash(tmp_path) -> None:
    forward = _collect(tmp_path / "f", [0, 1, 2])
    backward = _collect(tmp_path / "b", [2, 1, 0])
    assert forward == backward
    (_, _, path), = version_dirs(tmp_path / "f" / "d")
    assert verify(path) == [] and load_manifest(path)["extra"] == {"kind": "test", "staging_key": KEY}
    assert not list((tmp_path / "f" / "d").glob(".staging-*"))


def test_a_failing_shard_leaves_nothing_and_resume_finishes(tmp_path) -> None:
    with pytest.raises(RuntimeError, match="boom"):
        with stage_version(tmp_path, "d", KEY, shards=3, material=MATERIAL) as st:
            st.done[0] = _write(st.staging, 0)
            with st.staging.write_shard(1) as out:
                out.write(SAMPLES, _batch(1))
                raise RuntimeError("boom")
    staging = Staging.of(tmp_path, "d", KEY, 3)
    assert sorted(staging.finished()) == [0] and not list(staging.path.glob(".tmp-*"))
    assert version_dirs(tmp_path / "d") == []
    with pytest.raises(UserError, match="1 of 3 shard\\(s\\) .* add --resume"):
        _collect(tmp_path, [0, 1, 2])
    assert _collect(tmp_path, [0, 1, 2], resume=True) == _collect(tmp_path / "fresh", [0, 1, 2])


def test_commit_needs_every_shard_and_a_user_error_removes_a_new_staging_area(tmp_path) -> None:
    root = tmp_path / "new"
    with pytest.raises(UserError, match=r"shard\(s\) \[0, 1, 2\] of 3 are not finished"):
        with stage_version(root, "d", KEY, shards=3, material=MATERIAL) as st:
            st.commit(config={}, seed=0, code_revision="x", extra={})
    assert not root.exists()  # nothing was finished: no staging area, no empty dirs


def test_killed_after_commit_reuses_the_version(tmp_path) -> None:
    with stage_version(tmp_path, "d", KEY, shards=2, material=MATERIAL) as st:
        for s in st.missing:
            st.done[s] = _write(st.staging, s)
        version = st.commit(config={}, seed=0, code_revision="x", extra={})
    assert st.path.is_dir()  # (killed here, before discard_staging)
    with stage_version(tmp_path, "d", KEY, shards=2, material=MATERIAL, resume=True) as again:
        assert again.version == version and again.resumed == 2 and sorted(again.done) == [0, 1]
    assert not again.path.exists() and len(version_dirs(tmp_path / "d")) == 1


def test_a_held_lock_refuses_a_second_transaction(tmp_path) -> None:
    with stage_version(tmp_path, "d", KEY, shards=2, material=MATERIAL):
        with pytest.raises(UserError, match="is running"):
            with stage_version(tmp_path, "d", KEY, shards=2, material=MATERIAL, resume=True):
                pass


def test_bad_shard_index_and_dataset_name(tmp_path) -> None:
    staging = Staging.of(tmp_path, "d", KEY, 2).open(MATERIAL)
    with pytest.raises(ValueError, match="shard=2"):
        with staging.write_shard(2):
            pass
    with pytest.raises(UserError, match="dataset name"):
        Staging.of(tmp_path, "a/b", KEY, 2)
