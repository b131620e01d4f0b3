"""The .rrd writer: the file is valid, complete, and holds what the layout promises."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from i2sl.record import write_flight_rrd
from i2sl.sim.metrics import STEP_METRICS

RERUN_CLI = Path(sys.executable).parent / "rerun"


def _verify(path: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(RERUN_CLI), "rrd", "verify", str(path)],
                          capture_output=True, text=True, timeout=120)


def _temporal_chunks(path: Path) -> dict[str, list]:
    """Entity path -> its non-static chunks of the recording store."""
    out: dict[str, list] = {}
    for chunk in RrdReader(path).stream():
        if not chunk.is_static:
            out.setdefault(chunk.entity_path, []).append(chunk)
    return out


def _steps(chunks: list) -> np.ndarray:
    return np.sort(np.concatenate([c.to_record_batch().column("step").to_numpy() for c in chunks]))


@pytest.fixture(scope="module")
def rrd_flight1(tmp_path_factory: pytest.TempPathFactory, flight_log) -> Path:
    return write_flight_rrd(tmp_path_factory.mktemp("rrd") / "f1.rrd", flight_log, 1)


def test_rrd_passes_rerun_verify(rrd_flight1: Path) -> None:
    assert RERUN_CLI.exists(), f"rerun CLI not next to {sys.executable}"
    res = _verify(rrd_flight1)
    assert res.returncode == 0, res.stdout + res.stderr


def test_verify_rejects_a_truncated_file(rrd_flight1: Path, tmp_path: Path) -> None:
    # guards the test above: the CLI check does catch an incomplete file
    cut = tmp_path / "cut.rrd"
    data = rrd_flight1.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    assert _verify(cut).returncode != 0


def test_entity_paths_present(rrd_flight1: Path, flight_log) -> None:
    chunks = _temporal_chunks(rrd_flight1)
    expected = {"/world/agents", "/world/commands"}
    expected |= {f"/metrics/{m}" for m in STEP_METRICS}
    for k in range(1, flight_log.agents):
        expected |= {f"/readings/f{k}/{c}" for c in ("rss_dbm", "azimuth_rad", "elevation_rad")}
    missing = expected - set(chunks)
    assert not missing, f"missing entities {sorted(missing)}; have {sorted(chunks)}"
    static = {c.entity_path for c in RrdReader(rrd_flight1).stream() if c.is_static}
    assert {"/world/trails/leader", "/world/trails/f1"} <= static


@pytest.mark.parametrize("flight", [0, 1])
def test_only_alive_steps_are_written(tmp_path: Path, flight_log, flight: int) -> None:
    path = write_flight_rrd(tmp_path / f"f{flight}.rrd", flight_log, flight)
    chunks = _temporal_chunks(path)
    alive_steps = np.flatnonzero(flight_log.alive[:, flight])
    assert sum(c.num_rows for c in chunks["/world/agents"]) == len(alive_steps)
    np.testing.assert_array_equal(_steps(chunks["/world/agents"]), alive_steps)
    np.testing.assert_array_equal(_steps(chunks["/metrics/d_min"]), alive_steps)
    for c in chunks["/world/agents"]:
        assert set(c.timeline_names) == {"step", "t"}


def test_positions_and_values_round_trip(rrd_flight1: Path, flight_log) -> None:
    chunks = _temporal_chunks(rrd_flight1)
    alive = flight_log.alive[:, 1]
    (agents,) = chunks["/world/agents"]
    batch = agents.to_record_batch()
    rows = batch.column("Points3D:positions").to_pylist()
    assert all(len(r) == flight_log.agents for r in rows)
    np.testing.assert_allclose(np.array(rows), flight_log.pos[alive, 1], atol=1e-5)
    t = batch.column("t").cast("int64").to_numpy() / 1e9  # duration [ns] -> [s]
    np.testing.assert_allclose(t, flight_log.t[alive], atol=1e-6)
    (d_min,) = chunks["/metrics/d_min"]
    got = np.array(d_min.to_record_batch().column("Scalars:scalars").to_pylist())[:, 0]
    np.testing.assert_allclose(got, flight_log.metrics["d_min"][alive, 1])
    (rss,) = chunks["/readings/f2/rss_dbm"]
    got = np.array(rss.to_record_batch().column("Scalars:scalars").to_pylist())
    # follower f2 is agent 2: its readings of agents 0, 1, 3 (not of itself)
    want = flight_log.readings[alive, 1, 1][:, [0, 1, 3], 0]
    np.testing.assert_allclose(got, want, rtol=1e-6)


def test_blueprint_and_distinct_recordings(tmp_path: Path, flight_log) -> None:
    a = write_flight_rrd(tmp_path / "a.rrd", flight_log, 0)
    b = write_flight_rrd(tmp_path / "b.rrd", flight_log, 1)
    ra, rb = RrdReader(a), RrdReader(b)
    assert len(ra.blueprints()) == 1
    (rec_a,), (rec_b,) = ra.recordings(), rb.recordings()
    assert rec_a.application_id == "i2sl"
    assert rec_a.recording_id != rec_b.recording_id


def test_flight_out_of_range(tmp_path: Path, flight_log) -> None:
    with pytest.raises(IndexError):
        write_flight_rrd(tmp_path / "x.rrd", flight_log, flight_log.flights)


def test_writing_is_columnar_so_its_cost_does_not_grow_with_the_steps(tmp_path: Path, make_flight_log,
                                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """A 2,000-step flight takes as many SDK calls as a 50-step one (speed itself: `make bench`).

    A per-step ``rr.log`` loop (seconds for 2,000 steps) would take one call per step and entity.
    """
    import rerun as rr

    calls: list[str] = []
    for name in ("log", "send_columns", "set_time"):
        orig = getattr(rr.RecordingStream, name)

        def spy(self, *a, _orig=orig, _name=name, **k):  # noqa: ANN001, ANN002, ANN003, ANN202
            calls.append(_name)
            return _orig(self, *a, **k)

        monkeypatch.setattr(rr.RecordingStream, name, spy)
    counts = {}
    for steps in (50, 2000):
        calls.clear()
        path = write_flight_rrd(tmp_path / f"t{steps}.rrd", make_flight_log(t_steps=steps, flights=1, agents=7,
                                                                           dead_tail=0), 0)
        counts[steps] = len(calls)
        assert sum(c.num_rows for c in _temporal_chunks(path)["/world/agents"]) == steps
    assert counts[2000] == counts[50] > 0, counts


def test_without_readings_keeps_what_a_reviewer_needs(tmp_path: Path, flight_log) -> None:
    full = write_flight_rrd(tmp_path / "full.rrd", flight_log, 1)
    slim = write_flight_rrd(tmp_path / "slim.rrd", flight_log, 1, readings=False)
    assert _verify(slim).returncode == 0
    paths = {c.entity_path for c in RrdReader(slim).stream()}
    assert not any(p.startswith("/readings") for p in paths), sorted(paths)
    assert {"/world/agents", "/world/commands", "/metrics/d_min", "/metrics/d_max", "/metrics/colliding_pairs",
            "/events", "/world/trails/leader"} <= paths
    assert slim.stat().st_size < 0.7 * full.stat().st_size


def test_entity_paths_are_plain(rrd_flight1: Path) -> None:
    # every entity under the documented roots, none with an escaped character (a series label
    # once leaked into a path as "/az readings/...")
    paths = {c.entity_path for c in RrdReader(rrd_flight1).stream()}
    assert {p.split("/")[1] for p in paths} <= {"world", "metrics", "readings", "events", "__properties"}, sorted(paths)
    assert not any(" " in p or "\\" in p for p in paths)


def test_events_mark_the_end_and_collisions(tmp_path: Path, make_flight_log) -> None:
    log = make_flight_log()
    log.metrics["colliding_pairs"][:, 1] = 0
    log.metrics["colliding_pairs"][20:25, 1] = 2  # one collision episode of flight 1
    path = write_flight_rrd(tmp_path / "ev.rrd", log, 1)
    (chunk,) = [c for c in RrdReader(path).stream() if c.entity_path == "/events" and not c.is_static]
    batch = chunk.to_record_batch()
    text = [t[0] for t in batch.column("TextLog:text").to_pylist()]
    steps = batch.column("step").to_numpy().tolist()
    assert text == ["collision: 2 follower pair(s)", "flight ends: collision"]
    assert steps == [20, int(np.flatnonzero(log.alive[:, 1])[-1])]
