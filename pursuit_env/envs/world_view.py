"""The rgb_array world view: a top-down picture of the game drawn with OpenCV (Fig. 1 / Fig. 7 style).

It shows the players (the DDR with its wheels and heading, the evader with its marker pattern), their
trails, the capture circle of radius l, the camera's field of view, optionally the partition of Theorem 1
in the pursuer's reduced frame (R_R tinted, the singular surfaces drawn), and the camera image as an inset.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable

import cv2
import numpy as np

from pursuit_env.cameras import Camera, MarkerPattern, OmnidirectionalCamera, PinholeCamera
from pursuit_env.game import kinematics as kin
from pursuit_env.game import partition
from pursuit_env.params import GameParams

FRAME_SIZE = 720
"""Side (px) of the square world view."""
MIN_HALF_EXTENT = 6.0
"""Smallest half side (m) of the shown square; it grows to keep both players in view."""
INSET_SCALE = 1.0 / 3.0
"""Size of the camera-image inset relative to the camera image."""

_SHIFT = 4
_ONE = 1 << _SHIFT
_BG = (250, 250, 250)
_GRID = (228, 228, 228)
_PURSUER = (30, 90, 200)
_EVADER = (200, 60, 40)
_CAPTURE = (220, 40, 40)
_FOV = (255, 236, 120)
_PARTITION = (90, 90, 90)
_ROTATE_TINT_BGR = (228, 222, 250)


class _View:
    """World (m) -> pixel mapping of a square view centred on `centre`."""

    def __init__(self, centre: np.ndarray, half_extent: float, size: int) -> None:
        self.centre = centre
        self.scale = 0.5 * size / half_extent
        self.size = size

    def px(self, points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, dtype=float)
        u = 0.5 * self.size + (p[..., 0] - self.centre[0]) * self.scale
        v = 0.5 * self.size - (p[..., 1] - self.centre[1]) * self.scale
        return np.stack([u, v], axis=-1)

    def fixed(self, points: np.ndarray) -> np.ndarray:
        """Pixel coordinates as cv2 fixed-point int32 (shift bits)."""
        return np.rint(np.clip(self.px(points), -1e5, 1e5) * _ONE).astype(np.int32)

    def world_of_pixels(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        x = self.centre[0] + (u - 0.5 * self.size) / self.scale
        y = self.centre[1] - (v - 0.5 * self.size) / self.scale
        return np.stack([x, y], axis=-1)


def _polyline(img: np.ndarray, view: _View, pts: np.ndarray, color: tuple[int, int, int], thickness: int = 1) -> None:
    if len(pts) < 2:
        return
    cv2.polylines(img, [view.fixed(pts).reshape(-1, 1, 2)], False, color, thickness, cv2.LINE_AA, _SHIFT)


def _circle(
    img: np.ndarray, view: _View, centre: Iterable[float], radius_m: float, color: tuple[int, int, int], thickness: int
) -> None:
    c = view.fixed(np.asarray(tuple(centre), dtype=float))
    r = max(int(round(radius_m * view.scale * _ONE)), _ONE)
    cv2.circle(img, (int(c[0]), int(c[1])), r, color, thickness, cv2.LINE_AA, _SHIFT)


def _mirrors(curve: np.ndarray) -> list[np.ndarray]:
    """The four mirror images (x -> +-x, y -> +-y) of a quadrant-1 curve of the partition."""
    return [curve * np.array([sx, sy]) for sx in (1.0, -1.0) for sy in (1.0, -1.0)]


@functools.lru_cache(maxsize=16)
def _partition_geometry(params: GameParams) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Region I as reduced-frame polygons (its four mirror images) and the singular surfaces' curves.

    Region I (quadrant 1) is bounded by the usable part from (0, l) to the BUP, the barrier up to the Lemma 1
    point, the TS back to (0, y_c) and the axis; R_S is Region I and the US, so everything else outside the
    capture circle is R_R. Computed once per parameter set.
    """
    up = partition.usable_part(params, 40)
    bs = partition.barrier_surface(params, 10)
    ts = partition.transition_surface(params, 80)[::-1]
    region_one = np.vstack([up, bs[1:], ts[1:], [[0.0, params.l]]])
    half = np.vstack([region_one, (region_one * [-1.0, 1.0])[::-1]])
    polygons = [half, half * [1.0, -1.0]]
    curves = [
        partition.transition_surface(params),
        partition.barrier_surface(params),
        partition.tributary_boundary(params),
    ]
    return polygons, [m for c in curves for m in _mirrors(c)]


def _draw_partition(img: np.ndarray, view: _View, params: GameParams, pose: np.ndarray, r_max: float) -> None:
    """Tint R_R and draw the singular surfaces (TS, BS, US, DS, tributary boundary) in the pursuer's frame.

    Polygon fills: the whole view is tinted as R_R, then Region I (four mirror images) and the capture disc
    are filled back with the background, so a frame costs well under a millisecond.
    """
    polygons, curves = _partition_geometry(params)
    tinted = img.copy()
    tinted[...] = _ROTATE_TINT_BGR
    for poly in polygons:
        cv2.fillPoly(tinted, [view.fixed(kin.reduced_to_world(pose, poly)).reshape(-1, 1, 2)], _BG, cv2.LINE_AA, _SHIFT)
    _circle(tinted, view, pose[:2], params.l, _BG, -1)
    cv2.addWeighted(tinted, 0.45, img, 0.55, 0.0, dst=img)
    lines = curves + [
        m
        for c in (partition.universal_surface(params, r_max), partition.dispersal_surface(params, r_max))
        for m in _mirrors(c)
    ]
    pts = [view.fixed(kin.reduced_to_world(pose, m)).reshape(-1, 1, 2) for m in lines]
    cv2.polylines(img, pts, False, _PARTITION, 1, cv2.LINE_AA, _SHIFT)


def _draw_fov(img: np.ndarray, view: _View, camera: Camera, pose: np.ndarray, reach: float) -> None:
    if isinstance(camera, OmnidirectionalCamera):
        return  # sees all around
    half = camera.half_fov if isinstance(camera, PinholeCamera) else math.pi / 3
    th = pose[2]
    origin = pose[:2] + camera.mount_offset * np.array([math.cos(th), math.sin(th)])
    # phi is measured to the right of the heading: world angle th - phi.
    angles = th - np.linspace(-half, half, 25)
    rim = origin + reach * np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    poly = view.fixed(np.vstack([origin, rim])).reshape(-1, 1, 2)
    overlay = img.copy()
    cv2.fillPoly(overlay, [poly], _FOV, cv2.LINE_AA, _SHIFT)
    cv2.addWeighted(overlay, 0.35, img, 0.65, 0.0, dst=img)
    _polyline(img, view, np.vstack([rim[0], origin, rim[-1]]), (200, 150, 20), 1)


def _draw_pursuer(img: np.ndarray, view: _View, params: GameParams, pose: np.ndarray) -> None:
    th = pose[2]
    fwd = np.array([math.cos(th), math.sin(th)])
    right = np.array([math.sin(th), -math.cos(th)])
    c = pose[:2]
    _circle(img, view, c, params.b, (210, 225, 250), -1)
    _circle(img, view, c, params.b, _PURSUER, 2)
    wheel = 0.35 * params.b
    for side in (-1.0, 1.0):  # left wheel u1 at -right, right wheel u2 at +right
        w = c + side * params.b * right
        _polyline(img, view, np.array([w - wheel * fwd, w + wheel * fwd]), (40, 40, 40), 5)
    _polyline(img, view, np.array([c, c + 1.6 * params.b * fwd]), _PURSUER, 3)


def _draw_evader(img: np.ndarray, view: _View, pattern: MarkerPattern, position: np.ndarray, heading: float) -> None:
    pts = pattern.world_points(float(position[0]), float(position[1]), float(heading))[:, :2]
    _circle(img, view, position, 0.6 * pattern.scale, (250, 220, 210), -1)
    outline = np.vstack([pts[[0, 3, 6]], pts[:1]])
    _polyline(img, view, outline, _EVADER, 2)
    for p, bgr in zip(pts, pattern.color_tuples, strict=True):
        _circle(img, view, p, max(pattern.marker_radius, 0.25 * pattern.scale / 3), bgr[::-1], -1)
    tip = position + 0.6 * pattern.scale * np.array([math.cos(heading), math.sin(heading)])
    _polyline(img, view, np.array([position, tip]), _EVADER, 1)


def _draw_inset(img: np.ndarray, camera_image: np.ndarray) -> None:
    h, w = camera_image.shape[:2]
    iw, ih = max(int(w * INSET_SCALE), 1), max(int(h * INSET_SCALE), 1)
    H, W = img.shape[:2]
    if iw + 12 > W or ih + 12 > H:
        return
    small = cv2.resize(camera_image, (iw, ih), interpolation=cv2.INTER_AREA)
    # Markers are a few px across: keep them visible after the down-scaling.
    small = np.maximum(small, cv2.resize(camera_image, (iw, ih), interpolation=cv2.INTER_NEAREST))
    x0, y0 = W - iw - 8, 8
    img[y0 : y0 + ih, x0 : x0 + iw] = small[:, :, ::-1]
    cv2.rectangle(img, (x0 - 1, y0 - 1), (x0 + iw, y0 + ih), (60, 60, 60), 1)
    cv2.putText(img, "camera", (x0 + 4, y0 + ih - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (230, 230, 230), 1, cv2.LINE_AA)


def render_world(
    *,
    params: GameParams,
    pursuer_pose: Iterable[float],
    evader_position: Iterable[float],
    evader_heading: float,
    pattern: MarkerPattern,
    camera: Camera,
    trail_pursuer: Iterable[tuple[float, float]] = (),
    trail_evader: Iterable[tuple[float, float]] = (),
    camera_image: np.ndarray | None = None,
    time: float = 0.0,
    region: str = "",
    captured: bool = False,
    render_partition: bool = True,
    size: int = FRAME_SIZE,
) -> np.ndarray:
    """Top-down RGB uint8 (size, size, 3) picture of one game state; a pure function of its arguments."""
    pose = np.asarray(tuple(pursuer_pose), dtype=float)
    e = np.asarray(tuple(evader_position), dtype=float)
    if pose.shape != (3,) or e.shape != (2,) or not (np.all(np.isfinite(pose)) and np.all(np.isfinite(e))):
        raise ValueError(f"render_world needs a finite pose (3,) and evader position (2,), got {pose}, {e}")
    distance = float(np.hypot(*(e - pose[:2])))
    half = max(MIN_HALF_EXTENT, 0.6 * distance + 2.0)
    view = _View(0.5 * (pose[:2] + e), half, size)
    img = np.empty((size, size, 3), np.uint8)
    img[...] = _BG
    if render_partition:
        _draw_partition(img, view, params, pose, 3.0 * half)
    # 1 m grid
    lo = view.world_of_pixels(np.array(0.0), np.array(float(size)))
    hi = view.world_of_pixels(np.array(float(size)), np.array(0.0))
    for gx in np.arange(math.ceil(lo[0]), math.floor(hi[0]) + 1):
        _polyline(img, view, np.array([[gx, lo[1]], [gx, hi[1]]]), _GRID, 1)
    for gy in np.arange(math.ceil(lo[1]), math.floor(hi[1]) + 1):
        _polyline(img, view, np.array([[lo[0], gy], [hi[0], gy]]), _GRID, 1)
    _draw_fov(img, view, camera, pose, 3.0 * half)
    tp = np.array(list(trail_pursuer), dtype=float).reshape(-1, 2)
    te = np.array(list(trail_evader), dtype=float).reshape(-1, 2)
    _polyline(img, view, tp, (120, 160, 230), 2)
    _polyline(img, view, te, (235, 150, 130), 2)
    _draw_pursuer(img, view, params, pose)
    _circle(img, view, pose[:2], params.l, _CAPTURE, 3 if captured else 2)  # over the body: l may equal b
    _draw_evader(img, view, pattern, e, float(evader_heading))
    legend = ["red: capture circle (l)", "yellow: camera field of view"]
    if render_partition:
        legend.append("lilac: R_R (rotate in place), else R_S")
    for i, line in enumerate(legend):
        cv2.putText(img, line, (10, 20 + 18 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (60, 60, 60), 1, cv2.LINE_AA)
    status = "CAPTURED" if captured else region
    text = f"t = {time:6.2f} s   r = {distance:5.2f} m   {status}"
    cv2.putText(img, text, (10, size - 14), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (20, 20, 20), 1, cv2.LINE_AA)
    if camera_image is not None:
        _draw_inset(img, camera_image)
    return img
