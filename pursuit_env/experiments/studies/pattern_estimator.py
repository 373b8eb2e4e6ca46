"""The pattern estimator against the trifocal tensor, through self-occlusion and with several targets.

`VisualPursuer(estimator="pattern")` fits the evader's pose to whichever markers are seen, given the pattern
(`pursuit_env.vision.pattern_pose`); the default pursuer estimates with the 1D trifocal tensor, which needs the
markers common to both auxiliary views and the current one, and refuses several targets. Both play the optimal
evader from the sensing ablation's starts in view, in the ideal world with the reference 0.5 px noise, with
self-occlusion, and with four targets around the body (Sec. 5's remedy). Regret = capture time - game value.
The table of docs/visual.md, "The pattern estimator".

Usage: ``pursuit-env study pattern-estimator [--starts 3] [--seed 0] [--max-time 12] [--workers 2]``
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace

from pursuit_env.experiments.arguments import command_parser, positive_float, positive_int
from pursuit_env.sensing import IDEAL, REFERENCE_NOISE, Sensing

BASE = replace(IDEAL, name="ideal", noise=REFERENCE_NOISE)
WORLDS: tuple[Sensing, ...] = (
    BASE,
    replace(BASE, name="ideal + self-occlusion", occlusion=True),
    replace(BASE, name="ideal + self-occlusion, targets=4", occlusion=True, targets=4),
    replace(BASE, name="ideal, targets=4", targets=4),
)
CAMERAS = ("conventional", "omnidirectional")
ESTIMATORS = ("constrained-linear", "pattern")


@dataclass(frozen=True)
class Game:
    world: int
    camera: str
    estimator: str
    start: tuple[float, float]
    seed: int
    max_time: float


def play(game: Game) -> tuple[Game, str]:
    """(game, its table cell: the regret, "not captured" or why the pursuer refused)."""
    from policies.evaders import OptimalEvader
    from policies.visual import VisualPursuer
    from pursuit_env.envs.simulate import simulate
    from pursuit_env.game.value import game_value

    try:
        ep = simulate(
            VisualPursuer(game.camera, estimator=game.estimator),
            OptimalEvader(),
            game.start,
            seed=game.seed,
            sensing=WORLDS[game.world],
            max_time=game.max_time,
        )
    except ValueError as err:
        if "one target" in str(err):
            return game, "refused (one target only)"
        raise
    return game, f"{ep.capture_time - float(game_value(*game.start)):+.3f}" if ep.captured else "not captured"


def main(argv: list[str] | None = None) -> int:
    from pursuit_env.experiments.studies.sensing_ablation import starts

    ap = command_parser("pursuit-env study pattern-estimator", __doc__)
    ap.add_argument("--starts", type=positive_int, default=3, help="starts in view (the sensing ablation's)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the starts and of every game")
    ap.add_argument("--max-time", type=positive_float, default=12.0, help="a game's time limit (s)")
    ap.add_argument("--workers", type=positive_int, default=2, help="processes")
    args = ap.parse_args(argv)
    points = starts(args.starts, args.seed)
    games = [
        Game(w, c, e, x, args.seed + 1000 * i, args.max_time)
        for w in range(len(WORLDS))
        for c in CAMERAS
        for e in ESTIMATORS
        for i, x in enumerate(points)
    ]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(play, games, chunksize=1))
    print(
        f"Against the optimal evader from {args.starts} starts in view (seed {args.seed}), 0.5 px, max_time "
        f"{args.max_time:g} s; regret (s) per start\n"
    )
    print("| world | camera | trifocal (default) | pattern |")
    print("|---|---|---|---|")
    for w, world in enumerate(WORLDS):
        for camera in CAMERAS:
            cells = []
            for estimator in ESTIMATORS:
                mine = [cell for g, cell in rows if g.world == w and g.camera == camera and g.estimator == estimator]
                refused = [c for c in mine if c.startswith("refused")]
                cells.append(refused[0] if len(refused) == len(mine) else ", ".join(mine))
            print(f"| {world.name} | {camera} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
