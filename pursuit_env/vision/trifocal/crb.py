"""Cramer-Rao bound of the evader position (Eq. 29) under the bearing model of C1, C2, C3 (Eqs. 23, 25)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pursuit_env.vision.trifocal.geometry import Pose, _as_points, rotation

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
