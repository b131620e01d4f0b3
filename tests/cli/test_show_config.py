"""`i2sl COMMAND --cfg [overrides]` prints the composed config; `--help` lists the config groups."""

from __future__ import annotations

import shutil

import pytest
import yaml
from typer.testing import CliRunner

import i2sl.config.compose as compose
from i2sl.cli.common import config_help
from i2sl.cli.main import app
from i2sl.config.compose import CONF_DIR, config_groups

COMMANDS = ("zigzag", "collect", "aggregate", "train", "evaluate", "report")


def _invoke(*args: str):
    return CliRunner().invoke(app, list(args))


@pytest.mark.parametrize("command", COMMANDS)
def test_cfg_prints_the_composed_config_and_writes_nothing(command, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # default relative paths: runs/, datasets/, models/ would land here
    res = _invoke(command, "--cfg", "seed=7", "iteration=2", "sensor=realistic_v1", "trainer.max_epochs=3")
    assert res.exit_code == 0, res.output
    cfg = yaml.safe_load(res.stdout)
    assert cfg["seed"] == 7 and cfg["trainer"]["max_epochs"] == 3
    assert cfg["iteration"]["index"] == 2  # the numeric group choice was mapped to conf/iteration/2.yaml
    assert cfg["sensor"]["profile"] == "realistic_v1" and cfg["sensor"]["path_loss_exp"] == 2.2
    assert cfg["experiment"]["name"] == ("collect" if command == "collect" else "zigzag")
    assert list(tmp_path.iterdir()) == []  # no run record, no output dir, no runs/


@pytest.mark.parametrize(("override", "needle"), [("nope=1", "nope: unknown config key"),
                                                  ("swarm.followers=1", "swarm.followers"),
                                                  ("sensor=nope", "unknown sensor option")])
def test_cfg_with_a_bad_key_or_value_is_one_line_and_exit_2(override, needle, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    res = _invoke("train", "--cfg", override)
    lines = res.output.strip().splitlines()
    assert res.exit_code == 2 and len(lines) == 1 and needle in lines[0], res.output
    assert res.stdout == "" and list(tmp_path.iterdir()) == []


def test_cfg_of_a_sweep_prints_one_document_per_point(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    res = _invoke("train", "-m", "--cfg", "seed=1,2", "model=set,paper")
    assert res.exit_code == 0, res.output
    docs = list(yaml.safe_load_all(res.stdout))
    assert [(d["seed"], d["model"]["name"]) for d in docs] == [(1, "set"), (1, "paper"), (2, "set"), (2, "paper")]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", COMMANDS)
def test_help_lists_every_group_and_its_options(command) -> None:
    res = _invoke(command, "--help")
    assert res.exit_code == 0
    text = " ".join(res.output.split()).split("Config groups", 1)[1]  # the epilog
    assert "sensor=csi|ideal|miluv|miluv_anchor|paper*|realistic|realistic_v1|spec" in text  # a long group: two lines
    assert "sensor=uwb|uwb_cf|uwb_twr" in text
    for group in (d for d in CONF_DIR.iterdir() if d.is_dir() and any(d.glob("*.yaml"))):
        lines = [w for w in text.split() if w.startswith(f"{group.name}=")]
        assert lines and all(len(w) <= 72 for w in lines)
        got = [o.rstrip("*") for w in lines for o in w.split("=", 1)[1].split("|")]
        assert sorted(got) == sorted(p.stem for p in group.glob("*.yaml")), lines
    experiment = next(w for w in text.split() if w.startswith("experiment="))
    assert ("collect*" if command == "collect" else "zigzag*") in experiment.split("=", 1)[1].split("|")


def test_help_reads_conf_at_runtime(tmp_path, monkeypatch) -> None:
    conf = tmp_path / "conf"
    shutil.copytree(CONF_DIR, conf)
    (conf / "sensor" / "lossy.yaml").write_text("path_loss_exp: 3.0\n")
    monkeypatch.setattr(compose, "CONF_DIR", conf)
    assert "sensor=csi|ideal|lossy|miluv|miluv_anchor|paper*|realistic|realistic_v1" in config_help()


@pytest.mark.parametrize("defaults", [[], ["experiment=collect"]])
def test_marked_defaults_are_hydras_choices(defaults) -> None:
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from i2sl.config.schema import register

    register()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        choices = hydra_compose("config", overrides=defaults, return_hydra_config=True).hydra.runtime.choices
    assert {g: d for g, _, d in config_groups(defaults)} == {g: c for g, c in choices.items()
                                                            if not g.startswith("hydra")}
