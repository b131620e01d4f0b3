"""Property-based tests (hypothesis): configs, the learned controller's output, the simulator's input.

- any valid combination of values composes, validates and arrives unchanged;
- any invalid value raises ConfigError with one line naming its key;
- the learned controller's command is finite and within vmax for any readings (NaN, inf, huge,
  invalid flags, the sensitivity floor), whatever the network's weights;
- the simulator refuses (hovers on) and counts every non-finite setpoint and stays finite.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from i2sl.config.compose import CONF_DIR, load_config
from i2sl.errors import ConfigError

FLOOR = -105.0


def examples(n: int) -> int:
    """``n`` examples under the deterministic profile; 10x under ``make fuzz`` (tests/conftest.py)."""
    return n * settings.default.max_examples // 100


# deadline, database and the seed come from the loaded profile (tests/conftest.py): 20 fixed
# examples per test in `make test`, 200 random ones per seed in `make fuzz`.
FAST = settings(max_examples=examples(20))


def _num(x: float) -> str:
    return repr(float(x))


def _options(group: str) -> list[str]:
    return sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml") if p.stem != "waypoints")


@st.composite
def valid_overrides(draw: st.DrawFn) -> dict[str, object]:
    control = draw(st.sampled_from([5, 10, 20, 50]))
    values: dict[str, object] = {
        "seed": draw(st.integers(0, 2**31 - 1)),
        "swarm.followers": draw(st.integers(2, 12)),
        "sim.control_hz": control,
        "sim.physics_hz": control * draw(st.integers(1, 40)),
        "beta.decay": draw(st.floats(0, 5)),
        "beta.value": draw(st.floats(0, 1)),
        "flocking.k_sep": draw(st.floats(0, 50)),
        "flocking.k_coh": draw(st.floats(0, 10)),
        "flocking.vmax_ms": draw(st.floats(0.01, 20)),
        "model.history": draw(st.integers(1, 12)),
        "iteration.episodes": draw(st.integers(1, 10_000)),
    }
    groups = {g: draw(st.sampled_from(_options(g))) for g in ("sensor", "experiment", "iteration", "model")}
    return {**groups, "beta": "constant", **values}


@FAST
@given(valid_overrides())
def test_valid_values_compose_and_arrive_unchanged(values) -> None:
    cfg, _ = load_config([f"{k}={_num(v) if isinstance(v, float) else v}" for k, v in values.items()])
    for key, v in values.items():
        if "." not in key and key != "seed":
            continue  # a group choice
        obj = cfg
        for part in key.split("."):
            obj = getattr(obj, part)
        assert obj == v, key


def _ints_below(limit: int) -> st.SearchStrategy[str]:
    return st.integers(-10_000, limit - 1).map(str)


def _floats_below(limit: float, *, inclusive: bool) -> st.SearchStrategy[str]:
    return st.floats(-1e6, limit, exclude_max=not inclusive, allow_nan=False).map(_num)


INVALID = {
    "swarm.followers": _ints_below(2),
    "model.history": _ints_below(1),
    "iteration.episodes": _ints_below(1),
    "sim.control_hz": _ints_below(1),
    "sim.physics_hz": st.integers(1, 10_000).filter(lambda v: v % 10).map(str),  # control_hz = 10
    "beta.decay": _floats_below(0.0, inclusive=False),
    "beta.value": st.one_of(st.floats(1.0, 1e6, exclude_min=True), st.floats(-1e6, 0.0, exclude_max=True)).map(_num),
    "flocking.k_sep": _floats_below(0.0, inclusive=False),
    "flocking.k_mig": _floats_below(0.0, inclusive=False),
    "flocking.vmax_ms": _floats_below(0.0, inclusive=True),
    "sensor.noise_sigma_db": _floats_below(0.0, inclusive=False),
    "seed": st.one_of(st.from_regex(r"[a-z]{1,6}", fullmatch=True), _ints_below(0)),  # wrong type, < 0
}


@FAST
@given(st.sampled_from(sorted(INVALID)).flatmap(lambda k: st.tuples(st.just(k), INVALID[k])))
def test_invalid_values_raise_one_line_naming_the_key(item) -> None:
    key, value = item
    with pytest.raises(ConfigError) as exc:
        load_config(["beta=constant", f"{key}={value}"])
    msg = str(exc.value)
    assert msg.startswith(key) and "\n" not in msg, msg


def _float_keys() -> list[str]:
    from i2sl.config.compose import INFINITE_OK, _leaves
    from i2sl.config.schema import I2SLConfig

    return sorted(k for k, v in _leaves(I2SLConfig()) if isinstance(v, float) and "[" not in k
                  and k not in INFINITE_OK)


@FAST
@given(st.sampled_from(_float_keys()), st.sampled_from(["nan", "inf", "-inf"]))
def test_non_finite_numbers_are_refused_for_every_float_key(key, value) -> None:
    with pytest.raises(ConfigError) as exc:
        load_config([f"{key}={value}"])
    assert str(exc.value).startswith(f"{key}={value}:"), str(exc.value)


@FAST
@given(st.from_regex(r"[a-z][a-z_]{2,10}", fullmatch=True), st.sampled_from(["", "sim.", "flocking.", "collect."]))
def test_unknown_keys_are_named(name, prefix) -> None:
    from dataclasses import fields

    from i2sl.config.schema import I2SLConfig

    owner = I2SLConfig if not prefix else type(getattr(I2SLConfig(), prefix.rstrip(".")))
    if name in {f.name for f in fields(owner)}:
        return
    with pytest.raises(ConfigError, match=f"^{prefix}{name}: unknown config key$"):
        load_config([f"{prefix}{name}=1"])


# --- the learned controller ---------------------------------------------------------------------

F, H, E = 3, 2, 2


def _controller(kind: str, seed: int, scale: float, vmax: float):
    import torch

    from i2sl.policy.config import ModelConfig
    from i2sl.policy.controller import LearnedController
    from i2sl.policy.features import FeatureLayout
    from i2sl.policy.models import I2SLNet

    torch.manual_seed(seed)
    cfg = ModelConfig(name=kind, hidden=8, history=H, dropout=0.0)
    net = I2SLNet(cfg, FeatureLayout(encoding="raw", history=H, followers=F, floor_dbm=FLOOR))
    with torch.no_grad():
        for p in net.parameters():
            p.mul_(scale)  # from tiny to huge weights
        net.set_normalisation(torch.zeros(4), torch.full((4,), 1e-3))  # inputs blown up 1000x
    return LearnedController(net, vmax)


ANY_FLOAT = st.floats(width=32, allow_nan=True, allow_infinity=True)
# float32 constants: a float64 such as 2 * np.pi is not representable in a float32 array, and
# hypothesis >= 6.1xx refuses it (InvalidArgument) instead of rounding it.
READING = st.one_of(ANY_FLOAT, st.sampled_from([np.float32(v) for v in (FLOOR, 0.0, 1.0, -1.0, 2 * np.pi, 3e38)]))


@settings(max_examples=examples(40))
@given(kind=st.sampled_from(["set", "paper"]), seed=st.integers(0, 3), scale=st.sampled_from([1e-3, 1.0, 1e3]),
       vmax=st.floats(0.1, 5.0), readings=arrays(np.float32, (E, F, H, F + 1, 4), elements=READING),
       lost=arrays(np.bool_, (E, F, H, F + 1)))
def test_learned_command_is_finite_and_bounded(kind, seed, scale, vmax, readings, lost) -> None:
    from i2sl.contracts.readings import ReadingWindow

    r = readings.copy()
    r[lost] = [FLOOR, 0.0, 0.0, 0.0]  # lost readings sit at the sensitivity floor
    out = _controller(kind, seed, scale, vmax).command(ReadingWindow(readings=r))
    assert out.shape == (E, F, 3) and np.isfinite(out).all()
    assert (np.linalg.norm(out, axis=-1) <= vmax * (1 + 1e-5)).all()


# --- the simulator ------------------------------------------------------------------------------


@settings(max_examples=examples(30))
@given(model=st.sampled_from(["px4", "first_order"]),
       sp=arrays(np.float64, (2, 3, 3), elements=st.floats(allow_nan=True, allow_infinity=True)))
def test_simulator_refuses_and_counts_non_finite_setpoints(model, sp) -> None:
    from i2sl.sim.config import SimConfig, SwarmConfig, VehicleConfig
    from i2sl.sim.dynamics import step
    from i2sl.sim.state import hovering, make_params

    params = make_params(SimConfig(vehicle=VehicleConfig(model=model)), SwarmConfig(followers=2), leader_speed_ms=1.0)
    pos = np.zeros((2, 3, 3))
    pos[..., 2] = 45.0
    state = hovering(pos, params)
    rng = np.random.default_rng(0)
    bad = (~np.isfinite(sp).all(axis=-1)).sum(axis=1)  # (E,) agents with a non-finite setpoint
    for k in range(3):
        state = step(params, state, sp, rng)
        assert (state.rejected == (k + 1) * bad).all()
        assert np.isfinite(state.pos).all() and np.isfinite(state.vel).all()
    speed = np.linalg.norm(state.vel, axis=-1)  # (E, N)
    assert (speed <= params.max_speed[None, :] * (1 + 1e-6) + 1e-9).all()
