"""Theorem 2 (Sec. 5) with the visual pursuer: a pinhole whose half-FOV exceeds S keeps the evader in view.

Default conventional camera (half-FOV 65 deg > S = 60 deg): against every scripted evader, from many starts
in view (1.2-4 m, |phi| up to 55 deg), the evader's true bearing stays inside the half-FOV until capture.
The starts use the same random draws for both cameras, scaled to |phi| <= half-FOV - 5 deg.
Narrow preset (40 deg < S): the same games, counting those where the evader leaves the view.

With the body's extent: Theorem 2 bounds the bearing of the evader's *centre*; its markers spread around it,
up to the target's circumradius R from the centre, so a marker can leave the image while the centre stays
in. Every marker is in view when the centre's bearing |phi| and range r satisfy
half-FOV - |phi| >= asin(R / r) (`all_markers_condition`), a sufficient condition; the table counts the
markers in the image frame by frame (`markers_in_view`, from the camera's projection).

Usage: ``pursuit-env study theorem2 [--starts 6] [--seed 0]``
"""

from __future__ import annotations

import math

import numpy as np

from policies.registry import SCRIPTED_EVADERS, make_evader
from policies.visual import STATUS_OUT_OF_VIEW, VisualPursuer
from pursuit_env.cameras import Camera, MarkerPattern, PinholeCamera
from pursuit_env.envs.simulate import Episode, simulate
from pursuit_env.experiments.arguments import command_parser, positive_int
from pursuit_env.params import GameParams
from pursuit_env.sensing import REFERENCE_NOISE


def markers_in_view(episode: Episode, camera: Camera, pattern: MarkerPattern) -> np.ndarray:
    """Per frame (T,) how many markers project into the image (before capture)."""
    counts = []
    for k in range(len(episode.time) - 1):
        Me, te = pattern.world_transform(*episode.evader_position[k], float(episode.evader_heading[k]))
        Mc, tc = camera.camera_frame_transform(episode.pursuer_pose[k])
        _, in_view = camera.project(pattern.body_points @ (Me @ Mc) + (te @ Mc + tc))
        counts.append(int(in_view.sum()))
    return np.array(counts)


def all_markers_condition(episode: Episode, camera: PinholeCamera, pattern: MarkerPattern) -> np.ndarray:
    """Per frame (T,): half-FOV - |phi| >= asin(R / r), sufficient for every marker to be in the image's width."""
    q = episode.reduced_state[:-1]
    r = np.hypot(q[:, 0], q[:, 1])
    phi = np.abs(np.arctan2(q[:, 0], q[:, 1]))
    radius = float(np.max(np.hypot(pattern.body_points[:, 0], pattern.body_points[:, 1])))
    return camera.half_fov - phi >= np.arcsin(np.minimum(radius / r, 1.0))


def run(camera: str, evader: str, start: tuple[float, float], seed: int) -> tuple[bool, float, int, int]:
    """(captured, max |phi| in deg until capture, frames with no marker detected, fewest markers in view)."""
    vp = VisualPursuer(camera, aux_frames=100)
    ep = simulate(vp, make_evader(evader), start, seed=seed, max_time=15.0, noise=REFERENCE_NOISE)
    q = ep.reduced_state[:-1]
    phi = np.degrees(np.max(np.abs(np.arctan2(q[:, 0], q[:, 1]))))
    fewest = int(markers_in_view(ep, vp.camera, vp.pattern).min())
    return ep.captured, float(phi), int(np.sum(ep.extras["pursuer"]["status"] == STATUS_OUT_OF_VIEW)), fewest


def main(argv: list[str] | None = None) -> int:
    ap = command_parser("pursuit-env study theorem2", __doc__)
    ap.add_argument("--starts", type=positive_int, default=6, help="starts per evader")
    ap.add_argument("--seed", type=int, default=0, help="seed of the starts")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    r = rng.uniform(1.2, 4.0, args.starts)
    a = rng.uniform(-1.0, 1.0, args.starts)
    print(f"S = {math.degrees(GameParams().S):.1f} deg; {args.starts} starts per evader, |phi| <= half-FOV - 5 deg\n")
    print(
        "| camera | half-FOV | evader | captured | max abs(phi) deg | games leaving the view | frames out of view "
        "| fewest markers in view (of 9) |"
    )
    print("|---|---:|---|---:|---:|---:|---:|---:|")
    for camera in ("conventional", "conventional-narrow"):
        half = math.degrees(VisualPursuer(camera).camera.half_fov)
        lim = math.radians(min(55.0, half - 5.0))
        starts = [(float(ri * math.sin(ai * lim)), float(ri * math.cos(ai * lim))) for ri, ai in zip(r, a, strict=True)]
        for k, name in enumerate(SCRIPTED_EVADERS):
            res = [run(camera, name, s, args.seed + 10 * k + i) for i, s in enumerate(starts)]
            cap = sum(c for c, _, _, _ in res)
            worst = max(p for _, p, _, _ in res)
            left = sum(p > half for _, p, _, _ in res)
            out = sum(o for _, _, o, _ in res)
            fewest = min(n for _, _, _, n in res)
            print(
                f"| {camera} | {half:.0f} | {name} | {cap}/{len(res)} | {worst:.1f} | {left} | {out} | {fewest} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
