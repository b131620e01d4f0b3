"""Every visited state is labelled by the expert, whoever flew it (DAgger), and rows are complete.

A tiny collection through ``collect_batch`` with a coin-mixed DaggerPolicy (beta = 0.5, a constant
fake learner): the labels must equal the oracle (paper eq. 1-5) recomputed from the chunk's own
flight positions at the same (episode, step), and the action must be what was really flown.
"""

from __future__ import annotations

import numpy as np
import pytest

from i2sl.config.compose import load_config
from i2sl.contracts.controllers import ReadingsController
from i2sl.contracts.readings import ReadingWindow
from i2sl.flocking.controllers import OracleController
from i2sl.flocking.experts import expert_command
from i2sl.rollout.collect import Chunk, collect_batch
from i2sl.rollout.dagger import EXPERT, HOLD, LEARNER, DaggerPolicy
from i2sl.workflow.build import world_from_config

WORLDS, DURATION_S, CHUNK_STEPS, BETA = 6, 12.0, 17, 0.5
CONST = np.array([0.3, -0.2, 0.05])  # the fake learner's command [m/s]


class ConstantLearner(ReadingsController):
    name = "constant"

    def command(self, window: ReadingWindow) -> np.ndarray:
        return np.broadcast_to(CONST, (*window.readings.shape[:2], 3)).copy()


@pytest.fixture(scope="module")
def collection():  # noqa: ANN201
    cfg, _ = load_config([f"experiment.max_duration_s={DURATION_S}"], defaults=["experiment=collect"])
    world = world_from_config(cfg)
    rng = np.random.default_rng(11)
    f = cfg.swarm.followers
    policy = DaggerPolicy(OracleController(cfg.flocking), ConstantLearner(), BETA, "coin", 60, WORLDS, f, rng)
    chunks: list[Chunk] = []
    collect_batch(world, policy, np.arange(100, 100 + WORLDS), rng, history=5, max_duration_s=DURATION_S,
                  chunk_steps=CHUNK_STEPS, on_chunk=chunks.append)
    samples = {k: np.concatenate([c.samples[k] for c in chunks]) for k in chunks[0].samples}
    flight = {k: np.concatenate([c.flight[k] for c in chunks]) for k in chunks[0].flight}
    return cfg, chunks, samples, flight


def by_key(cols: dict[str, np.ndarray], agents: int) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """Rows sorted by (episode, step, agent) and reshaped to (M, agents, ...) per (episode, step)."""
    order = np.lexsort((cols["agent"], cols["step"], cols["episode"]))
    out = {k: v[order].reshape(-1, agents, *v.shape[1:]) for k, v in cols.items()}
    return out, out["episode"][:, 0], out["step"][:, 0]


def test_chunks_are_streamed_and_rows_complete(collection) -> None:  # noqa: ANN001
    cfg, chunks, s, fl = collection
    f = cfg.swarm.followers
    assert len(chunks) > 2  # 120 steps in chunks of 17 steps
    assert all(len(np.unique(c.samples["step"])) <= CHUNK_STEPS for c in chunks)
    keys = np.stack([s["episode"], s["step"], s["agent"]], axis=1)
    assert len(np.unique(keys, axis=0)) == len(keys)  # no row twice
    assert set(np.unique(s["episode"])) == set(range(100, 100 + WORLDS))
    for ep in np.unique(s["episode"]):  # every step of an episode, from step 0, each follower once
        steps = s["step"][s["episode"] == ep]
        last = steps.max()
        assert len(steps) == (last + 1) * f
        np.testing.assert_array_equal(np.bincount(steps), np.full(last + 1, f))
    np.testing.assert_array_equal(np.unique(s["agent"]), np.arange(1, f + 1))
    # the flight table holds the same (episode, step) pairs, leader included
    sk = {tuple(k) for k in np.stack([s["episode"], s["step"]], 1).tolist()}
    fk = {tuple(k) for k in np.stack([fl["episode"], fl["step"]], 1).tolist()}
    assert sk == fk
    assert len(fl["step"]) == len(fk) * (f + 1)


def test_labels_equal_oracle_recomputed_from_flight_positions(collection) -> None:  # noqa: ANN001
    cfg, _, s, fl = collection
    f = cfg.swarm.followers
    srows, s_ep, s_step = by_key(s, f)
    frows, f_ep, f_step = by_key(fl, f + 1)
    np.testing.assert_array_equal(s_ep, f_ep)
    np.testing.assert_array_equal(s_step, f_step)
    np.testing.assert_array_equal(frows["agent"][0], np.arange(f + 1))
    oracle = expert_command(cfg.flocking, frows["pos"], frows["vel"])  # the expert on the logged state (M, N, 3)
    np.testing.assert_allclose(srows["label_migration"], oracle.migration, rtol=0, atol=1e-9)
    np.testing.assert_allclose(srows["label_reynolds"], oracle.reynolds, rtol=0, atol=1e-9)
    np.testing.assert_allclose(srows["label_command"], oracle.command, rtol=0, atol=1e-9)
    # sanity: the labels are not trivially zero and differ between followers
    assert np.linalg.norm(srows["label_reynolds"], axis=-1).max() > 0.1
    assert np.linalg.norm(srows["label_migration"], axis=-1).max() > 0.1


def test_expert_labels_on_learner_rows_too(collection) -> None:  # noqa: ANN001
    cfg, _, s, _ = collection
    who = s["executed_by"]
    learner = who == LEARNER
    assert learner.sum() > 100 and (who == EXPERT).sum() > 100
    # on learner rows the stored label is the oracle's, not what the learner flew
    assert np.abs(s["label_command"][learner] - CONST).max() > 0.1
    assert np.isfinite(s["label_reynolds"]).all() and np.isfinite(s["label_migration"]).all()


def test_action_is_what_was_flown(collection) -> None:  # noqa: ANN001
    cfg, _, s, fl = collection
    f = cfg.swarm.followers
    who, act = s["executed_by"], s["action"]
    assert set(np.unique(who)) == {EXPERT, LEARNER, HOLD}
    np.testing.assert_array_equal(act[who == LEARNER], np.broadcast_to(CONST, act[who == LEARNER].shape))
    np.testing.assert_array_equal(act[who == EXPERT], s["label_command"][who == EXPERT])  # bounded a* (eq. 5)
    assert np.linalg.norm(act[who == EXPERT], axis=-1).max() <= cfg.flocking.vmax_ms + 1e-9
    np.testing.assert_array_equal(act[who == HOLD], 0.0)  # head start: followers hover
    # the head start lasts leader.head_start_s, then the policy flies
    hold_steps = np.unique(s["step"][who == HOLD])
    release = int(round(cfg.leader.head_start_s * cfg.sim.control_hz))
    np.testing.assert_array_equal(hold_steps, np.arange(release))
    # the flight table's follower commands are the same actions
    srows, _, _ = by_key(s, f)
    frows, _, _ = by_key(fl, f + 1)
    np.testing.assert_array_equal(frows["cmd"][:, 1:], srows["action"])
    # coin mixing over the policy's steps executes the learner at rate 1 - beta
    n = int((who != HOLD).sum())
    k = int((who == LEARNER).sum())
    assert abs(k - n * (1 - BETA)) <= 5 * np.sqrt(n * BETA * (1 - BETA))


def test_velocity_expert_labels_equal_the_expert_on_logged_state() -> None:
    """A velocity-reading expert: labels (handed on by the executed expert, or computed in the head
    start) equal the expert recomputed from the logged positions *and velocities*."""
    from i2sl.flocking.experts import expert_command

    cfg, _ = load_config(["experiment.max_duration_s=8", "flocking=olfati_saber"], defaults=["experiment=collect"])
    world = world_from_config(cfg)
    rng = np.random.default_rng(12)
    f = cfg.swarm.followers
    policy = DaggerPolicy(OracleController(cfg.flocking), ConstantLearner(), BETA, "coin", 60, 3, f, rng)
    chunks: list[Chunk] = []
    collect_batch(world, policy, np.arange(3), rng, history=5, max_duration_s=8.0, chunk_steps=CHUNK_STEPS,
                  on_chunk=chunks.append, background=False)
    s = {k: np.concatenate([c.samples[k] for c in chunks]) for k in chunks[0].samples}
    fl = {k: np.concatenate([c.flight[k] for c in chunks]) for k in chunks[0].flight}
    srows, _, _ = by_key(s, f)
    frows, _, _ = by_key(fl, f + 1)
    want = expert_command(cfg.flocking, frows["pos"], frows["vel"])
    np.testing.assert_allclose(srows["label_command"], want.command, rtol=0, atol=1e-9)
    np.testing.assert_allclose(srows["label_migration"], want.migration, rtol=0, atol=1e-9)
    assert not np.allclose(want.command, expert_command(cfg.flocking, frows["pos"], 0 * frows["vel"]).command)
    assert (srows["executed_by"] == HOLD).any() and (srows["executed_by"] == EXPERT).any()
