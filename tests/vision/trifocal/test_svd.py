"""Tests of ``trifocal.svd``: the design matrix of Eq. 24, the SVD estimator and its normalization."""

from __future__ import annotations

import numpy as np
import pytest

from pursuit_env.vision.trifocal import (
    design_matrix,
    estimate_tensor_svd,
    normalizing_transform,
    points_from_bearings,
    tensor_eq26,
)
from tests.vision.trifocal.synthetic import D_I, random_c3, random_pattern, views


@pytest.mark.parametrize("omni", [True, False])
def test_trifocal_constraint_eq24_holds(omni: bool) -> None:
    rng = np.random.default_rng(3)
    X = random_pattern(rng)
    p = random_c3(rng, omni)
    u, v, w = views(X, p, omni)
    T = tensor_eq26(p.phi3, p.tx3, p.ty3, D_I)
    assert np.max(np.abs(design_matrix(u, v, w) @ T.ravel())) < 1e-12
    assert np.max(np.abs(design_matrix(u, v, w[::-1]) @ T.ravel())) > 1e-3  # wrong matches fail it


@pytest.mark.parametrize("omni", [True, False], ids=["omni", "conventional"])
def test_svd_tensor_exact_noise_free(omni: bool) -> None:
    rng = np.random.default_rng(6)
    for _ in range(40):
        X = random_pattern(rng, n=int(rng.integers(7, 13)))
        p = random_c3(rng, omni)
        u, v, w = views(X, p, omni)
        for normalize in (True, False):
            T = estimate_tensor_svd(u, v, w, normalize=normalize)
            Tt = tensor_eq26(p.phi3, p.tx3, p.ty3, D_I)
            Tt /= np.linalg.norm(Tt)
            assert min(np.abs(T - Tt).max(), np.abs(T + Tt).max()) < 1e-9


def test_normalizing_transform_centres_and_scales() -> None:
    rng = np.random.default_rng(12)
    t = rng.uniform(0.9, 1.3, 12)
    H = normalizing_transform(points_from_bearings(t))
    q = points_from_bearings(t) @ H.T
    tau = q[:, 0] / q[:, 1]
    assert abs(np.mean(tau)) < 1e-12 and np.sqrt(np.mean(tau**2)) == pytest.approx(1.0)
