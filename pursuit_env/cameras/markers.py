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

Colours are 9 fully saturated hues 40 deg apart, so that blur against the dark background (a scaling of
the colour) keeps each marker's hue; neighbours along the perimeter differ by 160 deg.

Self-occlusion (Sec. 5: the target "can be occluded by the evader's body"). The body is the solid the
markers sit on (`body_solids`): for one target the triangular prism whose vertical edges carry the vertex
markers and whose side faces carry the others, from a marker radius below the lowest marker to a marker
radius above the highest. `visible_markers` says which markers a camera sees (pursuit_env.cameras.body);
`render_markers(..., visible=...)` draws only those. Nothing hides markers unless the caller asks: by
default every marker in the image is drawn, as the paper assumes (at least 7 points stay visible).

Several targets (Sec. 5: "copies of this target symmetrically around the center of the evader's body").
`MarkerPattern.ring(k)` places k copies of the target around the body centre, copy j at 2 pi j / k
counter-clockwise (seen from above) from forward, each turned to face outward: its back face (the side
opposite the apex, which carries markers 3-6) faces away from the centre and its apex (marker 0) points at
it. The copies are joined by a central hub, a regular 2k-gon prism over the same heights with a face centred
on each copy's direction; each copy's apex edge touches the middle of that face. The hub's inradius h sets
the gap between neighbouring copies: their apexes are `TARGET_GAP * scale` apart (a third of a side, the
markers' spacing along an edge), so h = TARGET_GAP * scale / (2 sin(pi / k)), and each copy's centroid is
`mount_radius` = h + scale / sqrt(3) from the centre. Why this arrangement and not apexes outward (the
back faces glued to the hub) or copies without a hub: measured in docs/occlusion.md.

Telling the targets apart: every marker of every copy has its own hue. Copy j's 9 markers use the single
target's 9 hues offset by j * 40 / k deg, so the 9k hues are `hue_spacing` = 40 / k deg apart and copy 0
keeps the single target's colours. `MarkerDetector.from_pattern` sets its hue tolerance to at most
0.3 x hue_spacing (12 deg for k = 1, as before), under half the spacing, so each marker and its target
are identified by colour alone (and, for k > 1, seeds each marker's pixel gate robustly: blends of two
discs can take a third marker's hue in a dense palette; pursuit_env.vision.detection).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np

from pursuit_env.cameras.body import BodySurface, ConvexPrism, camera_center_world
from pursuit_env.cameras.models import Camera, OmnidirectionalCamera, PinholeCamera

N_MARKERS = 9
"""Markers per target."""
MAX_TARGETS = 4
"""Most copies of the target (`MarkerPattern.targets`): 9 x 4 = 36 hues 10 deg apart, the detector's
tolerance then 3 deg, about 2 steps of cv2's 8-bit hue."""
RECOMMENDED_TARGETS = 4
"""Copies of the target in `MarkerPattern.recommended_ring`, chosen by the measurement of docs/occlusion.md."""
TARGET_GAP = 1.0 / 3.0
"""Gap between neighbouring copies' back vertices, in units of `scale` (the markers' spacing on an edge)."""
_HUE_STEP = 4  # perimeter neighbour k+1 gets hue index +4 (160 deg away); gcd(4, 9) = 1
_LEVELS = (0, 2, 3, 1, 0, 3, 2, 1, 3)  # height level (0..3) of each perimeter point, see _unit_points
_HEIGHT_SPAN = 0.75  # height span of the markers for scale 1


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
    z = (np.array(_LEVELS, dtype=float) / 3.0 - 0.5) * _HEIGHT_SPAN
    return np.column_stack((xy, z))


def marker_hues() -> np.ndarray:
    """Hue (deg) of each marker's colour, in marker order (the single target)."""
    return (np.arange(N_MARKERS) * _HUE_STEP % N_MARKERS) * (360.0 / N_MARKERS)


def _colors_of_hues(hues: np.ndarray) -> np.ndarray:
    hsv = np.zeros((len(hues), 1, 3), np.uint8)
    hsv[:, 0, 0] = np.round(hues * 256.0 / 360.0).astype(np.uint8)
    hsv[:, 0, 1:] = 255
    return cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR_FULL)[:, 0, :]


def _marker_colors() -> np.ndarray:
    return _colors_of_hues(marker_hues())


def hub_inradius(targets: int, scale: float) -> float:
    """Inradius (m) of the hub joining `targets` >= 2 copies: neighbouring apexes `TARGET_GAP * scale` apart."""
    return TARGET_GAP * scale / (2.0 * math.sin(math.pi / targets))


@dataclass(frozen=True)
class MarkerPattern:
    """Visual target(s) on the evader (body frame: x right, y forward along psi_b, z up).

    Attributes:
        scale: side of the top-view triangle (m), i.e. the pattern's width across. The default 0.9 m (a
            robot-sized evader; the DDR itself is 2 m across) is what the visual pursuer's 1 % median range
            error at 0.5 px takes (docs/visual.md); 0.6 m gives about 1.1 %.
        center_height: height of the pattern's mid-level above the ground (m).
        marker_radius: physical radius of each disc marker (m); sets its image size.
        targets: copies of the target around the body centre (1, the paper's single target, to
            `MAX_TARGETS`; module docstring, docs/occlusion.md). Markers are numbered target by target:
            marker 9 j + i is marker i of copy j.
    """

    scale: float = 0.9
    center_height: float = 0.5
    marker_radius: float = 0.02
    targets: int = 1

    def __post_init__(self) -> None:
        for name in ("scale", "center_height", "marker_radius"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"MarkerPattern.{name} must be a finite real number, got {value!r}")
            if name != "center_height" and value <= 0:
                raise ValueError(f"MarkerPattern.{name} must be positive, got {value!r}")
        k = self.targets
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= MAX_TARGETS:
            raise ValueError(
                f"MarkerPattern.targets must be an integer from 1 to {MAX_TARGETS} (9 k hues at least 10 deg "
                f"apart), got {k!r}"
            )
        object.__setattr__(self, "targets", int(k))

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

    @classmethod
    def ring(cls, targets: int, *, body_radius: float | None = None, **kwargs: float) -> MarkerPattern:
        """`targets` copies of the target placed symmetrically around the body centre, each facing outward,
        joined by a hub (Sec. 5's remedy; module docstring). ``ring(1)`` is ``MarkerPattern()``, the paper's.

        With `body_radius` (m), `scale` is chosen so that the body's `body_radius` is that (every length of
        the body is proportional to `scale`); give one or the other."""
        if body_radius is None:
            return cls(targets=targets, **kwargs)
        if "scale" in kwargs:
            raise ValueError("MarkerPattern.ring: give scale or body_radius, not both")
        if isinstance(body_radius, bool) or not isinstance(body_radius, (int, float)) or not body_radius > 0:
            raise ValueError(f"MarkerPattern.ring: body_radius must be a positive number (m), got {body_radius!r}")
        if not math.isfinite(body_radius):
            raise ValueError(f"MarkerPattern.ring: body_radius must be finite, got {body_radius!r}")
        unit = cls(targets=targets, scale=1.0, **kwargs).body_radius
        return cls(targets=targets, scale=body_radius / unit, **kwargs)

    @classmethod
    def recommended_ring(cls) -> MarkerPattern:
        """The several-target preset measured best in docs/occlusion.md: `RECOMMENDED_TARGETS` copies on a
        body as wide as the single default target (``body_radius`` = ``MarkerPattern().body_radius``)."""
        return cls.ring(RECOMMENDED_TARGETS, body_radius=cls().body_radius)

    @property
    def n_markers(self) -> int:
        return N_MARKERS * self.targets

    @cached_property
    def target_of(self) -> np.ndarray:
        """Target (copy) index (N,) of each marker (read-only)."""
        t = np.repeat(np.arange(self.targets), N_MARKERS)
        t.flags.writeable = False
        return t

    @property
    def hub_inradius(self) -> float:
        """Inradius (m) of the hub, the distance from the body centre to each copy's apex (0 for one target)."""
        return 0.0 if self.targets == 1 else hub_inradius(self.targets, self.scale)

    @property
    def mount_radius(self) -> float:
        """Distance (m) from the body centre to each copy's centroid (0 for a single target)."""
        return 0.0 if self.targets == 1 else self.hub_inradius + self.scale / math.sqrt(3.0)

    @property
    def target_angles(self) -> np.ndarray:
        """Angle (rad, counter-clockwise from forward, seen from above) at which each copy sits: 2 pi j / k."""
        return 2.0 * math.pi * np.arange(self.targets) / self.targets

    @property
    def hue_spacing(self) -> float:
        """Hue difference (deg) between the closest two of the pattern's 9 k colours: 40 / k."""
        return 360.0 / self.n_markers

    def _copy_maps(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """(R, t) per copy: its points are ``single-target points @ R + t`` (row vectors; xy only). Copy j is
        the target turned by a_j + pi (apex towards the centre) and moved `mount_radius` along a_j."""
        maps = []
        for a in self.target_angles.tolist():
            c, s = math.cos(a), math.sin(a)
            R = -np.array([[c, s], [-s, c]])  # counter-clockwise by a + pi, for row vectors
            maps.append((R, self.mount_radius * np.array([-s, c])))
        return maps

    @cached_property
    def body_points(self) -> np.ndarray:
        """Marker positions (N, 3) in the body frame, z measured from the ground (read-only)."""
        pts = _unit_points() * self.scale
        pts[:, 2] += self.center_height
        if self.targets > 1:
            copies = []
            for R, t in self._copy_maps():
                q = pts.copy()
                q[:, :2] = pts[:, :2] @ R + t
                copies.append(q)
            pts = np.vstack(copies)
        pts.flags.writeable = False
        return pts

    @cached_property
    def hues(self) -> np.ndarray:
        """Hue (deg) of each marker's colour: the single target's, offset by 40 j / k for copy j (read-only)."""
        h = (marker_hues()[None, :] + self.hue_spacing * np.arange(self.targets)[:, None]).ravel()
        h.flags.writeable = False
        return h

    @cached_property
    def colors(self) -> np.ndarray:
        """BGR uint8 colour (N, 3) of each marker (read-only)."""
        c = _marker_colors() if self.targets == 1 else _colors_of_hues(self.hues)
        c.flags.writeable = False
        return c

    @cached_property
    def color_tuples(self) -> tuple[tuple[int, int, int], ...]:
        """Colours as Python int tuples, as cv2 drawing calls want them."""
        return tuple(tuple(int(x) for x in c) for c in self.colors)

    @cached_property
    def body_solids_local(self) -> tuple[ConvexPrism, ...]:
        """The body in its own frame: one triangular prism per copy (in copy order), then, for k >= 2, the
        hub (module docstring). All span a marker radius beyond the markers' heights."""
        half = 0.5 * _HEIGHT_SPAN * self.scale + self.marker_radius
        z0, z1 = self.center_height - half, self.center_height + half
        B = self.body_points
        # the apex (V0), then V2, then V1: counter-clockwise seen from above (the copies are rotations)
        prisms = [ConvexPrism(B[[9 * j, 9 * j + 6, 9 * j + 3], :2], z0, z1) for j in range(self.targets)]
        if self.targets > 1:
            m = 2 * self.targets  # faces centred at a_j (a copy's apex) and a_j + pi / k (between copies)
            theta = math.pi / m + 2.0 * math.pi * np.arange(m) / m  # vertex angles, counter-clockwise from +y
            r = self.hub_inradius / math.cos(math.pi / m)
            prisms.append(ConvexPrism(np.column_stack((-r * np.sin(theta), r * np.cos(theta))), z0, z1))
        return tuple(prisms)

    @cached_property
    def surface(self) -> BodySurface:
        """The markers on the body, in the body frame (pursuit_env.cameras.body.BodySurface)."""
        return BodySurface(self.body_points, self.body_solids_local)

    @property
    def body_radius(self) -> float:
        """Largest top-view distance (m) from the body centre to its surface (the copies' outer vertices)."""
        return float(max(np.max(np.linalg.norm(s.vertices, axis=1)) for s in self.body_solids_local))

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

    def body_solids(self, xe: float, ye: float, psi_b: float) -> tuple[ConvexPrism, ...]:
        """The body's solids in the world for an evader at (xe, ye) with body heading psi_b."""
        M, t = self.world_transform(xe, ye, psi_b)
        return tuple(s.transformed(M, t) for s in self.body_solids_local)

    def visible_markers(
        self,
        camera: Camera,
        pursuer_pose: np.ndarray,
        evader_position: np.ndarray,
        evader_heading: float,
        *,
        min_cos: float = 0.0,
    ) -> np.ndarray:
        """Mask (N,) of the markers not hidden by the evader's body from `camera` on a pursuer at
        (xp, yp, theta) (rules (a) and (b) of pursuit_env.cameras.body; the image bounds are not applied
        here: `render_markers` ANDs the mask with them). Pass it as ``render_markers(..., visible=mask)``."""
        try:
            xe, ye = (float(v) for v in evader_position)
        except (TypeError, ValueError):
            raise ValueError(f"evader_position must be (xe, ye), got {evader_position!r}") from None
        M, t = self.world_transform(xe, ye, float(evader_heading))
        if isinstance(camera, (PinholeCamera, OmnidirectionalCamera)) and min_cos == 0.0:
            # the project's own camera models return a rotation (tested): skip the checks, once per frame
            Mc, tc = camera.camera_frame_transform(pursuer_pose)
            centre = (-tc @ Mc.T - t) @ M.T
            if all(math.isfinite(c) for c in centre.tolist()):
                return self.surface._visible(centre, 0.0)
        centre = (camera_center_world(camera, pursuer_pose) - t) @ M.T  # world -> body frame
        return self.surface.visible_from(centre, min_cos=min_cos)
