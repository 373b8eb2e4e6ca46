"""The measured recipe of extra views for self-calibrating a conventional camera (Algorithm 1, step 3).

Where to take the views that the method of Faugeras, Quan & Sturm (2000) and the bundle adjustment of
:mod:`.bundle` need, given the auxiliary views C1, C2 of Sec. 4.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "recommended_third_views",
]


# --------------------------------------------------------------------------------------------------
# Recipe (Algorithm 1, step 3)
# --------------------------------------------------------------------------------------------------


def recommended_third_views(
    d_e: float,
    d_i: float,
    *,
    pattern_radius: float = 0.3,
    half_fov: float = np.deg2rad(64.0),
    margin: float = np.deg2rad(5.0),
    max_turn: float = np.deg2rad(45.0),
) -> np.ndarray:
    """Extra views for self-calibrating a conventional camera (Algorithm 1, step 3), measured recipe.

    Measured by ``scripts/calibration_study.py`` (docs/calibration.md) for a 640 px camera with
    fx ~ 150 px and an evader pattern 0.3-0.6 m across: the three-view cubic of Faugeras et al.
    (2000) with C1, C2 and any one more view is hopeless (the pattern spans ~70 px; median fx
    error ~100 % at 0.25-1 px noise, and even bundle adjustment of three such views has a
    Cramer-Rao bound above 100 %). Extra views on an orbit do not fix it. What works:

    * Do not move: at C2 (``d_e`` straight in front of the evader) turn the camera IN PLACE (DDR
      wheels opposite, camera on the axle) to ``+-t2/2`` and ``+-t2``, and at C1 (``d_e + d_i``)
      to ``+-t1``, with ``t = min(max_turn, half_fov - margin - atan(r / (d - r)))`` at each
      distance ``d`` (``r = pattern_radius``): every marker stays in view and the pattern reaches
      the image side, where the perspective tells ``fx`` apart (36 and 45 deg for d_e = d_i = 1).
    * Start from the in-place homography ``K R K^-1`` (fixed points ``u0 +- i fx``,
      :func:`calibrate_from_rotation`) and bundle-adjust all eight views, views ordered C1, C2,
      then these six, with ``known_poses={0: C1, 1: C2}`` and
      ``shared_centres=[[1, 2, 3, 4, 5], [0, 6, 7]]`` (:func:`refine_calibration`).
      Measured at 0.5 px noise: median fx error below 1 % (see docs/calibration.md).

    Returns:
        (6, 3) poses ``(x, y, phi)`` in the C2 frame (phi CCW from +y, the paper's phi_3):
        C2 turned ``+t2/2, -t2/2, +t2, -t2``, then C1 = ``(0, -d_i)`` turned ``+t1, -t1``.

    Raises:
        ValueError: non-positive distances, or the pattern cannot stay in view with a 10 deg turn.
    """
    for name, value in (("d_e", d_e), ("d_i", d_i), ("pattern_radius", pattern_radius)):
        if not np.isfinite(value) or value <= 0:
            raise ValueError(f"{name} must be positive and finite, got {value!r}")
    if d_e <= pattern_radius:
        raise ValueError(f"d_e = {d_e} must exceed pattern_radius = {pattern_radius} (camera inside)")

    def turn(d: float) -> float:
        return float(min(max_turn, half_fov - margin - np.arctan(pattern_radius / (d - pattern_radius))))

    t2, t1 = turn(d_e), turn(d_e + d_i)
    if t2 < np.deg2rad(10.0):
        raise ValueError(
            f"the pattern (radius {pattern_radius} m at d_e = {d_e} m) leaves no room to turn at least"
            " 10 deg inside the field of view: take the views from farther away"
        )
    return np.array(
        [[0.0, 0.0, t2 / 2], [0.0, 0.0, -t2 / 2], [0.0, 0.0, t2], [0.0, 0.0, -t2], [0.0, -d_i, t1], [0.0, -d_i, -t1]]
    )
