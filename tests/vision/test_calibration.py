"""Tests of the 1D camera self-calibration (Algorithm 1 step 3; Faugeras, Quan & Sturm 2000)."""

from __future__ import annotations

import numpy as np
import pytest

from pursuit_env.vision.calibration import (
    CalibrationError,
    calibrate_from_rotation,
    calibrate_or_raise,
    calibrated_tensor,
    camera_matrix,
    circular_point_cubic,
    decompose_calibrated_tensor,
    estimate_rotation_homography,
    estimate_uncalibrated_tensor,
    project_pixels,
    recommended_third_views,
    refine_calibration,
    rotation,
    sampson_error,
    self_calibrate,
    transfer_error,
    trifocal_tensor_from_cameras,
)

AUX = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 0.0]])  # C1, C2 of Sec. 4 (d_i = 1)


def random_scene(rng: np.random.Generator, n: int = 10, min_turn_deg: float = 10.0):
    """Random intrinsics, points around (0, 1.5) and three views, the third turned >= min_turn."""
    fx = rng.uniform(100.0, 800.0)
    u0 = rng.uniform(200.0, 400.0)
    pts = rng.uniform(-0.4, 0.4, (n, 2)) + [0.0, 1.5]
    turn = np.deg2rad(rng.uniform(min_turn_deg, 40.0)) * rng.choice([-1.0, 1.0])
    c3 = np.array([0.0, 1.5]) - 1.2 * np.array([-np.sin(turn), np.cos(turn)])
    poses = np.array([AUX[0], AUX[1], [c3[0], c3[1], turn]])
    poses[:, :2] += rng.normal(0.0, 0.05, (3, 2))
    u = np.array([project_pixels(pts, p, fx, u0)[0] for p in poses])
    return fx, u0, pts, poses, u


def wide_scene(rng: np.random.Generator, n: int = 30):
    """Points spread over most of the field of view (well-conditioned), fx = 150, u0 = 322."""
    fx, u0 = 150.0, 322.0
    pts = np.column_stack([rng.uniform(-1.5, 1.5, n), rng.uniform(1.5, 3.5, n)])
    poses = np.array([[0.0, -0.5, 0.0], [0.0, 0.0, 0.0], [0.6, 0.3, np.deg2rad(30.0)]])
    u = np.array([project_pixels(pts, p, fx, u0)[0] for p in poses])
    return fx, u0, pts, poses, u


# ---------------------------------------------------------------------------------------------
# conventions and geometry
# ---------------------------------------------------------------------------------------------


def test_projection_follows_conventions():
    # a point to the camera's right has u > u0 (Eq. 23, docs/conventions.md)
    u, depth = project_pixels(np.array([[0.5, 2.0]]), (0.0, 0.0, 0.0), 150.0, 320.0)
    assert u[0] == pytest.approx(320.0 + 150.0 * 0.25) and depth[0] == pytest.approx(2.0)
    # turning the camera left (phi > 0, CCW) puts a point straight ahead to its right
    u, _ = project_pixels(np.array([[0.0, 2.0]]), (0.0, 0.0, 0.3), 150.0, 320.0)
    assert u[0] == pytest.approx(320.0 + 150.0 * np.tan(0.3))


def test_rotation_fixes_the_circular_point():
    phi = 0.7
    circ = np.array([1.0, 1.0j])
    np.testing.assert_allclose(rotation(phi) @ circ, np.exp(1j * phi) * circ, atol=1e-15)


def test_tensor_definition_satisfies_trilinear_constraint():
    rng = np.random.default_rng(1)
    fx, u0, pts, poses, u = random_scene(rng)
    T = trifocal_tensor_from_cameras(*[camera_matrix(p, fx, u0) for p in poses])
    x = [np.stack([ui, np.ones_like(ui)], -1) for ui in u]
    vals = np.einsum("ijk,ni,nj,nk->n", T, *x)
    assert np.max(np.abs(vals)) < 1e-9 * np.linalg.norm(T) * np.max(np.abs(u)) ** 3
    # and a wrong correspondence violates it
    assert abs(np.einsum("ijk,i,j,k->", T, x[0][0], x[1][0], x[2][1])) > 1e-6 * np.linalg.norm(T)


def test_estimated_tensor_equals_true_tensor():
    rng = np.random.default_rng(2)
    fx, u0, pts, poses, u = random_scene(rng)
    T = trifocal_tensor_from_cameras(*[camera_matrix(p, fx, u0) for p in poses])
    T /= np.linalg.norm(T)
    That = estimate_uncalibrated_tensor(*u)
    assert min(np.linalg.norm(That - T), np.linalg.norm(That + T)) < 1e-8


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


def test_estimate_rejects_too_few_points():
    with pytest.raises(ValueError, match="at least 7"):
        estimate_uncalibrated_tensor(np.arange(6.0), np.arange(6.0), np.arange(6.0))


# ---------------------------------------------------------------------------------------------
# decomposition, rotation homography, refinement, recipe
# ---------------------------------------------------------------------------------------------


def _relative_pose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    c = rotation(a[2]) @ (b[:2] - a[:2])
    return np.array([c[0], c[1], b[2] - a[2]])


def test_decomposition_recovers_relative_poses():
    rng = np.random.default_rng(12)
    for _ in range(10):
        fx, u0, pts, poses, u = random_scene(rng)
        T = estimate_uncalibrated_tensor(*u)
        cams, fit = decompose_calibrated_tensor(calibrated_tensor(T, fx, u0), (u - u0) / fx)
        assert fit < 1e-8
        rel = [_relative_pose(poses[0], p) for p in poses[1:]]
        s = np.hypot(*rel[0][:2])
        for P, r in zip(cams[1:], rel, strict=True):
            np.testing.assert_allclose(P[:, :2], rotation(r[2]), atol=1e-7)
            np.testing.assert_allclose(-P[:, :2].T @ P[:, 2], r[:2] / s, atol=1e-7)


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


def test_refinement_noise_free_from_linear_start():
    rng = np.random.default_rng(14)
    fx, u0, pts, poses, u = random_scene(rng)
    b = refine_calibration(u)
    assert b.ok and b.rms_px < 1e-6
    assert b.fx == pytest.approx(fx, rel=1e-6) and b.u0 == pytest.approx(u0, rel=1e-6)


def test_recipe_views_keep_markers_in_view_and_calibrate():
    rng = np.random.default_rng(15)
    extra = recommended_third_views(1.0, 1.0)
    assert extra.shape == (6, 3) and np.all(extra[:4, :2] == 0.0)
    np.testing.assert_allclose(extra[4:, :2], [[0.0, -1.0], [0.0, -1.0]])
    poses = np.vstack([AUX, extra])
    for _ in range(3):
        pts = rng.uniform(-0.3, 0.3, (10, 2)) + [0.0, 1.0]  # worst case: radius 0.3 m
        cols = [project_pixels(pts, p, 150.0, 322.0) for p in poses]
        assert all(np.all(d > 0) and np.all((c > 0) & (c < 640)) for c, d in cols)
        u = np.array([c for c, _ in cols])
        noisy = u + rng.normal(0.0, 0.5, u.shape)
        b = refine_calibration(
            noisy, known_poses={0: AUX[0], 1: AUX[1]}, initial_poses=poses, shared_centres=[[1, 2, 3, 4, 5], [0, 6, 7]]
        )
        assert b.ok and abs(b.fx - 150.0) < 0.1 * 150.0
    exact = refine_calibration(
        u, known_poses={0: AUX[0], 1: AUX[1]}, initial_poses=poses, shared_centres=[[1, 2, 3, 4, 5], [0, 6, 7]]
    )
    assert exact.fx == pytest.approx(150.0, rel=1e-6) and exact.u0 == pytest.approx(322.0, rel=1e-6)
    np.testing.assert_allclose(exact.poses, poses, atol=1e-6)


def test_recipe_and_refinement_reject_bad_input():
    with pytest.raises(ValueError, match="d_e"):
        recommended_third_views(-1.0, 1.0)
    with pytest.raises(ValueError, match="pattern_radius"):
        recommended_third_views(0.2, 1.0)
    with pytest.raises(ValueError, match="m >= 3"):
        refine_calibration(np.zeros((2, 8)))
    u = np.tile(np.arange(8.0), (3, 1)) * [[1.0], [1.1], [1.2]]
    with pytest.raises(ValueError, match="views 0 and 1"):
        refine_calibration(u, known_poses={0: AUX[0]})
    with pytest.raises(ValueError, match="initial_poses"):
        refine_calibration(u, initial_poses=np.zeros((2, 3)))
    with pytest.raises(ValueError, match="shared_centres"):
        refine_calibration(u, shared_centres=[[1, 7]])
