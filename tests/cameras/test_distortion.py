"""Radial distortion of the pinhole camera (Brown-Conrady k1, k2): projection, its inverse, the presets."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from pursuit_env.cameras.models import REALISTIC_DISTORTION, OmnidirectionalCamera, PinholeCamera
from pursuit_env.cameras.scene import realistic_camera

DISTORTED = [
    PinholeCamera.default(k1=REALISTIC_DISTORTION[0], k2=REALISTIC_DISTORTION[1]),
    PinholeCamera.default(k1=-0.02, k2=0.001),  # barrel with a positive k2: never folds
    PinholeCamera.narrow(k1=0.05),  # pincushion
    PinholeCamera.narrow(k1=-0.1, k2=-0.01),
]
IDS = ["realistic", "barrel+k2", "pincushion", "narrow-barrel"]


def _points_in_view(cam: PinholeCamera, rng: np.random.Generator, n: int = 2000) -> np.ndarray:
    """Points whose ideal projection spans the image and a margin around it; the visible ones."""
    Z = rng.uniform(0.3, 4.0, n)
    x = rng.uniform(-1.3, 1.3, n) * 0.5 * cam.width / cam.fx
    y = rng.uniform(-1.3, 1.3, n) * 0.5 * cam.height / cam.fy
    P = np.column_stack((x * Z, y * Z, Z))
    return P[cam.project(P)[1]]


def test_zero_distortion_is_the_old_arithmetic_bit_for_bit():
    rng = np.random.default_rng(0)
    P = np.column_stack((rng.uniform(-5, 5, 500), rng.uniform(-4, 4, 500), rng.uniform(-1, 6, 500)))
    for cam in (PinholeCamera(), PinholeCamera.narrow(), PinholeCamera.default(k1=0.0, k2=0.0)):
        assert not cam.is_distorted
        # the projection as it was before distortion existed
        Z = P[:, 2]
        front = Z > 0
        inv = np.divide(1.0, Z, out=np.full(Z.shape, np.nan), where=front)
        uv = P[:, :2] * inv[:, None]
        uv *= (cam.fx, -cam.fy)
        uv += (cam.u0, cam.v0)
        got, vis = cam.project(P)
        assert np.array_equal(got, uv, equal_nan=True)
        inside = np.all((uv >= -0.5) & (uv < (cam.width - 0.5, cam.height - 0.5)), axis=1)
        assert np.array_equal(vis, front & inside)
        px = uv[vis]
        un = (px[:, 0] - cam.u0) / cam.fx
        assert np.array_equal(cam.normalized_coordinate(px[:, 0]), un)
        assert np.array_equal(cam.pixel_to_bearing(px), np.arctan(un))
        assert np.array_equal(cam.column_to_bearing(px[:, 0]), np.arctan(un))
        assert np.array_equal(cam.projective_1d(px), np.stack((un, np.ones_like(un)), axis=-1))
        assert cam.half_fov == math.atan(min(cam.u0 + 0.5, cam.width - 0.5 - cam.u0) / cam.fx)
        assert cam.undistort_normalized(np.array([0.3, -0.2])).tolist() == [0.3, -0.2]


def test_projection_of_a_known_point_by_hand():
    cam = PinholeCamera(640, 480, 300.0, 300.0, 319.5, 239.5, k1=-0.01, k2=0.001)
    # X/Z = 0.5, Y/Z = 0.25: r^2 = 0.3125, 1 + k1 r^2 + k2 r^4 = 1 - 0.003125 + 0.00009765625 = 0.99697265625
    uv, vis = cam.project(np.array([[1.0, 0.5, 2.0]]))
    assert vis[0]
    assert uv[0, 0] == pytest.approx(319.5 + 300.0 * 0.5 * 0.99697265625, abs=1e-12)  # 469.0458984375
    assert uv[0, 1] == pytest.approx(239.5 - 300.0 * 0.25 * 0.99697265625, abs=1e-12)  # 164.72705078125
    assert uv[0].tolist() == pytest.approx([469.0458984375, 164.72705078125], abs=1e-12)


@pytest.mark.parametrize("cam", DISTORTED, ids=IDS)
def test_projection_is_opencvs_model(cam):
    P = _points_in_view(cam, np.random.default_rng(1))
    K = np.array([[cam.fx, 0.0, cam.u0], [0.0, cam.fy, cam.v0], [0.0, 0.0, 1.0]])
    # OpenCV's camera frame has Y down
    ref, _ = cv2.projectPoints(P * (1.0, -1.0, 1.0), np.zeros(3), np.zeros(3), K, np.array([cam.k1, cam.k2, 0, 0, 0.0]))
    np.testing.assert_allclose(cam.project(P)[0], ref[:, 0], atol=1e-9)


@pytest.mark.parametrize("cam", DISTORTED, ids=IDS)
def test_pixel_to_ray_methods_invert_project(cam):
    P = _points_in_view(cam, np.random.default_rng(2))
    assert len(P) > 800
    px = cam.project(P)[0]
    xy = P[:, :2] / P[:, 2:]
    # normalized coordinates back to better than 1e-6 px (in fact ~1e-13)
    assert np.max(np.abs(cam.pixel_to_normalized(px) - xy) * cam.fx) < 1e-6
    t = np.arctan2(P[:, 0], P[:, 2])
    np.testing.assert_allclose(cam.pixel_to_bearing(px), t, atol=1e-12)
    np.testing.assert_allclose(cam.column_to_bearing(px[:, 0], px[:, 1]), t, atol=1e-12)
    np.testing.assert_allclose(cam.normalized_coordinate(px[:, 0], px[:, 1]), xy[:, 0], atol=1e-12)
    np.testing.assert_allclose(cam.projective_1d(px)[:, 0], xy[:, 0], atol=1e-12)
    # undistort_pixels gives where the ideal camera sees the same rays
    np.testing.assert_allclose(cam.undistort_pixels(px), cam.without_distortion().project(P)[0], atol=1e-8)


@pytest.mark.parametrize("cam", DISTORTED, ids=IDS)
def test_every_pixel_undistorts_and_redistorts(cam):
    u, v = np.meshgrid(np.linspace(-0.5, cam.width - 0.5, 81), np.linspace(-0.5, cam.height - 0.5, 61))
    px = np.stack((u.ravel(), v.ravel()), axis=-1)  # the whole image, corners included
    xy = cam.pixel_to_normalized(px)
    assert np.isfinite(xy).all()
    back = cam.project(np.column_stack((xy, np.ones(len(xy)))))[0]
    assert np.max(np.abs(back - px)) < 1e-6


def test_distorted_column_needs_its_row():
    cam = DISTORTED[0]
    with pytest.raises(ValueError, match="radial distortion.*row v"):
        cam.normalized_coordinate(400.0)
    with pytest.raises(ValueError, match="radial distortion"):
        cam.column_to_bearing(np.array([400.0]))
    # on the principal row the column alone fixes the ray: t = atan(undistorted x)
    x = cam.undistort_normalized(np.array([(400.0 - cam.u0) / cam.fx, 0.0]))[0]
    assert cam.column_to_bearing(400.0, cam.v0) == pytest.approx(math.atan(x), abs=1e-15)


def test_points_beyond_the_fold_are_not_projectable():
    cam = DISTORTED[0]  # k1 = -0.01: r (1 + k1 r^2) peaks at r = 1/sqrt(0.03) = 5.77
    assert cam.fold_radius == pytest.approx(1.0 / math.sqrt(0.03))
    assert cam.max_reach == pytest.approx(cam.fold_radius * 2.0 / 3.0)
    # x = 10 would distort to 10 (1 - 1) = 0, the image centre, were it not refused
    uv, vis = cam.project(np.array([[10.0, 0.0, 1.0], [5.0, 0.0, 1.0]]))
    assert np.isnan(uv[0]).all() and not vis[0]
    assert np.isfinite(uv[1]).all() and not vis[1]  # inside the fold, outside the image
    assert np.isnan(cam.undistort_normalized(np.array([cam.max_reach + 0.01, 0.0]))).all()


def test_bad_distortion_raises_naming_it():
    with pytest.raises(ValueError, match=r"PinholeCamera.k1, k2 = \(-0.05, 0.0\) fold over"):
        PinholeCamera.default(k1=-0.05)  # folds at distorted radius 1.72 < the edge column's 2.14
    with pytest.raises(ValueError, match="PinholeCamera.k1"):
        PinholeCamera(k1=math.nan)
    with pytest.raises(ValueError, match="PinholeCamera.k2"):
        PinholeCamera(k2="0.1")
    PinholeCamera.narrow(k1=-0.05)  # the narrow camera's corner (r = 1.05) is well inside the fold


def test_realistic_preset_and_its_documented_figures():
    assert REALISTIC_DISTORTION == (-0.01, 0.0)
    cam = realistic_camera("conventional")
    assert (cam.k1, cam.k2) == REALISTIC_DISTORTION
    assert realistic_camera(cam) is cam  # already distorted: kept
    omni = OmnidirectionalCamera()
    assert realistic_camera(omni) is omni and realistic_camera("omnidirectional") == omni
    assert math.degrees(cam.half_fov) == pytest.approx(66.13, abs=0.01)
    assert cam.half_fov == pytest.approx(float(cam.pixel_to_bearing(np.array([cam.width - 0.5, cam.v0]))), abs=1e-12)
    edge = cam.undistort_pixels(np.array([[639.5, cam.v0], [639.5, 479.5]]))
    shift = np.linalg.norm(edge - [[639.5, cam.v0], [639.5, 479.5]], axis=1)
    assert shift.tolist() == pytest.approx([17.2, 37.6], abs=0.05)  # models.REALISTIC_DISTORTION's docstring
    assert cam.without_distortion() == PinholeCamera.default()
