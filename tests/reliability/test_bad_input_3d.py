"""Bad 3-D inputs (climbing pilot, staircase, evaluated paths): one line, exit 2, nothing written.

The same rule as test_bad_input.py (its own file, so the cases of parallel branches merge cleanly).
"""

from __future__ import annotations

import pytest

CASES = [
    ("climb share above 1", ["collect", "leader.climb_share=1.5"], "leader.climb_share=1.5: must be in [0, 1]"),
    ("climb share below 0", ["zigzag", "leader.climb_share=-0.1"], "leader.climb_share=-0.1: must be in [0, 1]"),
    ("negative band", ["collect", "leader.climb_band_m=-1"], "leader.climb_band_m=-1.0: must be >= 0"),
    ("zero band with climbs", ["collect", "leader.climb_band_m=0"],
     "leader.climb_band_m=0.0: must be > 0 when leader.climb_share > 0"),
    ("band reaching the ground", ["collect", "leader.climb_band_m=50"],
     "leader.climb_band_m=50.0: must be < sim.takeoff_altitude_m=45.0"),
    ("climb faster than the leader flies", ["collect", "leader.climb_rate_ms=0.8"],
     "leader.climb_rate_ms=0.8: must be in [0, 0.5]"),
    ("negative climb rate", ["zigzag", "leader.climb_rate_ms=-1"], "leader.climb_rate_ms=-1.0: must be in [0"),
    ("climbs without a rate", ["zigzag", "leader.climb_share=0.5"],
     "leader.climb_rate_ms=0.0: must be > 0 when leader.climb_share > 0"),
    ("negative step", ["zigzag", "experiment=staircase", "leader.step_m=-3"], "leader.step_m=-3.0: must be >= 0"),
    ("unknown evaluated path", ["evaluate", "evaluate.experiments=[zigzag,stairs]"],
     "evaluate.experiments='stairs': must be among ('zigzag', 'square', 'staircase')"),
]


@pytest.mark.parametrize(("argv", "needle"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_3d_input_is_one_line_exit_2_and_writes_nothing(argv, needle, cli, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    res = cli(*argv)
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert res.exit_code == 2, res.output
    assert len(lines) == 1 and lines[0].startswith("error: "), res.output
    assert "Traceback" not in res.output
    assert needle in lines[0], lines[0]
    assert not any(tmp_path.iterdir()), sorted(p.name for p in tmp_path.iterdir())
