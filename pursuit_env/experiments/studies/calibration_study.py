"""Accuracy study of conventional-camera self-calibration (Algorithm 1, step 3; Faugeras et al. 2000).

Camera: 640 px wide, fx ~ 150 px (half-FOV ~ 65 deg), u0 = 320 + U(-5, 5) px. Pattern: 8-12 points,
0.3-0.6 m across (with depth), centred on the evader at (0, d_e) in the C2 frame. Auxiliary views
(Sec. 4): C1 at (0, -d_i), C2 at the origin, both facing the evader; d_e = 1 m, d_i = 1 m.

Table 1: the three-view linear method (C1, C2 and C3 orbiting the evader by the rotation angle at
1.5 m), with and without bundle adjustment of those three views. Table 2: candidate recipes at
0.5 px. Writes docs/calibration.md. Run: ``pursuit-env study calibration [--trials N]``.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from pursuit_env.experiments.arguments import command_parser
from pursuit_env.vision.calibration import (
    CalibrationError,
    calibrate_from_rotation,
    project_pixels,
    recommended_third_views,
    refine_calibration,
    self_calibrate,
)

WIDTH = 640.0
D_E, D_I = 1.0, 1.0
AUX = np.array([[0.0, -D_I, 0.0], [0.0, 0.0, 0.0]])


def draw_scene(rng: np.random.Generator) -> tuple[float, float, np.ndarray]:
    """Random intrinsics and marker pattern (points in the C2 frame)."""
    fx = 150.0 * rng.uniform(0.95, 1.05)
    u0 = 320.0 + rng.uniform(-5.0, 5.0)
    n = int(rng.integers(8, 13))
    w = rng.uniform(0.3, 0.6)
    return fx, u0, rng.uniform(-w / 2, w / 2, (n, 2)) + [0.0, D_E]


def image(points: np.ndarray, poses: np.ndarray, fx: float, u0: float) -> np.ndarray | None:
    """(m, n) pixel columns, or None if a point leaves a view (behind or outside the 640 px)."""
    cols = []
    for pose in poses:
        u, depth = project_pixels(points, pose, fx, u0)
        if np.any(depth <= 0) or np.any((u < 0) | (u > WIDTH)):
            return None
        cols.append(u)
    return np.array(cols)


def orbit(rho_deg: float, radius: float = 1.5) -> np.ndarray:
    """Pose on a circle of ``radius`` about the evader, turned ``rho`` and facing it."""
    rho = np.deg2rad(rho_deg)
    return np.array([radius * np.sin(rho), D_E - radius * np.cos(rho), rho])


def stats(err: list[float], finite_only: bool = True) -> tuple[float, float]:
    """Median and 95th percentile (no interpolation, so an infinite error counts as such)."""
    e = np.asarray(err, dtype=float)
    if finite_only:
        e = e[np.isfinite(e)]
    if e.size == 0:
        return float("nan"), float("nan")
    return float(np.quantile(e, 0.5, method="higher")), float(np.quantile(e, 0.95, method="higher"))


def table_three_views(rng: np.random.Generator, trials: int, ba_trials: int) -> list[str]:
    rows = [
        "| noise (px) | rotation (deg) | value returned | ok | ok but fx off > 10 % "
        "| fx err median / p95 (%) | u0 err median / p95 (px) | BA fx err median / p95 (%) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for sigma in (0.0, 0.25, 0.5, 1.0):
        for rho in (5.0, 10.0, 20.0, 40.0):
            efx, eu0, ba, n_val, n_ok, n_bad = [], [], [], 0, 0, 0
            for t in range(trials):
                fx, u0, pts = draw_scene(rng)
                poses = np.vstack([AUX, orbit(rho * rng.choice([-1.0, 1.0]))])
                u = image(pts, poses, fx, u0)
                if u is None:
                    continue
                un = u + rng.normal(0.0, sigma, u.shape)
                r = self_calibrate(pixels=un, pixel_sigma=sigma)
                if np.isfinite(r.fx):
                    n_val += 1
                    efx.append(100 * abs(r.fx - fx) / fx)
                    eu0.append(abs(r.u0 - u0))
                n_ok += r.ok
                n_bad += bool(r.ok and abs(r.fx - fx) > 0.1 * fx)
                if t < ba_trials:
                    try:
                        b = refine_calibration(un, known_poses={0: AUX[0], 1: AUX[1]}, initial_poses=poses)
                        ba.append(100 * abs(b.fx - fx) / fx if b.ok else np.inf)
                    except CalibrationError:  # no start: counts as a failure
                        ba.append(np.inf)
            m_f, p_f = stats(efx)
            m_u, p_u = stats(eu0)
            m_b, p_b = stats(ba, finite_only=False)
            rows.append(
                f"| {sigma} | {rho:.0f} | {n_val / trials:.0%} | {n_ok / trials:.0%} | {n_bad} "
                f"| {m_f:.3g} / {p_f:.3g} | {m_u:.3g} / {p_u:.3g} | {m_b:.3g} / {p_b:.3g} |"
            )
    return rows


def recipe_candidates() -> dict[str, tuple[np.ndarray, list[list[int]]]]:
    """Extra views after C1, C2 and which views share a centre (camera turned in place)."""
    rec = recommended_third_views(D_E, D_I)
    deg = np.deg2rad
    return {
        "orbit 1.5 m, +-40 deg (2 views, moving)": (np.array([orbit(40), orbit(-40)]), []),
        "orbit 0.7 m, +-40 deg (2 views, moving)": (np.array([orbit(40, 0.7), orbit(-40, 0.7)]), []),
        "C2 turned +-30 deg (2 views)": (np.array([[0, 0, deg(30)], [0, 0, -deg(30)]]), [[1, 2, 3]]),
        "C2 turned +-18, +-36 deg (4 views)": (rec[:4], [[1, 2, 3, 4, 5]]),
        "recommended_third_views: C2 turned +-18, +-36, C1 turned +-45 deg (6 views)": (
            rec,
            [[1, 2, 3, 4, 5], [0, 6, 7]],
        ),
    }


def table_recipes(rng: np.random.Generator, trials: int, sigma: float = 0.5) -> list[str]:
    rows = [
        f"| views after C1, C2 (noise {sigma} px) | visible | linear fx err median / p95 (%) "
        "| refined fx err median / p95 (%) | refined u0 err median / p95 (px) | refined not ok |",
        "|---|---|---|---|---|---|",
    ]
    for name, (extra, groups) in recipe_candidates().items():
        poses = np.vstack([AUX, extra])
        lin, efx, eu0, n_vis, n_fail = [], [], [], 0, 0
        for _ in range(trials):
            fx, u0, pts = draw_scene(rng)
            u = image(pts, poses, fx, u0)
            if u is None:
                continue
            n_vis += 1
            un = u + rng.normal(0.0, sigma, u.shape)
            if groups:
                g = groups[0]
                r = calibrate_from_rotation(un[g[1]], un[g[2]])
            else:
                r = self_calibrate(pixels=un[[0, 1, 2]])
            lin.append(100 * abs(r.fx - fx) / fx if np.isfinite(r.fx) else np.inf)
            try:
                b = refine_calibration(
                    un, known_poses={0: AUX[0], 1: AUX[1]}, initial_poses=poses, shared_centres=groups
                )
                ok, b_fx, b_u0 = b.ok, b.fx, b.u0
            except CalibrationError:
                ok, b_fx, b_u0 = False, np.nan, np.nan
            n_fail += not ok
            efx.append(100 * abs(b_fx - fx) / fx if ok else np.inf)
            eu0.append(abs(b_u0 - u0) if ok else np.inf)
        lin_s = stats(lin, finite_only=False)
        fx_s = stats(efx, finite_only=False)
        u0_s = stats(eu0, finite_only=False)
        rows.append(
            f"| {name} | {n_vis / trials:.0%} | {lin_s[0]:.3g} / {lin_s[1]:.3g} "
            f"| {fx_s[0]:.3g} / {fx_s[1]:.3g} | {u0_s[0]:.3g} / {u0_s[1]:.3g} | {n_fail} |"
        )
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    parser = command_parser("pursuit-env study calibration", __doc__)
    parser.add_argument("--trials", type=int, default=200, help="trials per cell of table 1")
    parser.add_argument("--ba-trials", type=int, default=30, help="of those, bundle-adjusted")
    parser.add_argument("--recipe-trials", type=int, default=200, help="trials per recipe")
    parser.add_argument("--seed", type=int, default=2000, help="seed of the trials")
    parser.add_argument("--out", type=Path, default=Path("docs/calibration.md"), help="the Markdown table it writes")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    t0 = time.perf_counter()
    t1 = table_three_views(rng, args.trials, args.ba_trials)
    t2 = table_recipes(rng, args.recipe_trials)
    elapsed = time.perf_counter() - t0
    text = "\n".join(
        [
            "# Self-calibration of the conventional camera (Algorithm 1, step 3)",
            "",
            "Generated by `pursuit-env study calibration "
            f"--trials {args.trials} --ba-trials {args.ba_trials} --recipe-trials {args.recipe_trials} "
            f"--seed {args.seed}` ({elapsed:.0f} s).",
            "",
            "Set-up: 640 px camera, fx = 150 px +- 5 %, u0 = 320 +- 5 px; 8-12 markers 0.3-0.6 m across"
            " (with depth) around the evader at (0, d_e); C1 at (0, -d_i), C2 at the origin, both facing"
            " the evader, d_e = d_i = 1 m. Errors: |fx - fx_true| / fx_true, |u0 - u0_true|.",
            "",
            "## 1. Three views, linear method of Faugeras, Quan & Sturm (2000)",
            "",
            "C3 on a 1.5 m circle about the evader, turned by the rotation angle (either side), facing"
            " it. `value returned`: the cubic had a complex root pair; errors are over those. `ok`:"
            " passed every check of `self_calibrate` (given the true noise as `pixel_sigma`);"
            " `ok but fx off > 10 %` counts silently wrong calibrations. The BA column refines"
            " (`refine_calibration`, C1 and C2 known, started from the commanded poses) the first"
            f" {args.ba_trials} trials of the cell; a not-ok refinement counts as an infinite error.",
            "",
            *t1,
            "",
            "## 2. Recipes at 0.5 px noise",
            "",
            "Linear column: the three-view cubic (orbit rows) or the in-place rotation homography"
            " `calibrate_from_rotation` (turned rows). Refined: bundle adjustment over all the views,"
            " C1 and C2 known, the in-place views sharing their centre; a not-ok refinement counts"
            " as an infinite error.",
            "",
            *t2,
            "",
            "## Recipe",
            "",
            "The three-view cubic is exact on noise-free data but useless here: the pattern spans"
            " ~70 px, so the 7-DOF tensor is swamped by 0.25 px of noise (the cubic often loses its"
            " complex pair, and `self_calibrate` flags the rest as ill-conditioned through the"
            " predicted fx std). Adding views on an orbit does not fix it either. What does: the"
            " bearing-independent information of a camera turned in place. `recommended_third_views"
            "(d_e, d_i)` returns it: at C2 (d_e in front of the evader) turn the camera in place to"
            " +-turn/2 and +-turn, turn = min(45 deg, half-FOV - 5 deg - atan(r / (d_e - r))) with"
            " r = 0.3 m the pattern's radius (36 deg for d_e = 1 m), and at C1 (d_e + d_i) to +-turn"
            " (45 deg), so every marker stays in view; start from the in-place homography's fixed"
            " points (`calibrate_from_rotation`) and refine over the eight views (C1, C2, the six"
            " turned views) with `refine_calibration(pixels, known_poses={0: C1, 1: C2},"
            " initial_poses=poses, shared_centres=[[1, 2, 3, 4, 5], [0, 6, 7]])`. A refinement"
            " flagged not ok (RMS or predicted fx std too large) means: retake the views.",
            "",
        ]
    )
    print(text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
