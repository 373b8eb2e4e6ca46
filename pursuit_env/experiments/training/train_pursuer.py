"""Train an RL pursuer with stable-baselines3, a learned baseline for the optimal law (`pursuit-env train-pursuer`).

The agent plays `PursuitEvasion/Pursuer-v0` (state observations: the reduced state (x, y), Eq. 1; actions:
wheel speeds, Eq. 3) against a fixed evader: a scripted one of `policies.registry.SCRIPTED_EVADERS`
(the native vector env for `random`) or a trained evader `model:PATH` (scripts/train_evader.py). The
training reward is minus the elapsed time minus the distance shaping `shaping * (r' - r)/Vp`; evaluation
is the true capture time of `simulate` against `game_value`: regret = capture time - value, per start.

With ``--pursuer-obs bearings`` the agent observes its markers' bearings through ``--camera`` instead
(`PursuitEvasion/PursuerBearings-v0`; the native vector env projects them exactly, with ``--pixel-noise``),
the image-space policy of the paper's future work; evaluation renders that camera's frames (the ideal world,
0.5 px noise) and detects the markers in them.

Example: ``pursuit-env train-pursuer --evader random --timesteps 200000 --out runs/pursuer-random``;
the model is then ``--pursuer model:runs/pursuer-random``.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from policies.registry import SCRIPTED_EVADERS
from pursuit_env.experiments.arguments import command_parser
from pursuit_env.experiments.training.command_line import (
    add_common_arguments,
    add_observation_arguments,
    add_symmetry_argument,
    check_output,
    config_from_args,
    print_result,
)
from pursuit_env.experiments.training.opponents import build_evader
from pursuit_env.experiments.training.trainer import train


def main(argv: Sequence[str] | None = None) -> int:
    parser = command_parser("pursuit-env train-pursuer", __doc__)
    parser.add_argument("--evader", default="random", help=f"fixed evader: {', '.join(SCRIPTED_EVADERS)} or model:PATH")
    add_common_arguments(parser, "runs/pursuer")
    add_symmetry_argument(parser)
    add_observation_arguments(parser)
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    try:
        build_evader(args.evader, trust_model=args.trust_model)  # fail before any work on a bad evader
        check_output(parser, args)
        cfg = config_from_args(args, "pursuer", args.evader, args.start_pool or 0)
        result = train(cfg)
    except ValueError as err:
        parser.exit(2, f"pursuit-env train-pursuer: error: {err}\n")
    print_result(result)
    return 0


__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
