"""The training run of a `TrainConfig`: the SB3 model, callbacks, checkpoints, evaluation and metadata.

A run saves ``model.npz`` + ``model.json`` (the safe export that ``model:PATH`` loads; `policies.model_io`)
and SB3's ``model.zip`` (to resume training; loading it runs code from it, so only this trusted copy should
ever be loaded that way).
"""

from __future__ import annotations

import importlib.util
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from policies.learned import export_policy, model_paths, observation_layout, params_to_dict
from policies.model_io.metadata import STRIP_KEYS
from pursuit_env.envs import spaces as sp
from pursuit_env.experiments.training.callbacks import _callbacks, progress_mode
from pursuit_env.experiments.training.config import TrainConfig
from pursuit_env.experiments.training.opponents import open_loop_plans
from pursuit_env.experiments.training.starts import training_starts
from pursuit_env.experiments.training.training_envs import make_vec_env, vec_env_kind

# --- training --------------------------------------------------------------------------------------------------


def action_description(cfg: TrainConfig) -> str:
    """What the model's action means, for its metadata."""
    if cfg.role == "pursuer":
        return "wheel speeds (u1, u2) in [-Vp, Vp]"
    body = ", and the body's turn rate / MAX_BODY_RATE in [-1, 1]" if cfg.evader_body == "controlled" else ""
    return "velocity/Ve in the reduced frame, unit disc" + body


def base_metadata(cfg: TrainConfig) -> dict[str, Any]:
    """The metadata of a model of ``cfg`` that is known before training."""
    import stable_baselines3
    import torch

    import pursuit_env

    opponent_key = "pursuer" if cfg.role == "evader" else "evader"
    pool = cfg.start_pool
    start: dict[str, Any] = {
        "kind": "pool" if pool else "curriculum" if cfg.curriculum is not None else "annulus",
        "r_min": sp.START_RADIUS_FACTOR * cfg.params.l,
        "r_max": cfg.start_radius_max,
        "pool_size": pool,
    }
    if cfg.curriculum is not None:
        r0, r1, steps = cfg.curriculum
        start["curriculum"] = {"r0": float(r0), "r1": float(r1), "steps": int(steps)}
    return {
        "role": cfg.role,
        "algo": cfg.algo,
        opponent_key: cfg.opponent,
        "params": params_to_dict(cfg.params),
        "dt": cfg.dt,
        "max_time": cfg.max_time,
        "start_distribution": start,
        "reward": {
            "shaping": cfg.shaping,
            "description": "training reward: time survived per step (evader) / minus it (pursuer) plus "
            "shaping*(r'-r)/Vp (evader) / minus it (pursuer); evaluation uses the true capture time",
        },
        "observation": observation_layout(
            cfg.role, cfg.evader_body == "controlled", cfg.pursuer_obs, cfg.strip.width
        ),
        **_observation_source(cfg),
        "action": action_description(cfg),
        "symmetry": cfg.symmetry,
        "init_model": cfg.init_model,
        "eval_opponent": cfg.eval_opponent or cfg.opponent,
        "evader_body": cfg.evader_body,
        "sensing": cfg.sensing,
        "seed": cfg.seed,
        "n_envs": cfg.n_envs,
        "vec_env": vec_env_kind(cfg),
        "gamma": cfg.gamma,
        "net_arch": list(cfg.net_arch),
        "ent_coef": cfg.ent_coef,
        "normalize_reward": cfg.normalize_reward,
        "target_kl": cfg.target_kl,
        "features": cfg.features,
        "total_timesteps": cfg.total_timesteps,
        "versions": {
            "pursuit_env": pursuit_env.__version__,
            "stable_baselines3": stable_baselines3.__version__,
            "torch": torch.__version__,
        },
    }


def _observation_source(cfg: TrainConfig) -> dict[str, Any]:
    """A bearings pursuer's metadata: what it observes, through which camera, with which training noise."""
    if cfg.pursuer_obs == "state":
        return {}
    if cfg.pursuer_obs == "strip":
        return {"pursuer_obs": "strip", "strip": {k: getattr(cfg.strip, k) for k in STRIP_KEYS}}
    return {"pursuer_obs": cfg.pursuer_obs, "camera": cfg.camera, "pixel_noise": cfg.pixel_noise}


@dataclass
class TrainResult:
    """What `train` returns: the model path, its metadata (as saved, with the ``"policy"`` section) and the model."""

    model_path: Path
    metadata: dict[str, Any]
    model: Any


def make_model(cfg: TrainConfig, venv: Any, tensorboard_log: str | None) -> Any:
    """The SB3 model of ``cfg`` (PPO / SAC / TD3 / A2C with an MLP of ``net_arch``)."""
    import stable_baselines3 as sb3

    arch = list(cfg.net_arch)
    extra: dict[str, Any] = {} if cfg.ent_coef is None else {"ent_coef": cfg.ent_coef}
    policy_kwargs: dict[str, Any] = {"net_arch": arch}
    if cfg.features == "cnn":
        from policies.strip_cnn import DEFAULT_STRIP_CNN, StripCNN

        policy_kwargs["features_extractor_class"] = StripCNN
        policy_kwargs["features_extractor_kwargs"] = {"width": cfg.strip.width, **DEFAULT_STRIP_CNN}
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
        return sb3.PPO(
            "MlpPolicy",
            venv,
            n_steps=n_steps,
            batch_size=batch,
            target_kl=cfg.target_kl,
            policy_kwargs=policy_kwargs,
            **extra,
            **common,
        )
    if cfg.algo == "a2c":
        return sb3.A2C("MlpPolicy", venv, policy_kwargs=policy_kwargs, **extra, **common)
    off = dict(learning_starts=min(1000, cfg.total_timesteps // 10), buffer_size=200_000, **common)
    if cfg.algo == "sac":
        return sb3.SAC("MlpPolicy", venv, policy_kwargs={"net_arch": arch}, **extra, **off)
    n = int(np.prod(venv.action_space.shape))
    noise = sb3.common.noise.NormalActionNoise(np.zeros(n), 0.2 * np.ones(n))
    return sb3.TD3("MlpPolicy", venv, action_noise=noise, policy_kwargs={"net_arch": arch}, **off)


def warm_start(model: Any, path: str, meta: dict[str, Any]) -> None:
    """Copy the weights of the safe export at ``path`` into ``model``'s policy (loads no code: `load_policy`);
    the role, algorithm, network (its input stage, ``features``, included), observation layout and fold must be
    the run's."""
    from policies.model_io import load_metadata, load_policy

    init = load_metadata(path)
    defaults = {"symmetry": "none", "features": "mlp"}  # what models from before those keys were trained with
    for key in ("role", "algo", "observation", "net_arch", "symmetry", "features"):
        theirs, ours = init.get(key, defaults.get(key)), meta.get(key, defaults.get(key))
        if theirs != ours:
            raise ValueError(f"init_model {path}: its {key} {theirs!r} is not this run's {ours!r}")
    state = load_policy(path, init).state_dict()
    model.policy.load_state_dict(state, strict=True)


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
    if cfg.tensorboard and tb is None:
        warnings.warn(
            "tensorboard is not installed, so there are no TensorBoard logs in tb/: "
            "pip install 'pursuit-env[train]' (or tensorboard), or pass --no-tensorboard",
            stacklevel=2,
        )
    meta["tensorboard_log"] = tb
    venv = make_vec_env(cfg, pool, plan_cache)
    model = make_model(cfg, venv, tb)
    if cfg.init_model is not None:
        warm_start(model, cfg.init_model, meta)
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
    model.save(str(zip_path))  # SB3's own format, to resume training (trusted: we just wrote it)
    saved = export_policy(model, cfg.model_path, meta)  # model.npz + model.json, what model:PATH loads
    return TrainResult(cfg.model_path, saved, model)


__all__ = ["TrainResult", "base_metadata", "make_model", "train"]
