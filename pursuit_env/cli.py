"""The ``pursuit-env`` command line: play a game, print the game value, and the project's scripts."""

from __future__ import annotations

import argparse
import importlib
import json
import math
import sys
from collections.abc import Sequence

import numpy as np

from pursuit_env.params import GameParams

# Subcommands implemented by scripts/ modules (each has ``main(argv) -> int``).
SCRIPT_COMMANDS = {
    "reproduce": "scripts.reproduce_paper",
    "benchmark": "scripts.benchmark",
    "train-evader": "scripts.train_evader",
    "train-pursuer": "scripts.train_pursuer",
    "train-rllib": "scripts.train_rllib",
}


def parse_point(text: str) -> tuple[float, float]:
    """Parse ``X,Y`` into two finite floats."""
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"expected X,Y (two numbers), got {text!r}") from err
    if not (math.isfinite(x) and math.isfinite(y)):
        raise argparse.ArgumentTypeError(f"X,Y must be finite, got {text!r}")
    return x, y


def _add_params(p: argparse.ArgumentParser) -> None:
    d = GameParams()
    p.add_argument("--vp", type=float, default=d.v_pursuer, help="pursuer speed Vp (m/s)")
    p.add_argument("--ve", type=float, default=d.v_evader, help="evader speed Ve (m/s)")
    p.add_argument("--b", type=float, default=d.b, help="half wheel base b (m)")
    p.add_argument("--l", type=float, default=d.l, help="capture distance l (m)")


def _params(args: argparse.Namespace) -> GameParams:
    return GameParams(v_pursuer=args.vp, v_evader=args.ve, b=args.b, l=args.l)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pursuit-env", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    play = sub.add_parser("play", help="play one game and print its outcome")
    play.add_argument("--pursuer", default="feedback", help="feedback, open-loop, pure-pursuit, visual-...")
    play.add_argument("--evader", default="optimal", help="optimal, random, straight:HEADING, ...")
    play.add_argument("--start", type=parse_point, default=(1.08, 0.0), help="evader's reduced state X,Y")
    play.add_argument("--dt", type=float, default=0.01)
    play.add_argument("--max-time", type=float, default=20.0)
    play.add_argument("--seed", type=int, default=0)
    play.add_argument("--json", action="store_true", help="print a JSON object")
    _add_params(play)
    value = sub.add_parser("value", help="print the game value (optimal capture time) of a state")
    value.add_argument("--start", type=parse_point, required=True, help="reduced state X,Y")
    value.add_argument("--json", action="store_true")
    _add_params(value)
    for name in SCRIPT_COMMANDS:
        sub.add_parser(name, help=f"see `pursuit-env {name} --help`", add_help=False)
    return parser


def _play(args: argparse.Namespace) -> int:
    from policies.registry import make_evader, make_pursuer
    from pursuit_env.game.simulate import simulate
    from pursuit_env.game.value import game_value

    params = _params(args)
    pursuer, evader = make_pursuer(args.pursuer), make_evader(args.evader)
    ep = simulate(
        pursuer, evader, args.start, params=params, dt=args.dt, max_time=args.max_time, seed=args.seed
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
    from pursuit_env.game.partition import REGION_NAMES, classify
    from pursuit_env.game.value import game_value

    params = _params(args)
    v = float(game_value(*args.start, params))
    region = REGION_NAMES[int(classify(np.array(args.start), params))]
    if args.json:
        print(json.dumps({"start": list(args.start), "game_value": v, "region": region}))
    else:
        print(f"game value at {args.start}: {v:.6f} s (region {region})")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in SCRIPT_COMMANDS:
        module = importlib.import_module(SCRIPT_COMMANDS[argv[0]])
        return int(module.main(argv[1:]) or 0)
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return _play(args) if args.command == "play" else _value(args)
    except ValueError as err:
        parser.exit(2, f"pursuit-env: error: {err}\n")


if __name__ == "__main__":
    raise SystemExit(main())
