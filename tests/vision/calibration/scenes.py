"""Synthetic scenes shared by the calibration tests: plane points seen by 1D cameras (Sec. 4, Eq. 23)."""

from __future__ import annotations

import numpy as np

from pursuit_env.vision.calibration import project_pixels

AUX = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 0.0]])  # C1, C2 of Sec. 4 (d_i = 1)


def random_scene(rng: np.random.Generator, n: int = 10, min_turn_deg: float = 10.0):
    """Random intrinsics, points around (0, 1.5) and three views, the third turned >= min_turn."""
    fx = rng.uniform(100.0, 800.0)
    u0 = rng.uniform(200.0, 400.0)
    pts = rng.uniform(-0.4, 0.4, (n, 2)) + [0.0, 1.5]
    turn = np.deg2rad(rng.uniform(min_turn_deg, 40.0)) * rng.choice([-1.0, 1.0])
    c3 = np.array([0.0, 1.5]) - 1.2 * np.array([-np.sin(turn), np.cos(turn)])
    poses = np.array([AUX[0], AUX[1], [c3[0], c3[1], turn]])
    poses[:, :2] += rng.normal(0.0, 0.05, (3, 2))
    u = np.array([project_pixels(pts, p, fx, u0)[0] for p in poses])
    return fx, u0, pts, poses, u


def wide_scene(rng: np.random.Generator, n: int = 30):
    """Points spread over most of the field of view (well-conditioned), fx = 150, u0 = 322."""
    fx, u0 = 150.0, 322.0
    pts = np.column_stack([rng.uniform(-1.5, 1.5, n), rng.uniform(1.5, 3.5, n)])
    poses = np.array([[0.0, -0.5, 0.0], [0.0, 0.0, 0.0], [0.6, 0.3, np.deg2rad(30.0)]])
    u = np.array([project_pixels(pts, p, fx, u0)[0] for p in poses])
    return fx, u0, pts, poses, u
