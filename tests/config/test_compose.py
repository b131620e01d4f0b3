"""Every config group composes; bad values are refused with one line naming the key."""

import pytest

from i2sl.config.compose import CONF_DIR, GROUPS, expand_sweep, load_config
from i2sl.errors import ConfigError


def _options(group):
    return sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml"))


@pytest.mark.parametrize("group", GROUPS)
def test_every_group_option_composes(group, tmp_path):
    extra = []
    if group == "experiment":
        path = tmp_path / "p.csv"
        path.write_text("x,y,z\n1,0,0\n")
        extra = [f"leader.path={path}"]
    for option in _options(group):
        cfg, _ = load_config([f"{group}={option}", *extra])
        assert cfg is not None


def test_defaults_follow_the_paper():
    cfg, _ = load_config([])
    assert (cfg.flocking.k_sep, cfg.flocking.k_coh, cfg.flocking.k_mig, cfg.flocking.vmax_ms) == (7, 1, 1, 2)
    assert cfg.swarm.followers == 6 and cfg.sim.takeoff_altitude_m == 45
    assert cfg.sim.physics_hz == 200 and cfg.sim.control_hz == 10
    assert cfg.leader.pilot == "zigzag" and cfg.leader.speed_ms == 1.0 and cfg.leader.head_start_s == 5
    paper, _ = load_config(["experiment=collect", "leader=collect"])  # the paper's collection pilot
    assert paper.leader.pilot == "random" and paper.leader.speed_ms == 0.7 and paper.leader.duration_s == 80
    assert paper.leader.turn_every_s == 0
    coll, _ = load_config(["experiment=collect"])  # i2sl's default adds turns and speeds
    assert coll.leader.pilot == "random" and coll.leader.turn_every_s > 0 and coll.leader.duration_s == 80


def test_numeric_iteration_choice_maps_to_group():
    cfg, _ = load_config(["iteration=2", "beta.decay=0.5"])
    assert cfg.iteration.index == 2 and cfg.beta.decay == 0.5


@pytest.mark.parametrize(("override", "needle"), [
    ("nope=1", "nope: unknown config key"),
    ("sim.vehicle.nope=1", "sim.vehicle.nope: unknown config key"),
    ("seed=abc", "seed"),
    ("flocking.k_sep=-1", "flocking.k_sep"),
    ("sim.physics_hz=205", "sim.physics_hz"),
    ("sim.control_hz=0", "sim.control_hz"),
    ("swarm.followers=1", "swarm.followers"),
    ("beta.decay=-0.1", "beta.decay"),
    ("beta.value=1.5", "beta.value"),
    ("model.history=0", "model.history"),
    ("iteration=99", "unknown iteration"),
    ("sensor=nope", "unknown sensor option"),
    ("experiment=nope", "unknown experiment option"),
    ("experiment=waypoints", "leader.path"),
])
def test_bad_values_name_the_key(override, needle):
    with pytest.raises(ConfigError) as exc:
        load_config([override])
    msg = str(exc.value)
    assert needle in msg and "\n" not in msg


def test_sweep_expansion_is_cartesian():
    runs = expand_sweep(["trainer.lr=1e-3,3e-4", "model=paper,set", "seed=1"])
    assert len(runs) == 4 and ["trainer.lr=0.001", "model=paper", "seed=1"] in runs
