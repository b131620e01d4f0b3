"""The beta schedule and the four mixing modes of pi_i = beta pi* + (1 - beta) pi_hat (paper eq. 6)."""

from __future__ import annotations

import numpy as np
import pytest

from i2sl.config.compose import load_config
from i2sl.contracts.controllers import ReadingsController, TruthView
from i2sl.contracts.readings import ReadingWindow
from i2sl.flocking.config import FlockingConfig
from i2sl.flocking.controllers import OracleController
from i2sl.rollout.config import BetaConfig
from i2sl.rollout.dagger import BLEND, EXPERT, LEARNER, DaggerPolicy

E, F, STEPS, H = 200, 6, 50, 5
N = F + 1
CONST = np.array([0.123, -0.456, 0.0789])  # the fake learner's command [m/s], never an oracle output


class ConstantLearner(ReadingsController):
    """A learner that always flies CONST; counts its calls."""

    name = "constant"

    def __init__(self) -> None:
        self.calls = 0

    def command(self, window: ReadingWindow) -> np.ndarray:
        self.calls += 1
        e, f = window.readings.shape[:2]
        return np.broadcast_to(CONST, (e, f, 3)).copy()


def fly_policy(policy: DaggerPolicy, steps: int = STEPS, worlds: int = E,
               seed: int = 7) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Call the policy on random swarms; returns (actions (S, E, F, 3), codes (S, E, F), a* (S, E, F, 3))."""
    rng = np.random.default_rng(seed)
    oracle = OracleController(FlockingConfig())
    window = ReadingWindow(readings=np.zeros((worlds, F, H, N, 4), np.float32))
    acts, codes, stars = [], [], []
    for _ in range(steps):
        pos = rng.uniform(-5.0, 5.0, (worlds, N, 3))
        truth = TruthView(pos=pos, vel=np.zeros_like(pos))
        a, who, lab = policy(truth, window, rng)
        np.testing.assert_array_equal(lab.command, oracle.command(truth))  # the expert's answer, handed on
        acts.append(a)
        codes.append(who)
        stars.append(oracle.command(truth))
    return np.stack(acts), np.stack(codes), np.stack(stars)


def make_policy(beta: float, mode: str, *, worlds: int = E, window_steps: int = 7, seed: int = 3,
                learner: ReadingsController | None = None) -> DaggerPolicy:
    return DaggerPolicy(OracleController(FlockingConfig()), learner or ConstantLearner(), beta, mode,
                        window_steps, worlds, F, np.random.default_rng(seed))


def within_binomial(k: int, n: int, p: float, sigmas: float = 5.0) -> bool:
    """|k - n p| within `sigmas` binomial standard deviations (false-alarm rate < 1e-6)."""
    return abs(k - n * p) <= sigmas * np.sqrt(n * p * (1 - p))


# --- beta schedules ----------------------------------------------------------------------------


def test_exponential_schedule_halves_beta() -> None:
    beta = BetaConfig()  # the paper: decay 0.69314 = ln 2
    assert [beta.beta(i) for i in (1, 2, 3)] == pytest.approx([1.0, 0.5, 0.25], abs=1e-4)


@pytest.mark.parametrize("iteration, expected", [(1, 1.0), (2, 0.5), (3, 0.25), (4, 0.125)])
def test_composed_exponential_schedule(iteration: int, expected: float) -> None:
    cfg, _ = load_config([f"iteration={iteration}"])
    assert cfg.beta.schedule == "exponential" and cfg.beta.mode == "coin"
    assert cfg.beta.beta(cfg.iteration.index) == pytest.approx(expected, abs=1e-4)


def test_decay_override_changes_beta() -> None:
    cfg, _ = load_config(["iteration=2", "beta.decay=0.5"])
    assert cfg.beta.decay == 0.5
    assert cfg.beta.beta(1) == 1.0
    assert cfg.beta.beta(2) == pytest.approx(np.exp(-0.5), abs=1e-12)
    assert cfg.beta.beta(3) == pytest.approx(np.exp(-1.0), abs=1e-12)
    assert cfg.beta.beta(2) != pytest.approx(0.5, abs=1e-2)


def test_linear_schedule_steps_down_and_stops_at_zero() -> None:
    cfg, _ = load_config(["beta=linear"])
    assert [cfg.beta.beta(i) for i in (1, 2, 3, 4)] == pytest.approx([1.0, 0.5, 0.0, 0.0], abs=1e-12)
    cfg, _ = load_config(["beta=linear", "beta.step=0.25"])
    assert [cfg.beta.beta(i) for i in (1, 2, 3, 5, 6)] == pytest.approx([1.0, 0.75, 0.5, 0.0, 0.0], abs=1e-12)


def test_constant_schedule() -> None:
    cfg, _ = load_config(["beta=constant"])
    assert [cfg.beta.beta(i) for i in (1, 2, 7)] == [0.5, 0.5, 0.5]
    cfg, _ = load_config(["beta=constant", "beta.value=0.8"])
    assert [cfg.beta.beta(i) for i in (1, 3)] == [0.8, 0.8]


# --- coin --------------------------------------------------------------------------------------


@pytest.mark.parametrize("beta", [0.5, 0.25])
def test_coin_executes_learner_at_rate_one_minus_beta(beta: float) -> None:
    # 0.25 as well: at 0.5 a swapped comparison (expert with probability 1 - beta) would pass
    acts, codes, stars = fly_policy(make_policy(beta, "coin"))
    n = codes.size  # 200 worlds x 6 followers x 50 steps = 60000 coins
    assert set(np.unique(codes)) == {EXPERT, LEARNER}
    assert within_binomial(int((codes == EXPERT).sum()), n, beta)
    for i in range(F):  # no follower is favoured
        assert within_binomial(int((codes[..., i] == EXPERT).sum()), n // F, beta)
    # per follower, not per world-step: a step's followers agree only with beta^F + (1-beta)^F
    same = (codes == codes[..., :1]).all(axis=-1)  # (S, E)
    assert within_binomial(int(same.sum()), same.size, beta**F + (1 - beta) ** F)
    # per step, not per episode: a follower's coins change over time
    assert (codes != codes[:1]).any(axis=0).mean() > 0.99
    # what was executed is what the code says
    np.testing.assert_array_equal(acts[codes == EXPERT], stars[codes == EXPERT])
    np.testing.assert_array_equal(acts[codes == LEARNER], np.broadcast_to(CONST, acts[codes == LEARNER].shape))


def test_coin_beta_one_is_pure_expert() -> None:
    learner = ConstantLearner()
    acts, codes, stars = fly_policy(make_policy(1.0, "coin", learner=learner), steps=5)
    assert (codes == EXPERT).all()
    np.testing.assert_array_equal(acts, stars)
    assert learner.calls == 0  # iteration 1 needs no learner at all


def test_coin_beta_zero_is_pure_learner() -> None:
    acts, codes, _ = fly_policy(make_policy(0.0, "coin"), steps=5)
    assert (codes == LEARNER).all()
    np.testing.assert_array_equal(acts, np.broadcast_to(CONST, acts.shape))


def test_beta_below_one_needs_a_learner() -> None:
    oracle = OracleController(FlockingConfig())
    with pytest.raises(ValueError, match="learner"):
        DaggerPolicy(oracle, None, 0.5, "coin", 10, 2, F, np.random.default_rng(0))
    policy = DaggerPolicy(oracle, None, 1.0, "coin", 10, 2, F, np.random.default_rng(0))
    _, codes, _ = fly_policy(policy, steps=2, worlds=2)
    assert (codes == EXPERT).all()


# --- episode, window, blend --------------------------------------------------------------------


def test_episode_mode_draws_once_per_world() -> None:
    beta, worlds = 0.3, 2000
    acts, codes, stars = fly_policy(make_policy(beta, "episode", worlds=worlds), steps=6, worlds=worlds)
    per_world = codes[0, :, 0]  # (E,)
    np.testing.assert_array_equal(codes, np.broadcast_to(per_world[None, :, None], codes.shape))
    assert within_binomial(int((per_world == EXPERT).sum()), worlds, beta)
    np.testing.assert_array_equal(acts[codes == EXPERT], stars[codes == EXPERT])
    np.testing.assert_array_equal(acts[codes == LEARNER], np.broadcast_to(CONST, acts[codes == LEARNER].shape))


@pytest.mark.parametrize("window_steps", [1, 7])
def test_window_mode_alternates_whole_swarm_in_windows(window_steps: int) -> None:
    steps, worlds = 60, 50
    acts, codes, stars = fly_policy(make_policy(0.5, "window", worlds=worlds, window_steps=window_steps),
                                    steps=steps, worlds=worlds)
    np.testing.assert_array_equal(codes, np.broadcast_to(codes[..., :1], codes.shape))  # the whole swarm
    expert = codes[..., 0] == EXPERT  # (S, E)
    for e in range(worlds):
        switches = np.flatnonzero(np.diff(expert[:, e].astype(int))) + 1
        runs = np.diff(switches)  # inner runs only: the first and last windows are cut by the phase / end
        assert len(switches) >= steps // window_steps - 2
        assert (runs == window_steps).all(), (e, runs)
    assert 0.4 < expert.mean() < 0.6
    assert len({tuple(expert[:, e]) for e in range(worlds)}) > 1  # random phase per world
    np.testing.assert_array_equal(acts[codes == EXPERT], stars[codes == EXPERT])
    np.testing.assert_array_equal(acts[codes == LEARNER], np.broadcast_to(CONST, acts[codes == LEARNER].shape))


def test_window_mode_ignores_beta() -> None:
    _, low, _ = fly_policy(make_policy(0.1, "window", window_steps=5), steps=30)
    _, high, _ = fly_policy(make_policy(0.9, "window", window_steps=5), steps=30)
    np.testing.assert_array_equal(low, high)
    _, one, _ = fly_policy(make_policy(1.0, "window", window_steps=5), steps=30)
    np.testing.assert_array_equal(one, low)  # the original code alternates even at beta = 1
    assert (low == LEARNER).any() and (low == EXPERT).any()


@pytest.mark.parametrize("beta", [0.25, 0.7])
def test_blend_flies_the_weighted_sum(beta: float) -> None:
    acts, codes, stars = fly_policy(make_policy(beta, "blend"), steps=4)
    assert (codes == BLEND).all()
    np.testing.assert_allclose(acts, beta * stars + (1 - beta) * CONST, rtol=0, atol=1e-12)
