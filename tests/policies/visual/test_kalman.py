"""Tests of the visual pursuer's Kalman filter of the evader in the odometry frame (Sec. 4, docs/visual.md)."""

from __future__ import annotations

import math

import numpy as np


def test_float_kalman_filter_equals_the_matrix_form() -> None:
    """EvaderFilter's 2x2-block float arithmetic against the textbook matrix Kalman filter."""
    from policies.visual import EvaderFilter, FilterConfig, line_of_sight_covariance

    rng = np.random.default_rng(5)
    cfg = FilterConfig(gate=1e6)
    f = EvaderFilter(cfg)
    R0 = line_of_sight_covariance(0.6, 0.8, 0.05, 0.01)
    f.start((1.0, 2.0), R0, 0.5)
    x = np.array([1.0, 2.0, 0.0, 0.0])
    P = np.zeros((4, 4))
    P[:2, :2] = np.reshape(R0, (2, 2))
    P[2, 2] = P[3, 3] = 0.25
    dt, q = 0.01, cfg.accel_density
    F = np.eye(4)
    F[0, 2] = F[1, 3] = dt
    Q1 = q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    Q = np.kron(Q1, np.eye(2))
    H = np.hstack([np.eye(2), np.zeros((2, 2))])
    for _ in range(200):
        f.predict(dt)
        x, P = F @ x, F @ P @ F.T + Q
        a = rng.uniform(-np.pi, np.pi)
        R = line_of_sight_covariance(math.cos(a), math.sin(a), rng.uniform(0.01, 0.1), rng.uniform(0.002, 0.02))
        z = x[:2] + rng.normal(0, 0.02, 2)
        assert f.update(tuple(z), R)
        S = H @ P @ H.T + np.reshape(R, (2, 2))
        K = P @ H.T @ np.linalg.inv(S)
        x = x + K @ (z - H @ x)
        P = P - K @ H @ P
        P = 0.5 * (P + P.T)
    np.testing.assert_allclose(f.x, x, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(f.P, P, rtol=1e-7, atol=1e-14)
    g = EvaderFilter(FilterConfig(gate=1.0))
    g.start((0.0, 0.0), R0, 0.5)
    assert not g.update((5.0, 5.0), R0) and g.rejections == 1  # outside the gate: not fused
    np.testing.assert_array_equal(g.x, [0.0, 0.0, 0.0, 0.0])
