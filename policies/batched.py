"""Batched policies: fixed opponents of N games at once, for the native vector env (`envs.vector.BatchPolicy`).

Each acts on the arrays of `pursuit_env.game.engine.BatchGame` and draws from the Generator the env hands it at
reset, so the vector env's one stream stays reproducible.
"""

from __future__ import annotations

import numpy as np

from pursuit_env.game.engine import BatchGame
from pursuit_env.game.kinematics import world_vector_to_reduced
from pursuit_env.game.law import feedback_wheel_speeds
from pursuit_env.params import GameParams


class BatchFeedbackPursuer:
    """`FeedbackPursuer` on N games: Theorem 1 (Table 1) on the true reduced states, one coin flip per game
    on the dispersal surface y = 0 (Sec. 3's instantaneous mixed strategy)."""

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float, num_games: int) -> None:
        self.params, self.rng, self.dt, self.num_games = params, rng, float(dt), int(num_games)

    def reset_games(self, idx: np.ndarray) -> None:
        pass

    def act(self, games: BatchGame) -> np.ndarray:
        q = games.q
        sign: np.ndarray | float = 1.0
        on_ds = q[:, 1] == 0.0
        if np.any(on_ds):
            sign = np.ones(self.num_games)
            sign[on_ds] = np.where(self.rng.random(int(on_ds.sum())) < 0.5, 1.0, -1.0)
        return feedback_wheel_speeds(q, self.params, self.dt, sign, region=games.region)

    def __repr__(self) -> str:
        return "BatchFeedbackPursuer()"


class BatchRandomEvader:
    """`RandomEvader` on N games: piecewise-constant world velocities, each segment U(min_duration,
    max_duration) s long with a uniform heading and a speed of U(min_speed_fraction, 1) * Ve."""

    def __init__(self, min_duration: float = 0.3, max_duration: float = 1.5, min_speed_fraction: float = 0.3):
        if not (0 < min_duration <= max_duration):
            raise ValueError("BatchRandomEvader: need 0 < min_duration <= max_duration")
        if not (0 <= min_speed_fraction <= 1):
            raise ValueError("BatchRandomEvader: min_speed_fraction must lie in [0, 1]")
        self.min_duration = min_duration
        self.max_duration = max_duration
        self.min_speed_fraction = min_speed_fraction

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float, num_games: int) -> None:
        self.params, self.rng = params, rng
        self.until = np.full(num_games, -1.0)
        self.velocity = np.zeros((num_games, 2))

    def reset_games(self, idx: np.ndarray) -> None:
        self.until[idx] = -1.0
        self.velocity[idx] = 0.0

    def act(self, games: BatchGame) -> np.ndarray:
        renew = np.flatnonzero(games.t >= self.until)
        if renew.size:
            n = renew.size
            self.until[renew] = games.t[renew] + self.rng.uniform(self.min_duration, self.max_duration, n)
            heading = self.rng.uniform(-np.pi, np.pi, n)
            speed = self.params.v_evader * self.rng.uniform(self.min_speed_fraction, 1.0, n)
            self.velocity[renew] = speed[:, None] * np.stack([np.cos(heading), np.sin(heading)], axis=-1)
        return world_vector_to_reduced(games.pose[:, 2], self.velocity)

    def __repr__(self) -> str:
        return "BatchRandomEvader()"
