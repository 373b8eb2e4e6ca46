"""The paper's linear estimator of the tensor: Eq. 24 stacked for n >= 7 triplets, solved by SVD, with
Hartley-style normalization of each view's points."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pursuit_env.vision.trifocal.geometry import _as_points

MIN_POINTS_SVD = 7
"""The 8-element tensor has 7 DOF: at least 7 correspondences (Sec. 4)."""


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
