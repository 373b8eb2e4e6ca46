"""Accuracy of the visual pursuer's evader estimate, end to end from rendered images (Sec. 4, Algorithm 1).

Part 1 (memoryless, the paper's estimate): random static poses, the evader 1-5 m away (inside the view of
the conventional camera, any bearing for the omnidirectional one), any body heading; each frame is rendered
with pixel noise, detected, identified, turned into 1D points and estimated exactly as ``VisualPursuer``
does, against auxiliary views averaged over ``DEFAULT_AUX_FRAMES`` noisy images. Both cameras, both
estimators, noise 0 / 0.5 / 1 px, two marker sizes; the Cramer-Rao bound of the same bearing model next to it.

Part 2 (the default set-up with its Kalman filter): every step of games from random starts against the
RandomEvader and the UnpredictableEvader, estimate vs the simulator's true reduced state (join_truth).

Usage: ``pursuit-env study accuracy-visual [--trials 150] [--games 8] [--seed 0] [--no-write]``
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from policies.evaders import RandomEvader, UnpredictableEvader
from policies.visual import DEFAULT_AUX_FRAMES, VisualPursuer, join_truth
from pursuit_env.cameras import ImageNoise, MarkerPattern, PinholeCamera, observe, render_markers
from pursuit_env.envs.simulate import simulate
from pursuit_env.experiments.arguments import command_parser, positive_int
from pursuit_env.params import GameParams
from pursuit_env.vision.detection import detect_markers
from pursuit_env.vision.trifocal import Pose, position_crb

OUTPUT = Path("docs") / "accuracy_visual.md"
"""Where the study writes its table (relative to the working directory: run it from the checkout)."""
CAMERAS = ("conventional", "omnidirectional")
ESTIMATORS = ("constrained", "svd")
NOISES = (0.0, 0.5, 1.0)
PATTERNS = {"0.9 m": MarkerPattern.robot(), "0.6 m": MarkerPattern.large(), "0.3 m": MarkerPattern.small()}
DEFAULT = ("conventional", "constrained", "0.9 m")


def c3_pose(pursuer_pose: np.ndarray, evader: np.ndarray, psi: float, d_e: float, mount: float) -> Pose:
    """Pose of the pursuer's camera C3 in the C2 frame (C2 d_e in front of the evader's body, facing it).

    Evader body frame: bx = rel . (sin psi, -cos psi), by = rel . (cos psi, sin psi); the C2 frame is
    (-bx, d_e - by) (C2 looks back along the body's forward axis); headings are CCW from the C2 +y.
    """
    xp, yp, th = pursuer_pose
    cam = np.array([xp + mount * math.cos(th), yp + mount * math.sin(th)])
    s, c = math.sin(psi), math.cos(psi)
    rel = cam - evader
    bx, by = rel @ [s, -c], rel @ [c, s]
    h = np.array([math.cos(th), math.sin(th)])
    hx, hy = h @ [s, -c], h @ [c, s]
    return Pose.from_center(-bx, d_e - by, math.atan2(hx, -hy))


def marker_points_c2(pattern: MarkerPattern, d_e: float) -> np.ndarray:
    """Top-view marker positions (n, 2) in the C2 frame."""
    B = pattern.body_points
    return np.column_stack((-B[:, 0], d_e - B[:, 1]))


def bearing_sigmas(vp: VisualPursuer, pixels: np.ndarray, sigma_px: float) -> np.ndarray:
    """Bearing std (rad) of each marker for pixel noise sigma_px: du/fx * cos^2 t (Eq. 23) or sigma/radius."""
    cam = vp.camera
    if isinstance(cam, PinholeCamera):
        t = np.arctan((pixels[:, 0] - cam.u0) / cam.fx)
        return sigma_px / cam.fx * np.cos(t) ** 2
    return sigma_px / np.hypot(pixels[:, 0] - cam.u0, pixels[:, 1] - cam.v0)


def random_scene(rng: np.random.Generator, camera: str, params_fov: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Pursuer at the origin facing +y; evader 1-5 m away (inside +-(half-FOV - 10 deg) for a pinhole)."""
    r = rng.uniform(1.0, 5.0)
    lim = params_fov - math.radians(10.0) if camera == "conventional" else math.pi
    a = rng.uniform(-lim, lim)
    return np.array([0.0, 0.0, math.pi / 2]), np.array([r * math.sin(a), r * math.cos(a)]), rng.uniform(-np.pi, np.pi)


def memoryless(camera: str, estimator: str, pattern: MarkerPattern, sigma: float, trials: int, seed: int) -> dict:
    """Per-frame errors (m, relative) over random static poses, and CRB draws of the same poses."""
    rng = np.random.default_rng(seed)
    noise = ImageNoise(sigma) if sigma > 0 else None
    vp = VisualPursuer(camera, estimator, pattern=pattern, noise=noise, filter=None)
    vp.reset(GameParams(), np.random.default_rng(seed + 1), 0.01)
    cam = vp.camera
    half = cam.half_fov if isinstance(cam, PinholeCamera) else math.pi
    X = marker_points_c2(pattern, vp.d_e)
    err, rel, crb, failed = [], [], [], 0
    for _ in range(trials):
        pose, e, psi = random_scene(rng, camera, half)
        img = render_markers(cam, pattern, pose, e, psi, noise=noise, rng=rng)
        res = vp.estimate_frame(detect_markers(img, vp.detector))
        r = float(np.hypot(*e))
        if not res.ok:
            failed += 1
            continue
        d = float(np.hypot(res.x - e[0], res.y - e[1]))
        err.append(d)
        rel.append(d / r)
        if sigma > 0:
            ob = observe(cam, pattern.world_points(*e, psi), pose)
            vis = ob.visible
            p3 = c3_pose(pose, e, psi, vp.d_e, cam.mount_offset)
            s3 = bearing_sigmas(vp, ob.pixels[vis], sigma)
            aux = sigma / math.sqrt(vp.aux_frames) / (cam.fx if isinstance(cam, PinholeCamera) else cam.gamma)
            sig = np.vstack([np.full(vis.sum(), aux), np.full(vis.sum(), aux), s3])
            try:
                C = position_crb(X[vis], p3, vp.d_i, vp.d_e, sig)
                draw = np.linalg.cholesky(C + 1e-18 * np.eye(2)) @ rng.standard_normal(2)
                crb.append((float(np.hypot(*draw)), float(np.hypot(*draw)) / r))
            except np.linalg.LinAlgError:
                pass
    return {"err": np.array(err), "rel": np.array(rel), "crb": np.array(crb).reshape(-1, 2), "failed": failed}


def in_game(camera: str, sigma: float, games: int, seed: int, filtered: bool) -> dict:
    """Per-step errors of the default VisualPursuer over games from random starts (1.5-5 m, in view)."""
    rng = np.random.default_rng(seed)
    err, rel, raw_rel = [], [], []
    captured = 0
    for g in range(games):
        r = rng.uniform(1.5, 5.0)
        a = rng.uniform(-0.9, 0.9) if camera == "conventional" else rng.uniform(-np.pi, np.pi)
        start = (r * math.sin(a), r * math.cos(a))
        evader = RandomEvader() if g % 2 == 0 else UnpredictableEvader()
        kw = {} if filtered else {"filter": None}
        noise = ImageNoise(sigma) if sigma > 0 else None
        vp = VisualPursuer(camera, noise=noise, **kw)
        ep = simulate(vp, evader, start, seed=seed + g, max_time=20.0, noise=noise)
        captured += ep.captured
        rec = join_truth(ep)
        ok = np.isfinite(rec["error"]) & (rec["range"] <= 5.0)
        err.append(rec["error"][ok])
        rel.append(rec["error"][ok] / rec["range"][ok])
        okr = np.isfinite(rec["error_raw"]) & (rec["range"] <= 5.0)
        raw_rel.append(rec["error_raw"][okr] / rec["range"][okr])
    return {
        "err": np.concatenate(err),
        "rel": np.concatenate(rel),
        "raw_rel": np.concatenate(raw_rel),
        "captured": captured,
        "games": games,
    }


def _fmt(x: float) -> str:
    if not math.isfinite(x):
        return "-"
    return f"{x:.3g}" if abs(x) >= 1e-3 or x == 0 else f"{x:.2e}"


def row(label: str, est: str, err: np.ndarray, rel: np.ndarray, failed: str, bold: bool = False) -> str:
    if err.size == 0:
        cells = ["-"] * 4
    else:
        cells = [
            _fmt(100 * np.median(err)),
            _fmt(100 * np.percentile(err, 95)),
            _fmt(100 * np.median(rel)),
            _fmt(100 * np.percentile(rel, 95)),
        ]
    if bold:
        cells = [f"**{c}**" for c in cells]
        label = f"**{label}**"
    return f"| {label} | {est} | " + " | ".join(cells) + f" | {failed} |"


def main(argv: list[str] | None = None) -> int:
    ap = command_parser("pursuit-env study accuracy-visual", __doc__)
    ap.add_argument("--trials", type=positive_int, default=150, help="random static poses per cell")
    ap.add_argument("--games", type=positive_int, default=8, help="games per evader in part 2")
    ap.add_argument("--seed", type=int, default=0, help="seed of the poses, noise and games")
    ap.add_argument("--no-write", action="store_true", help="print only, do not write the docs file")
    args = ap.parse_args(argv)
    t0 = time.time()
    head = "| configuration | estimator | median cm | p95 cm | median % range | p95 % range | failed % |\n"
    head += "|---|---|---:|---:|---:|---:|---:|"
    lines = [
        "# Accuracy of the visual pursuer's estimate, end to end from rendered images",
        "",
        f"Generated by `pursuit-env study accuracy-visual --trials {args.trials} --games {args.games} "
        f"--seed {args.seed}`.",
        "",
        "Pipeline exactly as `VisualPursuer`: render (`render_markers`, Gaussian noise of the given std on "
        "every marker centre, also in the auxiliary images), detect and identify by colour, drop markers whose "
        "discs overlap, 1D points (Eq. 23 / [sin t, cos t]), `TrifocalEstimator`. Auxiliary views I1, I2 at "
        f"2 m and 1 m in front of the evader, averaged over {DEFAULT_AUX_FRAMES} frames each. Cameras at their "
        "defaults: 640x480, pinhole fx = 149 px (half-FOV 65 deg), catadioptric gamma = 137 px. Pattern: 9 "
        "markers on a triangular prism, 0.9 m (default), 0.6 m or 0.3 m across. Errors: distance between the "
        "estimated and true evader position in the pursuer's reduced frame. CRB: a draw from the Cramer-Rao "
        "covariance of the bearing model at the same pose (auxiliary noise / sqrt(frames), C3 noise per "
        "marker), i.e. what an efficient unbiased estimator would reach with the same information.",
        "",
        "## 1. Memoryless estimate (one frame, random poses 1-5 m)",
        "",
        head,
    ]
    summary: dict = {}
    for camera in CAMERAS:
        for pname, pattern in PATTERNS.items():
            for sigma in NOISES:
                crb = None
                for est in ESTIMATORS:
                    m = memoryless(camera, est, pattern, sigma, args.trials, args.seed)
                    cfg = f"{camera[:4]}, {pname}, {sigma:g} px"
                    fail = _fmt(100 * m["failed"] / args.trials)
                    lines.append(row(cfg, est if est != "svd" else "svd (paper)", m["err"], m["rel"], fail))
                    summary[(camera, est, pname, sigma)] = m
                    if sigma > 0 and est == "constrained":
                        crb = m["crb"]
                if crb is not None and crb.size:
                    lines.append(row(cfg, "CRB", crb[:, 0], crb[:, 1], ""))
                print(f"{camera} {pname} {sigma} done ({time.time() - t0:.0f} s)", flush=True)
    lines += [
        "",
        "## 2. The default set-up in play: Kalman filter on the estimate (every step of games)",
        "",
        "Default `VisualPursuer` (constrained-linear estimator, 0.9 m pattern, auxiliary views averaged over "
        f"{DEFAULT_AUX_FRAMES} frames, the odometry-frame constant-velocity Kalman filter), {args.games} games "
        "per line from random starts 1.5-5 m (in view), alternately against RandomEvader and "
        "UnpredictableEvader, dt = 0.01 s; every step with the evader 1-5 m away. 'memoryless' is the same "
        "pursuer without the filter (the paper's estimate, and it then plays with it).",
        "",
        head,
    ]
    game_summary = {}
    for camera in CAMERAS:
        for sigma in NOISES:
            for filtered in (True, False):
                g = in_game(camera, sigma, args.games, args.seed + 100, filtered)
                name = "filtered (default)" if filtered else "memoryless"
                bold = filtered and sigma == 0.5 and camera == DEFAULT[0]
                cap = f"captured {g['captured']}/{g['games']}"
                lines.append(row(f"{camera[:4]}, 0.9 m, {sigma:g} px, in play", name, g["err"], g["rel"], cap, bold))
                game_summary[(camera, sigma, filtered)] = g
            print(f"games {camera} {sigma} done ({time.time() - t0:.0f} s)", flush=True)
    d = game_summary[(DEFAULT[0], 0.5, True)]
    o = game_summary[("omnidirectional", 0.5, True)]
    m0 = summary[(DEFAULT[0], "constrained", "0.9 m", 0.5)]
    lines += [
        "",
        f"**Goal (median < 1 % of range at 0.5 px, default set-up): conventional {100 * np.median(d['rel']):.2f} %,"
        f" omnidirectional {100 * np.median(o['rel']):.2f} % in play with the filter** (memoryless single frames: "
        f"{100 * np.median(m0['rel']):.2f} %, CRB {100 * np.median(m0['crb'][:, 1]):.2f} %; the failed column of "
        "part 2 counts captures).",
        "",
        "What it takes: (1) averaging the auxiliary images at initialization (the C1-C2-evader geometry is "
        "collinear, so their noise is a fixed scale error of every later estimate; 400 frames divide it by 20), "
        "(2) dropping markers whose discs overlap in the image (a covered disc biases the centroid by up to "
        "0.6 px; in I1 two of the nine overlap), (3) the constrained estimator (the paper's SVD is 10-100x "
        "worse), and (4) the Kalman filter in the odometry frame, which averages the current view's noise over "
        "~0.3 s. Without the filter one frame sits at the Cramer-Rao bound of the bearing model, above 1 %; no "
        "per-frame estimator can beat that bound, only more information (frames, markers, resolution) can.",
        "",
        f"Run time: {time.time() - t0:.0f} s.",
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    if not args.no_write:
        OUTPUT.write_text(text)
        print(f"wrote {OUTPUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
