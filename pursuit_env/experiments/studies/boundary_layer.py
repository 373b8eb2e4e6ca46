"""The visual pursuers' regret against the optimal evader as a function of the law's boundary layer.

Plays ``VisualPursuer(camera, boundary_layer=k)`` against ``OptimalEvader`` from the league's starts (the same
starts and seeds as ``pursuit-env benchmark league``: ``league_starts(n, seed)``, game seed ``seed + 1000 i``)
and prints the mean and max regret (capture time - game value) per camera, width and start set: the table of
docs/visual.md, "Boundary layer".

Usage: ``pursuit-env study boundary-layer [--values 0 0.2 0.3 0.4] [--seeds 0 1 2 3] [--starts 20]``
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor

from pursuit_env.experiments.arguments import command_parser, positive_int
from pursuit_env.experiments.league import league_starts, start_cone
from pursuit_env.sensing import REFERENCE_NOISE

CAMERAS = {"conventional": "visual-conventional", "omnidirectional": "visual-omni"}


def regret(task: tuple[str, float, tuple[float, float], int]) -> float:
    """Capture time minus game value of one game (inf if not captured)."""
    from policies.evaders import OptimalEvader
    from policies.visual import VisualPursuer
    from pursuit_env.envs.simulate import simulate
    from pursuit_env.game.value import game_value

    camera, layer, start, seed = task
    ep = simulate(VisualPursuer(camera, boundary_layer=layer), OptimalEvader(), start, seed=seed, noise=REFERENCE_NOISE)
    return float(ep.capture_time - game_value(*start)) if ep.captured else math.inf


def main(argv: Sequence[str] | None = None) -> int:
    ap = command_parser("pursuit-env study boundary-layer", __doc__)
    ap.add_argument(
        "--values",
        type=float,
        nargs="+",
        default=[0.0, 0.2, 0.3, 0.4],
        help="boundary-layer widths (units of the bearing noise)",
    )
    ap.add_argument("--seeds", type=int, nargs="+", default=[0], help="start-set seeds (the league's)")
    ap.add_argument("--starts", type=positive_int, default=20, help="starts per seed")
    ap.add_argument("--cameras", nargs="+", choices=sorted(CAMERAS), default=list(CAMERAS), help="cameras to play")
    ap.add_argument("--workers", type=positive_int, default=os.cpu_count() or 1, help="processes")
    args = ap.parse_args(argv)
    print("| camera | start seed | boundary_layer (x sigma_b) | games | mean regret (s) | max regret (s) |")
    print("|---|---:|---:|---:|---:|---:|")
    with ProcessPoolExecutor(args.workers) as pool:
        for camera in args.cameras:
            for seed in args.seeds:
                starts = league_starts(args.starts, seed, half_angle=start_cone(CAMERAS[camera]))
                for layer in args.values:
                    tasks = [(camera, layer, (float(x), float(y)), seed + 1000 * i) for i, (x, y) in enumerate(starts)]
                    r = list(pool.map(regret, tasks))
                    print(
                        f"| {camera} | {seed} | {layer:g} | {len(r)} | {sum(r) / len(r):+.4f} | {max(r):+.4f} |",
                        flush=True,
                    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
