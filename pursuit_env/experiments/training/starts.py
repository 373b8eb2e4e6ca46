"""Start distributions: the annulus of the env, a training start pool, a curriculum over start distances, the
held-out evaluation starts."""

from __future__ import annotations

from dataclasses import dataclass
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


@dataclass(frozen=True)
class Curriculum:
    """Starts uniform in area over the annulus r_min <= r <= R(t), whose outer radius R grows linearly from
    ``r0`` at step 0 to ``r1`` at step ``steps`` (all envs' steps together) and stays there.

    ``n_envs`` turns one env's own step count into the run's (a subproc env counts only its own steps).
    """

    r_min: float
    r0: float
    r1: float
    steps: int
    n_envs: int = 1

    def __post_init__(self) -> None:
        if not (self.r_min < self.r0 <= self.r1):
            raise ValueError(
                f"curriculum: need r_min = {self.r_min:g} < r0 <= r1, got r0 = {self.r0!r}, r1 = {self.r1!r}"
            )
        if self.steps < 1 or self.n_envs < 1:
            raise ValueError(f"curriculum: steps and n_envs must be at least 1, got {self.steps!r}, {self.n_envs!r}")

    def radius(self, timesteps: int | float | np.ndarray) -> np.ndarray | float:
        """The outer start radius R after ``timesteps`` training steps."""
        frac = np.clip(np.asarray(timesteps, dtype=float) / self.steps, 0.0, 1.0)
        out = self.r0 + (self.r1 - self.r0) * frac
        return float(out) if out.ndim == 0 else out

    def sample(self, n: int, rng: np.random.Generator, timesteps: int) -> np.ndarray:
        """n reduced-space starts at ``timesteps``, uniform in area over r_min <= r <= R(timesteps)."""
        r_max = float(self.radius(timesteps))
        r = np.sqrt(rng.uniform(self.r_min**2, r_max**2, n))
        phi = rng.uniform(-np.pi, np.pi, n)
        return np.stack([r * np.sin(phi), r * np.cos(phi)], axis=-1)


def parse_curriculum(text: str) -> tuple[float, float, int]:
    """``"r0:r1:steps"`` -> (r0, r1, steps); raises ValueError naming what is wrong."""
    parts = str(text).split(":")
    if len(parts) != 3:
        raise ValueError(f"curriculum must be r0:r1:steps (e.g. 1.5:5:200000), got {text!r}")
    try:
        r0, r1, steps = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError as err:
        raise ValueError(f"curriculum r0:r1:steps needs two numbers and an integer, got {text!r}") from err
    return r0, r1, steps


def curriculum_of(cfg: TrainConfig) -> Curriculum | None:
    """The start curriculum of ``cfg`` (None without one)."""
    if cfg.curriculum is None:
        return None
    r0, r1, steps = cfg.curriculum
    return Curriculum(sp.START_RADIUS_FACTOR * cfg.params.l, float(r0), float(r1), int(steps), cfg.n_envs)


def training_starts(cfg: TrainConfig) -> np.ndarray | Curriculum | None:
    """The start pool of ``cfg``, its `Curriculum`, or None for the continuous annulus."""
    if cfg.curriculum is not None:
        return curriculum_of(cfg)
    if cfg.start_pool == 0:
        return None
    return sample_starts(cfg.start_pool, cfg.params, cfg.start_radius_max, np.random.default_rng([cfg.seed, 1]))


def evaluation_starts(cfg: TrainConfig) -> np.ndarray:
    """The held-out evaluation starts of ``cfg`` (independent of the training seed)."""
    return sample_starts(cfg.n_eval_starts, cfg.params, cfg.start_radius_max, np.random.default_rng(cfg.eval_seed))


class StartPool(gym.Wrapper):
    """Starts every episode from a start drawn uniformly from ``pool`` (N, 2), or from a `Curriculum` at the
    run's step count (this env's steps times the curriculum's ``n_envs``), unless options give one."""

    def __init__(self, env: gym.Env, pool: np.ndarray | Curriculum, seed: int | None = None) -> None:
        super().__init__(env)
        self.curriculum = pool if isinstance(pool, Curriculum) else None
        self.pool = None if self.curriculum is not None else np.asarray(pool, dtype=float)
        self._rng = np.random.default_rng(seed)
        self.steps = 0

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict]:
        self.steps += 1
        return self.env.step(action)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict]:
        if seed is not None:
            self._rng = np.random.default_rng([seed, 2])
        options = dict(options or {})
        if options.get("start") is None:
            if self.curriculum is not None:
                options["start"] = self.curriculum.sample(1, self._rng, self.steps * self.curriculum.n_envs)[0]
            else:
                options["start"] = self.pool[self._rng.integers(len(self.pool))]
        return self.env.reset(seed=seed, options=options)


__all__ = [
    "Curriculum",
    "StartPool",
    "curriculum_of",
    "evaluation_starts",
    "parse_curriculum",
    "sample_starts",
    "training_starts",
]
