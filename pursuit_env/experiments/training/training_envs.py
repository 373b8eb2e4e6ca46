"""The training envs of a `TrainConfig`: native, subproc or dummy SB3 vector envs of the single-agent envs."""

from __future__ import annotations

from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np

from policies.registry import BATCH_EVADERS, BATCH_PURSUERS, make_batch_evader, make_batch_pursuer
from policies.symmetry import check_symmetry, fold_state, unfold_wheels
from pursuit_env.envs.single_agent import EvaderEnv, PursuerEnv
from pursuit_env.experiments.training.config import TrainConfig
from pursuit_env.experiments.training.opponents import build_evader, build_pursuer
from pursuit_env.experiments.training.sb3_vec_env import NativeVecEnv, _EvaderVec, _PursuerVec
from pursuit_env.experiments.training.starts import StartPool
from pursuit_env.sensing import REFERENCE_NOISE


def native_vector_possible(cfg: TrainConfig) -> bool:
    """Whether the opponent has a batched policy for the native vector env (`policies.registry`), which has no
    camera and no evader body: so only with the evader's body following its velocity. A ``model:PATH``
    opponent is batched when its safe export is there and it is a state pursuer / an evader whose body follows
    its velocity (read from its metadata, which runs nothing)."""
    if cfg.evader_body != "velocity":
        return False
    name, _, path = cfg.opponent.partition(":")
    if name == "model":
        return _batchable_model(path, "pursuer" if cfg.role == "evader" else "evader")
    if name == "models" and cfg.role == "pursuer":
        return all(_batchable_model(p, "evader") for p in path.split(","))
    return cfg.opponent in (BATCH_PURSUERS if cfg.role == "evader" else BATCH_EVADERS)


def _batchable_model(path: str, role: str) -> bool:
    from policies.model_io import controls_body, load_metadata, model_files, model_pursuer_obs

    try:
        meta = load_metadata(path)
        weights = model_files(path).weights.is_file()
    except (OSError, ValueError):
        return False  # building the opponent then fails with the loader's own message
    if not weights or meta.get("role") != role:
        return False
    return model_pursuer_obs(meta) == "state" if role == "pursuer" else not controls_body(meta)


def vec_env_kind(cfg: TrainConfig) -> str:
    """The vector env ``cfg`` gets: native where possible under "auto", else subproc (>1 env and core) or dummy."""
    if cfg.vec_env == "native" and not native_vector_possible(cfg):
        batched = sorted(BATCH_PURSUERS if cfg.role == "evader" else BATCH_EVADERS)
        if cfg.evader_body != "velocity":
            raise ValueError(f"the native vector env has no evader body: evader_body {cfg.evader_body!r} needs subproc")
        raise ValueError(f"the native vector env plays only the batched opponents {batched}, not {cfg.opponent!r}")
    if cfg.vec_env != "auto":
        return cfg.vec_env
    if native_vector_possible(cfg):
        return "native"
    import os

    return "subproc" if cfg.n_envs > 1 and (os.cpu_count() or 1) > 1 else "dummy"


class MirrorFold(gym.Wrapper):
    """A state pursuer's env under a `policies.symmetry` fold: the agent sees the folded reduced state and its
    wheel speeds are unfolded with the signs of the state it saw (the native env's `NativeVecEnv` does the same)."""

    def __init__(self, env: gym.Env, symmetry: str) -> None:
        super().__init__(env)
        self.symmetry = check_symmetry(symmetry)
        if env.observation_space.shape != (2,):
            raise ValueError(
                f"symmetry {symmetry!r} folds the pursuer's reduced state (2,), not the observations "
                f"{env.observation_space}"
            )
        self._signs = (np.ones(()), np.ones(()))

    def _fold(self, obs: np.ndarray) -> np.ndarray:
        folded, sx, sy = fold_state(np.asarray(obs, dtype=np.float32), self.symmetry)
        self._signs = (sx, sy)
        return folded

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict]:
        obs, info = self.env.reset(seed=seed, options=options)
        return self._fold(obs), info

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict]:
        low, high = self.action_space.low, self.action_space.high
        u = unfold_wheels(np.clip(np.asarray(action, dtype=float), low, high), *self._signs)
        obs, reward, term, trunc, info = self.env.step(u.astype(self.action_space.dtype))
        return self._fold(obs), reward, term, trunc, info


def make_single_env(
    cfg: TrainConfig, pool: np.ndarray | None, seed: int, plan_cache: dict[tuple, np.ndarray] | None
) -> gym.Env:
    """One training env of ``cfg`` (EvaderEnv or PursuerEnv with the opponent), with its start pool."""
    common = dict(
        params=cfg.params,
        dt=cfg.dt,
        max_time=cfg.max_time,
        start_radius_max=cfg.start_radius_max,
        shaping=cfg.shaping,
    )
    # a visual opponent sees the world's frames: in the ideal world with the reference 0.5 px noise, under the
    # other presets with their own noise model
    noise = REFERENCE_NOISE if cfg.sensing == "ideal" else None
    if cfg.role == "evader":
        pursuer = build_pursuer(cfg.opponent, plan_cache, cfg.trust_model)
        env: gym.Env = EvaderEnv(
            pursuer=pursuer, noise=noise, sensing=cfg.sensing, evader_body=cfg.evader_body, **common
        )
    else:
        evader = build_evader(cfg.opponent, cfg.trust_model)
        body = getattr(evader, "evader_body", "velocity")
        env = PursuerEnv(
            evader=evader,
            pursuer_obs=cfg.pursuer_obs,
            camera=cfg.camera,
            strip=cfg.strip,
            noise=noise,
            sensing=cfg.sensing,
            evader_body=body,
            **common,
        )
    env = StartPool(env, pool, seed) if pool is not None else env
    return MirrorFold(env, cfg.symmetry) if cfg.symmetry != "none" else env


def make_vec_env(cfg: TrainConfig, pool: np.ndarray | None, plan_cache: dict[tuple, np.ndarray] | None) -> Any:
    """The SB3 VecEnv (with VecMonitor; with ``normalize_reward``, VecNormalize of the rewards only, so the saved
    policy sees the env's own observations) for ``cfg``."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor, VecNormalize

    kind = vec_env_kind(cfg)
    if kind == "native":
        common = dict(
            params=cfg.params,
            dt=cfg.dt,
            max_time=cfg.max_time,
            start_radius_max=cfg.start_radius_max,
            shaping=cfg.shaping,
        )
        if cfg.role == "evader":
            native: _EvaderVec | _PursuerVec = _EvaderVec(cfg.n_envs, make_batch_pursuer(cfg.opponent), **common)
        else:
            native = _PursuerVec(
                cfg.n_envs,
                make_batch_evader(cfg.opponent),
                pursuer_obs=cfg.pursuer_obs,
                camera=cfg.camera,
                pixel_noise=cfg.pixel_noise,
                strip=cfg.strip,
                **common,
            )
        native.start_pool = pool
        venv: Any = NativeVecEnv(native, cfg.symmetry)
    else:
        fns = [partial(make_single_env, cfg, pool, cfg.seed + i, plan_cache) for i in range(cfg.n_envs)]
        venv = SubprocVecEnv(fns, start_method="fork") if kind == "subproc" else DummyVecEnv(fns)
    monitored = VecMonitor(venv)
    if cfg.normalize_reward:
        return VecNormalize(monitored, norm_obs=False, norm_reward=True, gamma=cfg.gamma)
    return monitored


__all__ = ["MirrorFold", "make_single_env", "make_vec_env", "native_vector_possible", "vec_env_kind"]
