"""Batched policies: fixed opponents of N games at once, for the native vector env (`envs.vector.BatchPolicy`).

Each acts on the arrays of `pursuit_env.game.engine.BatchGame` and draws from the Generator the env hands it at
reset, so the vector env's one stream stays reproducible.
"""

from __future__ import annotations

import numpy as np

from pursuit_env.game import partition
from pursuit_env.game.engine import BatchGame
from pursuit_env.game.kinematics import reduced_vector_to_world, wheel_speeds_to_twist, world_vector_to_reduced
from pursuit_env.game.law import feedback_wheel_speeds
from pursuit_env.game.value import check_domain, optimal_evader_direction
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


class BatchOptimalEvader:
    """`OptimalEvader` on N games, step for step: full speed along the value's gradient
    (`optimal_evader_direction`), with the scalar policy's rules on arrays.

    Per game, as ``OptimalEvader.act``: on the dispersal surface (y = 0) it waits while the pursuer does not
    turn, then takes the side the turn reveals; within one step of the universal surface it runs atan(b/r)
    off the line of sight; while the pursuer rotates in place at full rate in R_R it holds its world
    heading; elsewhere it replans, the previous world heading warm-starting the R_R search. It draws no
    random numbers.
    """

    def __init__(self, use_table: bool = True) -> None:
        self.use_table = use_table

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float, num_games: int) -> None:
        check_domain(params, "BatchOptimalEvader")
        self.params, self.rng, self.dt, self.num_games = params, rng, float(dt), int(num_games)
        self.last_world = np.zeros((self.num_games, 2))
        self.has_last = np.zeros(self.num_games, dtype=bool)

    def reset_games(self, idx: np.ndarray) -> None:
        self.has_last[idx] = False
        self.last_world[idx] = 0.0

    def act(self, games: BatchGame) -> np.ndarray:
        p = self.params
        q, theta = games.q, games.pose[:, 2]
        n = len(q)
        out = np.zeros((n, 2))
        nu, omega = wheel_speeds_to_twist(games.last_u, p.b)
        on_ds = q[:, 1] == 0.0
        wait = on_ds & (omega == 0.0)  # zero velocity; the previous heading is kept
        back = on_ds & (np.sign(omega) == np.sign(q[:, 0]))
        folded, sx, sy = partition.fold_to_first_quadrant(q)
        near_us = ~wait & (np.arctan2(folded[:, 0], folded[:, 1]) < p.omega_max * self.dt) & (folded[:, 1] >= p.y_c)
        if np.any(near_us):
            psi = np.arctan2(p.b, np.hypot(folded[near_us, 0], folded[near_us, 1]))
            out[near_us] = p.v_evader * np.stack([sx[near_us] * np.sin(psi), sy[near_us] * np.cos(psi)], axis=-1)
            self.has_last[near_us] = False
        rest = ~(wait | near_us)
        guessed = rest & self.has_last
        guess = world_vector_to_reduced(theta, self.last_world)
        turning = (nu == 0.0) & (np.abs(np.abs(omega) - p.omega_max) < 1e-12)
        hold = guessed & turning
        if np.any(hold):
            idx = np.flatnonzero(hold)
            idx = idx[partition.classify(q[idx], p) == partition.REGION_ROTATE]
            out[idx] = p.v_evader * guess[idx]
            guessed[idx] = False
            rest[idx] = False
        for rows, g in ((guessed, guess), (rest & ~guessed, None)):
            if not np.any(rows):
                continue
            d = optimal_evader_direction(
                q[rows], p, back_side=back[rows], guess=None if g is None else g[rows], use_table=self.use_table
            )
            self.last_world[rows] = reduced_vector_to_world(theta[rows], d)
            self.has_last[rows] = True
            out[rows] = p.v_evader * d
        return out

    def __repr__(self) -> str:
        return "BatchOptimalEvader()"
