"""Self-calibration from the circular points: ``(fx, u0)`` from three views (Algorithm 1, step 3).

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

Also the limit of two coincident centres: the fixed points of the in-place rotation homography.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pursuit_env.vision.calibration.results import CalibrationError, CalibrationResult
from pursuit_env.vision.calibration.tensor import (
    MIN_CORRESPONDENCES,
    _check_tensor,
    _check_views,
    _estimate_tensor,
    _normalizer,
    sampson_error,
)

__all__ = [
    "calibrate_from_rotation",
    "calibrate_or_raise",
    "circular_point_cubic",
    "estimate_rotation_homography",
    "self_calibrate",
]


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
