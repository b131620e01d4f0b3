"""Pieces the collection loop's speed rests on: the reading ring buffer and the background writer."""

import numpy as np
import pytest

from i2sl.config.compose import load_config
from i2sl.flocking.controllers import OracleController
from i2sl.rollout.collect import collect_batch
from i2sl.rollout.dagger import DaggerPolicy
from i2sl.rollout.world import ReadingBuffer
from i2sl.workflow.build import world_from_config


def test_ring_buffer_windows_equal_a_shifting_window():
    for h in (1, 2, 5):
        buf, ref = ReadingBuffer(h), []
        for k in range(12):
            r = np.random.default_rng(k).random((3, 2, 4, 4)).astype(np.float32)
            ref = [r] * h if not ref else ref[1:] + [r]  # edge-padded at the start, oldest first
            got = buf.push(r).readings
            np.testing.assert_array_equal(got, np.stack(ref, axis=2))


def _collect(background, on_chunk, worlds=3):
    cfg, _ = load_config(["experiment.max_duration_s=8"], defaults=["experiment=collect"])
    world = world_from_config(cfg)
    rng = np.random.default_rng(5)
    policy = DaggerPolicy(OracleController(cfg.flocking), None, 1.0, "coin", 60, worlds, cfg.swarm.followers, rng)
    collect_batch(world, policy, np.arange(worlds), rng, history=5, max_duration_s=8.0, chunk_steps=7,
                  on_chunk=on_chunk, background=background)


def test_background_writer_gives_the_same_chunks_in_order():
    inline, threaded = [], []
    _collect(False, inline.append)
    _collect(True, threaded.append)
    assert len(inline) == len(threaded) > 3
    for a, b in zip(inline, threaded, strict=True):
        for key in a.samples:
            np.testing.assert_array_equal(a.samples[key], b.samples[key])
        for key in a.flight:
            np.testing.assert_array_equal(a.flight[key], b.flight[key])


def test_a_failing_writer_stops_the_collection_with_its_error():
    seen = []

    def broken(chunk):
        seen.append(chunk)
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        _collect(True, broken)
    assert len(seen) == 1  # nothing is written after the first failure


def test_collection_refuses_the_neighbour_cut_off():
    from i2sl.errors import UserError

    cfg, _ = load_config(["swarm.followers=12", "flocking.max_neighbours=4", "experiment.max_duration_s=1"],
                         defaults=["experiment=collect"])
    world = world_from_config(cfg)
    rng = np.random.default_rng(0)
    policy = DaggerPolicy(OracleController(cfg.flocking), None, 1.0, "coin", 60, 2, 12, rng)
    with pytest.raises(UserError, match="max_neighbours"):
        collect_batch(world, policy, np.arange(2), rng, history=5, max_duration_s=1.0, chunk_steps=5,
                      on_chunk=lambda c: None)
