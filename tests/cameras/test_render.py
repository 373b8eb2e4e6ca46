"""Rendering: the detected marker centroids are the projections, bearings read back, seeded noise."""

from __future__ import annotations

import numpy as np
import pytest

from pursuit_env.cameras.markers import MarkerPattern
from pursuit_env.cameras.models import OmnidirectionalCamera, PinholeCamera, observe
from pursuit_env.cameras.render import MIN_RADIUS_PX, ImageNoise, marker_radii_px, render_markers
from pursuit_env.vision.detection import detect_markers, pixels_to_bearings

CAMERAS = [PinholeCamera(), PinholeCamera.narrow(), OmnidirectionalCamera(), OmnidirectionalCamera(xi=0.8)]


def _scene(cam, rng: np.random.Generator, r_max: float = 5.0):
    """A random pursuer pose and an evader (position, heading) roughly in view, 1.2 to r_max m away."""
    pose = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-np.pi, np.pi)])
    r = rng.uniform(1.2, r_max)
    half = getattr(cam, "half_fov", np.pi)
    phi = rng.uniform(-half, half)
    heading = pose[2] - phi  # phi is positive to the right
    evader = pose[:2] + r * np.array([np.cos(heading), np.sin(heading)])
    return pose, evader, rng.uniform(-np.pi, np.pi)


def _isolated(cam, pattern, pose, evader, psi, obs) -> np.ndarray:
    """Visible markers whose disc (with its anti-aliased rim) touches no other and lies inside the image."""
    rad = marker_radii_px(cam, pattern, cam.to_camera_frame(pattern.world_points(*evader, psi), pose))
    px = obs.pixels
    d = np.linalg.norm(px[:, None] - px[None], axis=-1)
    d[:, ~obs.visible] = np.inf
    np.fill_diagonal(d, np.inf)
    clear = np.all(d > rad[:, None] + rad[None, :] + 3.0, axis=1)
    margin = rad + 2.0
    inside = (px[:, 0] > margin) & (px[:, 0] < cam.width - 1 - margin)
    inside &= (px[:, 1] > margin) & (px[:, 1] < cam.height - 1 - margin)
    return obs.visible & clear & inside


@pytest.mark.parametrize("cam", CAMERAS, ids=lambda c: type(c).__name__)
@pytest.mark.parametrize("pattern", [MarkerPattern.large(), MarkerPattern.small()], ids=["large", "small"])
def test_detected_centroid_is_the_projection(cam, pattern):
    rng = np.random.default_rng(10)
    errs = []
    for _ in range(120):
        pose, evader, psi = _scene(cam, rng, r_max=4.0)
        img = render_markers(cam, pattern, pose, evader, psi)
        obs = observe(cam, pattern.world_points(*evader, psi), pose)
        found = detect_markers(img)
        iso = _isolated(cam, pattern, pose, evader, psi, obs)
        errs.append(np.linalg.norm(found[iso] - obs.pixels[iso], axis=1))
        assert np.isnan(found[~obs.visible]).all()  # nothing invented for unseen markers
    err = np.concatenate(errs)
    assert err.size > 50
    # cv2's anti-aliased polygonal discs: ~0.02 px typical, ~0.1 px at worst (2 px discs)
    assert np.median(err) < 0.04 and np.percentile(err, 95) < 0.08 and err.max() < 0.15


@pytest.mark.parametrize("cam", CAMERAS, ids=lambda c: type(c).__name__)
def test_bearings_from_image_match_true_bearings(cam):
    rng = np.random.default_rng(11)
    pattern = MarkerPattern()
    worst_iso, worst_all = 0.0, 0.0
    for _ in range(150):
        pose, evader, psi = _scene(cam, rng)
        img = render_markers(cam, pattern, pose, evader, psi)
        obs = observe(cam, pattern.world_points(*evader, psi), pose)
        t = pixels_to_bearings(cam, detect_markers(img))
        dt = np.abs((t - obs.bearings + np.pi) % (2 * np.pi) - np.pi)
        # express the bearing error in pixels: du/dt = fx/cos^2 t (pinhole), the image radius (omni)
        if isinstance(cam, PinholeCamera):
            px_per_rad = cam.fx / np.cos(obs.bearings) ** 2
        else:
            px_per_rad = np.hypot(obs.pixels[:, 0] - cam.u0, obs.pixels[:, 1] - cam.v0)
        err_px = dt * px_per_rad
        iso = _isolated(cam, pattern, pose, evader, psi, obs)
        seen = obs.visible & ~np.isnan(t)
        worst_iso = max(worst_iso, float(np.max(err_px[iso], initial=0.0)))
        worst_all = max(worst_all, float(np.max(err_px[seen], initial=0.0)))
    assert worst_iso < 0.15  # sub-pixel rendering: about a tenth of a pixel
    assert worst_all < 4.0  # overlapping discs: within a disc's size


def test_marker_keeps_minimum_size_far_away():
    cam = PinholeCamera.narrow()
    pattern = MarkerPattern()
    pose = np.array([0.0, 0.0, np.pi / 2])
    far = (0.0, 12.0)
    rad = marker_radii_px(cam, pattern, cam.to_camera_frame(pattern.world_points(*far, 0.0), pose))
    np.testing.assert_allclose(rad, MIN_RADIUS_PX)  # physical size would give < 1 px
    img = render_markers(cam, pattern, pose, far, 0.0)
    assert not np.isnan(detect_markers(img)).any()
    lit = np.count_nonzero(img.max(axis=2) >= 128)
    assert lit >= pattern.n_markers * 0.5 * np.pi * MIN_RADIUS_PX**2
    near = render_markers(cam, pattern, pose, (0.0, 1.2), 0.0)
    assert np.count_nonzero(near.max(axis=2) >= 128) > 2 * lit  # discs grow when close


def test_nothing_drawn_when_out_of_view_and_fresh_array_per_call():
    cam = PinholeCamera.narrow()
    pose = np.array([0.0, 0.0, np.pi / 2])
    pattern = MarkerPattern()
    behind = render_markers(cam, pattern, pose, (0.0, -3.0), 0.0)
    assert behind.shape == (480, 640, 3) and behind.dtype == np.uint8 and not behind.any()
    a = render_markers(cam, pattern, pose, (0.2, 3.0), 0.4)
    b = render_markers(cam, pattern, pose, (0.2, 3.0), 0.4)
    assert a.any() and np.array_equal(a, b) and a is not b
    buf = np.full((480, 640, 3), 77, np.uint8)
    c = render_markers(cam, pattern, pose, (0.2, 3.0), 0.4, out=buf)
    assert c is buf and np.array_equal(c, a)


def test_omni_renders_evader_behind_the_pursuer():
    cam = OmnidirectionalCamera()
    pose = np.array([0.0, 0.0, np.pi / 2])
    img = render_markers(cam, MarkerPattern(), pose, (0.0, -2.5), 0.0)
    rows = np.nonzero(img.max(axis=2))[0]
    assert rows.size and rows.min() > cam.v0  # behind is at the bottom of the image


def test_noise_is_deterministic_for_a_seed():
    cam = PinholeCamera()
    pattern = MarkerPattern()
    pose = np.array([0.3, -0.2, 1.4])
    noise = ImageNoise(pixel_std=0.7, blur_sigma=1.2, drop_probability=0.3)
    imgs = [
        render_markers(cam, pattern, pose, (0.5, 2.5), 0.3, noise=noise, rng=np.random.default_rng(s))
        for s in (5, 5, 6)
    ]
    assert np.array_equal(imgs[0], imgs[1])
    assert not np.array_equal(imgs[0], imgs[2])
    # the rng advances by the same draws whether or not markers are visible
    r1, r2 = np.random.default_rng(9), np.random.default_rng(9)
    render_markers(cam, pattern, pose, (0.5, 2.5), 0.3, noise=noise, rng=r1)
    render_markers(cam, pattern, pose, (0.5, -9.0), 0.3, noise=noise, rng=r2)
    assert r1.random() == r2.random()


def test_drop_probability_extremes_and_rate():
    cam = PinholeCamera.narrow()
    pattern = MarkerPattern()
    pose = np.array([0.0, 0.0, np.pi / 2])
    rng = np.random.default_rng(1)
    gone = render_markers(
        cam, pattern, pose, (0.0, 3.0), 0.0, noise=ImageNoise(drop_probability=1.0), rng=rng
    )
    assert not gone.any()
    clean = render_markers(cam, pattern, pose, (0.0, 3.0), 0.0)
    same = render_markers(cam, pattern, pose, (0.0, 3.0), 0.0, noise=ImageNoise(), rng=rng)
    assert np.array_equal(clean, same)
    noise = ImageNoise(drop_probability=0.25)
    missing = [
        np.isnan(
            detect_markers(render_markers(cam, pattern, pose, (0.0, 3.0), 0.0, noise=noise, rng=rng))[:, 0]
        )
        for _ in range(200)
    ]
    assert np.mean(missing) == pytest.approx(0.25, abs=0.04)


def test_pixel_noise_has_the_requested_std_and_blur_keeps_centroids():
    cam = PinholeCamera.narrow()
    pattern = MarkerPattern()
    pose = np.array([0.0, 0.0, np.pi / 2])
    evader, psi = (0.2, 2.0), 0.5  # close: markers well apart
    truth = observe(cam, pattern.world_points(*evader, psi), pose).pixels
    rng = np.random.default_rng(2)
    noise = ImageNoise(pixel_std=0.5)
    errs = np.array(
        [
            detect_markers(render_markers(cam, pattern, pose, evader, psi, noise=noise, rng=rng)) - truth
            for _ in range(100)
        ]
    )
    assert np.nanstd(errs) == pytest.approx(0.5, rel=0.1)
    assert abs(np.nanmean(errs)) < 0.05
    blurred = render_markers(cam, pattern, pose, evader, psi, noise=ImageNoise(blur_sigma=1.5), rng=rng)
    sharp = render_markers(cam, pattern, pose, evader, psi)
    assert not np.array_equal(blurred, sharp)
    assert blurred.max() < sharp.max() or np.count_nonzero(blurred) > np.count_nonzero(sharp)
    np.testing.assert_allclose(detect_markers(blurred), truth, atol=0.15)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"noise": ImageNoise(pixel_std=1.0)},  # noise needs an rng
        {"out": np.zeros((480, 640), np.uint8)},
        {"out": np.zeros((480, 640, 3), np.float32)},
        {"out": np.zeros((480, 640, 3), np.uint8)[:, ::-1]},
    ],
)
def test_render_bad_arguments_raise(kwargs):
    with pytest.raises(ValueError):
        render_markers(PinholeCamera(), MarkerPattern(), np.array([0.0, 0.0, 0.0]), (3.0, 0.0), 0.0, **kwargs)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"pixel_std": -1.0},
        {"blur_sigma": float("nan")},
        {"drop_probability": 1.5},
        {"drop_probability": -0.1},
    ],
)
def test_bad_noise_raises(kwargs):
    with pytest.raises(ValueError):
        ImageNoise(**kwargs)


def test_bad_evader_raises():
    with pytest.raises(ValueError, match="evader_position"):
        render_markers(PinholeCamera(), MarkerPattern(), np.zeros(3), (1.0, 2.0, 3.0), 0.0)
    with pytest.raises(ValueError, match="pursuer_pose"):
        render_markers(PinholeCamera(), MarkerPattern(), np.zeros(4), (1.0, 2.0), 0.0)


@pytest.mark.parametrize("cam", CAMERAS, ids=lambda c: type(c).__name__)
def test_renderers_one_rigid_map_is_the_two_step_transform(cam):
    """render_markers composes the evader's motion and the camera's as one map: the same camera-frame points."""
    rng = np.random.default_rng(3)
    pattern = MarkerPattern()
    for _ in range(20):
        pose, evader, psi = _scene(cam, rng)
        Me, te = pattern.world_transform(*evader, psi)
        Mc, tc = cam.camera_frame_transform(pose)
        np.testing.assert_allclose(pattern.body_points @ Me + te, pattern.world_points(*evader, psi), atol=1e-12)
        two_step = cam.to_camera_frame(pattern.world_points(*evader, psi), pose)
        np.testing.assert_allclose(pattern.body_points @ (Me @ Mc) + (te @ Mc + tc), two_step, atol=1e-12)


@pytest.mark.parametrize("cam", CAMERAS, ids=lambda c: type(c).__name__)
@pytest.mark.parametrize("noise", [None, ImageNoise(0.5), ImageNoise(2.0, blur_sigma=1.5, drop_probability=0.2)])
def test_frame_buffer_gives_the_fresh_images_pixel_for_pixel(cam, noise):
    from pursuit_env.cameras.render import FrameBuffer

    rng = np.random.default_rng(12)
    pattern = MarkerPattern()
    fb = FrameBuffer(cam)
    for k in range(40):
        pose, evader, psi = _scene(cam, rng, r_max=6.0)
        if k % 7 == 3:  # now and then nothing in view
            pose[2] += np.pi
        seed = int(rng.integers(1 << 30))
        ref = render_markers(cam, pattern, pose, evader, psi, noise=noise, rng=np.random.default_rng(seed))
        img = fb.render(pattern, pose, evader, psi, noise=noise, rng=np.random.default_rng(seed))
        assert img is fb.image
        np.testing.assert_array_equal(img, ref)
