"""From the paper's pipeline to the project's visual pursuer, one addition at a time, under each sensing preset.

Steps (each adds one thing to the one above it; `VisualPursuer` arguments):

1. Algorithm 1 as printed (``preset="paper"``: the SVD tensor of Eq. 24 on raw 1D points, one frame per
   auxiliary view, no filter, no boundary layer);
2. + Hartley-style normalization of the 1D points;
3. + the structured (Eq. 26) estimator in place of the SVD;
4. + averaged auxiliary views (400 frames asked for; the world gives at most its ``aux_frames``: 1 under
   "paper", 400 under "ideal", 30 under "realistic");
5. + the Kalman filter on the pursuer's odometry;
6. + the boundary layer about the universal surface: the project's default pursuer;
7. the pose fitted to whichever markers are seen, given the pattern (``estimator="pattern"``), in place of the
   trifocal tensor: no auxiliary views needed, so it survives self-occlusion;
8. + the robustness built for the realistic world (``preset="robust"``: distractor rejection by a consensus over
   identities, the drift- and slip-aware filter with the fit's covariance, latency from the frames' timestamps,
   the hysteresis about R_S's edges and the bearing-uncertainty boundary layer; docs/sensing_adversaries.md).

Worlds: the "paper" sensing (exact point projections), the "ideal" one with the league's reference 0.5 px noise,
and the "realistic" one; both cameras; the optimal and the unpredictable evader; the paper's Sec. 6.2 / 6.3
start of each camera plus ``--starts`` league-style starts in the conventional camera's view. Regret = capture
time - game value, over captured games.

``--steps`` plays only the steps given (1-8, e.g. ``--steps 8`` to regenerate one row); the games of a step do
not depend on the others.

Usage: ``pursuit-env study visual-ablation [--starts 20] [--seed 0] [--max-time 12] [--steps 1 .. 8] [--workers 2]``
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from pursuit_env.experiments.arguments import command_parser, positive_float, positive_int

BARE = {"filter": None, "boundary_layer": 0.0}
STEPS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("Algorithm 1 as printed", {"preset": "paper"}),
    ("+ normalization", {"estimator": "svd", "normalize": True, "aux_frames": 1, **BARE}),
    ("+ structured estimator", {"estimator": "constrained-linear", "aux_frames": 1, **BARE}),
    ("+ averaged auxiliary views", {"estimator": "constrained-linear", "aux_frames": 400, **BARE}),
    ("+ filter", {"estimator": "constrained-linear", "aux_frames": 400, "boundary_layer": 0.0}),
    ("+ boundary layer (default pursuer)", {}),
    ("+ pattern estimator", {"estimator": "pattern"}),
    ("+ robustness (robust pursuer)", {"preset": "robust"}),
)
"""The ablation's pursuers, as `VisualPursuer` keyword arguments."""
WORLDS = ("paper", "ideal + 0.5 px", "realistic")
CAMERAS = ("conventional", "omnidirectional")
EVADERS = ("optimal", "unpredictable")
PAPER_START = {"conventional": (1.07, 1.97), "omnidirectional": (1.5, 0.75)}
"""The paper's Sec. 6.2 and 6.3 starts."""


def sensing_of(world: str) -> Any:
    """The `Sensing` of a world's name."""
    from dataclasses import replace

    from pursuit_env.sensing import IDEAL, REFERENCE_NOISE, Sensing

    if world == "ideal + 0.5 px":
        return replace(IDEAL, name=world, noise=REFERENCE_NOISE)
    return Sensing.preset(world)


@dataclass(frozen=True)
class Game:
    step: int
    world: str
    camera: str
    evader: str
    start: tuple[float, float]
    seed: int
    max_time: float


def play(game: Game) -> tuple[Game, bool, float]:
    """(game, captured, regret or NaN)."""
    from policies.registry import make_evader
    from policies.visual import VisualPursuer
    from pursuit_env.envs.simulate import simulate
    from pursuit_env.game.value import game_value

    pursuer = VisualPursuer(game.camera, **STEPS[game.step][1])
    ep = simulate(
        pursuer,
        make_evader(game.evader),
        game.start,
        seed=game.seed,
        sensing=sensing_of(game.world),
        max_time=game.max_time,
    )
    regret = float(ep.capture_time - game_value(*game.start)) if ep.captured else math.nan
    return game, bool(ep.captured), regret


def games(n_starts: int, seed: int, max_time: float, steps: list[int] | None = None) -> list[Game]:
    """Every game of the ablation, or of the ``steps`` given (0-based indices into ``STEPS``)."""
    from pursuit_env.experiments.studies.sensing_ablation import starts

    league = starts(n_starts, seed) if n_starts else []
    out = []
    for camera in CAMERAS:
        points = [PAPER_START[camera], *league]
        for step in range(len(STEPS)) if steps is None else steps:
            for world in WORLDS:
                for evader in EVADERS:
                    out += [
                        Game(step, world, camera, evader, x, seed + 1000 * i, max_time) for i, x in enumerate(points)
                    ]
    return out


def cell(results: list[tuple[Game, bool, float]]) -> str:
    regrets = [r for _, captured, r in results if captured]
    head = f"{len(regrets)}/{len(results)}"
    return f"{head}, {np.mean(regrets):+.3f} / {np.max(regrets):+.3f}" if regrets else head


def tables(rows: list[tuple[Game, bool, float]]) -> list[str]:
    lines = []
    for camera in CAMERAS:
        lines += [
            f"**{camera} camera** (captured / games, mean / max regret in s)",
            "",
            "| pursuer | " + " | ".join(f"{w}, vs {e}" for w in WORLDS for e in EVADERS) + " |",
            "|---|" + "---:|" * (len(WORLDS) * len(EVADERS)),
        ]
        for k in sorted({g.step for g, _, _ in rows}):
            name = STEPS[k][0]
            cells = [
                cell([r for r in rows if r[0].camera == camera and r[0].step == k and r[0].world == w
                      and r[0].evader == e])
                for w in WORLDS
                for e in EVADERS
            ]
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = command_parser("pursuit-env study visual-ablation", __doc__)
    ap.add_argument("--starts", type=int, default=20, help="league-style starts in view, besides the paper's")
    ap.add_argument("--seed", type=int, default=0, help="seed of the starts and of every game")
    ap.add_argument("--max-time", type=positive_float, default=12.0, help="a game's time limit (s)")
    ap.add_argument("--steps", type=int, nargs="+", choices=range(1, len(STEPS) + 1), metavar="STEP",
                    help=f"play only these steps (1-{len(STEPS)}; default: all)")
    ap.add_argument("--workers", type=positive_int, default=2, help="processes")
    args = ap.parse_args(argv)
    if args.starts < 0:
        ap.error(f"argument --starts: expected a non-negative integer, got {args.starts}")
    steps = None if args.steps is None else sorted({k - 1 for k in args.steps})
    todo = games(args.starts, args.seed, args.max_time, steps)
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(play, todo, chunksize=1))
    print(
        f"The paper's start of each camera plus {args.starts} starts in view (seed {args.seed}, r 1.5-4 m), "
        f"max_time {args.max_time:g} s, {len(todo)} games\n"
    )
    print("\n".join(tables(rows)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
