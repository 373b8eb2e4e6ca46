"""Tests of the visual pursuer's sensor and initialization (Sec. 4, Algorithm 1 steps 1-5): the auxiliary views.

The self-calibration of step 3 is tested in tests/policies/test_visual_calibration.py.
"""

from __future__ import annotations

import numpy as np

from policies.visual import aux_camera_pose
from pursuit_env.game.kinematics import world_to_reduced


def test_auxiliary_views_are_in_front_of_the_evader() -> None:
    """C2 d_e and C1 d_e + d_i straight in front of the evader's body, looking at its centre."""
    for d in (1.0, 2.0):
        pose = aux_camera_pose(d, 0.0)
        assert np.allclose(world_to_reduced(pose, np.zeros(2)), [0.0, d])  # evader dead ahead at d
        assert np.allclose(pose[:2] - 0.0, [0.0, d])  # along the body's forward axis (psi_b = pi/2)
