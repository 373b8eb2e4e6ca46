"""Game parameters of the DDR pursuer vs omnidirectional evader game (paper Sec. 2)."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np


def real_number(value: Any, name: str, error: type[Exception] = TypeError) -> float:
    """``value`` as a float if it is a real number (Python or numpy, not a bool), else ``error`` naming it."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise error(f"{name} must be a real number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class GameParams:
    """The paper's Vp, Ve, b and l (Sec. 2); defaults are the Sec. 6 values.

    Every set with 0 < Ve < Vp and l >= b is accepted (the game and the feedback law are defined for it), but
    the game value by the method of characteristics (``pursuit_env.game.value``, Theorem 1's structure) covers
    only the sets where ``closed_form_value`` is True:

        rho_v^2 (1 + rho_v^2 rho_d^2) < 1     (with b = l: Ve/Vp < 0.786),

    equivalently ``sliding_limit`` < ``y_c``: the universal surface's sliding mode closes the distance all the
    way from y_c, the tributary angle atan(rho_v rho_d) is below S, the barrier ends (Lemma 1 point) before it
    reaches the y-axis (Lemma 5). Outside it the structure of the characteristics changes and ``game_value``
    refuses with an error naming the condition (docs/value.md has the evidence).

    Attributes:
        v_pursuer: maximal wheel speed Vp of the DDR (m/s); also its top translational speed.
        v_evader: maximal speed Ve of the omnidirectional evader (m/s), 0 < Ve < Vp.
        b: half the distance between the DDR's wheels (m).
        l: capture distance (m), l >= b (Sec. 2: otherwise capture would be inside the robot).
    """

    v_pursuer: float = 1.0
    v_evader: float = 0.5
    b: float = 1.0
    l: float = 1.0

    def __post_init__(self) -> None:
        for name in ("v_pursuer", "v_evader", "b", "l"):
            value = real_number(getattr(self, name), f"GameParams.{name}")
            object.__setattr__(self, name, value)  # numpy scalars are stored as floats
            if not math.isfinite(value):
                raise ValueError(f"GameParams.{name} must be finite, got {value!r}")
            if value <= 0:
                raise ValueError(f"GameParams.{name} must be positive, got {value!r}")
        if self.v_evader >= self.v_pursuer:
            raise ValueError(
                f"GameParams.v_evader must be below v_pursuer (the DDR is the faster player), "
                f"got v_evader={self.v_evader} >= v_pursuer={self.v_pursuer}"
            )
        if self.l < self.b:
            raise ValueError(
                f"GameParams.l must be at least b (capture distance outside the robot), "
                f"got l={self.l} < b={self.b}"
            )

    @property
    def rho_v(self) -> float:
        """Speed ratio rho_v = Ve/Vp (Sec. 2)."""
        return self.v_evader / self.v_pursuer

    @property
    def rho_d(self) -> float:
        """Distance ratio rho_d = b/l (Sec. 2)."""
        return self.b / self.l

    @property
    def S(self) -> float:
        """Angle of the boundary of the usable part, S = acos(rho_v) (Lemma 5, Theorem 2)."""
        return math.acos(self.rho_v)

    @property
    def omega_max(self) -> float:
        """Rotation rate in place, Vp/b (Eqs. 3 and 35)."""
        return self.v_pursuer / self.b

    @property
    def y_c(self) -> float:
        """Start of the universal surface on the y-axis, y_c = l/rho_v (Sec. 3)."""
        return self.l / self.rho_v

    @property
    def tributary_angle(self) -> float:
        """Usable-part angle s* = atan(rho_v*rho_d) below which straight paths reach (0, y_c) (Lemma 8)."""
        return math.atan(self.rho_v * self.rho_d)

    @property
    def barrier_end_retro_time(self) -> float:
        """Retro-time at which the barrier ends, tau = b cos S / (Vp sin S) (Lemma 5)."""
        return self.b * math.cos(self.S) / (self.v_pursuer * math.sin(self.S))

    @property
    def lemma1_point(self) -> tuple[float, float]:
        """The state where the transition surface meets the barrier (Lemma 1, Eq. 6)."""
        S, vp, ve, b, l = self.S, self.v_pursuer, self.v_evader, self.b, self.l
        x = -b * ve * math.cos(S) / vp + l * math.sin(S)
        y = -b * ve * math.cos(S) ** 2 / (vp * math.sin(S)) + b * math.cos(S) / math.sin(S) + l * math.cos(S)
        return x, y

    @property
    def phi_ts(self) -> float:
        """Bearing phi_TS = atan(x/y) of the Lemma 1 point, the TS's upper bound in phi (Lemma 1)."""
        x, y = self.lemma1_point
        return math.atan2(x, y)

    @property
    def sliding_limit(self) -> float:
        """y* = b Ve / sqrt(Vp^2 - Ve^2): on the y-axis the universal surface's sliding mode closes in only for y > y*.

        Holding the evader dead ahead (x = 0) against its best escape, atan(b/y) off the line of sight, the
        distance falls at Vp - Ve sqrt(1 + b^2/y^2), positive exactly for y > y* (docs/value.md).
        """
        return self.b * self.v_evader / math.sqrt((self.v_pursuer - self.v_evader) * (self.v_pursuer + self.v_evader))

    @property
    def closed_form_value(self) -> bool:
        """Whether the characteristics value covers these parameters: y* = ``sliding_limit`` < ``y_c``.

        Equivalent to rho_v^2 (1 + rho_v^2 rho_d^2) < 1, to atan(rho_v rho_d) < S (Lemma 8's tributary angle
        below the BUP's) and to the Lemma 1 point lying right of the y-axis (the barrier ends before it reaches
        the axis; Lemma 5's condition for the barrier to cross the y-axis fails).
        """
        return self.sliding_limit < self.y_c
