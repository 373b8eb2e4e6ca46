"""Pose of C3 from the tensor (Eqs. 27-28, ERRATA fixes), linear triangulation, the twin resolved by cheirality."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pursuit_env.vision.trifocal.geometry import Pose, rotation

_J = np.array([[0.0, 1.0], [-1.0, 0.0]])  # (a, b) -> (b, -a): normal of a 2D direction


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
