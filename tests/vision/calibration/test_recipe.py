"""Tests of the recipe of extra views for self-calibration (Algorithm 1 step 3)."""

from __future__ import annotations

import numpy as np
import pytest

from pursuit_env.vision.calibration import (
    project_pixels,
    recommended_third_views,
    refine_calibration,
)
from tests.vision.calibration.scenes import AUX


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


def test_recipe_rejects_bad_input():
    with pytest.raises(ValueError, match="d_e"):
        recommended_third_views(-1.0, 1.0)
    with pytest.raises(ValueError, match="pattern_radius"):
        recommended_third_views(0.2, 1.0)
