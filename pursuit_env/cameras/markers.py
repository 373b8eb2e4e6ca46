"""The evader's visual target: coloured point markers fixed in its body frame (Sec. 4, Sec. 6.2).

The paper used a triangle of points. Here 9 markers sit on the edges of an equilateral triangle (top view)
at 4 heights, i.e. on the vertices and edges of a triangular prism. Top-view positions are distinct and not
collinear, which the 1D trifocal tensor needs:

* A flat panel (all markers in one vertical plane) is degenerate. Its top-view points lie on one line,
  parametrized by s in P^1, and each 1D view maps that line to its image by a 1D homography, so
  u = H1 s, v = H2 s, w = H3 s. The trilinear constraint sum T_ijk u_i v_j w_k is then a cubic form in s:
  however many points there are, they give only 4 independent equations for the tensor's 7 degrees of
  freedom (Eq. 24).
* Heights matter only to the image: the 4 points on each triangle edge have distinct heights, so
  markers lined up along the line of sight (the edge seen end-on) stay apart in the image.

No self-occlusion is modelled: like the paper (Sec. 5), we assume the points stay visible.
Colours are 9 fully saturated hues 40 deg apart, so that blur against the dark background (a scaling of
the colour) keeps each marker's hue; neighbours along the perimeter differ by 160 deg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np

N_MARKERS = 9
_HUE_STEP = 4  # perimeter neighbour k+1 gets hue index +4 (160 deg away); gcd(4, 9) = 1
_LEVELS = (0, 2, 3, 1, 0, 3, 2, 1, 3)  # height level (0..3) of each perimeter point, see _unit_points


def _unit_points() -> np.ndarray:
    """Body-frame markers for scale 1: triangle side 1, height span 0.75, centred on the origin.

    Perimeter order V0, two thirds-points, V1, two, V2, two; V0 = apex forward (+y). The 4 points on each
    edge (2 vertices, 2 thirds) use 4 distinct height levels.
    """
    R = 1.0 / math.sqrt(3.0)
    angles = np.radians([0.0, 120.0, 240.0])  # from +y, clockwise (to the right)
    V = np.stack((R * np.sin(angles), R * np.cos(angles)), axis=-1)
    pts = []
    for k in range(3):
        a, b = V[k], V[(k + 1) % 3]
        pts += [a, a + (b - a) / 3.0, a + 2.0 * (b - a) / 3.0]
    xy = np.array(pts)
    z = (np.array(_LEVELS, dtype=float) / 3.0 - 0.5) * 0.75
    return np.column_stack((xy, z))


def marker_hues() -> np.ndarray:
    """Hue (deg) of each marker's colour, in marker order."""
    return (np.arange(N_MARKERS) * _HUE_STEP % N_MARKERS) * (360.0 / N_MARKERS)


def _marker_colors() -> np.ndarray:
    hsv = np.zeros((N_MARKERS, 1, 3), np.uint8)
    hsv[:, 0, 0] = np.round(marker_hues() * 256.0 / 360.0).astype(np.uint8)
    hsv[:, 0, 1:] = 255
    return cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR_FULL)[:, 0, :]


@dataclass(frozen=True)
class MarkerPattern:
    """Visual target on the evader (body frame: x right, y forward along psi_b, z up).

    Attributes:
        scale: side of the top-view triangle (m), i.e. the pattern's width across. The default 0.9 m (a
            robot-sized evader; the DDR itself is 2 m across) is what the visual pursuer's 1 % median range
            error at 0.5 px takes (docs/visual.md); 0.6 m gives about 1.1 %.
        center_height: height of the pattern's mid-level above the ground (m).
        marker_radius: physical radius of each disc marker (m); sets its image size.
    """

    scale: float = 0.9
    center_height: float = 0.5
    marker_radius: float = 0.02

    def __post_init__(self) -> None:
        for name in ("scale", "center_height", "marker_radius"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"MarkerPattern.{name} must be a finite real number, got {value!r}")
            if name != "center_height" and value <= 0:
                raise ValueError(f"MarkerPattern.{name} must be positive, got {value!r}")

    @classmethod
    def small(cls) -> MarkerPattern:
        """0.3 m across."""
        return cls(scale=0.3, marker_radius=0.012)

    @classmethod
    def large(cls) -> MarkerPattern:
        """0.6 m across."""
        return cls(scale=0.6, marker_radius=0.02)

    @classmethod
    def robot(cls) -> MarkerPattern:
        """0.9 m across (the default)."""
        return cls(scale=0.9, marker_radius=0.02)

    @property
    def n_markers(self) -> int:
        return N_MARKERS

    @cached_property
    def body_points(self) -> np.ndarray:
        """Marker positions (N, 3) in the body frame, z measured from the ground (read-only)."""
        pts = _unit_points() * self.scale
        pts[:, 2] += self.center_height
        pts.flags.writeable = False
        return pts

    @cached_property
    def colors(self) -> np.ndarray:
        """BGR uint8 colour (N, 3) of each marker (read-only)."""
        c = _marker_colors()
        c.flags.writeable = False
        return c

    @cached_property
    def color_tuples(self) -> tuple[tuple[int, int, int], ...]:
        """Colours as Python int tuples, as cv2 drawing calls want them."""
        return tuple(tuple(int(x) for x in c) for c in self.colors)

    def world_transform(self, xe: float, ye: float, psi_b: float) -> tuple[np.ndarray, np.ndarray]:
        """(M, t) with ``world_points(xe, ye, psi_b) = body_points @ M + t`` (the evader's rigid motion):
        body x (right) maps to (sin psi, -cos psi), body y (forward) to (cos psi, sin psi)."""
        if not (math.isfinite(xe) and math.isfinite(ye) and math.isfinite(psi_b)):
            raise ValueError(f"evader pose must be finite, got xe={xe!r}, ye={ye!r}, psi_b={psi_b!r}")
        c, s = math.cos(psi_b), math.sin(psi_b)
        return np.array([[s, -c, 0.0], [c, s, 0.0], [0.0, 0.0, 1.0]]), np.array([xe, ye, 0.0])

    def world_points(self, xe: float, ye: float, psi_b: float) -> np.ndarray:
        """World positions (N, 3) of the markers for an evader at (xe, ye) with body heading psi_b."""
        M, t = self.world_transform(xe, ye, psi_b)
        return self.body_points @ M + t
