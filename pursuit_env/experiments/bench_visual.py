"""Throughput of the visual pursuer's pipeline per frame at 640x480 (Sec. 4, Algorithm 1).

Stages: detect + identify + track (``MarkerTracker``), 1D points, trifocal estimate (with the overlap test),
Kalman filter, Theorem 1 law (``feedback_wheel_speeds``): i.e. ``VisualPursuer.act`` on a stream of frames;
and the same with the rendering of each frame. Frames come from a real game (Sec. 6.2 start), so the
tracker sees moving markers. Prints frames/s on one core (the project's goal: >= 2,000 frames/s).

The second table is the per-frame budget of a sensing world (issue 15: >= 1,500 frames/s for render + detect +
estimate + law on one core, realistic preset): a game of the world (`PursuitWorld`, the preset's scene,
occlusion, blur, latency, dropped frames and odometry) against the optimal evader, timing the world's frame
(``policy_observation``: render and deliver) and the pursuer's ``act`` on it, per frame, over the whole game.

Usage: ``pursuit-env benchmark visual [--frames 400] [--repeat 3] [--sensing realistic] [--pursuers ...]``
"""

from __future__ import annotations

import math
import time

import numpy as np

from policies.evaders import OptimalEvader
from policies.pursuers import FeedbackPursuer
from policies.visual import VisualPursuer
from pursuit_env.envs.simulate import simulate
from pursuit_env.experiments.arguments import command_parser, positive_int, pursuer_spec
from pursuit_env.game.law import feedback_wheel_speeds
from pursuit_env.params import GameParams
from pursuit_env.sensing import SENSING_PRESETS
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


FRAME_BUDGET_FPS = 1500.0
"""Issue 15's per-frame goal: render + detect + estimate + law at >= 1,500 frames/s on one core (realistic)."""


def bench_world(pursuer_spec: str, sensing: str, frames: int, seed: int = 0) -> dict[str, float]:
    """Seconds per frame of the world's frame and of the pursuer's ``act`` over one game of ``frames`` steps
    (dt = 0.01 s) under the ``sensing`` preset against the optimal evader; the ideal world gets the reference
    0.5 px noise. Keys: ``render``, ``act``, ``frames`` (the frames timed: the game may end in capture first)."""
    from policies.registry import make_pursuer
    from pursuit_env.envs.world import PursuitWorld, evader_controls
    from pursuit_env.game.engine import validate_wheel_speeds
    from pursuit_env.sensing import REFERENCE_NOISE

    pursuer = make_pursuer(pursuer_spec)
    camera = getattr(pursuer, "camera", None) or "conventional"
    start = (1.07, 1.97) if getattr(camera, "half_fov", math.pi) < math.pi else (1.5, 0.75)
    params = GameParams()
    world = PursuitWorld(
        pursuer_obs=getattr(pursuer, "observation_kind", "state"),
        camera=camera,
        noise=REFERENCE_NOISE if sensing == "ideal" else None,
        params=params,
        dt=0.01,
        max_time=frames * 0.01,
        start=start,
        sensing=sensing,
    )
    world.reset(seed)
    evader = OptimalEvader()
    pursuer.reset(params, world.p_rng, world.dt)
    evader.reset(params, world.e_rng, world.dt)
    world.initialize_pursuer(pursuer)
    render = act = 0.0
    n = 0
    while not world.done:
        t0 = time.perf_counter()
        obs = world.policy_observation()
        t1 = time.perf_counter()
        u = validate_wheel_speeds(pursuer.act(obs), params)
        t2 = time.perf_counter()
        render, act, n = render + (t1 - t0), act + (t2 - t1), n + 1
        v, rate = evader_controls(evader.act(world.evader_policy_observation()), params, world.controlled_body)
        world.step(u, v, rate)
    return {"render": render / n, "act": act / n, "frames": n}


def main(argv: list[str] | None = None) -> int:
    ap = command_parser("pursuit-env benchmark visual", __doc__)
    ap.add_argument("--frames", type=positive_int, default=300, help="frames per measurement")
    ap.add_argument("--repeat", type=positive_int, default=3, help="repetitions (the best is reported)")
    ap.add_argument(
        "--sensing", nargs="+", choices=SENSING_PRESETS, default=["realistic"], help="worlds of the budget table"
    )
    ap.add_argument(
        "--pursuers",
        nargs="+",
        type=pursuer_spec,
        default=["visual-conventional", "visual-conventional:pattern", "visual-omni", "visual-omni:pattern"],
        help="pursuers of the budget table (registry names)",
    )
    ap.add_argument("--skip-stages", action="store_true", help="only the budget table")
    args = ap.parse_args(argv)
    if not args.skip_stages:
        print("| camera | estimator | stage | frames/s |\n|---|---|---|---:|")
        for camera in ("conventional", "omnidirectional"):
            for estimator in ("constrained-linear", "constrained", "svd"):
                for stage, fps in bench(camera, estimator, args.frames, args.repeat).items():
                    print(f"| {camera} | {estimator} | {stage} | {fps:,.0f} |")
        print()
    print(
        f"Per-frame budget (goal >= {FRAME_BUDGET_FPS:,.0f} frames/s for render + act on one core), one game of "
        f"up to {args.frames} frames vs the optimal evader, the best of {args.repeat}:\n"
    )
    print("| sensing | pursuer | frames | render (ms) | act (ms) | frames/s | goal |")
    print("|---|---|---:|---:|---:|---:|---|")
    for sensing in args.sensing:
        for spec in args.pursuers:
            runs = [bench_world(spec, sensing, args.frames) for _ in range(args.repeat)]
            best = min(runs, key=lambda r: r["render"] + r["act"])
            fps = 1.0 / (best["render"] + best["act"])
            goal = "met" if fps >= FRAME_BUDGET_FPS else "missed"
            print(
                f"| {sensing} | {spec} | {best['frames']} | {1e3 * best['render']:.3f} | {1e3 * best['act']:.3f} | "
                f"{fps:,.0f} | {goal} |"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
