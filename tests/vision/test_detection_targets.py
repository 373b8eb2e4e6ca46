"""MarkerDetector.from_pattern tells every marker of every target apart by colour (several targets, Sec. 5)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from pursuit_env.cameras import MarkerPattern, OmnidirectionalCamera, PinholeCamera, observe, render_markers
from pursuit_env.cameras.render import ImageNoise, marker_radii_px
from pursuit_env.vision.detection import MarkerDetector, detect_markers

CAMERAS = [PinholeCamera.default(), OmnidirectionalCamera()]


def _views(cam, pat, n: int, seed: int):
    """Random views, camera 1.5-5 m from the evader's centre, any body heading, evader within +-1 rad of
    the heading; the self-occlusion mask applied."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        pose = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-np.pi, np.pi)])
        r, phi = rng.uniform(1.5, 5.0), rng.uniform(-1.0, 1.0)
        ev = pose[:2] + r * np.array([math.cos(pose[2] - phi), math.sin(pose[2] - phi)])
        psi = rng.uniform(-np.pi, np.pi)
        yield pose, ev, psi, pat.visible_markers(cam, pose, ev, psi)


def _isolated(cam, pat, pose, ev, psi, shown, pad: float = 3.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shown markers whose disc touches no other and lies inside the image; projections; disc radii (px)."""
    W = pat.world_points(*ev, psi)
    obs = observe(cam, W, pose)
    rad = marker_radii_px(cam, pat, cam.to_camera_frame(W, pose))
    px = obs.pixels
    d = np.linalg.norm(px[:, None] - px[None], axis=-1)
    d[:, ~shown] = np.inf
    np.fill_diagonal(d, np.inf)
    iso = shown & np.all(d > rad[:, None] + rad[None] + pad, axis=1)
    m = rad + 2.0
    iso &= (px[:, 0] > m) & (px[:, 0] < cam.width - 1 - m) & (px[:, 1] > m) & (px[:, 1] < cam.height - 1 - m)
    return iso, px, rad


@pytest.mark.parametrize("cam", CAMERAS, ids=["pinhole", "omni"])
@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_every_marker_of_every_target_is_identified(cam, k):
    pat = MarkerPattern.ring(k)
    det = MarkerDetector.from_pattern(pat)
    identified = np.zeros(pat.n_markers, bool)
    errs = []
    phantoms = 0
    for pose, ev, psi, vis in _views(cam, pat, 150, seed=k):
        img = render_markers(cam, pat, pose, ev, psi, visible=vis)
        shown = vis & observe(cam, pat.world_points(*ev, psi), pose).visible
        iso, px, rad = _isolated(cam, pat, pose, ev, psi, shown)
        found = detect_markers(img, det)
        hit = ~np.isnan(found[:, 0])
        for m in np.flatnonzero(hit & ~shown):  # a hidden marker reported: only a blend where two discs overlap
            near = np.flatnonzero(shown & (np.linalg.norm(px - found[m], axis=1) <= rad + 1.5))
            assert near.size >= 2 and np.linalg.norm(px[near[0]] - px[near[1]]) < rad[near[0]] + rad[near[1]], (
                f"marker {m} reported away from any overlap"
            )
            phantoms += 1
        assert hit[iso].all(), f"isolated markers {np.flatnonzero(iso & ~hit)} missed"
        e = np.linalg.norm(found[iso] - px[iso], axis=1)
        errs.append(e)
        identified |= iso & (np.linalg.norm(np.nan_to_num(found - px, nan=1e9), axis=1) < 0.15)
    e = np.concatenate(errs)
    assert identified.all(), f"markers never identified: {np.flatnonzero(~identified)}"
    # the single target's accuracy (tests/cameras/test_render.py) holds for every palette
    assert np.median(e) < 0.04 and np.percentile(e, 95) < 0.08 and e.max() < 0.15
    assert phantoms <= 1  # measured: 1 in 3,200 frames over k = 1..4 and both cameras (docs/occlusion.md)


@pytest.mark.parametrize("k", [2, 4])
def test_identification_survives_blur(k):
    cam = PinholeCamera.default()
    pat = MarkerPattern.ring(k)
    det = MarkerDetector.from_pattern(pat)
    rng = np.random.default_rng(9)
    errs = []
    for pose, ev, psi, vis in _views(cam, pat, 80, seed=10 + k):
        img = render_markers(cam, pat, pose, ev, psi, visible=vis, noise=ImageNoise(blur_sigma=0.8), rng=rng)
        shown = vis & observe(cam, pat.world_points(*ev, psi), pose).visible
        iso, px, _ = _isolated(cam, pat, pose, ev, psi, shown, pad=6.0)
        found = detect_markers(img, det)
        assert not np.isnan(found[iso, 0]).any()
        errs.append(np.linalg.norm(found[iso] - px[iso], axis=1))
    e = np.concatenate(errs)
    assert e.size > 300 and np.percentile(e, 95) < 0.1 and e.max() < 0.15


def test_from_pattern_keeps_the_default_detector():
    assert MarkerDetector.from_pattern(MarkerPattern()) == MarkerDetector()
    assert MarkerDetector.from_pattern(MarkerPattern.ring(3), hue_tolerance=5.0).hue_tolerance == 5.0
    with pytest.raises(ValueError, match="closer than 2\\*hue_tolerance"):
        MarkerDetector.from_pattern(MarkerPattern.ring(4), hue_tolerance=6.0)  # 10 deg apart
    with pytest.raises(ValueError, match="robust_seed"):
        MarkerDetector(robust_seed=1)


def test_robust_seed_ignores_a_bright_streak_of_another_hue():
    """A blend of two discs that share a full channel is as bright as a disc's core and, in a dense palette,
    can carry a third marker's hue. The default seed (mean of the brightest pixels) is pulled off the disc;
    the weighted-median seed of `from_pattern(ring(k))` is not."""
    pat = MarkerPattern.ring(2)
    robust = MarkerDetector.from_pattern(pat)
    plain = MarkerDetector.from_pattern(pat, robust_seed=False)
    colour = pat.color_tuples[5]
    img = np.zeros((480, 640, 3), np.uint8)
    cv2.circle(img, (round(300.3 * 256), round(200.7 * 256)), round(3.0 * 256), colour, -1, cv2.LINE_AA, 8)
    img[260, 400:404] = colour  # 4 full-value pixels of the same hue, 60 px away
    found = detect_markers(img, robust)[5]
    np.testing.assert_allclose(found, (300.3, 200.7), atol=0.06)
    off = detect_markers(img, plain)[5]
    assert np.isnan(off).all() or np.linalg.norm(off - (300.3, 200.7)) > 1.0
