"""Potential-based shaping: distance (a weight) and the game value (shaping="value"), in every env."""

from __future__ import annotations

import numpy as np
import pytest

from policies import FeedbackPursuer, OptimalEvader, RandomEvader
from policies.batched import BatchFeedbackPursuer
from pursuit_env import GameParams, game_value
from pursuit_env.envs import parallel_env
from pursuit_env.envs.shaping import Shaping
from pursuit_env.envs.single_agent import EvaderEnv, PursuerEnv
from pursuit_env.envs.vector import EvaderVectorEnv


def _value(q) -> float:
    return float(game_value(q[0], q[1], method="fast"))


def test_value_shaping_telescopes_and_is_near_zero_along_optimal_play() -> None:
    """Feedback law vs the optimal evader: the pursuer's shaped return is -T + V(s0) - V(s_T), and each step's
    reward -dt + V(s) - V(s') is ~0 (the value falls by dt per step along optimal play)."""
    start = (1.07, 1.97)
    env = PursuerEnv(OptimalEvader(), start=start, shaping="value")
    _, info = env.reset(seed=0)
    law = FeedbackPursuer()
    law.reset(env.params, env.world.p_rng, env.world.dt)
    rewards, done = [], False
    while not done:
        _, r, term, trunc, info = env.step(law.act(info["reduced_state"]))
        rewards.append(r)
        done = term or trunc
    assert term
    total = sum(rewards)
    assert total == pytest.approx(-info["capture_time"] + _value(start) - 0.0, abs=1e-9)
    assert abs(total) < 0.02  # regret of the law within 2 dt
    assert max(abs(r) for r in rewards) < 5e-3  # no step loses more than half a step


def test_value_shaping_punishes_a_wasted_step_by_the_time_it_loses() -> None:
    """Driving away from an evader ahead loses about 2 dt per step (V grows by dt instead of falling)."""
    env = PursuerEnv(RandomEvader(), start=(0.0, 3.0), shaping="value")
    env.reset(seed=0)
    _, r, *_ = env.step(np.array([-1.0, -1.0]))
    assert r == pytest.approx(-2 * 0.01, abs=0.006)


def test_the_parallel_env_is_zero_sum_with_value_shaping() -> None:
    env = parallel_env(pursuer_obs="state", start=(2.0, 1.0), shaping="value")
    env.reset(seed=1)
    q0 = env.world.q
    _, rewards, *_ = env.step({"pursuer_0": np.array([1.0, -1.0]), "evader_0": np.array([0.3, 0.9])})
    assert rewards["pursuer_0"] == -rewards["evader_0"]
    assert rewards["evader_0"] == pytest.approx(0.01 + _value(env.world.q) - _value(q0), abs=1e-12)


def test_the_vector_env_shapes_as_the_single_env() -> None:
    start = (1.5, 2.5)
    venv = EvaderVectorEnv(3, BatchFeedbackPursuer, start=start, shaping="value")
    single = EvaderEnv(FeedbackPursuer, start=start, shaping="value")
    venv.reset(seed=0)
    single.reset(seed=0)
    action = np.array([0.6, 0.8])
    for _ in range(120):
        _, vr, vterm, _, _ = venv.step(np.tile(action, (3, 1)))
        _, sr, sterm, strunc, _ = single.step(action)
        assert vr[0] == pytest.approx(sr, abs=1e-9)
        if sterm or strunc:
            break


def test_distance_shaping_is_unchanged() -> None:
    env = PursuerEnv(RandomEvader(), start=(0.0, 3.0), shaping=2.0)
    env.reset(seed=0)
    r0 = env.world.distance()
    _, r, *_ = env.step(np.array([1.0, 1.0]))
    assert r == pytest.approx(-(0.01 + 2.0 * (env.world.distance() - r0) / 1.0), abs=1e-12)


@pytest.mark.parametrize("bad", [-1.0, float("nan"), "distance", "Value", [1.0], True])
def test_bad_shaping_values_are_refused(bad) -> None:
    with pytest.raises(ValueError, match="shaping"):
        Shaping.of(bad, GameParams())
    with pytest.raises(ValueError, match="shaping"):
        parallel_env(pursuer_obs="state", shaping=bad)


def test_value_shaping_needs_the_value_to_exist() -> None:
    fast = GameParams(v_evader=0.9)
    with pytest.raises(ValueError, match="closed_form_value"):
        EvaderVectorEnv(2, BatchFeedbackPursuer, params=fast, shaping="value")
    assert Shaping.of(0, GameParams()).kind == "none" and Shaping.of(np.float32(0.5), GameParams()).weight == 0.5
