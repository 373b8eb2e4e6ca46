"""Throughput of the visual pursuer's pipeline per frame at 640x480 (Sec. 4, Algorithm 1).

Stages: detect + identify + track (``MarkerTracker``), 1D points, trifocal estimate (with the overlap test),
Kalman filter, Theorem 1 law (``feedback_wheel_speeds``): i.e. ``VisualPursuer.act`` on a stream of frames;
and the same with the rendering of each frame. Frames come from a real game (Sec. 6.2 start), so the
tracker sees moving markers. Prints frames/s on one core (the project's goal: >= 2,000 frames/s).

Usage: ``pursuit-env benchmark visual [--frames 400] [--repeat 3]``
"""

from __future__ import annotations

import time

import numpy as np

from policies.evaders import OptimalEvader
from policies.pursuers import FeedbackPursuer
from policies.visual import VisualPursuer
from pursuit_env.envs.simulate import simulate
from pursuit_env.experiments.arguments import command_parser, positive_int
from pursuit_env.game.law import feedback_wheel_speeds
from pursuit_env.params import GameParams
from pursuit_env.vision.detection import MarkerTracker


def _best(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def bench(camera: str, estimator: str, frames: int, repeat: int) -> dict[str, float]:
    start = (1.07, 1.97) if camera == "conventional" else (1.5, 0.75)
    ep = simulate(FeedbackPursuer(), OptimalEvader(), start, seed=0, max_time=frames * 0.01)
    vp = VisualPursuer(camera, estimator, aux_frames=50)
    rng = np.random.default_rng(0)
    n = len(ep.wheel_speeds)
    scenes = [(ep.pursuer_pose[k], ep.evader_position[k], float(ep.evader_heading[k])) for k in range(n)]
    images = [vp.sensor.render(*s, rng) for s in scenes]
    params = GameParams()

    def run_act() -> None:
        for img in images:
            vp.act(img)

    def run_render_act() -> None:
        for s in scenes:
            vp.act(vp.sensor.render(*s, rng))

    def run_track() -> None:
        tr = MarkerTracker(vp.detector)
        for img in images:
            tr.update(img)

    w = [vp.points_1d(MarkerTracker(vp.detector).update(img)) for img in images]

    def run_estimate() -> None:
        for x in w:
            vp.estimator.estimate(x)

    q = ep.reduced_state[:n]

    def run_law() -> None:
        for x in q:
            feedback_wheel_speeds(x, params, 0.01, 1.0)

    out = {}
    vp.reset(params, np.random.default_rng(1), 0.01)
    out["act (detect+identify+estimate+filter+law)"] = n / _best(lambda: (vp.tracker.reset(), run_act()), repeat)
    vp.reset(params, np.random.default_rng(1), 0.01)
    out["render + act"] = n / _best(lambda: (vp.tracker.reset(), run_render_act()), repeat)
    out["  track (detect+identify) alone"] = n / _best(run_track, repeat)
    out["  trifocal estimate alone"] = n / _best(run_estimate, repeat)
    out["  feedback_wheel_speeds alone"] = n / _best(run_law, repeat)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = command_parser("pursuit-env benchmark visual", __doc__)
    ap.add_argument("--frames", type=positive_int, default=300, help="frames per measurement")
    ap.add_argument("--repeat", type=positive_int, default=3, help="repetitions (the best is reported)")
    args = ap.parse_args(argv)
    print("| camera | estimator | stage | frames/s |\n|---|---|---|---:|")
    for camera in ("conventional", "omnidirectional"):
        for estimator in ("constrained-linear", "constrained", "svd"):
            for stage, fps in bench(camera, estimator, args.frames, args.repeat).items():
                print(f"| {camera} | {estimator} | {stage} | {fps:,.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
