"""`i2sl specmap` and the spec radio refuse bad input: one line, exit 2, nothing written."""

import pytest

CASES = [
    ("range sigma < 0 (radio)", ["zigzag", "sensor=spec", "sensor.spec.range_sigma_pct=-5"],
     "sensor.spec.range_sigma_pct=-5.0: must be >= 0"),
    ("AoA sigma < 0 (radio)", ["zigzag", "sensor=spec", "sensor.spec.az_sigma_deg=-1"],
     "sensor.spec.az_sigma_deg=-1.0: must be >= 0"),
    ("unknown range model", ["zigzag", "sensor=spec", "sensor.spec.range_model=cauchy"],
     "sensor.spec.range_model='cauchy': must be one of"),
    ("range sigma < 0 (grid)", ["specmap", "specmap.range_sigmas=[5,-1]"], "specmap.range_sigmas=-1.0: must be >= 0"),
    ("AoA sigma < 0 (grid)", ["specmap", "specmap.aoa_sigmas_deg=[-2]"], "specmap.aoa_sigmas_deg=-2.0: must be >= 0"),
    ("empty grid", ["specmap", "specmap.aoa_sigmas_deg=[]"], "specmap.aoa_sigmas_deg=[]: must list >= 1"),
    ("oracle mapped", ["specmap", "specmap.controllers=[oracle]"], "specmap.controllers='oracle': must be among"),
    ("no flights", ["specmap", "specmap.flights=0"], "specmap.flights=0: must be >= 1"),
    ("missing model", ["specmap", "iteration=2"], "no model for iteration 2"),
]


@pytest.mark.parametrize(("argv", "needle"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_specmap_input(argv, needle, cli, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    res = cli(*argv)
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert res.exit_code == 2, res.output
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], res.output
    assert list(tmp_path.iterdir()) == []
