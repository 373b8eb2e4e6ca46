"""The fast detection paths against their references, bit for bit: the gates from the max and min channels
(`detection._gate_superset`, `_gate`, `gated_pixels`) against cv2's HSV of the whole region (on every colour and on
realistic frames), the candidate search (`candidates._candidate_region`: the components of the pixels' box, blobs
binned by key) and the trackers' Python-float windows and bookkeeping (`CandidateTracker`, `MarkerTracker`) against
the implementations they replaced, kept here verbatim, on realistic frames, edge cases and random states."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from pursuit_env.cameras.markers import MarkerPattern
from pursuit_env.cameras.models import OmnidirectionalCamera, PinholeCamera
from pursuit_env.cameras.scene import SceneConfig, SceneRenderer
from pursuit_env.vision import candidates, detection
from pursuit_env.vision.candidates import CandidateTracker, MarkerCandidates
from pursuit_env.vision.detection import _GATE_FACTOR, MarkerDetector, MarkerTracker, _weighted_median

PATTERN = MarkerPattern()

# --- the references ---------------------------------------------------------------------------------------------


def _reference_gated_pixels(
    roi: np.ndarray, detector: MarkerDetector
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    hsv_roi = cv2.cvtColor(roi, cv2.COLOR_BGR2HSV_FULL)
    nz = cv2.findNonZero(cv2.inRange(hsv_roi, (0, detector.min_saturation, detector.min_value), (255, 255, 255)))
    if nz is None:
        return None
    xy = nz.reshape(-1, 2)
    lin = xy[:, 1] * roi.shape[1] + xy[:, 0]
    return xy, lin, hsv_roi.reshape(-1, 3).take(lin, axis=0)


def _reference_candidate_region(
    image: np.ndarray, detector: MarkerDetector, x0: int, y0: int, x1: int, y1: int, per_marker: int
) -> MarkerCandidates:
    roi = image[y0:y1, x0:x1]
    gated = _reference_gated_pixels(roi, detector)
    if gated is None:
        return candidates._no_candidates()
    xy, lin, px = gated
    label = detector.hue_lut.take(px[:, 0])
    keep = label >= 0
    if not keep.all():
        xy, lin, px, label = xy[keep], lin[keep], px[keep], label[keep]
    if label.size == 0:
        return candidates._no_candidates()
    K = detector.n_markers
    w = px[:, 2].astype(np.float64)
    mask = np.zeros(roi.shape[:2], np.uint8)
    mask.reshape(-1)[lin] = 1
    n_comp, comp = cv2.connectedComponents(mask, connectivity=8, ltype=cv2.CV_32S)
    key = comp.reshape(-1).take(lin) * K + label
    table = np.zeros(n_comp * K, np.intp)
    table[key] = 1
    keys = np.flatnonzero(table)
    G = len(keys)
    table[keys] = np.arange(G)
    group = table.take(key)
    x = xy[:, 0] + float(x0)
    y = xy[:, 1] + float(y0)
    peak = np.zeros(G)
    np.maximum.at(peak, group, w)
    if detector.robust_seed:
        bright = w >= 0.5 * peak[group]
        sx = _weighted_median(group[bright], w[bright], x[bright], G)
        sy = _weighted_median(group[bright], w[bright], y[bright], G)
    else:
        core = w == peak[group]
        gc = group[core]
        n_core = np.bincount(gc, minlength=G)
        sx = np.bincount(gc, x[core], G) / n_core
        sy = np.bincount(gc, y[core], G) / n_core
    W = np.bincount(group, w, G)
    gate = np.minimum(_GATE_FACTOR * np.sqrt(W / (np.pi * peak)) + 1.5, detector.gate_radius)
    near = (x - sx[group]) ** 2 + (y - sy[group]) ** 2 <= gate[group] ** 2
    if not near.all():
        group, w, x, y = group[near], w[near], x[near], y[near]
        W = np.bincount(group, w, G)
    found = np.flatnonzero(W >= detector.min_weight)
    if found.size == 0:
        return candidates._no_candidates()
    Wf = W[found]
    px = np.column_stack((np.bincount(group, w * x, G)[found], np.bincount(group, w * y, G)[found])) / Wf[:, None]
    marker = keys[found] % K
    order = np.lexsort((-Wf, marker))
    marker, px, Wf = marker[order], px[order], Wf[order]
    radius = np.sqrt(Wf / (np.pi * peak[found][order]))
    if per_marker < len(marker):
        start = np.searchsorted(marker, marker, side="left")
        keep = np.arange(len(marker)) - start < per_marker
        marker, px, Wf, radius = marker[keep], px[keep], Wf[keep], radius[keep]
    return MarkerCandidates(marker, px, Wf, radius)


class _ReferenceTracker(CandidateTracker):
    """`CandidateTracker` with the numpy `_window` and `confirm` the Python-float ones replaced."""

    def _window(self, shape: tuple[int, ...]) -> tuple[int, int, int, int] | None:
        live = self._age <= self.max_coast
        if not live.any():
            return None
        if not live.all() and self._since_full >= self.redetect_interval:
            return None
        steps = self._age[live] + 1
        pred = self._last[live] + self._velocity[live] * steps[:, None]
        lo, hi = pred.min(axis=0), pred.max(axis=0)
        grow = self.search_radius * float(steps.max()) + self.detector.gate_radius + self.margin * float(
            np.max(hi - lo)
        )
        H, W = shape[:2]
        x0, y0 = max(int(lo[0] - grow), 0), max(int(lo[1] - grow), 0)
        x1, y1 = min(math.ceil(hi[0] + grow) + 1, W), min(math.ceil(hi[1] + grow) + 1, H)
        if x1 <= x0 or y1 <= y0:
            return None
        return x0, y0, x1, y1

    def confirm(self, pixels: np.ndarray) -> None:
        pixels = np.asarray(pixels, dtype=float)
        found = np.isfinite(pixels[:, 0])
        consecutive = found & (self._age == 1)
        self._velocity[consecutive] = pixels[consecutive] - self._last[consecutive]
        self._velocity[found & ~consecutive] = 0.0
        self._last[found] = pixels[found]
        self._age[found] = 0


class _ReferenceMarkerTracker(MarkerTracker):
    """`MarkerTracker` with the numpy `_window` the Python-float one replaced."""

    def _window(self, shape: tuple[int, ...]) -> tuple[int, int, int, int] | None:
        if self._all_fresh:
            pred = self._last + self._velocity
            grow = self.search_radius + self.detector.gate_radius
            (lx, ly), (hx, hy) = (pred.min(axis=0) - grow).tolist(), (pred.max(axis=0) + grow).tolist()
        else:
            live = self._age <= self.max_coast
            if not live.any():
                return None
            steps = self._age[live] + 1
            pred = self._last[live] + self._velocity[live] * steps[:, None]
            grow = (self.search_radius * steps + self.detector.gate_radius)[:, None]
            (lx, ly), (hx, hy) = np.min(pred - grow, axis=0).tolist(), np.max(pred + grow, axis=0).tolist()
        H, W = shape[:2]
        x0, y0 = max(int(lx), 0), max(int(ly), 0)
        x1, y1 = min(math.ceil(hx) + 1, W), min(math.ceil(hy) + 1, H)
        if x1 <= x0 or y1 <= y0:
            return None
        return x0, y0, x1, y1


# --- frames -----------------------------------------------------------------------------------------------------


def _scene_frames(camera: PinholeCamera | OmnidirectionalCamera, pattern: MarkerPattern, n: int, seed: int):
    """Realistic frames (texture, distractors, shading, blur) of an evader at random ranges and headings."""
    rng = np.random.default_rng(seed)
    renderer = SceneRenderer(camera, pattern, SceneConfig.realistic(), rng)
    omni = isinstance(camera, OmnidirectionalCamera)
    for _ in range(n):
        pose = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-math.pi, math.pi)])
        bearing = pose[2] + (rng.uniform(-math.pi, math.pi) if omni else rng.uniform(-0.4, 0.4))
        r = rng.uniform(0.8, 4.0)
        evader = pose[:2] + r * np.array([math.cos(bearing), math.sin(bearing)])
        yield renderer.render(pose, evader, rng.uniform(-math.pi, math.pi))


def _crowded_frame(rng: np.random.Generator) -> np.ndarray:
    """Black frame crowded with discs of the markers' colours and of other hues: overlapping blobs of several
    classes (one component, several blobs), many blobs per class, saturated and dim ones, stray off-palette hues."""
    img = np.zeros((120, 160, 3), np.uint8)
    colors = [*PATTERN.color_tuples, (255, 255, 255), (0, 128, 255), (40, 200, 90)]
    for _ in range(40):
        c = colors[rng.integers(len(colors))]
        scale = rng.choice([1.0, 1.0, 0.5, 0.1])
        centre = (int(rng.uniform(0, 160) * 256), int(rng.uniform(0, 120) * 256))
        cv2.circle(img, centre, int(rng.uniform(0.5, 6.0) * 256), tuple(int(v * scale) for v in c), -1, cv2.LINE_AA, 8)
    return img


def _windows(rng: np.random.Generator, H: int, W: int, n: int) -> list[tuple[int, int, int, int]]:
    """The full frame, windows at each border and corner, one-pixel rows / columns / pixels, and random ones."""
    out = [(0, 0, W, H), (0, 0, W // 3, H // 3), (W - 41, H - 37, W, H), (0, H // 2, 7, H), (W // 2, 0, W, 1),
           (W - 1, 0, W, H), (5, 5, 6, 6)]
    for _ in range(n):
        x0, y0 = int(rng.integers(0, W - 1)), int(rng.integers(0, H - 1))
        out.append((x0, y0, int(rng.integers(x0 + 1, W + 1)), int(rng.integers(y0 + 1, H + 1))))
    return out


def _assert_same(a: MarkerCandidates, b: MarkerCandidates) -> None:
    for u, v in zip(a, b, strict=True):
        assert u.dtype == v.dtype and u.shape == v.shape and u.tobytes() == v.tobytes()


# --- the gate ---------------------------------------------------------------------------------------------------


def _every_colour() -> np.ndarray:
    c = np.arange(1 << 24, dtype=np.uint32)
    return np.stack((c & 255, (c >> 8) & 255, c >> 16), axis=-1).astype(np.uint8).reshape(4096, 4096, 3)


def test_the_channel_prefilter_keeps_every_gated_colour() -> None:
    """All 2^24 BGR colours: `_gate_superset` passes every colour of cv2's HSV_FULL saturation >= 128 (the least
    `_SUPERSET_SATURATION` takes) and V >= min_value, and beside them only colours of max = 2 min (saturation 127)."""
    image = _every_colour()
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV_FULL)
    assert detection._SUPERSET_SATURATION == 128
    for min_value in (1, 2, 12, 13, 255):
        gated = cv2.inRange(hsv, (0, 128, min_value), (255, 255, 255)) > 0
        superset = detection._gate_superset(image, min_value) > 0
        assert not np.any(gated & ~superset)
        extra = image[superset & ~gated].astype(int)
        assert np.all(extra.max(axis=1) == 2 * extra.min(axis=1)) and np.all(hsv[superset & ~gated][:, 1] == 127)


@pytest.mark.parametrize(("min_saturation", "min_value"), [(128, 12), (255, 255), (200, 1), (90, 12)])
def test_gated_pixels_equal_the_whole_regions_hsv_on_every_colour(min_saturation: int, min_value: int) -> None:
    """`gated_pixels` and `_gate` (a superset, classified by `class_lut`) against the whole region's HSV."""
    image = _every_colour()[::4]  # a quarter of the colours, every B, G and R value in each row
    det = MarkerDetector(min_saturation=min_saturation, min_value=min_value)
    ref, fast = _reference_gated_pixels(image, det), detection.gated_pixels(image, det)
    for u, v in zip(ref, fast, strict=True):
        assert u.dtype == v.dtype and u.shape == v.shape and u.tobytes() == v.tobytes()
    mask, xy, lin, hsv = detection._gate(image, det)
    assert np.array_equal(np.flatnonzero(mask), lin)
    kept = det.class_lut[hsv[:, 0], hsv[:, 1]] >= 0
    ref_kept = det.class_lut[ref[2][:, 0], ref[2][:, 1]] >= 0
    assert np.array_equal(lin[kept], ref[1][ref_kept]) and np.all(hsv[:, 2] >= min_value)


def test_gated_pixels_equal_the_whole_regions_hsv_on_realistic_frames() -> None:
    rng = np.random.default_rng(1)
    dets = [MarkerDetector(), MarkerDetector(min_saturation=0), MarkerDetector(min_saturation=90, min_value=30),
            MarkerDetector(min_saturation=160, min_value=1)]
    frames = [*_scene_frames(PinholeCamera.default(), PATTERN, 3, 2), *_scene_frames(OmnidirectionalCamera(), PATTERN,
              3, 3), _crowded_frame(rng), np.zeros((20, 30, 3), np.uint8), np.full((9, 11, 3), 255, np.uint8)]
    for image in frames:
        H, W = image.shape[:2]
        for x0, y0, x1, y1 in _windows(rng, H, W, 8):
            roi = image[y0:y1, x0:x1]
            for det in dets:
                ref, fast = _reference_gated_pixels(roi, det), detection.gated_pixels(roi, det)
                assert (ref is None) == (fast is None)
                if ref is not None:
                    for u, v in zip(ref, fast, strict=True):
                        assert u.dtype == v.dtype and u.shape == v.shape and u.tobytes() == v.tobytes()


# --- the candidate search ---------------------------------------------------------------------------------------


def test_connected_components_of_an_even_aligned_box_are_the_regions() -> None:
    """What `_candidate_region` relies on: cv2's 8-connected labels of a mask's box from even offsets, numbering
    included, are the whole mask's (with cv2's threads and without)."""
    rng = np.random.default_rng(0)
    threads = cv2.getNumThreads()
    try:
        for n_threads in (threads, 1):
            cv2.setNumThreads(n_threads)
            for _ in range(400):
                h, w = (int(v) for v in rng.integers(1, 160, 2))
                mask = (rng.random((h, w)) < rng.choice([0.01, 0.05, 0.2, 0.5])).astype(np.uint8)
                for _ in range(int(rng.integers(0, 6))):
                    cv2.circle(mask, (int(rng.integers(0, w)), int(rng.integers(0, h))), int(rng.integers(1, 8)), 1, -1)
                ys, xs = np.nonzero(mask)
                if ys.size == 0:
                    continue
                n, labels = cv2.connectedComponents(mask, connectivity=8, ltype=cv2.CV_32S)
                bx, by = int(xs.min()) & ~1, int(ys.min()) & ~1
                box = (slice(by, int(ys.max()) + 1), slice(bx, int(xs.max()) + 1))
                n_box, labels_box = cv2.connectedComponents(mask[box], connectivity=8, ltype=cv2.CV_32S)
                assert n_box == n and np.array_equal(labels_box, labels[box])
    finally:
        cv2.setNumThreads(threads)


def test_candidate_region_equals_the_reference_on_realistic_frames() -> None:
    rng = np.random.default_rng(5)
    dets = [MarkerDetector.from_pattern(PATTERN), MarkerDetector(min_saturation=0)]
    for cam, seed in ((PinholeCamera.default(), 6), (OmnidirectionalCamera(), 7)):
        for image in _scene_frames(cam, PATTERN, 5, seed):
            H, W = image.shape[:2]
            for window in _windows(rng, H, W, 10):
                for det in dets:
                    for per_marker in (6, 1):
                        _assert_same(
                            candidates._candidate_region(image, det, *window, per_marker),
                            _reference_candidate_region(image, det, *window, per_marker),
                        )


def test_candidate_region_equals_the_reference_on_edge_cases() -> None:
    """Crowded blobs (multi-class components, many per class, off-palette hues, saturated and dim ones), the robust
    seed of a multi-target detector, black and white frames, windows at the borders and of one pixel."""
    rng = np.random.default_rng(8)
    ring = MarkerPattern(targets=3)
    dets = [MarkerDetector(), MarkerDetector(robust_seed=True), MarkerDetector(min_saturation=0, min_value=40),
            MarkerDetector(min_weight=1.0)]
    frames = [_crowded_frame(rng) for _ in range(6)]
    frames += [np.zeros((40, 50, 3), np.uint8), np.full((40, 50, 3), 255, np.uint8)]
    n_found = 0
    for image in frames:
        H, W = image.shape[:2]
        for window in _windows(rng, H, W, 12):
            for det in dets:
                for per_marker in (6, 2, 1):
                    fast = candidates._candidate_region(image, det, *window, per_marker)
                    _assert_same(fast, _reference_candidate_region(image, det, *window, per_marker))
                    n_found += fast.n
    ring_det = MarkerDetector.from_pattern(ring)
    assert ring_det.robust_seed
    for image in _scene_frames(PinholeCamera.default(), ring, 4, 9):
        H, W = image.shape[:2]
        for window in _windows(rng, H, W, 6):
            _assert_same(
                candidates._candidate_region(image, ring_det, *window, 6),
                _reference_candidate_region(image, ring_det, *window, 6),
            )
    assert n_found > 1000  # the crowd is found


@pytest.mark.parametrize("options", [{}, {"search_radius": 3.0, "margin": 0.0, "max_coast": 2, "redetect_interval": 4}])
def test_the_tracker_follows_the_reference_through_a_realistic_sequence(options: dict[str, float]) -> None:
    """Windows, candidates and state of `CandidateTracker` and of the numpy reference, frame by frame, through
    confirmations of every marker, of some (NaN rows), of none (coasting, then the full image), of markers off the
    image (an empty window) and second searches of a frame."""
    det = MarkerDetector.from_pattern(PATTERN)
    cam = PinholeCamera.default()
    renderer = SceneRenderer(cam, PATTERN, SceneConfig.realistic(), np.random.default_rng(10))
    fast, ref = CandidateTracker(det, **options), _ReferenceTracker(det, **options)
    rng = np.random.default_rng(11)
    t = np.arange(60) * 0.02
    n_windows = 0
    for i, ti in enumerate(t):
        image = renderer.render(np.array([0.1 * ti, 0.0, math.pi / 2 + 0.3 * math.sin(2 * ti)]),
                                np.array([0.3 * math.sin(ti), 2.2 + ti]), 1.3 * ti)
        window = fast._window(image.shape)
        assert window == ref._window(image.shape)
        n_windows += window is not None
        a, b = fast.update(image, full=i % 17 == 5), ref.update(image, full=i % 17 == 5)
        _assert_same(a, b)
        pixels = a.best_per_marker(det.n_markers)
        mode = i // 10 % 3
        if mode == 1:
            pixels[rng.random(det.n_markers) < 0.4] = np.nan
        elif mode == 2 and i % 10 < 7:
            pixels[:] = np.nan
        if i == 44:
            pixels[:] = 5000.0  # markers confirmed off the image: the next window is empty
        fast.confirm(pixels)
        ref.confirm(pixels)
        for name in ("_last", "_velocity", "_age"):
            u, v = getattr(fast, name), getattr(ref, name)
            assert u.dtype == v.dtype and u.tobytes() == v.tobytes()
        assert (fast._since_full, fast.n_full_searches, fast.last_full) == (ref._since_full, ref.n_full_searches,
                                                                           ref.last_full)
    assert 0 < fast.n_full_searches < len(t) and n_windows > len(t) // 2


@pytest.mark.parametrize("camera", [PinholeCamera.default(), OmnidirectionalCamera()])
def test_the_marker_tracker_follows_the_reference_through_a_realistic_sequence(camera) -> None:
    """`MarkerTracker`'s windows, centroids and state frame by frame against the numpy reference's, through a
    realistic sequence (markers lost and found again: the coasting windows) and frames with the evader out of view."""
    renderer = SceneRenderer(camera, PATTERN, SceneConfig.realistic(), np.random.default_rng(12))
    fast, ref = MarkerTracker(), _ReferenceMarkerTracker()
    t = np.arange(70) * 0.02
    fresh = coasting = 0
    for i, ti in enumerate(t):
        heading = math.pi / 2 + 0.4 * math.sin(2 * ti) + (math.pi if 40 <= i < 46 else 0.0)  # away: nothing in view
        image = renderer.render(np.array([0.1 * ti, 0.0, heading]), np.array([0.3 * math.sin(ti), 2.0 + ti]), 2.1 * ti)
        window = fast._window(image.shape)
        assert window == ref._window(image.shape)
        fresh += fast._all_fresh
        coasting += window is not None and not fast._all_fresh
        a, b = fast.update(image), ref.update(image)
        assert a.tobytes() == b.tobytes()
        for name in ("_last", "_velocity", "_age"):
            assert getattr(fast, name).tobytes() == getattr(ref, name).tobytes()
        assert (fast._since_full, fast.n_full_searches, fast._all_fresh) == (ref._since_full, ref.n_full_searches,
                                                                            ref._all_fresh)
    assert fresh > 0 and coasting > 0


def test_the_trackers_windows_equal_the_references_on_random_states() -> None:
    """Both trackers' windows against the numpy references' on random states: positions in and far off the image,
    fresh, coasting and lost markers, every option."""
    rng = np.random.default_rng(13)
    detectors = [MarkerDetector(colors=_hues(K)) for K in range(1, 12)]
    n_none = 0
    for _ in range(2000):
        det = detectors[int(rng.integers(len(detectors)))]
        K = det.n_markers
        options = {"search_radius": float(rng.uniform(0.5, 30)), "max_coast": int(rng.integers(0, 6))}
        margin = float(rng.choice([0.0, 0.25, 1.5]))
        trackers = [(MarkerTracker(det, **options), _ReferenceMarkerTracker(det, **options)),
                    (CandidateTracker(det, margin=margin, redetect_interval=3, **options),
                     _ReferenceTracker(det, margin=margin, redetect_interval=3, **options))]
        last = rng.uniform(-100, 740, (K, 2)) * rng.choice([1.0, 1.0, 20.0])
        velocity = rng.normal(0, 4, (K, 2)) * rng.choice([0.0, 1.0])
        age = rng.integers(0, 9, K) if rng.random() < 0.5 else np.zeros(K, np.int64)
        all_fresh, since_full = bool(not age.any() and rng.random() < 0.8), int(rng.integers(0, 6))
        for pair in trackers:
            for tracker in pair:
                tracker._last, tracker._velocity, tracker._age = last.copy(), velocity.copy(), age.astype(np.int64)
                tracker._all_fresh, tracker._since_full = all_fresh, since_full
            window = pair[0]._window((480, 640, 3))
            assert window == pair[1]._window((480, 640, 3))
            n_none += window is None
    assert 200 < n_none < 3000


def _hues(K: int) -> tuple[tuple[int, int, int], ...]:
    """K BGR colours of distinct hues (a detector of K markers)."""
    hsv = np.stack((np.arange(K) * 180 // max(K, 1), np.full(K, 255), np.full(K, 255)), axis=-1).astype(np.uint8)
    return tuple(tuple(int(c) for c in bgr) for bgr in cv2.cvtColor(hsv[:, None], cv2.COLOR_HSV2BGR)[:, 0])


def _reference_content_box(image: np.ndarray) -> tuple[int, int, int, int] | None:
    H, W = image.shape[:2]
    flat = np.ascontiguousarray(image).reshape(H, W * 3)
    rows = np.flatnonzero(flat.max(axis=1))
    if rows.size == 0:
        return None
    y0, y1 = int(rows[0]), int(rows[-1]) + 1
    cols = np.flatnonzero(flat[y0:y1].max(axis=0))
    return int(cols[0]) // 3, y0, int(cols[-1]) // 3 + 1, y1


def test_the_content_box_equals_the_reference() -> None:
    """`_content_box`'s lit-borders shortcut: black frames, single pixels (one channel) anywhere and on each border,
    sparse and lit frames, frames lit on all borders but one, strided views."""
    rng = np.random.default_rng(14)
    images = [np.zeros((30, 40, 3), np.uint8), np.full((30, 40, 3), 7, np.uint8), np.zeros((1, 1, 3), np.uint8)]
    for _ in range(300):
        H, W = (int(v) for v in rng.integers(1, 40, 2))
        image = np.zeros((H, W, 3), np.uint8)
        kind = rng.integers(4)
        if kind == 0:
            image[int(rng.integers(H)), int(rng.integers(W)), int(rng.integers(3))] = 1
        elif kind == 1:
            image[rng.random((H, W)) < 0.05] = 200
        else:
            image[:] = rng.integers(1, 256, (H, W, 3))
            if kind == 3:  # one border black
                side = rng.integers(4)
                image[(0, -1, slice(None), slice(None))[side], (slice(None), slice(None), 0, -1)[side]] = 0
        images += [image, image[:, ::2], image[1:-1, 1:]]
    for image in images:
        if image.size:
            assert detection._content_box(image) == _reference_content_box(image)
