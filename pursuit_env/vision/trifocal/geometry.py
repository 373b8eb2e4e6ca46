"""1D projective points (Eq. 23), 1D cameras and the tensor from geometry (Eqs. 24-26), the pose of C3 (Eq. 29).

Geometry (docs/conventions.md, verified numerically in tests/vision/trifocal/test_geometry.py):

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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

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
