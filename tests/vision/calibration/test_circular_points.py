"""Tests of the circular-point self-calibration (Algorithm 1 step 3; Faugeras, Quan & Sturm 2000)."""

from __future__ import annotations

import numpy as np
import pytest

from pursuit_env.vision.calibration import (
    CalibrationError,
    calibrate_from_rotation,
    calibrate_or_raise,
    camera_matrix,
    circular_point_cubic,
    estimate_rotation_homography,
    estimate_uncalibrated_tensor,
    project_pixels,
    sampson_error,
    self_calibrate,
    transfer_error,
    trifocal_tensor_from_cameras,
)
from tests.vision.calibration.scenes import AUX, random_scene, wide_scene


def test_cubic_vanishes_at_circular_point_images():
    rng = np.random.default_rng(3)
    fx, u0, pts, poses, u = random_scene(rng)
    T = trifocal_tensor_from_cameras(*[camera_matrix(p, fx, u0) for p in poses])
    c = circular_point_cubic(T)
    scale = np.abs(c) @ np.abs([u0 + 1j * fx]) ** np.arange(3, -1, -1)
    assert abs(np.polyval(c, u0 + 1j * fx)) < 1e-12 * scale
    assert abs(np.polyval(c, u0 - 1j * fx)) < 1e-12 * scale


# ---------------------------------------------------------------------------------------------
# self-calibration
# ---------------------------------------------------------------------------------------------


def test_noise_free_calibration_is_exact_over_random_configurations():
    rng = np.random.default_rng(4)
    for _ in range(60):
        fx, u0, pts, poses, u = random_scene(rng, n=int(rng.integers(7, 15)))
        r = self_calibrate(pixels=u)
        assert r.ok, r.reason
        assert r.fx == pytest.approx(fx, rel=1e-6)
        assert r.u0 == pytest.approx(u0, rel=1e-6)
        assert r.residual < 1e-6


def test_tensor_input_gives_same_result():
    rng = np.random.default_rng(5)
    fx, u0, pts, poses, u = random_scene(rng)
    r = self_calibrate(estimate_uncalibrated_tensor(*u), image_width=640.0)
    assert r.ok and np.isnan(r.residual)
    assert r.fx == pytest.approx(fx, rel=1e-6) and r.u0 == pytest.approx(u0, rel=1e-6)


def test_shared_orientation_is_degenerate():
    rng = np.random.default_rng(6)
    fx, u0, pts, poses, _ = random_scene(rng)
    poses[:, 2] = 0.2  # one orientation for all three views
    u = np.array([project_pixels(pts, p, fx, u0)[0] for p in poses])
    r = self_calibrate(pixels=u)
    assert not r.ok and "degenerate" in r.reason and r.degeneracy < 1e-8
    with pytest.raises(CalibrationError, match="degenerate") as info:
        calibrate_or_raise(pixels=u)
    assert info.value.result == r
    # with noise the cubic no longer vanishes, but the result must still be flagged
    noisy = u + rng.normal(0.0, 0.5, u.shape)
    assert not self_calibrate(pixels=noisy).ok
    assert not self_calibrate(pixels=noisy, pixel_sigma=0.5).ok


def test_noise_gives_ok_result_close_to_truth():
    rng = np.random.default_rng(7)
    for _ in range(5):
        fx, u0, pts, poses, u = wide_scene(rng)
        r = self_calibrate(pixels=u + rng.normal(0.0, 0.1, u.shape), pixel_sigma=0.1)
        assert r.ok, r.reason
        assert abs(r.fx - fx) < max(3 * r.fx_std, 0.03 * fx)
        assert abs(r.fx - fx) < 0.05 * fx and abs(r.u0 - u0) < 10.0
        assert 0.0 < r.fx_std < 0.05 * fx


def test_ill_conditioned_views_are_flagged_not_silently_wrong():
    # the evader pattern at 1-2 m with a 5 deg turn: the cubic is hopeless at 0.5 px
    rng = np.random.default_rng(8)
    for _ in range(10):
        pts = rng.uniform(-0.2, 0.2, (10, 2)) + [0.0, 1.0]
        poses = np.array([AUX[0], AUX[1], [0.13, -0.49, np.deg2rad(5.0)]])
        u = np.array([project_pixels(pts, p, 150.0, 322.0)[0] for p in poses])
        r = self_calibrate(pixels=u + rng.normal(0.0, 0.5, u.shape), pixel_sigma=0.5)
        assert not r.ok
        assert "ill-conditioned" in r.reason or "no complex" in r.reason or "residual" in r.reason


def test_no_complex_root_pair_is_reported():
    T = np.zeros((2, 2, 2))
    T[0, 0, 0], T[0, 0, 1], T[0, 1, 1], T[1, 1, 1] = 1.0, -6.0, 11.0, -6.0  # (u-1)(u-2)(u-3)
    np.testing.assert_allclose(circular_point_cubic(T), [1.0, -6.0, 11.0, -6.0])
    r = self_calibrate(T)
    assert not r.ok and "no complex" in r.reason and np.isnan(r.fx)
    with pytest.raises(CalibrationError, match="no complex"):
        calibrate_or_raise(T)


def test_large_residual_is_reported():
    rng = np.random.default_rng(9)
    fx, u0, pts, poses, u = random_scene(rng, n=30)
    bad = u + rng.normal(0.0, 20.0, u.shape)  # gross errors in every view
    r = self_calibrate(pixels=bad, max_residual_px=1.0)
    assert not r.ok
    assert r.residual > 1.0 and "residual" in r.reason
    assert transfer_error(estimate_uncalibrated_tensor(*u), *u) < 1e-8
    assert sampson_error(estimate_uncalibrated_tensor(*u), *u) < 1e-8


def test_repeated_points_are_reported():
    rng = np.random.default_rng(10)
    fx, u0, pts, poses, u = random_scene(rng, n=7)
    u[:, 6] = u[:, 5]
    r = self_calibrate(pixels=u)
    assert not r.ok and "not unique" in r.reason


def test_out_of_image_principal_point_is_reported():
    rng = np.random.default_rng(11)
    fx, u0, pts, poses, u = random_scene(rng)
    r = self_calibrate(estimate_uncalibrated_tensor(*u), image_width=100.0)
    assert not r.ok and "outside the image" in r.reason


@pytest.mark.parametrize(
    ("args", "kwargs", "match"),
    [
        ((), {}, "give the tensor"),
        ((np.ones((2, 2)),), {}, "2x2x2"),
        ((np.zeros((2, 2, 2)),), {}, "not all zero"),
        ((np.full((2, 2, 2), np.nan),), {}, "finite"),
        ((), {"pixels": (np.arange(7.0), np.arange(7.0))}, "exactly three"),
        ((), {"pixels": (np.arange(6.0),) * 3}, "at least 7"),
        ((), {"pixels": (np.arange(7.0), np.arange(8.0), np.arange(7.0))}, "correspond"),
        ((), {"pixels": (np.arange(7.0), np.full(7, np.nan), np.arange(7.0))}, "u2 contains non-finite"),
        ((), {"pixels": (np.arange(7.0), np.ones(7), np.arange(7.0))}, "same pixel column"),
        ((), {"pixels": (np.ones((7, 2)),) * 3}, "1D array"),
        ((np.ones((2, 2, 2)),), {"max_residual_px": 0.0}, "max_residual_px"),
        ((np.ones((2, 2, 2)),), {"pixel_sigma": -1.0}, "pixel_sigma"),
        ((np.ones((2, 2, 2)),), {"image_width": -5.0}, "image_width"),
    ],
)
def test_bad_inputs_raise(args, kwargs, match):
    with pytest.raises(ValueError, match=match):
        self_calibrate(*args, **kwargs)


def test_rotation_homography_gives_exact_intrinsics():
    rng = np.random.default_rng(13)
    pts = rng.uniform(-0.3, 0.3, (9, 2)) + [0.0, 1.0]
    ua = project_pixels(pts, (0.0, 0.0, 0.4), 150.0, 322.0)[0]
    ub = project_pixels(pts, (0.0, 0.0, -0.3), 150.0, 322.0)[0]
    H = estimate_rotation_homography(ua, ub)
    np.testing.assert_allclose((H[0, 0] * ua + H[0, 1]) / (H[1, 0] * ua + H[1, 1]), ub, atol=1e-8)
    r = calibrate_from_rotation(ua, ub)
    assert r.ok and r.fx == pytest.approx(150.0, rel=1e-8) and r.u0 == pytest.approx(322.0, rel=1e-8)
    assert not calibrate_from_rotation(ua, ua + 3.0).ok  # a shift, not a rotation
