"""The pursuer's wheel odometry: what its wheels really do, and what its encoders report (Eq. 3).

The motors turn the wheels as commanded, and the encoders count that turning, up to a reading error; the ground
may let a wheel slip, so the robot moves less than its wheels turned. The world steps the game with the true
wheel speeds and hands the pursuer the readings: its dead reckoning drifts from the truth.
"""

from __future__ import annotations

import numpy as np

from pursuit_env.sensing.config import OdometryNoise


class Odometry:
    """One episode's wheel odometry: ``wheels(u)`` gives (true wheel speeds, encoder readings) for a command."""

    def __init__(self, noise: OdometryNoise, rng: np.random.Generator) -> None:
        self.noise = noise
        self.rng = rng

    def wheels(self, commanded: tuple[float, float]) -> tuple[tuple[float, float], tuple[float, float]]:
        """(true, read) wheel speeds for one step of the commanded (u1, u2); both exact without noise.

        Draws, in this order when enabled: 2 slips U(0, slip), then 2 encoder errors N(0, encoder_std)."""
        u1, u2 = float(commanded[0]), float(commanded[1])
        if self.noise.is_null:
            return (u1, u2), (u1, u2)
        true = (u1, u2)
        if self.noise.slip > 0:
            s1, s2 = self.rng.uniform(0.0, self.noise.slip, 2).tolist()
            true = (u1 * (1.0 - s1), u2 * (1.0 - s2))
        read = (u1, u2)
        if self.noise.encoder_std > 0:
            e1, e2 = self.rng.normal(0.0, self.noise.encoder_std, 2).tolist()
            read = (u1 * (1.0 + e1), u2 * (1.0 + e2))
        return true, read


__all__ = ["Odometry"]
