"""Compose a validated :class:`I2SLConfig` from ``key=value`` overrides (Hydra Compose API).

Hydra's compose does not change the working directory or create output directories; run
directories are managed by the caller. Sweeps (``-m a=1,2``) are expanded here with Hydra's own
override parser, since compose has no ``--multirun``.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import itertools
import math
import os
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from hydra import compose, initialize_config_dir
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from i2sl.config.schema import I2SLConfig, register
from i2sl.errors import ConfigError, check

CONF_DIR = Path(os.environ.get("I2SL_CONF", Path(__file__).resolve().parents[2] / "conf"))
# the only keys where inf means something ("no neighbourhood limit"); NaN is never accepted
INFINITE_OK = frozenset({"flocking.r_max_m"})
GROUPS = ("sim", "swarm", "sensor", "flocking", "leader", "experiment", "iteration", "beta", "model", "trainer",
          "faults", "generalize")


def _group_options(group: str) -> list[str]:
    return sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml"))


def _option_order(option: str) -> tuple:
    return (0, int(option), "") if option.isdigit() else (1, 0, option)  # iteration 2 before 10


def _defaults_entries(path: Path) -> list[tuple[str, str]]:
    """``(key, option)`` of the group entries in a yaml file's defaults list (none: [])."""
    if not path.is_file():
        return []
    return list(_defaults_entries_of(path, path.stat().st_mtime_ns))


@functools.lru_cache(maxsize=512)
def _defaults_entries_of(path: Path, mtime_ns: int) -> tuple[tuple[str, str], ...]:
    """:func:`_defaults_entries` of one version of a file (every command's ``--help`` epilog reads
    the same files when the CLI starts: parsed once, not once per command)."""
    del mtime_ns  # part of the cache key only: an edited file is read again
    entries = OmegaConf.to_container(OmegaConf.load(path)).get("defaults", [])  # type: ignore[union-attr]
    return tuple((str(k).strip(), str(v)) for e in entries if isinstance(e, dict) for k, v in e.items())


def config_groups(defaults: list[str] | None = None) -> list[tuple[str, list[str], str | None]]:
    """``(group, options, default option)`` of every config group, read from ``conf/`` now.

    A group is a directory of ``conf/`` holding ``*.yaml`` files; its options are their stems.
    Groups come in the order of ``conf/config.yaml``'s defaults list (others after, sorted). The
    default is the choice made there, then a command's ``defaults`` (e.g. ``experiment=collect``),
    then what the chosen options override (``override /leader: collect_turns``), unless the
    command chose that group itself.
    """
    dirs = {d.name: d for d in CONF_DIR.iterdir() if d.is_dir() and any(d.glob("*.yaml"))}
    chosen = {k: v for k, v in _defaults_entries(CONF_DIR / "config.yaml") if k in dirs}
    explicit = {g.lstrip("+~"): o for g, _, o in (d.partition("=") for d in defaults or [])}
    chosen.update(explicit)
    for _ in range(len(dirs)):  # an option may override another group's choice (one level per pass)
        before = dict(chosen)
        for group, option in before.items():
            for key, value in _defaults_entries(CONF_DIR / group / f"{option}.yaml"):
                target = key.removeprefix("override").strip().lstrip("/")
                if key.startswith("override") and target in dirs and target not in explicit:
                    chosen[target] = value
        if chosen == before:
            break
    order = [g for g in chosen if g in dirs] + sorted(set(dirs) - set(chosen))
    return [(g, sorted((p.stem for p in dirs[g].glob("*.yaml")), key=_option_order), chosen.get(g))
            for g in order]


# Spellings of a key typed on the command line -> the schema's key. ``controller`` is a plain
# string (``controller=learned``), so ``controller.target`` (issue 20's spelling) cannot be a key
# under it; it is the top-level ``controller_target``.
ALIASES = {"controller.target": "controller_target"}


def normalize_overrides(overrides: list[str]) -> list[str]:
    """Quote numeric group choices (``iteration=2`` -> ``iteration='2'``), check group names and
    map :data:`ALIASES` (``controller.target=`` -> ``controller_target=``).

    Hydra parses ``iteration=2`` as the integer 2 and refuses it as a group choice; users still
    type it, so it is mapped to the group option here.
    """
    out = []
    for ov in overrides:
        key, sep, value = ov.partition("=")
        bare = key.lstrip("+~")
        if bare in ALIASES:
            key = key[: len(key) - len(bare)] + ALIASES[bare]
            bare = ALIASES[bare]
            ov = f"{key}{sep}{value}"
        if sep and bare in GROUPS and "," not in value:
            v = value.strip().strip("'\"")
            options = _group_options(bare)
            if v not in options:
                shown = ", ".join(options)
                what = "iteration" if bare == "iteration" else f"{bare} option"
                raise ConfigError(f"{bare}={v!r}: unknown {what} (choose from: {shown})")
            ov = f"{key}='{v}'" if v.isdigit() else f"{key}={v}"
        out.append(ov)
    return out


def _one_line(exc: BaseException) -> str:
    """One line naming the offending key, from a Hydra/OmegaConf error (or its cause)."""
    inner = exc.__cause__ if isinstance(exc.__cause__, OmegaConfBaseException) else exc
    missing = re.search(r"Could not find '([\w/]+)/([^'/]+)'", str(inner))
    if missing and (CONF_DIR / missing.group(1)).is_dir():  # an unknown option of a config group
        group, option = missing.groups()
        options = sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml"))
        return f"{group}={option}: unknown option; choose one of {', '.join(options)}"
    lines = [ln.strip() for ln in str(inner).strip().splitlines() if ln.strip()]
    head = lines[0] if lines else type(inner).__name__
    key = next((ln.split(":", 1)[1].strip() for ln in lines if ln.startswith("full_key:")), None)
    if type(inner).__name__ in ("ConfigAttributeError", "ConfigKeyError") and key:
        return f"{key}: unknown config key"
    return f"{key}: {head}" if key else head


# Composed configs of the group choices alone, per conf/ state (see compose_raw).
_COMPOSED: dict[tuple, DictConfig] = {}


def _conf_state() -> tuple:
    """Every YAML file of conf/ with its mtime: a composed config is reused only while they hold."""
    return (str(CONF_DIR), *((str(p), p.stat().st_mtime_ns) for p in sorted(CONF_DIR.rglob("*.yaml"))))


def _is_group_choice(key: str, groups: set[str]) -> bool:
    """True for a defaults-list override (``sensor=uwb``, ``+faults=hover``, ``hydra/launcher=...``)."""
    return "/" in key or key in groups or key.split(".")[0] == "hydra"


def compose_raw(overrides: list[str], config_name: str = "config") -> DictConfig:
    """Compose the DictConfig (types and keys checked by the schema, ranges not yet).

    Hydra composes in two stages: the defaults list from the group choices, then every
    ``key=value`` override applied to the result (``ConfigLoaderImpl._apply_overrides_to_config``,
    in struct mode). The first stage is most of a compose's 0.4 s and depends on the group choices
    and conf/ only, so its result is kept per (group choices, conf/ files and mtimes) and the second
    stage, Hydra's own function, runs on a copy: the same config and the same errors, several times
    faster for a process that composes many configs (tests, sweeps, ``generalize``'s cells).
    """
    from hydra._internal.config_loader_impl import ConfigLoaderImpl

    register()
    try:
        normalized = normalize_overrides(overrides)
        parsed = OverridesParser.create().parse_overrides(overrides=normalized)
        groups = {d.name for d in CONF_DIR.iterdir() if d.is_dir()}
        choices = [o.input_line for o in parsed if _is_group_choice(o.key_or_group, groups)]
        values = [o for o in parsed if not _is_group_choice(o.key_or_group, groups)]
        key = (config_name, tuple(choices), _conf_state())
        base = _COMPOSED.get(key)
        if base is None:
            with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
                base = compose(config_name=config_name, overrides=choices)
            while len(_COMPOSED) >= 32:  # bounded: the oldest first
                _COMPOSED.pop(next(iter(_COMPOSED)))
            _COMPOSED[key] = base
        cfg = copy.deepcopy(base)
        ConfigLoaderImpl._apply_overrides_to_config(values, cfg)
        return cfg
    except ConfigError:
        raise
    except (HydraException, OmegaConfBaseException, ValueError) as exc:
        raise ConfigError(_one_line(exc)) from None


def to_config(cfg: DictConfig) -> I2SLConfig:
    """Instantiate the dataclasses (their ``__post_init__`` checks every range)."""
    try:
        check_finite(OmegaConf.to_container(cfg, resolve=True))
        obj = OmegaConf.to_object(cfg)
    except ConfigError:
        raise
    except OmegaConfBaseException as exc:
        cause = exc.__cause__ or exc.__context__
        if isinstance(cause, ConfigError):
            raise cause from None
        raise ConfigError(_one_line(exc)) from None
    assert isinstance(obj, I2SLConfig)
    check(obj.seed >= 0, "seed", obj.seed, "must be >= 0")  # numpy's SeedSequence needs it
    return obj


def _leaves(obj: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """``(dotted key, value)`` of every scalar in a config tree (list items as ``key[i]``)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        obj = {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _leaves(v, f"{prefix}{k}.")
    elif isinstance(obj, list | tuple):
        for i, v in enumerate(obj):
            yield from _leaves(v, f"{prefix[:-1]}[{i}].")
    else:
        yield prefix[:-1], obj


def check_finite(tree: Any) -> None:
    """Refuse NaN and inf anywhere in a config tree (nested dicts, lists or dataclasses).

    Runs before the module configs' own range checks: NaN and inf pass many of those
    comparisons (``inf > 0``) or trip a cross-field check that names another key.

    Raises:
        ConfigError: naming the first offending ``key=value``.
    """
    for key, value in _leaves(tree):
        if isinstance(value, float) and not math.isfinite(value):
            check(key in INFINITE_OK and value > 0, key, value, "must be a finite number")


def load_config(overrides: list[str], defaults: list[str] | None = None) -> tuple[I2SLConfig, DictConfig]:
    """Compose and validate.

    Args:
        overrides: the user's ``key=value`` overrides (win over ``defaults``).
        defaults: command-specific overrides applied first (e.g. ``experiment=collect``),
            dropped where the user overrides the same key.

    Returns:
        the validated config object and the resolved DictConfig (for saving).
    """
    user_keys = {o.partition("=")[0].lstrip("+~") for o in overrides}
    pre = [d for d in (defaults or []) if d.partition("=")[0] not in user_keys]
    raw = compose_raw(pre + list(overrides))
    return to_config(raw), raw


def expand_sweep(overrides: list[str]) -> list[list[str]]:
    """Cartesian product of ``key=a,b`` sweep overrides (Hydra's parser, as ``--multirun`` would)."""
    parsed = OverridesParser.create().parse_overrides(overrides=overrides)
    axes = []
    for ov in parsed:
        key = ov.get_key_element()
        if ov.is_sweep_override():
            axes.append([f"{key}={v}" for v in ov.sweep_string_iterator()])
        else:
            axes.append([f"{key}={ov.get_value_element_as_str()}"])
    return [list(c) for c in itertools.product(*axes)]


def load_saved_config(path: Path) -> I2SLConfig:
    """The validated config of a ``config.yaml`` an i2sl command saved (see :func:`to_yaml`).

    Keys added to the schema since it was saved take their defaults.

    Raises:
        ConfigError: the file is not YAML, or holds an unknown key or an invalid value.
    """
    register()
    try:
        base = OmegaConf.structured(I2SLConfig)
        for key in base:  # a frozen section (own_state: OwnStateNoise) still takes the saved values
            node = base._get_node(key)
            if isinstance(node, DictConfig):
                OmegaConf.set_readonly(node, None)
        raw = OmegaConf.merge(base, OmegaConf.load(path))
    except (OmegaConfBaseException, ValueError) as exc:  # yaml errors are ValueErrors
        raise ConfigError(f"{path}: {_one_line(exc)}") from None
    except Exception as exc:  # noqa: BLE001 - e.g. yaml.YAMLError or a file that is not text
        raise ConfigError(f"{path}: not a readable config ({type(exc).__name__})") from None
    assert isinstance(raw, DictConfig)
    return to_config(raw)


def to_yaml(cfg: DictConfig) -> str:
    """The resolved config as YAML (saved beside every output)."""
    return OmegaConf.to_yaml(cfg, resolve=True)


def override_key(override: str) -> str:
    """The key of one ``key=value`` override (``+``/``~`` prefixes dropped)."""
    return override.partition("=")[0].strip().lstrip("+~")


def sim_choice(overrides: list[str]) -> str:
    """The ``sim=`` option a composition with ``overrides`` flies (the last ``sim=``, else the default)."""
    chosen = [o.partition("=")[2].strip().strip("'\"") for o in overrides if override_key(o) == "sim"]
    return chosen[-1] if chosen else next((d for g, _, d in config_groups() if g == "sim"), None) or "default"


def transfer_sims(cfg: I2SLConfig, overrides: list[str], defaults: list[str] | None = None) -> dict[str, Any]:
    """The :class:`~i2sl.sim.config.SimConfig` of each ``evaluate.transfer`` option, by name.

    Each is composed with the run's own overrides and ``sim=<option>`` in place of its ``sim=``
    choice, so keys set elsewhere (``recipe=paper``'s leader-contact rule, a user's
    ``sim.collision_distance_m``) hold on every physics.

    Raises:
        ConfigError: an unknown option, or the evaluation's own ``sim=`` option, named as
            ``evaluate.transfer=<value>``.
    """
    options = _group_options("sim")
    own = sim_choice(list(defaults or []) + list(overrides))
    out = {}
    for name in cfg.evaluate.transfer:
        check(name in options, "evaluate.transfer", name, f"unknown sim option (choose from: {', '.join(options)})")
        check(name != own, "evaluate.transfer", name, f"is this evaluation's own sim={own}; name other physics")
        sub, _ = load_config([o for o in overrides if override_key(o) != "sim"] + [f"sim={name}"],
                             [d for d in defaults or [] if override_key(d) != "sim"])
        out[name] = sub.sim
    return out
