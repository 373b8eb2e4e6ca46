"""The evader's pose fitted to the bearings of the markers seen, given the pattern (vision.pattern_pose)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pursuit_env.cameras import MarkerPattern
from pursuit_env.vision.pattern_pose import PatternPoseEstimator, fit_pose, marker_bearings
from pursuit_env.vision.trifocal import points_from_bearings

MARKERS = MarkerPattern().body_points[:, :2]


def _points(state: tuple[float, float, float], mask: np.ndarray | None = None, noise: float = 0.0, seed: int = 0):
    t = marker_bearings(np.array(state), MARKERS)
    t = t + noise * np.random.default_rng(seed).standard_normal(t.shape)
    w = points_from_bearings(t)
    if mask is not None:
        w[~mask] = np.nan
    return w


def test_bearings_match_the_worlds_geometry_by_hand() -> None:
    # a marker 1 m right of the body centre (body x), body heading 0: world offset (sin 0, -cos 0) = (0, -1)
    t = marker_bearings(np.array([0.0, 3.0, 0.0]), np.array([[1.0, 0.0], [0.0, 1.0]]))
    assert t[0] == pytest.approx(0.0) and t[1] == pytest.approx(math.atan2(1.0, 3.0))


def test_acquisition_recovers_exact_poses_from_every_direction() -> None:
    rng = np.random.default_rng(0)
    for _ in range(30):
        r, phi, psi = rng.uniform(1.2, 6.0), rng.uniform(-1.2, 1.2), rng.uniform(-math.pi, math.pi)
        state = (r * math.sin(phi), r * math.cos(phi), psi)
        est = PatternPoseEstimator(MARKERS)
        res = est.estimate(_points(state))
        assert res.ok and math.hypot(res.x - state[0], res.y - state[1]) < 1e-6


def test_three_markers_suffice_and_two_do_not() -> None:
    state = (0.4, 2.5, 0.3)
    mask = np.zeros(len(MARKERS), bool)
    mask[[0, 1, 2]] = True
    est = PatternPoseEstimator(MARKERS)
    est.estimate(_points(state))  # track from the full view first, as in play
    res = est.estimate(_points(state, mask))
    assert res.ok and res.n_points == 3 and math.hypot(res.x - 0.4, res.y - 2.5) < 1e-6
    mask[2] = False
    res = est.estimate(_points(state, mask))
    assert not res.ok and "needs 3" in res.reason


def test_a_wrong_marker_is_dropped_as_an_outlier() -> None:
    state = (-0.3, 3.0, 1.0)
    w = _points(state, noise=1e-3, seed=1)
    w[4] = points_from_bearings(np.array([math.atan2(w[4, 0], w[4, 1]) + 0.05]))[0]  # a distractor for marker 4
    est = PatternPoseEstimator(MARKERS, bearing_std=1e-3)
    res = est.estimate(w)
    assert res.ok and res.n_points == len(MARKERS) - 1 and math.hypot(res.x + 0.3, res.y - 3.0) < 0.05


def test_noise_gives_errors_of_the_expected_size_and_the_fit_converges() -> None:
    state = np.array([0.2, 3.0, -0.5])
    t = marker_bearings(state, MARKERS) + 1e-3 * np.random.default_rng(2).standard_normal(len(MARKERS))
    fitted, rms = fit_pose(t, MARKERS, state + np.array([0.1, 0.3, 0.2]))
    assert rms < 2e-3 and np.hypot(*(fitted[:2] - state[:2])) < 0.2


def test_bad_arguments_raise() -> None:
    with pytest.raises(ValueError, match="markers_xy"):
        PatternPoseEstimator(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="bearing_std"):
        PatternPoseEstimator(MARKERS, bearing_std=0.0)
    with pytest.raises(ValueError, match="w_points"):
        PatternPoseEstimator(MARKERS).estimate(np.zeros((2, 2)))
