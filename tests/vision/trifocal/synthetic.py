"""Synthetic geometry shared by the trifocal tests: marker patterns, views C1, C2, C3 and the truth."""

from __future__ import annotations

import math

import numpy as np

from pursuit_env.vision.trifocal import Pose, bearings_from_points, points_from_bearings, points_from_pixels, project

D_E, D_I = 1.0, 1.0
FX, U0 = 150.0, 320.0
HALF_FOV = math.atan(320.0 / 150.0)
C1, C2 = Pose(0.0, 0.0, D_I), Pose(0.0, 0.0, 0.0)


def random_pattern(rng: np.random.Generator, n: int = 10, size: float = 0.5) -> np.ndarray:
    """n markers with depth in a size x size square around the evader (0, d_e) (C2 frame)."""
    return rng.uniform(-size / 2, size / 2, (n, 2)) + [0.0, D_E]


def random_c3(rng: np.random.Generator, omni: bool) -> Pose:
    """C3 1-5 m from the evader in any direction; facing it (+-0.5 rad) or any heading (omni)."""
    r, a = rng.uniform(1.0, 5.0), rng.uniform(-np.pi, np.pi)
    x, y = r * math.sin(a), D_E + r * math.cos(a)
    heading = math.atan2(x, D_E - y) + (rng.uniform(-np.pi, np.pi) if omni else rng.uniform(-0.5, 0.5))
    return Pose.from_center(x, y, heading)


def views(X: np.ndarray, pose: Pose, omni: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """1D points of X in C1, C2, C3, built the way a camera would: bearings or pixels (Eq. 23)."""
    out = []
    for p in (C1, C2, pose):
        t = bearings_from_points(project(X, p.phi3, p.tx3, p.ty3))
        if omni:
            out.append(points_from_bearings(t))
        else:
            assert np.all(np.abs(t) < HALF_FOV)
            out.append(points_from_pixels(U0 + FX * np.tan(t), FX, U0))
    return tuple(out)


def truth(pose: Pose) -> np.ndarray:
    """The evader centre (0, d_e) seen from C3: R(phi3) (0, d_e) + t3."""
    return project(np.array([[0.0, D_E]]), pose.phi3, pose.tx3, pose.ty3)[0]
