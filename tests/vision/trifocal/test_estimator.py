"""Tests of ``trifocal.estimator``: ``TrifocalEstimator`` (Algorithm 1), noise free and with failures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pursuit_env.vision.trifocal import (
    MIN_POINTS_SVD,
    TrifocalEstimator,
    estimate_pose_constrained,
    estimate_tensor_svd,
)
from tests.vision.trifocal.synthetic import D_E, D_I, random_c3, random_pattern, truth, views

# -- Estimators, noise free --------------------------------------------------------------------------


@pytest.mark.parametrize("omni", [True, False], ids=["omni", "conventional"])
@pytest.mark.parametrize("method", ["svd", "constrained"])
@pytest.mark.parametrize("refine", [True, False])
def test_estimator_exact_noise_free_and_never_the_twin(omni: bool, method: str, refine: bool) -> None:
    rng = np.random.default_rng(7)
    est = TrifocalEstimator(D_E, D_I, method=method, refine=refine)
    for _ in range(60):
        X = random_pattern(rng, n=int(rng.integers(8, 13)), size=rng.uniform(0.3, 0.6))
        p = random_c3(rng, omni)
        u, v, w = views(X, p, omni)
        est.initialize(u, v)
        res = est.estimate(w)
        assert res.ok, res.reason
        assert not res.degenerate
        r = np.hypot(*truth(p))
        assert np.hypot(*(res.position - truth(p))) < 1e-9 * r
        assert abs(math.remainder(res.phi3 - p.phi3, 2 * math.pi)) < 1e-9
        assert res.transfer_error < 1e-9
        assert res.n_points == len(X)


@pytest.mark.parametrize("omni", [True, False], ids=["omni", "conventional"])
def test_fast_linear_path_equals_the_general_one_with_noise_and_missing_points(omni: bool) -> None:
    """The default per-frame path (constrained, linear, no E) against the general code, which also computes E."""
    rng = np.random.default_rng(17)
    fast = TrifocalEstimator(D_E, D_I, method="constrained", refine=False, report_transfer_error=False)
    general = TrifocalEstimator(D_E, D_I, method="constrained", refine=False)
    assert fast._fast and not general._fast
    for k in range(40):
        X = random_pattern(rng, n=9, size=0.5)
        u, v, w = views(X, random_c3(rng, omni), omni)
        w = w + rng.normal(0.0, 2e-3, w.shape)
        if k % 3 == 0:
            u = u.copy()
            u[int(rng.integers(9))] = np.nan  # a marker unusable from the auxiliary views
        if k % 2 == 0:
            w[rng.choice(9, 2, replace=False)] = np.nan  # markers missing in this frame
        fast.initialize(u, v)
        general.initialize(u, v)
        a, b = fast.estimate(w), general.estimate(w)
        assert a.ok and b.ok and a.n_points == b.n_points
        np.testing.assert_allclose([a.x, a.y, a.phi3, a.tx3, a.ty3], [b.x, b.y, b.phi3, b.tx3, b.ty3], atol=1e-10)
        assert math.isnan(a.transfer_error)
    w[:5] = np.nan
    assert not fast.estimate(w).ok and "markers visible" in fast.estimate(w).reason


# -- Failures, degenerate case (Algorithm 1) ---------------------------------------------------------


def test_too_few_points_raise_clear_value_error() -> None:
    rng = np.random.default_rng(9)
    X = random_pattern(rng, n=MIN_POINTS_SVD - 1)
    u, v, w = views(X, random_c3(rng, True), True)
    with pytest.raises(ValueError, match="at least 7 correspondences, got 6"):
        estimate_tensor_svd(u, v, w)
    with pytest.raises(ValueError, match="at least 4 points, got 3"):
        estimate_pose_constrained(u[:3], v[:3], w[:3], D_I)
    with pytest.raises(ValueError, match="at least 7 markers"):
        TrifocalEstimator(D_E, D_I, method="svd").initialize(u, v)
    with pytest.raises(ValueError, match="shape"):
        estimate_tensor_svd(u[:, :1], v, w)
    with pytest.raises(ValueError, match="d_e"):
        TrifocalEstimator(0.0, D_I)
    with pytest.raises(ValueError, match="method"):
        TrifocalEstimator(D_E, D_I, method="ransac")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="before initialize"):
        TrifocalEstimator(D_E, D_I).estimate(w)
