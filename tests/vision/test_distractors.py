"""Distractor rejection (docs/realistic.md, "Distractor rejection"): several candidate blobs per marker colour
(`candidates.detect_candidates`, `CandidateTracker`) and the pattern fit's RANSAC over identities
(`pattern_pose.robust_pattern_fit`, `minimal_poses`), wired in the visual pursuer's pattern path."""

from __future__ import annotations

import hashlib
import math

import cv2
import numpy as np
import pytest

from pursuit_env.cameras.markers import MarkerPattern
from pursuit_env.cameras.models import OmnidirectionalCamera, PinholeCamera, observe
from pursuit_env.cameras.render import ImageNoise, render_markers
from pursuit_env.params import GameParams
from pursuit_env.vision.candidates import CandidateTracker, detect_candidates
from pursuit_env.vision.detection import MarkerDetector, MarkerTracker, detect_markers
from pursuit_env.vision.pattern_pose import (
    INLIER_GATE,
    PatternPoseEstimator,
    fit_pose,
    marker_bearings,
    minimal_poses,
    robust_pattern_fit,
)
from pursuit_env.vision.trifocal import points_from_bearings

PATTERN = MarkerPattern()
MARKERS = PATTERN.body_points[:, :2]
HEIGHTS = PATTERN.body_points[:, 2] - PinholeCamera.default().height_above_ground
SIGMA = 3.4e-3  # one marker's bearing noise at 0.5 px on the 65 deg camera
POSE = np.array([0.0, 0.0, math.pi / 2])  # pursuer at the origin facing +y: camera frame = world frame
EVADER, PSI = np.array([0.4, 2.5]), 0.9
DISTRACTORS = {0: (120.0, 300.0), 2: (500.0, 180.0), 5: (80.0, 150.0), 7: (560.0, 330.0), 8: (250.0, 400.0)}


def _elevations(cam: PinholeCamera, pixels: np.ndarray) -> np.ndarray:
    xy = cam.pixel_to_normalized(pixels)
    return np.arctan2(xy[:, 1], np.hypot(xy[:, 0], 1.0))


def _distracted_frame() -> tuple[PinholeCamera, np.ndarray]:
    """The evader's markers at 70 % brightness (same hues) and five brighter, larger distractor discs of
    five markers' colours elsewhere in the image: the single-candidate detector takes each distractor's
    brighter core for its marker."""
    cam = PinholeCamera.default()
    img = (render_markers(cam, PATTERN, POSE, EVADER, PSI).astype(np.float64) * 0.7).astype(np.uint8)
    for k, (u, v) in DISTRACTORS.items():
        cv2.circle(img, (round(u * 256), round(v * 256)), round(5.0 * 256), PATTERN.color_tuples[k], -1, cv2.LINE_AA, 8)
    return cam, img


def test_the_single_candidate_path_picks_distractors_and_the_robust_fit_recovers_the_pose() -> None:
    cam, img = _distracted_frame()
    det = MarkerDetector.from_pattern(PATTERN)
    truth = observe(cam, PATTERN.world_points(*EVADER, PSI), POSE).pixels
    single = detect_markers(img, det)
    for k, uv in DISTRACTORS.items():  # the old detector took the distractors
        assert np.hypot(*(single[k] - uv)) < 0.2
    old = PatternPoseEstimator(MARKERS, SIGMA).estimate(points_from_bearings(cam.pixel_to_bearing(single)))
    assert not old.ok or math.hypot(old.x - EVADER[0], old.y - EVADER[1]) > 0.1 * math.hypot(*EVADER)

    cands = detect_candidates(img, det)
    assert set(np.unique(cands.marker)) == set(range(9)) and cands.n == 9 + len(DISTRACTORS)
    fit = robust_pattern_fit(cands.marker, cam.pixel_to_bearing(cands.pixels), MARKERS, SIGMA, weight=cands.weight,
                             elevations=_elevations(cam, cands.pixels), markers_z=HEIGHTS)
    assert fit.ok and fit.acquired and fit.n_inliers >= 8
    assert math.hypot(fit.state[0] - EVADER[0], fit.state[1] - EVADER[1]) < 0.02 * math.hypot(*EVADER)
    assert abs(math.remainder(fit.state[2] - PSI, 2 * math.pi)) < 0.05
    taken = fit.assignment >= 0
    np.testing.assert_allclose(cands.pixels[fit.assignment[taken]], truth[taken], atol=0.3)  # the markers, not the
    # distractors


def test_the_pursuers_pattern_path_measures_through_the_distractors() -> None:
    from policies.visual import VisualPursuer  # noqa: PLC0415
    from policies.visual.tracking import STATUS_OK  # noqa: PLC0415

    cam, img = _distracted_frame()
    vp = VisualPursuer(cam, estimator="pattern", noise=None, aux_frames=1)
    vp.reset(GameParams(), np.random.default_rng(0), 0.01)
    vp.initialize_standalone()
    status, raw, _, pixels, visible, n_visible = vp._measure(img)
    assert status == STATUS_OK and n_visible == int(visible.sum()) >= 8
    assert math.hypot(raw[0] - EVADER[0], raw[1] - EVADER[1]) < 0.05
    for k, uv in DISTRACTORS.items():
        assert not visible[k] or np.hypot(*(pixels[k] - uv)) > 20.0
    # the next frame is tracked from the prior: no search over hypotheses
    vp._measure(img)
    assert vp.estimator.last_fit.ok and not vp.estimator.last_fit.acquired


def _bearing_set(state: np.ndarray, seed: int, noise: float = SIGMA / 3) -> np.ndarray:
    return marker_bearings(state, MARKERS) + noise * np.random.default_rng(seed).standard_normal(len(MARKERS))


def test_ransac_rejects_a_gross_outlier() -> None:
    state = np.array([-0.5, 3.0, 2.0])
    t = _bearing_set(state, 1)
    t[4] += 0.15  # marker 4's only candidate is a distractor 0.15 rad away
    fit = robust_pattern_fit(np.arange(9), t, MARKERS, SIGMA)
    assert fit.ok and fit.n_inliers == 8 and fit.assignment[4] == -1
    np.testing.assert_array_equal(fit.assignment[np.arange(9) != 4], np.delete(np.arange(9), 4))
    assert math.hypot(fit.state[0] + 0.5, fit.state[1] - 3.0) < 0.03


def test_biased_candidates_identify_their_marker_but_stay_out_of_the_fit() -> None:
    state = np.array([0.4, 2.6, -2.0])
    t = _bearing_set(state, 6)
    t[2] += 3.0 * SIGMA  # marker 2's disc half covered by a neighbour: its centroid pulled, inside the gate
    biased = np.arange(9) == 2
    fit = robust_pattern_fit(np.arange(9), t, MARKERS, SIGMA, state, biased=biased)
    plain = robust_pattern_fit(np.arange(9), t, MARKERS, SIGMA, state)
    assert fit.assignment[2] == 2 and fit.n_inliers == plain.n_inliers == 9
    keep = ~biased
    expected = fit_pose(t[keep], MARKERS[keep], plain.state)[0]
    np.testing.assert_allclose(fit.state, expected, atol=1e-9)
    assert np.hypot(*(fit.state[:2] - state[:2])) < np.hypot(*(plain.state[:2] - state[:2]))


def test_the_fit_is_deterministic_and_ignores_the_global_rng() -> None:
    rng = np.random.default_rng(5)
    state = np.array([0.8, 2.2, -1.0])
    mk = np.r_[np.arange(9), rng.integers(0, 9, 12)]
    t = np.r_[_bearing_set(state, 2), rng.uniform(-1.1, 1.1, 12)]
    order = np.argsort(mk, kind="stable")
    mk, t = mk[order], t[order]
    w = rng.uniform(1.0, 2.0, len(mk))
    np.random.seed(1)
    a = robust_pattern_fit(mk, t, MARKERS, SIGMA, weight=w)
    np.random.seed(2)
    np.random.random(100)
    b = robust_pattern_fit(mk, t, MARKERS, SIGMA, weight=w)
    assert a.ok and a.n_hypotheses == b.n_hypotheses
    np.testing.assert_array_equal(a.state, b.state)
    np.testing.assert_array_equal(a.assignment, b.assignment)
    assert math.hypot(a.state[0] - 0.8, a.state[1] - 2.2) < 0.05


def test_a_prior_tracks_without_hypotheses_and_a_wrong_one_falls_back_to_acquisition() -> None:
    state = np.array([0.3, 2.0, 0.4])
    mk = np.r_[np.arange(9), [1, 4, 6]]
    t = np.r_[_bearing_set(state, 3), marker_bearings(state, MARKERS)[[1, 4, 6]] + np.array([0.2, -0.3, 0.25])]
    order = np.argsort(mk, kind="stable")
    tracked = robust_pattern_fit(mk[order], t[order], MARKERS, SIGMA, state + np.array([0.01, -0.02, 0.01]))
    assert tracked.ok and not tracked.acquired and tracked.n_hypotheses == 0 and tracked.n_inliers == 9
    jumped = robust_pattern_fit(mk[order], t[order], MARKERS, SIGMA, state + np.array([0.0, 0.0, 2.5]))
    assert jumped.ok and jumped.acquired and jumped.n_hypotheses > 0
    assert math.hypot(jumped.state[0] - 0.3, jumped.state[1] - 2.0) < 0.03


def test_the_estimator_tracks_its_last_pose_and_forgets_it_on_failure() -> None:
    state = np.array([-0.2, 2.8, 1.2])
    mk = np.r_[np.arange(9), [0, 3]]
    t = np.r_[_bearing_set(state, 7), [0.4, -0.5]]
    order = np.argsort(mk, kind="stable")
    est = PatternPoseEstimator(MARKERS, SIGMA)
    first = est.estimate_candidates(mk[order], t[order])
    assert first.ok and est.last_fit.acquired and math.hypot(first.x + 0.2, first.y - 2.8) < 0.03
    second = est.estimate_candidates(mk[order], t[order])
    assert second.ok and not est.last_fit.acquired and abs(second.phi3 - first.phi3) < 1e-6
    failed = est.estimate_candidates(np.array([1, 2]), t[:2])
    assert not failed.ok and est._last is None


def test_elevations_reject_a_distractor_at_the_markers_bearing() -> None:
    cam = PinholeCamera.default()
    state = np.array([0.2, 2.4, -0.6])
    W = PATTERN.world_points(0.2, 2.4, -0.6)
    px = observe(cam, W, POSE).pixels
    t, e = cam.pixel_to_bearing(px), _elevations(cam, px)
    # a distractor of marker 3's colour exactly at its predicted bearing, 0.1 rad higher; the marker itself 1.5
    # noise off its bearing
    pred3 = marker_bearings(state, MARKERS)[3]
    t = np.r_[t, pred3]
    e = np.r_[e, e[3] + 0.1]
    t[3] += 1.5 * SIGMA
    mk = np.r_[np.arange(9), 3]
    order = np.argsort(mk, kind="stable")
    bearings_only = robust_pattern_fit(mk[order], t[order], MARKERS, SIGMA, state)
    with_rows = robust_pattern_fit(mk[order], t[order], MARKERS, SIGMA, state, elevations=e[order], markers_z=HEIGHTS)
    distractor = int(np.flatnonzero(order == 9)[0])
    assert bearings_only.assignment[3] == distractor
    assert with_rows.ok and with_rows.assignment[3] == int(np.flatnonzero(order == 3)[0])


def _visibility(state: np.ndarray) -> np.ndarray:
    """The body's self-occlusion for a pose (x, y, psi) in the camera frame, the camera at the pattern's height."""
    x, y, psi = state
    s, c = math.sin(psi), math.cos(psi)
    return PATTERN.surface.visible_from(np.array([-x * s + y * c, -x * c - y * s, 0.5]))


def test_a_candidate_where_the_body_hides_its_marker_is_not_taken() -> None:
    state = np.array([0.1, 3.0, 0.5 * math.pi])  # the back face (markers 3-6, collinear from above) towards us
    hidden = ~_visibility(state)
    assert set(np.flatnonzero(~hidden)) == {3, 4, 5, 6}
    t = _bearing_set(state, 4)
    t[1] = marker_bearings(state, MARKERS)[1]  # a distractor of marker 1's colour where marker 1 would project
    mk = np.flatnonzero(~hidden | (np.arange(9) == 1))
    free = robust_pattern_fit(mk, t[mk], MARKERS, SIGMA, state)
    assert free.assignment[1] >= 0 and free.n_inliers == 5
    occluded = robust_pattern_fit(mk, t[mk], MARKERS, SIGMA, state, visible=_visibility)
    assert occluded.ok and occluded.assignment[1] == -1 and occluded.n_inliers == 4


def test_the_pursuers_visibility_matches_the_worlds_and_it_reads_occlusion_off_the_auxiliary_views() -> None:
    from dataclasses import replace  # noqa: PLC0415

    from policies.evaders import OptimalEvader  # noqa: PLC0415
    from policies.visual import VisualPursuer  # noqa: PLC0415
    from pursuit_env.envs.simulate import simulate  # noqa: PLC0415
    from pursuit_env.sensing import IDEAL  # noqa: PLC0415

    vp = VisualPursuer("omnidirectional", estimator="pattern")
    rng = np.random.default_rng(3)
    for _ in range(40):
        pose = np.array([*rng.uniform(-2, 2, 2), rng.uniform(-math.pi, math.pi)])
        ev = pose[:2] + rng.uniform(1.0, 4.0) * np.array([math.cos(pose[2]), math.sin(pose[2])])
        psi_w = rng.uniform(-math.pi, math.pi)
        dx, dy = ev - pose[:2]
        sn, cs = math.sin(pose[2]), math.cos(pose[2])
        state = np.array([dx * sn - dy * cs, dx * cs + dy * sn, psi_w - pose[2] + 0.5 * math.pi])
        world = PATTERN.visible_markers(vp.camera, pose, ev, psi_w)
        np.testing.assert_array_equal(vp._visible_markers(state), world)
    for occlusion in (False, True):
        vp = VisualPursuer("conventional", estimator="pattern", aux_frames=2)
        simulate(vp, OptimalEvader(), (1.07, 1.97), seed=0, sensing=replace(IDEAL, occlusion=occlusion), max_time=0.02)
        assert vp._occluding == occlusion


def test_minimal_poses_are_exact_and_flag_degenerate_triples() -> None:
    state = np.array([-0.7, 3.3, 2.6])
    t = marker_bearings(state, MARKERS)
    tri = np.array([[0, 1, 2], [0, 4, 7], [3, 5, 8], [2, 2, 6]])
    poses, valid = minimal_poses(t[tri], MARKERS[tri])
    assert valid.tolist() == [True, True, True, False]  # a marker twice: no rotation part
    np.testing.assert_allclose(poses[:3, :2], np.tile(state[:2], (3, 1)), atol=1e-9)
    assert np.all(np.abs(np.remainder(poses[:3, 2] - state[2] + math.pi, 2 * math.pi) - math.pi) < 1e-9)
    # the same rays from behind the camera: no pattern in front fits them
    _, valid_back = minimal_poses(t[tri[:3]] + np.array([0.0, math.pi, 0.0]), MARKERS[tri[:3]])
    assert not valid_back.any()


def test_candidates_with_one_per_marker_are_the_single_detectors_bit_for_bit() -> None:
    det = MarkerDetector.from_pattern(PATTERN)
    rng = np.random.default_rng(0)
    for cam in (PinholeCamera.default(), OmnidirectionalCamera()):
        for _ in range(12):
            ev = np.array([rng.uniform(-1.0, 1.0), rng.uniform(1.5, 5.0)])
            img = render_markers(cam, PATTERN, POSE, ev, rng.uniform(-3, 3), noise=ImageNoise(0.5), rng=rng)
            single = detect_markers(img, det)
            best = detect_candidates(img, det, per_marker=1).best_per_marker(det.n_markers)
            np.testing.assert_array_equal(single, best)


def test_the_ideal_worlds_detector_and_tracker_are_unchanged() -> None:
    """Digest of `MarkerTracker.update` and `detect_markers` on ideal frames, as computed with main's detector
    (before distractor rejection): the single-candidate path, everyone's default, is bit for bit the same."""
    h = hashlib.sha256()
    for cam in (PinholeCamera.default(), OmnidirectionalCamera()):
        tt = np.arange(40) * 0.02
        pose = np.column_stack((0.2 * tt, 0.1 * tt, np.pi / 2 + 0.5 * np.sin(1.3 * tt)))
        evader = np.column_stack((0.4 + 0.3 * np.sin(tt), 2.5 + 0.5 * tt))
        rng, noise = np.random.default_rng(7), ImageNoise(pixel_std=0.5)
        tracker = MarkerTracker()
        for i in range(40):
            img = render_markers(cam, PATTERN, pose[i], evader[i], 1.1 * tt[i], noise=noise, rng=rng)
            h.update(tracker.update(img).tobytes())
            h.update(detect_markers(img).tobytes())
    assert h.hexdigest()[:16] == "86b408c2a21d4a1e"


def test_candidate_tracker_searches_around_the_confirmed_markers() -> None:
    cam, img = _distracted_frame()
    det = MarkerDetector.from_pattern(PATTERN)
    tracker = CandidateTracker(det)
    first = tracker.update(img)
    assert tracker.last_full and first.n == 9 + len(DISTRACTORS)
    truth = observe(cam, PATTERN.world_points(*EVADER, PSI), POSE).pixels
    tracker.confirm(truth)
    assert (tracker._age == 0).all()
    second = tracker.update(img)
    assert not tracker.last_full and second.n == 9  # the distractors lie outside the window
    again = tracker.update(img, full=True)  # a second search of the same frame
    assert again.n == first.n and tracker.n_frames == 2 and tracker.n_full_searches == 2
    tracker.confirm(np.full((9, 2), np.nan))  # nothing confirmed: the window coasts max_coast frames ...
    for _ in range(tracker.max_coast):
        tracker.update(img)
    assert not tracker.last_full
    tracker.update(img)  # ... then the full image is searched
    assert tracker.last_full
    tracker.reset()
    assert tracker.n_frames == 0 and np.isnan(tracker.positions).all()


def test_bad_arguments_raise() -> None:
    img = np.zeros((480, 640, 3), np.uint8)
    with pytest.raises(ValueError, match="per_marker"):
        detect_candidates(img, per_marker=0)
    with pytest.raises(ValueError, match="roi"):
        detect_candidates(img, roi=(700, 0, 800, 10))
    with pytest.raises(ValueError, match="margin"):
        CandidateTracker(margin=-1.0)
    with pytest.raises(ValueError, match="pixels must have shape"):
        CandidateTracker().confirm(np.zeros((3, 2)))
    t = marker_bearings(np.array([0.0, 2.0, 0.0]), MARKERS)
    with pytest.raises(ValueError, match="marker indices"):
        robust_pattern_fit(np.arange(9) + 1, t, MARKERS, SIGMA)
    with pytest.raises(ValueError, match="marker must be integer"):
        robust_pattern_fit(np.arange(9), t[:5], MARKERS, SIGMA)
    with pytest.raises(ValueError, match="go together"):
        robust_pattern_fit(np.arange(9), t, MARKERS, SIGMA, elevations=np.zeros(9))
    with pytest.raises(ValueError, match="bearing_std"):
        robust_pattern_fit(np.arange(9), t, MARKERS, 0.0)
    with pytest.raises(ValueError, match="prior"):
        robust_pattern_fit(np.arange(9), t, MARKERS, SIGMA, np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="bearings"):
        minimal_poses(np.zeros((4, 2)), np.zeros((4, 2, 2)))
    few = robust_pattern_fit(np.array([0, 0, 1]), t[:3], MARKERS, SIGMA)
    assert not few.ok and "2 marker colours" in few.reason
    assert INLIER_GATE * SIGMA < 0.05


@pytest.mark.parametrize("camera", ["conventional", "omnidirectional"])
def test_the_pattern_pursuer_estimates_in_the_realistic_world(camera: str) -> None:
    """A second of a realistic game (distractors, background, illumination, blur, occlusion, latency): the pattern
    path accepts nearly every frame and its estimates are the evader's (the single-candidate path's were wrong in
    most frames: docs/realistic.md, "Distractor rejection")."""
    from policies.evaders import OptimalEvader  # noqa: PLC0415
    from policies.visual import VisualPursuer  # noqa: PLC0415
    from policies.visual.pursuer import join_truth  # noqa: PLC0415
    from policies.visual.tracking import STATUS_OK  # noqa: PLC0415
    from pursuit_env.envs.simulate import simulate  # noqa: PLC0415

    start = (1.07, 1.97) if camera == "conventional" else (1.5, 0.75)
    ep = simulate(VisualPursuer(camera, estimator="pattern"), OptimalEvader(), start, seed=0, sensing="realistic",
                  max_time=1.0)
    rec = join_truth(ep)
    ok = rec["status"] == STATUS_OK
    assert ok.mean() > 0.9
    assert np.median(rec["error_raw"][ok] / rec["range"][ok]) < 0.04
