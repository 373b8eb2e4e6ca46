"""Tests of the uncalibrated 1D trifocal tensor (Eq. 24; Faugeras, Quan & Sturm 2000)."""

from __future__ import annotations

import numpy as np
import pytest

from pursuit_env.vision.calibration import (
    camera_matrix,
    estimate_uncalibrated_tensor,
    project_pixels,
    rotation,
    trifocal_tensor_from_cameras,
)
from tests.vision.calibration.scenes import random_scene

# ---------------------------------------------------------------------------------------------
# conventions and geometry
# ---------------------------------------------------------------------------------------------


def test_projection_follows_conventions():
    # a point to the camera's right has u > u0 (Eq. 23, docs/conventions.md)
    u, depth = project_pixels(np.array([[0.5, 2.0]]), (0.0, 0.0, 0.0), 150.0, 320.0)
    assert u[0] == pytest.approx(320.0 + 150.0 * 0.25) and depth[0] == pytest.approx(2.0)
    # turning the camera left (phi > 0, CCW) puts a point straight ahead to its right
    u, _ = project_pixels(np.array([[0.0, 2.0]]), (0.0, 0.0, 0.3), 150.0, 320.0)
    assert u[0] == pytest.approx(320.0 + 150.0 * np.tan(0.3))


def test_rotation_fixes_the_circular_point():
    phi = 0.7
    circ = np.array([1.0, 1.0j])
    np.testing.assert_allclose(rotation(phi) @ circ, np.exp(1j * phi) * circ, atol=1e-15)


def test_tensor_definition_satisfies_trilinear_constraint():
    rng = np.random.default_rng(1)
    fx, u0, pts, poses, u = random_scene(rng)
    T = trifocal_tensor_from_cameras(*[camera_matrix(p, fx, u0) for p in poses])
    x = [np.stack([ui, np.ones_like(ui)], -1) for ui in u]
    vals = np.einsum("ijk,ni,nj,nk->n", T, *x)
    assert np.max(np.abs(vals)) < 1e-9 * np.linalg.norm(T) * np.max(np.abs(u)) ** 3
    # and a wrong correspondence violates it
    assert abs(np.einsum("ijk,i,j,k->", T, x[0][0], x[1][0], x[2][1])) > 1e-6 * np.linalg.norm(T)


def test_estimated_tensor_equals_true_tensor():
    rng = np.random.default_rng(2)
    fx, u0, pts, poses, u = random_scene(rng)
    T = trifocal_tensor_from_cameras(*[camera_matrix(p, fx, u0) for p in poses])
    T /= np.linalg.norm(T)
    That = estimate_uncalibrated_tensor(*u)
    assert min(np.linalg.norm(That - T), np.linalg.norm(That + T)) < 1e-8


def test_estimate_rejects_too_few_points():
    with pytest.raises(ValueError, match="at least 7"):
        estimate_uncalibrated_tensor(np.arange(6.0), np.arange(6.0), np.arange(6.0))
