"""Scripted pursuers: the Theorem 1 feedback law and the paper's baselines (Sec. 6.1)."""

from __future__ import annotations

import numpy as np

from policies.base import PolicyBase
from pursuit_env.game.kinematics import twist_to_wheel_speeds
from pursuit_env.game.law import feedback_control
from pursuit_env.params import GameParams


class FeedbackPursuer(PolicyBase):
    """Theorem 1 applied to the true reduced state (the paper's optimal feedback law, Table 1).

    On the dispersal surface it draws the side (front/back) from the env's RNG each step (Sec. 3's
    instantaneous mixed strategy).
    """

    observation_kind = "state"

    def act(self, observation: np.ndarray) -> np.ndarray:
        q = np.asarray(observation, dtype=float)
        sign = 1.0
        if q[1] == 0.0:
            sign = 1.0 if self.rng.random() < 0.5 else -1.0
        return np.array(feedback_control(float(q[0]), float(q[1]), self.params, self.dt, sign))


class OpenLoopPursuer(PolicyBase):
    """Sec. 6.1's baseline: plan the optimal controls once, for the initial state against an optimal
    evader, then replay them with no feedback (after the plan ends it keeps its last control)."""

    observation_kind = "state"

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float) -> None:
        super().reset(params, rng, dt)
        self._plan: np.ndarray | None = None
        self._step = 0

    def act(self, observation: np.ndarray) -> np.ndarray:
        if self._plan is None:
            from policies.evaders import OptimalEvader
            from pursuit_env.envs.simulate import simulate

            start = np.asarray(observation, dtype=float)
            seed = int(self.rng.integers(2**63))
            episode = simulate(
                FeedbackPursuer(),
                OptimalEvader(),
                start,
                params=self.params,
                dt=self.dt,
                seed=seed,
                max_time=60.0,
            )
            self._plan = episode.wheel_speeds
        k = min(self._step, len(self._plan) - 1)
        self._step += 1
        return self._plan[k].copy()


class PurePursuitPursuer(PolicyBase):
    """The leader-follower baseline: turn towards the evader (proportional, gain ``gain`` 1/s) and drive
    forward with what Eq. 3 leaves. It never drives backward and knows nothing of the partition."""

    observation_kind = "state"

    def __init__(self, gain: float = 3.0) -> None:
        if not (np.isfinite(gain) and gain > 0):
            raise ValueError(f"PurePursuitPursuer: gain must be positive, got {gain!r}")
        self.gain = float(gain)

    def act(self, observation: np.ndarray) -> np.ndarray:
        x, y = np.asarray(observation, dtype=float)
        phi = np.arctan2(x, y)
        omega = -np.clip(self.gain * phi, -self.params.omega_max, self.params.omega_max)
        nu = self.params.v_pursuer - self.params.b * abs(omega)
        return twist_to_wheel_speeds(nu, omega, self.params.b)
