"""Marker detection, identification and tracking in the pursuer's images (Algorithm 1, steps 4 and 9).

Markers are identified by hue: on the renderer's black background anti-aliasing and blur only scale a
marker's colour, which keeps its hue. A marker's position is the intensity-weighted (V = max channel)
centroid of its pixels, accurate to a few hundredths of a pixel for an unoccluded disc. Only pixels
within twice the blob's effective radius of its brightest core count, so that stray pixels of the same
hue (where the fringes of two other markers' discs blend) do not pull it.

Against distractors (blobs of the markers' own colours in a realistic scene, docs/realistic.md) colour alone
cannot identify a marker: `detect_candidates` and `CandidateTracker` return, per colour class, the several
heaviest separated blobs (connected components of the class's pixels, each with its gated centroid), and the
pattern fit (`pursuit_env.vision.pattern_pose.robust_pattern_fit`) chooses among them by geometric consistency.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import cv2
import numpy as np

from pursuit_env.cameras.markers import MarkerPattern
from pursuit_env.cameras.models import Camera
from pursuit_env.cameras.render import MAX_RADIUS_PX

HUE_TOLERANCE_FRACTION = 0.3
"""`MarkerDetector.from_pattern`'s hue tolerance as a fraction of the pattern's hue spacing (12 / 40)."""
_GRAY_IMPLIED_VALUE = 5  # cv2's grey of (B, G, R) is >= 1 once max(B, G, R) >= 5 (its smallest weight, B's: 0.114)
_GATE_FACTOR = 1.3  # gate radius = 1.3 * effective radius + 1.5 px: a disc's anti-aliased rim, a blob's tail
_SUPERSET_SATURATION = 128  # from this min_saturation on, `_gate_superset` prefilters the region


def _default_colors() -> tuple[tuple[int, int, int], ...]:
    return MarkerPattern().color_tuples


@dataclass(frozen=True)
class MarkerDetector:
    """Colour code book and thresholds for identifying markers.

    Attributes:
        colors: BGR colour of each marker, in marker order; hues at least 2*hue_tolerance apart.
        min_value: smallest max-channel value of a marker pixel (darker pixels are background/fringe).
        min_saturation: smallest HSV saturation (0-255) of a marker pixel; blends of far hues fall below.
        hue_tolerance: largest hue difference (deg) between a pixel and its marker's colour.
        min_weight: smallest summed V of a marker's pixels for it to count as detected (about 3 full px).
        gate_radius: cap (px) on the radius around a marker's core within which its pixels count.
        robust_seed: seed each marker's gate at the weighted median of its bright pixels instead of the mean
            of its brightest ones. Needed for dense palettes (several targets, `from_pattern` sets it), where
            a bright blend of two discs can take a third marker's hue; off by default, the single target's
            40 deg spacing leaves blends between the classes.
    """

    colors: tuple[tuple[int, int, int], ...] = field(default_factory=_default_colors)
    min_value: int = 12
    min_saturation: int = 128
    hue_tolerance: float = 12.0
    min_weight: float = 3.0 * 255.0
    gate_radius: float = MAX_RADIUS_PX + 4.0
    robust_seed: bool = False

    def __post_init__(self) -> None:
        cols = np.asarray(self.colors)
        if cols.ndim != 2 or cols.shape[1] != 3 or len(cols) == 0 or np.any((cols < 0) | (cols > 255)):
            raise ValueError(
                f"MarkerDetector.colors must be a non-empty list of BGR triples, got {self.colors!r}"
            )
        if not 0 < self.min_value <= 255 or not 0 <= self.min_saturation <= 255:
            raise ValueError(
                f"MarkerDetector.min_value must be in (0, 255] and min_saturation in [0, 255], "
                f"got {self.min_value!r}, {self.min_saturation!r}"
            )
        if not 0 < self.hue_tolerance < 180:
            raise ValueError(
                f"MarkerDetector.hue_tolerance must be in (0, 180) deg, got {self.hue_tolerance!r}"
            )
        if not self.min_weight > 0 or not self.gate_radius > 0:
            raise ValueError(
                f"MarkerDetector.min_weight and gate_radius must be positive, "
                f"got {self.min_weight!r}, {self.gate_radius!r}"
            )
        if not isinstance(self.robust_seed, (bool, np.bool_)):
            raise ValueError(f"MarkerDetector.robust_seed must be a bool, got {self.robust_seed!r}")
        hues = self.hues
        d = np.abs((hues[:, None] - hues[None, :] + 180.0) % 360.0 - 180.0)
        np.fill_diagonal(d, 360.0)
        if np.any(d < 2.0 * self.hue_tolerance):
            raise ValueError("MarkerDetector.colors have hues closer than 2*hue_tolerance: ambiguous")

    @classmethod
    def from_pattern(cls, pattern: MarkerPattern, **kwargs: float | bool) -> MarkerDetector:
        """Detector for the colours of `pattern` (every marker of every target, in marker order).

        Unless given, `hue_tolerance` is ``min(12, HUE_TOLERANCE_FRACTION x pattern.hue_spacing)``: 12 deg for
        the single target (40 deg apart), 6 / 4 / 3 deg for 2 / 3 / 4 copies (20 / 13.3 / 10 deg apart;
        docs/occlusion.md), under half the spacing even after cv2 rounds the hues to 1.4 deg steps; and
        `robust_seed` is on for several targets."""
        if "hue_tolerance" not in kwargs:
            kwargs["hue_tolerance"] = min(12.0, HUE_TOLERANCE_FRACTION * pattern.hue_spacing)
        kwargs.setdefault("robust_seed", pattern.targets > 1)
        return cls(colors=pattern.color_tuples, **kwargs)

    @property
    def n_markers(self) -> int:
        return len(self.colors)

    @cached_property
    def hues(self) -> np.ndarray:
        """Hue (deg) of each marker colour."""
        bgr = np.asarray(self.colors, np.uint8).reshape(-1, 1, 3)
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV_FULL)[:, 0, 0].astype(float) * (360.0 / 256.0)

    @cached_property
    def hue_lut(self) -> np.ndarray:
        """Marker index of each 8-bit hue (cv2 *_FULL scale, 256 per turn), -1 for none."""
        h = np.arange(256) * (360.0 / 256.0)
        d = np.abs((h[:, None] - self.hues[None, :] + 180.0) % 360.0 - 180.0)
        lut = np.argmin(d, axis=1)
        lut[np.min(d, axis=1) > self.hue_tolerance] = -1
        return lut.astype(np.intp)

    @cached_property
    def class_lut(self) -> np.ndarray:
        """Marker index of each (hue, saturation) pair of 8-bit HSV_FULL, -1 for none (hue_lut gated by
        min_saturation)."""
        lut = np.repeat(self.hue_lut[:, None], 256, axis=1)
        lut[:, : self.min_saturation] = -1
        return lut


def _check_image(image: np.ndarray) -> None:
    if not isinstance(image, np.ndarray) or image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"image must be a uint8 (H, W, 3) array, got {getattr(image, 'shape', type(image))}")


def _detect_region(
    image: np.ndarray, detector: MarkerDetector, x0: int, y0: int, x1: int, y1: int
) -> tuple[np.ndarray, np.ndarray]:
    """Centroids (K, 2) (NaN where absent) and summed V (K,) of the markers inside [x0, x1) x [y0, y1)."""
    K = detector.n_markers
    roi = image[y0:y1, x0:x1]
    if detector.min_value >= _GRAY_IMPLIED_VALUE and _mostly_lit(roi):
        # A textured region (a realistic scene): the saturation / value gates on the whole region first (cv2), as
        # `candidates._candidate_region` does, so the per-pixel path sees only the coloured pixels (a full
        # realistic frame 15 -> 0.7 ms). The same pixels in the same (row-major) order as the non-zero-grey path
        # below, which a max channel >= 5 implies; on a black background that path, which sees only the markers'
        # pixels, is ~10 % faster per frame, so a sparse sample of the region chooses.
        gated = _gate(roi, detector)  # its few pixels under the saturation gate fail class_lut's below
        if gated is None:
            return np.full((K, 2), np.nan), np.zeros(K)
        _, xy, _, hsv = gated
    else:
        nz = cv2.findNonZero(cv2.cvtColor(roi, cv2.COLOR_BGR2GRAY))
        if nz is None:
            return np.full((K, 2), np.nan), np.zeros(K)
        xy = nz.reshape(-1, 2)
        hsv = cv2.cvtColor(roi[xy[:, 1], xy[:, 0]][:, None], cv2.COLOR_BGR2HSV_FULL)[:, 0]
    label = detector.class_lut[hsv[:, 0], hsv[:, 1]]
    keep = np.flatnonzero((label >= 0) & (hsv[:, 2] >= detector.min_value))
    if keep.size == 0:
        return np.full((K, 2), np.nan), np.zeros(K)
    label = label[keep]
    w = hsv[keep, 2].astype(np.float64)
    x = xy[keep, 0] + float(x0)
    y = xy[keep, 1] + float(y0)
    # Seed: mean position of each marker's brightest pixels (the disc's core), which blends never reach.
    peak = np.zeros(K)
    np.maximum.at(peak, label, w)
    core = w == peak[label]
    if detector.robust_seed:
        # Dense palettes: a blend of two discs that share a full channel (e.g. hues 60 and 120 deg) is as
        # bright as a core and can carry a third marker's hue; the weighted median of the pixels of at least
        # half the peak value lies in the disc (the larger set) wherever such a streak is.
        bright = w >= 0.5 * peak[label]
        sx = _weighted_median(label[bright], w[bright], x[bright], K)
        sy = _weighted_median(label[bright], w[bright], y[bright], K)
    else:
        lc = label[core]
        n_core = np.bincount(lc, minlength=K)
        n_core[n_core == 0] = 1
        sx = np.bincount(lc, x[core], K) / n_core
        sy = np.bincount(lc, y[core], K) / n_core
    # Effective radius sqrt(W/(pi*peak)): r for a flat disc, sqrt(2)*sigma for a Gaussian blob.
    peak[peak == 0] = 1.0
    W = np.bincount(label, w, K)
    gate = np.minimum(_GATE_FACTOR * np.sqrt(W / (np.pi * peak)) + 1.5, detector.gate_radius)
    near = (x - sx[label]) ** 2 + (y - sy[label]) ** 2 <= gate[label] ** 2
    if not near.all():  # stray pixels of some marker's hue: drop them (the common case keeps all)
        label, w, x, y = label[near], w[near], x[near], y[near]
        W = np.bincount(label, w, K)
    found = W >= detector.min_weight
    W1 = np.where(found, W, np.nan)  # NaN centroids for markers not found
    out = np.empty((K, 2))
    out[:, 0] = np.bincount(label, w * x, K) / W1
    out[:, 1] = np.bincount(label, w * y, K) / W1
    return out, np.where(found, W, 0.0)


def gated_pixels(roi: np.ndarray, detector: MarkerDetector) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The region's pixels that pass the detector's saturation and value gates, found on the whole region in cv2:
    their (x, y) (N, 2) in region coordinates, row-major, their flat indices into the region (N,) and their HSV_FULL
    values (N, 3); None for none."""
    gated = _gate(roi, detector)
    if gated is None:
        return None
    _, xy, lin, hsv = gated
    passes = hsv[:, 1] >= detector.min_saturation
    if not passes.all():
        if not passes.any():
            return None
        xy, lin, hsv = xy[passes], lin[passes], hsv[passes]
    return xy, lin, hsv


def _gate(
    roi: np.ndarray, detector: MarkerDetector
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """The gates for callers that classify the pixels with `MarkerDetector.class_lut`: the mask of the region (uint8
    0 / 255, writable) and, as `gated_pixels`, its pixels' (x, y), flat indices and HSV_FULL values. From a
    `min_saturation` of `_SUPERSET_SATURATION` on, the mask is `_gate_superset`'s: every gated pixel and a few that
    fail the saturation gate only, which class_lut rejects."""
    roi = np.ascontiguousarray(roi)  # cv2 runs row by row on a strided view: the copy costs less than it saves
    if detector.min_saturation < _SUPERSET_SATURATION:
        hsv_roi = cv2.cvtColor(roi, cv2.COLOR_BGR2HSV_FULL)
        mask = cv2.inRange(hsv_roi, (0, detector.min_saturation, detector.min_value), (255, 255, 255))
    else:
        mask = _gate_superset(roi, detector.min_value)
    nz = cv2.findNonZero(mask)
    if nz is None:
        return None
    xy = nz.reshape(-1, 2)
    lin = xy[:, 1] * roi.shape[1] + xy[:, 0]
    if detector.min_saturation < _SUPERSET_SATURATION:
        return mask, xy, lin, hsv_roi.reshape(-1, 3).take(lin, axis=0)
    # the HSV of those pixels only: cv2's HSV of a pixel does not depend on its neighbours (tested)
    return mask, xy, lin, cv2.cvtColor(roi.reshape(-1, 3).take(lin, axis=0)[:, None], cv2.COLOR_BGR2HSV_FULL)[:, 0]


def _gate_superset(roi: np.ndarray, min_value: int) -> np.ndarray:
    """Mask (uint8 0 / 255) of a contiguous BGR region's pixels of max >= 2 min and max >= min_value, computed as
    max - min >= max(min, min_value - min): a superset of those of HSV_FULL saturation >= 128 (cv2's implies
    max >= 2 min) and V >= min_value, beside which it holds only colours of max = 2 min (saturation 127; every
    colour checked in the tests). No hue, whose division the region's HSV computes for every pixel."""
    # In planes of our own, in place: cv2's split into planes it allocates takes a full frame 1.4 ms, into these 0.08
    b, g, r = cv2.split(roi, [np.empty(roi.shape[:2], np.uint8) for _ in range(3)])
    v = cv2.max(b, g)
    cv2.max(v, r, v)
    cv2.min(b, g, b)
    cv2.min(b, r, b)
    cv2.subtract(v, b, g)
    cv2.subtract(min_value, b, r)  # saturates at 0
    cv2.max(r, b, r)
    return cv2.compare(g, r, cv2.CMP_GE, r)


def _mostly_lit(roi: np.ndarray) -> bool:
    """Whether most pixels of a sparse grid (every 8th row and column) over the region are not black."""
    sample = roi[::8, ::8]
    n = sample.shape[0] * sample.shape[1]
    # the channels' OR: numpy's any over a length-3 axis is eight times slower
    return n > 0 and 2 * np.count_nonzero(sample[..., 0] | sample[..., 1] | sample[..., 2]) > n


def _weighted_median(label: np.ndarray, w: np.ndarray, v: np.ndarray, K: int) -> np.ndarray:
    """Per label (K,), the weighted median of the values v (the lower one at a tie; 0 for labels absent)."""
    order = np.lexsort((v, label))
    lab, cum, vs = label[order], np.cumsum(w[order]), v[order]
    if lab.size == 0:
        return np.zeros(K)
    start = np.searchsorted(lab, np.arange(K))
    total = np.bincount(lab, w[order], K)
    before = np.concatenate(([0.0], cum))[start]
    idx = np.minimum(np.searchsorted(cum, before + 0.5 * total), lab.size - 1)
    return np.where(total > 0, vs[idx], 0.0)


def _content_box(image: np.ndarray) -> tuple[int, int, int, int] | None:
    """Bounding box (x0, y0, x1, y1) of the non-black pixels, None for a black image.

    Row and column maxima are fast contiguous reductions, far cheaper than per-pixel work on the whole
    frame; the renderer draws only the markers, so the box is the pattern's.
    """
    H, W = image.shape[:2]
    if image[0].any() and image[-1].any() and image[:, 0].any() and image[:, -1].any():
        return 0, 0, W, H  # lit on all four borders (a realistic scene's background): the frame, without the scan
    flat = (
        image.reshape(H, W * 3) if image.flags.c_contiguous else np.ascontiguousarray(image).reshape(H, W * 3)
    )
    rows = np.flatnonzero(flat.max(axis=1))
    if rows.size == 0:
        return None
    y0, y1 = int(rows[0]), int(rows[-1]) + 1
    cols = np.flatnonzero(flat[y0:y1].max(axis=0))
    return int(cols[0]) // 3, y0, int(cols[-1]) // 3 + 1, y1


def _full_search(image: np.ndarray, detector: MarkerDetector) -> np.ndarray:
    box = _content_box(image)
    if box is None:
        return np.full((detector.n_markers, 2), np.nan)
    return _detect_region(image, detector, *box)[0]


def detect_markers(
    image: np.ndarray, detector: MarkerDetector | None = None, *, roi: tuple[int, int, int, int] | None = None
) -> np.ndarray:
    """Sub-pixel centroid (K, 2) of each marker, identified by colour; NaN rows for missing markers.

    Searches the whole image (the bounding box of its non-black pixels), or `roi` = (x0, y0, x1, y1)
    (pixel bounds, end exclusive).
    """
    _check_image(image)
    det = detector if detector is not None else _DEFAULT_DETECTOR
    if roi is None:
        return _full_search(image, det)
    H, W = image.shape[:2]
    x0, y0, x1, y1 = (int(v) for v in roi)
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, W), min(y1, H)
    if x1 <= x0 or y1 <= y0:
        raise ValueError(f"roi {roi!r} does not overlap the {W}x{H} image")
    return _detect_region(image, det, x0, y0, x1, y1)[0]


_DEFAULT_DETECTOR = MarkerDetector()


def check_tracking_options(search_radius: float, max_coast: int, redetect_interval: int) -> tuple[float, int, int]:
    """A tracker's window radius (px, > 0), coasting frames (>= 0) and re-detection interval (>= 1), checked."""
    if not (math.isfinite(search_radius) and search_radius > 0):
        raise ValueError(f"search_radius must be positive, got {search_radius!r}")
    if int(max_coast) != max_coast or max_coast < 0:
        raise ValueError(f"max_coast must be a non-negative integer, got {max_coast!r}")
    if int(redetect_interval) != redetect_interval or redetect_interval < 1:
        raise ValueError(f"redetect_interval must be a positive integer, got {redetect_interval!r}")
    return float(search_radius), int(max_coast), int(redetect_interval)


class MarkerTracker:
    """Tracks the markers from frame to frame (Algorithm 1, step 9 "track").

    Each frame is searched in one window: the bounding box of the markers' predicted positions (last
    position plus last displacement) grown by `search_radius` (times 1 + frames since seen) and the disc
    size. A full-image search runs on the first frame, when a marker seen in the previous frame is lost,
    and every `redetect_interval` frames while some marker is missing.
    """

    def __init__(
        self,
        detector: MarkerDetector | None = None,
        *,
        search_radius: float = 16.0,
        max_coast: int = 5,
        redetect_interval: int = 10,
    ) -> None:
        self.detector = detector if detector is not None else _DEFAULT_DETECTOR
        self.search_radius, self.max_coast, self.redetect_interval = check_tracking_options(
            search_radius, max_coast, redetect_interval
        )
        self.reset()

    def reset(self) -> None:
        """Forget all tracks; the next update searches the full image."""
        K = self.detector.n_markers
        self._last = np.full((K, 2), np.nan)  # last detected position
        self._velocity = np.zeros((K, 2))  # displacement per frame between the last two detections
        self._age = np.full(K, np.iinfo(np.int64).max // 2)  # frames since last detection (0: previous)
        self._since_full = 0
        self._all_fresh = False  # every marker found in the previous frame (age 0 for all)
        self.n_frames = 0
        self.n_full_searches = 0

    @property
    def positions(self) -> np.ndarray:
        """Last detected position of each marker (NaN if never seen)."""
        return self._last.copy()

    def _window(self, shape: tuple[int, ...]) -> tuple[int, int, int, int] | None:
        # Python floats over the K markers (numpy calls on K-vectors cost more), the same IEEE operations.
        last, velocity = self._last.tolist(), self._velocity.tolist()
        if self._all_fresh:  # every marker seen in the previous frame (the common case): one step ahead
            px = [p[0] + d[0] for p, d in zip(last, velocity, strict=True)]
            py = [p[1] + d[1] for p, d in zip(last, velocity, strict=True)]
            grow = self.search_radius + self.detector.gate_radius
            lx, ly, hx, hy = min(px) - grow, min(py) - grow, max(px) + grow, max(py) + grow
        else:
            ages = self._age.tolist()
            live = [k for k, age in enumerate(ages) if age <= self.max_coast]
            if not live:
                return None
            lo_x, lo_y, hi_x, hi_y = [], [], [], []
            for k in live:
                step = ages[k] + 1
                grow = self.search_radius * step + self.detector.gate_radius
                x, y = last[k][0] + velocity[k][0] * step, last[k][1] + velocity[k][1] * step
                lo_x.append(x - grow)
                lo_y.append(y - grow)
                hi_x.append(x + grow)
                hi_y.append(y + grow)
            lx, ly, hx, hy = min(lo_x), min(lo_y), max(hi_x), max(hi_y)
        H, W = shape[:2]
        x0, y0 = max(int(lx), 0), max(int(ly), 0)
        x1, y1 = min(math.ceil(hx) + 1, W), min(math.ceil(hy) + 1, H)
        if x1 <= x0 or y1 <= y0:
            return None
        return x0, y0, x1, y1

    def update(self, image: np.ndarray) -> np.ndarray:
        """Marker centroids (K, 2) in this frame, NaN rows for markers not found."""
        _check_image(image)
        det = self.detector
        window = self._window(image.shape)
        full = window is None
        if not full:
            pos, _ = _detect_region(image, det, *window)
            missing = np.isnan(pos[:, 0])
            if missing.any() and (
                np.any(missing & (self._age == 0)) or self._since_full >= self.redetect_interval
            ):
                full = True
            elif self._all_fresh and not missing.any():  # all seen again: plain bookkeeping
                self._velocity = pos - self._last
                self._last = pos.copy()
                self._since_full += 1
                self.n_frames += 1
                return pos
        if full:
            pos = _full_search(image, det)
            self._since_full = 0
            self.n_full_searches += 1
        else:
            self._since_full += 1
        found = ~np.isnan(pos[:, 0])
        consecutive = found & (self._age == 0)
        self._velocity[consecutive] = pos[consecutive] - self._last[consecutive]
        self._velocity[found & ~consecutive] = 0.0
        self._last[found] = pos[found]
        self._age[found] = 0
        self._age[~found] += 1
        self._all_fresh = bool(found.all())
        self.n_frames += 1
        return pos


def pixels_to_bearings(camera: Camera, pixels: np.ndarray) -> np.ndarray:
    """Bearings (rad, positive to the right) of detected centroids (K, 2) for either camera; NaN stays NaN.

    Pinhole: t = atan((u - u0)/fx) (Eq. 23); omnidirectional: t = atan2(u - u0, -(v - v0)).
    """
    return camera.pixel_to_bearing(pixels)
