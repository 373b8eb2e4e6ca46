"""Tests of ``trifocal.constrained``: the Eq. 26-structured estimator and its Gauss-Newton refinement."""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares

from pursuit_env.vision.trifocal import (
    Pose,
    TrifocalEstimator,
    bearings_from_points,
    estimate_pose_constrained,
    points_from_bearings,
    project,
    triangulate,
)
from tests.vision.trifocal.synthetic import C1, C2, D_E, D_I, random_c3, random_pattern, truth, views


def test_constrained_function_exact_and_missing_points_dropped() -> None:
    rng = np.random.default_rng(8)
    X = random_pattern(rng, n=10)
    p = random_c3(rng, omni=True)
    u, v, w = views(X, p, omni=True)
    q = estimate_pose_constrained(u, v, w, D_I)
    np.testing.assert_allclose(q.evader_position(D_E), truth(p), atol=1e-9)
    est = TrifocalEstimator(D_E, D_I, method="svd")
    est.initialize(u, v)
    w_missing = w.copy()
    w_missing[[1, 4]] = np.nan
    res = est.estimate(w_missing)
    assert res.ok and res.n_points == 8
    np.testing.assert_allclose(res.position, truth(p), atol=1e-9)
    w_missing[[0, 2]] = np.nan
    res = est.estimate(w_missing)  # 6 < 7: no exception in the loop, ok=False with a reason
    assert not res.ok and "6 markers" in res.reason and math.isnan(res.x)


def test_refinement_reaches_the_maximum_likelihood_estimate() -> None:
    """Gauss-Newton on (pose of C3, points) lands where scipy's least_squares does on the same cost."""
    rng = np.random.default_rng(13)
    X = random_pattern(rng, n=10, size=0.6)
    p = random_c3(rng, omni=True)
    u, v, w = (
        points_from_bearings(bearings_from_points(a) + 3e-3 * rng.standard_normal(10))
        for a in views(X, p, True)
    )

    def residuals(par: np.ndarray) -> np.ndarray:
        q, Xh = Pose(*par[:3]), par[3:].reshape(-1, 2)
        out = [
            bearings_from_points(project(Xh, *vars(c).values())) - bearings_from_points(o)
            for c, o in ((C1, u), (C2, v), (q, w))
        ]
        return np.angle(np.exp(1j * np.concatenate(out)))

    lin = estimate_pose_constrained(u, v, w, D_I, refine=False)
    x0 = np.concatenate([list(vars(lin).values()), triangulate(np.stack([u, v, w]), [C1, C2, lin]).ravel()])
    ref = Pose(*least_squares(residuals, x0, xtol=1e-15, ftol=1e-15, gtol=1e-15).x[:3])
    gn = estimate_pose_constrained(u, v, w, D_I, refine=True, iterations=8)
    np.testing.assert_allclose(gn.evader_position(D_E), ref.evader_position(D_E), atol=1e-6)
    assert np.hypot(*(np.array(lin.evader_position(D_E)) - ref.evader_position(D_E))) > 1e-5  # it moved
