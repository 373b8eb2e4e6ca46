"""Exact marker projections of many games at once: the "bearings" observation without rendering (Sec. 4).

The pursuer's camera sees the evader's markers along bearings t (Eq. 23 / Fig. 3: the 1D projection). These
functions project every marker of N evaders exactly through the camera model, as the "paper" sensing preset's
point features do for one game, so that the native vector env can hand a learning pursuer the bearings
observation (`spaces.bearings_observation`) at the cost of a few array operations instead of a render and a
detection per game. The geometry is the reduced frame of Eq. 1: the pursuer at the origin facing +y, so the
evader sits at its reduced state (x, y); its body heading is measured from the pursuer's heading.
"""

from __future__ import annotations

import math

import numpy as np

from pursuit_env.cameras.markers import MarkerPattern
from pursuit_env.cameras.models import Camera
from pursuit_env.cameras.strip import reduced_frame_markers
from pursuit_env.envs import spaces as sp

REDUCED_FRAME_POSE = np.array([0.0, 0.0, math.pi / 2])
"""The pursuer's pose in which world coordinates are the reduced frame's (x right, y forward; Eq. 1)."""


def marker_pixels(
    camera: Camera, pattern: MarkerPattern, reduced_state: np.ndarray, body_heading: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (N, M, 2) and visibility (N, M) of the M markers of N evaders at ``reduced_state`` (N, 2) with
    body headings ``body_heading`` (N,) relative to the pursuer's heading (rad, counter-clockwise).

    Visibility is the camera's (in front, inside the image, in the mirror's elevation range): no self-occlusion
    by the evader's body (the "ideal" and "paper" worlds have none)."""
    try:
        xy = reduced_frame_markers(pattern, reduced_state, body_heading)
    except ValueError as err:
        raise ValueError(f"marker_pixels: {err}") from None
    points = np.empty((*xy.shape[:2], 3))
    points[..., :2] = xy
    points[..., 2] = pattern.body_points[:, 2]
    pixels, visible = camera.project(camera.to_camera_frame(points, REDUCED_FRAME_POSE))
    return pixels, visible


def exact_bearings_observation(
    camera: Camera,
    pattern: MarkerPattern,
    reduced_state: np.ndarray,
    body_heading: np.ndarray,
    pixel_noise: float = 0.0,
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    """The bearings observations (N, 3M) float32 of `spaces.bearings_space` from exact projections, with
    isotropic Gaussian noise of ``pixel_noise`` px (standard deviation) on each visible marker's pixel."""
    if not (math.isfinite(pixel_noise) and pixel_noise >= 0.0):
        raise ValueError(f"pixel_noise must be a non-negative number of pixels, got {pixel_noise!r}")
    pixels, visible = marker_pixels(camera, pattern, reduced_state, body_heading)
    if pixel_noise > 0.0:
        if rng is None:
            raise ValueError("exact_bearings_observation: pixel_noise > 0 needs the env's rng")
        pixels = pixels + rng.normal(0.0, pixel_noise, pixels.shape)
    pixels = np.where(visible[..., None], pixels, np.nan)
    return sp.bearings_observation(camera, pixels)


__all__ = ["REDUCED_FRAME_POSE", "exact_bearings_observation", "marker_pixels"]
