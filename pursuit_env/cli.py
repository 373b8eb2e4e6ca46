"""The pursuit-env command line: play a game, print the game value, and run the experiments.

The composition root's front door: ``play`` and ``value`` are here; every other command is the ``main(argv)``
of a module in `pursuit_env.experiments`, imported only when it runs.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import sys
from collections.abc import Sequence

import numpy as np

from pursuit_env.params import GameParams

EXPERIMENTS = "pursuit_env.experiments"

COMMANDS: dict[str, tuple[str, str]] = {
    "reproduce": (f"{EXPERIMENTS}.reproduce.job", "the paper's Sec. 6 experiments: figures, a GIF, results.md"),
    "train-evader": (f"{EXPERIMENTS}.training.train_evader", "train an adversarial evader with stable-baselines3"),
    "train-pursuer": (f"{EXPERIMENTS}.training.train_pursuer", "train a learned pursuer with stable-baselines3"),
    "self-play": (
        f"{EXPERIMENTS}.training.self_play",
        "a learned pursuer and evader trained in alternation; exploitability per round",
    ),
    "train-rllib": (f"{EXPERIMENTS}.training.train_rllib", "train with RLlib PPO (needs Ray: see the README)"),
    "training-report": (f"{EXPERIMENTS}.training.training_report", "every training number of docs/training.md"),
}
"""Commands that hand their arguments to a module's ``main(argv)``: name -> (module, one-line help)."""

GROUPS: dict[str, tuple[str, dict[str, tuple[str, str]]]] = {
    "benchmark": (
        "benchmarks: the league and the speed figures",
        {
            "league": (f"{EXPERIMENTS}.league", "every pursuer against every evader -> Markdown, CSV, JSON"),
            "speed": (f"{EXPERIMENTS}.speed", "throughput against peers (mpe2, VMAS, a numpy floor)"),
            "visual": (f"{EXPERIMENTS}.bench_visual", "frames/s of the visual pursuer on the Sec. 6.2/6.3 games"),
            "camera": (f"{EXPERIMENTS}.bench_camera", "render, detect and track times per frame"),
            "soak": (f"{EXPERIMENTS}.soak", "10^6 env steps: no exception, no NaN, flat memory"),
            "ray-speedup": (f"{EXPERIMENTS}.league_ray", "the league on 1 and 2 Ray workers (needs Ray)"),
        },
    ),
    "study": (
        "studies that write the tables of docs/",
        {
            "accuracy-trifocal": (f"{EXPERIMENTS}.studies.accuracy_trifocal", "1D trifocal estimators' accuracy"),
            "accuracy-visual": (f"{EXPERIMENTS}.studies.accuracy_visual", "the visual pursuer's estimate, end to end"),
            "accuracy-sensing": (
                f"{EXPERIMENTS}.studies.accuracy_sensing",
                "range error of each visual pipeline under each sensing preset, occlusion on",
            ),
            "learning-curves": (
                f"{EXPERIMENTS}.studies.learning_curves",
                "learned pursuers' held-out capture and regret against training steps (PNG + table)",
            ),
            "boundary-layer": (f"{EXPERIMENTS}.studies.boundary_layer", "regret vs the law's boundary layer"),
            "calibration": (f"{EXPERIMENTS}.studies.calibration_study", "self-calibration accuracy"),
            "calibration-games": (f"{EXPERIMENTS}.studies.calibration_games", "self-calibrated pursuer in play"),
            "theorem2": (f"{EXPERIMENTS}.studies.theorem2", "Theorem 2's field-of-view bound in play"),
            "sensing-images": (f"{EXPERIMENTS}.studies.sensing_images", "the README's images of each sensing preset"),
            "sensing-ablation": (
                f"{EXPERIMENTS}.studies.sensing_ablation",
                "today's visual pursuer under each option of the realistic sensing",
            ),
            "paper-pipeline": (
                f"{EXPERIMENTS}.studies.paper_pipeline",
                "Algorithm 1 as printed: noise amplification, its causes, in play",
            ),
            "visual-ablation": (
                f"{EXPERIMENTS}.studies.visual_ablation",
                "from Algorithm 1 as printed to the default pursuer, under each sensing preset",
            ),
            "robust-guards": (
                f"{EXPERIMENTS}.studies.robust_guards",
                "the robust pursuer's two guards for Theorem 1 on estimates, against the state law",
            ),
            "pattern-estimator": (
                f"{EXPERIMENTS}.studies.pattern_estimator",
                "the pattern estimator vs the trifocal tensor through occlusion and with several targets",
            ),
        },
    ),
}
"""Command groups (``pursuit-env benchmark league ...``): name -> (help, {sub-command: (module, help)})."""


def parse_point(text: str) -> tuple[float, float]:
    """Parse ``X,Y`` into two finite floats."""
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"expected X,Y (two numbers), got {text!r}") from err
    if not (math.isfinite(x) and math.isfinite(y)):
        raise argparse.ArgumentTypeError(f"X,Y must be finite, got {text!r}")
    return x, y


POINT_OPTIONS = ("--start",)
"""Options whose argument is a point ``X,Y``: see ``join_point_options``."""


def join_point_options(argv: Sequence[str], options: Sequence[str] = POINT_OPTIONS) -> list[str]:
    """``--start X,Y`` -> ``--start=X,Y`` where ``X,Y`` parses as a point (``parse_point``).

    argparse takes an argument that starts with '-' and is not a plain negative number (``-3,0``) for an
    option; joined, ``--start -3,0`` works. Anything else is left for argparse to accept or reject.
    """
    out: list[str] = []
    argv = list(argv)
    i = 0
    while i < len(argv):
        if argv[i] in options and i + 1 < len(argv):
            try:
                parse_point(argv[i + 1])
            except argparse.ArgumentTypeError:
                pass
            else:
                out.append(f"{argv[i]}={argv[i + 1]}")
                i += 2
                continue
        out.append(argv[i])
        i += 1
    return out


def _add_params(p: argparse.ArgumentParser) -> None:
    d = GameParams()
    p.add_argument("--vp", type=float, default=d.v_pursuer, help="pursuer speed Vp (m/s)")
    p.add_argument("--ve", type=float, default=d.v_evader, help="evader speed Ve (m/s)")
    p.add_argument("--b", type=float, default=d.b, help="half wheel base b (m)")
    p.add_argument("--l", type=float, default=d.l, help="capture distance l (m)")


def _params(args: argparse.Namespace) -> GameParams:
    return GameParams(v_pursuer=args.vp, v_evader=args.ve, b=args.b, l=args.l)


def build_parser() -> argparse.ArgumentParser:
    from pursuit_env.experiments.arguments import HelpFormatter, command_parser, non_negative_float, positive_float

    parser = command_parser("pursuit-env", __doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    play = sub.add_parser("play", help="play one game and print its outcome", formatter_class=HelpFormatter)
    play.add_argument(
        "--pursuer",
        default="feedback",
        help="feedback, open-loop, pure-pursuit, visual-conventional, visual-omni, model:PATH",
    )
    play.add_argument(
        "--evader",
        default="optimal",
        help="optimal, unpredictable, random, straight:HEADING, dispersal-juke, "
        "universal-juke, barrier-hugger, model:PATH",
    )
    play.add_argument("--start", type=parse_point, default=(1.08, 0.0), help="evader's reduced state X,Y (m)")
    play.add_argument("--dt", type=positive_float, default=0.01, help="time step (s)")
    play.add_argument("--max-time", type=positive_float, default=20.0, help="time limit of the game (s)")
    play.add_argument("--seed", type=int, default=0, help="seed of the game's one random generator")
    play.add_argument(
        "--sensing", choices=("ideal", "paper", "realistic"), default="ideal", help="the world's sensing preset"
    )
    play.add_argument(
        "--noise-px",
        type=non_negative_float,
        default=None,
        help="image noise (px std on each marker centre) of the camera's frames (default: 0.5 with the ideal "
        "sensing, the reference; the preset's own with the others)",
    )
    play.add_argument(
        "--evader-body",
        choices=("velocity", "fixed", "facing", "controlled"),
        default=None,
        help="how the evader's body (its markers) turns (default: the evader's own mode, else velocity; the sensing "
        "adversaries and models trained with a controlled body turn it themselves)",
    )
    play.add_argument("--json", action="store_true", help="print a JSON object")
    play.add_argument(
        "--trust-model",
        action="store_true",
        help="let model:PATH load SB3's own .zip where there is no safe export (.npz + .json); loading such a zip "
        "runs code from the file: only for models you trust (docs/models.md)",
    )
    _add_params(play)
    value = sub.add_parser(
        "value", help="print the game value (optimal capture time) of a state", formatter_class=HelpFormatter
    )
    value.add_argument("--start", type=parse_point, required=True, help="reduced state X,Y (m)")
    value.add_argument("--json", action="store_true", help="print a JSON object")
    _add_params(value)
    for name, (_, text) in COMMANDS.items():
        sub.add_parser(name, help=text, add_help=False)
    for name, (text, _) in GROUPS.items():
        sub.add_parser(name, help=text, add_help=False)
    return parser


def _run_module(module: str, argv: Sequence[str]) -> int:
    return int(importlib.import_module(module).main(list(argv)) or 0)


def _group_main(group: str, argv: Sequence[str]) -> int:
    from pursuit_env.experiments.arguments import command_parser

    text, members = GROUPS[group]
    parser = command_parser(f"pursuit-env {group}", text)
    sub = parser.add_subparsers(dest="which", required=True, metavar="NAME")
    for name, (_, help_text) in members.items():
        sub.add_parser(name, help=help_text, add_help=False)
    if not argv or argv[0] not in members:
        parser.parse_args(argv)  # prints the usage and the choices (exit 0 for --help, 2 otherwise)
        return 2
    return _run_module(members[argv[0]][0], argv[1:])


def _play(args: argparse.Namespace) -> int:
    from policies.registry import make_evader, make_pursuer
    from pursuit_env.envs.simulate import simulate
    from pursuit_env.game.value import game_value

    params = _params(args)
    trust = args.trust_model
    pursuer, evader = make_pursuer(args.pursuer, trust_model=trust), make_evader(args.evader, trust_model=trust)
    from dataclasses import replace

    from pursuit_env.cameras import ImageNoise
    from pursuit_env.sensing import Sensing

    sensing = Sensing.preset(args.sensing)
    if args.noise_px is None and args.sensing == "ideal":
        args.noise_px = 0.5  # the visual pursuers' reference noise in the ideal world
    if args.noise_px is not None:
        sensing = replace(sensing, noise=ImageNoise(pixel_std=args.noise_px) if args.noise_px > 0 else None)
    ep = simulate(
        pursuer,
        evader,
        args.start,
        params=params,
        dt=args.dt,
        max_time=args.max_time,
        seed=args.seed,
        sensing=sensing,
        evader_body=args.evader_body,
    )
    value = float(game_value(*args.start, params))
    out = {
        "pursuer": args.pursuer,
        "evader": args.evader,
        "start": list(args.start),
        "captured": bool(ep.captured),
        "capture_time": float(ep.capture_time) if ep.captured else None,
        "game_value": value,
        "regret": float(ep.capture_time - value) if ep.captured else None,
        "final_distance": float(ep.distance[-1]),
        "duration": ep.duration,
    }
    if args.json:
        print(json.dumps(out))
    elif ep.captured:
        print(
            f"{args.pursuer} captured {args.evader} from {args.start} at t = {ep.capture_time:.4f} s "
            f"(game value {value:.4f} s, regret {ep.capture_time - value:+.4f} s)"
        )
    else:
        print(
            f"{args.pursuer} did not capture {args.evader} from {args.start} within {ep.duration:.2f} s "
            f"(final distance {ep.distance[-1]:.3f} m; game value {value:.4f} s)"
        )
    return 0


def _value(args: argparse.Namespace) -> int:
    """Print the game value; parameters outside ``GameParams.closed_form_value`` are refused (exit 2, the
    condition named) rather than given a wrong number."""
    from pursuit_env.game.partition import REGION_NAMES, classify
    from pursuit_env.game.value import game_value

    params = _params(args)
    v = float(game_value(*args.start, params, method="exact"))
    region = REGION_NAMES[int(classify(np.array(args.start), params))]
    if args.json:
        print(json.dumps({"start": list(args.start), "game_value": v, "region": region}))
    else:
        print(f"game value at {args.start}: {v:.6f} s (region {region})")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in COMMANDS:
        return _run_module(COMMANDS[argv[0]][0], argv[1:])
    if argv and argv[0] in GROUPS:
        return _group_main(argv[0], argv[1:])
    parser = build_parser()
    args = parser.parse_args(join_point_options(argv))
    try:
        return _play(args) if args.command == "play" else _value(args)
    except ValueError as err:
        parser.exit(2, f"pursuit-env: error: {err}\n")


if __name__ == "__main__":
    raise SystemExit(main())
