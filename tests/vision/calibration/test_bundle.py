"""Tests of the bundle adjustment of the 1D camera self-calibration (Algorithm 1 step 3)."""

from __future__ import annotations

import numpy as np
import pytest

from pursuit_env.vision.calibration import refine_calibration
from tests.vision.calibration.scenes import AUX, random_scene


def test_refinement_noise_free_from_linear_start():
    rng = np.random.default_rng(14)
    fx, u0, pts, poses, u = random_scene(rng)
    b = refine_calibration(u)
    assert b.ok and b.rms_px < 1e-6
    assert b.fx == pytest.approx(fx, rel=1e-6) and b.u0 == pytest.approx(u0, rel=1e-6)


def test_refinement_rejects_bad_input():
    with pytest.raises(ValueError, match="m >= 3"):
        refine_calibration(np.zeros((2, 8)))
    u = np.tile(np.arange(8.0), (3, 1)) * [[1.0], [1.1], [1.2]]
    with pytest.raises(ValueError, match="views 0 and 1"):
        refine_calibration(u, known_poses={0: AUX[0]})
    with pytest.raises(ValueError, match="initial_poses"):
        refine_calibration(u, initial_poses=np.zeros((2, 3)))
    with pytest.raises(ValueError, match="shared_centres"):
        refine_calibration(u, shared_centres=[[1, 7]])
