"""Tests of the Euclidean decomposition of a calibrated 1D trifocal tensor (Eqs. 24-25)."""

from __future__ import annotations

import numpy as np

from pursuit_env.vision.calibration import (
    calibrated_tensor,
    decompose_calibrated_tensor,
    estimate_uncalibrated_tensor,
    rotation,
)
from tests.vision.calibration.scenes import random_scene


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
