"""Several experiments flown with one controller call per step fly the flights each flies alone, and a
collection whose chunk columns are reused streams the same rows as one with fresh columns per chunk."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from i2sl.config.compose import load_config
from i2sl.contracts.controllers import ReadingsController
from i2sl.contracts.readings import ReadingWindow
from i2sl.flocking.controllers import OracleController
from i2sl.rollout.collect import Chunk, collect_batch
from i2sl.rollout.dagger import DaggerPolicy
from i2sl.rollout.experiment import fly_experiment, fly_experiments, shares_calls
from i2sl.rollout.log import FlightLog
from i2sl.workflow.build import world_from_config
from i2sl.workflow.evaluation.evaluate import cell_config


class Damped(ReadingsController):
    """A stateless readings controller whose command depends on each row's own readings."""

    name = "damped"

    def command(self, window: ReadingWindow) -> np.ndarray:
        lead = window.leader()[:, :, -1, :]  # (E, F, 4) newest reading of the leader
        return np.stack([np.cos(lead[..., 1]), np.sin(lead[..., 1]), 0.0 * lead[..., 2]], axis=-1) * 0.5


class Stateful(ReadingsController):
    name = "stateful"

    def reset(self, worlds: int) -> None:
        self.worlds = worlds

    def command(self, window: ReadingWindow) -> np.ndarray:
        return np.zeros((*window.readings.shape[:2], 3))


def _cells(cfg):  # noqa: ANN001, ANN202
    out = []
    for exp, spawn, seed in (("zigzag", "line", 1), ("square", "random", 2)):
        c = cell_config(cfg, exp, spawn)
        c = dataclasses.replace(c, experiment=dataclasses.replace(c.experiment, flights=2, max_duration_s=6.0 + seed))
        out.append((world_from_config(c), c.experiment, seed))
    return out


def _same(a: FlightLog, b: FlightLog) -> None:
    for f in ("t", "pos", "vel", "cmd", "readings", "alive", "seeds", "takeoff_s", "end_reason"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    for k in a.metrics:
        np.testing.assert_array_equal(a.metrics[k], b.metrics[k], err_msg=k)


@pytest.mark.parametrize("truth", [True, False])
def test_shared_calls_fly_the_flights_of_each_cell_alone(truth: bool) -> None:
    cfg, _ = load_config([])
    cells = _cells(cfg)
    ctrl = OracleController(cfg.flocking) if truth else Damped()
    together = fly_experiments([(w, e, np.random.default_rng(s)) for w, e, s in cells], ctrl, 7)
    for (w, e, s), log in zip(cells, together, strict=True):
        _same(log, fly_experiment(w, ctrl, e, np.random.default_rng(s), 7))


def test_a_controller_with_per_world_state_flies_alone() -> None:
    cfg, _ = load_config([])
    cells = _cells(cfg)
    assert shares_calls(Damped()) and not shares_calls(Stateful())
    with pytest.raises(ValueError, match="per-world state"):
        fly_experiments([(w, e, np.random.default_rng(s)) for w, e, s in cells], Stateful(), 7)


def test_reused_chunk_columns_stream_the_same_rows() -> None:
    cfg, _ = load_config(["experiment.max_duration_s=8"], defaults=["experiment=collect"])
    world = world_from_config(cfg)
    f = cfg.swarm.followers

    def rows(reuse: bool, background: bool) -> list[dict]:
        rng = np.random.default_rng(5)
        policy = DaggerPolicy(OracleController(cfg.flocking), Damped(), 0.5, "coin", 20, 4, f, rng)
        got: list[dict] = []

        def keep_copy(chunk: Chunk) -> None:  # keeps nothing of the chunk itself, as the shard writer
            got.append({k: v.copy() for k, v in {**chunk.samples, **{"f_" + k: v for k, v in chunk.flight.items()}}.items()})

        collect_batch(world, policy, np.arange(4), rng, history=5, max_duration_s=8.0, chunk_steps=7,
                      on_chunk=keep_copy, background=background, reuse_columns=reuse)
        return got

    fresh = rows(False, True)
    assert len(fresh) > 3  # several chunks: columns were reused
    for reuse, background in ((True, True), (True, False)):
        again = rows(reuse, background)
        assert len(again) == len(fresh)
        for a, b in zip(fresh, again, strict=True):
            for k in a:
                np.testing.assert_array_equal(a[k], b[k], err_msg=k)
