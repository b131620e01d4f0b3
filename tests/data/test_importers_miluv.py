"""`i2sl import miluv`: a synthetic MILUV experiment with known motion, every refused input, and the real excerpt.

The real excerpt is read from ``$I2SL_REAL_DIR`` (default ``<repo>/../shared/real``); where it is
absent those tests skip and say why. The files are never copied into the repository.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from i2sl.cli.main import app
from i2sl.data import schema as S
from i2sl.data.importers import IMPORTERS, RangeEncoding, companion_paths
from i2sl.data.readings_log import read_log
from i2sl.errors import UserError

ENC = RangeEncoding(profile="uwb", p0_dbm=-13.692, n=2.0, floor_m=0.1, sensitivity_dbm=-105.0)
REAL = Path(os.environ.get("I2SL_REAL_DIR", Path(__file__).resolve().parents[2] / ".." / "shared" / "real"))
REAL_C3 = REAL / "miluv" / "cirObstacles_3_random_0"


def needs_real() -> None:
    if not REAL_C3.is_dir():
        pytest.skip(f"the MILUV excerpt is absent: {REAL_C3} (set I2SL_REAL_DIR to the directory holding miluv/)")


def start(k: int) -> np.ndarray:
    return np.array([0.0, 2.0 * k, 1.0])


VEL = np.array([0.3, -0.1, 0.05])  # robot k moves at k times this constant velocity [m/s]


def position(k: int, t: float) -> np.ndarray:
    return start(k) + t * k * VEL


def write_experiment(root: Path, robots: int = 3, ranges: list[tuple[float, int, int, float]] | None = None) -> Path:
    """A MILUV-shaped experiment: robots ifo001.. on straight lines; ranges (t, from_id, to_id, range)."""
    exp = root / "exp"
    t = np.arange(0.0, 10.0, 0.01)
    for k in range(1, robots + 1):
        d = exp / f"ifo{k:03d}"
        d.mkdir(parents=True)
        p = start(k) + t[:, None] * (k * VEL)
        lines = ["timestamp,pose.position.x,pose.position.y,pose.position.z,pose.orientation.x,pose.orientation.y,"
                 "pose.orientation.z,pose.orientation.w"]
        lines += [f"{a:.6f},{x:.6f},{y:.6f},{z:.6f},0,0,0,1" for a, (x, y, z) in zip(t, p, strict=True)]
        (d / "mocap.csv").write_text("\n".join(lines) + "\n")
    rows = ranges if ranges is not None else [(1.05, 10, 20, 2.1), (1.07, 21, 30, 1.9), (1.32, 31, 11, 4.2),
                                              (2.0, 10, 3, 3.3), (1.08, 11, 20, 2.2)]
    for k in range(1, robots + 1):
        mine = [r for r in rows if r[1] // 10 == k or r[2] // 10 == k]
        text = ["timestamp,from_id,to_id,range,gt_range,fpp1,fpp2"]
        text += [f"{a},{f},{to},{r},{r - 0.05},-85,-86" for a, f, to, r in sorted(mine)]
        (exp / f"ifo{k:03d}" / "uwb_range.csv").write_text("\n".join(text) + "\n")
    return exp


def convert(exp: Path, **kw):  # noqa: ANN003, ANN201
    return IMPORTERS["miluv"](exp, **{"leader": "ifo001", "rate_hz": 10.0, "encoding": ENC, **kw})


def test_readings_land_at_the_next_step_for_both_ends(tmp_path: Path) -> None:
    im = convert(write_experiment(tmp_path))
    t = im.readings
    assert t.schema.metadata[S.META_ANGLES.encode()] == S.ANGLES_FROM_TRUTH.encode()
    f = t.column(S.FOLLOWER).to_numpy()
    src = t.column(S.SOURCE).to_numpy(zero_copy_only=False)
    ts = t.column(S.T_S).to_numpy()
    valid = t.column(S.VALID).to_numpy() == 1
    steps = len(np.unique(ts))
    assert t.num_rows == steps * 2 * 2  # dense: every follower x source x step
    got = {(round(a, 3), int(b), str(c)) for a, b, c in zip(ts[valid], f[valid], src[valid], strict=True)}
    # t0 = 0: 1.05 -> step 11 (1.1 s); tags 10/11 are the leader (ifo001), 20/21 follower 1, 30/31 follower 2
    assert got == {(1.1, 1, "leader"),  # 10 -> 20 at 1.05 and 11 -> 20 at 1.08: one reading, the later range
                   (1.1, 1, "2"), (1.1, 2, "1"),  # 21 -> 30 read at both ends
                   (1.4, 2, "leader")}  # 31 -> 11 at 1.32 (the leader's reading of it is not a follower's)
    rss = t.column(S.RSS_DBM).to_numpy()[valid & (f == 1) & (src == "leader")]
    assert 10 ** ((ENC.p0_dbm - rss[0]) / (10 * ENC.n)) == pytest.approx(2.2, rel=1e-5)  # the later range wins
    az = t.column(S.AZIMUTH_RAD).to_numpy()[valid & (f == 1) & (src == "leader")]
    rel = position(1, 1.1) - position(2, 1.1)  # from truth at the step it is read
    assert az[0] == pytest.approx(np.mod(np.arctan2(rel[1], rel[0]), 2 * np.pi), abs=1e-5)


def test_initiator_only_and_truth_track(tmp_path: Path) -> None:
    im = convert(write_experiment(tmp_path), ends="initiator")
    valid = im.readings.column(S.VALID).to_numpy() == 1
    assert valid.sum() == 2  # follower-initiated only: 21 -> 30 (at follower 1) and 31 -> 11 (at follower 2)
    tr = im.truth.to_pandas()
    assert np.allclose(tr[[S.VX, S.VY, S.VZ]].to_numpy(), (tr[S.AGENT].to_numpy()[:, None] + 1) * VEL, atol=1e-6)
    row = tr[(tr[S.STEP] == 20) & (tr[S.AGENT] == 2)].iloc[0]
    assert np.allclose(row[[S.X, S.Y, S.Z]].to_numpy(float), position(3, 2.0), atol=1e-6)
    r = im.ranges.to_pandas()
    assert sorted(r[S.KIND]) == ["anchor", "inter", "inter", "inter", "inter"]
    assert r[S.TO_NODE].tolist().count("anchor3") == 1


def test_written_log_replays_and_companions_exist(tmp_path: Path) -> None:
    exp = write_experiment(tmp_path)
    out = tmp_path / "o" / "log.parquet"
    res = CliRunner().invoke(app, ["import", "miluv", str(exp), "--out", str(out), f"paths.runs={tmp_path / 'runs'}"])
    assert res.exit_code == 0, res.output
    log = read_log(out)
    assert log.followers == 2 and log.steps == 100
    for p in companion_paths(out):
        assert pq.read_schema(p).metadata[S.META_TABLE.encode()] in (b"truth", b"ranges")


BAD = {
    "unknown leader": (lambda e: None, ["--leader", "ifo009"], "--leader ifo009: unknown; "),
    "missing mocap": (lambda e: (e / "ifo002" / "mocap.csv").unlink(), [], "ifo002/mocap.csv: no such file: robot ifo002 has ranges"),
    "missing column": (lambda e: _edit(e / "ifo001" / "uwb_range.csv", "gt_range", "gt"), [], "uwb_range.csv: no column gt_range"),
    "unsorted time": (lambda e: _swap_rows(e / "ifo003" / "mocap.csv", 5), [], "ifo003/mocap.csv: row 6: timestamp"),
    "tag without mocap": (lambda e: _append(e / "ifo001" / "uwb_range.csv", "3.0,10,40,2.0,2.0,-85,-85"), [],
                          "uwb_range.csv: row 5: tag 40 is on robot ifo004, which has ranges but no mocap"),
    "missing ranges file": (lambda e: [(e / f"ifo00{k}" / "uwb_range.csv").unlink() for k in (1, 2, 3)], [],
                            "uwb_range.csv: no such file"),
}


def _edit(path: Path, old: str, new: str) -> None:
    path.write_text(path.read_text().replace(old, new, 1))


def _swap_rows(path: Path, k: int) -> None:
    lines = path.read_text().splitlines()
    lines[k], lines[k + 1] = lines[k + 1], lines[k]  # data rows k and k + 1 (the header is line 0)
    path.write_text("\n".join(lines) + "\n")


def _append(path: Path, line: str) -> None:
    path.write_text(path.read_text() + line + "\n")


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_one_line_exit_2_nothing_written(tmp_path: Path, case: str) -> None:
    damage, extra, expected = BAD[case]
    exp = write_experiment(tmp_path)
    damage(exp)
    out = tmp_path / "out"
    runs = tmp_path / "runs"
    res = CliRunner().invoke(app, ["import", "miluv", str(exp), "--out", str(out / "log.parquet"), *extra,
                                   f"paths.runs={runs}"])
    assert res.exit_code == 2, res.output
    text = " ".join(res.output.split())  # the one line, as the terminal wraps it
    assert expected in text
    assert "Traceback" not in res.output
    assert not out.exists()  # no log, no companions
    assert not any(p.is_file() for p in runs.rglob("*"))  # no run record


def test_real_excerpt_imports(tmp_path: Path) -> None:
    needs_real()
    im = convert(REAL_C3)
    assert im.summary["followers"] == ["ifo002", "ifo003"]
    r = im.ranges.to_pandas()
    inter = r[r[S.KIND] == "inter"]
    assert len(inter) > 100 and inter[S.TRUTH_RANGE_M].between(1.0, 6.0).all()
    # each range is counted once though it is in both robots' files
    assert not inter.duplicated([S.T_S, S.FROM_ID, S.TO_ID]).any()
    assert 0.02 < im.summary["received_share"] < 0.2  # the excerpt is sparse: ~2 ranges/s per robot
    with pytest.raises(UserError, match="unknown"):
        convert(REAL_C3, leader="ifo004")


def test_hold_keeps_the_last_reading_with_its_angles(tmp_path: Path) -> None:
    im = convert(write_experiment(tmp_path), hold_s=0.3)
    t = im.readings.to_pandas()
    lead = t[(t[S.FOLLOWER] == 1) & (t[S.SOURCE] == "leader") & (t[S.VALID] == 1)]
    assert np.round(lead[S.T_S].to_numpy(), 3).tolist() == [1.1, 1.2, 1.3, 1.4]  # read at 1.1, held 3 steps
    assert lead[S.RSS_DBM].nunique() == 1 and lead[S.AZIMUTH_RAD].nunique() == 1  # the reading as read then
    assert im.readings.schema.metadata[S.META_HOLD.encode()] == b"0.3"


def test_truth_and_ranges_columns_are_documented() -> None:
    assert [d.column for d in S.COLUMN_DOCS[S.TRUTH]] == S.truth_schema().names
    assert [d.column for d in S.COLUMN_DOCS[S.RANGES]] == S.ranges_schema().names


def _fake_own_states(pos: np.ndarray, vel: np.ndarray, dt: float) -> np.ndarray:
    """(T, N, 4) an estimate that names its step and robot: (step, robot, 0.5, 1 + robot)."""
    steps, n = pos.shape[:2]
    k, a = np.meshgrid(np.arange(steps), np.arange(n), indexing="ij")
    return np.stack([k, a, np.full(k.shape, 0.5), 1.0 + a], axis=-1).astype(float)


def test_messages_ride_only_with_the_ranges_and_are_flagged(tmp_path: Path) -> None:
    im = convert(write_experiment(tmp_path), own_states=_fake_own_states, own_state_meta="{}", angles=False)
    meta = im.readings.schema.metadata
    assert meta[S.META_MESSAGES.encode()] == S.MESSAGES_FROM_TRUTH.encode() and im.summary["messages"] == "from_truth"
    assert meta[S.META_ANGLES.encode()] == S.ANGLES_NONE.encode()
    t = im.readings.to_pandas()
    assert list(t.columns) == [*S.READINGS_COLUMNS, *S.READINGS_STATE_COLUMNS]
    step = np.round(t[S.T_S].to_numpy() / 0.1).astype(int)
    src = t[S.SOURCE].map(lambda s: 0 if s == S.LEADER_SOURCE else int(s)).to_numpy()
    got, lost = t[S.VALID].to_numpy() == 1, t[S.VALID].to_numpy() == 0
    assert got.sum() == 4 and (t.loc[got, [S.AZIMUTH_RAD, S.ELEVATION_RAD]].to_numpy() == 0).all()  # range only
    msg = t[list(S.READINGS_STATE_COLUMNS[:4])].to_numpy()
    assert (msg[lost] == 0).all()  # no range, no message
    assert np.array_equal(msg[got], _fake_own_states(np.zeros((step.max() + 1, 3, 3)), None, 0.1)[step[got], src[got]])
    own = t[list(S.READINGS_STATE_COLUMNS[4:])].to_numpy()  # every row, received or not: the follower's own
    assert np.array_equal(own[:, :2], np.stack([step, t[S.FOLLOWER].to_numpy()], axis=1).astype(float))


def test_real_excerpt_with_messages_replays_through_the_ekf(tmp_path: Path) -> None:
    needs_real()
    out, runs = tmp_path / "c3m.parquet", tmp_path / "runs"
    res = CliRunner().invoke(app, ["import", "miluv", str(REAL_C3), "--out", str(out), "--messages", "sensor=uwb_twr",
                                   f"paths.runs={runs}"])
    assert res.exit_code == 0, res.output
    t = pq.read_table(out)
    assert t.schema.metadata[S.META_MESSAGES.encode()] == b"from_truth"
    df = t.to_pandas()
    got = df[S.VALID] == 1
    assert (df.loc[~got, "msg_height_m"] == 0).all() and df.loc[got, "msg_height_m"].between(0.05, 2.0).all()
    assert df["own_height_m"].between(0.05, 2.0).all()  # the follower's own height, in every row
    res = CliRunner().invoke(app, ["replay", str(out), "controller=ekf", "platform=crazyflie", "sensor=uwb_twr",
                                   f"out={tmp_path / 'replay'}", f"paths.runs={runs}"])
    assert res.exit_code == 0, res.output
    summary = json.loads((tmp_path / "replay" / "summary.json").read_text())
    assert summary["messages"] == "from_truth" and summary["channels"] == 12 and summary["angles"] == "none"
