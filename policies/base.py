"""The policy interface shared by the simulator, the envs and the benchmarks (docs/conventions.md)."""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from pursuit_env.params import GameParams


@runtime_checkable
class PursuerPolicy(Protocol):
    """A pursuer: consumes an observation of kind ``observation_kind`` and returns wheel speeds (u1, u2)."""

    observation_kind: str

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float) -> None: ...

    def act(self, observation: Any) -> np.ndarray: ...


@runtime_checkable
class EvaderPolicy(Protocol):
    """An evader: consumes the observation dict and returns a reduced-frame velocity with norm <= Ve."""

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float) -> None: ...

    def act(self, observation: dict[str, Any]) -> np.ndarray: ...


class PolicyBase:
    """Stores the parameters, RNG and time step given at reset."""

    params: GameParams
    rng: np.random.Generator
    dt: float

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float) -> None:
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"{type(self).__name__}.reset needs a numpy Generator, got {type(rng).__name__}")
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"{type(self).__name__}.reset: dt must be positive and finite, got {dt!r}")
        self.params = params
        self.rng = rng
        self.dt = float(dt)

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"
