"""Euclidean decomposition of a calibrated 1D trifocal tensor, triangulation and resection (Sec. 4, Eqs. 24-25).

Once ``(fx, u0)`` are known (Faugeras, Quan & Sturm 2000), the tensor on normalised columns gives the
relative poses of the three views; these start the bundle adjustment of :mod:`.bundle`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pursuit_env.vision.calibration.tensor import _check_tensor, rotation, trifocal_tensor_from_cameras

__all__ = [
    "decompose_calibrated_tensor",
]


# --------------------------------------------------------------------------------------------------
# Euclidean decomposition of a calibrated tensor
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
