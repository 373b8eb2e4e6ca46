"""What each option of the realistic sensing preset does to today's visual pursuer (docs/sensing.md).

The landed `VisualPursuer` (the 1D-trifocal-tensor pipeline, the filter, the boundary layer) plays the optimal
and the straight-line evader from starts in its view, in the ideal world with the reference 0.5 px noise, then
with one option of the realistic preset switched on at a time, then under the whole preset. A row names exactly
the world it was played in; the pursuer is the same in every row (it adopts the world's camera model, lens
distortion included). Regret = capture time - game value, over captured games.

Usage: ``pursuit-env study sensing-ablation [--starts 4] [--seed 0] [--max-time 12] [--workers 2]``
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace

import numpy as np

from pursuit_env.experiments.arguments import command_parser, positive_float, positive_int
from pursuit_env.sensing import IDEAL, REALISTIC, REFERENCE_NOISE, Sensing

PURSUERS = ("visual-conventional", "visual-omni")
EVADERS = ("optimal", "straight:0.3")

BASELINE = replace(IDEAL, name="ideal + 0.5 px", noise=REFERENCE_NOISE)
OPTIONS = (
    "aux_frames",
    "occlusion",
    "scene",
    "distortion",
    "motion_blur",
    "latency_frames",
    "frame_drop_probability",
    "odometry",
)
"""The realistic preset's options, each switched on alone on top of `BASELINE` (noise is the baseline's)."""


def worlds() -> list[Sensing]:
    """The baseline, each option of the realistic preset alone, and the whole preset."""
    out = [BASELINE]
    for option in OPTIONS:
        value = getattr(REALISTIC, option)
        out.append(replace(BASELINE, name=f"+ {option} = {value}", **{option: value}))
    out.append(REALISTIC)
    return out


@dataclass(frozen=True)
class Game:
    world: int
    sensing: Sensing
    pursuer: str
    evader: str
    start: tuple[float, float]
    seed: int
    max_time: float


def play(game: Game) -> tuple[int, str, str, bool, float]:
    """(world index, pursuer, evader, captured, regret or NaN)."""
    from policies.registry import make_evader, make_pursuer
    from pursuit_env.envs.simulate import simulate
    from pursuit_env.game.value import game_value

    ep = simulate(
        make_pursuer(game.pursuer),
        make_evader(game.evader),
        game.start,
        seed=game.seed,
        sensing=game.sensing,
        max_time=game.max_time,
    )
    regret = float(ep.capture_time - game_value(*game.start)) if ep.captured else math.nan
    return game.world, game.pursuer, game.evader, bool(ep.captured), regret


def starts(n: int, seed: int) -> list[tuple[float, float]]:
    """``n`` starts within 90 % of the conventional camera's half-FOV, 1.5-4 m (the league's premise)."""
    from policies.registry import make_pursuer

    half = 0.9 * make_pursuer("visual-conventional").camera.half_fov
    rng = np.random.default_rng(seed)
    r = rng.uniform(1.5, 4.0, n)
    phi = rng.uniform(-half, half, n)
    return [(float(a * math.sin(b)), float(a * math.cos(b))) for a, b in zip(r, phi, strict=True)]


def main(argv: list[str] | None = None) -> int:
    ap = command_parser("pursuit-env study sensing-ablation", __doc__)
    ap.add_argument("--starts", type=positive_int, default=4, help="starts per (world, pursuer, evader)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the starts and of every game")
    ap.add_argument("--max-time", type=positive_float, default=12.0, help="a game's time limit (s)")
    ap.add_argument("--workers", type=positive_int, default=2, help="processes")
    args = ap.parse_args(argv)
    ws = worlds()
    points = starts(args.starts, args.seed)
    games = [
        Game(w, s, p, e, x, args.seed + 1000 * i, args.max_time)
        for w, s in enumerate(ws)
        for p in PURSUERS
        for e in EVADERS
        for i, x in enumerate(points)
    ]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(play, games, chunksize=1))
    print(
        f"{args.starts} starts in view (seed {args.seed}, r 1.5-4 m), max_time {args.max_time:g} s; "
        "captured / games, and mean / max regret (s) over captured games\n"
    )
    header = " | ".join(f"{p} vs {e}" for p in PURSUERS for e in EVADERS)
    print(f"| world | {header} |")
    print("|---|" + "---:|" * (len(PURSUERS) * len(EVADERS)))
    for w, s in enumerate(ws):
        cells = []
        for p in PURSUERS:
            for e in EVADERS:
                mine = [r for r in rows if r[0] == w and r[1] == p and r[2] == e]
                regrets = [r[4] for r in mine if r[3]]
                cap = f"{len(regrets)}/{len(mine)}"
                cells.append(f"{cap}, {np.mean(regrets):+.3f} / {np.max(regrets):+.3f}" if regrets else f"{cap}")
        print(f"| {s.name} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
