"""A one-row panoramic camera: the paper's 1D projection rendered into pixels (Sec. 4, Fig. 3a).

Sec. 4 models both cameras as 1D projections: a point is seen only through its bearing t. `StripCamera` is that
1D camera made into an image sensor: ``width`` pixels around the full circle, pixel c covering the bearings
[-pi + c D, -pi + (c + 1) D) with D = 2 pi / width (bearing positive to the right of the heading, as
`OmnidirectionalCamera`). Each marker is a 1D disc of its colour, of angular radius marker_radius / range
(at least ``min_radius`` px, as the 2D renderer keeps small discs visible), composited with its exact coverage of
each pixel (anti-aliasing), nearest last, on a black background. Noise: each marker's centre jitters by
``position_noise`` px and every pixel by ``intensity_noise`` (of full scale), both Gaussian.

The image is float32 in [0, 1], BGR per pixel, flattened pixel by pixel to (3 width,): what a pixel policy
(issue 16: "from pixels", no detector and no state estimate) sees. Everything is vectorized over N games.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pursuit_env.cameras.markers import MarkerPattern

DEFAULT_STRIP_WIDTH = 256
"""Pixels of the default strip: 1.41 deg each, the default pattern's 0.9 m spans 2 px at 15 m."""


@dataclass(frozen=True)
class StripCamera:
    """The one-row panoramic camera (module docstring); mounted at the pursuer's centre at the pattern's
    height, so that a marker's bearing is its top-view angle from the heading."""

    width: int = DEFAULT_STRIP_WIDTH
    min_radius: float = 0.5
    position_noise: float = 0.0
    intensity_noise: float = 0.0

    def __post_init__(self) -> None:
        w = self.width
        if isinstance(w, bool) or not isinstance(w, (int, np.integer)) or not 8 <= w <= 4096:
            raise ValueError(f"StripCamera.width must be an integer from 8 to 4096 pixels, got {w!r}")
        object.__setattr__(self, "width", int(w))
        for name in ("min_radius", "position_noise", "intensity_noise"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"StripCamera.{name} must be a non-negative number, got {v!r}")
        if self.min_radius <= 0:
            raise ValueError(f"StripCamera.min_radius must be positive (px), got {self.min_radius!r}")

    @property
    def pixel_angle(self) -> float:
        """Bearing span of one pixel, D = 2 pi / width (rad)."""
        return 2.0 * math.pi / self.width

    @property
    def is_noisy(self) -> bool:
        return self.position_noise > 0 or self.intensity_noise > 0

    def pixel_to_bearing(self, column: np.ndarray) -> np.ndarray:
        """Bearing (rad) of a (fractional) pixel coordinate; the centre of pixel c is c + 0.5."""
        return -math.pi + np.asarray(column, dtype=float) * self.pixel_angle

    def bearing_to_pixel(self, bearing: np.ndarray) -> np.ndarray:
        """Pixel coordinate in [0, width) of a bearing (rad), wrapped."""
        return np.mod(np.asarray(bearing, dtype=float) + math.pi, 2.0 * math.pi) / self.pixel_angle


def reduced_frame_markers(pattern: MarkerPattern, reduced_state: np.ndarray, body_heading: np.ndarray) -> np.ndarray:
    """Top-view positions (N, M, 2) of the markers of N evaders at ``reduced_state`` (N, 2) (Eq. 1: x right,
    y forward of the pursuer) with body headings ``body_heading`` (N,) relative to the pursuer's heading
    (`MarkerPattern.world_transform` with the pursuer facing +y)."""
    q = np.asarray(reduced_state, dtype=float)
    psi = np.asarray(body_heading, dtype=float)
    if q.ndim != 2 or q.shape[1] != 2 or psi.shape != (len(q),):
        raise ValueError(f"reduced_state must be (N, 2) and body_heading (N,), got {q.shape} and {psi.shape}")
    if not (np.isfinite(q).all() and np.isfinite(psi).all()):
        raise ValueError("reduced_state and body_heading must be finite")
    s, c = np.cos(psi)[:, None], -np.sin(psi)[:, None]  # sin and cos of the world heading psi + pi/2
    B = pattern.body_points
    out = np.empty((len(q), len(B), 2))
    out[..., 0] = q[:, :1] + B[:, 0] * s + B[:, 1] * c
    out[..., 1] = q[:, 1:] - B[:, 0] * c + B[:, 1] * s
    return out


def render_strip(
    strip: StripCamera,
    pattern: MarkerPattern,
    reduced_state: np.ndarray,
    body_heading: np.ndarray,
    rng: np.random.Generator | None = None,
    visible: np.ndarray | None = None,
) -> np.ndarray:
    """The strip images (N, 3 width) float32 in [0, 1] of N evaders (see `reduced_frame_markers` for the
    arguments); ``visible`` (N, M) bool hides markers (self-occlusion). Noise draws from ``rng``."""
    xy = reduced_frame_markers(pattern, reduced_state, body_heading)
    n, m = xy.shape[:2]
    W = strip.width
    dist = np.hypot(xy[..., 0], xy[..., 1])
    centre = strip.bearing_to_pixel(np.arctan2(xy[..., 0], xy[..., 1]))
    with np.errstate(divide="ignore"):
        radius = np.maximum(pattern.marker_radius / dist / strip.pixel_angle, strip.min_radius)
    if strip.is_noisy and rng is None:
        raise ValueError("render_strip: a noisy StripCamera needs an rng")
    if strip.position_noise > 0:
        centre = centre + rng.normal(0.0, strip.position_noise, centre.shape)
    show = np.ones((n, m), dtype=bool) if visible is None else np.asarray(visible, dtype=bool)
    if show.shape != (n, m):
        raise ValueError(f"visible must be a boolean mask of shape ({n}, {m}), got {show.shape}")
    colors = pattern.colors.astype(np.float32) / 255.0  # BGR, as the 2D images
    image = np.zeros((n, W, 3), dtype=np.float32)
    pixel_centres = np.arange(W) + 0.5
    order = np.argsort(-dist, axis=1, kind="stable")  # farthest first: nearer markers cover farther ones
    rows = np.arange(n)
    for k in range(m):
        i = order[:, k]
        c, r = centre[rows, i], radius[rows, i]
        d = np.mod(pixel_centres[None, :] - c[:, None] + 0.5 * W, W) - 0.5 * W  # wrapped offset, px
        cover = np.clip(np.minimum(d + 0.5, r[:, None]) - np.maximum(d - 0.5, -r[:, None]), 0.0, 1.0)
        cover *= show[rows, i][:, None]
        image += cover[..., None] * (colors[i][:, None, :] - image)
    if strip.intensity_noise > 0:
        image += rng.normal(0.0, strip.intensity_noise, image.shape).astype(np.float32)
        np.clip(image, 0.0, 1.0, out=image)
    return image.reshape(n, 3 * W)


__all__ = ["DEFAULT_STRIP_WIDTH", "StripCamera", "reduced_frame_markers", "render_strip"]
