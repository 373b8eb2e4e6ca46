"""The uncalibrated 1D trifocal tensor in pixel coordinates (Sec. 4, Eqs. 23-24; Faugeras, Quan & Sturm 2000).

Camera matrices ``K [R | t]``, projection to pixel columns, the tensor of three cameras, and its linear
(Hartley-normalised) estimate from >= 7 correspondences with transfer and Sampson errors.

Pose convention of this package (the paper's C2 frame, ``docs/conventions.md``): a pose is
``(x, y, phi)``: the camera centre in a planar frame with ``x`` right and ``y`` forward of C2, and
``phi`` the counter-clockwise rotation of its optical axis from ``+y`` (the paper's ``phi_3``, Eq. 29).
Then the camera coordinates of a point ``p`` are ``R(phi) (p - c)`` with
``R(phi) = [[cos, sin], [-sin, cos]]``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = [
    "calibrated_tensor",
    "camera_matrix",
    "estimate_uncalibrated_tensor",
    "project_pixels",
    "rotation",
    "sampson_error",
    "transfer_error",
    "trifocal_tensor_from_cameras",
]

MIN_CORRESPONDENCES = 7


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
