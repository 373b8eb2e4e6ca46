"""Scripted evaders: straight-line, Isaacs-optimal, unpredictable (random) and adversarial scripts.

Every evader returns its velocity in the reduced frame of the current step (x right of the pursuer, y along
its heading), with norm <= Ve; the simulator holds it constant in the world frame over the step.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from policies.base import PolicyBase
from pursuit_env.game import partition
from pursuit_env.game.kinematics import (
    reduced_vector_to_world,
    wheel_speeds_to_twist,
    world_vector_to_reduced,
)
from pursuit_env.game.value import optimal_evader_direction
from pursuit_env.params import GameParams


class StraightLineEvader(PolicyBase):
    """Runs at full speed along a fixed world heading (radians, CCW from world +x)."""

    def __init__(self, heading: float = 0.0) -> None:
        if not np.isfinite(heading):
            raise ValueError(f"StraightLineEvader: heading must be finite, got {heading!r}")
        self.heading = float(heading)

    def act(self, observation: dict[str, Any]) -> np.ndarray:
        v = self.params.v_evader * np.array([np.cos(self.heading), np.sin(self.heading)])
        return world_vector_to_reduced(observation["pursuer_pose"][2], v)

    def __repr__(self) -> str:
        return f"StraightLineEvader(heading={self.heading:g})"


class OptimalEvader(PolicyBase):
    """Isaacs' optimal evader: full speed along the gradient of the game value in the reduced space.

    Along an optimal path this is a straight line in the world frame. On the dispersal surface (y = 0) it
    waits (zero velocity) until it sees which way the pursuer turns, then runs the other way: the optimal
    reply to that turn. It replans every step; in R_R the previous world heading warm-starts the search
    (along an optimal path it does not change).
    """

    def __init__(self, use_table: bool = True) -> None:
        self.use_table = use_table

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float) -> None:
        super().reset(params, rng, dt)
        self._last_world: np.ndarray | None = None

    def act(self, observation: dict[str, Any]) -> np.ndarray:
        q = np.asarray(observation["reduced_state"], dtype=float)
        theta = observation["pursuer_pose"][2]
        back = None
        if q[1] == 0.0:
            nu, omega = wheel_speeds_to_twist(observation["last_wheel_speeds"], self.params.b)
            if omega == 0.0:
                return np.zeros(2)
            # Clockwise turn with the evader on the right means the pursuer brings its front to bear.
            back = bool(np.sign(omega) == np.sign(q[0]))
        folded, sx, sy = partition.fold_to_first_quadrant(q)
        if (
            np.arctan2(folded[0], folded[1]) < self.params.omega_max * self.dt
            and folded[1] >= self.params.y_c
        ):
            # Within one step of the universal surface: the pursuer re-centres this step (sliding mode),
            # so the best escape is the US's own, atan(b/y) off the line of sight.
            psi = np.arctan2(self.params.b, np.hypot(*folded))
            self._last_world = None
            return self.params.v_evader * np.array([sx * np.sin(psi), sy * np.cos(psi)])
        guess = None
        if self._last_world is not None:
            guess = world_vector_to_reduced(theta, self._last_world)
            nu, omega = wheel_speeds_to_twist(observation["last_wheel_speeds"], self.params.b)
            turning = nu == 0.0 and abs(abs(omega) - self.params.omega_max) < 1e-12
            if turning and partition.classify(q, self.params) == partition.REGION_ROTATE:
                # The pursuer keeps rotating in place: the optimal straight world path is unchanged.
                return self.params.v_evader * guess
            guess = guess[None]
        d = optimal_evader_direction(q[None], self.params, back_side=back, guess=guess, use_table=self.use_table)[0]
        self._last_world = reduced_vector_to_world(theta, d)
        return self.params.v_evader * d


class RandomEvader(PolicyBase):
    """An unpredictable evader: piecewise-constant random world headings and speeds from the env's RNG.

    Each segment lasts U(min_duration, max_duration) s, with a uniform heading and a speed of
    U(min_speed_fraction, 1) * Ve.
    """

    def __init__(self, min_duration: float = 0.3, max_duration: float = 1.5, min_speed_fraction: float = 0.3):
        if not (0 < min_duration <= max_duration):
            raise ValueError("RandomEvader: need 0 < min_duration <= max_duration")
        if not (0 <= min_speed_fraction <= 1):
            raise ValueError("RandomEvader: min_speed_fraction must lie in [0, 1]")
        self.min_duration = min_duration
        self.max_duration = max_duration
        self.min_speed_fraction = min_speed_fraction

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float) -> None:
        super().reset(params, rng, dt)
        self._until = -1.0
        self._velocity = np.zeros(2)

    def act(self, observation: dict[str, Any]) -> np.ndarray:
        t = float(observation["time"])
        if t >= self._until:
            self._until = t + self.rng.uniform(self.min_duration, self.max_duration)
            heading = self.rng.uniform(-np.pi, np.pi)
            speed = self.params.v_evader * self.rng.uniform(self.min_speed_fraction, 1.0)
            self._velocity = speed * np.array([np.cos(heading), np.sin(heading)])
        return world_vector_to_reduced(observation["pursuer_pose"][2], self._velocity)


class DispersalJukeEvader(PolicyBase):
    """Adversarial script against the dispersal surface (DS, y = 0) and Lemma 4.

    It runs tangentially (maximal bearing rate V_e/r, Eq. 34) against the pursuer's turn so that the
    pursuer needs as much rotation as possible, and whenever the pursuer drives straight it cuts back
    across the line of sight towards the DS, hoping to make it reverse its turn.
    """

    def act(self, observation: dict[str, Any]) -> np.ndarray:
        x, y = np.asarray(observation["reduced_state"], dtype=float)
        r = np.hypot(x, y)
        _, omega = wheel_speeds_to_twist(observation["last_wheel_speeds"], self.params.b)
        radial = np.array([x, y]) / r
        tangent = np.array([radial[1], -radial[0]])  # d(phi) > 0 direction (clockwise seen from above)
        if omega != 0:
            # The pursuer's turn moves phi by -omega... push phi the other way.
            direction = tangent if omega < 0 else -tangent
        else:
            toward_ds = -np.sign(y) if y != 0 else 1.0
            direction = np.array([0.0, toward_ds]) + 0.5 * radial
            direction /= np.linalg.norm(direction)
        return self.params.v_evader * direction


class UniversalJukeEvader(PolicyBase):
    """Adversarial script against the universal surface (US): jukes left and right across the line of
    sight every ``period`` seconds while running away at ``angle`` off it, so that the sliding-mode law
    must keep re-centring; far from the axis it plays the optimal evader."""

    def __init__(self, period: float = 0.4, angle: float = 1.0) -> None:
        if not (period > 0 and 0 < angle < np.pi):
            raise ValueError("UniversalJukeEvader: need period > 0 and 0 < angle < pi")
        self.period = period
        self.angle = angle

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float) -> None:
        super().reset(params, rng, dt)
        self._optimal = OptimalEvader()
        self._optimal.reset(params, rng, dt)

    def act(self, observation: dict[str, Any]) -> np.ndarray:
        q = np.asarray(observation["reduced_state"], dtype=float)
        folded, _, sy = partition.fold_to_first_quadrant(q)
        if np.arctan2(folded[0], folded[1]) > 0.35:
            return self._optimal.act(observation)
        side = 1.0 if int(observation["time"] / self.period) % 2 == 0 else -1.0
        return self.params.v_evader * np.array([side * np.sin(self.angle), sy * np.cos(self.angle)])


class BarrierHuggerEvader(PolicyBase):
    """Adversarial script against the barrier: from near the capture circle it runs along the circle's
    tangent away from the pursuer's heading, trying to stay outside the usable part (|phi| > S) where the
    pursuer cannot capture without turning; farther out it runs straight away from the pursuer."""

    def act(self, observation: dict[str, Any]) -> np.ndarray:
        x, y = np.asarray(observation["reduced_state"], dtype=float)
        r = np.hypot(x, y)
        radial = np.array([x, y]) / r
        side = 1.0 if x >= 0 else -1.0
        tangent = side * np.array([radial[1], -radial[0]])
        w = np.clip((r - self.params.l) / self.params.l, 0.0, 1.0)
        direction = (1 - w) * tangent + w * radial
        return self.params.v_evader * direction / np.linalg.norm(direction)


class UnpredictableEvader(PolicyBase):
    """The paper's "unpredictable" evader (Secs. 6.2-6.3): it mostly flees well but not optimally.

    It follows the optimal evader's heading rotated by a random angle N(0, ``spread``) that is redrawn
    every U(min_duration, max_duration) seconds, at full speed. Its capture times fall a little below the
    game value, as the paper's do (3.46 s and 3.42 s).
    """

    def __init__(self, spread: float = 0.5, min_duration: float = 0.2, max_duration: float = 0.8) -> None:
        if not (spread >= 0 and 0 < min_duration <= max_duration):
            raise ValueError("UnpredictableEvader: need spread >= 0 and 0 < min_duration <= max_duration")
        self.spread = spread
        self.min_duration = min_duration
        self.max_duration = max_duration

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float) -> None:
        super().reset(params, rng, dt)
        self._optimal = OptimalEvader()
        self._optimal.reset(params, rng, dt)
        self._until = -1.0
        self._angle = 0.0

    def act(self, observation: dict[str, Any]) -> np.ndarray:
        t = float(observation["time"])
        if t >= self._until:
            self._until = t + self.rng.uniform(self.min_duration, self.max_duration)
            self._angle = self.rng.normal(0.0, self.spread)
        v = self._optimal.act(observation)
        c, s = np.cos(self._angle), np.sin(self._angle)
        out = np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])
        return out if np.any(v) else v
