"""The constrained estimator of the pose of C3 (Eq. 24 with the tensor of Eq. 26, calibrated views).

The tensor restricted to the structure of Eq. 26 (T221 = T222 = 0, known C1-C2 geometry, calibrated
views: 3 DOF), solved in closed form with sin^2 + cos^2 = 1 imposed, twin resolved by cheirality, then a
few Gauss-Newton iterations on the bearing reprojection error of all three views (pose of C3 plus the
marker points, C1 and C2 fixed: the maximum-likelihood estimate).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pursuit_env.vision.trifocal.geometry import Pose, _as_points
from pursuit_env.vision.trifocal.pose_recovery import poses_from_tensor, triangulate
from pursuit_env.vision.trifocal.svd import estimate_tensor_svd

MIN_POINTS_CONSTRAINED = 4
"""The constrained problem has 3 DOF; 4 points leave one redundant equation."""


# --------------------------------------------------------------------------------------------------
# The constrained estimator (Eq. 26 structure, calibrated views, Gauss-Newton refinement)
# --------------------------------------------------------------------------------------------------


def _pose_from_normal(N: NDArray[np.float64]) -> Pose:
    """min |A a| with ``a1^2 + a2^2 = 1`` (alpha = 1 fixes the scale, the calibrated constraint):
    eliminate (a3, a4) = -K (a1, a2), then the smallest eigenvector of a 2x2 matrix (closed form).
    Plain floats: the 2x2 algebra costs less than the numpy calls it would take."""
    (n00, n01, n02, n03), (n10, n11, n12, n13), (n20, n21, g11, g12), (n30, n31, g21, g22) = N.tolist()
    det = g11 * g22 - g12 * g21
    if not abs(det) > 1e-300:
        raise np.linalg.LinAlgError("singular constrained system (markers on the C1-C2 axis?)")
    k11, k12 = (g22 * n20 - g12 * n30) / det, (g22 * n21 - g12 * n31) / det  # K = N[2:, 2:]^-1 N[2:, :2]
    k21, k22 = (g11 * n30 - g21 * n20) / det, (g11 * n31 - g21 * n21) / det
    m11, m12 = n00 - (n02 * k11 + n03 * k21), n01 - (n02 * k12 + n03 * k22)
    m22 = n11 - (n12 * k12 + n13 * k22)
    theta = 0.5 * math.atan2(2.0 * m12, m11 - m22)  # largest eigenvector (cos, sin)
    q0, q1 = -math.sin(theta), math.cos(theta)  # smallest one: (sin phi3, cos phi3)
    return Pose(math.atan2(q0, q1), -(k11 * q0 + k12 * q1), -(k21 * q0 + k22 * q1))


def _solve3(A: NDArray, b: NDArray) -> tuple[float, float, float]:
    """3x3 solve by Cramer's rule on Python floats (np.linalg.solve costs more than the arithmetic)."""
    (a, b_, c), (d, e, f), (g, h, i) = A.tolist()
    x, y, z = b.tolist()
    c1, c2, c3 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * c1 + b_ * c2 + c * c3
    if not abs(det) > 1e-300:
        raise np.linalg.LinAlgError("singular normal equations")
    return (
        (x * c1 + b_ * (z * f - y * i) + c * (y * h - z * e)) / det,
        (a * (y * i - z * f) + x * c2 + c * (z * d - y * g)) / det,
        (a * (e * z - h * y) + b_ * (y * g - d * z) + x * c3) / det,
    )


def _gauss_newton(
    zX: NDArray, wc: NDArray, g: NDArray, pose: Pose, d_i: float, iterations: int, joint: bool
) -> tuple[NDArray, Pose]:
    """Levenberg-Marquardt-damped Gauss-Newton on the weighted bearing errors of C1, C2, C3.

    Complex notation (fewer numpy calls): a ray p = (px, py) is ``z = py + i px``, so that its bearing
    is ``arg z``; a point X is ``zX = X1 + i X0``; C1, C2, C3 see ``zX + d_i``, ``zX`` and
    ``e^{i phi3} zX + (ty3 + i tx3)``. Residual of point m in view v: ``g_vm arg(z_vm wc_vm)`` with wc
    the conjugate observed unit ray, g its weight; ``d arg z = Im(dz / z)``. Unknowns: the pose of C3
    and (``joint``) the points, eliminated through the Schur complement of their 2x2 blocks
    (elementwise over m); with ``joint=False`` the pose only. A step that raises the cost is refused
    and the damping raised, so the result is never worse than the start.
    """

    def residuals(zX: NDArray, pose: Pose) -> tuple[NDArray, NDArray, complex, complex, float]:
        e, zt = complex(math.cos(pose.phi3), math.sin(pose.phi3)), complex(pose.ty3, pose.tx3)
        z = np.empty((3, zX.size), dtype=complex)
        z[0] = zX + d_i
        z[1] = zX
        z[2] = e * zX + zt
        r = g * np.angle(z * wc)
        return r, z, e, zt, float(np.vdot(r, r))

    r, z, e, zt, cost = residuals(zX, pose)
    lam = 1e-4
    for _ in range(iterations):
        k = g / z
        k3 = k[2]
        Jp = np.stack([(k3 * (z[2] - zt)).real, k3.real, k3.imag], axis=1)  # d r3 / d (phi3, tx3, ty3)
        U = Jp.T @ Jp
        U[np.diag_indices(3)] *= 1.0 + lam
        bp = Jp.T @ r[2]
        if joint:
            kap = k.copy()  # d r_v / d (X0, X1) = (Re, Im) of kap_v
            kap[2] *= e
            s1 = (kap.real**2 + kap.imag**2).sum(axis=0)
            s2 = (kap * kap).sum(axis=0)
            a, b, d = 0.5 * (s1 + s2.real) * (1.0 + lam), 0.5 * s2.imag, 0.5 * (s1 - s2.real) * (1.0 + lam)
            bX = (kap * r).sum(axis=0)
            det = a * d - b * b
            ia, ib, id_ = d / det, -b / det, a / det  # V^-1 per point
            j3x, j3y = kap[2].real, kap[2].imag
            qx, qy = j3x * ia + j3y * ib, j3x * ib + j3y * id_  # J3X V^-1
            S = U - Jp.T @ (Jp * (qx * j3x + qy * j3y)[:, None])
            dp = _solve3(S, Jp.T @ (qx * bX.real + qy * bX.imag) - bp)
            h = Jp @ np.array(dp)
            ex, ey = bX.real + j3x * h, bX.imag + j3y * h
            zXn = zX - (ib * ex + id_ * ey) - 1j * (ia * ex + ib * ey)
        else:
            dp = _solve3(U, -bp)
            zXn = zX
        pose_n = Pose(pose.phi3 + dp[0], pose.tx3 + dp[1], pose.ty3 + dp[2])
        r_n, z_n, e_n, zt_n, cost_n = residuals(zXn, pose_n)
        if cost_n <= cost:
            zX, pose, r, z, e, zt, cost = zXn, pose_n, r_n, z_n, e_n, zt_n, cost_n
            lam *= 0.1
        else:
            lam = max(lam * 100.0, 1e-3)
    return zX, pose


def _triangulate3(dx: NDArray, dy: NDArray, pose: Pose, d_i: float) -> tuple[NDArray, NDArray]:
    """Linear triangulation from C1, C2, C3 (unit rays (3, m)): ``n_v . (R_v X + t_v) = 0``,
    ``n_v = (dy, -dx)``; returns the components (X0, X1), NaN where the rays are parallel."""
    c, s = math.cos(pose.phi3), math.sin(pose.phi3)
    x0, x1, x2 = dx
    y0, y1, y2 = dy
    ax2, ay2 = c * y2 + s * x2, s * y2 - c * x2  # R3^T n3
    r0, r2 = x0 * d_i, x2 * pose.ty3 - y2 * pose.tx3  # -n_v . t_v (zero for C2)
    a = y0 * y0 + y1 * y1 + ax2 * ax2
    b = -(y0 * x0 + y1 * x1) + ax2 * ay2
    d = x0 * x0 + x1 * x1 + ay2 * ay2
    e, f = y0 * r0 + ax2 * r2, -x0 * r0 + ay2 * r2
    det = a * d - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        return (d * e - b * f) / det, (a * f - b * e) / det


class _Core:
    """What the auxiliary views fix once (Algorithm 1, initialization), and the per-frame solvers."""

    def __init__(self, u: NDArray, v: NDArray, d_i: float, normalize: bool = True) -> None:
        self.d_i = d_i
        self.normalize = normalize  # Hartley-style normalization of the SVD path's points (estimate_tensor_svd)
        self.g12 = np.stack([np.sum(u * u, axis=1), np.sum(v * v, axis=1)])
        self.dirs12 = np.stack([u, v]) / np.sqrt(self.g12)[..., None]
        self.u, self.v = u, v
        X = triangulate(self.dirs12, [Pose(0.0, 0.0, d_i), Pose(0.0, 0.0, 0.0)])
        self.has_depth = np.all(np.isfinite(X), axis=1)
        self.X12 = np.where(self.has_depth[:, None], X, 0.0)
        # Eq. 24 with the tensor of Eq. 26 is linear in a = (s3, c3, tx3, ty3)/alpha: with P, Q, S = u1 v1,
        # u1 v2, u2 v1, sum T u v w = d_i a1 (P w1 + Q w2) + d_i a2 (P w2 - Q w1) + (a3 w2 - a4 w1)(S - Q),
        # i.e. the rows of the system are A = w1 M0 + w2 M1 (w = (w1, w2)), M0 and M1 fixed here.
        du, dv = self.dirs12
        P, Q, S = du[:, 0] * dv[:, 0], du[:, 0] * dv[:, 1], du[:, 1] * dv[:, 0]
        D, z = S - Q, np.zeros_like(S)
        self.M0 = np.stack([d_i * P, -d_i * Q, z, -D], axis=1)
        self.M1 = np.stack([d_i * Q, d_i * P, D, z], axis=1)
        self.X12_list = [(float(a), float(b), bool(ok)) for (a, b), ok in zip(self.X12, self.has_depth, strict=True)]

    def linear(self, w: NDArray, sel: NDArray | slice, method: str) -> tuple[Pose, NDArray | None]:
        """Linear pose of C3 (twin resolved) from unit rays w (m, 2) of the markers ``sel``; the SVD
        tensor too for method "svd" (None otherwise)."""
        T = None
        if method == "svd":
            T = estimate_tensor_svd(self.u[sel], self.v[sel], w, normalize=self.normalize)
            pose = poses_from_tensor(T, self.d_i)[0]
        else:
            A = w[:, :1] * self.M0[sel] + w[:, 1:] * self.M1[sel]
            pose = _pose_from_normal(A.T @ A)
        # twin by cheirality: the pattern from C1/C2 must lie at the observed bearings of C3 (plain floats:
        # at most a dozen markers)
        c, s = math.cos(pose.phi3), math.sin(pose.phi3)
        tx, ty = pose.tx3, pose.ty3
        X = self.X12_list if isinstance(sel, slice) else [self.X12_list[i] for i in np.flatnonzero(sel).tolist()]
        side = 0.0
        for (x0, x1, ok), (a, b) in zip(X, w.tolist(), strict=True):
            if ok:
                px, py = c * x0 + s * x1 + tx, -s * x0 + c * x1 + ty
                side += (px * a + py * b) / math.hypot(px, py)
        return (pose.twin() if side < 0.0 else pose), T

    def refine(
        self, pose: Pose, w: NDArray, g3: NDArray, sel: NDArray | slice, iterations: int, joint: bool
    ) -> Pose:
        """Gauss-Newton from ``pose``: joint (points start triangulated from the three views) or the
        pose only (points fixed, triangulated from C1/C2)."""
        dx = np.concatenate([self.dirs12[:, sel, 0], w[None, :, 0]])
        dy = np.concatenate([self.dirs12[:, sel, 1], w[None, :, 1]])
        g = np.concatenate([self.g12[:, sel], g3[None]])
        X0, X1 = _triangulate3(dx, dy, pose, self.d_i)
        if not joint:  # the pattern from C1/C2 where it has a depth
            X, ok = self.X12[sel], self.has_depth[sel]
            X0, X1 = np.where(ok, X[:, 0], X0), np.where(ok, X[:, 1], X1)
        bad = ~(np.isfinite(X0) & np.isfinite(X1))
        if np.any(bad):
            X0, X1 = np.where(bad, self.X12[sel][:, 0], X0), np.where(bad, self.X12[sel][:, 1], X1)
        return _gauss_newton(X1 + 1j * X0, dy - 1j * dx, g, pose, self.d_i, iterations, joint)[1]


def estimate_pose_constrained(
    u: ArrayLike,
    v: ArrayLike,
    w: ArrayLike,
    d_i: float,
    refine: bool = True,
    iterations: int = 3,
    joint: bool = True,
) -> Pose:
    """Pose of C3 from n >= 4 triplets with the known C1-C2 geometry (Eq. 26: 3 DOF plus scale).

    1. Linear: Eq. 24 with T = Eq. 26 is linear in ``a = (s, c, tx3, ty3)/alpha``; the calibrated
       constraint ``s^2 + c^2 = 1`` fixes alpha = 1 (closed form).
    2. Twin: the pattern triangulated from C1, C2 must lie at the observed bearings of C3 (cheirality).
    3. ``refine``: ``iterations`` Gauss-Newton steps on the bearing reprojection error of the three
       views (ML estimate), over the pose of C3 and the points (``joint``) or the pose only.
    """
    _check_distance(d_i, "d_i")
    u, v, w = (_as_points(p, name) for p, name in ((u, "u"), (v, "v"), (w, "w")))
    if not (u.shape == v.shape == w.shape):
        raise ValueError(f"u, v, w must have the same shape, got {u.shape}, {v.shape}, {w.shape}")
    if u.shape[0] < MIN_POINTS_CONSTRAINED:
        raise ValueError(
            f"estimate_pose_constrained needs at least {MIN_POINTS_CONSTRAINED} points, got {u.shape[0]}"
        )
    core = _Core(u, v, d_i)
    g3 = np.sum(w * w, axis=1)
    w = w / np.sqrt(g3)[:, None]
    pose = core.linear(w, slice(None), "constrained")[0]
    return core.refine(pose, w, g3, slice(None), iterations, joint) if refine and iterations > 0 else pose


def _check_distance(value: float, name: str) -> None:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not math.isfinite(value)
        or value <= 0
    ):
        raise ValueError(f"{name} must be a positive finite distance (m), got {value!r}")
