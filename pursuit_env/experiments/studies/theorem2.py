"""Theorem 2 (Sec. 5) with the visual pursuer: a pinhole whose half-FOV exceeds S keeps the evader in view.

Default conventional camera (half-FOV 65 deg > S = 60 deg): against every scripted evader, from many starts
in view (1.2-4 m, |phi| up to 55 deg), the evader's true bearing stays inside the half-FOV until capture.
The starts use the same random draws for both cameras, scaled to |phi| <= half-FOV - 5 deg.
Narrow preset (40 deg < S): the same games, counting those where the evader leaves the view.

Usage: ``pursuit-env study theorem2 [--starts 6] [--seed 0]``
"""

from __future__ import annotations

import math

import numpy as np

from policies.registry import SCRIPTED_EVADERS, make_evader
from policies.visual import STATUS_OUT_OF_VIEW, VisualPursuer
from pursuit_env.envs.simulate import simulate
from pursuit_env.experiments.arguments import command_parser, positive_int
from pursuit_env.params import GameParams
from pursuit_env.sensing import REFERENCE_NOISE


def run(camera: str, evader: str, start: tuple[float, float], seed: int) -> tuple[bool, float, int]:
    """(captured, max |phi| in deg until capture, frames with no marker in view)."""
    vp = VisualPursuer(camera, aux_frames=100)
    ep = simulate(vp, make_evader(evader), start, seed=seed, max_time=15.0, noise=REFERENCE_NOISE)
    q = ep.reduced_state[:-1]
    phi = np.degrees(np.max(np.abs(np.arctan2(q[:, 0], q[:, 1]))))
    return ep.captured, float(phi), int(np.sum(ep.extras["pursuer"]["status"] == STATUS_OUT_OF_VIEW))


def main(argv: list[str] | None = None) -> int:
    ap = command_parser("pursuit-env study theorem2", __doc__)
    ap.add_argument("--starts", type=positive_int, default=6, help="starts per evader")
    ap.add_argument("--seed", type=int, default=0, help="seed of the starts")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    r = rng.uniform(1.2, 4.0, args.starts)
    a = rng.uniform(-1.0, 1.0, args.starts)
    print(f"S = {math.degrees(GameParams().S):.1f} deg; {args.starts} starts per evader, |phi| <= half-FOV - 5 deg\n")
    print("| camera | half-FOV | evader | captured | max abs(phi) deg | games leaving the view | frames out of view |")
    print("|---|---:|---|---:|---:|---:|---:|")
    for camera in ("conventional", "conventional-narrow"):
        half = math.degrees(VisualPursuer(camera).camera.half_fov)
        lim = math.radians(min(55.0, half - 5.0))
        starts = [(float(ri * math.sin(ai * lim)), float(ri * math.cos(ai * lim))) for ri, ai in zip(r, a, strict=True)]
        for k, name in enumerate(SCRIPTED_EVADERS):
            res = [run(camera, name, s, args.seed + 10 * k + i) for i, s in enumerate(starts)]
            cap = sum(c for c, _, _ in res)
            worst = max(p for _, p, _ in res)
            left = sum(p > half for _, p, _ in res)
            out = sum(o for _, _, o in res)
            print(f"| {camera} | {half:.0f} | {name} | {cap}/{len(res)} | {worst:.1f} | {left} | {out} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
