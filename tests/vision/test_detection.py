"""Marker detection by colour, window tracking (Algorithm 1, step 9) and bearings from centroids."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from pursuit_env.cameras.markers import MarkerPattern
from pursuit_env.cameras.models import OmnidirectionalCamera, PinholeCamera, observe
from pursuit_env.cameras.render import ImageNoise, render_markers
from pursuit_env.vision.detection import MarkerDetector, MarkerTracker, detect_markers, pixels_to_bearings

PATTERN = MarkerPattern()


def _draw(centres: dict[int, tuple[float, float]], radius: float = 3.0) -> np.ndarray:
    img = np.zeros((480, 640, 3), np.uint8)
    for k, (u, v) in centres.items():
        cv2.circle(
            img,
            (round(u * 256), round(v * 256)),
            round(radius * 256),
            PATTERN.color_tuples[k],
            -1,
            cv2.LINE_AA,
            8,
        )
    return img


def _sequence(cam, n: int, dt: float = 0.02):
    """Frames of a pursuer turning and driving while the evader walks and spins."""
    t = np.arange(n) * dt
    pose = np.column_stack((0.2 * t, 0.1 * t, np.pi / 2 + 0.5 * np.sin(1.3 * t)))
    evader = np.column_stack((0.4 + 0.3 * np.sin(t), 2.5 + 0.5 * t))
    psi = 1.1 * t
    return pose, evader, psi


def test_blank_image_gives_nan():
    out = detect_markers(np.zeros((480, 640, 3), np.uint8))
    assert out.shape == (PATTERN.n_markers, 2) and np.isnan(out).all()


def test_markers_are_identified_by_colour():
    rng = np.random.default_rng(0)
    centres = {k: (rng.uniform(40, 600), rng.uniform(40, 440)) for k in (8, 2, 5, 0)}
    found = detect_markers(_draw(centres))
    for k in range(PATTERN.n_markers):
        if k in centres:
            np.testing.assert_allclose(found[k], centres[k], atol=0.06)
        else:
            assert np.isnan(found[k]).all()


def test_roi_limits_the_search():
    img = _draw({1: (100.3, 100.7), 4: (400.2, 300.9)})
    found = detect_markers(img, roi=(50, 50, 200, 200))
    np.testing.assert_allclose(found[1], (100.3, 100.7), atol=0.06)
    assert np.isnan(found[4]).all()
    np.testing.assert_array_equal(detect_markers(img, roi=(-10, -10, 9999, 9999)), detect_markers(img))


def test_stray_blend_pixels_do_not_pull_a_centroid():
    # a thin streak of marker 3's hue away from marker 3's disc (as where two other discs blend)
    img = _draw({3: (300.0, 200.0)})
    img[209:211, 285:316] = (np.array(PATTERN.colors[3]) * 0.25).astype(np.uint8)
    np.testing.assert_allclose(detect_markers(img)[3], (300.0, 200.0), atol=0.06)


def test_tracker_matches_full_search_on_a_sequence():
    cam = PinholeCamera()
    pose, evader, psi = _sequence(cam, 150)
    tracker = MarkerTracker()
    for i in range(150):
        img = render_markers(cam, PATTERN, pose[i], evader[i], psi[i])
        np.testing.assert_array_equal(tracker.update(img), detect_markers(img))
    assert tracker.n_frames == 150
    assert tracker.n_full_searches < 20  # the first frame and when a marker disappears behind another


def test_tracker_recovers_from_drops_and_jumps():
    tracker = MarkerTracker(search_radius=10.0)
    a = {k: (200.0 + 12 * k, 240.0 + 5 * (k % 3)) for k in range(9)}
    tracker.update(_draw(a))
    assert tracker.n_full_searches == 1
    b = dict(a)
    del b[4]
    out = tracker.update(_draw(b))  # marker 4 dropped: lost, full search, NaN
    assert np.isnan(out[4]).all() and not np.isnan(np.delete(out, 4, axis=0)).any()
    assert tracker.n_full_searches == 2
    out = tracker.update(_draw(a))  # back inside the window
    np.testing.assert_allclose(out[4], a[4], atol=0.06)
    assert tracker.n_full_searches == 2
    far = {k: (u + 250.0, v + 150.0) for k, (u, v) in a.items()}  # a jump far outside the window
    out = tracker.update(_draw(far))
    np.testing.assert_allclose(out, np.array([far[k] for k in range(9)]), atol=0.06)
    assert tracker.n_full_searches == 3
    np.testing.assert_allclose(tracker.positions, out)
    tracker.reset()
    assert tracker.n_full_searches == 0 and np.isnan(tracker.positions).all()


def test_tracker_with_noise_stays_close_to_truth():
    cam = PinholeCamera.narrow()
    pose, evader, psi = _sequence(cam, 100)
    rng = np.random.default_rng(4)
    noise = ImageNoise(pixel_std=0.3, blur_sigma=0.8, drop_probability=0.05)
    tracker = MarkerTracker()
    errs = []
    for i in range(100):
        img = render_markers(cam, PATTERN, pose[i], evader[i], psi[i], noise=noise, rng=rng)
        truth = observe(cam, PATTERN.world_points(*evader[i], psi[i]), pose[i]).pixels
        errs.append(np.linalg.norm(tracker.update(img) - truth, axis=1))
    errs = np.array(errs)
    found = ~np.isnan(errs)
    assert 0.85 < found.mean() < 0.97  # ~5 % dropped, a few hidden
    assert np.median(errs[found]) < 0.5


@pytest.mark.parametrize("cam", [PinholeCamera(), OmnidirectionalCamera()], ids=["pinhole", "omni"])
def test_pixels_to_bearings(cam):
    px = np.array([[cam.u0 + 30.0, cam.v0 - 80.0], [np.nan, np.nan], [cam.u0 - 5.0, cam.v0 - 100.0]])
    t = pixels_to_bearings(cam, px)
    assert np.isnan(t[1]) and t[0] > 0 > t[2]
    if isinstance(cam, PinholeCamera):
        assert t[0] == pytest.approx(np.arctan(30.0 / cam.fx))  # Eq. 23
    else:
        assert t[0] == pytest.approx(np.arctan2(30.0, 80.0))


@pytest.mark.parametrize(
    "call",
    [
        lambda: detect_markers(np.zeros((480, 640), np.uint8)),
        lambda: detect_markers(np.zeros((480, 640, 3), np.float32)),
        lambda: detect_markers(np.zeros((480, 640, 3), np.uint8), roi=(700, 0, 800, 10)),
        lambda: MarkerDetector(colors=((0, 0, 255), (0, 10, 255))),  # hues too close
        lambda: MarkerDetector(colors=((0, 0, 300),)),
        lambda: MarkerDetector(min_value=0),
        lambda: MarkerTracker(search_radius=-1.0),
        lambda: MarkerTracker(redetect_interval=0),
        lambda: MarkerTracker().update(np.zeros((480, 640, 4), np.uint8)),
    ],
)
def test_bad_arguments_raise(call):
    with pytest.raises(ValueError):
        call()


def test_detector_from_pattern_matches_default():
    det = MarkerDetector.from_pattern(MarkerPattern.small())
    assert det.n_markers == PATTERN.n_markers
    assert det.hue_lut[det.hue_lut >= 0].size < 256  # gaps between the colours reject odd hues
    img = _draw({6: (320.0, 240.0)})
    np.testing.assert_array_equal(detect_markers(img, det), detect_markers(img))


def test_gated_search_equals_the_grey_search_on_a_textured_frame(monkeypatch: pytest.MonkeyPatch) -> None:
    """On a realistic frame (texture, distractors, shading) the saturation / value gate on the whole region gives
    the same centroids and weights, bit for bit, as the non-zero-grey path it replaces (a max channel >= 5 implies
    a non-zero grey); the frame's full search and a window both."""
    from pursuit_env.cameras.scene import SceneConfig, SceneRenderer
    from pursuit_env.vision import detection

    cam = PinholeCamera.default()
    renderer = SceneRenderer(cam, MarkerPattern(), SceneConfig.realistic(), np.random.default_rng(4))
    image = renderer.render(np.array([0.0, 0.0, np.pi / 2]), np.array([0.3, 2.2]), 1.2)
    det = MarkerDetector()
    regions = [(0, 0, cam.width, cam.height), (200, 120, 460, 360)]
    gated = [detection._detect_region(image, det, *r) for r in regions]
    monkeypatch.setattr(detection, "_GRAY_IMPLIED_VALUE", 256)  # every detector takes the grey path
    grey = [detection._detect_region(image, det, *r) for r in regions]
    assert np.count_nonzero(np.isfinite(gated[0][0][:, 0])) >= 5  # the frame shows the pattern
    assert np.count_nonzero(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)) > 0.9 * cam.width * cam.height  # textured
    for (pa, wa), (pb, wb) in zip(gated, grey, strict=True):
        assert pa.tobytes() == pb.tobytes() and wa.tobytes() == wb.tobytes()
