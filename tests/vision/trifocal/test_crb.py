"""Tests of ``trifocal.crb``: the Cramer-Rao bound of the evader position (Eq. 29)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pursuit_env.vision.trifocal import (
    Pose,
    TrifocalEstimator,
    bearings_from_points,
    points_from_bearings,
    position_crb,
)
from tests.vision.trifocal.synthetic import D_E, D_I, random_pattern, truth, views


def test_crb_matches_monte_carlo_of_the_constrained_estimator() -> None:
    rng = np.random.default_rng(14)
    X = random_pattern(rng, n=10, size=0.6)
    p = Pose.from_center(2.0, 2.5, math.atan2(2.0, D_E - 2.5))
    sigma = 2e-4
    clean = views(X, p, omni=True)
    est = TrifocalEstimator(D_E, D_I)
    errs = []
    for _ in range(300):
        u, v, w = (
            points_from_bearings(bearings_from_points(a) + sigma * rng.standard_normal(10)) for a in clean
        )
        est.initialize(u, v)
        errs.append(est.estimate(w).position - truth(p))
    cov = np.cov(np.array(errs).T)
    crb = position_crb(X, p, D_I, D_E, sigma)
    assert np.trace(cov) == pytest.approx(np.trace(crb), rel=0.25)
