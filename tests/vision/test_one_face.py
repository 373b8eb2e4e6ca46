"""Why docs/occlusion.md counts "4 markers not all on one face": a face's markers are collinear in the top view.

The 1D trifocal tensor of points on one line is degenerate (pursuit_env/cameras/markers.py: a flat panel
gives only 4 equations); the constrained estimator still runs on 4 collinear points but is ill-conditioned.
Here the 4 markers of one face of the default target (a line of 0.9 m) against 4 markers on two faces
(3 of one face and the opposite vertex), both seen by C3 from 1-5 m with 1 mrad bearing noise.
"""

from __future__ import annotations

import numpy as np

from pursuit_env.cameras import MarkerPattern
from pursuit_env.vision.trifocal import bearings_from_points, estimate_pose_constrained, points_from_bearings
from tests.vision.trifocal.synthetic import D_E, D_I, random_c3, truth, views


def _errors(markers: list[int], n: int = 400, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    xy = MarkerPattern().body_points[markers, :2]
    out = []
    for _ in range(n):
        a = rng.uniform(-np.pi, np.pi)  # the target turned at random, centred on the evader (0, d_e)
        c, s = np.cos(a), np.sin(a)
        X = xy @ np.array([[c, s], [-s, c]]) + [0.0, D_E]
        pose = random_c3(rng, omni=True)
        u, v, w = views(X, pose, omni=True)
        w = points_from_bearings(bearings_from_points(w) + rng.normal(0.0, 1e-3, len(w)))
        q = estimate_pose_constrained(u, v, w, D_I)
        out.append(np.linalg.norm(q.evader_position(D_E) - truth(pose)) / np.linalg.norm(truth(pose)))
    return np.array(out)


def test_four_markers_of_one_face_are_ill_conditioned():
    flat = _errors([0, 1, 2, 3])  # face V0V1: the apex, two thirds, V1
    spread = _errors([0, 1, 2, 6])  # three of that face and V2
    print(
        f"\nrange error, median / 90th percentile: one face {np.median(flat):.4f} / {np.percentile(flat, 90):.4f}, "
        f"two faces {np.median(spread):.4f} / {np.percentile(spread, 90):.4f}"
    )
    assert np.median(flat) > 2.0 * np.median(spread)
    assert np.percentile(flat, 90) > 3.0 * np.percentile(spread, 90)
