"""Start distributions: the annulus of the env, a training start pool, the held-out evaluation starts."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from pursuit_env.envs import spaces as sp
from pursuit_env.experiments.training.config import TrainConfig
from pursuit_env.params import GameParams

# --- start distributions --------------------------------------------------------------------------------------


def sample_starts(n: int, params: GameParams, start_radius_max: float, rng: np.random.Generator) -> np.ndarray:
    """n reduced-space starts, uniform in area over the annulus 1.05 l <= r <= start_radius_max (the env's)."""
    r0 = sp.START_RADIUS_FACTOR * params.l
    r = np.sqrt(rng.uniform(r0 * r0, start_radius_max**2, n))
    phi = rng.uniform(-np.pi, np.pi, n)
    return np.stack([r * np.sin(phi), r * np.cos(phi)], axis=-1)


def training_starts(cfg: TrainConfig) -> np.ndarray | None:
    """The start pool of ``cfg`` (None for the continuous annulus)."""
    if cfg.start_pool == 0:
        return None
    return sample_starts(cfg.start_pool, cfg.params, cfg.start_radius_max, np.random.default_rng([cfg.seed, 1]))


def evaluation_starts(cfg: TrainConfig) -> np.ndarray:
    """The held-out evaluation starts of ``cfg`` (independent of the training seed)."""
    return sample_starts(cfg.n_eval_starts, cfg.params, cfg.start_radius_max, np.random.default_rng(cfg.eval_seed))


class StartPool(gym.Wrapper):
    """Starts every episode from a start drawn uniformly from ``pool`` (N, 2), unless options give one."""

    def __init__(self, env: gym.Env, pool: np.ndarray, seed: int | None = None) -> None:
        super().__init__(env)
        self.pool = np.asarray(pool, dtype=float)
        self._rng = np.random.default_rng(seed)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict]:
        if seed is not None:
            self._rng = np.random.default_rng([seed, 2])
        options = dict(options or {})
        if options.get("start") is None:
            options["start"] = self.pool[self._rng.integers(len(self.pool))]
        return self.env.reset(seed=seed, options=options)


__all__ = ["StartPool", "evaluation_starts", "sample_starts", "training_starts"]
