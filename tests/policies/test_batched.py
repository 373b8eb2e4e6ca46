"""policies.batched: the batched optimal evader plays exactly as the scalar OptimalEvader, game by game."""

from __future__ import annotations

import numpy as np
import pytest

from policies.batched import BatchOptimalEvader
from policies.evaders import OptimalEvader
from policies.registry import BATCH_EVADERS, make_batch_evader
from pursuit_env.envs.vector import PursuerVectorEnv
from pursuit_env.game.engine import BatchGame
from pursuit_env.game.law import feedback_wheel_speeds
from pursuit_env.params import GameParams


def _scalar_reply(evader: OptimalEvader, games: BatchGame, i: int) -> np.ndarray:
    obs = {
        "reduced_state": games.q[i].copy(),
        "pursuer_pose": games.pose[i].copy(),
        "last_wheel_speeds": games.last_u[i].copy(),
        "time": float(games.t[i]),
    }
    return evader.act(obs)


def test_batch_optimal_evader_equals_the_scalar_policy_step_for_step() -> None:
    """Pursuers that follow the law, drive at random and rotate in place (the evader's hold rule), with starts on
    the dispersal surface and near the universal surface: every reply equals OptimalEvader's, to the bit."""
    params, dt, n = GameParams(), 0.05, 8
    rng = np.random.default_rng(3)
    starts = np.array([[0.0, 3.0], [2.0, 0.0], [-1.5, -2.0], [0.02, 4.0], [3.0, 1.0], [-0.5, 2.5], [1.2, -1.1], [4, 2]])
    games = BatchGame(n, params, dt, 20.0)
    games.reset_games(np.arange(n), starts)
    batch = BatchOptimalEvader()
    batch.reset(params, rng, dt, n)
    scalar = [OptimalEvader() for _ in range(n)]
    for e in scalar:
        e.reset(params, np.random.default_rng(0), dt)
    for k in range(60):
        mode = (k // 6) % 3
        if mode == 0:
            u = feedback_wheel_speeds(games.q, params, dt)
        elif mode == 1:
            u = rng.uniform(-1.0, 1.0, (n, 2))
        else:
            u = np.tile([-1.0, 1.0], (n, 1))  # rotation in place at the full rate
        v = batch.act(games)
        expected = np.array([_scalar_reply(scalar[i], games, i) for i in range(n)])
        np.testing.assert_array_equal(v, expected, err_msg=f"step {k}")
        _, captured, truncated = games.advance(u, v)
        done = np.flatnonzero(captured | truncated)
        if done.size:
            games.reset_games(done, np.tile([1.0, 3.0], (done.size, 1)))
            batch.reset_games(done)
            for i in done:
                scalar[i].reset(params, np.random.default_rng(0), dt)


def test_batch_optimal_evader_waits_on_the_dispersal_surface_until_the_pursuer_turns() -> None:
    params, dt = GameParams(), 0.05
    games = BatchGame(2, params, dt, 20.0)
    games.reset_games(np.arange(2), np.array([[2.0, 0.0], [-3.0, 0.0]]))
    games.q[:] = [[2.0, 0.0], [-3.0, 0.0]]  # exactly on y = 0 (the reset's rotation leaves a hair of y)
    evader = BatchOptimalEvader()
    evader.reset(params, np.random.default_rng(0), dt, 2)
    np.testing.assert_array_equal(evader.act(games), np.zeros((2, 2)))  # the pursuer has not turned yet
    games.last_u[:] = [[1.0, -1.0], [1.0, -1.0]]  # now it turns clockwise
    scalar = OptimalEvader()
    scalar.reset(params, np.random.default_rng(0), dt)
    v = evader.act(games)
    for i in range(2):
        scalar.reset(params, np.random.default_rng(0), dt)
        np.testing.assert_array_equal(v[i], _scalar_reply(scalar, games, i))
    assert np.allclose(np.hypot(v[:, 0], v[:, 1]), params.v_evader)


def test_batch_optimal_evader_is_registered_and_runs_in_the_vector_env() -> None:
    assert "optimal" in BATCH_EVADERS and isinstance(make_batch_evader("optimal"), BatchOptimalEvader)
    with pytest.raises(ValueError, match="takes no argument"):
        make_batch_evader("optimal:1")
    env = PursuerVectorEnv(4, BatchOptimalEvader, dt=0.05)
    obs, _ = env.reset(seed=1)
    for _ in range(5):
        obs, reward, *_ = env.step(np.ones((4, 2)))
    assert obs.shape == (4, 2) and np.all(np.isfinite(reward))
