"""Tests of ``trifocal.pose_recovery``: the pose and its twin from the tensor (Eqs. 27-28), cheirality."""

from __future__ import annotations

import numpy as np

from pursuit_env.vision.trifocal import (
    poses_from_tensor,
    project,
    resolve_twin,
    tensor_eq26,
)
from tests.vision.trifocal.synthetic import D_E, D_I, random_c3, random_pattern, truth


def test_poses_from_tensor_returns_pose_and_twin() -> None:
    rng = np.random.default_rng(5)
    X = random_pattern(rng)
    for _ in range(10):
        p = random_c3(rng, omni=True)
        for sign in (1.0, -1.0):
            a, b = poses_from_tensor(sign * tensor_eq26(p.phi3, p.tx3, p.ty3, D_I), D_I)
            true, twin = (a, b) if sign > 0 else (b, a)
            np.testing.assert_allclose(true.evader_position(D_E), truth(p), atol=1e-12)
            np.testing.assert_allclose(twin.evader_position(D_E), -truth(p), atol=1e-12)  # flips (x, y)
            # both fit Eq. 24 (the same camera up to sign) ...
            Tt = tensor_eq26(twin.phi3, twin.tx3, twin.ty3, D_I)
            np.testing.assert_allclose(Tt, -tensor_eq26(p.phi3, p.tx3, p.ty3, D_I), atol=1e-12)
            # ... and cheirality picks the true one from either
            w = project(X, p.phi3, p.tx3, p.ty3)
            for start in (true, twin):
                picked = resolve_twin(start, X, w)
                np.testing.assert_allclose(picked.evader_position(D_E), truth(p), atol=1e-12)
