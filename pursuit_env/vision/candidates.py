"""Several candidate blobs per marker colour, for the identification by geometric consistency (docs/realistic.md,
"Distractor rejection"): `detect_candidates` and the windowed `CandidateTracker`. A blob is one colour class's
pixels within one connected component of the classified pixels, with `detection`'s gated centroid; with one
candidate per colour on a black background they are `detect_markers`' centroids, bit for bit (Sec. 4, Algorithm 1,
steps 4 and 9, among distractors)."""

from __future__ import annotations

import math
from typing import NamedTuple

import cv2
import numpy as np

from pursuit_env.vision.detection import (
    _DEFAULT_DETECTOR,
    _GATE_FACTOR,
    MarkerDetector,
    _check_image,
    _gate,
    _weighted_median,
    check_tracking_options,
)

DEFAULT_CANDIDATES_PER_MARKER = 6
"""Blobs kept per colour class by `detect_candidates`: the realistic scene's omnidirectional view shows all 16
distractors of its layout, ~1.8 per class of the 9 (docs/realistic.md), so six leave the marker's own blob in
all but the rarest crowds."""


class MarkerCandidates(NamedTuple):
    """Blobs of the markers' colours in one frame, sorted by class then by decreasing weight.

    marker: class (marker index) of each blob (M,); pixels: its gated intensity-weighted centroid (M, 2);
    weight: its summed V (M,); radius: its effective radius sqrt(weight / (pi peak)) in px (M,).
    """

    marker: np.ndarray
    pixels: np.ndarray
    weight: np.ndarray
    radius: np.ndarray

    @property
    def n(self) -> int:
        return len(self.marker)

    def best_per_marker(self, n_markers: int) -> np.ndarray:
        """Centroid (n_markers, 2) of each class's heaviest blob, NaN for classes without one (the
        single-candidate detector's answer when the heaviest blob is its brightest)."""
        out = np.full((n_markers, 2), np.nan)
        if self.n:
            first = np.ones(self.n, dtype=bool)
            first[1:] = self.marker[1:] != self.marker[:-1]
            out[self.marker[first]] = self.pixels[first]
        return out


def _no_candidates() -> MarkerCandidates:
    return MarkerCandidates(np.zeros(0, np.intp), np.zeros((0, 2)), np.zeros(0), np.zeros(0))


def _candidate_region(
    image: np.ndarray, detector: MarkerDetector, x0: int, y0: int, x1: int, y1: int, per_marker: int
) -> MarkerCandidates:
    """`MarkerCandidates` inside [x0, x1) x [y0, y1): up to ``per_marker`` blobs per class.

    A blob is one class's pixels within one 8-connected component of all the classified pixels. Its centroid
    is computed as `_detect_region` computes a class's: seeded at its brightest core (or, with ``robust_seed``,
    at the weighted median of its bright pixels), gated at 1.3 effective radii + 1.5 px.
    """
    # The saturation / value gates first, on the whole region (cv2): on a textured background the per-pixel
    # path below then sees only the few coloured pixels (the same pixels as _detect_region's, in the same order).
    gated = _gate(image[y0:y1, x0:x1], detector)
    if gated is None:
        return _no_candidates()
    mask, xy, lin, hsv = gated
    label = detector.class_lut[hsv[:, 0], hsv[:, 1]]
    if label.min() < 0:  # pixels of no marker's hue or (`_gate`'s few others) too pale: out of the components too
        keep = label >= 0
        mask.reshape(-1)[lin[~keep]] = 0
        xy, hsv, label = xy[keep], hsv[keep], label[keep]
        if label.size == 0:
            return _no_candidates()
    K = detector.n_markers
    xs, ys = xy[:, 0], xy[:, 1]
    # The components in the pixels' bounding box (a third of a tracking window) from even offsets: cv2 labels in
    # 2 x 2 blocks, so the same blocks in the same order give the window's labels, numbering included (tested).
    bx, by = int(xs.min()) & ~1, int(ys[0]) & ~1
    box = mask[by : int(ys[-1]) + 1, bx : int(xs.max()) + 1]
    n_comp, comp = cv2.connectedComponents(box, connectivity=8, ltype=cv2.CV_32S)
    # A blob is a (component, class) pair, binned by key = component * K + class: the bins in increasing key are
    # the pairs in np.unique's order; empty bins stay empty (peak 1, weight 0) and are never found.
    B = n_comp * K
    bw = box.shape[1]
    group = comp.reshape(-1).take(ys * bw + (xs - (by * bw + bx))) * K + label  # (ys - by) * bw + xs - bx: in the box
    w = hsv[:, 2].astype(np.float64)
    x = xs + float(x0)
    y = ys + float(y0)
    peak = np.ones(B)  # a gated pixel's V >= min_value >= 1: the occupied bins' peaks are their pixels'
    np.maximum.at(peak, group, w)
    if detector.robust_seed:
        bright = w >= 0.5 * peak[group]
        sx = _weighted_median(group[bright], w[bright], x[bright], B)
        sy = _weighted_median(group[bright], w[bright], y[bright], B)
    else:
        core = w == peak[group]
        gc = group[core]
        n_core = np.maximum(np.bincount(gc, minlength=B), 1)
        sx = np.bincount(gc, x[core], B) / n_core
        sy = np.bincount(gc, y[core], B) / n_core
    W = np.bincount(group, w, B)
    gate = np.minimum(_GATE_FACTOR * np.sqrt(W / (np.pi * peak)) + 1.5, detector.gate_radius)
    near = (x - sx[group]) ** 2 + (y - sy[group]) ** 2 <= gate[group] ** 2
    if not near.all():
        group, w, x, y = group[near], w[near], x[near], y[near]
        W = np.bincount(group, w, B)
    found = np.flatnonzero(W >= detector.min_weight)
    if found.size == 0:
        return _no_candidates()
    marker = found % K
    order = np.lexsort((-W[found], marker))  # by class, then by decreasing weight
    blob, marker = found[order], marker[order]
    if per_marker < len(blob) and np.bincount(marker).max() > per_marker:
        keep = np.arange(len(blob)) - np.searchsorted(marker, marker, side="left") < per_marker
        blob, marker = blob[keep], marker[keep]
    Wf = W[blob]
    px = np.column_stack((np.bincount(group, w * x, B)[blob], np.bincount(group, w * y, B)[blob])) / Wf[:, None]
    radius = np.sqrt(Wf / (np.pi * peak[blob]))
    return MarkerCandidates(marker, px, Wf, radius)


def _check_per_marker(per_marker: int) -> int:
    if isinstance(per_marker, (bool, np.bool_)) or int(per_marker) != per_marker or per_marker < 1:
        raise ValueError(f"per_marker must be a positive integer, got {per_marker!r}")
    return int(per_marker)


def detect_candidates(
    image: np.ndarray,
    detector: MarkerDetector | None = None,
    *,
    per_marker: int = DEFAULT_CANDIDATES_PER_MARKER,
    roi: tuple[int, int, int, int] | None = None,
) -> MarkerCandidates:
    """Up to ``per_marker`` candidate blobs per marker colour (`MarkerCandidates`), heaviest first, in the
    whole image or in ``roi`` = (x0, y0, x1, y1) (end exclusive). Colour says which marker a blob could be;
    which blob *is* the marker is left to the pattern's geometry (`pattern_pose.robust_pattern_fit`)."""
    _check_image(image)
    det = detector if detector is not None else _DEFAULT_DETECTOR
    per_marker = _check_per_marker(per_marker)
    H, W = image.shape[:2]
    x0, y0, x1, y1 = (0, 0, W, H) if roi is None else (int(v) for v in roi)
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, W), min(y1, H)
    if x1 <= x0 or y1 <= y0:
        raise ValueError(f"roi {roi!r} does not overlap the {W}x{H} image")
    return _candidate_region(image, det, x0, y0, x1, y1, per_marker)


class CandidateTracker:
    """Candidate blobs frame to frame, around the markers the pattern fit confirmed (Algorithm 1, step 9).

    `update` searches one window: the bounding box of the confirmed markers' predicted positions (last
    position plus last displacement), grown by `search_radius` (times 1 + frames since confirmed), the gate
    radius and `margin` times the box's own size (so that markers coming out of self-occlusion, which lie
    beside the confirmed ones, fall inside it); the full image when nothing was confirmed in the last
    `max_coast` frames, every `redetect_interval` frames while some marker is unconfirmed, or when asked
    (``full=True``: a second search of the last frame, whose window gave the fit no consensus). `confirm`
    takes the fit's choice for the frame.

    ``positions``, ``_age`` (frames since each marker was confirmed, 0: this frame) and ``n_frames`` mirror
    `MarkerTracker`'s, for the confirmed markers.
    """

    def __init__(
        self,
        detector: MarkerDetector | None = None,
        *,
        per_marker: int = DEFAULT_CANDIDATES_PER_MARKER,
        search_radius: float = 16.0,
        margin: float = 0.25,
        max_coast: int = 5,
        redetect_interval: int = 100,
    ) -> None:
        if not (math.isfinite(margin) and margin >= 0):
            raise ValueError(f"margin must be a non-negative number, got {margin!r}")
        self.detector = detector if detector is not None else _DEFAULT_DETECTOR
        self.per_marker = _check_per_marker(per_marker)
        self.search_radius, self.max_coast, self.redetect_interval = check_tracking_options(
            search_radius, max_coast, redetect_interval
        )
        self.margin = float(margin)
        self.reset()

    def reset(self) -> None:
        """Forget every confirmation; the next update searches the full image."""
        K = self.detector.n_markers
        self._last = np.full((K, 2), np.nan)
        self._velocity = np.zeros((K, 2))
        self._age = np.full(K, np.iinfo(np.int64).max // 2)
        self._since_full = 0
        self.last_full = True
        self.n_frames = 0
        self.n_full_searches = 0

    @property
    def positions(self) -> np.ndarray:
        """Last confirmed position of each marker (NaN if never confirmed)."""
        return self._last.copy()

    def _window(self, shape: tuple[int, ...]) -> tuple[int, int, int, int] | None:
        # Python floats over the K markers (a dozen numpy calls on K-vectors cost more), the same IEEE operations.
        max_coast = self.max_coast
        ages = self._age.tolist()
        live = [k for k, age in enumerate(ages) if age <= max_coast]
        if not live:
            return None
        if len(live) < len(ages) and self._since_full >= self.redetect_interval:
            return None
        last, velocity = self._last.tolist(), self._velocity.tolist()
        px, py, steps = [], [], 0
        for k in live:
            step = ages[k] + 1
            steps = max(steps, step)
            px.append(last[k][0] + velocity[k][0] * step)
            py.append(last[k][1] + velocity[k][1] * step)
        lx, ly, hx, hy = min(px), min(py), max(px), max(py)
        grow = self.search_radius * steps + self.detector.gate_radius + self.margin * max(hx - lx, hy - ly)
        H, W = shape[:2]
        x0, y0 = max(int(lx - grow), 0), max(int(ly - grow), 0)
        x1, y1 = min(math.ceil(hx + grow) + 1, W), min(math.ceil(hy + grow) + 1, H)
        if x1 <= x0 or y1 <= y0:
            return None
        return x0, y0, x1, y1

    def update(self, image: np.ndarray, *, full: bool = False) -> MarkerCandidates:
        """This frame's candidates: in the window around the confirmed markers, or the full image (``full``: the
        same frame again, searched whole; it does not count as a new frame)."""
        _check_image(image)
        window = None if full else self._window(image.shape)
        if window is None:
            H, W = image.shape[:2]
            window = (0, 0, W, H)
            self._since_full = 0
            self.n_full_searches += 1
            self.last_full = True
        else:
            self._since_full += 1
            self.last_full = False
        if not full:  # a second search of the same frame does not age the confirmations again
            self._age += 1
            self.n_frames += 1
        return _candidate_region(image, self.detector, *window, self.per_marker)

    def confirm(self, pixels: np.ndarray) -> None:
        """The markers the fit accepted in the frame of the last `update`: centroids (K, 2), NaN rows for the
        markers it did not take (unseen, or no candidate consistent with the pattern)."""
        pixels = np.asarray(pixels, dtype=float)
        if pixels.shape != self._last.shape:
            raise ValueError(f"pixels must have shape {self._last.shape}, got {pixels.shape}")
        ages, last, velocity = self._age.tolist(), self._last.tolist(), self._velocity.tolist()
        for k, (u, v) in enumerate(pixels.tolist()):  # K markers: Python floats, the same IEEE operations
            if math.isfinite(u):
                velocity[k] = [u - last[k][0], v - last[k][1]] if ages[k] == 1 else [0.0, 0.0]
                last[k] = [u, v]
                ages[k] = 0
        self._last, self._velocity = np.array(last), np.array(velocity)
        self._age = np.array(ages, np.int64)
