"""The command line shared by train-evader and train-pursuer: common flags, their config, the result line."""

from __future__ import annotations

import argparse

from policies.learned import model_files
from pursuit_env.envs import spaces as sp
from pursuit_env.experiments.training.config import ALGOS, VEC_ENV_KINDS, TrainConfig
from pursuit_env.experiments.training.evaluation import _signed
from pursuit_env.experiments.training.trainer import TrainResult
from pursuit_env.params import GameParams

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
    p.add_argument(
        "--out",
        default=default_out,
        help="output folder: model.npz + model.json (the safe export), model.zip (SB3's, to resume), checkpoints/, tb/",
    )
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


def print_result(result: TrainResult) -> None:
    """One summary line for the final evaluation, and where the model went."""
    meta = result.metadata
    files = model_files(result.model_path)
    s = meta["final_evaluation"]["summary"]
    opponent = meta.get("pursuer", meta.get("evader"))
    print(
        f"{meta['role']} ({meta['algo']}, {meta['num_timesteps']} steps, seed {meta['seed']}) vs {opponent}: "
        f"captured {s['captured']}/{s['n']}, mean regret {_signed(s['mean_regret'])}, "
        f"max regret {_signed(s['max_regret'])}, mean stretch {_signed(s['mean_stretch'])}; "
        f"saved {files.weights} + {files.metadata.name} (safe export) and {files.zip.name} (SB3, to resume) "
        f"({meta['wall_time_s']:.1f} s)"
    )


__all__ = ["add_common_arguments", "config_from_args", "print_result"]
