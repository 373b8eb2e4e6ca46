"""render_markers(..., visible=mask): only the markers the body does not hide are drawn (Sec. 5)."""

from __future__ import annotations

import hashlib
import math

import cv2
import numpy as np
import pytest

from pursuit_env.cameras import MarkerPattern, OmnidirectionalCamera, PinholeCamera, observe
from pursuit_env.cameras.render import FrameBuffer, ImageNoise, marker_radii_px, render_markers
from pursuit_env.vision.detection import MarkerDetector

CAMERAS = [PinholeCamera.default(), OmnidirectionalCamera()]


def _scenes(seed: int = 21, n: int = 40):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        pose = np.array([rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-np.pi, np.pi)])
        r, phi = rng.uniform(1.0, 5.0), rng.uniform(-0.9, 0.9)
        ev = pose[:2] + r * np.array([np.cos(pose[2] - phi), np.sin(pose[2] - phi)])
        yield pose, ev, rng.uniform(-np.pi, np.pi)


def test_default_renders_are_main_s_pixels():
    """Without `visible`, every frame is main's, bit for bit (digest of main's renders, noise included)."""
    m = hashlib.sha256()
    for cam in (PinholeCamera(), PinholeCamera.narrow(), OmnidirectionalCamera()):
        buf = FrameBuffer(cam)
        for pat in (MarkerPattern(), MarkerPattern.small()):
            for i, (pose, ev, psi) in enumerate(_scenes()):
                m.update(render_markers(cam, pat, pose, ev, psi).tobytes())
                rng = np.random.default_rng(i)
                m.update(render_markers(cam, pat, pose, ev, psi, noise=ImageNoise(0.5, 0.8, 0.1), rng=rng).tobytes())
                m.update(buf.render(pat, pose, ev, psi).tobytes())
    assert m.hexdigest()[:16] == "eb2540c66211fb3f"


@pytest.mark.parametrize("cam", CAMERAS, ids=["pinhole", "omni"])
def test_all_true_mask_draws_what_no_mask_draws(cam):
    for k in (1, 3):
        pat = MarkerPattern.ring(k)
        buf = FrameBuffer(cam)
        for i, (pose, ev, psi) in enumerate(_scenes(n=15)):
            ones = np.ones(pat.n_markers, bool)
            noise = ImageNoise(0.3, 0.6, 0.2)
            a = render_markers(cam, pat, pose, ev, psi, noise=noise, rng=np.random.default_rng(i))
            b = render_markers(cam, pat, pose, ev, psi, noise=noise, rng=np.random.default_rng(i), visible=ones)
            np.testing.assert_array_equal(a, b)
            np.testing.assert_array_equal(
                buf.render(pat, pose, ev, psi, visible=ones), render_markers(cam, pat, pose, ev, psi)
            )


def _isolated_frames(cam, pat, n: int, seed: int):
    """Poses (camera 1.5-4 m away, facing the evader, any body heading) whose drawn discs touch no other."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        a, d = rng.uniform(-np.pi, np.pi), rng.uniform(1.5, 4.0)
        ev = np.array([0.3, -0.2])
        c = ev + d * np.array([math.cos(a), math.sin(a)])
        pose = np.array([*c, a + math.pi])  # mount_offset 0: the camera centre is the pursuer's
        psi = rng.uniform(-np.pi, np.pi)
        vis = pat.visible_markers(cam, pose, ev, psi)
        obs = observe(cam, pat.world_points(*ev, psi), pose)
        shown = vis & obs.visible
        rad = marker_radii_px(cam, pat, cam.to_camera_frame(pat.world_points(*ev, psi), pose))
        dd = np.linalg.norm(obs.pixels[:, None] - obs.pixels[None], axis=-1)
        dd[:, ~shown] = np.inf
        np.fill_diagonal(dd, np.inf)
        if np.all(dd[shown] > rad[shown, None] + rad[None] + 3.0) and (~vis & obs.visible).any():
            out.append((pose, ev, psi, vis, shown))
    return out


@pytest.mark.parametrize("cam", CAMERAS, ids=["pinhole", "omni"])
@pytest.mark.parametrize("k", [1, 2, 4])
def test_hidden_markers_leave_no_pixels(cam, k):
    pat = MarkerPattern.ring(k)
    det = MarkerDetector.from_pattern(pat)
    for pose, ev, psi, vis, shown in _isolated_frames(cam, pat, 12, seed=k):
        img = render_markers(cam, pat, pose, ev, psi, visible=vis)
        full = render_markers(cam, pat, pose, ev, psi)
        obs = observe(cam, pat.world_points(*ev, psi), pose)
        rad = marker_radii_px(cam, pat, cam.to_camera_frame(pat.world_points(*ev, psi), pose))
        lit = img.max(axis=2) > 0
        # every lit pixel belongs to a shown marker's disc (rims included) ...
        uv = np.argwhere(lit)[:, ::-1]
        own = np.linalg.norm(uv[:, None] - obs.pixels[shown][None], axis=-1) <= rad[shown] + 2.5
        assert own.any(axis=1).all()
        # ... and has that marker's colour: the classes of the pixels bright enough for their hue to be exact
        # (V >= 64: 8-bit rounding moves it < 1 deg; dimmer rim pixels may stray into a neighbouring class of
        # a dense palette, too few to be detected, test_detection_targets.py)
        hsv = cv2.cvtColor(img[lit][:, None], cv2.COLOR_BGR2HSV_FULL)[:, 0]
        label = det.class_lut[hsv[:, 0], hsv[:, 1]]
        label = label[(label >= 0) & (hsv[:, 2] >= 64)]
        assert set(label.tolist()) == set(np.flatnonzero(shown).tolist())  # every shown one, no hidden one
        # the masked frame differs from the full frame only inside hidden markers' discs (rims included)
        diff = np.argwhere(np.any(img != full, axis=2))[:, ::-1]  # (u, v)
        assert diff.size
        hidden = np.flatnonzero(~vis & obs.visible)
        near = (
            np.linalg.norm(diff[:, None] - obs.pixels[hidden][None], axis=-1) <= rad[hidden] + 2.5
        )  # cv2 anti-aliasing reaches ~2 px past small discs
        assert near.any(axis=1).all()


def test_frame_buffer_with_masks_matches_fresh_renders():
    cam = PinholeCamera.default()
    pat = MarkerPattern.ring(2)
    buf = FrameBuffer(cam)
    for pose, ev, psi in _scenes(seed=4, n=30):
        vis = pat.visible_markers(cam, pose, ev, psi)
        np.testing.assert_array_equal(
            buf.render(pat, pose, ev, psi, visible=vis), render_markers(cam, pat, pose, ev, psi, visible=vis)
        )


@pytest.mark.parametrize(
    "mask",
    [np.ones(8, bool), np.ones(9, int), np.ones((9, 1), bool), np.ones(18, bool)],
    ids=["short", "int", "2d", "long"],
)
def test_bad_masks_raise(mask):
    cam = PinholeCamera.default()
    with pytest.raises(ValueError, match=r"visible must be a boolean mask of shape \(9,\)"):
        render_markers(cam, MarkerPattern(), np.zeros(3), np.array([3.0, 0.0]), 0.0, visible=mask)
    with pytest.raises(ValueError, match="visible"):
        FrameBuffer(cam).render(MarkerPattern(), np.zeros(3), np.array([3.0, 0.0]), 0.0, visible=mask)
