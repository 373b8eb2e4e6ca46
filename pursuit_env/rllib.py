"""The two-player game on Ray RLlib (new API stack: RLModule, ConnectorV2, EnvRunner, Learner).

The PettingZoo parallel env (`pursuit_env.parallel_env`, Secs. 2-4) reaches RLlib through its PettingZoo
wrapper, `ParallelPettingZooEnv`, registered by name with `ray.tune.registry.register_env` (the Gymnasium
registry is not seen by Ray's worker processes). The pursuer and the evader are separate RLlib modules
(`PURSUER_MODULE`, `EVADER_MODULE`): each side is either a PPO network (trainable, or frozen) or, for the
pursuer, the Theorem 1 feedback law (`FeedbackPursuerRLModule`, which calls `policies.pursuers.FeedbackPursuer`).

Rewards are the env's: the evader earns the time each step takes (its return is the survival time, plus the
optional potential-based distance shaping), the pursuer its negative (a zero-sum game, Sec. 3).

Needs the optional extra ``pip install pursuit-env[distributed]``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from typing import Any

import numpy as np
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
from ray.rllib.core.rl_module.rl_module import RLModule, RLModuleSpec
from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
from ray.tune.registry import register_env

from policies.pursuers import FeedbackPursuer
from pursuit_env.envs import spaces as sp
from pursuit_env.envs.pursuit_parallel import parallel_env
from pursuit_env.params import GameParams

ENV_NAME = "pursuit_evasion_v0"
"""The name the env is registered under with `ray.tune.registry.register_env`."""
PURSUER_MODULE = "pursuer"
EVADER_MODULE = "evader"
PURSUER_KINDS = ("feedback", "learned")
TRAIN_SIDES = ("evader", "pursuer", "both")
DEFAULT_ENV_CONFIG: dict[str, Any] = {"pursuer_obs": "state", "dt": 0.05, "max_time": 20.0, "shaping": 1.0}
"""Short-step training defaults (as `scripts/train_evader.py`): dt = 0.05 s, 20 s games, distance shaping 1."""


# --- the env ------------------------------------------------------------------------------------------------


def env_kwargs(env_config: Mapping[str, Any]) -> dict[str, Any]:
    """`parallel_env` keyword arguments from an RLlib env_config: `DEFAULT_ENV_CONFIG` overridden by it;
    ``params`` may be a `GameParams` or a dict of its fields. RLlib's extra `EnvContext` attributes (worker
    index, ...) are not keys, so they do not leak in."""
    kwargs = {**DEFAULT_ENV_CONFIG, **dict(env_config)}
    params = kwargs.get("params")
    if isinstance(params, Mapping):
        kwargs["params"] = GameParams(**params)
    elif params is not None and not isinstance(params, GameParams):
        raise ValueError(f"env_config['params'] must be a GameParams or a dict of its fields, got {params!r}")
    return kwargs


class PursuitMultiAgentEnv(ParallelPettingZooEnv):
    """RLlib's PettingZoo wrapper, whose ``render`` passes the mode to PettingZoo's argument-free ``render()``."""

    def render(self) -> np.ndarray | None:
        return self.par_env.render()


def env_creator(env_config: Mapping[str, Any]) -> PursuitMultiAgentEnv:
    """RLlib env creator: the parallel env of `env_kwargs(env_config)` in RLlib's PettingZoo wrapper."""
    return PursuitMultiAgentEnv(parallel_env(**env_kwargs(env_config)))


def register(name: str = ENV_NAME) -> str:
    """Register `env_creator` with Ray under ``name`` (idempotent); returns the name."""
    register_env(name, env_creator)
    return name


def policy_mapping_fn(agent_id: str, episode: Any = None, **kwargs: Any) -> str:
    """``pursuer_0`` -> `PURSUER_MODULE`, ``evader_0`` -> `EVADER_MODULE`."""
    if agent_id == sp.PURSUER:
        return PURSUER_MODULE
    if agent_id == sp.EVADER:
        return EVADER_MODULE
    raise ValueError(f"unknown agent {agent_id!r}; agents are {sp.AGENTS}")


# --- the feedback law as an RLModule ---------------------------------------------------------------------


class FeedbackPursuerRLModule(RLModule):
    """The pursuer fixed to Theorem 1 (`FeedbackPursuer`) as a non-trainable RLlib module.

    Observations: the ``"state"`` pursuer observation (the float32 reduced state (x, y), Eq. 1). Actions:
    wheel speeds / Vp in [-1, 1], which RLlib's default `NormalizeAndClipActions` connector maps back onto
    the env's Box(-Vp, Vp) (so the env receives the law's wheel speeds, to float32 round-off).
    ``model_config``: ``params`` (a GameParams or its dict), ``dt`` (the env's step) and ``seed`` (the RNG
    for the dispersal-surface coin, Sec. 3).
    """

    def setup(self) -> None:
        cfg = dict(self.model_config or {})
        params = cfg.get("params") or GameParams()
        self.game_params = GameParams(**params) if isinstance(params, Mapping) else params
        self.dt = float(cfg.get("dt", DEFAULT_ENV_CONFIG["dt"]))
        self.law = FeedbackPursuer()
        self.law.reset(self.game_params, np.random.default_rng(cfg.get("seed", 0)), self.dt)

    def wheel_speeds(self, reduced_states: np.ndarray) -> np.ndarray:
        """Theorem 1 on a batch of reduced states (B, 2) -> wheel speeds (B, 2)."""
        q = np.asarray(reduced_states, dtype=float).reshape(-1, 2)
        return np.stack([self.law.act(s) for s in q]) if len(q) else np.zeros((0, 2))

    def _forward(self, batch: dict[str, Any], **kwargs: Any) -> dict[str, Any]:
        u = self.wheel_speeds(np.asarray(batch[Columns.OBS]))
        return {Columns.ACTIONS: (u / self.game_params.v_pursuer).astype(np.float32)}

    def _forward_train(self, batch: dict[str, Any], **kwargs: Any) -> dict[str, Any]:
        raise NotImplementedError(
            "FeedbackPursuerRLModule is the fixed Theorem 1 law and cannot be trained; leave it out of "
            "policies_to_train"
        )


# --- the multi-agent PPO configuration ---------------------------------------------------------------------


def modules_to_train(pursuer: str, train: str) -> list[str]:
    """The module ids PPO updates for a pursuer kind and a training side (ValueError on a bad pair)."""
    if pursuer not in PURSUER_KINDS:
        raise ValueError(f"pursuer must be one of {PURSUER_KINDS}, got {pursuer!r}")
    if train not in TRAIN_SIDES:
        raise ValueError(f"train must be one of {TRAIN_SIDES}, got {train!r}")
    if pursuer == "feedback" and train != "evader":
        raise ValueError(f"train={train!r} needs pursuer='learned': the feedback law is fixed")
    return {"evader": [EVADER_MODULE], "pursuer": [PURSUER_MODULE], "both": [PURSUER_MODULE, EVADER_MODULE]}[train]


def multi_agent_config(
    *,
    pursuer: str = "feedback",
    train: str = "evader",
    env_config: Mapping[str, Any] | None = None,
    num_env_runners: int = 0,
    num_envs_per_env_runner: int = 8,
    rollout_fragment_length: int | str = "auto",
    train_batch_size: int = 2000,
    minibatch_size: int = 250,
    num_epochs: int = 5,
    lr: float = 3e-4,
    gamma: float = 0.99,
    hidden: Sequence[int] = (64, 64),
    seed: int | None = 0,
) -> PPOConfig:
    """PPO on the game with the pursuer and the evader as separate modules (`PURSUER_MODULE`, `EVADER_MODULE`).

    ``pursuer``: "feedback" (the fixed Theorem 1 law, needs ``pursuer_obs="state"``) or "learned" (a PPO
    network). ``train``: "evader", "pursuer" or "both" (the other side, if learned, stays frozen).
    ``env_config`` overrides `DEFAULT_ENV_CONFIG` (any `parallel_env` argument). ``num_env_runners`` = 0
    samples in the driver; each runner is one Ray actor (1 CPU) stepping ``num_envs_per_env_runner`` envs.
    """
    trained = modules_to_train(pursuer, train)
    kwargs = env_kwargs(env_config or {})
    env = parallel_env(**kwargs)
    if pursuer == "feedback" and env.world.pursuer_obs != "state":
        raise ValueError(
            f"pursuer='feedback' needs env_config pursuer_obs='state' (the law acts on the reduced state), "
            f"got {env.world.pursuer_obs!r}"
        )
    for name, value in (("num_env_runners", num_env_runners), ("num_envs_per_env_runner", num_envs_per_env_runner)):
        if isinstance(value, bool) or int(value) != value or value < (0 if name == "num_env_runners" else 1):
            raise ValueError(
                f"{name} must be a {'non-negative' if name == 'num_env_runners' else 'positive'} integer, got {value!r}"
            )
    model = DefaultModelConfig(fcnet_hiddens=list(hidden), fcnet_activation="tanh", vf_share_layers=False)
    specs: dict[str, RLModuleSpec] = {EVADER_MODULE: RLModuleSpec(model_config=model)}
    if pursuer == "feedback":
        params = env.world.params
        specs[PURSUER_MODULE] = RLModuleSpec(
            module_class=FeedbackPursuerRLModule,
            observation_space=env.observation_space(sp.PURSUER),
            action_space=env.action_space(sp.PURSUER),
            model_config={"params": asdict(params), "dt": env.world.dt, "seed": 0 if seed is None else seed},
        )
    else:
        specs[PURSUER_MODULE] = RLModuleSpec(model_config=model)
    env_config_out = {k: (asdict(v) if isinstance(v, GameParams) else v) for k, v in kwargs.items()}
    config = (
        PPOConfig()
        .environment(register(), env_config=env_config_out)
        .env_runners(
            num_env_runners=int(num_env_runners),
            num_envs_per_env_runner=int(num_envs_per_env_runner),
            rollout_fragment_length=rollout_fragment_length,
        )
        .learners(num_learners=0)
        .multi_agent(
            policies={PURSUER_MODULE, EVADER_MODULE},
            policy_mapping_fn=policy_mapping_fn,
            policies_to_train=trained,
        )
        .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs=specs))
        .training(
            train_batch_size_per_learner=int(train_batch_size),
            minibatch_size=int(minibatch_size),
            num_epochs=int(num_epochs),
            lr=lr,
            gamma=gamma,
        )
        .debugging(seed=seed)
    )
    return config


def build_algorithm(config: PPOConfig) -> Any:
    """The `Algorithm` of ``config`` (``build_algo``, called ``build`` before Ray 2.42)."""
    build = getattr(config, "build_algo", None) or config.build
    return build()


def episode_returns(result: Mapping[str, Any]) -> dict[str, float]:
    """Mean episode return per module from an `Algorithm.train()` result (NaN before the first episode)."""
    env_runners = result.get("env_runners", {})
    per_module = env_runners.get("module_episode_returns_mean", {})
    return {m: float(per_module.get(m, math.nan)) for m in (PURSUER_MODULE, EVADER_MODULE)}
