"""The command line shared by train-evader and train-pursuer: common flags, their config, the result line."""

from __future__ import annotations

import argparse

from policies.learned import model_files
from policies.model_io.metadata import PURSUER_OBS
from pursuit_env.cameras.models import CAMERA_PRESETS
from pursuit_env.cameras.strip import DEFAULT_STRIP_WIDTH, StripCamera
from pursuit_env.envs import spaces as sp
from pursuit_env.experiments.arguments import (
    add_overwrite,
    non_negative_float,
    non_negative_int,
    positive_float,
    positive_int,
    prepare_output,
)
from pursuit_env.experiments.training.config import ALGOS, FEATURES, SYMMETRIES, VEC_ENV_KINDS, TrainConfig
from pursuit_env.experiments.training.evaluation import _signed
from pursuit_env.experiments.training.trainer import TrainResult
from pursuit_env.params import GameParams

# --- command line ----------------------------------------------------------------------------------------------


def shaping_option(text: str) -> float | str:
    """--shaping: "value", or a non-negative weight of the distance shaping."""
    return "value" if text == "value" else non_negative_float(text)


def curriculum_option(text: str) -> tuple[float, float, int]:
    """--curriculum r0:r1:steps (the numbers' ranges are checked by TrainConfig)."""
    from pursuit_env.experiments.training.starts import parse_curriculum

    try:
        return parse_curriculum(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from err


def ent_coef_option(text: str) -> float | str:
    """--ent-coef: a non-negative number, or SAC's "auto" / "auto_X" (checked by TrainConfig)."""
    if text == "auto" or text.startswith("auto_"):
        return text
    return non_negative_float(text)


def net_arch_option(text: str) -> tuple[int, ...]:
    """--net-arch W1,W2,...: the MLP's hidden layer widths."""
    try:
        widths = tuple(int(w) for w in text.split(","))
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"net-arch must be comma-separated widths (256,256), got {text!r}") from err
    if not widths or min(widths) < 1:
        raise argparse.ArgumentTypeError(f"net-arch widths must be positive, got {text!r}")
    return widths


TRAINING_OUTPUTS = ["model.zip", "model.json", "model.npz", "checkpoints", "tb"]
"""What a training run writes into --out (a second run into the same folder needs --overwrite)."""


def add_common_arguments(p: argparse.ArgumentParser, default_out: str) -> None:
    """Flags shared by train-evader and train-pursuer."""
    d = GameParams()
    p.add_argument("--algo", choices=ALGOS, default="ppo", help="SB3 algorithm")
    p.add_argument("--timesteps", type=positive_int, default=100_000, help="training steps (all envs together)")
    p.add_argument("--n-envs", type=positive_int, default=8, help="parallel envs")
    p.add_argument("--vec-env", choices=VEC_ENV_KINDS, default="auto", help="native numpy env, subproc or dummy")
    p.add_argument("--seed", type=int, default=0, help="seed of the model, the envs and the training starts")
    p.add_argument("--dt", type=positive_float, default=0.05, help="time step of training (s)")
    p.add_argument("--eval-dt", type=positive_float, default=None, help="time step of evaluation (default: --dt)")
    p.add_argument("--max-time", type=positive_float, default=20.0, help="episode length limit (s)")
    p.add_argument(
        "--start-radius-max", type=positive_float, default=sp.DEFAULT_START_RADIUS_MAX, help="starts within (m)"
    )
    p.add_argument(
        "--start-pool", type=non_negative_int, default=None, help="K fixed training starts (0: continuous annulus)"
    )
    p.add_argument(
        "--shaping",
        type=shaping_option,
        default=1.0,
        help="reward shaping: a distance-shaping weight, or 'value' (potential = the game value)",
    )
    p.add_argument(
        "--curriculum",
        type=curriculum_option,
        default=None,
        help="r0:r1:steps: the starts' outer radius grows linearly from r0 to r1 (<= --start-radius-max) over "
        "the first steps training steps (default: none, the whole annulus from the start)",
    )
    p.add_argument("--net-arch", type=net_arch_option, default=(64, 64), help="hidden layer widths, e.g. 256,256")
    p.add_argument("--gamma", type=positive_float, default=0.99, help="discount factor, in (0, 1]")
    p.add_argument(
        "--ent-coef",
        type=ent_coef_option,
        default=None,
        help="entropy coefficient: a number (PPO, A2C, SAC) or SAC's 'auto' / 'auto_X' (default: SB3's)",
    )
    p.add_argument(
        "--target-kl",
        type=positive_float,
        default=None,
        help="PPO: stop an update's epochs once the approximate KL divergence exceeds 1.5 x this (default: none)",
    )
    p.add_argument(
        "--normalize-reward",
        action="store_true",
        help="train on rewards divided by a running std of the discounted return (VecNormalize, rewards only)",
    )
    p.add_argument("--learning-rate", type=positive_float, default=3e-4, help="the optimizer's learning rate")
    p.add_argument("--eval-freq", type=non_negative_int, default=0, help="evaluate every N steps (0: only at the end)")
    p.add_argument("--eval-starts", type=positive_int, default=12, help="held-out evaluation starts")
    p.add_argument("--eval-seed", type=int, default=12345, help="seed of the held-out evaluation starts")
    p.add_argument("--checkpoint-freq", type=non_negative_int, default=0, help="checkpoint every N steps (0: none)")
    p.add_argument(
        "--out",
        default=default_out,
        help="output folder: model.npz + model.json (the safe export), model.zip (SB3's, to resume), checkpoints/, tb/",
    )
    add_overwrite(p)
    p.add_argument(
        "--trust-model",
        action="store_true",
        help="a model:PATH opponent may load from SB3's own .zip where it has no safe export; runs code from the file",
    )
    p.add_argument("--no-tensorboard", action="store_true", help="no TensorBoard logs in --out/tb")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--verbose", type=non_negative_int, default=1, help="0 quiet, 1 the summary, 2 SB3's logs too")
    p.add_argument("--vp", type=positive_float, default=d.v_pursuer, help="pursuer speed Vp (m/s)")
    p.add_argument("--ve", type=positive_float, default=d.v_evader, help="evader speed Ve (m/s)")
    p.add_argument("--b", type=positive_float, default=d.b, help="half wheel base b (m)")
    p.add_argument("--l", type=positive_float, default=d.l, help="capture distance l (m)")


def add_symmetry_argument(p: argparse.ArgumentParser, default: str = "none") -> None:
    """--symmetry: the pursuer's mirror fold (`policies.symmetry`; train-pursuer and self-play)."""
    p.add_argument(
        "--symmetry",
        choices=SYMMETRIES,
        default=default,
        help="fold the observed state by the law's mirror symmetries and unfold the wheel speeds: 'front-back' "
        "(y -> |y|, wheels negated for y < 0) or 'mirror' (also x -> |x|, wheels swapped for x < 0); "
        f"default {default}",
    )


def add_observation_arguments(p: argparse.ArgumentParser) -> None:
    """--pursuer-obs, --camera, --pixel-noise: what a learning pursuer observes (train-pursuer only)."""
    p.add_argument(
        "--pursuer-obs",
        choices=PURSUER_OBS,
        default="state",
        help="the pursuer's observation: the reduced state, or its markers' bearings (no state estimate)",
    )
    p.add_argument(
        "--camera", choices=CAMERA_PRESETS, default="conventional", help="the camera of a bearings pursuer"
    )
    p.add_argument(
        "--pixel-noise",
        type=non_negative_float,
        default=0.0,
        help="px of Gaussian noise per marker on the native env's exact bearings, or on the strip's marker "
        "centres (default 0)",
    )
    p.add_argument(
        "--features",
        choices=FEATURES,
        default="mlp",
        help="the network's input stage: 'cnn' puts a circular 1D CNN (policies.strip_cnn) before the MLP of a strip "
        "pursuer (PPO, A2C); default mlp",
    )
    p.add_argument(
        "--strip-width", type=positive_int, default=DEFAULT_STRIP_WIDTH, help="pixels of the one-row strip camera"
    )
    p.add_argument(
        "--intensity-noise",
        type=non_negative_float,
        default=0.0,
        help="Gaussian noise per strip pixel, as a fraction of full scale (default 0)",
    )


def check_output(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Refuse an --out that is a file, cannot be made, or holds an earlier run (without --overwrite)."""
    prepare_output(parser, args.out, args.overwrite, TRAINING_OUTPUTS)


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
        trust_model=args.trust_model,
        sensing=getattr(args, "sensing", "ideal"),
        evader_body=getattr(args, "evader_body", "velocity"),
        curriculum=getattr(args, "curriculum", None),
        net_arch=tuple(getattr(args, "net_arch", (64, 64))),
        symmetry=getattr(args, "symmetry", "none"),
        pursuer_obs=getattr(args, "pursuer_obs", "state"),
        camera=getattr(args, "camera", "conventional"),
        pixel_noise=getattr(args, "pixel_noise", 0.0),
        strip=strip_camera(args),
        ent_coef=getattr(args, "ent_coef", None),
        normalize_reward=getattr(args, "normalize_reward", False),
        target_kl=getattr(args, "target_kl", None),
        features=getattr(args, "features", "mlp"),
    )


def strip_camera(args: argparse.Namespace) -> StripCamera:
    """The --strip-width / --pixel-noise / --intensity-noise strip camera (the defaults without those flags)."""
    if getattr(args, "pursuer_obs", "state") != "strip":
        return StripCamera()
    return StripCamera(
        width=args.strip_width, position_noise=args.pixel_noise, intensity_noise=args.intensity_noise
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


__all__ = [
    "TRAINING_OUTPUTS",
    "add_common_arguments",
    "add_observation_arguments",
    "add_symmetry_argument",
    "check_output",
    "config_from_args",
    "print_result",
]
