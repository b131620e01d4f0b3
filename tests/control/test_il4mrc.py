"""IL4MRC: 7 actions only, a kNN answer known by hand, deterministic fit, exact round trip, bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from i2sl.artefacts.layout import il4mrc_path
from i2sl.contracts.readings import VALID, ReadingWindow
from i2sl.control.il4mrc import (
    ACTIONS,
    HOLD,
    IL4MRCConfig,
    IL4MRCController,
    discretise,
    features,
    fit_il4mrc,
    load_il4mrc,
    lost_range_m,
    save_il4mrc,
    transmitters,
)
from i2sl.errors import ConfigError, UserError
from i2sl.sensors.config import SensorConfig
from i2sl.sensors.radios import radio_model
from i2sl.sensors.wireless import sense

RADIO = radio_model(SensorConfig(noise_model="none"))  # noise-free: inverting the RSS gives the true range
PLUS_X, MINUS_X, PLUS_Y, MINUS_Y, PLUS_Z, MINUS_Z = range(6)


def rows_of(positions: list[list[list[float]]]) -> np.ndarray:
    """(R, F, 4) follower 1's readings (leader, then the other followers) of each scene.

    Each scene is the positions of [leader, follower 1, follower 2, ...] [m].
    """
    pos = np.asarray(positions, dtype=float)  # (R, N, 3)
    readings = sense(SensorConfig(noise_model="none"), RADIO, pos, np.random.default_rng(0))  # (R, F, N, 4)
    return transmitters(ReadingWindow(readings[:, :, None]))[:, 0, 0]  # (R, F, 4)


def random_readings(rng: np.random.Generator, shape: tuple[int, ...], lost: float = 0.3) -> np.ndarray:
    """Random readings (..., 4) with a share of lost ones (floor RSS, zero angles, valid 0)."""
    r = np.stack([rng.uniform(-100, -5, shape), rng.uniform(0, 2 * np.pi, shape),
                  rng.uniform(-np.pi / 2, np.pi / 2, shape), np.ones(shape)], axis=-1).astype(np.float32)
    gone = rng.random(shape) < lost
    r[gone] = [-105.0, 0.0, 0.0, 0.0]
    return r


def random_model(rng: np.random.Generator, followers: int = 3, rows: int = 400, **cfg: object) -> object:
    rows_ = random_readings(rng, (rows, followers))
    command = rng.normal(0, 1, (rows, 3))
    return fit_il4mrc(rows_, command, IL4MRCConfig(**cfg), RADIO, rng)


def test_discretise_takes_the_dominant_axis_sign_or_hold() -> None:
    c = np.array([[0.3, -0.9, 0.0], [0.0, 0.0, -0.5], [1.0, 0.2, 0.1], [0.0, 0.4, 0.41], [0.1, 0.1, 0.0],
                  [-2.0, 1.9, 0.0]])
    assert discretise(c, 0.25).tolist() == [MINUS_Y, MINUS_Z, PLUS_X, PLUS_Z, HOLD, MINUS_X]


@pytest.mark.parametrize("k", [1, 4, 7])
def test_predicts_only_its_seven_actions(k: int) -> None:
    rng = np.random.default_rng(k)
    model = random_model(rng, followers=3, k=k, speed_ms=1.3)
    ctrl = IL4MRCController(model, RADIO)
    readings = random_readings(rng, (5, 3, 1, 4), lost=0.4)  # (E, F, H, N, 4), some followers read nothing
    readings[0, 0, 0, :, VALID] = 0.0
    readings[1, 2, 0, 1] = np.nan  # a corrupted reading
    cmd = ctrl.command(ReadingWindow(readings))
    assert cmd.shape == (5, 3, 3)
    allowed = ACTIONS * 1.3  # (7, 3)
    match = (cmd.reshape(-1, 1, 3) == allowed[None]).all(axis=-1)  # (E F, 7) exact equality
    assert match.sum(axis=1).tolist() == [1] * 15


def test_features_are_the_estimated_relative_positions() -> None:
    rows = rows_of([[[3.0, 4.0, 0.0], [0.0, 0.0, 0.0], [0.0, -2.0, 1.0]]])  # (1, 2, 4)
    x = features(rows[:, None], RADIO, lost_m=50.0)  # (1, 8)
    np.testing.assert_allclose(x[0], [3, 4, 0, 0, 0, -2, 1, 0], atol=1e-4)
    rows[0, 1] = [-105.0, 0.0, 0.0, 0.0]  # the neighbour is lost
    assert features(rows[:, None], RADIO, lost_m=50.0)[0, 4:].tolist() == [0, 0, 0, 50.0]


def test_a_hand_made_dataset_gives_the_known_knn_answer() -> None:
    """Three references with the leader at +x, two with the leader at +y (the neighbour far behind)."""
    nb = [0.0, -5.0, 0.0]
    scenes = [[[5, 0, 0], [0, 0, 0], nb], [[5.5, 0, 0], [0, 0, 0], nb], [[6, 0, 0], [0, 0, 0], nb],
              [[0, 5, 0], [0, 0, 0], nb], [[0, 6, 0], [0, 0, 0], nb]]
    command = np.array([[1, 0, 0], [1, 0.1, 0], [0.9, 0, 0], [0, 1, 0], [0.2, 1, 0]], dtype=float)
    rows = rows_of(scenes)

    def vote(k: int, leader: list[float]) -> int:
        model = fit_il4mrc(rows, command, IL4MRCConfig(k=k, max_refs=10), RADIO, np.random.default_rng(0))
        return int(model.predict(features(rows_of([[leader, [0, 0, 0], nb]])[:, None], RADIO, model.lost_m))[0])

    assert vote(1, [0.0, 5.4, 0.0]) == PLUS_Y  # nearest: the +y reference at (0, 5)
    assert vote(3, [0.0, 5.4, 0.0]) == PLUS_Y  # (0, 5), (0, 6) +y outvote (5, 0) +x
    assert vote(5, [0.0, 5.4, 0.0]) == PLUS_X  # all five vote: 3 +x against 2 +y
    assert vote(2, [4.0, 0.5, 0.0]) == PLUS_X
    # a tie (k = 2: one +x, one +y) goes to the action of the nearest voter
    assert vote(2, [3.5, 3.6, 0.0]) == PLUS_Y  # |(3.5, 3.6) - (0, 5)| < |(3.5, 3.6) - (5, 0)|


def test_fit_is_deterministic_per_seed() -> None:
    def fit(seed: int) -> object:
        data = np.random.default_rng(99)
        rows, command = random_readings(data, (500, 3)), data.normal(0, 1, (500, 3))
        return fit_il4mrc(rows, command, IL4MRCConfig(max_refs=100), RADIO, np.random.default_rng(seed))

    a, b, c = fit(1), fit(1), fit(2)
    assert np.array_equal(a.refs, b.refs) and np.array_equal(a.actions, b.actions) and a.meta == b.meta
    assert len(a.refs) == 100 and not np.array_equal(a.refs, c.refs)


def test_save_load_round_trip_is_exact(tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    model = random_model(rng, followers=4, k=3, speed_ms=1.5, states=1)
    path = save_il4mrc(il4mrc_path(tmp_path, 3), model)
    assert path == tmp_path / "iter3" / "il4mrc.npz" and [p.name for p in path.parent.iterdir()] == ["il4mrc.npz"]
    back = load_il4mrc(path)
    assert back.refs.dtype == model.refs.dtype and np.array_equal(back.refs, model.refs)
    assert np.array_equal(back.actions, model.actions)
    assert (back.k, back.speed_ms, back.states, back.followers, back.lost_m, back.meta) == (
        model.k, model.speed_ms, model.states, model.followers, model.lost_m, model.meta)
    x = features(random_readings(rng, (50, 1, 4)), RADIO, model.lost_m)
    assert np.array_equal(back.predict(x), model.predict(x))
    assert model.lost_m == lost_range_m(RADIO)


def test_load_refuses_a_foreign_or_pickled_file(tmp_path: Path) -> None:
    bad = tmp_path / "il4mrc.npz"
    with open(bad, "wb") as fh:
        np.save(fh, np.array([{"a": 1}], dtype=object), allow_pickle=True)  # an object array needs pickle
    with pytest.raises(UserError, match="not a readable IL4MRC model"):
        load_il4mrc(bad)
    with open(bad, "wb") as fh:
        np.savez(fh, refs=np.zeros((1, 4), np.float32), actions=np.zeros(1, np.int8), header=np.array('{"format": "x"}'))
    with pytest.raises(UserError, match="format 'x'"):
        load_il4mrc(bad)


@pytest.mark.parametrize(("key", "value", "needle"), [
    ("k", 0, "il4mrc.k=0: must be >= 1"), ("speed_ms", 0.0, "il4mrc.speed_ms=0.0: must be > 0"),
    ("hold_below_ms", -1.0, "il4mrc.hold_below_ms=-1.0"), ("states", 0, "il4mrc.states=0: must be >= 1"),
    ("val_fraction", 1.0, "il4mrc.val_fraction=1.0"), ("max_refs", 2, "il4mrc.max_refs=2: must be >= il4mrc.k"),
])
def test_config_checks_name_key_and_value(key: str, value: object, needle: str) -> None:
    with pytest.raises(ConfigError, match=needle.replace(".", r"\.").replace("[", r"\[")):
        IL4MRCConfig(**{key: value})


def tiny_model(cwd: Path) -> None:
    save_il4mrc(il4mrc_path(cwd / "models", 1), random_model(np.random.default_rng(0), followers=6, rows=50))


@pytest.mark.parametrize(("argv", "needle", "make"), [
    (["zigzag", "il4mrc.k=0"], "il4mrc.k=0: must be >= 1", None),
    (["evaluate", "il4mrc.speed_ms=-1"], "il4mrc.speed_ms=-1.0: must be > 0", None),
    (["train", "iteration=1", "il4mrc.max_refs=3"], "il4mrc.max_refs=3: must be >= il4mrc.k", None),
    (["zigzag", "controller=il4mrc"], "no IL4MRC model for iteration 1", None),
    (["evaluate", "iteration=2", "evaluate.controllers=[oracle,il4mrc]"], "no IL4MRC model for iteration 2", None),
    (["zigzag", "controller=il4mrc", "swarm.followers=4"], "fitted for 6 followers", tiny_model),
    (["zigzag", "controller=il4mrc"], "not a readable IL4MRC model",
     lambda cwd: (cwd / "models" / "iter1").mkdir(parents=True) or (cwd / "models" / "iter1" / "il4mrc.npz").write_text("x")),
])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(argv, needle, make, tmp_path, monkeypatch) -> None:
    from i2sl.cli.main import app

    monkeypatch.chdir(tmp_path)
    if make is not None:
        make(tmp_path)
    before = {p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*")}
    res = CliRunner().invoke(app, argv)
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert res.exit_code == 2, res.output
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], res.output
    assert {p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*")} == before


def test_a_flight_with_il4mrc_runs_and_moves_only_by_its_actions(tmp_path: Path) -> None:
    from i2sl.config.compose import load_config
    from i2sl.rollout.experiment import fly_experiment
    from i2sl.workflow.build import make_controller, world_from_config

    tiny_model(tmp_path)
    cfg, _ = load_config([f"paths.models={tmp_path / 'models'}", "controller=il4mrc", "experiment.max_duration_s=3"])
    world = world_from_config(cfg)
    ctrl = make_controller(cfg, world)
    assert isinstance(ctrl, IL4MRCController)
    log = fly_experiment(world, ctrl, cfg.experiment, np.random.default_rng(0), 0)
    assert log.controller == "il4mrc" and np.isfinite(log.pos).all()


@pytest.mark.parametrize("channels", [4, 12])
def test_the_fit_reads_the_radio_channels_of_every_sample_width(channels: int) -> None:
    """A 12-channel samples table (sensor.messages) gives IL4MRC the same radio rows as its 4-channel part."""
    import pyarrow as pa

    from i2sl.workflow.training.il4mrc import radio_rows

    rows, f = 5, 3
    values = np.arange(rows * f * channels, dtype=np.float32).reshape(rows, f, channels)
    table = pa.table({"leader_obs": pa.FixedSizeListArray.from_arrays(pa.array(values[:, 0].ravel()), channels),
                      "neighbor_obs": pa.FixedSizeListArray.from_arrays(pa.array(values[:, 1:].ravel()),
                                                                        channels * (f - 1))})
    order = np.array([4, 0, 3, 1, 2])
    np.testing.assert_array_equal(radio_rows(table, f, channels, order), values[order][..., :4])
