"""The 1D trifocal tensor estimator of the evader's position (paper Sec. 4, Eqs. 23-29, Algorithm 1).

Geometry (docs/conventions.md, verified numerically in tests/vision/test_trifocal.py):

- Everything is expressed in the frame of the auxiliary view C2, attached to the evader: C2 at the
  origin facing +y, the evader centre at (0, d_e), C1 at (0, -d_i) facing +y.
- A 1D camera with pose (phi, tx, ty) (the relative pose of Eq. 25) maps a point X of the C2 frame to
  ``p = R(phi) X + t`` in its own frame (x right, y forward), ``R(phi) = [[c, s], [-s, c]]``,
  ``t = (tx, ty) = -R(phi) C`` for the camera centre C, i.e. ``tx = -x c - y s``, ``ty = x s - y c``
  as printed under Eq. 25. phi is the camera's heading measured counter-clockwise from +y. C1 is
  (0, 0, d_i) and C2 is (0, 0, 0).
- An *oriented* 1D point is a positive multiple of p: ``[sin t, cos t]`` for a bearing t (positive to
  the camera's right), ``[u_n, 1]`` for a conventional camera (Eq. 23 with the ERRATA fix). The
  estimators use the sign (the point is in front of / at the bearing of the camera) to resolve the
  twin, and the norm as the measurement metric: a point's residual is its bearing error times
  ``|point|**2``, i.e. the error of u_n for ``[u_n, 1]`` points and of the bearing for unit points,
  the maximum-likelihood metric for pixel noise of either camera.
- Tensor indices i, j, k go with the views C1, C2, C3 (points u, v, w): ``sum T_ijk u_i v_j w_k = 0``
  (Eq. 24). T is stored as a (2, 2, 2) array, ``T[i-1, j-1, k-1]``; flattened it is the order of Eq. 25.

Two estimators of the pose of C3 (and so of the evader in C3's frame, the pursuer's reduced space):

- ``"svd"``: the paper's plain linear estimator (Eq. 24 stacked, SVD, Eqs. 27-29 with the ERRATA
  fixes), Hartley-style point normalization, twin resolved by cheirality.
- ``"constrained"``: the tensor restricted to the structure of Eq. 26 (T221 = T222 = 0, known C1-C2
  geometry, calibrated views: 3 DOF), solved in closed form with sin^2 + cos^2 = 1 imposed, twin
  resolved by cheirality, then a few Gauss-Newton iterations on the bearing reprojection error of all
  three views (pose of C3 plus the marker points, C1 and C2 fixed: the maximum-likelihood estimate).

The transfer error E (Guerrero et al. 2008) flags the degenerate tensor of Algorithm 1 (C3 at the
centre of C1 or C2). ERRATA: E detects a degenerate tensor, not a wrong pose (an exact 7-point fit has
E = 0 whatever its error). Measured: with pixel noise the fitted tensor is not numerically degenerate
even when C3 coincides with C2, and E stays at its noise level (~0.01 rad), so the test only fires for
(nearly) noise-free coincidence; the constrained estimator has no such degeneracy at all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

MIN_POINTS_SVD = 7
"""The 8-element tensor has 7 DOF: at least 7 correspondences (Sec. 4)."""
MIN_POINTS_CONSTRAINED = 4
"""The constrained problem has 3 DOF; 4 points leave one redundant equation."""
DEFAULT_E_THRESHOLD = 0.15
"""Transfer error (rad) above which the tensor is declared degenerate (Algorithm 1, step 7).

Exact coincidence gives E ~ 0.52 (one view's transfer undefined); pixel noise of 1 px (omni, 200 px
radius) gives a median of 0.02 and a maximum of ~0.12 over random poses."""

_J = np.array([[0.0, 1.0], [-1.0, 0.0]])  # (a, b) -> (b, -a): normal of a 2D direction


# --------------------------------------------------------------------------------------------------
# 1D projective points (Sec. 4, Fig. 3, Eq. 23)
# --------------------------------------------------------------------------------------------------


def points_from_bearings(bearings: ArrayLike) -> NDArray[np.float64]:
    """Omnidirectional 1D points ``[sin t, cos t]`` of bearings t (rad, positive to the right), Fig. 3a."""
    t = np.asarray(bearings, dtype=float)
    return np.stack([np.sin(t), np.cos(t)], axis=-1)


def points_from_pixels(u: ArrayLike, fx: float, u0: float) -> NDArray[np.float64]:
    """Conventional-camera 1D points ``[u_n, 1]``, ``u_n = (u - u0)/fx`` (Eq. 23; ERRATA: not [u_n, 0])."""
    if not (math.isfinite(fx) and fx > 0):
        raise ValueError(f"fx must be a positive finite focal length in pixels, got {fx!r}")
    if not math.isfinite(u0):
        raise ValueError(f"u0 must be finite, got {u0!r}")
    un = (np.asarray(u, dtype=float) - u0) / fx
    return np.stack([un, np.ones_like(un)], axis=-1)


def bearings_from_points(points: ArrayLike) -> NDArray[np.float64]:
    """Bearing ``t = atan2(p1, p2)`` of oriented 1D points (inverse of :func:`points_from_bearings`)."""
    p = _as_points(points, "points")
    return np.arctan2(p[..., 0], p[..., 1])


def _as_points(points: ArrayLike, name: str, allow_nan: bool = False) -> NDArray[np.float64]:
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"{name} must be an (n, 2) array of 1D points, got shape {p.shape}")
    if not allow_nan and not np.all(np.isfinite(p)):
        raise ValueError(f"{name} contains non-finite values")
    return p


# --------------------------------------------------------------------------------------------------
# 1D cameras and the tensor from geometry (Eqs. 25-26)
# --------------------------------------------------------------------------------------------------


def rotation(phi: float) -> NDArray[np.float64]:
    """``R(phi) = [[cos, sin], [-sin, cos]]``: C2-frame vectors into a camera of heading phi (Eq. 25)."""
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, s], [-s, c]])


def pose_from_center(x: float, y: float, phi: float) -> tuple[float, float]:
    """``(tx, ty) = (-x c - y s, x s - y c)`` of a camera at (x, y) with heading phi (text under Eq. 25)."""
    c, s = math.cos(phi), math.sin(phi)
    return -x * c - y * s, x * s - y * c


def camera_matrix(phi: float, tx: float, ty: float) -> NDArray[np.float64]:
    """The 2x3 1D camera ``[R(phi) | t]`` (homogeneous 2D point -> 1D point)."""
    return np.hstack([rotation(phi), np.array([[tx], [ty]])])


def project(X: ArrayLike, phi: float, tx: float, ty: float) -> NDArray[np.float64]:
    """Oriented 1D points ``R(phi) X + t`` of C2-frame points X (n, 2) in a camera of pose (phi, tx, ty)."""
    X = _as_points(X, "X")
    return X @ rotation(phi).T + np.array([tx, ty])


def tensor_from_cameras(M1: ArrayLike, M2: ArrayLike, M3: ArrayLike) -> NDArray[np.float64]:
    """The 1D trifocal tensor of three 2x3 cameras, from first principles.

    The three rays through one point X meet: ``det [[M1, u, 0, 0], [M2, 0, v, 0], [M3, 0, 0, w]] = 0``
    (6x6). The determinant is trilinear in (u, v, w); its coefficients are the ``T_ijk`` of Eq. 24. The
    overall sign is chosen so that it equals Eq. 25 with alpha = 1.
    """
    Ms = [np.asarray(M, dtype=float) for M in (M1, M2, M3)]
    for name, M in zip(("M1", "M2", "M3"), Ms, strict=True):
        if M.shape != (2, 3):
            raise ValueError(f"{name} must be a 2x3 1D camera matrix, got shape {M.shape}")
    A = np.zeros((6, 6))
    for view, M in enumerate(Ms):
        A[2 * view : 2 * view + 2, :3] = M
    T = np.empty((2, 2, 2))
    for i in range(2):
        for j in range(2):
            for k in range(2):
                B = A.copy()
                B[i, 3] = B[2 + j, 4] = B[4 + k, 5] = 1.0
                T[i, j, k] = np.linalg.det(B)
    return T


def tensor_eq25(
    phi1: float, tx1: float, ty1: float, phi3: float, tx3: float, ty3: float
) -> NDArray[np.float64]:
    """Eq. 25 with alpha = 1 (C2 the reference view), with the ERRATA fix T212 = tx3 c1 - tx1 c3."""
    c1, s1, c3, s3 = math.cos(phi1), math.sin(phi1), math.cos(phi3), math.sin(phi3)
    return np.array(
        [
            ty1 * s3 - ty3 * s1,
            ty1 * c3 + tx3 * s1,
            ty3 * c1 - ty1 * c3,
            ty1 * s3 - tx3 * c1,
            -ty3 * c1 - tx1 * s3,
            tx3 * c1 - tx1 * c3,
            tx1 * c3 - ty3 * s1,
            tx3 * s1 - tx1 * s3,
        ]
    ).reshape(2, 2, 2)


def tensor_eq26(phi3: float, tx3: float, ty3: float, d_i: float) -> NDArray[np.float64]:
    """Eq. 26 (alpha = 1): the tensor of this set-up, C1 = (0, 0, d_i) and C2 = (0, 0, 0)."""
    c3, s3 = math.cos(phi3), math.sin(phi3)
    return np.array([d_i * s3, d_i * c3, ty3 - d_i * c3, d_i * s3 - tx3, -ty3, tx3, 0.0, 0.0]).reshape(
        2, 2, 2
    )


# --------------------------------------------------------------------------------------------------
# Pose of C3 and the evader (Eqs. 27-29)
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Pose:
    """Pose (phi3, tx3, ty3) of the current view C3 relative to C2, in the sense of Eq. 25."""

    phi3: float
    tx3: float
    ty3: float

    def twin(self) -> Pose:
        """The twin (phi3 + pi, -t3) that fits the tensor equally well (ERRATA): same camera, reversed."""
        return Pose(_wrap(self.phi3 + math.pi), -self.tx3, -self.ty3)

    def evader_position(self, d_e: float) -> tuple[float, float]:
        """Evader in C3's frame: ``x = tx3 + sin(phi3) d_e``, ``y = ty3 + cos(phi3) d_e`` (Eq. 29, ERRATA)."""
        return self.tx3 + math.sin(self.phi3) * d_e, self.ty3 + math.cos(self.phi3) * d_e

    @classmethod
    def from_center(cls, x: float, y: float, phi: float) -> Pose:
        """Pose of a camera at (x, y) in the C2 frame with heading phi (CCW from +y)."""
        return cls(phi, *pose_from_center(x, y, phi))


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def poses_from_tensor(T: ArrayLike, d_i: float) -> tuple[Pose, Pose]:
    """Eqs. 27-28 with the ERRATA fixes: the two twins (alpha > 0 first, then alpha < 0).

    ``alpha = d_i / hypot(T111, T112)`` (no 0/0 at phi3 = +-90 deg), ``phi3 = atan2(T111, T112)``,
    ``tx3 = alpha T212``, ``ty3 = -alpha T211``; the other sign of alpha gives the twin.
    """
    T = np.asarray(T, dtype=float)
    if T.shape != (2, 2, 2) or not np.all(np.isfinite(T)):
        raise ValueError(f"T must be a finite (2, 2, 2) tensor, got shape {T.shape}")
    h = math.hypot(T[0, 0, 0], T[0, 0, 1])
    if h == 0.0:
        raise ValueError("T111 = T112 = 0: the tensor carries no orientation of C3 (degenerate)")
    alpha = d_i / h
    pose = Pose(math.atan2(T[0, 0, 0], T[0, 0, 1]), alpha * T[1, 0, 1], -alpha * T[1, 0, 0])
    return pose, pose.twin()


def triangulate(
    points: ArrayLike, poses: list[Pose] | tuple[Pose, ...], weights: ArrayLike | None = None
) -> NDArray[np.float64]:
    """Linear least-squares triangulation of n points seen by k views of known pose.

    ``points`` is (k, n, 2). Each view gives ``n_v . (R_v X + t_v) = 0`` with n_v the normal of the
    observed ray (the signed distance of X to the ray); ``weights`` (k, n) scale these equations.
    Points on the common line of two views have no depth: their X is returned as NaN.
    """
    P = np.asarray(points, dtype=float)
    if P.ndim != 3 or P.shape[2] != 2 or P.shape[0] != len(poses) or P.shape[0] < 2:
        raise ValueError(f"points must be (k >= 2, n, 2) with k = len(poses), got shape {P.shape}")
    Wt = np.ones(P.shape[:2]) if weights is None else np.asarray(weights, dtype=float)
    A = np.zeros((P.shape[1], 2, 2))
    b = np.zeros((P.shape[1], 2))
    for v, pose in enumerate(poses):
        R = rotation(pose.phi3)
        nrm = (P[v] @ _J.T) * Wt[v][:, None]  # normal of the ray, weighted
        a = nrm @ R  # row of the equation a . X = -n . t
        rhs = -(nrm @ np.array([pose.tx3, pose.ty3]))
        A += a[:, :, None] * a[:, None, :]
        b += a * rhs[:, None]
    return _solve2(A, b)


def _solve2(A: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Batched 2x2 solve; near-singular systems give NaN rows."""
    det = A[:, 0, 0] * A[:, 1, 1] - A[:, 0, 1] * A[:, 1, 0]
    scale = np.maximum(A[:, 0, 0] * A[:, 1, 1], 1e-300)
    with np.errstate(divide="ignore", invalid="ignore"):
        det = np.where(np.abs(det) > 1e-12 * scale, det, np.nan)
        x0 = (A[:, 1, 1] * b[:, 0] - A[:, 0, 1] * b[:, 1]) / det
        x1 = (A[:, 0, 0] * b[:, 1] - A[:, 1, 0] * b[:, 0]) / det
    return np.stack([x0, x1], axis=-1)


def cheirality(pose: Pose, X: ArrayLike, w: ArrayLike) -> float:
    """Mean cosine between the observed rays w and the rays ``R X + t`` predicted by ``pose``.

    +1 for a pose that puts every point at its observed bearing, -1 for its twin; points without a
    depth (NaN rows of X) are ignored.
    """
    X = np.asarray(X, dtype=float)
    w = np.asarray(w, dtype=float)
    p = X @ rotation(pose.phi3).T + np.array([pose.tx3, pose.ty3])
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = np.sum(p * w, axis=1) / (np.linalg.norm(p, axis=1) * np.linalg.norm(w, axis=1))
    cos = cos[np.isfinite(cos)]
    return float(np.mean(cos)) if cos.size else 0.0


def resolve_twin(pose: Pose, X: ArrayLike, w: ArrayLike) -> Pose:
    """Keep ``pose`` or its twin, whichever puts the points X in front of C3 at the observed bearings."""
    return pose if cheirality(pose, X, w) >= 0.0 else pose.twin()


# --------------------------------------------------------------------------------------------------
# Linear estimation (Eq. 24)
# --------------------------------------------------------------------------------------------------


def design_matrix(u: ArrayLike, v: ArrayLike, w: ArrayLike) -> NDArray[np.float64]:
    """Rows ``u_i v_j w_k`` (n, 8), ordered T111, T112, ..., T222, so that ``A @ T.ravel() = 0`` (Eq. 24)."""
    u, v, w = (_as_points(p, name) for p, name in ((u, "u"), (v, "v"), (w, "w")))
    if not (u.shape == v.shape == w.shape):
        raise ValueError(f"u, v, w must have the same shape, got {u.shape}, {v.shape}, {w.shape}")
    return np.einsum("ni,nj,nk->nijk", u, v, w).reshape(-1, 8)


def normalizing_transform(points: ArrayLike) -> NDArray[np.float64]:
    """A 2x2 1D normalizing transform H of one view (Hartley-style, for conditioning Eq. 24).

    Rotate the mean ray to [0, 1]; if every ray is then within 80 deg of it, also translate and scale
    the coordinate ``tan`` to zero mean and unit RMS. A point p becomes ``H p``.
    """
    p = _as_points(points, "points")
    d = np.sum(p / np.linalg.norm(p, axis=1, keepdims=True), axis=0)
    nd = np.linalg.norm(d)
    if nd < 1e-12:
        return np.eye(2)
    dx, dy = d / nd
    H = np.array([[dy, -dx], [dx, dy]])
    q = p @ H.T
    if np.all(q[:, 1] > math.cos(math.radians(80.0)) * np.linalg.norm(q, axis=1)):
        tau = q[:, 0] / q[:, 1]
        m = float(np.mean(tau))
        s = float(np.sqrt(np.mean((tau - m) ** 2)))
        if s > 1e-12:
            H = np.array([[1.0 / s, -m / s], [0.0, 1.0]]) @ H
    return H


def estimate_tensor_svd(
    u: ArrayLike, v: ArrayLike, w: ArrayLike, normalize: bool = True
) -> NDArray[np.float64]:
    """The paper's linear estimator: stack Eq. 24 for n >= 7 triplets, T = the smallest right singular vector.

    With ``normalize``, each view's points are first mapped by :func:`normalizing_transform` H and
    the tensor of the normalized points T' is mapped back, ``T_ijk = T'_abc H1_ai H2_bj H3_ck``.
    Returns T with unit Frobenius norm (its sign is arbitrary: see :func:`poses_from_tensor`).
    """
    u, v, w = (_as_points(p, name) for p, name in ((u, "u"), (v, "v"), (w, "w")))
    n = u.shape[0]
    if n < MIN_POINTS_SVD:
        raise ValueError(f"estimate_tensor_svd needs at least {MIN_POINTS_SVD} correspondences, got {n}")
    if normalize:
        H = [normalizing_transform(p) for p in (u, v, w)]
        u, v, w = (p @ h.T for p, h in zip((u, v, w), H, strict=True))
        u, v, w = (p / np.linalg.norm(p, axis=1, keepdims=True) for p in (u, v, w))
    A = design_matrix(u, v, w)
    T = np.linalg.svd(A, full_matrices=True)[2][-1].reshape(2, 2, 2)
    if normalize:
        T = np.einsum("abc,ai,bj,ck->ijk", T, *H)
    return T / np.linalg.norm(T)


def design_singular_values(u: ArrayLike, v: ArrayLike, w: ArrayLike) -> NDArray[np.float64]:
    """Singular values of the normalized Eq. 24 system, descending (a 2D null space = degenerate)."""
    u, v, w = (_as_points(p, name) for p, name in ((u, "u"), (v, "v"), (w, "w")))
    H = [normalizing_transform(p) for p in (u, v, w)]
    pts = [p @ h.T for p, h in zip((u, v, w), H, strict=True)]
    pts = [p / np.linalg.norm(p, axis=1, keepdims=True) for p in pts]
    return np.linalg.svd(design_matrix(*pts), compute_uv=False)


# --------------------------------------------------------------------------------------------------
# Transfer error (Guerrero et al. 2008) and the degenerate case (Algorithm 1)
# --------------------------------------------------------------------------------------------------


def transfer(T: ArrayLike, a: ArrayLike, b: ArrayLike, target: int) -> NDArray[np.float64]:
    """Points of view ``target`` (0, 1, 2 for C1, C2, C3) transferred from the other two views' a, b.

    Contracting Eq. 24 with the two known points leaves a linear form l on the target view; the
    transferred point is its null vector ``(l2, -l1)`` (a projective point: sign arbitrary). Rows where
    l vanishes (the transfer is undefined: degenerate tensor) are NaN.
    """
    T = np.asarray(T, dtype=float)
    a = _as_points(a, "a")
    b = _as_points(b, "b")
    spec = {0: "ijk,nj,nk->ni", 1: "ijk,ni,nk->nj", 2: "ijk,ni,nj->nk"}
    if target not in spec:
        raise ValueError(f"target must be 0, 1 or 2 (view C1, C2, C3), got {target!r}")
    l = np.einsum(spec[target], T, a, b)
    tiny = 1e-9 * np.linalg.norm(T) * np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
    out = np.stack([l[:, 1], -l[:, 0]], axis=-1)
    out[np.linalg.norm(l, axis=1) <= tiny] = np.nan
    return out


def transfer_error(T: ArrayLike, u: ArrayLike, v: ArrayLike, w: ArrayLike) -> float:
    """E: mean angle (rad, modulo pi) between each view's observed points and those transferred from
    the other two views through T (Guerrero et al. 2008). An undefined transfer counts pi/2."""
    u, v, w = (_as_points(p, name) for p, name in ((u, "u"), (v, "v"), (w, "w")))
    T = np.asarray(T, dtype=float)
    if T.shape != (2, 2, 2):
        raise ValueError(f"T must be a (2, 2, 2) tensor, got shape {T.shape}")
    if not (u.shape == v.shape == w.shape):
        raise ValueError(f"u, v, w must have the same shape, got {u.shape}, {v.shape}, {w.shape}")
    return _transfer_error(T, u, v, w)


def _transfer_error(T: NDArray, u: NDArray, v: NDArray, w: NDArray) -> float:
    (t111, t112), (t121, t122) = T[0].tolist()
    (t211, t212), (t221, t222) = T[1].tolist()
    u1, u2, v1, v2, w1, w2 = u[:, 0], u[:, 1], v[:, 0], v[:, 1], w[:, 0], w[:, 1]
    # linear forms l on each target view (sum over the other two indices); transferred point (l2, -l1)
    a1 = (t111 * v1 + t121 * v2) * w1 + (t112 * v1 + t122 * v2) * w2
    a2 = (t211 * v1 + t221 * v2) * w1 + (t212 * v1 + t222 * v2) * w2
    b1 = (t111 * u1 + t211 * u2) * w1 + (t112 * u1 + t212 * u2) * w2
    b2 = (t121 * u1 + t221 * u2) * w1 + (t122 * u1 + t222 * u2) * w2
    c1 = (t111 * u1 + t211 * u2) * v1 + (t121 * u1 + t221 * u2) * v2
    c2 = (t112 * u1 + t212 * u2) * v1 + (t122 * u1 + t222 * u2) * v2
    L1 = np.stack([a1, b1, c1])
    L2 = np.stack([a2, b2, c2])
    O = np.stack([u, v, w])
    # angle between o and the null vector of l, folded to [0, pi/2]: atan(|o . l| / |o x l|)
    ang = np.arctan2(np.abs(O[..., 0] * L1 + O[..., 1] * L2), np.abs(O[..., 0] * L2 - O[..., 1] * L1))
    scale = float(np.linalg.norm(T)) * np.prod(np.hypot(O[..., 0], O[..., 1]), axis=0)
    ang[np.hypot(L1, L2) <= 1e-9 * scale] = math.pi / 2  # undefined transfer
    return float(np.mean(ang))


def is_degenerate(
    T: ArrayLike, u: ArrayLike, v: ArrayLike, w: ArrayLike, threshold: float = DEFAULT_E_THRESHOLD
) -> bool:
    """Algorithm 1's test ``E > threshold``: C3 at the centre of an auxiliary view (drive straight)."""
    return transfer_error(T, u, v, w) > threshold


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

    def __init__(self, u: NDArray, v: NDArray, d_i: float) -> None:
        self.d_i = d_i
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
            T = estimate_tensor_svd(self.u[sel], self.v[sel], w)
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


# --------------------------------------------------------------------------------------------------
# Cramer-Rao bound of the bearing model
# --------------------------------------------------------------------------------------------------


def position_crb(X: ArrayLike, pose: Pose, d_i: float, d_e: float, sigma: ArrayLike) -> NDArray[np.float64]:
    """Cramer-Rao bound (2x2 covariance) of the evader position (Eq. 29) in C3's frame.

    Model: the 3n bearings of the points X (n, 2) in C1, C2, C3 carry independent Gaussian noise of
    standard deviation ``sigma`` (rad; scalar or (3, n)); unknowns are the pose of C3 and the points
    (C1, C2, d_i, d_e known), i.e. exactly what the estimators know.
    """
    X = _as_points(X, "X")
    n = X.shape[0]
    sig = np.broadcast_to(np.asarray(sigma, dtype=float), (3, n))
    if not np.all(sig > 0):
        raise ValueError("sigma must be positive")
    c, s = math.cos(pose.phi3), math.sin(pose.phi3)
    R = [np.eye(2), np.eye(2), rotation(pose.phi3)]
    t = [np.array([0.0, d_i]), np.zeros(2), np.array([pose.tx3, pose.ty3])]
    J = np.zeros((3, n, 3 + 2 * n))
    idx = np.arange(n)
    for v in range(3):
        p = X @ R[v].T + t[v]
        dbear = np.stack([p[:, 1], -p[:, 0]], axis=1) / np.sum(p * p, axis=1)[:, None]  # d atan2(px, py)
        JX = dbear @ R[v]
        J[v, idx, 3 + 2 * idx] = JX[:, 0]
        J[v, idx, 4 + 2 * idx] = JX[:, 1]
        if v == 2:
            dR = np.array([[-s, c], [-c, -s]])
            J[v, :, 0] = np.sum(dbear * (X @ dR.T), axis=1)
            J[v, :, 1:3] = dbear
    J = (J / sig[..., None]).reshape(3 * n, -1)
    cov = np.linalg.inv(J.T @ J)
    G = np.zeros((2, 3 + 2 * n))  # d (x, y) / d (phi3, tx3, ty3), Eq. 29
    G[:, 0] = [c * d_e, -s * d_e]
    G[0, 1] = G[1, 2] = 1.0
    return G @ cov @ G.T


# --------------------------------------------------------------------------------------------------
# The estimator used in the control loop (Algorithm 1)
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class EstimateResult:
    """One frame's estimate (Algorithm 1). ``ok`` False: no usable estimate, drive straight (step 7).

    x, y: evader in C3's frame (the pursuer's reduced space when the camera sits at its origin);
    phi3, tx3, ty3: pose of C3 (Eq. 25); transfer_error: E (rad); degenerate: E > threshold.
    """

    x: float
    y: float
    phi3: float
    tx3: float
    ty3: float
    transfer_error: float
    n_points: int
    ok: bool
    reason: str
    degenerate: bool = False

    @property
    def position(self) -> NDArray[np.float64]:
        """``np.array([x, y])``."""
        return np.array([self.x, self.y])


class TrifocalEstimator:
    """Evader position from the current view's markers, given the two auxiliary views (Algorithm 1).

    ``method="svd"``: the paper's estimator (linear 8-element tensor, n >= 7); ``"constrained"``: the
    Eq. 26 structure with calibrated views (3 DOF, n >= 4). ``refine``: ``iterations`` Gauss-Newton
    steps on the bearing reprojection error after either linear estimate (``joint``: over the points
    too, the ML estimate). With method "svd" a degenerate tensor (E > ``e_threshold``) gives
    ``ok=False``; the constrained estimate stays valid there (the known C1-C2 geometry removes the
    degeneracy) and only reports ``degenerate=True``; ``report_transfer_error=False`` skips computing E for
    it (E is then NaN: a caller that tests the degenerate configuration itself saves ~20 % per frame).
    """

    def __init__(
        self,
        d_e: float,
        d_i: float,
        method: Literal["svd", "constrained"] = "constrained",
        refine: bool = True,
        iterations: int = 3,
        joint: bool = True,
        e_threshold: float = DEFAULT_E_THRESHOLD,
        report_transfer_error: bool = True,
    ) -> None:
        _check_distance(d_e, "d_e")
        _check_distance(d_i, "d_i")
        if method not in ("svd", "constrained"):
            raise ValueError(f"method must be 'svd' or 'constrained', got {method!r}")
        if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 0:
            raise ValueError(f"iterations must be a non-negative int, got {iterations!r}")
        if not (math.isfinite(e_threshold) and e_threshold > 0):
            raise ValueError(f"e_threshold must be positive, got {e_threshold!r}")
        self.d_e, self.d_i = float(d_e), float(d_i)
        self.method, self.refine, self.iterations, self.joint = method, bool(refine), iterations, joint
        self.e_threshold = float(e_threshold)
        self.report_transfer_error = bool(report_transfer_error)
        self.min_points = MIN_POINTS_SVD if method == "svd" else MIN_POINTS_CONSTRAINED
        self._n: int | None = None
        # the default per-frame case (Eq. 26 linear estimate, no E): a path with fewer numpy calls
        linear = method == "constrained" and not (self.refine and iterations > 0)
        self._fast = linear and not self.report_transfer_error

    @property
    def initialized(self) -> bool:
        return self._n is not None

    def initialize(self, u1_points: ArrayLike, u2_points: ArrayLike) -> None:
        """Store the auxiliary views C1 (u) and C2 (v) (n, 2); NaN rows mark markers not seen there.

        Pre-computes what does not change: unit rays and weights, the pattern triangulated from
        C1/C2 (for the twin and the refinement's start) and the products u_i v_j of Eq. 24.
        """
        u = _as_points(u1_points, "u1_points", allow_nan=True)
        v = _as_points(u2_points, "u2_points", allow_nan=True)
        if u.shape != v.shape:
            raise ValueError(f"u1_points and u2_points must have the same shape, got {u.shape}, {v.shape}")
        with np.errstate(invalid="ignore"):
            usable = (np.linalg.norm(u, axis=1) > 0) & (np.linalg.norm(v, axis=1) > 0)
        usable &= np.all(np.isfinite(u), axis=1) & np.all(np.isfinite(v), axis=1)
        if usable.sum() < self.min_points:
            raise ValueError(
                f"initialize needs at least {self.min_points} markers seen in both auxiliary views, "
                f"got {int(usable.sum())}"
            )
        self._core = _Core(u[usable], v[usable], self.d_i)
        self._usable = usable
        self._all_usable = bool(usable.all())
        self._n = u.shape[0]

    def _estimate_constrained_linear(self, w: NDArray) -> EstimateResult:
        """``estimate`` for the constrained estimator without refinement or E (the same result)."""
        if not self._all_usable:
            w = w[self._usable]
        with np.errstate(invalid="ignore", over="ignore"):
            g3 = w[:, 0] * w[:, 0] + w[:, 1] * w[:, 1]
            valid = np.isfinite(g3) & (g3 > 0)
        m = int(np.count_nonzero(valid))
        if m < self.min_points:
            return _failed(m, f"{m} markers visible, the {self.method} estimator needs {self.min_points}")
        sel: NDArray | slice = slice(None)
        if m < valid.size:
            sel = valid
            w, g3 = w[valid], g3[valid]
        try:
            with np.errstate(all="ignore"):
                pose = self._core.linear(w / np.sqrt(g3)[:, None], sel, "constrained")[0]
        except (np.linalg.LinAlgError, ValueError) as exc:
            return _failed(m, f"estimation failed: {exc}")
        x, y = pose.evader_position(self.d_e)
        if not all(math.isfinite(a) for a in (x, y, pose.phi3, pose.tx3, pose.ty3)):
            return _failed(m, "non-finite estimate")
        return EstimateResult(x, y, _wrap(pose.phi3), pose.tx3, pose.ty3, math.nan, m, True, "", False)

    def estimate(self, w_points: ArrayLike) -> EstimateResult:
        """Evader position from the current view's 1D points (n, 2), NaN rows for markers not seen.

        Never raises on bad data in the loop: too few points or a failed solve give ``ok=False``.
        """
        if self._n is None:
            raise ValueError("TrifocalEstimator.estimate called before initialize")
        w = np.asarray(w_points, dtype=float)
        if w.shape != (self._n, 2):
            raise ValueError(
                f"w_points must have shape {(self._n, 2)} like the auxiliary views, got {w.shape}"
            )
        if self._fast:
            return self._estimate_constrained_linear(w)
        w = w[self._usable]
        with np.errstate(invalid="ignore"):
            valid = np.isfinite(w[:, 0]) & np.isfinite(w[:, 1]) & (w[:, 0] ** 2 + w[:, 1] ** 2 > 0)
        m = int(np.count_nonzero(valid))
        if m < self.min_points:
            return _failed(m, f"{m} markers visible, the {self.method} estimator needs {self.min_points}")
        sel = slice(None) if m == valid.size else valid
        w = w[sel]
        g3 = np.sum(w * w, axis=1)
        w = w / np.sqrt(g3)[:, None]
        core = self._core
        try:
            with np.errstate(all="ignore"):
                pose, T = core.linear(w, sel, self.method)
                if T is not None:  # Algorithm 1: test the paper's tensor before trusting its pose
                    err = _transfer_error(T, core.dirs12[0, sel], core.dirs12[1, sel], w)
                    if err > self.e_threshold:
                        return _failed(
                            m, f"degenerate tensor: E = {err:.3g} > {self.e_threshold:g}", err, True
                        )
                if self.refine and self.iterations > 0:
                    pose = core.refine(pose, w, g3, sel, self.iterations, self.joint)
                if T is None and self.report_transfer_error:
                    T = tensor_eq26(pose.phi3, pose.tx3, pose.ty3, self.d_i)
                    err = _transfer_error(T, core.dirs12[0, sel], core.dirs12[1, sel], w)
                elif T is None:
                    err = math.nan
        except (np.linalg.LinAlgError, ValueError) as exc:
            return _failed(m, f"estimation failed: {exc}")
        x, y = pose.evader_position(self.d_e)
        if not all(math.isfinite(a) for a in (x, y, pose.phi3, pose.tx3, pose.ty3)):
            return _failed(m, "non-finite estimate", err)
        degenerate = err > self.e_threshold
        reason = (
            f"degenerate tensor (E = {err:.3g}), pose from the known C1-C2 geometry" if degenerate else ""
        )
        return EstimateResult(x, y, _wrap(pose.phi3), pose.tx3, pose.ty3, err, m, True, reason, degenerate)


def _failed(m: int, reason: str, err: float = math.nan, degenerate: bool = False) -> EstimateResult:
    nan = math.nan
    return EstimateResult(nan, nan, nan, nan, nan, err, m, False, reason, degenerate)
