"""Bundle adjustment of ``(fx, u0)``, poses and points over all views (Algorithm 1, step 3).

Refines the linear self-calibration of Faugeras, Quan & Sturm (2000) (:mod:`.circular_points`) by
minimising the pixel reprojection error of the Eq. 23 camera model over every view.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from scipy.optimize import least_squares

from pursuit_env.vision.calibration.circular_points import calibrate_from_rotation, self_calibrate
from pursuit_env.vision.calibration.decomposition import (
    _pose_of,
    _resection,
    _triangulate,
    decompose_calibrated_tensor,
)
from pursuit_env.vision.calibration.results import CalibrationError, CalibrationResult, RefinedCalibration
from pursuit_env.vision.calibration.tensor import (
    _check_views,
    _estimate_tensor,
    calibrated_tensor,
    camera_matrix,
    project_pixels,
    rotation,
)

__all__ = [
    "refine_calibration",
]


# --------------------------------------------------------------------------------------------------
# Bundle adjustment
# --------------------------------------------------------------------------------------------------


def refine_calibration(
    pixels: np.ndarray,
    *,
    known_poses: Mapping[int, Sequence[float]] | None = None,
    initial_poses: np.ndarray | None = None,
    fx_guesses: Sequence[float] | None = None,
    u0_guess: float | None = None,
    shared_centres: Sequence[Sequence[int]] = (),
    max_rms_px: float = 1.5,
    pixel_sigma: float | None = None,
    max_rel_std: float = 0.05,
) -> RefinedCalibration:
    """Bundle adjustment of ``(fx, u0)``, the poses and the points on all views' pixels (>= 3 views).

    ``scipy.optimize.least_squares`` minimises the pixel reprojection error (Eq. 23 model). Gauge:
    view 0 fixed; view 1 at unit distance from it, or, with ``known_poses`` (at least views 0 and 1,
    e.g. the auxiliary views C1, C2 of Sec. 4, in their metric frame), those poses held fixed.

    ``shared_centres``: groups of views taken from one spot, the camera turned in place (e.g. the
    DDR rotating on its axle with the camera on it): their centres are one parameter, and each group
    also gives a closed-form start through :func:`calibrate_from_rotation`.

    Start: with ``initial_poses`` ((m, 3), e.g. the commanded poses of the recipe's views, in the
    frame of ``known_poses``), one start per ``fx`` in ``fx_guesses`` (default: the ok linear
    self-calibrations of the triplets (0, 1, k) and of the rotation groups; a geometric grid over
    0.1-10x the pixel spread when none is ok or those starts fail), with ``u0_guess`` (default: the
    linear u0, else the median column of view 0) and the points triangulated; the lowest cost
    wins. ``ok`` is False when its RMS exceeds ``max_rms_px`` or the predicted fx std (from the
    Jacobian, with ``pixel_sigma`` or the noise estimated from the RMS) exceeds
    ``max_rel_std * fx``. Without ``initial_poses``, the ok linear calibrations' median, the
    Euclidean decomposition of triplet (0, 1, 2) and linear resection of views 3.. start it.

    Raises:
        ValueError: bad shapes, fewer than 3 views or 7 points, or bad poses/guesses.
        CalibrationError: no start is available (no ok linear calibration and no initial poses).
    """
    u = np.asarray(pixels, dtype=float)
    if u.ndim != 2 or u.shape[0] < 3:
        raise ValueError(f"pixels must be an (m >= 3 views, n points) array, got shape {u.shape}")
    m, n = u.shape
    _check_views(*u)
    known: dict[int, np.ndarray] = {}
    if known_poses is not None:
        if not {0, 1} <= set(known_poses):
            raise ValueError("known_poses must give at least views 0 and 1")
        if not set(known_poses) <= set(range(m)):
            raise ValueError(f"known_poses names views outside 0..{m - 1}")
        known = {k: np.asarray(v, dtype=float) for k, v in known_poses.items()}
        if any(v.shape != (3,) or not np.all(np.isfinite(v)) for v in known.values()):
            raise ValueError("each known pose must be a finite (x, y, phi)")
        if np.allclose(known[0][:2], known[1][:2]):
            raise ValueError("known poses of views 0 and 1 must have distinct centres")
    if initial_poses is not None:
        initial_poses = np.array(initial_poses, dtype=float)
        if initial_poses.shape != (m, 3) or not np.all(np.isfinite(initial_poses)):
            raise ValueError(f"initial_poses must be a finite ({m}, 3) array, got {initial_poses.shape}")
        for k, v in known.items():
            initial_poses[k] = v
    if fx_guesses is not None and (len(fx_guesses) == 0 or not all(np.isfinite(fx_guesses))):
        raise ValueError("fx_guesses must be a non-empty sequence of finite values")
    if fx_guesses is not None and min(fx_guesses) <= 0:
        raise ValueError("fx_guesses must be positive")

    groups = [sorted({int(k) for k in g}) for g in shared_centres]
    if any(k < 0 or k >= m for g in groups for k in g) or len({k for g in groups for k in g}) != sum(
        len(g) for g in groups
    ):
        raise ValueError(f"shared_centres must be disjoint groups of views in 0..{m - 1}")
    rotation_pairs = [g for g in groups if len(g) >= 2]
    linear = [self_calibrate(pixels=(u[0], u[1], u[k])) for k in range(2, m)]
    linear += [calibrate_from_rotation(u[g[0]], u[g[-1]]) for g in rotation_pairs]
    good = [r for r in linear if r.ok and np.isfinite(r.fx) and np.isfinite(r.u0)]
    initial = (
        CalibrationResult(
            fx=float(np.median([r.fx for r in good])),
            u0=float(np.median([r.u0 for r in good])),
            residual=float(np.median([r.residual for r in good])),
            ok=True,
            reason="",
        )
        if good
        else linear[0]
    )

    starts: list[tuple[float, float, np.ndarray, np.ndarray]] = []

    def starts_from(guesses: Sequence[float], c0: float) -> list[tuple[float, float, np.ndarray, np.ndarray]]:
        cams = [camera_matrix(p) for p in initial_poses]
        out = []
        for fx0 in guesses:
            if not (np.isfinite(fx0) and np.isfinite(c0) and 0 < fx0 < 1e3 * np.ptp(u)):
                continue
            Xh = _triangulate(cams, (u - c0) / fx0)
            with np.errstate(divide="ignore", invalid="ignore"):
                X = Xh[:, :2] / Xh[:, 2:3]
            if np.all(np.isfinite(X)):
                out.append((float(fx0), c0, initial_poses, X))
        return out

    def grid_starts() -> list[tuple[float, float, np.ndarray, np.ndarray]]:
        return starts_from(np.geomspace(0.1, 10.0, 13) * np.ptp(u), float(np.median(u[0])))

    if initial_poses is not None:
        if u0_guess is not None:
            c0 = float(u0_guess)
        else:
            c0 = float(np.median([r.u0 for r in good])) if good else float(np.median(u[0]))
        if fx_guesses is not None:
            starts = starts_from(fx_guesses, c0)
        elif good:
            starts = starts_from(sorted({r.fx for r in good}), c0)
        else:
            starts = grid_starts()
    elif good:
        fx0, c0 = initial.fx, initial.u0
        un = (u - c0) / fx0
        T3 = _estimate_tensor(u[0], u[1], u[2])[0]
        cams, _ = decompose_calibrated_tensor(calibrated_tensor(T3, fx0, c0), un[:3])
        Xh = _triangulate(cams, un[:3])
        X = Xh[:, :2] / Xh[:, 2:3]
        for k in range(3, m):
            cams.append(_resection(un[k], X))
        poses = np.array([_pose_of(P) for P in cams])  # frame of view 0, |c1| = 1
        if known:  # similarity taking the view-0 frame to the known frame
            scale = np.hypot(*_relative(known[0], known[1])[:2]) / np.hypot(*poses[1, :2])
            poses[:, :2] *= scale
            poses = np.array([_compose(known[0], p) for p in poses])
            X = _to_world(known[0], X * scale)
            for k, v in known.items():
                poses[k] = v
        starts.append((fx0, c0, poses, X))
    if not starts:
        raise CalibrationError(initial)

    best: RefinedCalibration | None = None

    def run(starts_: list[tuple[float, float, np.ndarray, np.ndarray]]) -> None:
        nonlocal best
        for fx0, c0, poses, X in starts_:
            fx, u0, ps, pts, rms, sd, dof = _bundle_adjust(u, fx0, c0, poses, X, known, groups)
            if best is not None and not rms < best.rms_px:
                continue
            sigma = pixel_sigma
            if sigma is None:
                sigma = rms * np.sqrt(u.size / dof) if dof > 0 else float("nan")
            fx_std, u0_std = float(sigma * sd[0]), float(sigma * sd[1])
            reason = ""
            if not rms <= max_rms_px:
                reason = f"reprojection RMS {rms:.3g} px exceeds max_rms_px={max_rms_px}"
            elif not fx_std <= max_rel_std * fx:
                reason = (
                    f"ill-conditioned: predicted fx std {fx_std:.3g} px is over {max_rel_std:.0%} of "
                    f"fx = {fx:.4g} px (views too alike for this pattern)"
                )
            best = RefinedCalibration(fx, u0, ps, pts, rms, initial, not reason, reason, fx_std, u0_std)

    run(starts)
    if initial_poses is not None and fx_guesses is None and (best is None or not best.ok):
        run(grid_starts())  # the linear starts fell into a wrong basin
    if best is None:
        raise CalibrationError(initial)
    return best


def _bundle_adjust(
    u: np.ndarray,
    fx0: float,
    c0: float,
    poses: np.ndarray,
    X: np.ndarray,
    known: Mapping[int, np.ndarray],
    groups: Sequence[Sequence[int]] = (),
) -> tuple[float, float, np.ndarray, np.ndarray, float, np.ndarray, int]:
    """Levenberg-Marquardt on the reprojection error; views in one group share one centre.

    Returns fx, u0, poses, points, RMS (px), the std of (fx, u0) per px of noise, and the
    degrees of freedom left (observations - parameters).
    """
    m, n = u.shape
    poses = np.array(poses, dtype=float)
    X = np.asarray(X, dtype=float)
    if not known:  # gauge: view 0 at the origin, view 1 at unit distance
        ref = poses[0].copy()
        poses = np.array([_relative(ref, p) for p in poses])
        X = (X - ref[:2]) @ rotation(ref[2]).T
        s = np.hypot(*poses[1, :2])
        poses[:, :2] /= s
        X = X / s
    group_of = list(range(m))
    for g in groups:
        for k in g:
            group_of[k] = min(g)
    fixed_centre = {group_of[k] for k in known} | {group_of[0]}
    unit_group = group_of[1] if not known else None
    if unit_group in fixed_centre:
        raise ValueError("views 0 and 1 must not share a centre")
    for g in set(group_of):  # a group's centre starts at the mean of its members' centres
        members = [k for k in range(m) if group_of[k] == g]
        fixed = [k for k in members if k in known or k == 0]
        poses[members, :2] = poses[fixed[0], :2] if fixed else poses[members, :2].mean(axis=0)
    free_phi = [k for k in range(m) if k not in known and k != 0]
    free_centres = sorted({group_of[k] for k in range(m)} - fixed_centre)
    col = 2
    phi_col = {}
    for k in free_phi:
        phi_col[k] = col
        col += 1
    centre_col = {}
    for g in free_centres:
        centre_col[g] = col
        col += 1 if g == unit_group else 2
    point_col = col

    def unpack(theta: np.ndarray) -> tuple[float, float, np.ndarray, np.ndarray]:
        ps = poses.copy()
        for k in range(m):
            if k in phi_col:
                ps[k, 2] = theta[phi_col[k]]
            g = group_of[k]
            if g in centre_col:
                c = centre_col[g]
                ps[k, :2] = (np.sin(theta[c]), np.cos(theta[c])) if g == unit_group else theta[c : c + 2]
        return theta[0], theta[1], ps, theta[point_col:].reshape(n, 2)

    theta0 = np.zeros(point_col + 2 * n)
    theta0[:2] = fx0, c0
    for k, c in phi_col.items():
        theta0[c] = poses[k, 2]
    for g, c in centre_col.items():
        if g == unit_group:
            theta0[c] = np.arctan2(poses[g, 0], poses[g, 1])
        else:
            theta0[c : c + 2] = poses[g, :2]
    theta0[point_col:] = X.ravel()

    def residuals(theta: np.ndarray) -> np.ndarray:
        fx, u0, ps, pts = unpack(theta)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.concatenate([project_pixels(pts, ps[k], fx, u0)[0] - u[k] for k in range(m)])

    def jacobian(theta: np.ndarray) -> np.ndarray:
        fx, _, ps, pts = unpack(theta)
        Jm = np.zeros((m, n, theta.size))
        rows = np.arange(n)
        for k in range(m):
            R = rotation(ps[k, 2])
            cam = (pts - ps[k, :2]) @ R.T
            xc, zc = cam[:, 0], cam[:, 1]
            dq = np.stack([1.0 / zc, -xc / zc**2], -1)  # d(Xc/Zc)/d(Xc, Zc)
            Jm[k, :, 0] = xc / zc
            Jm[k, :, 1] = 1.0
            dp = fx * dq @ R  # d u / d point
            Jm[k, rows, point_col + 2 * rows] = dp[:, 0]
            Jm[k, rows, point_col + 2 * rows + 1] = dp[:, 1]
            if k in phi_col:  # d(Xc, Zc)/d phi = (Zc, -Xc)
                Jm[k, :, phi_col[k]] = fx * (dq[:, 0] * zc - dq[:, 1] * xc)
            g = group_of[k]
            if g in centre_col:
                c = centre_col[g]
                if g == unit_group:
                    Jm[k, :, c] += -dp @ np.array([np.cos(theta[c]), -np.sin(theta[c])])
                else:
                    Jm[k, :, c : c + 2] += -dp
        return Jm.reshape(m * n, -1)

    with np.errstate(divide="ignore", invalid="ignore"):
        r0 = residuals(theta0)
    if not np.all(np.isfinite(r0)):
        return fx0, c0, poses, X, float("inf"), np.full(2, np.inf), 0
    sol = least_squares(residuals, theta0, jac=jacobian, method="lm", ftol=1e-14, xtol=1e-14, gtol=1e-14, max_nfev=2000)
    fx, u0, ps, pts = unpack(sol.x)
    rms = float(np.sqrt(np.mean(sol.fun**2)))
    if not np.isfinite(rms) or fx <= 0:
        rms = float("inf")
    # first-order std of (fx, u0) per px of noise: sqrt(diag((J^T J)^-1))
    J = jacobian(sol.x)
    sd = np.sqrt(np.abs(np.diag(np.linalg.pinv(J.T @ J, rcond=1e-13))[:2]))
    return float(fx), float(u0), ps, pts, rms, sd, J.shape[0] - J.shape[1]


def _relative(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pose b expressed in the frame of pose a (centre, heading)."""
    c = rotation(a[2]) @ (b[:2] - a[:2])
    return np.array([c[0], c[1], b[2] - a[2]])


def _compose(a: np.ndarray, rel: np.ndarray) -> np.ndarray:
    """Inverse of :func:`_relative`: the world pose of ``rel`` given in the frame of pose a."""
    c = a[:2] + rotation(a[2]).T @ rel[:2]
    return np.array([c[0], c[1], rel[2] + a[2]])


def _to_world(a: np.ndarray, pts: np.ndarray) -> np.ndarray:
    return a[:2] + pts @ rotation(a[2])
