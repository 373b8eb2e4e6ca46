"""Train an adversarial evader with stable-baselines3 against a fixed pursuer (`pursuit-env train-evader`).

The agent plays `PursuitEvasion/Evader-v0` (Secs. 2-4) against one of `PURSUER_CHOICES`. Training may use
the env's potential-based distance shaping `shaping * (r' - r)/Vp` on top of the survival time (on a
captured episode it adds the constant `shaping * (l - r0)/Vp`, so it does not change which policy is
best); evaluation always uses the true capture time of `simulate`, compared with `game_value` (the
optimal capture time, Isaacs): regret = capture time - value, per start.

This module also holds the machinery shared with `scripts/train_pursuer.py`: the SB3 adapter of the native
vector env, the start distributions, the cached open-loop pursuer, evaluation and the callbacks.

Example: ``pursuit-env train-evader --pursuer pure-pursuit --timesteps 100000 --out runs/evader-pp``;
the model is then ``--evader model:runs/evader-pp`` in ``play`` and in the benchmark.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from policies.learned import (
    LearnedEvader,
    LearnedPursuer,
    model_paths,
    observation_layout,
    params_to_dict,
    save_metadata,
)
from policies.pursuers import OpenLoopPursuer
from policies.registry import make_evader, make_pursuer
from pursuit_env.envs import spaces as sp
from pursuit_env.envs.single_agent import EvaderEnv, PursuerEnv
from pursuit_env.envs.vector import EvaderVectorEnv, PursuerVectorEnv
from pursuit_env.game.simulate import simulate
from pursuit_env.game.value import game_value
from pursuit_env.params import GameParams

ALGOS = ("ppo", "sac", "td3", "a2c")
PURSUER_CHOICES = ("feedback", "visual-conventional", "visual-omni", "open-loop", "pure-pursuit")
VEC_ENV_KINDS = ("auto", "native", "subproc", "dummy")


# --- configuration ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TrainConfig:
    """One training run. ``opponent`` is the fixed pursuer (evader training) or evader (pursuer training).

    ``start_pool`` = 0 draws every start from the env's annulus 1.05 l <= r <= start_radius_max (uniform in
    area); K > 0 draws K starts from that annulus once (from ``seed``) and samples episodes among them.
    Evaluation plays ``n_eval_starts`` held-out starts (drawn from ``eval_seed``) at ``eval_dt``.
    """

    role: str
    opponent: str
    algo: str = "ppo"
    total_timesteps: int = 100_000
    n_envs: int = 8
    seed: int = 0
    params: GameParams = field(default_factory=GameParams)
    dt: float = 0.05
    max_time: float = 20.0
    start_radius_max: float = sp.DEFAULT_START_RADIUS_MAX
    start_pool: int = 0
    shaping: float = 1.0
    gamma: float = 0.99
    learning_rate: float = 3e-4
    net_arch: tuple[int, ...] = (64, 64)
    vec_env: str = "auto"
    eval_freq: int = 0
    n_eval_starts: int = 12
    eval_seed: int = 12345
    eval_dt: float | None = None
    checkpoint_freq: int = 0
    out: str = "runs/evader"
    tensorboard: bool = True
    progress: bool = True
    torch_threads: int = 1
    verbose: int = 0

    def __post_init__(self) -> None:
        if self.role not in ("evader", "pursuer"):
            raise ValueError(f"role must be 'evader' or 'pursuer', got {self.role!r}")
        if self.algo not in ALGOS:
            raise ValueError(f"algo must be one of {ALGOS}, got {self.algo!r}")
        if self.vec_env not in VEC_ENV_KINDS:
            raise ValueError(f"vec_env must be one of {VEC_ENV_KINDS}, got {self.vec_env!r}")
        for name in ("total_timesteps", "n_envs", "n_eval_starts"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)!r}")
        for name in ("start_pool", "eval_freq", "checkpoint_freq"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be non-negative, got {getattr(self, name)!r}")
        for name in ("dt", "max_time", "learning_rate"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be positive and finite, got {v!r}")
        if self.eval_dt is not None and not (math.isfinite(self.eval_dt) and self.eval_dt > 0):
            raise ValueError(f"eval_dt must be positive and finite, got {self.eval_dt!r}")
        if not (0 < self.gamma <= 1):
            raise ValueError(f"gamma must lie in (0, 1], got {self.gamma!r}")
        if not (math.isfinite(self.shaping) and self.shaping >= 0):
            raise ValueError(f"shaping must be a non-negative finite weight, got {self.shaping!r}")
        if not self.start_radius_max > sp.START_RADIUS_FACTOR * self.params.l:
            raise ValueError(f"start_radius_max must exceed 1.05 l, got {self.start_radius_max!r}")

    @property
    def evaluation_dt(self) -> float:
        return self.dt if self.eval_dt is None else float(self.eval_dt)

    @property
    def model_path(self) -> Path:
        return Path(self.out) / "model"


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


def build_pursuer(spec: str, plan_cache: dict[tuple, np.ndarray] | None = None) -> Any:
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
    return make_pursuer(spec)


def build_evader(spec: str) -> Any:
    """A fixed evader by registry spec (optimal, random, ..., model:PATH)."""
    return make_evader(spec)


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


# --- vectorized envs for SB3 ------------------------------------------------------------------------------------


class _SameStepMixin:
    """Adds same-step resets of single games and a start pool to the native vector envs (vector.py)."""

    start_pool: np.ndarray | None = None

    def _starts(self, n: int, override: np.ndarray | None) -> np.ndarray:
        if override is None and self.start is None and self.start_pool is not None:
            return self.start_pool[self.rng.integers(len(self.start_pool), size=n)].copy()
        return super()._starts(n, override)

    def reset_games(self, idx: np.ndarray) -> np.ndarray:
        """Reset games ``idx`` now (SB3's autoreset) and return every game's observation."""
        self._reset_games(idx)
        self._autoreset[idx] = False
        return self._observations()


class _EvaderVec(_SameStepMixin, EvaderVectorEnv):
    pass


class _PursuerVec(_SameStepMixin, PursuerVectorEnv):
    pass


def _sb3_vec_env_base() -> type:
    from stable_baselines3.common.vec_env import VecEnv

    return VecEnv


class NativeVecEnv(_sb3_vec_env_base()):
    """SB3 `VecEnv` over the native numpy vector env, converting Gymnasium's NEXT_STEP autoreset into SB3's
    same-step one (the terminal observation goes to ``infos[i]["terminal_observation"]``)."""

    def __init__(self, env: _EvaderVec | _PursuerVec) -> None:
        self.env = env
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        seed = self._seeds[0]
        obs, _ = self.env.reset(seed=seed)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=float)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict]]:
        low, high = self.action_space.low, self.action_space.high
        obs, reward, term, trunc, info = self.env.step(np.clip(self._actions, low, high))
        done = term | trunc
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if np.any(done):
            idx = np.flatnonzero(done)
            terminal = obs[idx].copy()
            obs = self.env.reset_games(idx)
            for j, i in enumerate(idx):
                infos[i]["terminal_observation"] = terminal[j]
                infos[i]["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
                infos[i]["captured"] = bool(term[i])
        return obs, reward.astype(np.float32), done, infos

    def close(self) -> None:
        self.env.close()

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self.env, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        setattr(self.env, attr_name, value)

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any) -> list[Any]:
        return [getattr(self.env, method_name)(*args, **kwargs)] * len(self._get_indices(indices))

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False] * len(self._get_indices(indices))

    def _get_indices(self, indices: Any) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)


def native_vector_possible(cfg: TrainConfig) -> bool:
    """The native vector env plays the feedback pursuer (evader training) or the random evader (pursuer)."""
    return cfg.opponent == ("feedback" if cfg.role == "evader" else "random")


def vec_env_kind(cfg: TrainConfig) -> str:
    """The vector env ``cfg`` gets: native where possible under "auto", else subproc (>1 env and core) or dummy."""
    if cfg.vec_env == "native" and not native_vector_possible(cfg):
        raise ValueError(f"the native vector env plays only the feedback pursuer / random evader, not {cfg.opponent!r}")
    if cfg.vec_env != "auto":
        return cfg.vec_env
    if native_vector_possible(cfg):
        return "native"
    import os

    return "subproc" if cfg.n_envs > 1 and (os.cpu_count() or 1) > 1 else "dummy"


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
    if cfg.role == "evader":
        env: gym.Env = EvaderEnv(pursuer=build_pursuer(cfg.opponent, plan_cache), **common)
    else:
        env = PursuerEnv(evader=build_evader(cfg.opponent), pursuer_obs="state", **common)
    return StartPool(env, pool, seed) if pool is not None else env


def make_vec_env(cfg: TrainConfig, pool: np.ndarray | None, plan_cache: dict[tuple, np.ndarray] | None) -> Any:
    """The SB3 VecEnv (with VecMonitor) for ``cfg``."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    kind = vec_env_kind(cfg)
    if kind == "native":
        common = dict(
            params=cfg.params,
            dt=cfg.dt,
            max_time=cfg.max_time,
            start_radius_max=cfg.start_radius_max,
            shaping=cfg.shaping,
        )
        native = _EvaderVec(cfg.n_envs, **common) if cfg.role == "evader" else _PursuerVec(cfg.n_envs, **common)
        native.start_pool = pool
        venv: Any = NativeVecEnv(native)
    else:
        fns = [partial(make_single_env, cfg, pool, cfg.seed + i, plan_cache) for i in range(cfg.n_envs)]
        venv = SubprocVecEnv(fns, start_method="fork") if kind == "subproc" else DummyVecEnv(fns)
    return VecMonitor(venv)


# --- evaluation -------------------------------------------------------------------------------------------------


def evaluate(
    make_pair: Callable[[], tuple[Any, Any]],
    starts: np.ndarray,
    params: GameParams,
    dt: float,
    max_time: float,
    seed: int = 0,
) -> list[dict[str, Any]]:
    """Play ``make_pair() -> (pursuer, evader)`` from every start with `simulate`; per start: the game value,
    whether it was captured, the capture time and the regret (capture time - value; NaN if not captured)."""
    starts = np.atleast_2d(np.asarray(starts, dtype=float))
    values = np.asarray(game_value(starts[:, 0], starts[:, 1], params), dtype=float)
    out = []
    for i, (start, value) in enumerate(zip(starts, values, strict=True)):
        pursuer, evader = make_pair()
        ep = simulate(pursuer, evader, start, params=params, dt=dt, max_time=max_time, seed=seed + i)
        tc = float(ep.capture_time) if ep.captured else math.nan
        out.append(
            {
                "start": [float(start[0]), float(start[1])],
                "game_value": float(value),
                "captured": bool(ep.captured),
                "capture_time": tc,
                "regret": tc - float(value),
                "survival": float(ep.duration),
            }
        )
    return out


def summarize(results: Sequence[dict[str, Any]], max_time: float) -> dict[str, Any]:
    """Aggregate per-start results: captures, escapes (not captured within max_time), mean / max regret over the
    captured starts, and the mean stretch = survival - value over all starts (a lower bound where escaped)."""
    regrets = np.array([r["regret"] for r in results if r["captured"]], dtype=float)
    stretch = np.array([r["survival"] - r["game_value"] for r in results], dtype=float)
    captured = int(sum(r["captured"] for r in results))
    return {
        "n": len(results),
        "captured": captured,
        "escaped": len(results) - captured,
        "mean_regret": float(regrets.mean()) if regrets.size else math.nan,
        "max_regret": float(regrets.max()) if regrets.size else math.nan,
        "min_regret": float(regrets.min()) if regrets.size else math.nan,
        "mean_stretch": float(stretch.mean()),
        "mean_value": float(np.mean([r["game_value"] for r in results])),
        "max_time": float(max_time),
    }


def learned_policy(model: Any, metadata: dict[str, Any]) -> LearnedEvader | LearnedPursuer:
    """The in-memory model as the policy its role plays in `simulate`."""
    cls = LearnedEvader if metadata["role"] == "evader" else LearnedPursuer
    return cls(model=model, metadata=metadata)


def base_metadata(cfg: TrainConfig) -> dict[str, Any]:
    """The metadata of a model of ``cfg`` that is known before training."""
    import stable_baselines3
    import torch

    import pursuit_env

    opponent_key = "pursuer" if cfg.role == "evader" else "evader"
    pool = cfg.start_pool
    return {
        "role": cfg.role,
        "algo": cfg.algo,
        opponent_key: cfg.opponent,
        "params": params_to_dict(cfg.params),
        "dt": cfg.dt,
        "max_time": cfg.max_time,
        "start_distribution": {
            "kind": "pool" if pool else "annulus",
            "r_min": sp.START_RADIUS_FACTOR * cfg.params.l,
            "r_max": cfg.start_radius_max,
            "pool_size": pool,
        },
        "reward": {
            "shaping": cfg.shaping,
            "description": "training reward: time survived per step (evader) / minus it (pursuer) plus "
            "shaping*(r'-r)/Vp (evader) / minus it (pursuer); evaluation uses the true capture time",
        },
        "observation": observation_layout(cfg.role),
        "action": "velocity/Ve in the reduced frame, unit disc"
        if cfg.role == "evader"
        else "wheel speeds (u1, u2) in [-Vp, Vp]",
        "seed": cfg.seed,
        "n_envs": cfg.n_envs,
        "vec_env": vec_env_kind(cfg),
        "gamma": cfg.gamma,
        "net_arch": list(cfg.net_arch),
        "total_timesteps": cfg.total_timesteps,
        "versions": {
            "pursuit_env": pursuit_env.__version__,
            "stable_baselines3": stable_baselines3.__version__,
            "torch": torch.__version__,
        },
    }


def eval_pair_factory(cfg: TrainConfig, policy: Any, plan_cache: dict | None) -> Callable[[], tuple[Any, Any]]:
    """(pursuer, evader) factory for evaluating ``policy`` against ``cfg``'s opponent."""
    if cfg.role == "evader":
        return lambda: (build_pursuer(cfg.opponent, plan_cache), policy)
    return lambda: (policy, build_evader(cfg.opponent))


# --- callbacks -------------------------------------------------------------------------------------------------


def _callbacks() -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class PeriodicEvaluation(BaseCallback):
        """Every ``eval_freq`` steps: play the held-out starts with `simulate`; log regret vs the game value."""

        def __init__(self, cfg: TrainConfig, metadata: dict[str, Any], plan_cache: dict | None) -> None:
            super().__init__(verbose=cfg.verbose)
            self.cfg, self.meta, self.plan_cache = cfg, metadata, plan_cache
            self.starts = evaluation_starts(cfg)
            self.history: list[dict[str, Any]] = []
            self._next = cfg.eval_freq

        def _on_step(self) -> bool:
            if self.cfg.eval_freq and self.num_timesteps >= self._next:
                self._next += self.cfg.eval_freq
                self.run()
            return True

        def run(self) -> dict[str, Any]:
            policy = learned_policy(self.model, self.meta)
            cfg = self.cfg
            results = evaluate(
                eval_pair_factory(cfg, policy, self.plan_cache),
                self.starts,
                cfg.params,
                cfg.evaluation_dt,
                cfg.max_time,
                cfg.eval_seed,
            )
            summary = summarize(results, cfg.max_time)
            entry = {"timesteps": int(self.num_timesteps), "summary": summary, "per_start": results}
            self.history.append(entry)
            for key in ("mean_regret", "max_regret", "mean_stretch", "captured"):
                self.logger.record(f"eval/{key}", summary[key])
            if cfg.verbose:
                print(
                    f"[eval {self.num_timesteps}] captured {summary['captured']}/{summary['n']}, mean regret "
                    f"{_signed(summary['mean_regret'])}, mean stretch {_signed(summary['mean_stretch'])}",
                    file=sys.stderr,
                )
            return entry

    class TqdmProgress(BaseCallback):
        """A plain tqdm progress bar (SB3's own needs rich as well)."""

        def __init__(self, total: int) -> None:
            super().__init__()
            self.total = total
            self.bar: Any = None

        def _on_training_start(self) -> None:
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, unit="step", file=sys.stderr, dynamic_ncols=True)

        def _on_step(self) -> bool:
            self.bar.update(self.training_env.num_envs)
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    return PeriodicEvaluation, TqdmProgress


def progress_mode(enabled: bool) -> str:
    """ "sb3" (tqdm + rich), "tqdm" (plain tqdm callback), or "off"."""
    if not enabled or importlib.util.find_spec("tqdm") is None:
        return "off"
    return "sb3" if importlib.util.find_spec("rich") is not None else "tqdm"


# --- training --------------------------------------------------------------------------------------------------


@dataclass
class TrainResult:
    """What `train` returns: the model path, its metadata (as saved) and the final evaluation."""

    model_path: Path
    metadata: dict[str, Any]
    model: Any


def make_model(cfg: TrainConfig, venv: Any, tensorboard_log: str | None) -> Any:
    """The SB3 model of ``cfg`` (PPO / SAC / TD3 / A2C with an MLP of ``net_arch``)."""
    import stable_baselines3 as sb3

    arch = list(cfg.net_arch)
    common: dict[str, Any] = dict(
        gamma=cfg.gamma,
        learning_rate=cfg.learning_rate,
        seed=cfg.seed,
        verbose=max(0, cfg.verbose - 1),
        tensorboard_log=tensorboard_log,
        device="cpu",
    )
    if cfg.algo == "ppo":
        n_steps = max(32, 1024 // cfg.n_envs)
        batch = min(256, n_steps * cfg.n_envs)
        return sb3.PPO("MlpPolicy", venv, n_steps=n_steps, batch_size=batch, policy_kwargs={"net_arch": arch}, **common)
    if cfg.algo == "a2c":
        return sb3.A2C("MlpPolicy", venv, policy_kwargs={"net_arch": arch}, **common)
    off = dict(learning_starts=min(1000, cfg.total_timesteps // 10), buffer_size=200_000, **common)
    if cfg.algo == "sac":
        return sb3.SAC("MlpPolicy", venv, policy_kwargs={"net_arch": arch}, **off)
    n = int(np.prod(venv.action_space.shape))
    noise = sb3.common.noise.NormalActionNoise(np.zeros(n), 0.2 * np.ones(n))
    return sb3.TD3("MlpPolicy", venv, action_noise=noise, policy_kwargs={"net_arch": arch}, **off)


def train(cfg: TrainConfig) -> TrainResult:
    """Train, evaluate (periodically and at the end), checkpoint and save ``cfg``'s model and metadata."""
    import torch
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback

    torch.set_num_threads(cfg.torch_threads)
    t0 = time.perf_counter()
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    pool = training_starts(cfg)
    plan_cache = None
    if cfg.role == "evader" and cfg.opponent == "open-loop":
        plan_cache = open_loop_plans(pool, cfg.params, cfg.dt) if pool is not None else {}
    meta = base_metadata(cfg)
    tb = str(out / "tb") if cfg.tensorboard and importlib.util.find_spec("tensorboard") is not None else None
    meta["tensorboard_log"] = tb
    venv = make_vec_env(cfg, pool, plan_cache)
    model = make_model(cfg, venv, tb)
    PeriodicEvaluation, TqdmProgress = _callbacks()
    evaluator = PeriodicEvaluation(cfg, meta, plan_cache)
    callbacks: list[Any] = [evaluator]
    if cfg.checkpoint_freq:
        callbacks.append(
            CheckpointCallback(max(1, cfg.checkpoint_freq // cfg.n_envs), str(out / "checkpoints"), "model")
        )
    mode = progress_mode(cfg.progress)
    if mode == "tqdm":
        callbacks.append(TqdmProgress(cfg.total_timesteps))
    try:
        model.learn(cfg.total_timesteps, callback=CallbackList(callbacks), progress_bar=mode == "sb3")
        train_s = time.perf_counter() - t0
        final = evaluator.run()
    finally:
        venv.close()
    meta["num_timesteps"] = int(model.num_timesteps)
    meta["evaluations"] = [{"timesteps": e["timesteps"], **e["summary"]} for e in evaluator.history[:-1]]
    meta["final_evaluation"] = {**final, "dt": cfg.evaluation_dt, "eval_seed": cfg.eval_seed}
    meta["train_wall_time_s"] = round(train_s, 2)
    meta["wall_time_s"] = round(time.perf_counter() - t0, 2)
    zip_path, _ = model_paths(cfg.model_path)
    model.save(str(zip_path))
    save_metadata(cfg.model_path, meta)
    return TrainResult(cfg.model_path, meta, model)


# --- command line ----------------------------------------------------------------------------------------------


def add_common_arguments(p: argparse.ArgumentParser, default_out: str) -> None:
    """Flags shared by train-evader and train-pursuer."""
    d = GameParams()
    p.add_argument("--algo", choices=ALGOS, default="ppo", help="SB3 algorithm (default: ppo)")
    p.add_argument("--timesteps", type=int, default=100_000, help="training steps (all envs together)")
    p.add_argument("--n-envs", type=int, default=8, help="parallel envs")
    p.add_argument("--vec-env", choices=VEC_ENV_KINDS, default="auto", help="native numpy env, subproc or dummy")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--dt", type=float, default=0.05, help="time step of training (s)")
    p.add_argument("--eval-dt", type=float, default=None, help="time step of evaluation (default: --dt)")
    p.add_argument("--max-time", type=float, default=20.0, help="episode length limit (s)")
    p.add_argument("--start-radius-max", type=float, default=sp.DEFAULT_START_RADIUS_MAX, help="starts within (m)")
    p.add_argument("--start-pool", type=int, default=None, help="K fixed training starts (0: continuous annulus)")
    p.add_argument("--shaping", type=float, default=1.0, help="distance-shaping weight of the training reward")
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--learning-rate", type=float, default=3e-4)
    p.add_argument("--eval-freq", type=int, default=0, help="evaluate every N steps (0: only at the end)")
    p.add_argument("--eval-starts", type=int, default=12, help="held-out evaluation starts")
    p.add_argument("--eval-seed", type=int, default=12345)
    p.add_argument("--checkpoint-freq", type=int, default=0, help="checkpoint every N steps (0: none)")
    p.add_argument("--out", default=default_out, help="output folder: model.zip, model.json, checkpoints/, tb/")
    p.add_argument("--no-tensorboard", action="store_true")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--verbose", type=int, default=1)
    p.add_argument("--vp", type=float, default=d.v_pursuer, help="pursuer speed Vp (m/s)")
    p.add_argument("--ve", type=float, default=d.v_evader, help="evader speed Ve (m/s)")
    p.add_argument("--b", type=float, default=d.b, help="half wheel base b (m)")
    p.add_argument("--l", type=float, default=d.l, help="capture distance l (m)")


def config_from_args(args: argparse.Namespace, role: str, opponent: str, start_pool: int) -> TrainConfig:
    return TrainConfig(
        role=role,
        opponent=opponent,
        algo=args.algo,
        total_timesteps=args.timesteps,
        n_envs=args.n_envs,
        seed=args.seed,
        params=GameParams(v_pursuer=args.vp, v_evader=args.ve, b=args.b, l=args.l),
        dt=args.dt,
        max_time=args.max_time,
        start_radius_max=args.start_radius_max,
        start_pool=start_pool,
        shaping=args.shaping,
        gamma=args.gamma,
        learning_rate=args.learning_rate,
        vec_env=args.vec_env,
        eval_freq=args.eval_freq,
        n_eval_starts=args.eval_starts,
        eval_seed=args.eval_seed,
        eval_dt=args.eval_dt,
        checkpoint_freq=args.checkpoint_freq,
        out=args.out,
        tensorboard=not args.no_tensorboard,
        progress=not args.no_progress,
        verbose=args.verbose,
    )


def _signed(v: float) -> str:
    return "-" if math.isnan(v) else f"{v:+.3f} s"


def print_result(result: TrainResult) -> None:
    """One summary line for the final evaluation, and where the model went."""
    meta = result.metadata
    s = meta["final_evaluation"]["summary"]
    opponent = meta.get("pursuer", meta.get("evader"))
    print(
        f"{meta['role']} ({meta['algo']}, {meta['num_timesteps']} steps, seed {meta['seed']}) vs {opponent}: "
        f"captured {s['captured']}/{s['n']}, mean regret {_signed(s['mean_regret'])}, "
        f"max regret {_signed(s['max_regret'])}, mean stretch {_signed(s['mean_stretch'])}; "
        f"saved {model_paths(result.model_path)[0]} ({meta['wall_time_s']:.1f} s)"
    )


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="pursuit-env train-evader", description=__doc__.split("\n\n")[0])
    parser.add_argument("--pursuer", default="feedback", help=f"fixed pursuer: {', '.join(PURSUER_CHOICES)}")
    add_common_arguments(parser, "runs/evader")
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    pool = args.start_pool if args.start_pool is not None else (64 if args.pursuer == "open-loop" else 0)
    try:
        build_pursuer(args.pursuer)  # fail before any work on an unknown or unavailable pursuer
        cfg = config_from_args(args, "evader", args.pursuer, pool)
        result = train(cfg)
    except ValueError as err:
        parser.exit(2, f"pursuit-env train-evader: error: {err}\n")
    print_result(result)
    if args.verbose > 1:
        print(json.dumps(asdict(cfg), default=str))
    return 0


__all__ = [
    "ALGOS",
    "PURSUER_CHOICES",
    "CachedOpenLoopPursuer",
    "NativeVecEnv",
    "StartPool",
    "TrainConfig",
    "TrainResult",
    "build_evader",
    "build_pursuer",
    "evaluate",
    "evaluation_starts",
    "main",
    "make_vec_env",
    "open_loop_plans",
    "sample_starts",
    "summarize",
    "train",
]

if __name__ == "__main__":
    raise SystemExit(main())
