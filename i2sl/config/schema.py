"""The root structured config, assembled from each module's dataclass and registered with Hydra.

YAML files under ``conf/`` only select and override; every key and type is declared here or in
the module configs, so an unknown key or a wrong type is an error at composition time, and each
dataclass's ``__post_init__`` rejects out-of-range values once the config is instantiated.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from hydra.core.config_store import ConfigStore

from i2sl.artefacts.formats import EXPORT_FORMATS, export_format_names
from i2sl.config.controllers import controller_names
from i2sl.control.il4mrc import IL4MRCConfig
from i2sl.errors import check
from i2sl.estimation.filters import RELATIVE_FILTERS
from i2sl.estimation.own_state import OwnStateNoise
from i2sl.flocking.config import FlockingConfig
from i2sl.policy.config import DistillConfig, ModelConfig, TrainerConfig
from i2sl.rollout.config import (
    BetaConfig,
    CollectConfig,
    ExperimentConfig,
    IterationConfig,
    LeaderConfig,
)
from i2sl.rollout.faults import FaultsConfig
from i2sl.rollout.paths import LEADER_PATHS, eval_path_names, leader_path_names
from i2sl.sensors.config import SensorConfig
from i2sl.sensors.radios import RADIOS, radio_names
from i2sl.sim.config import SimConfig, SwarmConfig
from i2sl.targets import check_spec


@dataclass(kw_only=True)
class PathsConfig:
    """Where artifacts live (relative paths are relative to the working directory)."""

    runs: str = "runs"  # run ledger and default output directories
    datasets: str = "datasets"  # versioned parquet datasets
    models: str = "models"  # trained checkpoints, models/iter<i>/
    cache: str = ""  # reference evaluation cells flown once (oracle, inverted; evaluate.cache); "": <runs>/cache

    def cache_dir(self) -> Path:
        """Where :mod:`i2sl.workflow.evaluation.evalcache` keeps its entries."""
        return Path(self.cache) if self.cache else Path(self.runs) / "cache"


RECORD_POLICIES = ("all", "first_and_bad", "none")  # evaluate.record


@dataclass(kw_only=True)
class EvaluateConfig:
    """Evaluation flights (i2sl evaluate)."""

    flights: int = 20  # seeded flights per (experiment, spawn) cell
    experiments: list[str] = field(default_factory=lambda: ["zigzag", "square", "staircase"])  # leader paths flown
    spawns: list[str] = field(default_factory=lambda: ["line", "random"])  # spawn kinds flown
    controllers: list[str] = field(default_factory=lambda: ["learned", "oracle", "inverted", "il4mrc"])  # compared
    rrd: bool = True  # false records no .rrd at all (older spelling of record=none)
    record: str = "first_and_bad"  # which flights get an .rrd: all | first_and_bad (flight 0 of each cell + every collision/separation) | none
    readings: bool = False  # also log each follower's reading series in those .rrd files (2.5x the size)
    max_bad_records: int = 5  # record at most this many bad flights per cell, the lowest d_min (0: all; `i2sl review` regenerates any)
    figures: bool = True  # trajectory and distance figures of the first flight of each cell
    cache: bool = True  # reuse the oracle's and the baseline's cells across iterations (same seed, config, code)
    jobs: int = 1  # cells flown at a time in local worker processes (joblib; the rows do not depend on it)
    transfer: list[str] = field(default_factory=list)  # sim options also flown (transfer cells), e.g. [rotorpy, rotorpy_gusty]
    transfer_flights: int = 4  # seeded flights per transfer cell (RotorPy flies ~300x slower than the reduced model)
    transfer_spawns: list[str] = field(default_factory=lambda: ["line"])  # spawn kinds of the transfer cells
    transfer_controllers: list[str] = field(default_factory=lambda: ["learned", "oracle", "inverted"])  # flown there
    reference_only: bool = False  # fly only the cached controllers' cells (oracle, inverted, ekf) into the cache: `make all` warms it beside iteration 1
    cell: str = ""  # set by `i2sl evaluate hydra/launcher=...` in each cell job: EXPERIMENT/SPAWN/CONTROLLER it flies into out= ("": all)

    def __post_init__(self) -> None:
        check(self.flights >= 1, "evaluate.flights", self.flights, "must be >= 1")
        check(self.record in RECORD_POLICIES, "evaluate.record", self.record, f"must be one of {RECORD_POLICIES}")
        check(self.jobs >= 1, "evaluate.jobs", self.jobs, "must be >= 1")
        check(self.max_bad_records >= 0, "evaluate.max_bad_records", self.max_bad_records, "must be >= 0 (0: all)")
        for c in self.controllers:
            check(c in controller_names(), "evaluate.controllers", c, f"must be among {controller_names()}")
        for s in self.spawns:
            check(s in ("line", "random"), "evaluate.spawns", s, "must be among ('line', 'random')")
        for x in self.experiments:
            check(x in eval_path_names(), "evaluate.experiments", x, f"must be among {eval_path_names()}")
        check(self.transfer_flights >= 1, "evaluate.transfer_flights", self.transfer_flights, "must be >= 1")
        for s in self.transfer_spawns:
            check(s in ("line", "random"), "evaluate.transfer_spawns", s, "must be among ('line', 'random')")
        for c in self.transfer_controllers:
            check(c in controller_names(), "evaluate.transfer_controllers", c, f"must be among {controller_names()}")
        check(len(set(self.transfer)) == len(self.transfer), "evaluate.transfer", self.transfer,
              "must not name a sim option twice")
        if self.cell:
            exp, spawn, controller = ([*self.cell.split("/"), "", ""])[:3]
            check(exp in eval_path_names() and spawn in ("line", "random") and controller in controller_names()
                  and self.cell.count("/") == 2, "evaluate.cell", self.cell,
                  "must be EXPERIMENT/SPAWN/CONTROLLER, e.g. zigzag/line/learned")


@dataclass(kw_only=True)
class SweepConfig:
    """Sweeps (`i2sl train -m`, `i2sl chain-sweep`): where their combinations write."""

    root: str = ""  # the sweep's directory (shared storage for cluster jobs); "": <paths.runs>/sweep-<time>
    combo: int = -1  # set by the sweep in each job: the combination it runs (-1: none)

    def __post_init__(self) -> None:
        check(self.combo >= -1, "sweep.combo", self.combo, "must be >= 0 (or -1: none)")


@dataclass(kw_only=True)
class GeneralizeConfig:
    """The generalisation table (i2sl generalize): named cells, each a list of Hydra overrides."""

    flights: int = 10  # seeded flights per cell and controller (every controller flies the same seeds)
    controllers: list[str] = field(default_factory=lambda: ["learned", "oracle"])  # compared; the table is relative to oracle
    cells: dict[str, list[str]] = field(default_factory=dict)  # cell name -> overrides, e.g. F10-line: [swarm.followers=10, swarm.spawn=line]
    only: list[str] = field(default_factory=list)  # fly only these cells (names in cells; empty: all)

    def __post_init__(self) -> None:
        check(self.flights >= 1, "generalize.flights", self.flights, "must be >= 1")
        check(len(self.controllers) >= 1, "generalize.controllers", self.controllers, "must name a controller")
        for c in self.controllers:
            check(c in controller_names(), "generalize.controllers", c, f"must be among {controller_names()}")
        for name in self.only:
            check(name in self.cells, "generalize.only", name, f"must be among the cells {sorted(self.cells)}")

    def selected(self) -> dict[str, list[str]]:
        """The cells to fly, in their order in the config."""
        return {k: list(v) for k, v in self.cells.items() if not self.only or k in self.only}


@dataclass(kw_only=True)
class ReportConfig:
    """The iteration report (i2sl report)."""

    iterations: int = 3  # iterations 1..n are compared
    evals: str = "runs/chain/eval-iter"  # evaluation directories are <evals><i>
    jobs: int = 1  # processes flying the figures' panel flights (2: a forked one flies the last iteration's and the references'; the figures do not depend on it)

    def __post_init__(self) -> None:
        check(self.iterations >= 1, "report.iterations", self.iterations, "must be >= 1")
        check(self.jobs in (1, 2), "report.jobs", self.jobs, "must be 1 or 2")


@dataclass(kw_only=True)
class FidelityConfig:
    """The response comparison of the reduced model with RotorPy (i2sl fidelity)."""

    pre_s: float = 10.0  # settled pre-phase before each setpoint change [s] (the turn's 1 m/s settles)
    duration_s: float = 10.0  # response window after the change [s]
    settle_band: float = 0.05  # settling band as a fraction of the step (0.05 = 5 %)
    rise_tolerance: float = 0.10  # largest relative rise-time gap accepted before fitting
    fit: bool = True  # fit the reduced model's velocity gains and lags to RotorPy if a gap exceeds it

    def __post_init__(self) -> None:
        check(self.pre_s > 0, "fidelity.pre_s", self.pre_s, "must be > 0")
        check(self.duration_s > 0, "fidelity.duration_s", self.duration_s, "must be > 0")
        check(0 < self.settle_band < 1, "fidelity.settle_band", self.settle_band, "must be in (0, 1)")
        check(self.rise_tolerance > 0, "fidelity.rise_tolerance", self.rise_tolerance, "must be > 0")


@dataclass(kw_only=True)
class SpecmapConfig:
    """The sensor-spec map (i2sl specmap): range sigma x AoA sigma of ``sensor.family=spec``."""

    range_sigmas: list[float] = field(default_factory=lambda: [2.0, 5.0, 10.0, 20.0, 40.0])  # range error sigma per column [% of distance; m if sensor.spec.range_model=absolute]
    aoa_sigmas_deg: list[float] = field(default_factory=lambda: [1.0, 5.0, 10.0, 20.0, 40.0])  # AoA sigma per row, azimuth and elevation [deg]
    flights: int = 8  # seeded flights per grid cell and controller (the same seeds in every cell)
    experiment: str = "zigzag"  # leader path: zigzag | square
    spawn: str = "random"  # spawn kind: line | random (the line's 1 m start spacing caps every d_min at the oracle's)
    decorr_m: float = 10.0  # range error decorrelation distance of the mapped radio [m] (as sensor=realistic's shadowing; 0: i.i.d.)
    controllers: list[str] = field(default_factory=lambda: ["learned", "inverted"])  # mapped (the oracle is the reference)
    figures: bool = True  # heat-map figures (PNG), one per controller

    def __post_init__(self) -> None:
        for key, vals in (("specmap.range_sigmas", self.range_sigmas), ("specmap.aoa_sigmas_deg", self.aoa_sigmas_deg)):
            check(len(vals) >= 1 and len(set(vals)) == len(vals), key, vals, "must list >= 1 distinct values")
            for v in vals:
                check(v >= 0, key, v, "must be >= 0")
        check(self.flights >= 1, "specmap.flights", self.flights, "must be >= 1")
        check(self.decorr_m >= 0, "specmap.decorr_m", self.decorr_m, "must be >= 0 (0: i.i.d.)")
        check(self.experiment in ("zigzag", "square"), "specmap.experiment", self.experiment,
              "must be among ('zigzag', 'square')")
        check(self.spawn in ("line", "random"), "specmap.spawn", self.spawn, "must be among ('line', 'random')")
        check(len(self.controllers) >= 1, "specmap.controllers", self.controllers, "must name >= 1 controller")
        for c in self.controllers:
            check(c in controller_names() and c != "oracle", "specmap.controllers", c,
                  f"must be among {tuple(x for x in controller_names() if x != 'oracle')} (the oracle is always flown)")


PLATFORMS = ("iris", "crazyflie")  # conf/platform/<name>.yaml


@dataclass(kw_only=True)
class I2SLConfig:
    """Everything one i2sl command needs."""

    seed: int = 0  # root seed; every generator is derived from it with SeedSequence.spawn
    out: str | None = None  # output directory of the command (default: runs/<run id>/)
    overwrite: bool = False  # replace an existing out= directory, only once the new one is complete
    format: str = "npz"  # `i2sl export`'s format, a name in i2sl.artefacts.formats.EXPORT_FORMATS: "npz" (the numpy runner's file), "onnx" (ONNX Runtime), "c" (C99)
    platform: str = "iris"  # the vehicle class the world is sized for (conf/platform/): "iris" or "crazyflie"
    controller: str = "oracle"  # follower controller of a flight, a name in i2sl.config.controllers.CONTROLLERS: "oracle", "learned", "inverted", "il4mrc", "exported", "distilled", "onnx", "c" or "custom"
    controller_target: str | None = None  # controller "custom": pkg.module:Class, built as Class(cfg) (also typed controller.target=)
    sim: SimConfig = field(default_factory=SimConfig)
    swarm: SwarmConfig = field(default_factory=SwarmConfig)
    leader: LeaderConfig = field(default_factory=LeaderConfig)
    flocking: FlockingConfig = field(default_factory=FlockingConfig)
    sensor: SensorConfig = field(default_factory=SensorConfig)
    own_state: OwnStateNoise = field(default_factory=OwnStateNoise)  # each drone's onboard estimate (sensor.messages)
    experiment: ExperimentConfig = field(default_factory=ExperimentConfig)
    iteration: IterationConfig = field(default_factory=IterationConfig)
    beta: BetaConfig = field(default_factory=BetaConfig)
    collect: CollectConfig = field(default_factory=CollectConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    trainer: TrainerConfig = field(default_factory=TrainerConfig)
    il4mrc: IL4MRCConfig = field(default_factory=IL4MRCConfig)
    evaluate: EvaluateConfig = field(default_factory=EvaluateConfig)
    generalize: GeneralizeConfig = field(default_factory=GeneralizeConfig)
    paths: PathsConfig = field(default_factory=PathsConfig)
    report: ReportConfig = field(default_factory=ReportConfig)
    distill: DistillConfig = field(default_factory=DistillConfig)
    fidelity: FidelityConfig = field(default_factory=FidelityConfig)
    faults: FaultsConfig = field(default_factory=FaultsConfig)
    specmap: SpecmapConfig = field(default_factory=SpecmapConfig)
    sweep: SweepConfig = field(default_factory=SweepConfig)

    def __post_init__(self) -> None:
        check(self.leader.pilot in LEADER_PATHS, "leader.pilot", self.leader.pilot, f"must be one of {leader_path_names()}")
        LEADER_PATHS[self.leader.pilot].check(self.leader)
        check(self.sensor.family in RADIOS, "sensor.family", self.sensor.family, f"must be one of {radio_names()}")
        check(self.controller in controller_names(), "controller", self.controller, f"must be one of {controller_names()}")
        flown = {self.controller, *self.evaluate.controllers, *self.evaluate.transfer_controllers,
                 *self.generalize.controllers, *self.specmap.controllers}
        if "custom" in flown:  # imported only where it is built (i2sl.workflow.build.make_controller)
            check_spec("controller_target", self.controller_target)
        check(self.format in EXPORT_FORMATS, "format", self.format, f"must be one of {export_format_names()}")
        check(self.platform in PLATFORMS, "platform", self.platform, f"must be one of {PLATFORMS}")
        check(self.leader.climb_share == 0 or self.leader.climb_band_m < self.sim.takeoff_altitude_m,
              "leader.climb_band_m", self.leader.climb_band_m,
              f"must be < sim.takeoff_altitude_m={self.sim.takeoff_altitude_m} (a descent would reach the ground)")
        self.faults.check_swarm(self.swarm.followers, self.experiment.max_duration_s)
        RADIOS[self.sensor.family].check_swarm(self.sensor, self.swarm.followers)
        check(not self.sensor.messages or RADIOS[self.sensor.family].carries_messages(self.sensor), "sensor.messages",
              self.sensor.messages, f"sensor.family={self.sensor.family} has no ranging exchange to carry messages "
              "(a uwb profile has: sensor=uwb_twr)")
        check(not self.sensor.messages or not self.sensor.k_strongest, "sensor.messages", self.sensor.messages,
              f"needs the agent-indexed readings; set sensor.k_strongest=0 (now {self.sensor.k_strongest})")
        check(not self.sensor.relative_ekf or self.sensor.messages, "sensor.relative_ekf", self.sensor.relative_ekf,
              "the filter runs on the neighbours' messages and the own state: needs sensor.messages=true "
              "(sensor=uwb_twr has them), or set sensor.relative_ekf=false")
        check(self.sensor.relative_filter in RELATIVE_FILTERS, "sensor.relative_filter", self.sensor.relative_filter,
              f"must be one of {RELATIVE_FILTERS.names()}")


def register() -> None:
    """Register the schema so ``conf/config.yaml`` can start its defaults with ``base_config``.

    Once per process: building the structured node is a quarter of a compose's time.
    """
    store = ConfigStore.instance()
    if "base_config.yaml" not in store.repo:
        store.store(name="base_config", node=I2SLConfig)
