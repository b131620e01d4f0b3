"""Smoke tests for the peer-simulator measurements (tiny sizes, no timing assertions)."""

import math

import pytest

from i2sl.bench import peers

VMAS_KEYS = {
    "peer",
    "version",
    "envs",
    "agents",
    "env_steps_per_s",
    "agent_steps_per_s",
    "dt_s",
    "realtime_factor",
}
ROTORPY_KEYS = {
    "peer",
    "version",
    "vehicles",
    "vehicle_steps_per_s",
    "dt_s",
    "realtime_factor_per_7quad_world",
}


def _positive_finite(x) -> bool:
    return isinstance(x, float) and math.isfinite(x) and x > 0


def test_available_reports_both_peers():
    avail = peers.available()
    assert set(avail) == {"vmas", "rotorpy"}
    assert all(isinstance(v, bool) for v in avail.values())


def test_missing_peer_raises_clear_error(monkeypatch):
    monkeypatch.setattr(peers, "_importable", lambda module: False)
    assert peers.available() == {"vmas": False, "rotorpy": False}
    with pytest.raises(RuntimeError, match=r"vmas is not installed: pip install -e '\.\[bench\]'"):
        peers.measure_vmas(envs=2, steps=1, warmup=0)
    with pytest.raises(RuntimeError, match="rotorpy is not installed"):
        peers.measure_rotorpy(vehicles=2, steps=1, warmup=0)


def test_measure_vmas_tiny():
    torch = pytest.importorskip("torch")
    pytest.importorskip("vmas")
    threads_before = torch.get_num_threads()
    result = peers.measure_vmas(envs=4, agents=3, steps=5, warmup=1)
    assert torch.get_num_threads() == threads_before  # the caller's setting is restored
    assert result["torch_threads"] == 1
    assert VMAS_KEYS <= set(result)
    assert result["peer"] == "vmas"
    assert (result["envs"], result["agents"]) == (4, 3)
    assert result["dt_s"] == pytest.approx(0.1)
    for key in ("env_steps_per_s", "agent_steps_per_s", "realtime_factor"):
        assert _positive_finite(result[key]), (key, result[key])
    assert result["agent_steps_per_s"] == pytest.approx(3 * result["env_steps_per_s"])
    assert result["realtime_factor"] == pytest.approx(result["env_steps_per_s"] * result["dt_s"])


def test_measure_rotorpy_tiny():
    pytest.importorskip("torch")
    pytest.importorskip("rotorpy")
    pytest.importorskip("torchdiffeq")
    pytest.importorskip("roma")
    result = peers.measure_rotorpy(vehicles=8, steps=5, warmup=1)
    assert ROTORPY_KEYS <= set(result)
    assert result["peer"] == "rotorpy"
    assert result["vehicles"] == 8
    assert result["dt_s"] == pytest.approx(0.01)
    for key in ("vehicle_steps_per_s", "realtime_factor_per_7quad_world"):
        assert _positive_finite(result[key]), (key, result[key])
    assert result["realtime_factor_per_7quad_world"] == pytest.approx(
        result["vehicle_steps_per_s"] * 0.01 / 7
    )


def test_sizes_are_validated():
    with pytest.raises(ValueError):
        peers.measure_vmas(envs=0)
    with pytest.raises(ValueError):
        peers.measure_rotorpy(steps=0)
