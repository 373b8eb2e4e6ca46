"""The fixed opponents of training and evaluation: pursuers (with cached open-loop plans) and evaders."""

from __future__ import annotations

from typing import Any

import numpy as np

from policies.pursuers import OpenLoopPursuer
from policies.registry import make_evader, make_pursuer
from pursuit_env.params import GameParams

PURSUER_CHOICES = ("feedback", "visual-conventional", "visual-omni", "open-loop", "pure-pursuit")


# --- opponents ----------------------------------------------------------------------------------------------


def plan_key(start: Any, params: GameParams, dt: float) -> tuple:
    """Cache key of an open-loop plan: the start (rounded to 1e-9 m), the parameters and dt."""
    x, y = (round(float(v), 9) for v in np.asarray(start, dtype=float))
    return (x, y, params.v_pursuer, params.v_evader, params.b, params.l, round(float(dt), 12))


class CachedOpenLoopPursuer(OpenLoopPursuer):
    """`OpenLoopPursuer` (Sec. 6.1) whose plans are memoized by start: planning costs ~1 s of OptimalEvader
    searches, the replay microseconds. The plan does not depend on the seed off the dispersal surface."""

    def __init__(self, cache: dict[tuple, np.ndarray] | None = None) -> None:
        self.cache: dict[tuple, np.ndarray] = {} if cache is None else cache

    def act(self, observation: np.ndarray) -> np.ndarray:
        if self._plan is None:
            key = plan_key(observation, self.params, self.dt)
            if key in self.cache:
                self._plan = self.cache[key]
            else:
                out = super().act(observation)
                self.cache[key] = self._plan
                return out
        return super().act(observation)

    def __repr__(self) -> str:
        return f"CachedOpenLoopPursuer({len(self.cache)} plans)"


def open_loop_plans(starts: np.ndarray, params: GameParams, dt: float) -> dict[tuple, np.ndarray]:
    """Precompute the open-loop plans of ``starts`` (N, 2), to share with every training env."""
    pursuer = CachedOpenLoopPursuer()
    for start in np.atleast_2d(starts):
        pursuer.reset(params, np.random.default_rng(0), dt)
        pursuer.act(np.asarray(start, dtype=float))
    return pursuer.cache


def build_pursuer(spec: str, plan_cache: dict[tuple, np.ndarray] | None = None, trust_model: bool = False) -> Any:
    """A fixed pursuer by name (PURSUER_CHOICES or model:PATH); open-loop plans are cached."""
    name = spec.partition(":")[0]
    if name not in PURSUER_CHOICES and name != "model":
        raise ValueError(f"pursuer must be one of {PURSUER_CHOICES} or model:PATH, got {spec!r}")
    if name == "open-loop":
        return CachedOpenLoopPursuer(plan_cache)
    if name.startswith("visual"):
        try:
            return make_pursuer(spec)
        except ImportError as err:
            raise ValueError(
                f"pursuer {spec!r} needs policies.visual.VisualPursuer, which is not importable ({err}); "
                "choose feedback, open-loop or pure-pursuit"
            ) from err
    return make_pursuer(spec, trust_model=trust_model)


def build_evader(spec: str, trust_model: bool = False) -> Any:
    """A fixed evader by registry spec (optimal, random, ..., model:PATH)."""
    return make_evader(spec, trust_model=trust_model)


__all__ = ["PURSUER_CHOICES", "CachedOpenLoopPursuer", "build_evader", "build_pursuer", "open_loop_plans", "plan_key"]
