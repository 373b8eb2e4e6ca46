"""Potential-based reward shaping of the envs (Ng, Harada & Russell 1999): r' = r + Phi(s') - Phi(s) for the evader,
minus that for the pursuer (the game stays zero-sum).

Two potentials of the evader's state, both functions of the reduced state only:

* ``shaping=w`` (a float > 0): distance, Phi = w r / Vp (the time the pursuer needs to close the gap at full
  speed), the envs' original shaping;
* ``shaping="value"``: the game value, Phi = V(s) (`game_value`, fast path). The pursuer's reward per step is
  then -dt + V(s) - V(s'): zero along optimal play (the value falls by dt per step), negative by exactly the
  time lost to a mistake, so a learner is told at once what each step cost. Capture is V = 0.

With the undiscounted sum both leave the optimal policies unchanged (the shaping telescopes to Phi(s_T) -
Phi(s_0)); with a discount gamma < 1 the exact invariant form is gamma Phi(s') - Phi(s), which RL libraries do
not apply themselves, so a discounted learner sees a (small, for gamma near 1) bias.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from pursuit_env.game.value import game_value
from pursuit_env.params import GameParams, real_number

SHAPING_KINDS = ("none", "distance", "value")


@dataclass(frozen=True)
class Shaping:
    """The env's shaping: ``kind`` in SHAPING_KINDS and the distance shaping's ``weight``."""

    kind: str = "none"
    weight: float = 0.0

    @classmethod
    def of(cls, shaping: Any, params: GameParams) -> Shaping:
        """From the envs' ``shaping`` argument: 0 (none), a positive weight (distance) or "value"."""
        if isinstance(shaping, Shaping):
            return shaping
        if isinstance(shaping, str):
            if shaping != "value":
                raise ValueError(f"shaping must be a non-negative weight or 'value', got {shaping!r}")
            if not params.closed_form_value:
                raise ValueError(
                    f"shaping='value' needs the game value, which is defined for these parameters only where "
                    f"GameParams.closed_form_value holds (Ve/Vp = {params.rho_v:.3g} is too fast here)"
                )
            return cls("value", 1.0)
        weight = real_number(shaping, "shaping", ValueError)
        if not (math.isfinite(weight) and weight >= 0):
            raise ValueError(f"shaping must be a non-negative finite weight or 'value', got {shaping!r}")
        return cls("distance", weight) if weight > 0 else cls()

    @property
    def active(self) -> bool:
        return self.kind != "none"

    def state_term(self, x: float, y: float, params: GameParams) -> float:
        """What Phi is made of at one reduced state (x, y): its distance r (distance shaping) or V (value)."""
        if self.kind == "distance":
            return math.hypot(x, y)
        if self.kind == "value":
            return float(game_value(x, y, params, method="fast"))
        return 0.0

    def state_terms(self, q: np.ndarray, params: GameParams, r: np.ndarray | None = None) -> np.ndarray:
        """`state_term` of N reduced states (N, 2); ``r`` is their distance if the caller has it."""
        if self.kind == "distance":
            return np.hypot(q[:, 0], q[:, 1]) if r is None else r
        if self.kind == "value":
            return game_value(q[:, 0], q[:, 1], params, method="fast")
        return np.zeros(len(q))

    def bonus(self, before: Any, after: Any, params: GameParams) -> Any:
        """The evader's shaping term Phi(s') - Phi(s) from the state terms before and after the step."""
        if self.kind == "distance":
            return self.weight * (after - before) / params.v_pursuer
        return after - before


__all__ = ["SHAPING_KINDS", "Shaping"]
