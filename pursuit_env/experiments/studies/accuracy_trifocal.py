"""Accuracy and speed of the 1D trifocal tensor estimators of the evader's position (paper Sec. 4).

Monte-Carlo over random poses of the current view C3 (1-5 m from the evader, any direction; heading
toward the evader +-0.6 rad for the conventional camera, any heading for the omnidirectional one),
pixel noise on all three views (C1 and C2 too: they are images of the same camera), both cameras,
both estimators, two marker sizes. Prints Markdown and writes docs/accuracy_trifocal.md.

Usage: ``pursuit-env study accuracy-trifocal [--trials 300] [--seed 0] [--no-write]``
"""

from __future__ import annotations

import math
import time
import timeit
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pursuit_env.experiments.arguments import command_parser, positive_int
from pursuit_env.vision.trifocal import (
    Pose,
    TrifocalEstimator,
    bearings_from_points,
    points_from_bearings,
    points_from_pixels,
    position_crb,
    project,
)

OUTPUT = Path("docs") / "accuracy_trifocal.md"
"""Where the study writes its table (relative to the working directory: run it from the checkout)."""


@dataclass(frozen=True)
class Setup:
    """One simulated configuration (the defaults are the project's default set-up)."""

    camera: str = "omnidirectional"  # or "conventional"
    marker_size: float = 0.6  # m, diameter of the top-view marker pattern
    n_markers: int = 10
    sigma_px: float = 0.5  # pixel noise (std) of the current view C3
    aux_frames: int = 1  # auxiliary images averaged at initialization (their noise is sigma/sqrt)
    d_e: float = 1.0
    d_i: float = 1.0
    fx: float = 150.0  # conventional: focal length (px) of a 640 px wide image, half-FOV 65 deg
    width: int = 640
    rho: float = 200.0  # omnidirectional: image radius (px) of the markers (gamma ~ 200 px)
    r_min: float = 1.0
    r_max: float = 5.0

    @property
    def half_fov(self) -> float:
        return math.atan(0.5 * self.width / self.fx)


def marker_pattern(size: float, n: int, d_e: float) -> NDArray[np.float64]:
    """Top-view markers (n, 2) in the C2 frame: two rings (diameters size, size/2) around (0, d_e)."""
    a = (np.arange(n) + 0.25) * 2.0 * np.pi / n
    r = np.where(np.arange(n) % 3 == 2, size / 4, size / 2)
    return np.column_stack([r * np.cos(a), d_e + r * np.sin(a)])


def random_pose(rng: np.random.Generator, s: Setup) -> Pose:
    """C3 at 1-5 m from the evader centre in any direction, heading toward it (+-0.6 rad) or any."""
    r, a = rng.uniform(s.r_min, s.r_max), rng.uniform(-np.pi, np.pi)
    c = np.array([r * math.sin(a), s.d_e + r * math.cos(a)])
    toward = math.atan2(c[0], s.d_e - c[1])  # heading (CCW from +y) that faces the evader
    off = rng.uniform(-0.6, 0.6) if s.camera == "conventional" else rng.uniform(-np.pi, np.pi)
    return Pose.from_center(c[0], c[1], toward + off)


def observe(rng: np.random.Generator, X: NDArray, pose: Pose, sigma_px: float, s: Setup) -> tuple[NDArray, NDArray]:
    """Noisy 1D points of X in a view, and each bearing's noise std (rad) for the Cramer-Rao bound."""
    t = bearings_from_points(project(X, pose.phi3, pose.tx3, pose.ty3))
    if s.camera == "conventional":
        if np.any(np.abs(t) >= s.half_fov):
            raise ValueError("marker outside the conventional camera's field of view")
        u = 0.5 * s.width + s.fx * np.tan(t) + sigma_px * rng.standard_normal(t.shape)
        return points_from_pixels(u, s.fx, 0.5 * s.width), sigma_px / s.fx * np.cos(t) ** 2
    uv = s.rho * np.column_stack([np.sin(t), -np.cos(t)]) + sigma_px * rng.standard_normal((t.size, 2))
    return points_from_bearings(np.arctan2(uv[:, 0], -uv[:, 1])), np.full(t.shape, sigma_px / s.rho)


ESTIMATORS = {
    "svd (paper)": dict(method="svd", refine=False),
    "svd + GN": dict(method="svd", refine=True),
    "constrained, linear": dict(method="constrained", refine=False),
    "constrained + GN": dict(method="constrained", refine=True),
}


def simulate(s: Setup, trials: int, seed: int) -> dict[str, dict[str, float]]:
    """Error statistics (cm and % of range) of every estimator and of the Cramer-Rao bound."""
    rng = np.random.default_rng(seed)
    X = marker_pattern(s.marker_size, s.n_markers, s.d_e)
    sig_aux = s.sigma_px / math.sqrt(s.aux_frames)
    ests = {k: TrifocalEstimator(s.d_e, s.d_i, **kw) for k, kw in ESTIMATORS.items()}
    err: dict[str, list[tuple[float, float]]] = {k: [] for k in [*ESTIMATORS, "CRB"]}
    fails = dict.fromkeys(ESTIMATORS, 0)
    for _ in range(trials):
        pose = random_pose(rng, s)
        u, s1 = observe(rng, X, Pose(0.0, 0.0, s.d_i), sig_aux, s)
        v, s2 = observe(rng, X, Pose(0.0, 0.0, 0.0), sig_aux, s)
        w, s3 = observe(rng, X, pose, s.sigma_px, s)
        truth = np.array(pose.evader_position(s.d_e))
        rng_m = float(np.hypot(*truth))
        for k, est in ests.items():
            est.initialize(u, v)
            res = est.estimate(w)
            if not res.ok:
                fails[k] += 1
                continue
            e = float(np.hypot(*(res.position - truth)))
            err[k].append((e, e / rng_m))
        if s.sigma_px > 0:
            cov = position_crb(X, pose, s.d_i, s.d_e, np.stack([s1, s2, s3]))
            e = float(np.hypot(*rng.multivariate_normal(np.zeros(2), cov)))
            err["CRB"].append((e, e / rng_m))
    out = {}
    for k, vals in err.items():
        a = np.array(vals) if vals else np.full((1, 2), np.nan)
        out[k] = {
            "med_cm": 100 * float(np.median(a[:, 0])),
            "p95_cm": 100 * float(np.percentile(a[:, 0], 95)),
            "med_pct": 100 * float(np.median(a[:, 1])),
            "p95_pct": 100 * float(np.percentile(a[:, 1], 95)),
            "fail_pct": 100 * fails.get(k, 0) / trials,
        }
    return out


def _fmt(x: float) -> str:
    if not math.isfinite(x):
        return "-"
    return f"{x:.2e}" if x < 0.01 else (f"{x:.3f}" if x < 10 else f"{x:.1f}")


def table(rows: list[tuple[str, dict[str, dict[str, float]]]]) -> list[str]:
    lines = [
        "| configuration | estimator | median cm | p95 cm | median % range | p95 % range | failed % |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for label, stats in rows:
        for k, st in stats.items():
            if k == "CRB" and not math.isfinite(st["med_cm"]):
                continue
            name = "**CRB** (ML bound)" if k == "CRB" else k
            fail = "" if k == "CRB" else _fmt(st["fail_pct"]) if st["fail_pct"] else "0"
            lines.append(
                f"| {label} | {name} | {_fmt(st['med_cm'])} | {_fmt(st['p95_cm'])} | "
                f"{_fmt(st['med_pct'])} | {_fmt(st['p95_pct'])} | {fail} |"
            )
    return lines


def timing(seed: int) -> list[str]:
    """Per-frame CPU time of ``TrifocalEstimator.estimate`` (process time, best of repeats), n = 10."""
    s = Setup()
    rng = np.random.default_rng(seed)
    X = marker_pattern(s.marker_size, s.n_markers, s.d_e)
    u, _ = observe(rng, X, Pose(0.0, 0.0, s.d_i), s.sigma_px, s)
    v, _ = observe(rng, X, Pose(0.0, 0.0, 0.0), s.sigma_px, s)
    w, _ = observe(rng, X, Pose.from_center(1.5, 3.0, 0.5), s.sigma_px, s)
    a, b = rng.random(10), rng.random(10)
    ref = min(timeit.repeat(lambda: a * b, number=20000, repeat=5, timer=time.process_time)) / 20000
    lines = [
        "| estimator | us / frame | frames / s |",
        "|---|---:|---:|",
    ]
    for k, kw in ESTIMATORS.items():
        est = TrifocalEstimator(s.d_e, s.d_i, **kw)
        est.initialize(u, v)
        t = min(timeit.repeat(lambda est=est: est.estimate(w), number=300, repeat=7, timer=time.process_time)) / 300
        lines.append(f"| {k} | {t * 1e6:.0f} | {1 / t:.0f} |")
    lines.append("")
    lines.append(f"(Reference on the same run: one 10-element numpy multiply took {ref * 1e6:.2f} us.)")
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    parser = command_parser("pursuit-env study accuracy-trifocal", __doc__)
    parser.add_argument("--trials", type=positive_int, default=300, help="random poses per cell")
    parser.add_argument("--seed", type=int, default=0, help="seed of the poses and the noise")
    parser.add_argument("--no-write", action="store_true", help="print only, do not write the docs file")
    args = parser.parse_args(argv)
    base = Setup()
    md = [
        "# Accuracy of the 1D trifocal tensor estimators (paper Sec. 4)",
        "",
        f"Generated by `pursuit-env study accuracy-trifocal --trials {args.trials} --seed {args.seed}`.",
        "",
        f"Set-up: d_e = {base.d_e} m, d_i = {base.d_i} m, {base.n_markers} markers on two rings (diameters "
        "D and D/2) around the evader centre, C3 at 1-5 m in any direction. Pixel noise (std, Gaussian, "
        "on u for the conventional camera, on (u, v) for the omnidirectional one) on all three views. "
        f"Conventional: fx = {base.fx} px, {base.width} px wide (half-FOV "
        f"{math.degrees(base.half_fov):.0f} deg), heading toward the evader +-0.6 rad. Omnidirectional: "
        f"markers at {base.rho:.0f} px from the image centre (1 px = {1 / base.rho:.4f} rad tangentially), "
        "any heading. Errors: distance between the estimated and the true evader position in C3's frame, "
        "in cm and in % of the range; statistics over the estimates returned with ok=True ('failed': "
        "ok=False, Algorithm 1 drives straight). CRB: draws from the Cramer-Rao covariance of the same "
        "bearing model (unknown pose of C3 and marker positions, known C1-C2 geometry), i.e. what an "
        "efficient unbiased estimator would give.",
        "",
        "## Main table",
        "",
    ]
    rows = []
    for camera in ("omnidirectional", "conventional"):
        for size in (0.3, 0.6):
            for sigma in (0.0, 0.5, 1.0):
                s = replace(base, camera=camera, marker_size=size, sigma_px=sigma)
                label = f"{camera[:4]}, D={size} m, {sigma} px"
                rows.append((label, simulate(s, args.trials, args.seed)))
    md += table(rows)
    default = next(st for label, st in rows if label == "omni, D=0.6 m, 0.5 px")
    med, crb = default["constrained + GN"]["med_pct"], default["CRB"]["med_pct"]
    md += [
        "",
        f"**Goal (median < 1 % of range at 0.5 px, default set-up: omni, D = 0.6 m): "
        f"{'reached' if med < 1.0 else 'NOT reached'}** — constrained + GN {med:.2f} %, Cramer-Rao bound "
        f"{crb:.2f} %. The constrained estimators sit at the bound, so no estimator can do much better "
        "with this information; the paper's plain SVD is 10-20x worse. Where the noise is large "
        "(D = 0.3 m) the errors are non-Gaussian and biased, and the linearized bound is not a bound.",
    ]
    md += ["", "## What it takes (0.5 px, constrained estimators and the CRB)", ""]
    aux = 100
    variants = [
        ("default (omni, D=0.6 m, 10 markers)", base),
        (f"aux views averaged over {aux} frames", replace(base, aux_frames=aux)),
        (f"aux {aux} frames, 20 markers", replace(base, aux_frames=aux, n_markers=20)),
        (f"aux {aux} frames, D=1.0 m", replace(base, aux_frames=aux, marker_size=1.0)),
        (f"aux {aux} frames, D=0.3 m", replace(base, aux_frames=aux, marker_size=0.3)),
        ("20 markers", replace(base, n_markers=20)),
        ("D=1.0 m", replace(base, marker_size=1.0)),
        ("4x resolution (rho = 800 px)", replace(base, rho=800.0)),
        (f"2x resolution (rho = 400 px), aux {aux} frames", replace(base, rho=400.0, aux_frames=aux)),
        (f"4x resolution, aux {aux} frames", replace(base, rho=800.0, aux_frames=aux)),
        ("range 1-2 m only", replace(base, r_max=2.0)),
        (f"conventional, aux {aux} frames", replace(base, camera="conventional", aux_frames=aux)),
        (
            f"conventional fx=300 px (1280 px wide), aux {aux} frames",
            replace(base, camera="conventional", aux_frames=aux, fx=300.0, width=1280),
        ),
    ]
    vrows = []
    for label, s in variants:
        st = simulate(s, args.trials, args.seed)
        vrows.append((label, {k: st[k] for k in ("constrained, linear", "constrained + GN", "CRB")}))
    md += table(vrows)
    md += [
        "",
        "The error is dominated by the auxiliary views: C1, C2 and the evader are collinear, so the "
        "markers are triangulated along the viewing axis (depth from the small parallax between 1 m and "
        "2 m), and that error is a fixed scale/shift of every later estimate. Averaging the auxiliary "
        "images at initialization (the pursuer stands still there) removes most of it; the rest scales "
        "with the bearing noise of C3 and range/marker size.",
    ]
    md += ["", "## Speed of `TrifocalEstimator.estimate` (omni, n = 10, 0.5 px, CPU time of one core)", ""]
    md += timing(args.seed)
    text = "\n".join(md) + "\n"
    print(text)
    if not args.no_write:
        OUTPUT.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
