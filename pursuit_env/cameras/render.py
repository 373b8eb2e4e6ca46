"""Synthetic pursuer camera images of the evader's marker pattern (the images I_3 of Algorithm 1).

Each visible marker is a filled anti-aliased disc drawn with sub-pixel accuracy (cv2.circle with `shift`)
on a black background, nearest last (painter's order), so the intensity-weighted centroid of a disc is its
projected centre to a few hundredths of a pixel. Only the markers are drawn, for speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from pursuit_env.cameras.markers import MarkerPattern
from pursuit_env.cameras.models import Camera

MIN_RADIUS_PX = 2.0
"""Smallest disc radius (px). Below 2.5 px cv2 draws a diamond, whose centroid is as exact, and the
smaller size keeps far markers apart (fewer overlaps, which dominate the centroid error)."""
MAX_RADIUS_PX = 8.0
"""Largest disc radius (px), so that close markers do not swamp each other."""
BACKGROUND = 0
"""Background intensity (all channels): black, so that blur only scales a marker's colour."""

_SHIFT = 8  # fractional bits of the cv2 drawing coordinates (1/256 px)
_ONE = float(1 << _SHIFT)
_COORD_LIMIT = 1.0e5  # px; keeps wildly noisy centres inside cv2's int range


@dataclass(frozen=True)
class ImageNoise:
    """Image imperfections, drawn from the rng passed to render_markers.

    Attributes:
        pixel_std: std (px) of Gaussian noise added to each marker centre before drawing.
        blur_sigma: std (px) of a Gaussian blur of the drawn markers (0: none).
        drop_probability: probability that a visible marker is missing from the frame.
    """

    pixel_std: float = 0.0
    blur_sigma: float = 0.0
    drop_probability: float = 0.0

    def __post_init__(self) -> None:
        for name in ("pixel_std", "blur_sigma", "drop_probability"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"ImageNoise.{name} must be a finite real number, got {value!r}")
            if value < 0:
                raise ValueError(f"ImageNoise.{name} must be non-negative, got {value!r}")
        if self.drop_probability > 1:
            raise ValueError(f"ImageNoise.drop_probability must be at most 1, got {self.drop_probability!r}")

    @property
    def is_null(self) -> bool:
        """True when the noise changes nothing (and needs no rng)."""
        return self.pixel_std == 0 and self.blur_sigma == 0 and self.drop_probability == 0


def marker_radii_px(camera: Camera, pattern: MarkerPattern, points_cam: np.ndarray) -> np.ndarray:
    """Image radius (px) of each marker: its physical radius times the local scale, clipped."""
    return np.clip(pattern.marker_radius * camera.pixel_scale(points_cam), MIN_RADIUS_PX, MAX_RADIUS_PX)


def render_markers(
    camera: Camera,
    pattern: MarkerPattern,
    pursuer_pose: np.ndarray,
    evader_position: np.ndarray,
    evader_heading: float,
    *,
    noise: ImageNoise | None = None,
    rng: np.random.Generator | None = None,
    out: np.ndarray | None = None,
    visible: np.ndarray | None = None,
) -> np.ndarray:
    """Render the markers seen by `camera` on a pursuer at (xp, yp, theta): a uint8 (H, W, 3) BGR image.

    The evader is at `evader_position` (xe, ye) with body heading `evader_heading` (psi_b). With `noise`,
    the rng draws, in this order and for every marker whether visible or not, N x 2 centre offsets
    (if pixel_std > 0) and N uniforms for the drops (if drop_probability > 0), so the same seed gives the
    same image bit for bit. A fresh array is returned unless `out` (overwritten) is given. `visible`, a
    boolean mask (N,), draws only those markers (ANDed with the in-image mask; e.g. the self-occlusion mask
    `pattern.visible_markers(...)`); None draws every marker in the image.
    """
    H, W = camera.height, camera.width
    if out is None:
        img = np.zeros((H, W, 3), np.uint8)
    else:
        _check_frame(out, H, W)
        out.fill(BACKGROUND)
        img = out
    _draw_markers(img, camera, pattern, pursuer_pose, evader_position, evader_heading, noise, rng, visible)
    return img


def _check_frame(out: np.ndarray, H: int, W: int) -> None:
    if not isinstance(out, np.ndarray) or out.shape != (H, W, 3) or out.dtype != np.uint8:
        raise ValueError(f"out must be a uint8 array of shape {(H, W, 3)}, got {getattr(out, 'shape', out)}")
    if not out.flags.c_contiguous:
        raise ValueError("out must be C-contiguous")


class FrameBuffer:
    """A camera's frame buffer: one image rendered into again and again, as a video stream is captured.

    ``render`` clears only the box the previous frame drew (everywhere else the image is still background),
    then draws the new frame: the same pixels as ``render_markers`` on a fresh image, without writing
    the whole 640x480x3 frame every time. The returned array *is* the buffer, overwritten by the next call
    (copy it to keep it); for the pursuer's control loop, which reads each frame once.
    """

    def __init__(self, camera: Camera) -> None:
        self.camera = camera
        self.image = np.full((camera.height, camera.width, 3), BACKGROUND, np.uint8)
        self._box: tuple[int, int, int, int] | None = None

    def render(
        self,
        pattern: MarkerPattern,
        pursuer_pose: np.ndarray,
        evader_position: np.ndarray,
        evader_heading: float,
        *,
        noise: ImageNoise | None = None,
        rng: np.random.Generator | None = None,
        visible: np.ndarray | None = None,
    ) -> np.ndarray:
        """``render_markers`` into the buffer; returns the buffer."""
        if self._box is not None:
            x0, y0, x1, y1 = self._box
            self.image[y0:y1, x0:x1] = BACKGROUND
            self._box = None
        self._box = _draw_markers(
            self.image, self.camera, pattern, pursuer_pose, evader_position, evader_heading, noise, rng, visible
        )
        return self.image


def _draw_markers(
    img: np.ndarray,
    camera: Camera,
    pattern: MarkerPattern,
    pursuer_pose: np.ndarray,
    evader_position: np.ndarray,
    evader_heading: float,
    noise: ImageNoise | None,
    rng: np.random.Generator | None,
    visible: np.ndarray | None = None,
) -> tuple[int, int, int, int] | None:
    """Draw the markers on a background image; the pixel box (x0, y0, x1, y1) it may have touched, or None."""
    H, W = camera.height, camera.width
    if len(evader_position) != 2:
        raise ValueError(f"evader_position must be (xe, ye), got {evader_position!r}")
    # body -> world -> camera as one rigid map: Pc = B @ (Me Mc) + (te Mc + tc)
    Me, te = pattern.world_transform(float(evader_position[0]), float(evader_position[1]), float(evader_heading))
    Mc, tc = camera.camera_frame_transform(pursuer_pose)
    Pc = pattern.body_points @ (Me @ Mc) + (te @ Mc + tc)
    pixels, in_image = camera.project(Pc)
    if visible is None:
        visible = in_image
    else:  # the caller's mask (e.g. self-occlusion), one per marker
        mask = np.asarray(visible)
        if mask.dtype != np.bool_ or mask.shape != (len(Pc),):
            raise ValueError(
                f"visible must be a boolean mask of shape ({len(Pc)},) (one per marker), got {mask.dtype} {mask.shape}"
            )
        visible = in_image & mask
    radii = marker_radii_px(camera, pattern, Pc)

    blur = 0.0
    if noise is not None and not noise.is_null:
        if rng is None:
            raise ValueError("render_markers needs an rng when noise is given")
        n = len(Pc)
        if noise.pixel_std > 0:
            pixels = pixels + rng.normal(0.0, noise.pixel_std, (n, 2))
        if noise.drop_probability > 0:
            visible = visible & (rng.random(n) >= noise.drop_probability)
        blur = noise.blur_sigma

    idx = np.flatnonzero(visible)
    if idx.size == 0:
        return None
    dist2 = np.einsum("ij,ij->i", Pc[idx], Pc[idx])
    order = idx[np.argsort(-dist2, kind="stable")]  # farthest first: nearer markers cover farther ones
    centres = np.rint(np.clip(pixels[order], -_COORD_LIMIT, _COORD_LIMIT) * _ONE).astype(np.int64).tolist()
    rads = np.rint(radii[order] * _ONE).astype(np.int64).tolist()
    colors = pattern.color_tuples
    for k, (cu, cv), r in zip(order.tolist(), centres, rads, strict=True):
        cv2.circle(img, (cu, cv), r, colors[k], -1, cv2.LINE_AA, _SHIFT)

    # every disc (anti-aliased rim included) and its blur lie within pad of its centre
    pad = MAX_RADIUS_PX + 2.0 + math.ceil(3.0 * blur)
    (lx, ly), (hx, hy) = pixels[order].min(axis=0).tolist(), pixels[order].max(axis=0).tolist()
    x0, y0 = min(max(int(lx - pad), 0), W), min(max(int(ly - pad), 0), H)
    x1, y1 = max(min(int(math.ceil(hx + pad)) + 1, W), 0), max(min(int(math.ceil(hy + pad)) + 1, H), 0)
    if x1 <= x0 or y1 <= y0:
        return None
    if blur > 0:
        roi = img[y0:y1, x0:x1]
        roi[...] = cv2.GaussianBlur(roi, (0, 0), blur)
    return x0, y0, x1, y1


@dataclass(frozen=True)
class MarkerSensor:
    """The pursuer's camera with the evader's marker pattern: the `ImageSensor` of `simulate`."""

    camera: Camera
    pattern: MarkerPattern = MarkerPattern()
    noise: ImageNoise | None = None

    def render(
        self,
        pursuer_pose: np.ndarray,
        evader_position: np.ndarray,
        evader_heading: float,
        rng: np.random.Generator | None,
    ) -> np.ndarray:
        """A fresh uint8 (H, W, 3) BGR image of the markers (Sec. 4); noise draws from rng."""
        return render_markers(
            self.camera, self.pattern, pursuer_pose, evader_position, evader_heading, noise=self.noise, rng=rng
        )
