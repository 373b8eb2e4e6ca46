"""Camera models and the marker pattern: projection formulas re-derived from geometry (Sec. 4, Fig. 3)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pursuit_env.cameras.markers import MarkerPattern, marker_hues
from pursuit_env.cameras.models import (
    DEFAULT_HALF_FOV,
    NARROW_HALF_FOV,
    OmnidirectionalCamera,
    PinholeCamera,
    observe,
    world_to_heading_frame,
)
from pursuit_env.params import GameParams


def _reduced(points_xy: np.ndarray, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Reduced-space (x, y) of world points, Eq. 1 as written in docs/conventions.md."""
    dx, dy = points_xy[:, 0] - pose[0], points_xy[:, 1] - pose[1]
    return dx * np.sin(pose[2]) - dy * np.cos(pose[2]), dx * np.cos(pose[2]) + dy * np.sin(pose[2])


def _random_pose(rng: np.random.Generator) -> np.ndarray:
    return np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-np.pi, np.pi)])


# --- frames ---------------------------------------------------------------------------------------------


def test_heading_frame_matches_reduced_space_and_phi():
    rng = np.random.default_rng(0)
    for _ in range(20):
        pose = _random_pose(rng)
        P = np.column_stack((rng.uniform(-10, 10, (50, 2)), rng.uniform(0, 2, 50)))
        H = world_to_heading_frame(P, pose, 0.0, 0.5)
        x, y = _reduced(P[:, :2], pose)
        np.testing.assert_allclose(H[:, 0], x, atol=1e-12)
        np.testing.assert_allclose(H[:, 1], y, atol=1e-12)
        np.testing.assert_allclose(H[:, 2], P[:, 2] - 0.5)
        for cam in (PinholeCamera(), OmnidirectionalCamera()):
            t = observe(cam, P, pose).bearings
            np.testing.assert_allclose(t, np.arctan2(x, y), atol=1e-12)  # phi of Eq. 4


def test_start_pose_right_is_plus_x_and_u_grows_right():
    # At t = 0 the pursuer is at the origin facing +y: the camera's right is world +x.
    pose = np.array([0.0, 0.0, np.pi / 2])
    cam = PinholeCamera()
    obs = observe(cam, np.array([[1.0, 3.0, 0.5], [-1.0, 3.0, 0.5], [0.0, 3.0, 0.5]]), pose)
    assert obs.bearings[0] > 0 > obs.bearings[1]
    assert obs.pixels[0, 0] > cam.u0 > obs.pixels[1, 0]
    assert obs.pixels[2, 0] == pytest.approx(cam.u0)
    assert obs.pixels[2, 1] == pytest.approx(cam.v0)  # at camera height: on the horizon row


def test_mount_offset_moves_camera_along_heading():
    pose = np.array([1.0, 2.0, 0.3])
    ahead = np.array([[1.0 + 4 * math.cos(0.3), 2.0 + 4 * math.sin(0.3), 0.5]])
    H = world_to_heading_frame(ahead, pose, 0.7, 0.5)
    np.testing.assert_allclose(H, [[0.0, 3.3, 0.0]], atol=1e-12)
    side = np.array([[1.0 + math.sin(0.3), 2.0 - math.cos(0.3), 0.5]])  # 1 m to the right of the centre
    cam = PinholeCamera(mount_offset=0.7)
    assert observe(cam, side, pose).bearings[0] == pytest.approx(math.atan2(1.0, -0.7))


# --- pinhole -------------------------------------------------------------------------------------------


def test_pinhole_presets_and_half_fov():
    assert PinholeCamera().half_fov == pytest.approx(DEFAULT_HALF_FOV)
    assert PinholeCamera.default().half_fov == pytest.approx(math.radians(65))
    assert PinholeCamera.narrow().half_fov == pytest.approx(math.radians(40))
    assert PinholeCamera.narrow().fx == pytest.approx(320 / math.tan(NARROW_HALF_FOV))
    assert PinholeCamera().half_fov > GameParams().S > PinholeCamera.narrow().half_fov  # Theorem 2
    cam = PinholeCamera.from_half_fov(math.radians(30), width=320, height=240)
    assert (cam.u0, cam.v0, cam.fy) == (159.5, 119.5, cam.fx)
    assert cam.half_fov == pytest.approx(math.radians(30))


def test_pinhole_projection_is_the_ray_through_the_pixel():
    rng = np.random.default_rng(1)
    cam = PinholeCamera(fx=400.0, fy=380.0, u0=300.0, v0=250.0)
    P = np.column_stack((rng.uniform(-3, 3, 200), rng.uniform(-2, 2, 200), rng.uniform(0.1, 10, 200)))
    px, _ = cam.project(P)
    # back-project: X_c/Z_c = (u - u0)/fx right, Y_c/Z_c = -(v - v0)/fy up (row index grows downward)
    ray = np.column_stack(((px[:, 0] - cam.u0) / cam.fx, -(px[:, 1] - cam.v0) / cam.fy, np.ones(200)))
    np.testing.assert_allclose(ray * P[:, 2:3], P, rtol=1e-12, atol=1e-12)
    # Eq. 23: u_n = tan(bearing); 1D projective point [u_n, 1]
    t = cam.bearing(P)
    np.testing.assert_allclose(cam.normalized_coordinate(px[:, 0]), np.tan(t), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(cam.pixel_to_bearing(px), t, atol=1e-12)
    np.testing.assert_allclose(cam.projective_1d(px)[:, 1], 1.0)


def test_pinhole_visibility_at_fov_edge_and_behind():
    cam = PinholeCamera.narrow()
    pose = np.array([0.0, 0.0, np.pi / 2])
    d, eps = 4.0, 1e-4
    t = np.array([cam.half_fov - eps, cam.half_fov + eps, -cam.half_fov + eps, -cam.half_fov - eps])
    P = np.column_stack((d * np.sin(t), d * np.cos(t), np.full(4, 0.5)))
    assert observe(cam, P, pose).visible.tolist() == [True, False, True, False]
    behind = np.array([[0.0, -3.0, 0.5], [0.1, 0.0, 0.5]])  # behind, and level with the lens
    obs = observe(cam, behind, pose)
    assert not obs.visible.any()
    assert np.isnan(obs.pixels[0]).all()
    vfov = math.atan(240 / cam.fy)
    high = np.array(
        [[0.0, 2.0, 0.5 + 2.0 * math.tan(vfov + 0.01)], [0.0, 2.0, 0.5 + 2.0 * math.tan(vfov - 0.01)]]
    )
    assert observe(cam, high, pose).visible.tolist() == [False, True]


# --- omnidirectional -----------------------------------------------------------------------------------


def _lift(cam: OmnidirectionalCamera, px: np.ndarray) -> np.ndarray:
    """Inverse unified model (Mei-Rives): pixel -> point on the unit sphere."""
    mx, my = (px[:, 0] - cam.u0) / cam.gamma, -(px[:, 1] - cam.v0) / cam.gamma
    r2 = mx**2 + my**2
    eta = (cam.xi + np.sqrt(1 + (1 - cam.xi**2) * r2)) / (r2 + 1)
    return np.column_stack((eta * mx, eta * my, eta - cam.xi))


@pytest.mark.parametrize("xi", [1.0, 0.8, 0.3])
def test_omni_projection_is_the_sphere_model(xi):
    rng = np.random.default_rng(2)
    cam = OmnidirectionalCamera(xi=xi, min_elevation=-0.25, max_elevation=1.2)
    P = rng.normal(size=(300, 3)) * [4, 4, 1]
    p = P / np.linalg.norm(P, axis=1, keepdims=True)
    P, p = P[p[:, 2] > 0.05 - xi], p[p[:, 2] > 0.05 - xi]  # the rest is not projectable
    px, vis = cam.project(P)
    assert np.isnan(cam.project([[0.0, 0.0, -1.0]])[0]).all()
    # geometry: the line from (0, 0, -xi) through p meets the plane z = 1 - xi at m
    s = 1.0 / (p[:, 2] + xi)
    np.testing.assert_allclose((px[:, 0] - cam.u0) / cam.gamma, s * p[:, 0], rtol=1e-10)
    np.testing.assert_allclose(-(px[:, 1] - cam.v0) / cam.gamma, s * p[:, 1], rtol=1e-10)
    np.testing.assert_allclose(_lift(cam, px), p, atol=1e-10)
    np.testing.assert_allclose(cam.pixel_to_bearing(px), np.arctan2(P[:, 0], P[:, 1]), atol=1e-12)
    elev = np.arcsin(p[:, 2])
    np.testing.assert_array_equal(vis, (elev >= -0.25) & (elev <= 1.2))


def test_omni_sees_all_around_and_forward_is_up():
    cam = OmnidirectionalCamera()
    pose = np.array([0.0, 0.0, np.pi / 2])
    t = np.linspace(-np.pi, np.pi, 73)[:-1]
    P = np.column_stack((3 * np.sin(t), 3 * np.cos(t), np.full(t.size, 0.8)))
    obs = observe(cam, P, pose)
    assert obs.visible.all()
    dt = (cam.pixel_to_bearing(obs.pixels) - t + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(dt, 0.0, atol=1e-12)
    ahead = obs.pixels[np.argmin(np.abs(t))]
    assert ahead[0] == pytest.approx(cam.u0) and ahead[1] < cam.v0
    np.testing.assert_allclose(
        cam.projective_1d(obs.pixels), np.column_stack((np.sin(t), np.cos(t))), atol=1e-12
    )


def test_omni_elevation_range_and_rim_fits_image():
    cam = OmnidirectionalCamera()
    pose = np.array([0.0, 0.0, 0.0])
    e = np.array(
        [
            cam.min_elevation - 1e-3,
            cam.min_elevation + 1e-3,
            cam.max_elevation - 1e-3,
            cam.max_elevation + 1e-3,
        ]
    )
    az = np.array([np.pi / 2, 0.0, 1.0, 2.0])  # pursuer faces +x: az = 0 is straight ahead
    P = np.column_stack((np.cos(e) * np.cos(az), np.cos(e) * np.sin(az), cam.height_above_ground + np.sin(e)))
    obs = observe(cam, P, pose)
    assert obs.visible.tolist() == [False, True, True, False]
    assert obs.pixels[1, 0] == pytest.approx(cam.u0)
    assert obs.pixels[1, 1] == pytest.approx(1.5, abs=0.5)  # the rim is 2 px inside the image top (-0.5)


# --- bad arguments -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "make",
    [
        lambda: PinholeCamera(width=0),
        lambda: PinholeCamera(fx=-1.0),
        lambda: PinholeCamera(u0=700.0),
        lambda: PinholeCamera(height_above_ground=float("nan")),
        lambda: PinholeCamera.from_half_fov(math.pi / 2),
        lambda: PinholeCamera.from_half_fov(0.0),
        lambda: OmnidirectionalCamera(xi=0.0),
        lambda: OmnidirectionalCamera(min_elevation=0.5, max_elevation=0.4),
        lambda: OmnidirectionalCamera(xi=0.5, min_elevation=-0.6),
        lambda: OmnidirectionalCamera(gamma=-3.0),
        lambda: MarkerPattern(scale=0.0),
        lambda: MarkerPattern(marker_radius=float("inf")),
    ],
)
def test_bad_parameters_raise(make):
    with pytest.raises(ValueError):
        make()


def test_bad_points_and_poses_raise():
    cam = PinholeCamera()
    with pytest.raises(ValueError, match="points_cam"):
        cam.project(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="pursuer_pose"):
        observe(cam, np.zeros((4, 3)), np.zeros(2))
    with pytest.raises(ValueError, match="pursuer_pose"):
        observe(cam, np.zeros((4, 3)), np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="pixels"):
        OmnidirectionalCamera().pixel_to_bearing(np.zeros(3))
    with pytest.raises(ValueError, match="evader pose"):
        MarkerPattern().world_points(0.0, float("nan"), 0.0)


# --- marker pattern ------------------------------------------------------------------------------------


def _tt_design_rank(top_xy: np.ndarray, rng: np.random.Generator) -> int:
    """Rank of the 1D trifocal design matrix (rows kron(u, v, w), Eq. 24) for three random 1D views."""
    rows = []
    views = [(rng.uniform(-3, 3), rng.uniform(-6, -2), rng.uniform(-0.5, 0.5)) for _ in range(3)]
    for x, y in top_xy:
        pts = []
        for cx, cy, a in views:  # view at (cx, cy) looking along +y rotated by a
            dx, dy = x - cx, y - cy
            t = math.atan2(dx * math.cos(a) - dy * math.sin(a), dx * math.sin(a) + dy * math.cos(a))
            pts.append(np.array([math.sin(t), math.cos(t)]))
        rows.append(np.kron(np.kron(pts[0], pts[1]), pts[2]))
    return int(np.linalg.matrix_rank(np.array(rows), tol=1e-9))


@pytest.mark.parametrize("pattern", [MarkerPattern.small(), MarkerPattern.large(), MarkerPattern()])
def test_pattern_geometry(pattern):
    B = pattern.body_points
    assert pattern.n_markers == len(B) >= 8
    xy = B[:, :2] - B[:, :2].mean(axis=0)
    sv = np.linalg.svd(xy, compute_uv=False)
    assert sv[1] > 0.3 * sv[0]  # not collinear in top view: real depth
    d = np.linalg.norm(B[:, None, :2] - B[None, :, :2], axis=-1) + np.eye(len(B))
    assert d.min() > 0.15 * pattern.scale  # distinct top views: distinct bearings
    span = np.ptp(B[:, :2], axis=0)
    assert max(span) == pytest.approx(pattern.scale)
    assert (B[:, 2].min() + B[:, 2].max()) / 2 == pytest.approx(pattern.center_height)
    assert len(np.unique(B[:, 2])) >= 4  # several heights keep end-on neighbours apart in the image
    assert len({tuple(c) for c in pattern.colors.tolist()}) == len(B)


def test_pattern_presets_and_colours_are_separable():
    assert MarkerPattern.small().scale == pytest.approx(0.3) and MarkerPattern.large().scale == pytest.approx(
        0.6
    )
    h = marker_hues()
    gaps = np.abs((h[:, None] - h[None, :] + 180) % 360 - 180) + 360 * np.eye(len(h))
    assert gaps.min() >= 40.0 - 1e-9
    assert np.all(pattern_colors_saturated(MarkerPattern().colors))


def pattern_colors_saturated(colors: np.ndarray) -> np.ndarray:
    return (colors.max(axis=1) == 255) & (colors.min(axis=1) <= 10)


def test_flat_panel_is_degenerate_but_pattern_is_not():
    rng = np.random.default_rng(3)
    pattern = MarkerPattern()
    assert _tt_design_rank(pattern.body_points[:, :2], rng) == 7  # 8 unknowns: a unique tensor
    flat = np.column_stack((np.linspace(-0.3, 0.3, 9), np.zeros(9)))
    assert _tt_design_rank(flat, rng) <= 4  # a cubic form in the line parameter: 4 equations at most


def test_world_points_rotate_and_translate_the_body_frame():
    pattern = MarkerPattern()
    B = pattern.body_points
    for psi in (0.0, 0.7, -2.0, np.pi / 2):
        W = pattern.world_points(1.5, -2.0, psi)
        fwd, right = np.array([np.cos(psi), np.sin(psi)]), np.array([np.sin(psi), -np.cos(psi)])
        np.testing.assert_allclose(W[:, :2], [1.5, -2.0] + B[:, :1] * right + B[:, 1:2] * fwd, atol=1e-12)
        np.testing.assert_allclose(W[:, 2], B[:, 2])
        dW = np.linalg.norm(W[:, None] - W[None], axis=-1)
        np.testing.assert_allclose(dW, np.linalg.norm(B[:, None] - B[None], axis=-1), atol=1e-12)
    # body +y is the heading: the apex marker (0, y > 0) lies ahead of the centre along psi
    W = pattern.world_points(0.0, 0.0, np.pi / 2)
    assert W[0, 0] == pytest.approx(0.0, abs=1e-12) and W[0, 1] > 0
