"""Self-calibration of a conventional (1D projective) camera from three views (Algorithm 1, step 3).

The paper (Sec. 4, Eq. 23) needs the focal length ``fx`` and principal point ``u0`` of a conventional
camera to turn pixel columns ``u`` into the 1D points ``[u_n, 1]``, ``u_n = (u - u0)/fx``, and points to
Faugeras, Quan & Sturm (2000) for estimating them from three images. Their method, derived here:

* A 1D camera (top view) maps a plane point ``X = [x, y, 1]`` to ``[u, 1] ~ K [R | t] X`` with
  ``K = [[fx, u0], [0, 1]]`` acting on the camera coordinates ``(X_c, Z_c)`` (right, forward).
* The circular points ``I, J = [1, +-i, 0]`` of the plane are fixed by every rotation
  (``R(phi) [1, i] = e^{i phi} [1, i]``), so each view sees them at ``K [1, +-i]``, i.e. at the
  complex pixel columns ``u = u0 -+ i fx``, the same in all views when the intrinsics are shared.
* They therefore satisfy the trilinear constraint (Eq. 24) with ``u = v = w``: the pixel-space
  tensor gives the real cubic ``c(u) = sum_ijk T_ijk x_i x_j x_k``, ``x = [u, 1]``, whose complex
  conjugate root pair is ``u0 +- i fx``. (Its real root is the image of the one further plane point
  that every view sees at the same column.)
* If all three views share one orientation, every point at infinity is seen at the same column in
  every view, so ``c`` vanishes identically: the degenerate case.

Pose convention of this module (the paper's C2 frame, ``docs/conventions.md``): a pose is
``(x, y, phi)``: the camera centre in a planar frame with ``x`` right and ``y`` forward of C2, and
``phi`` the counter-clockwise rotation of its optical axis from ``+y`` (the paper's ``phi_3``, Eq. 29).
Then the camera coordinates of a point ``p`` are ``R(phi) (p - c)`` with
``R(phi) = [[cos, sin], [-sin, cos]]``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

__all__ = [
    "CalibrationError",
    "CalibrationResult",
    "RefinedCalibration",
    "calibrate_from_rotation",
    "calibrate_or_raise",
    "calibrated_tensor",
    "camera_matrix",
    "circular_point_cubic",
    "decompose_calibrated_tensor",
    "estimate_rotation_homography",
    "estimate_uncalibrated_tensor",
    "project_pixels",
    "recommended_third_views",
    "refine_calibration",
    "rotation",
    "sampson_error",
    "self_calibrate",
    "transfer_error",
    "trifocal_tensor_from_cameras",
]

MIN_CORRESPONDENCES = 7


class CalibrationError(RuntimeError):
    """Raised by :func:`calibrate_or_raise` when self-calibration fails; ``result`` holds the details."""

    def __init__(self, result: CalibrationResult) -> None:
        super().__init__(f"self-calibration failed: {result.reason}")
        self.result = result


@dataclass(frozen=True)
class CalibrationResult:
    """Outcome of :func:`self_calibrate`.

    Attributes:
        fx: focal length in pixels (Eq. 23), |Im| of the cubic's complex root pair (nan if none).
        u0: principal point column in pixels (Eq. 23), Re of that pair (nan if none).
        residual: RMS Sampson distance of the pixel data to the tensor (px; nan without data).
            It measures how well the data fit *a* trifocal tensor (outliers, mismatches), not the
            calibration's accuracy: with 7 points it is 0 whatever the noise.
        ok: True only if the calibration passed every check.
        reason: "" when ok, otherwise why it failed.
        fx_std: first-order standard deviation of fx predicted from the pixel noise (px; nan when
            it cannot be computed).
        u0_std: the same for u0 (px).
        degeneracy: norm of the cubic's coefficients relative to the tensor's, in normalised pixel
            coordinates; about 0 when the three views share one orientation.
    """

    fx: float
    u0: float
    residual: float
    ok: bool
    reason: str
    fx_std: float = float("nan")
    u0_std: float = float("nan")
    degeneracy: float = float("nan")


@dataclass(frozen=True)
class RefinedCalibration:
    """Outcome of :func:`refine_calibration` (bundle adjustment over all views).

    Attributes:
        fx, u0: refined intrinsics (px).
        poses: (m, 3) camera poses ``(x, y, phi)`` in the frame of ``known_poses`` if given, else in
            the frame of view 0 (view 0 at the origin, |centre of view 1| = 1).
        points: (n, 2) reconstructed plane points in the same frame.
        rms_px: RMS reprojection error after refinement (px).
        initial: the linear self-calibration the refinement started from.
        ok: False when the refinement did not reach a consistent fit (RMS above max_rms_px) or
            is ill-conditioned (predicted fx std above max_rel_std * fx).
        reason: "" when ok, otherwise why not.
        fx_std, u0_std: first-order std of fx and u0 (px) from the bundle's Jacobian.
    """

    fx: float
    u0: float
    poses: np.ndarray = field(repr=False)
    points: np.ndarray = field(repr=False)
    rms_px: float
    initial: CalibrationResult
    ok: bool = True
    reason: str = ""
    fx_std: float = float("nan")
    u0_std: float = float("nan")


# --------------------------------------------------------------------------------------------------
# Geometry helpers
# --------------------------------------------------------------------------------------------------


def rotation(phi: float | np.ndarray) -> np.ndarray:
    """World-to-camera rotation ``R(phi) = [[c, s], [-s, c]]`` of a camera turned ``phi`` CCW from +y."""
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([np.stack([c, s], -1), np.stack([-s, c], -1)], -2)


def camera_matrix(pose: Sequence[float] | np.ndarray, fx: float = 1.0, u0: float = 0.0) -> np.ndarray:
    """2x3 1D camera ``K [R | -R c]`` of a pose ``(x, y, phi)`` (Sec. 4, Fig. 3b; Eq. 23 for K)."""
    x, y, phi = np.asarray(pose, dtype=float)
    R = rotation(phi)
    K = np.array([[fx, u0], [0.0, 1.0]])
    return K @ np.hstack([R, -(R @ np.array([x, y]))[:, None]])


def project_pixels(
    points: np.ndarray, pose: Sequence[float] | np.ndarray, fx: float, u0: float
) -> tuple[np.ndarray, np.ndarray]:
    """Pixel columns ``u = u0 + fx X_c/Z_c`` (Eq. 23) of plane points (n, 2) and their depths ``Z_c``."""
    P = camera_matrix(pose)
    pts = np.asarray(points, dtype=float)
    cam = pts @ P[:, :2].T + P[:, 2]
    return u0 + fx * cam[:, 0] / cam[:, 1], cam[:, 1]


def trifocal_tensor_from_cameras(P1: np.ndarray, P2: np.ndarray, P3: np.ndarray) -> np.ndarray:
    """The 1D trifocal tensor of three 2x3 cameras, ``sum T_ijk u_i v_j w_k = 0`` (Eq. 24).

    ``T_ijk`` is the coefficient of ``u_i v_j w_k`` in ``det [[P1, u, 0, 0], [P2, 0, v, 0], [P3, 0, 0, w]]``,
    which vanishes exactly when the three rays meet (its null vector is ``[X, -l1, -l2, -l3]``).
    """
    eye = np.eye(2)
    M = np.zeros((2, 2, 2, 6, 6))
    M[..., 0:2, 0:3] = P1
    M[..., 2:4, 0:3] = P2
    M[..., 4:6, 0:3] = P3
    for i in range(2):
        M[i, :, :, 0:2, 3] = eye[i]
    for j in range(2):
        M[:, j, :, 2:4, 4] = eye[j]
    for k in range(2):
        M[:, :, k, 4:6, 5] = eye[k]
    return np.linalg.det(M)


def calibrated_tensor(T: np.ndarray, fx: float, u0: float) -> np.ndarray:
    """Tensor on normalised points ``[u_n, 1]``: ``T_n(x, y, z) = T(Kx, Ky, Kz)`` (Eqs. 23-24)."""
    K = np.array([[fx, u0], [0.0, 1.0]])
    return np.einsum("ijk,ia,jb,kc->abc", T, K, K, K)


# --------------------------------------------------------------------------------------------------
# Linear tensor estimation (Sec. 4, Eq. 24)
# --------------------------------------------------------------------------------------------------


def _check_views(*views: np.ndarray, min_points: int = MIN_CORRESPONDENCES) -> list[np.ndarray]:
    arrays = []
    for idx, u in enumerate(views, start=1):
        a = np.asarray(u, dtype=float)
        if a.ndim != 1:
            raise ValueError(f"u{idx} must be a 1D array of pixel columns, got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"u{idx} contains non-finite pixel columns")
        arrays.append(a)
    n = arrays[0].size
    for idx, a in enumerate(arrays, start=1):
        if a.size != n:
            raise ValueError(f"u{idx} has {a.size} points but u1 has {n}: views must correspond")
    if n < min_points:
        raise ValueError(f"need at least {min_points} correspondences, got {n}")
    for idx, a in enumerate(arrays, start=1):
        if np.ptp(a) == 0.0:
            raise ValueError(f"u{idx}: all points have the same pixel column (no bearing spread)")
    return arrays


def _normalizer(u: np.ndarray) -> np.ndarray:
    """Hartley normalisation ``[u', 1] = H [u, 1]``: zero mean, unit RMS."""
    m = u.mean()
    s = np.sqrt(np.mean((u - m) ** 2))
    return np.array([[1.0 / s, -m / s], [0.0, 1.0]])


def _estimate_tensor(u1: np.ndarray, u2: np.ndarray, u3: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tensor in pixel coordinates (unit Frobenius norm) and the design matrix's singular values."""
    H = [_normalizer(u) for u in (u1, u2, u3)]
    x = [np.stack([h[0, 0] * u + h[0, 1], np.ones_like(u)], -1) for h, u in zip(H, (u1, u2, u3), strict=True)]
    A = np.einsum("ni,nj,nk->nijk", *x).reshape(-1, 8)
    _, sv, Vt = np.linalg.svd(A, full_matrices=True)
    Tn = Vt[-1].reshape(2, 2, 2)
    T = np.einsum("abc,ai,bj,ck->ijk", Tn, *H)
    return T / np.linalg.norm(T), sv


def estimate_uncalibrated_tensor(u1: np.ndarray, u2: np.ndarray, u3: np.ndarray) -> np.ndarray:
    """General 1D trifocal tensor (2x2x2, 7 DOF) from pixel columns of three views (Eq. 24).

    Linear method: stack ``sum T_ijk u_i v_j w_k = 0`` for >= 7 correspondences, each view's
    columns shifted to zero mean and scaled to unit RMS first (Hartley), the SVD null vector taken,
    and the normalisation undone. Returned in pixel coordinates (points ``[u, 1]``) with unit norm.
    """
    a1, a2, a3 = _check_views(u1, u2, u3)
    return _estimate_tensor(a1, a2, a3)[0]


def transfer_error(T: np.ndarray, u1: np.ndarray, u2: np.ndarray, u3: np.ndarray) -> float:
    """RMS error (px) of transferring each view's column from the other two through T (Guerrero 2008)."""
    T = _check_tensor(T)
    views = _check_views(u1, u2, u3, min_points=1)
    x = [np.stack([u, np.ones_like(u)], -1) for u in views]
    lines = [
        np.einsum("ijk,nj,nk->ni", T, x[1], x[2]),
        np.einsum("ijk,ni,nk->nj", T, x[0], x[2]),
        np.einsum("ijk,ni,nj->nk", T, x[0], x[1]),
    ]
    # l . [u, 1] = 0  =>  u = -l2 / l1
    with np.errstate(divide="ignore", invalid="ignore"):
        err = np.concatenate([-lk[:, 1] / lk[:, 0] - u for lk, u in zip(lines, views, strict=True)])
    return float(np.sqrt(np.mean(err**2)))


def sampson_error(T: np.ndarray, u1: np.ndarray, u2: np.ndarray, u3: np.ndarray) -> float:
    """RMS first-order geometric (Sampson) distance (px) of the triplets to ``T(x, y, z) = 0`` (Eq. 24).

    Per point ``|T(x, y, z)| / |grad|``, the gradient over the three pixel columns: the smallest
    pixel correction that satisfies the constraint, to first order. Unlike the point transfer it
    does not blow up where a transfer line is nearly parallel to the image.
    """
    T = _check_tensor(T)
    views = _check_views(u1, u2, u3, min_points=1)
    x, y, z = (np.stack([u, np.ones_like(u)], -1) for u in views)
    e = np.array([1.0, 0.0])
    val = np.einsum("ijk,ni,nj,nk->n", T, x, y, z)
    grad = np.stack(
        [
            np.einsum("ijk,i,nj,nk->n", T, e, y, z),
            np.einsum("ijk,ni,j,nk->n", T, x, e, z),
            np.einsum("ijk,ni,nj,k->n", T, x, y, e),
        ]
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        d = val / np.linalg.norm(grad, axis=0)
    return float(np.sqrt(np.mean(d**2)))


def _check_tensor(T: np.ndarray) -> np.ndarray:
    a = np.asarray(T, dtype=float)
    if a.shape != (2, 2, 2):
        raise ValueError(f"T must be a 2x2x2 trifocal tensor, got shape {a.shape}")
    if not np.all(np.isfinite(a)) or not np.any(a):
        raise ValueError("T must be finite and not all zero")
    return a


# --------------------------------------------------------------------------------------------------
# Self-calibration (Faugeras, Quan & Sturm 2000)
# --------------------------------------------------------------------------------------------------


def circular_point_cubic(T: np.ndarray) -> np.ndarray:
    """Coefficients (u^3 first) of ``c(u) = sum_ijk T_ijk x_i x_j x_k``, ``x = [u, 1]``.

    Its complex conjugate root pair is ``u0 +- i fx`` (the images of the circular points).
    """
    T = _check_tensor(T)
    return np.array(
        [
            T[0, 0, 0],
            T[0, 0, 1] + T[0, 1, 0] + T[1, 0, 0],
            T[0, 1, 1] + T[1, 0, 1] + T[1, 1, 0],
            T[1, 1, 1],
        ]
    )


def _intrinsics_from_tensor(T: np.ndarray, centre: float, scale: float) -> tuple[float, float, float, bool]:
    """(fx, u0, degeneracy, has_complex_pair) from the cubic, solved in ``u = centre + scale * u~``."""
    G = np.array([[scale, centre], [0.0, 1.0]])
    Tt = np.einsum("ijk,ia,jb,kc->abc", T, G, G, G)
    coeffs = circular_point_cubic(Tt) / np.linalg.norm(Tt)
    degeneracy = float(np.linalg.norm(coeffs))
    if degeneracy == 0.0:
        return float("nan"), float("nan"), 0.0, False
    roots = np.roots(np.trim_zeros(coeffs, "f"))
    complex_roots = roots[np.abs(roots.imag) > 1e-12 * np.maximum(1.0, np.abs(roots))]
    if complex_roots.size == 0:
        return float("nan"), float("nan"), degeneracy, False
    z = complex_roots[np.argmax(complex_roots.imag)]
    return float(scale * abs(z.imag)), float(centre + scale * z.real), degeneracy, True


def self_calibrate(
    T: np.ndarray | None = None,
    *,
    pixels: Sequence[np.ndarray] | np.ndarray | None = None,
    image_width: float | None = None,
    pixel_sigma: float | None = None,
    max_residual_px: float = 3.0,
    max_rel_std: float = 0.05,
    degeneracy_tol: float = 1e-8,
) -> CalibrationResult:
    """Recover ``(fx, u0)`` (Eq. 23) from three views sharing their intrinsics (Faugeras et al. 2000).

    Args:
        T: pixel-space 1D trifocal tensor (Eq. 24); estimated from ``pixels`` when None.
        pixels: the three views' pixel columns ``(u1, u2, u3)`` of the same >= 7 points; needed for
            ``residual`` and for the predicted ``fx_std``/``u0_std``.
        image_width: image width (px); sets the coordinate scale of the degeneracy test when no
            pixels are given, and u0 must then lie inside the image.
        pixel_sigma: pixel noise (px) for the predicted std; when None it is estimated from the
            residual (``residual * sqrt(n / (n - 7))``; not possible with n = 7).
        max_residual_px: fail if the RMS Sampson distance exceeds this.
        max_rel_std: fail if the predicted ``fx_std / fx`` exceeds this (ill-conditioned views,
            e.g. orientations that differ little).
        degeneracy_tol: fail as degenerate (one shared orientation) below this cubic norm.

    Returns:
        A :class:`CalibrationResult`; ``ok`` is False, with a reason, on any failure. Never raises
        for bad geometry (use :func:`calibrate_or_raise` for that); bad inputs raise ValueError.
    """
    for name, value in (
        ("max_residual_px", max_residual_px),
        ("max_rel_std", max_rel_std),
        ("degeneracy_tol", degeneracy_tol),
    ):
        if not np.isfinite(value) or value <= 0:
            raise ValueError(f"{name} must be positive and finite, got {value!r}")
    if pixel_sigma is not None and (not np.isfinite(pixel_sigma) or pixel_sigma < 0):
        raise ValueError(f"pixel_sigma must be non-negative and finite, got {pixel_sigma!r}")
    if image_width is not None and (not np.isfinite(image_width) or image_width <= 0):
        raise ValueError(f"image_width must be positive and finite, got {image_width!r}")
    if T is None and pixels is None:
        raise ValueError("give the tensor T or the pixel data pixels=(u1, u2, u3)")

    views: list[np.ndarray] | None = None
    sv = None
    if pixels is not None:
        if len(pixels) != 3:
            raise ValueError(f"pixels must hold exactly three views, got {len(pixels)}")
        views = _check_views(*pixels)
    if T is None:
        T, sv = _estimate_tensor(*views)
    else:
        T = _check_tensor(T)
        T = T / np.linalg.norm(T)

    if views is not None:
        allu = np.concatenate(views)
        centre, scale = float(allu.mean()), float(allu.std())
    elif image_width is not None:
        centre, scale = image_width / 2.0, image_width / 2.0
    else:
        centre, scale = 0.0, 1.0

    def fail(reason: str, **kw: float) -> CalibrationResult:
        return CalibrationResult(ok=False, reason=reason, **kw)

    nan = float("nan")
    if sv is not None and sv[6] <= 1e-10 * sv[0]:
        return fail(
            "tensor not unique: fewer than 7 independent correspondences (repeated bearings?)",
            fx=nan,
            u0=nan,
            residual=nan,
        )
    fx, u0, degeneracy, has_pair = _intrinsics_from_tensor(T, centre, scale)
    residual = sampson_error(T, *views) if views is not None else nan
    common = dict(fx=fx, u0=u0, residual=residual, degeneracy=degeneracy)
    if not residual <= max_residual_px and views is not None:
        return fail(f"residual {residual:.3g} px exceeds max_residual_px={max_residual_px}", **common)
    if degeneracy < degeneracy_tol:
        return fail("degenerate: the three views share one orientation (the cubic vanishes)", **common)
    if not has_pair:
        return fail("the cubic has no complex conjugate root pair (no circular-point images)", **common)
    if image_width is not None and not 0.0 <= u0 <= image_width:
        return fail(f"u0 = {u0:.1f} px lies outside the image [0, {image_width}]", **common)

    fx_std = u0_std = nan
    if views is not None:
        n = views[0].size
        sigma = pixel_sigma
        if sigma is None and n > MIN_CORRESPONDENCES:
            sigma = residual * np.sqrt(n / (n - MIN_CORRESPONDENCES))
        if sigma is not None:
            grad = _intrinsics_gradient(views, centre, scale, step=float(np.clip(sigma, 1e-6, 1e-2)))
            if grad is None:  # a perturbation far below the noise turns the pair real
                fx_std = u0_std = float("inf")
            else:
                fx_std, u0_std = (float(sigma * g) for g in np.linalg.norm(grad, axis=1))
            common.update(fx_std=fx_std, u0_std=u0_std)
            if not fx_std <= max_rel_std * fx:
                return fail(
                    f"ill-conditioned: predicted fx std {fx_std:.3g} px is over {max_rel_std:.0%} of "
                    f"fx = {fx:.4g} px (orientations too similar or too few/too noisy points)",
                    **common,
                )
    return CalibrationResult(ok=True, reason="", **common)


def _intrinsics_gradient(views: list[np.ndarray], centre: float, scale: float, step: float) -> np.ndarray | None:
    """d(fx, u0)/d(pixel columns), (2, 3n), by central differences through the linear pipeline.

    None when a perturbation of ``step`` px loses the complex root pair.
    """
    base = np.stack(views)
    flat = base.ravel()
    grad = np.empty((2, flat.size))
    for idx in range(flat.size):
        vals = []
        for h in (step, -step):
            pert = flat.copy()
            pert[idx] += h
            u = pert.reshape(base.shape)
            fx, u0, _, has_pair = _intrinsics_from_tensor(_estimate_tensor(*u)[0], centre, scale)
            if not has_pair:
                return None
            vals.append((fx, u0))
        grad[:, idx] = (np.array(vals[0]) - np.array(vals[1])) / (2 * step)
    return grad


def estimate_rotation_homography(u_a: np.ndarray, u_b: np.ndarray) -> np.ndarray:
    """1D homography ``[u_b, 1] ~ H [u_a, 1]`` between two views with one centre (>= 3 points, DLT).

    For a camera turned in place, ``H = K R K^-1``; its fixed points are the circular-point images
    ``u0 +- i fx``: the limit of the cubic of Faugeras et al. (2000) when two centres coincide (the
    tensor then factors as ``(e . u) (v^T [H] w)``, and its linear estimate is no longer unique).
    """
    a, b = _check_views(u_a, u_b, min_points=3)
    Na, Nb = _normalizer(a), _normalizer(b)
    an = Na[0, 0] * a + Na[0, 1]
    bn = Nb[0, 0] * b + Nb[0, 1]
    # b (h21 a + h22) - (h11 a + h12) = 0
    rows = np.stack([-an, -np.ones_like(an), bn * an, bn], -1)
    h = np.linalg.svd(rows)[2][-1].reshape(2, 2)
    H = np.linalg.solve(Nb, h @ Na)
    return H / np.linalg.norm(H)


def calibrate_from_rotation(u_a: np.ndarray, u_b: np.ndarray, *, min_turn: float = 1e-4) -> CalibrationResult:
    """``(fx, u0)`` from the fixed points of the in-place rotation homography (Eq. 23 intrinsics).

    ``ok`` is False when H's eigenvalues ``~ e^{+-i turn}`` turn by less than ``min_turn`` rad (no
    rotation, or noise swamps it). ``residual`` is the
    RMS transfer error (px) of ``u_a`` through H.
    """
    H = estimate_rotation_homography(u_a, u_b)
    a, b = np.asarray(u_a, float), np.asarray(u_b, float)
    pred = (H[0, 0] * a + H[0, 1]) / (H[1, 0] * a + H[1, 1])
    residual = float(np.sqrt(np.mean((pred - b) ** 2)))
    vals, vecs = np.linalg.eig(H)
    nan = float("nan")
    if np.all(np.abs(np.angle(vals)) < min_turn) or np.any(vecs[1] == 0):
        return CalibrationResult(
            nan, nan, residual, False, "the homography has no complex fixed points (no measurable turn)"
        )
    z = vecs[0] / vecs[1]
    z = z[np.argmax(z.imag)]
    return CalibrationResult(float(abs(z.imag)), float(z.real), residual, True, "")


def calibrate_or_raise(
    T: np.ndarray | None = None, *, pixels: Sequence[np.ndarray] | np.ndarray | None = None, **kwargs: float
) -> CalibrationResult:
    """:func:`self_calibrate`, raising :class:`CalibrationError` unless the result is ok."""
    result = self_calibrate(T, pixels=pixels, **kwargs)
    if not result.ok:
        raise CalibrationError(result)
    return result


# --------------------------------------------------------------------------------------------------
# Euclidean decomposition of a calibrated tensor and bundle adjustment
# --------------------------------------------------------------------------------------------------


def _cameras_ref0(phi2: float, t2: np.ndarray, phi3: float, t3: np.ndarray) -> list[np.ndarray]:
    P1 = np.hstack([np.eye(2), np.zeros((2, 1))])
    P2 = np.hstack([rotation(phi2), np.asarray(t2, float).reshape(2, 1)])
    P3 = np.hstack([rotation(phi3), np.asarray(t3, float).reshape(2, 1)])
    return [P1, P2, P3]


def _triangulate(cameras: Sequence[np.ndarray], un: np.ndarray) -> np.ndarray:
    """Homogeneous plane points (n, 3) from normalised columns un (m, n): ``(u_n P[1] - P[0]) X = 0``."""
    rows = np.stack([un[k][:, None] * P[1] - P[0] for k, P in enumerate(cameras)], axis=1)
    return np.linalg.svd(rows)[2][:, -1, :]


def _depths(cameras: Sequence[np.ndarray], Xh: np.ndarray) -> np.ndarray:
    """Depths Z_c (m, n) of homogeneous plane points (n, 3) in cameras [R | t]."""
    return np.stack([(Xh @ P[1]) / Xh[:, 2] for P in cameras])


def decompose_calibrated_tensor(Tn: np.ndarray, un: np.ndarray | None = None) -> tuple[list[np.ndarray], float]:
    """Cameras ``[I|0], [R(phi2)|t2], [R(phi3)|t3]`` (|t2| = 1) of a calibrated tensor (Eqs. 24-25).

    Rotations: a point at infinity ``[d, 0]`` is seen at ``R_k d``, so ``T_n(d, R2 d, R3 d) = 0`` for
    all d; its ``z^2 conj(z)`` coefficient gives ``T_JII + e^{-2i phi2} T_IJI + e^{-2i phi3} T_IIJ = 0``
    (I = [1, i], J = conj(I)): a triangle with known sides, two solutions. T is then linear in
    (t2, t3). Of the candidates (x phi+pi flips, x overall sign), the best tensor fit with the most
    points in front of all cameras (normalised columns ``un`` (3, n), if given) wins.

    Returns the three cameras and the relative tensor-fit residual of the choice.
    """
    Tn = _check_tensor(Tn)
    Tn = Tn / np.linalg.norm(Tn)
    I = np.array([1.0, 1.0j])
    J = I.conj()

    def tc(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> complex:
        return complex(np.einsum("ijk,i,j,k->", Tn, a, b, c))

    a_coef, b_coef, r = tc(I, J, I), tc(I, I, J), tc(J, I, I)
    la, lb, lr = abs(a_coef), abs(b_coef), abs(r)
    if min(la, lb) == 0.0:
        raise ValueError("calibrated tensor is degenerate (a circular-point coefficient vanishes)")
    # p + q = -r with |p| = la, |q| = lb
    cos_ang = np.clip((la**2 + lr**2 - lb**2) / (2 * la * max(lr, 1e-300)), -1.0, 1.0)
    ang = np.arccos(cos_ang)
    base = -r / lr if lr > 0 else 1.0 + 0j
    best: tuple[tuple[float, int], list[np.ndarray], float] | None = None
    for sgn in (1.0, -1.0):
        p = la * base * np.exp(1j * sgn * ang)
        X2 = p / a_coef
        X3 = (-r - p) / b_coef
        for phi2 in -np.angle(X2) / 2 + np.array([0.0, np.pi]):
            for phi3 in -np.angle(X3) / 2 + np.array([0.0, np.pi]):
                A = np.stack(
                    [trifocal_tensor_from_cameras(*_cameras_ref0(phi2, e[:2], phi3, e[2:])).ravel() for e in np.eye(4)],
                    axis=1,
                )
                x, *_ = np.linalg.lstsq(A, Tn.ravel(), rcond=None)
                fit = float(np.linalg.norm(A @ x - Tn.ravel()))
                for sign in (1.0, -1.0):
                    xs = sign * x / np.linalg.norm(x[:2])
                    cams = _cameras_ref0(phi2, xs[:2], phi3, xs[2:])
                    front = 0
                    if un is not None:
                        front = int(np.sum(np.all(_depths(cams, _triangulate(cams, un)) > 0, axis=0)))
                    key = (round(fit, 9), -front)
                    if best is None or key < best[0]:
                        best = (key, cams, fit)
    assert best is not None
    return best[1], best[2]


def _resection(un: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Camera [R(phi) | t] from normalised columns (n,) of known points X (n, 2), linear (1D DLT)."""
    Xh = np.hstack([X, np.ones((X.shape[0], 1))])
    rows = np.hstack([-Xh, un[:, None] * Xh])  # unknowns: P[0], P[1]
    p = np.linalg.svd(rows)[2][-1].reshape(2, 3)
    c, s = (p[0, 0] + p[1, 1]) / 2, (p[0, 1] - p[1, 0]) / 2
    lam = np.hypot(c, s)
    P = np.hstack([rotation(np.arctan2(s, c)), p[:, 2:] / lam])
    if np.mean(Xh @ P[1] > 0) < 0.5:  # p is defined up to sign; keep the points in front
        P = np.hstack([rotation(np.arctan2(-s, -c)), -p[:, 2:] / lam])
    return P


def _pose_of(P: np.ndarray) -> np.ndarray:
    """(x, y, phi) of a camera [R(phi) | t]: centre ``-R^T t``."""
    phi = np.arctan2(P[0, 1], P[0, 0])
    c = -rotation(phi).T @ P[:, 2]
    return np.array([c[0], c[1], phi])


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


# --------------------------------------------------------------------------------------------------
# Recipe (Algorithm 1, step 3)
# --------------------------------------------------------------------------------------------------


def recommended_third_views(
    d_e: float,
    d_i: float,
    *,
    pattern_radius: float = 0.3,
    half_fov: float = np.deg2rad(64.0),
    margin: float = np.deg2rad(5.0),
    max_turn: float = np.deg2rad(45.0),
) -> np.ndarray:
    """Extra views for self-calibrating a conventional camera (Algorithm 1, step 3), measured recipe.

    Measured by ``scripts/calibration_study.py`` (docs/calibration.md) for a 640 px camera with
    fx ~ 150 px and an evader pattern 0.3-0.6 m across: the three-view cubic of Faugeras et al.
    (2000) with C1, C2 and any one more view is hopeless (the pattern spans ~70 px; median fx
    error ~100 % at 0.25-1 px noise, and even bundle adjustment of three such views has a
    Cramer-Rao bound above 100 %). Extra views on an orbit do not fix it. What works:

    * Do not move: at C2 (``d_e`` straight in front of the evader) turn the camera IN PLACE (DDR
      wheels opposite, camera on the axle) to ``+-t2/2`` and ``+-t2``, and at C1 (``d_e + d_i``)
      to ``+-t1``, with ``t = min(max_turn, half_fov - margin - atan(r / (d - r)))`` at each
      distance ``d`` (``r = pattern_radius``): every marker stays in view and the pattern reaches
      the image side, where the perspective tells ``fx`` apart (36 and 45 deg for d_e = d_i = 1).
    * Start from the in-place homography ``K R K^-1`` (fixed points ``u0 +- i fx``,
      :func:`calibrate_from_rotation`) and bundle-adjust all eight views, views ordered C1, C2,
      then these six, with ``known_poses={0: C1, 1: C2}`` and
      ``shared_centres=[[1, 2, 3, 4, 5], [0, 6, 7]]`` (:func:`refine_calibration`).
      Measured at 0.5 px noise: median fx error below 1 % (see docs/calibration.md).

    Returns:
        (6, 3) poses ``(x, y, phi)`` in the C2 frame (phi CCW from +y, the paper's phi_3):
        C2 turned ``+t2/2, -t2/2, +t2, -t2``, then C1 = ``(0, -d_i)`` turned ``+t1, -t1``.

    Raises:
        ValueError: non-positive distances, or the pattern cannot stay in view with a 10 deg turn.
    """
    for name, value in (("d_e", d_e), ("d_i", d_i), ("pattern_radius", pattern_radius)):
        if not np.isfinite(value) or value <= 0:
            raise ValueError(f"{name} must be positive and finite, got {value!r}")
    if d_e <= pattern_radius:
        raise ValueError(f"d_e = {d_e} must exceed pattern_radius = {pattern_radius} (camera inside)")

    def turn(d: float) -> float:
        return float(min(max_turn, half_fov - margin - np.arctan(pattern_radius / (d - pattern_radius))))

    t2, t1 = turn(d_e), turn(d_e + d_i)
    if t2 < np.deg2rad(10.0):
        raise ValueError(
            f"the pattern (radius {pattern_radius} m at d_e = {d_e} m) leaves no room to turn at least"
            " 10 deg inside the field of view: take the views from farther away"
        )
    return np.array(
        [[0.0, 0.0, t2 / 2], [0.0, 0.0, -t2 / 2], [0.0, 0.0, t2], [0.0, 0.0, -t2], [0.0, -d_i, t1], [0.0, -d_i, -t1]]
    )
