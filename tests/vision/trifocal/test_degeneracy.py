"""Tests of ``trifocal.degeneracy``: the transfer error E and the degenerate case of Algorithm 1."""

from __future__ import annotations

import numpy as np
import pytest

from pursuit_env.vision.trifocal import (
    Pose,
    TrifocalEstimator,
    bearings_from_points,
    estimate_tensor_svd,
    is_degenerate,
    points_from_bearings,
    poses_from_tensor,
    resolve_twin,
    tensor_eq26,
    transfer,
    transfer_error,
)
from tests.vision.trifocal.synthetic import C1, C2, D_E, D_I, random_c3, random_pattern, truth, views


@pytest.mark.parametrize("aux", ["C1", "C2"])
def test_degenerate_detector_fires_when_c3_is_an_auxiliary_view(aux: str) -> None:
    rng = np.random.default_rng(10)
    X = random_pattern(rng, n=10)
    base = C1 if aux == "C1" else C2
    for phi in (0.0, 0.3):  # same centre, same or another heading
        c3 = Pose.from_center(0.0, -D_I if aux == "C1" else 0.0, phi)
        assert (c3 == base) == (phi == 0.0)
        u, v, w = views(X, c3, omni=True)
        T = estimate_tensor_svd(u, v, w)
        assert is_degenerate(T, u, v, w)
        svd = TrifocalEstimator(D_E, D_I, method="svd")
        svd.initialize(u, v)
        res = svd.estimate(w)
        assert not res.ok and res.degenerate and "degenerate" in res.reason  # Algorithm 1: drive straight
        con = TrifocalEstimator(D_E, D_I, method="constrained")
        con.initialize(u, v)
        res = con.estimate(w)  # the known C1-C2 geometry removes the degeneracy
        assert res.ok and res.degenerate
        np.testing.assert_allclose(res.position, truth(c3), atol=1e-9)
    # a generic view is not degenerate
    u, v, w = views(X, random_c3(rng, True), omni=True)
    assert not is_degenerate(estimate_tensor_svd(u, v, w), u, v, w)


def test_transfer_error_detects_a_degenerate_tensor_not_a_wrong_pose() -> None:
    """ERRATA: an exact 7-point fit has E = 0 whatever its error."""
    rng = np.random.default_rng(11)
    X = random_pattern(rng, n=7, size=0.4)
    p = Pose.from_center(2.0, 3.0, 0.4)
    u, v, w = views(X, p, omni=True)
    w_noisy = points_from_bearings(bearings_from_points(w) + 0.01 * rng.standard_normal(7))
    T = estimate_tensor_svd(u, v, w_noisy)
    assert transfer_error(T, u, v, w_noisy) < 1e-9  # the 7 x 8 system is fitted exactly
    pose = resolve_twin(poses_from_tensor(T, D_I)[0], X, w_noisy)
    assert np.hypot(*(np.array(pose.evader_position(D_E)) - truth(p))) > 0.05  # yet the pose is off
    # transfer is consistent with Eq. 24 and undefined (NaN) for a degenerate tensor
    w_t = transfer(tensor_eq26(p.phi3, p.tx3, p.ty3, D_I), u, v, 2)
    np.testing.assert_allclose(np.abs(np.sum(w_t / np.linalg.norm(w_t, axis=1)[:, None] * w, axis=1)), 1.0)
    _, v0, w0 = views(X, Pose(0.2, 0.0, 0.0), omni=True)  # C3 at C2's centre, rotated
    assert np.all(np.isnan(transfer(tensor_eq26(0.2, 0.0, 0.0, D_I), v0, w0, 0)))
    assert not np.any(np.isnan(transfer(tensor_eq26(0.2, 0.0, 0.0, D_I), u, v0, 2)))
