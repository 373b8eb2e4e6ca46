"""The robust pursuer's two guards for Theorem 1 on estimates, measured against the state law (issue 15).

Each variant is `VisualPursuer(camera, preset="robust")` with ``hysteresis`` (the band about R_S's edges, units
of l), its taper ``hysteresis_reach`` (full on Region I's barrier, none from that distance of it on; default:
none, the whole band everywhere) and ``bearing_layer`` (the universal surface's layer, in stds of the filter's
bearing) set as given; every
game is compared with `FeedbackPursuer` (Theorem 1 on the true state, the same world) on the same start, evader
and seed: the excess of the capture time over the law's, as a % of the game value, mean and max over the starts.
Starts: the league's (``league_starts``; a forward camera's in its view, Theorem 2's premise), or ``--corner``
starts drawn within 4 cm of (0.553, 1.092), where the optimal path runs down Region I's barrier
(docs/sensing_adversaries.md, "Theorem 1 fed estimates").

Usage: ``pursuit-env study robust-guards [--starts 10] [--variants 0/0 0/3 0.02/3 0.02/3/0.6] [--evaders optimal ...]
[--cameras conventional omnidirectional] [--corner] [--workers 2]``
"""

from __future__ import annotations

import argparse
import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from pursuit_env.experiments.arguments import command_parser, positive_float, positive_int

CORNER = (0.553, 1.092)
"""The 4-start realistic league's start that circled on Region I's barrier before the hysteresis band."""
CORNER_HALF_WIDTH = 0.04
CAMERA_SPEC = {"conventional": "visual-conventional:robust", "omnidirectional": "visual-omni:robust"}


@dataclass(frozen=True)
class Variant:
    """The two guards' settings: ``hysteresis`` (l), ``bearing_layer`` (stds), the band's taper ``reach`` (l), and
    the filter's process noise ``accel_density`` (m^2/s^3; None: the preset's)."""

    hysteresis: float
    bearing_layer: float
    reach: float = math.inf
    accel_density: float | None = None

    @property
    def label(self) -> str:
        where = "" if self.reach == math.inf else f" tapered to none {self.reach:g} l from the barrier"
        q = "" if self.accel_density is None else f", q {self.accel_density:g}"
        return f"band {self.hysteresis:g} l{where}, layer {self.bearing_layer:g} std{q}"


def parse_variant(text: str) -> Variant:
    """``H/K[/R[/Q]]`` -> Variant(hysteresis=H, bearing_layer=K, reach=R, accel_density=Q): H and K finite and
    >= 0, R > 0 (default inf: the band about all of R_S's edges), Q finite and > 0 (default: the preset's)."""
    form = "HYSTERESIS/BEARING_LAYER[/REACH[/ACCEL_DENSITY]]"
    try:
        values = [float(v) for v in text.split("/")]
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"expected {form} (numbers), got {text!r}") from err
    if not 2 <= len(values) <= 4:
        raise argparse.ArgumentTypeError(f"expected {form} (2 to 4 numbers), got {text!r}")
    h, k = values[:2]
    reach = values[2] if len(values) >= 3 else math.inf
    q = values[3] if len(values) == 4 else None
    if not (math.isfinite(h) and math.isfinite(k) and h >= 0 and k >= 0 and reach > 0):
        raise argparse.ArgumentTypeError(f"H and K must be finite and >= 0, REACH > 0, got {text!r}")
    if q is not None and not (math.isfinite(q) and q > 0):
        raise argparse.ArgumentTypeError(f"ACCEL_DENSITY must be finite and > 0, got {text!r}")
    return Variant(h, k, reach, q)


@dataclass(frozen=True)
class Game:
    camera: str
    variant: Variant | None  # None: the state law, the reference
    evader: str
    start_index: int
    start: tuple[float, float]
    max_time: float


def starts_for(camera: str, n: int, seed: int, corner: bool) -> np.ndarray:
    """The league's starts for ``camera``'s robust pursuer, or ``n`` starts within 4 cm of ``CORNER``."""
    from pursuit_env.experiments.league import league_starts, start_cone

    if corner:
        rng = np.random.default_rng(seed)
        return np.asarray(CORNER) + rng.uniform(-CORNER_HALF_WIDTH, CORNER_HALF_WIDTH, (n, 2))
    return league_starts(n, seed, half_angle=start_cone(CAMERA_SPEC[camera]))


def pursuer_for(camera: str, variant: Variant | None) -> Any:
    """The state law (``variant`` None) or the robust pursuer with the variant's guards and filter."""
    from policies.pursuers import FeedbackPursuer
    from policies.visual import VisualPursuer

    if variant is None:
        return FeedbackPursuer()
    options = _robust_without_guards()
    if variant.accel_density is not None:
        options["filter"] = replace(options["filter"], accel_density=variant.accel_density)
    return VisualPursuer(camera, "pattern", **options, hysteresis=variant.hysteresis,
                         bearing_layer=variant.bearing_layer, hysteresis_reach=variant.reach)


def play(game: Game) -> tuple[Game, float]:
    """(game, capture time or NaN); the seed is the league's, 1000 x the start's index."""
    from policies.registry import make_evader
    from pursuit_env.envs.simulate import simulate

    ep = simulate(pursuer_for(game.camera, game.variant), make_evader(game.evader), game.start,
                  seed=1000 * game.start_index, sensing="realistic", max_time=game.max_time)
    return game, float(ep.capture_time) if ep.captured else math.nan


def _robust_without_guards() -> dict:
    """The robust preset's arguments other than the estimator and the two guards."""
    from policies.visual.pursuer import ROBUST_PIPELINE

    return {k: v for k, v in ROBUST_PIPELINE.items() if k not in ("estimator", "hysteresis", "bearing_layer",
                                                              "hysteresis_reach")}


def excess_rows(results: list[tuple[Game, float]]) -> list[tuple[str, str, str, int, int, float, float]]:
    """(camera, evader, variant, games, captured, mean, max excess over the law in % of the value)."""
    from pursuit_env.game.value import game_value

    law = {(g.camera, g.evader, g.start_index): t for g, t in results if g.variant is None}
    cells: dict[tuple[str, str, Variant], list[float]] = {}
    for g, t in results:
        if g.variant is not None:
            ref = law[(g.camera, g.evader, g.start_index)]
            excess = 100.0 * (t - ref) / float(game_value(*g.start))
            cells.setdefault((g.camera, g.evader, g.variant), []).append(excess)
    rows = []
    for (camera, evader, variant), values in cells.items():
        v = np.asarray(values)
        ok = np.isfinite(v)
        mean = float(np.mean(v[ok])) if ok.any() else math.nan
        top = float(np.max(v[ok])) if ok.any() else math.nan
        rows.append((camera, evader, variant.label, len(v), int(ok.sum()), mean, top))
    return rows


def main(argv: list[str] | None = None) -> int:
    from policies.visual.pursuer import ROBUST_BEARING_LAYER, ROBUST_HYSTERESIS, ROBUST_HYSTERESIS_REACH

    preset = Variant(ROBUST_HYSTERESIS, ROBUST_BEARING_LAYER, ROBUST_HYSTERESIS_REACH)
    ap = command_parser("pursuit-env study robust-guards", __doc__)
    ap.add_argument("--starts", type=positive_int, default=10, help="starts per camera")
    ap.add_argument("--seed", type=int, default=0, help="seed of the starts")
    ap.add_argument("--variants", type=parse_variant, nargs="+",
                    default=[Variant(0, 0), Variant(0, preset.bearing_layer),
                             Variant(preset.hysteresis, preset.bearing_layer), preset],
                    help="HYSTERESIS/BEARING_LAYER[/REACH[/ACCEL_DENSITY]] (the preset: "
                         f"{preset.hysteresis:g}/{preset.bearing_layer:g}/{preset.reach:g})")
    ap.add_argument("--evaders", nargs="+", default=["optimal", "unpredictable", "body-turner"], help="evaders")
    ap.add_argument("--cameras", nargs="+", choices=sorted(CAMERA_SPEC), default=sorted(CAMERA_SPEC), help="cameras")
    ap.add_argument("--corner", action="store_true", help="starts within 4 cm of (0.553, 1.092), not the league's")
    ap.add_argument("--max-time", type=positive_float, default=15.0, help="a game's time limit (s)")
    ap.add_argument("--workers", type=positive_int, default=2, help="processes")
    args = ap.parse_args(argv)
    todo = []
    for camera in args.cameras:
        points = starts_for(camera, args.starts, args.seed, args.corner)
        for evader in args.evaders:
            for i, s in enumerate(points):
                start = (float(s[0]), float(s[1]))
                todo += [Game(camera, v, evader, i, start, args.max_time) for v in [None, *args.variants]]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(play, todo, chunksize=1))
    where = "within 4 cm of (0.553, 1.092)" if args.corner else "the league's"
    print(f"{args.starts} starts per camera ({where}, seed {args.seed}), realistic sensing, dt 0.01 s, "
          f"max_time {args.max_time:g} s, {len(todo)} games; excess of the capture time over the state law's on the "
          "same start, evader and seed, % of the game value\n")
    print("| camera | evader | variant | captured | mean excess | max excess |")
    print("|---|---|---|---:|---:|---:|")
    for camera, evader, label, n, ok, mean, top in excess_rows(results):
        print(f"| {camera} | {evader} | {label} | {ok}/{n} | {mean:+.2f} | {top:+.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
