"""Train an adversarial evader with stable-baselines3 against a fixed pursuer (`pursuit-env train-evader`).

The agent plays `PursuitEvasion/Evader-v0` (Secs. 2-4) against one of `PURSUER_CHOICES`. Training may use
the env's potential-based distance shaping `shaping * (r' - r)/Vp` on top of the survival time (on a
captured episode it adds the constant `shaping * (l - r0)/Vp`, so it does not change which policy is
best); evaluation always uses the true capture time of `simulate`, compared with `game_value` (the
optimal capture time, Isaacs): regret = capture time - value, per start.

This module holds only the command line; the machinery shared with `train_pursuer` lives beside it:
`config` (TrainConfig), `opponents` (the cached open-loop pursuer), `starts` (the start distributions),
`sb3_vec_env` (the SB3 adapter of the native vector env), `training_envs`, `evaluation`, `callbacks`,
`trainer` (`train`) and `command_line` (the common flags).

Example: ``pursuit-env train-evader --pursuer pure-pursuit --timesteps 100000 --out runs/evader-pp``;
the model is then ``--evader model:runs/evader-pp`` in ``play`` and in the benchmark. A sensing adversary
(issue 15): ``--pursuer visual-conventional:paper --sensing realistic --evader-body controlled`` trains an
evader that also turns its body, against Algorithm 1 as printed in the realistic world.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from dataclasses import asdict

from pursuit_env.experiments.arguments import command_parser
from pursuit_env.experiments.training.command_line import (
    add_common_arguments,
    check_output,
    config_from_args,
    print_result,
)
from pursuit_env.experiments.training.opponents import PURSUER_CHOICES, build_pursuer
from pursuit_env.experiments.training.trainer import train
from pursuit_env.sensing import SENSING_PRESETS


def main(argv: Sequence[str] | None = None) -> int:
    parser = command_parser("pursuit-env train-evader", __doc__)
    parser.add_argument("--pursuer", default="feedback", help=f"fixed pursuer: {', '.join(PURSUER_CHOICES)}")
    parser.add_argument(
        "--sensing",
        choices=SENSING_PRESETS,
        default="ideal",
        help="the world's sensing preset, for a visual pursuer (ideal: with the reference 0.5 px noise)",
    )
    parser.add_argument(
        "--evader-body",
        choices=("velocity", "controlled"),
        default="velocity",
        help="controlled: the evader also turns its body (a third action, as in Evader-v1) to hide its markers",
    )
    add_common_arguments(parser, "runs/evader")
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    pool = args.start_pool if args.start_pool is not None else (64 if args.pursuer == "open-loop" else 0)
    try:
        build_pursuer(args.pursuer, trust_model=args.trust_model)  # fail before any work on a bad pursuer
        check_output(parser, args)
        cfg = config_from_args(args, "evader", args.pursuer, pool)
        result = train(cfg)
    except ValueError as err:
        parser.exit(2, f"pursuit-env train-evader: error: {err}\n")
    print_result(result)
    if args.verbose > 1:
        print(json.dumps(asdict(cfg), default=str))
    return 0


__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
