import numpy as np
import pytest

from policies import (
    BarrierHuggerEvader,
    DispersalJukeEvader,
    FeedbackPursuer,
    OpenLoopPursuer,
    OptimalEvader,
    PurePursuitPursuer,
    RandomEvader,
    StraightLineEvader,
    UniversalJukeEvader,
)
from pursuit_env import GameParams, game_value, simulate

SCRIPTED = {
    "optimal": OptimalEvader,
    "random": RandomEvader,
    "straight": lambda: StraightLineEvader(0.7),
    "dispersal-juke": DispersalJukeEvader,
    "universal-juke": UniversalJukeEvader,
    "barrier-hugger": BarrierHuggerEvader,
}


def starts_around_the_circle(n, seed=0):
    """Starts with r from 1.05 to 5 at all angles (a jittered polar grid)."""
    rng = np.random.default_rng(seed)
    k = int(np.ceil(np.sqrt(n)))
    r = np.repeat(np.linspace(1.05, 5.0, k), k)[:n] + rng.uniform(-0.01, 0.01, n)
    phi = np.tile(np.linspace(-np.pi, np.pi, k, endpoint=False), k)[:n] + rng.uniform(0, 2 * np.pi / k, n)
    r = np.maximum(r, 1.05)
    return np.stack([r * np.sin(phi), r * np.cos(phi)], axis=-1)


def test_section_6_1_feedback_vs_optimal_captures_in_3_71():
    ep = simulate(FeedbackPursuer(), OptimalEvader(), (1.08, 0.0), seed=0)
    assert ep.captured
    assert ep.capture_time == pytest.approx(3.71, abs=0.02)


def test_section_6_1_open_loop_fails_against_a_suboptimal_evader():
    # Fig. 9: the open-loop plan against an evader that does not play optimally.
    ep = simulate(OpenLoopPursuer(), StraightLineEvader(np.pi / 2), (1.08, 0.0), seed=0, max_time=3.71)
    assert not ep.captured
    assert ep.distance[-1] > ep.distance[0] + 0.5


def test_capture_time_is_not_a_multiple_of_dt():
    ep = simulate(FeedbackPursuer(), StraightLineEvader(0.0), (0.0, 2.345), seed=0, dt=0.05)
    assert ep.captured
    assert ep.capture_time % 0.05 > 1e-6
    assert ep.distance[-1] == pytest.approx(1.0, abs=1e-9)


def test_episode_arrays_are_consistent():
    ep = simulate(FeedbackPursuer(), RandomEvader(), (2.0, 1.0), seed=3)
    n = len(ep.time)
    assert ep.pursuer_pose.shape == (n, 3) and ep.reduced_state.shape == (n, 2)
    assert ep.wheel_speeds.shape == (n - 1, 2) and ep.region.shape == (n,)
    assert np.all(np.abs(ep.wheel_speeds) <= 1.0 + 1e-12)
    assert np.allclose(ep.reduced_state[0], [2.0, 1.0])
    assert np.all(np.hypot(*ep.evader_velocity.T) <= 0.5 + 1e-12)


def test_same_seed_same_episode_bit_for_bit():
    a = simulate(FeedbackPursuer(), RandomEvader(), (1.08, 0.0), seed=11)
    b = simulate(FeedbackPursuer(), RandomEvader(), (1.08, 0.0), seed=11)
    c = simulate(FeedbackPursuer(), RandomEvader(), (1.08, 0.0), seed=12)
    assert np.array_equal(a.reduced_state, b.reduced_state) and a.capture_time == b.capture_time
    assert not np.array_equal(a.reduced_state[:50], c.reduced_state[:50])


def test_bad_arguments():
    with pytest.raises(ValueError, match="capture circle"):
        simulate(FeedbackPursuer(), OptimalEvader(), (0.1, 0.2))
    with pytest.raises(ValueError, match="start"):
        simulate(FeedbackPursuer(), OptimalEvader(), (1.0, np.nan))
    with pytest.raises(ValueError, match="dt"):
        simulate(FeedbackPursuer(), OptimalEvader(), (2.0, 0.0), dt=0.0)
    with pytest.raises(ValueError, match="evader_body"):
        simulate(FeedbackPursuer(), OptimalEvader(), (2.0, 0.0), evader_body="spinning")

    class NaNPursuer(FeedbackPursuer):
        def act(self, observation):
            return np.array([np.nan, 1.0])

    with pytest.raises(ValueError, match="pursuer.*finite"):
        simulate(NaNPursuer(), OptimalEvader(), (2.0, 0.0))


def run_grid(pursuer_cls, evader_factory, starts, params=None, max_time=30.0):
    out = []
    for i, s in enumerate(starts):
        ep = simulate(pursuer_cls(), evader_factory(), s, params=params, seed=i, max_time=max_time)
        out.append(ep.capture_time if ep.captured else np.inf)
    return np.array(out)


@pytest.mark.parametrize("evader", sorted(SCRIPTED))
def test_feedback_never_exceeds_the_value_small_grid(evader):
    starts = starts_around_the_circle(16, seed=1)
    value = game_value(starts[:, 0], starts[:, 1])
    t = run_grid(FeedbackPursuer, SCRIPTED[evader], starts)
    dt = 0.01
    assert np.all(t <= value + 2 * dt)
    if evader == "optimal":
        assert np.all(np.abs(t - value) <= 0.01 * value)


def test_baselines_do_worse_than_the_feedback_law():
    starts = starts_around_the_circle(9, seed=2)
    value = game_value(starts[:, 0], starts[:, 1])
    assert np.all(value > 0)
    pure = run_grid(PurePursuitPursuer, BarrierHuggerEvader, starts)
    against_feedback = run_grid(FeedbackPursuer, BarrierHuggerEvader, starts)
    assert np.mean(pure - against_feedback) > 0.5
    open_loop = run_grid(OpenLoopPursuer, RandomEvader, starts, max_time=20.0)
    feedback = run_grid(FeedbackPursuer, RandomEvader, starts, max_time=20.0)
    assert np.mean(open_loop > feedback + 0.05) > 0.5


@pytest.mark.slow
@pytest.mark.parametrize("evader", sorted(SCRIPTED))
def test_feedback_never_exceeds_the_value_on_200_starts(evader):
    starts = starts_around_the_circle(200, seed=5)
    value = game_value(starts[:, 0], starts[:, 1])
    t = run_grid(FeedbackPursuer, SCRIPTED[evader], starts)
    assert np.all(t <= value + 2 * 0.01)
    if evader == "optimal":
        assert np.all(np.abs(t - value) <= 0.01 * value)


@pytest.mark.slow
def test_pure_pursuit_regret_against_the_optimal_evader():
    starts = starts_around_the_circle(12, seed=4)
    value = game_value(starts[:, 0], starts[:, 1])
    regret = run_grid(PurePursuitPursuer, OptimalEvader, starts) - value
    assert np.all(regret > -0.02) and regret.mean() > 0.2


@pytest.mark.slow
def test_other_parameters_feedback_vs_optimal():
    params = GameParams(v_pursuer=1.0, v_evader=0.3, b=0.5, l=1.0)
    starts = starts_around_the_circle(25, seed=9) * 1.2
    value = game_value(starts[:, 0], starts[:, 1], params)
    t = run_grid(FeedbackPursuer, OptimalEvader, starts, params=params)
    assert np.all(np.abs(t - value) <= 0.01 * value + 0.02)


class _TwoSegmentEvader(StraightLineEvader):
    """Heading h1 (world) until t1, then h2: a family richer than the straight lines."""

    def __init__(self, h1, t1, h2):
        super().__init__(h1)
        self.t1, self.h2 = t1, h2

    def act(self, observation):
        if observation["time"] >= self.t1:
            self.heading = self.h2
        return super().act(observation)


@pytest.mark.slow
@pytest.mark.parametrize("start", [(1.08, 0.0), (-0.89, 0.856), (2.5, 1.0), (0.3, 3.5)])
def test_no_scripted_deviation_beats_the_value_against_the_feedback_law(start):
    # The value is an upper bound on what any evader gets against Theorem 1's law (up to 2 dt): try the
    # straight lines and random two-segment paths around the optimal heading.
    value = float(game_value(*start))
    rng = np.random.default_rng(0)
    best = 0.0
    for h in np.linspace(-np.pi, np.pi, 72, endpoint=False):
        best = max(best, simulate(FeedbackPursuer(), StraightLineEvader(h), start, seed=0).capture_time)
    for _ in range(150):
        ev = _TwoSegmentEvader(rng.uniform(-np.pi, np.pi), rng.uniform(0, 2.0), rng.uniform(-np.pi, np.pi))
        best = max(best, simulate(FeedbackPursuer(), ev, start, seed=0).capture_time)
    assert best <= value + 0.02
    assert best >= value - 0.1  # and the straight lines come close to it (the optimal paths are straight)
