"""Tests of ``trifocal.geometry``: 1D points (Eq. 23), cameras, the tensor of Eqs. 24-26, Eq. 29."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pursuit_env.vision.trifocal import (
    Pose,
    bearings_from_points,
    camera_matrix,
    points_from_bearings,
    points_from_pixels,
    pose_from_center,
    project,
    tensor_eq25,
    tensor_eq26,
    tensor_from_cameras,
)
from tests.vision.trifocal.synthetic import D_E, D_I, FX, U0, random_c3, truth

# -- 1D points (Eq. 23) ------------------------------------------------------------------------------


def test_points_from_pixels_is_un_one_and_has_the_bearing() -> None:
    t = np.array([-1.0, -0.2, 0.0, 0.4, 1.1])
    p = points_from_pixels(U0 + FX * np.tan(t), FX, U0)
    np.testing.assert_allclose(p[:, 1], 1.0)  # ERRATA: [u_n, 1], not [u_n, 0]
    np.testing.assert_allclose(bearings_from_points(p), t, atol=1e-12)
    np.testing.assert_allclose(bearings_from_points(points_from_bearings(t)), t, atol=1e-15)
    assert p[4, 0] > 0  # right of the principal point = positive bearing
    with pytest.raises(ValueError, match="fx"):
        points_from_pixels([1.0], 0.0, U0)


def test_pose_is_relative_position_of_c2_origin() -> None:
    """t = -R C: C2's origin seen from C3 is at (tx3, ty3); C3's centre projects to the origin of C3."""
    pose = Pose.from_center(1.2, -0.7, 0.9)
    np.testing.assert_allclose(project(np.array([[0.0, 0.0]]), *vars(pose).values())[0], [pose.tx3, pose.ty3])
    np.testing.assert_allclose(project(np.array([[1.2, -0.7]]), *vars(pose).values())[0], [0, 0], atol=1e-15)
    # heading phi is CCW from +y: a camera at the origin with phi = +90 deg looks along -x
    assert bearings_from_points(project(np.array([[-1.0, 0.0]]), math.pi / 2, 0.0, 0.0))[0] == pytest.approx(
        0
    )
    assert pose_from_center(0.0, -D_I, 0.0) == (0.0, D_I)  # C1 = (phi1, tx1, ty1) = (0, 0, d_i)


# -- Tensor from geometry (Eqs. 24-26) --------------------------------------------------------------


def test_tensor_from_camera_matrices_is_eq26() -> None:
    rng = np.random.default_rng(1)
    M1, M2 = camera_matrix(0.0, 0.0, D_I), camera_matrix(0.0, 0.0, 0.0)
    for _ in range(20):
        p = random_c3(rng, omni=True)
        T = tensor_from_cameras(M1, M2, camera_matrix(p.phi3, p.tx3, p.ty3))
        np.testing.assert_allclose(T, tensor_eq26(p.phi3, p.tx3, p.ty3, D_I), atol=1e-12)
        assert T[1, 1, 0] == T[1, 1, 1] == 0.0  # T221 = T222 = 0


def test_eq25_holds_with_errata_t212_only() -> None:
    rng = np.random.default_rng(2)
    for _ in range(20):
        p1, p3 = rng.uniform(-3, 3, 3), rng.uniform(-3, 3, 3)
        T = tensor_from_cameras(camera_matrix(*p1), camera_matrix(0, 0, 0), camera_matrix(*p3))
        np.testing.assert_allclose(T, tensor_eq25(*p1, *p3), atol=1e-12)
        (phi1, tx1, _), (phi3, tx3, _) = p1, p3
        printed_t212 = tx3 * math.sin(phi1) - tx1 * math.cos(phi3)  # as printed in the paper
        assert abs(printed_t212 - T[1, 0, 1]) > 1e-6


def test_eq29_with_errata_sign_and_eq28_alpha() -> None:
    rng = np.random.default_rng(4)
    for _ in range(20):
        p = random_c3(rng, omni=True)
        x, y = p.evader_position(D_E)
        np.testing.assert_allclose([x, y], truth(p), atol=1e-12)
        printed_x = p.tx3 - math.sin(p.phi3) * D_E  # Eq. 29 as printed: wrong unless sin(phi3) = 0
        assert abs(printed_x - x) == pytest.approx(2 * abs(math.sin(p.phi3)) * D_E)
        alpha = rng.uniform(-3, 3)
        T = tensor_eq26(p.phi3, p.tx3, p.ty3, D_I) / alpha
        assert D_I / math.hypot(T[0, 0, 0], T[0, 0, 1]) == pytest.approx(abs(alpha))
        assert D_I * math.cos(p.phi3) / T[0, 0, 1] == pytest.approx(alpha)  # Eq. 28 where cos != 0
