"""MarkerPattern presets: the paper's single target unchanged, and k copies around the body (Sec. 5)."""

from __future__ import annotations

import hashlib
import math

import cv2
import numpy as np
import pytest

from pursuit_env.cameras import MAX_TARGETS, RECOMMENDED_TARGETS, MarkerPattern
from pursuit_env.cameras.markers import TARGET_GAP, marker_hues
from pursuit_env.vision.detection import MarkerDetector

RINGS = [2, 3, 4]


def test_the_single_target_is_unchanged():
    p = MarkerPattern()
    # digests of main's MarkerPattern() (before several targets existed)
    assert hashlib.sha256(p.body_points.tobytes()).hexdigest()[:16] == "dc13b81f449dd20d"
    assert hashlib.sha256(p.colors.tobytes()).hexdigest()[:16] == "87518168e6f83ec5"
    assert p.colors.tolist() == [
        [0, 0, 255], [174, 255, 0], [162, 0, 255], [0, 255, 0], [255, 0, 174],
        [0, 255, 168], [255, 0, 6], [0, 168, 255], [255, 168, 0],
    ]  # fmt: skip
    assert p.targets == 1 and p.n_markers == 9 and p.mount_radius == 0.0
    assert len(p.body_solids_local) == 1
    q = MarkerPattern.ring(1)
    assert q == p and q.body_points.tobytes() == p.body_points.tobytes() and q.color_tuples == p.color_tuples
    np.testing.assert_array_equal(p.target_of, np.zeros(9))
    np.testing.assert_array_equal(p.hues, marker_hues())


def test_single_target_prism_carries_the_markers():
    p = MarkerPattern()
    tri = p.body_solids_local[0]
    R = p.scale / math.sqrt(3.0)
    np.testing.assert_allclose(tri.vertices, [[0, R], [-p.scale / 2, -R / 2], [p.scale / 2, -R / 2]], atol=1e-15)
    z = p.body_points[:, 2]
    assert tri.z_min == pytest.approx(z.min() - p.marker_radius) and tri.z_max == pytest.approx(
        z.max() + p.marker_radius
    )
    assert p.body_radius == pytest.approx(R)


@pytest.mark.parametrize("k", RINGS)
def test_ring_copies_are_symmetric_and_face_outward(k):
    p = MarkerPattern.ring(k)
    s, R = p.scale, p.scale / math.sqrt(3.0)
    assert p.n_markers == 9 * k and p.body_points.shape == (9 * k, 3)
    np.testing.assert_array_equal(p.target_of, np.repeat(np.arange(k), 9))
    B = p.body_points
    single = MarkerPattern().body_points
    h = TARGET_GAP * s / (2.0 * math.sin(math.pi / k))
    assert p.hub_inradius == pytest.approx(h) and p.mount_radius == pytest.approx(h + R)
    for j in range(k):
        a = 2.0 * math.pi * j / k  # counter-clockwise from forward (+y)
        out = np.array([-math.sin(a), math.cos(a)])
        copy = B[9 * j : 9 * j + 9]
        np.testing.assert_allclose(copy[:, 2], single[:, 2])  # same heights
        # the single target turned by a + pi (a rotation: distances between markers kept) ...
        np.testing.assert_allclose(
            np.linalg.norm(copy[:, None, :2] - copy[None, :, :2], axis=-1),
            np.linalg.norm(single[:, None, :2] - single[None, :, :2], axis=-1),
            atol=1e-12,
        )
        # ... apex (marker 0) towards the centre at the hub's inradius, back face (3..6) outward
        np.testing.assert_allclose(copy[0, :2], h * out, atol=1e-12)
        back_mid = 0.5 * (copy[3, :2] + copy[6, :2])
        np.testing.assert_allclose(back_mid, (h + 1.5 * R) * out, atol=1e-12)
        # copy j is copy 0 turned by a about the body's vertical axis
        c, sn = math.cos(a), math.sin(a)
        turned = B[:9, :2] @ np.array([[c, sn], [-sn, c]])
        np.testing.assert_allclose(copy[:, :2], turned, atol=1e-12)
        # neighbours' apexes are a third of a side apart (TARGET_GAP)
        nxt = B[9 * ((j + 1) % k)]
        assert np.linalg.norm(nxt[:2] - copy[0, :2]) == pytest.approx(s / 3.0)
    # the hub: a regular 2k-gon whose faces touch every apex at their middle
    hub = p.body_solids_local[-1]
    assert len(p.body_solids_local) == k + 1 and len(hub.polygon) == 2 * k
    np.testing.assert_allclose(hub.offsets[: 2 * k], h)
    for j in range(k):
        assert np.min(np.abs(hub.normals[: 2 * k, :2] @ B[9 * j, :2] - h)) < 1e-12
    assert p.body_radius == pytest.approx(math.hypot(h + 1.5 * R, s / 2.0))
    assert p.surface.n_points == 9 * k  # every marker on the surface of a solid, inside none (checked)


@pytest.mark.parametrize("k", RINGS)
def test_ring_body_radius_sets_the_scale(k):
    p = MarkerPattern.ring(k, body_radius=0.52)
    assert p.body_radius == pytest.approx(0.52, rel=1e-12)
    assert p.scale == pytest.approx(0.9 * 0.52 / MarkerPattern.ring(k).body_radius, rel=1e-12)
    with pytest.raises(ValueError, match="scale or body_radius"):
        MarkerPattern.ring(k, body_radius=0.5, scale=0.3)
    for bad in (0.0, -1.0, math.inf, True):
        with pytest.raises(ValueError, match="body_radius"):
            MarkerPattern.ring(k, body_radius=bad)


def test_recommended_ring():
    p = MarkerPattern.recommended_ring()
    assert p.targets == RECOMMENDED_TARGETS and p.body_radius == pytest.approx(MarkerPattern().body_radius)


@pytest.mark.parametrize("k", [1, *RINGS])
def test_each_marker_of_each_target_has_its_own_hue(k):
    p = MarkerPattern.ring(k)
    np.testing.assert_allclose(p.hues[:9], marker_hues())  # copy 0 keeps the single target's colours
    offsets = p.hues.reshape(k, 9) - p.hues[:9]  # copy j: the same 9 hues turned by 40 j / k deg
    np.testing.assert_allclose(offsets, np.repeat((40.0 / k) * np.arange(k)[:, None], 9, axis=1))
    assert p.hue_spacing == pytest.approx(40.0 / k)
    nominal = np.sort(p.hues)
    np.testing.assert_allclose(np.diff(nominal), 40.0 / k)
    det = MarkerDetector.from_pattern(p)
    assert det.n_markers == 9 * k
    assert det.hue_tolerance == pytest.approx(min(12.0, 0.3 * 40.0 / k))
    assert det.robust_seed == (k > 1)
    d = np.abs((det.hues[:, None] - det.hues[None, :] + 180.0) % 360.0 - 180.0)  # the colours' real hues
    np.fill_diagonal(d, 360.0)
    assert d.min() >= 2.0 * det.hue_tolerance
    # every colour's hue maps back to its own marker
    bgr = np.asarray(p.colors, np.uint8)
    h = cv2.cvtColor(bgr[:, None], cv2.COLOR_BGR2HSV_FULL)[:, 0, 0]
    np.testing.assert_array_equal(det.hue_lut[h], np.arange(9 * k))


@pytest.mark.parametrize("bad", [0, MAX_TARGETS + 1, 1.5, True, "2"])
def test_bad_target_counts_raise(bad):
    with pytest.raises(ValueError, match="MarkerPattern.targets"):
        MarkerPattern(targets=bad)


def test_body_solids_in_the_world_carry_the_world_markers():
    rng = np.random.default_rng(3)
    for k in (1, 4):
        p = MarkerPattern.ring(k)
        for _ in range(10):
            xe, ye, psi = rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-4, 4)
            W = p.world_points(xe, ye, psi)
            solids = p.body_solids(xe, ye, psi)
            for i, solid in enumerate(p.body_solids_local):
                np.testing.assert_allclose(
                    solids[i].contains(W, 1e-9), solid.contains(p.body_points, 1e-9)
                )  # same markers on / in each solid
            on_some = np.zeros(len(W), bool)
            for s in solids:
                dist = W @ s.normals.T - s.offsets
                on_some |= np.all(dist <= 1e-9, axis=1) & np.any(np.abs(dist) <= 1e-9, axis=1)
            assert on_some.all()
    with pytest.raises(ValueError, match="evader pose"):
        MarkerPattern().body_solids(0.0, math.nan, 0.0)
    with pytest.raises(ValueError, match="evader_position"):
        MarkerPattern().visible_markers(None, np.zeros(3), (1.0,), 0.0)
