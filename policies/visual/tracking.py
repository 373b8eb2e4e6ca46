"""The visual pursuer's per-frame tracking (Sec. 4, Algorithm 1 steps 4-7 and 9): measurement and status codes.

Each frame: the tracked marker centroids (``MarkerTracker``, step 9) -> 1D points (step 5) -> Algorithm 1's
degenerate case (the current view equal to I1 or I2, step 7) or the 1D trifocal tensor's estimate of the evader in
the reduced frame (Eqs. 24-29, step 6, without the markers whose discs overlap) -> a status code (``STATUS_*``).
An accepted estimate is fused by the ``EvaderFilter`` (``policies.visual.kalman``) in the pursuer's odometry frame,
which dead-reckons the pursuer's own commands (Eq. 3); the status then selects the control, Theorem 1 or a
fallback (``policies.visual.pursuer``).

With ``estimator="pattern"`` on images the markers are not identified by colour alone (a realistic scene has
distractors of the markers' colours, docs/realistic.md): the ``CandidateTracker`` gives every candidate blob of
every colour and the pattern fit identifies the markers by geometric consistency (``estimate_candidates``, a
RANSAC over identities, tracked from the last pose carried to the frame by odometry).

``TrackingMixin`` holds these methods of ``VisualPursuer``, which sets the attributes they read.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from policies.visual.kalman import EvaderFilter, FilterConfig, line_of_sight_covariance, odometry_process_noise
from policies.visual.sensor import OVERLAP_MARGIN_PX
from pursuit_env.cameras import Camera, MarkerPattern
from pursuit_env.cameras.body import SURFACE_TOLERANCE
from pursuit_env.game.kinematics import ddr_pose_after_floats
from pursuit_env.params import GameParams
from pursuit_env.vision.candidates import CandidateTracker, MarkerCandidates
from pursuit_env.vision.detection import MarkerTracker
from pursuit_env.vision.pattern_consensus import INLIER_GATE, TRACK_ALLOWANCE
from pursuit_env.vision.pattern_geometry import bearing_jacobian, marker_bearings
from pursuit_env.vision.trifocal import TrifocalEstimator

MAX_LATENCY_FRAMES = 10
"""The longest frame latency ``VisualPursuer(latency_frames="auto")`` follows (older frames count as this old)."""

ESTIMATORS: dict[str, tuple[str, bool]] = {
    "constrained": ("constrained", True),
    "constrained-linear": ("constrained", False),
    "svd": ("svd", False),
    "svd-refined": ("svd", True),
    "pattern": ("pattern", False),
}
"""Estimator names: the Eq. 26-constrained tensor with Gauss-Newton, without it (the default), the paper's plain
SVD tensor (Eqs. 24-28), the SVD tensor followed by Gauss-Newton, and "pattern": the pose fitted to whichever
markers are seen, given the known pattern (`pursuit_env.vision.pattern_pose`; no auxiliary views needed, so it
survives occlusion and several targets)."""

# Status codes of one frame (episode record "status"); what the pursuer does in each case.
STATUS_OK = 0  # estimate accepted: Theorem 1 on the filtered state
STATUS_DEGENERATE = 1  # Algorithm 1, step 7: E > threshold or C3 = C1/C2: drive straight (+Vp, +Vp)
STATUS_FEW_MARKERS = 2  # some markers, too few to estimate: Theorem 1 on (predicted range, measured bearing)
STATUS_OUT_OF_VIEW = 3  # no marker: rotate in place towards where the evader was last seen
STATUS_FAILED = 4  # estimator failed / non-finite: Theorem 1 on the filter prediction (else drive straight)
STATUS_REJECTED = 5  # estimate far outside the filter's gate: Theorem 1 on the filter prediction
STATUS_NO_FRAME = 6  # the frame did not arrive (dropped): Theorem 1 on the filter prediction (else drive straight)
STATUS_NAMES = {
    STATUS_OK: "ok",
    STATUS_DEGENERATE: "degenerate",
    STATUS_FEW_MARKERS: "few_markers",
    STATUS_OUT_OF_VIEW: "out_of_view",
    STATUS_FAILED: "failed",
    STATUS_REJECTED: "rejected",
    STATUS_NO_FRAME: "no_frame",
}


def _assigned_pixels(cands: MarkerCandidates, assignment: np.ndarray, n_markers: int) -> np.ndarray:
    """Centroids (K, 2) of the candidates the fit took for each marker, NaN for the markers it did not take."""
    out = np.full((n_markers, 2), np.nan)
    taken = assignment >= 0
    out[taken] = cands.pixels[assignment[taken]]
    return out


def _separated_blobs(cands: MarkerCandidates) -> np.ndarray:
    """Mask of the candidate blobs whose disc (effective radius) overlaps no other blob's, with the overlap
    margin of the markers' test (``sensor.OVERLAP_MARGIN_PX``)."""
    p = cands.pixels
    d2 = np.sum((p[:, None, :] - p[None, :, :]) ** 2, axis=-1)
    limit = cands.radius[:, None] + cands.radius[None, :] + OVERLAP_MARGIN_PX
    np.fill_diagonal(d2, np.inf)
    return np.all(d2 >= limit * limit, axis=1)


class TrackingMixin:
    """``VisualPursuer``'s per-frame methods: measurement, status, odometry and filter (Algorithm 1, steps 4-7, 9).

    Reads the attributes below (set by ``VisualPursuer.__init__`` and ``reset``; ``_aux_*`` by
    ``SensorMixin.initialize``) and ``SensorMixin``'s ``points_1d``, ``separated`` and ``bearing_std``; updates
    ``pose``, ``_last_seen`` and the filter.
    """

    camera: Camera
    pattern: MarkerPattern
    estimator: TrifocalEstimator
    tracker: MarkerTracker
    filter: EvaderFilter | None
    filter_config: FilterConfig | None
    params: GameParams
    dt: float
    pose: tuple[float, float, float]
    _sigma_b: float
    _last_seen: tuple[float, float] | None
    _aux_seen: np.ndarray
    _aux_filled: np.ndarray
    _aux_counts: np.ndarray

    # --- one frame: markers -> 1D points -> estimate -> status -------------------------------------

    def _measure(
        self, image: np.ndarray, features: np.ndarray | None = None
    ) -> tuple[int, tuple[float, float], float, np.ndarray, np.ndarray, int]:
        """Algorithm 1 steps 4-7 and 9 on one image: ``(status, raw, E, pixels, visible, n_visible)``, with the
        tracked marker centroids ``pixels`` (K, 2), the mask of the ``visible`` ones, the estimator's reduced
        state ``raw`` if it accepted one (NaN otherwise) and its transfer error ``E``. With ``features`` (the
        exact point projections of the "paper" sensing) they stand in for the detected centroids. The pattern
        estimator on images takes the robust path (``_measure_candidates``)."""
        if features is None and self.estimator.method == "pattern":
            return self._measure_candidates(image)
        pixels = self.tracker.update(image) if features is None else np.asarray(features, dtype=float)
        w = self.points_1d(pixels)
        visible = np.isfinite(w[:, 0])
        n_visible = int(np.count_nonzero(visible))
        nan2 = (math.nan, math.nan)
        raw: tuple[float, float] = nan2
        E = math.nan
        min_points = self.estimator.min_points
        if not self.estimator.initialized:  # the auxiliary views showed too few markers: bearings only
            status = STATUS_FEW_MARKERS if n_visible > 0 else STATUS_OUT_OF_VIEW
        elif n_visible >= min_points and self.estimator.method != "pattern" and self.coincides_with_auxiliary_view(w):
            status = STATUS_DEGENERATE
        elif n_visible >= min_points:
            res = self._estimate(pixels, w, visible, n_visible)
            E = res.transfer_error
            if res.ok and res.degenerate:
                status = STATUS_DEGENERATE if self.estimator.method == "svd" else STATUS_OK
            elif res.ok:
                status = STATUS_OK
            elif res.degenerate:
                status = STATUS_DEGENERATE
            else:
                status = STATUS_FAILED
            if res.ok:
                raw = (res.x, res.y + self.camera.mount_offset)
        elif n_visible > 0:
            status = STATUS_FEW_MARKERS
        else:
            status = STATUS_OUT_OF_VIEW
        return status, raw, E, pixels, visible, n_visible

    def coincides_with_auxiliary_view(self, w: np.ndarray) -> bool:
        """Algorithm 1's degenerate case, tested directly: the current 1D points (K, 2) equal those of I1
        or I2 (mean bearing difference below twice the bearing noise). Both estimators' linear steps are
        singular there (for the constrained one, w = v zeroes the cos(phi3) column of Eq. 26's system)."""
        t = np.arctan2(w[:, 0], w[:, 1])
        seen = np.isfinite(t)
        if seen.all():  # the common case: the per-view masks and counts of initialize
            ok, n = self._aux_seen, self._aux_counts
        else:
            ok = self._aux_seen & seen
            n = ok.sum(axis=1)
        mean = np.abs(np.where(ok, t - self._aux_filled, 0.0)).sum(axis=1) / np.maximum(n, 1)
        enough = n >= self.estimator.min_points
        if not enough.any():
            return False
        return bool(mean[enough].min() < 2.0 * self.bearing_std)

    def _estimate(self, pixels: np.ndarray, w: np.ndarray, visible: np.ndarray, n_visible: int) -> Any:
        pred = self._predicted_state()
        hint = None if pred is None else math.hypot(pred[0], pred[1])
        return self.estimate_frame(pixels, hint, w=w, n_visible=n_visible)

    def estimate_frame(
        self, pixels: np.ndarray, range_hint: float | None = None, *, w: np.ndarray | None = None, n_visible: int = -1
    ) -> Any:
        """One frame's trifocal ``EstimateResult`` (camera frame) from marker centroids (K, 2), without the
        markers whose discs overlap if enough remain; the range of the overlap test is ``range_hint``,
        else that of a first estimate with all markers."""
        if w is None:
            w = self.points_1d(pixels)
        if n_visible < 0:
            n_visible = int(np.count_nonzero(np.isfinite(w[:, 0])))
        first = None
        if range_hint is None:
            first = self.estimator.estimate(w)
            if not first.ok:
                return first
            range_hint = math.hypot(first.x, first.y)
        keep = self.separated(pixels, range_hint)
        n_keep = int(np.count_nonzero(keep))
        if n_keep == n_visible:
            return first if first is not None else self.estimator.estimate(w)
        if n_keep >= self.estimator.min_points:
            return self.estimator.estimate(np.where(keep[:, None], w, np.nan))
        return first if first is not None else self.estimator.estimate(w)

    # --- the pattern estimator among distractors: candidates -> RANSAC over identities -> status ---------

    def _candidate_tracker(self) -> CandidateTracker:
        """The ``CandidateTracker`` of the pattern path, in place of the ``MarkerTracker`` (made on first use and
        whenever the detector changes: a world with another pattern)."""
        tracker = self.tracker
        if not isinstance(tracker, CandidateTracker) or tracker.detector is not self.detector:
            tracker = CandidateTracker(self.detector)
            self.tracker = tracker  # type: ignore[assignment]
        return tracker

    def _measure_candidates(
        self, image: np.ndarray
    ) -> tuple[int, tuple[float, float], float, np.ndarray, np.ndarray, int]:
        """`_measure` for the pattern estimator on an image: the candidates in the tracker's window, fitted from
        the prior (the last pose carried here by odometry); where no consensus comes out of the window, the full
        image is searched and the hypotheses run. ``pixels`` are the markers the fit took (or, without a fit,
        the candidates nearest the prior's predicted bearings, else each colour's heaviest blob)."""
        tracker = self._candidate_tracker()
        if tracker.n_frames == 0:  # a new episode (reset resets the tracker): no track to carry
            self._pattern_track: tuple[float, float, float] | None = None
            self._occluding = self._body_occludes()
        cands = tracker.update(image)
        prior = self._pattern_prior()
        res = self.estimate_candidates(cands, prior)
        if not res.ok and not tracker.last_full:
            cands = tracker.update(image, full=True)
            res = self.estimate_candidates(cands, prior)
        K = self.detector.n_markers
        nan2 = (math.nan, math.nan)
        if res.ok:
            pixels = _assigned_pixels(cands, self.estimator.last_fit.assignment, K)
            tracker.confirm(pixels)
            raw = (res.x, res.y + self.camera.mount_offset)
            pose = self._capture_pose()
            ox, oy = self._to_odometry(raw, pose)
            self._pattern_track = (ox, oy, res.phi3 + pose[2] - 0.5 * math.pi)  # psi: the body heading, camera frame
            return STATUS_OK, raw, res.transfer_error, pixels, np.isfinite(pixels[:, 0]), res.n_points
        n_colours = len(np.unique(cands.marker))
        if n_colours >= self.estimator.min_points:
            pixels = cands.best_per_marker(K)
            visible = np.isfinite(pixels[:, 0])
            return STATUS_FAILED, nan2, math.nan, pixels, visible, int(np.count_nonzero(visible))
        pixels = self._near_prior(cands, prior) if prior is not None else cands.best_per_marker(K)
        visible = np.isfinite(pixels[:, 0])
        n_visible = int(np.count_nonzero(visible))
        return STATUS_FEW_MARKERS if n_visible else STATUS_OUT_OF_VIEW, nan2, math.nan, pixels, visible, n_visible

    def _pattern_prior(self) -> np.ndarray | None:
        """The last accepted pattern pose (odometry frame) in the camera frame of the frame in hand, (x, y, psi);
        None before the first fit of the episode."""
        track = getattr(self, "_pattern_track", None)
        if track is None:
            return None
        xp, yp, th = self._capture_pose()
        dx, dy = track[0] - xp, track[1] - yp
        s, c = math.sin(th), math.cos(th)
        return np.array([dx * s - dy * c, dx * c + dy * s - self.camera.mount_offset, track[2] - th + 0.5 * math.pi])

    def _near_prior(self, cands: MarkerCandidates, prior: np.ndarray) -> np.ndarray:
        """Per marker, the candidate nearest in bearing to the prior's prediction within the tracking gate (K, 2),
        NaN for none: what a frame with too few colours for a fit shows of the evader."""
        K = self.detector.n_markers
        out = np.full((K, 2), np.nan)
        if cands.n == 0:
            return out
        t = self._bearings(cands.pixels)
        pred = marker_bearings(prior, self.estimator.markers_xy[cands.marker])
        r = np.abs((t - pred + math.pi) % (2.0 * math.pi) - math.pi)
        gate = INLIER_GATE * self.estimator.bearing_std + TRACK_ALLOWANCE
        for k in np.unique(cands.marker[r < gate]):
            j = np.flatnonzero(cands.marker == k)
            out[k] = cands.pixels[j[np.argmin(r[j])]]
        return out

    def estimate_candidates(self, cands: MarkerCandidates, prior: np.ndarray | None = None) -> Any:
        """The pattern fit's ``EstimateResult`` (camera frame) from one frame's ``MarkerCandidates``, tracked from
        ``prior`` (x, y, psi) when given: ``PatternPoseEstimator.estimate_candidates`` on the candidates' bearings,
        checked against their elevations (the markers' heights are known) and, where the world hides markers, the
        body's self-occlusion; the blobs whose discs overlap another's (biased centroids) identify their markers
        but are left out of the final fit while enough others remain. ``estimator.last_fit.assignment`` indexes
        ``cands``."""
        est = self.estimator
        t, elevation = self._bearings_elevations(cands.pixels)
        heights = self._marker_heights()
        visible = self._visible_markers if getattr(self, "_occluding", True) else None
        return est.estimate_candidates(
            cands.marker, t, prior, weight=cands.weight, elevations=elevation, markers_z=heights, visible=visible,
            biased=~_separated_blobs(cands), track=False, check=False,
        )

    def _marker_heights(self) -> np.ndarray:
        """The markers' heights over the camera (K,) (m), cached for the pattern and camera in hand."""
        cached = getattr(self, "_heights_cache", None)
        if cached is not None and cached[0] is self.pattern and cached[1] is self.camera:
            return cached[2]
        heights = self.pattern.body_points[:, 2] - self.camera.height_above_ground
        self._heights_cache = (self.pattern, self.camera, heights)
        return heights

    def _visible_markers(self, state: np.ndarray) -> np.ndarray:
        """Markers (K,) the evader's body leaves in view of the camera for a pattern pose (x, y, psi) in the camera
        frame: Sec. 5's self-occlusion by the world's rules (``pursuit_env.cameras.body``), i.e.
        ``MarkerPattern.visible_markers`` (tested), cheaply for the single target. (Counting faces a little past
        edge-on as seen, against the fitted heading's error, let more distractors in: measured.)"""
        x, y, psi = (float(v) for v in state)
        s, c = math.sin(psi), math.cos(psi)
        cx, cy = -x * s + y * c, -x * c - y * s  # the camera in the body frame
        faces = self._side_faces()
        if faces is None:  # several solids (copies of the target, the hub): the line of sight matters too
            return self.pattern.surface.visible_from(np.array([cx, cy, self.camera.height_above_ground]))
        normals, on_face = faces
        shown = _facing_markers(self._marker_faces(), cx, cy)
        if shown is not None:
            return shown
        return (on_face & ((np.array((cx, cy)) - self.pattern.body_points[:, :2]) @ normals.T > 0.0)).any(axis=1)

    def _marker_faces(self) -> list[tuple[float, float, list[list[float]]]]:
        """Per marker its top-view body point and the normals of the side faces it lies on, as Python floats
        (`_facing_markers`; made and cached with ``_side_faces``, which must have returned faces)."""
        return self._faces_cache[2]

    def _side_faces(self) -> tuple[np.ndarray, np.ndarray] | None:
        """For a body of one convex prism (the single target), the outward normals (F, 2) of its side faces and
        which faces each marker lies on (K, F): a face turned towards the camera shows its markers, and for a
        convex body that alone decides (``pursuit_env.cameras.body``, rule (a)); None for several solids."""
        cached = getattr(self, "_faces_cache", None)
        if cached is not None and cached[0] is self.pattern:
            return cached[1]
        solids = self.pattern.body_solids_local
        faces, floats = None, None
        if len(solids) == 1:
            V = np.asarray(solids[0].polygon, dtype=float)
            e = np.roll(V, -1, axis=0) - V  # edge i: vertex i -> i + 1, counter-clockwise
            normals = np.column_stack((e[:, 1], -e[:, 0])) / np.linalg.norm(e, axis=1)[:, None]
            offset = np.einsum("pfd,fd->pf", self.pattern.body_points[:, None, :2] - V[None], normals)
            faces = (normals, np.abs(offset) < SURFACE_TOLERANCE)
            rows = normals.tolist()
            floats = [
                (bx, by, [rows[f] for f in np.flatnonzero(on).tolist()])
                for (bx, by), on in zip(self.pattern.body_points[:, :2].tolist(), faces[1], strict=True)
            ]
        self._faces_cache = (self.pattern, faces, floats)
        return faces

    def _body_occludes(self) -> bool:
        """Whether this world's evader hides its own markers, read off Algorithm 1's auxiliary views: from C1 and
        C2, straight in front of the evader (``aux_camera_pose``), the body hides its back face; a marker of it
        seen there at the bearing it projects to says the world draws hidden markers (the ideal sensing), and
        the visibility test is then off. A distractor of a hidden marker's colour would lie elsewhere."""
        aux = getattr(self, "aux_bearings", None)
        if aux is None:
            return True
        gate = INLIER_GATE * self.estimator.bearing_std
        for row, d in zip(aux, (self.d_e + self.d_i, self.d_e), strict=True):
            state = np.array([0.0, d, -0.5 * math.pi])
            pred = marker_bearings(state, self.estimator.markers_xy)
            close = np.abs((row - pred + math.pi) % (2.0 * math.pi) - math.pi) < gate  # NaN: False
            if np.any(close & ~self._visible_markers(state)):
                return False
        return True

    def _bearings_elevations(self, pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bearings (as ``_bearings``) and elevations above the camera's horizontal plane (rad) of pixels (M, 2):
        from the undistorted normalized coordinates (conventional) or the image radius (omnidirectional, the
        unified model's cos e / (sin e + xi) inverted)."""
        cam = self.camera
        if self.conventional:
            xy = cam.pixel_to_normalized(pixels)  # undistorted once for both (as ``undistorted`` does)
            fx, u0 = self.intrinsics
            t = np.arctan((cam.u0 + cam.fx * xy[:, 0] - u0) / fx)
            return t, np.arctan2(xy[:, 1], np.hypot(xy[:, 0], 1.0))
        t = cam.pixel_to_bearing(pixels)
        r = np.hypot(pixels[:, 0] - cam.u0, pixels[:, 1] - cam.v0) / cam.gamma
        return t, np.arccos(np.clip(r * cam.xi / np.sqrt(1.0 + r * r), -1.0, 1.0)) - np.arctan(r)

    # --- odometry and filter ------------------------------------------------------------------------
    # Latency (docs/filter.md): a frame delivered ``latency_frames`` steps after its capture is fused as a measurement
    # of the evader then, mapped through the pose of that time (``_poses``: the last latency_frames + 1 poses), so
    # the filter runs that many steps behind; the law gets its prediction to now, in the current reduced frame.
    latency_frames: int
    _poses: deque[tuple[float, float, float]]

    def reset(self, params: GameParams, rng: np.random.Generator, dt: float) -> None:
        super().reset(params, rng, dt)  # type: ignore[misc]
        longest = MAX_LATENCY_FRAMES if getattr(self, "auto_latency", False) else self.latency_frames
        self._poses = deque(maxlen=longest + 1)

    def _capture_pose(self) -> tuple[float, float, float]:
        """Odometry pose at the capture of the frame in hand, ``latency_frames`` steps ago (at an episode's start
        the oldest pose kept: the world repeats its first frame for the frames before it)."""
        k = self.latency_frames
        if k == 0 or not self._poses:
            return self.pose
        return self._poses[-1 - k] if len(self._poses) > k else self._poses[0]

    def _to_odometry(
        self, q: np.ndarray | tuple[float, float], pose: tuple[float, float, float] | None = None
    ) -> tuple[float, float]:
        xp, yp, th = self.pose if pose is None else pose
        s, c = math.sin(th), math.cos(th)
        return xp + q[0] * s + q[1] * c, yp - q[0] * c + q[1] * s

    def _to_reduced(self, p: tuple[float, float] | np.ndarray) -> tuple[float, float]:
        xp, yp, th = self.pose
        dx, dy = p[0] - xp, p[1] - yp
        s, c = math.sin(th), math.cos(th)
        return dx * s - dy * c, dx * c + dy * s

    def _measurement_cov(
        self, q: tuple[float, float], pose: tuple[float, float, float] | None = None
    ) -> tuple[float, float, float, float]:
        """Row-major 2x2 odometry-frame covariance of the estimate q (reduced frame at ``pose``, default the
        current one): along / across the line of sight, ``FilterConfig``'s stds, or with ``fit_covariance`` the
        pattern fit's own (``_pattern_fit_covariance``) scaled by the same gains."""
        cfg = self.filter_config
        th = self.pose[2] if pose is None else pose[2]
        s, c = math.sin(th), math.cos(th)
        if cfg.fit_covariance and self.estimator.method == "pattern":
            cam = self._pattern_fit_covariance(q)
            if cam is not None:
                return _gained_to_odometry(cam, q, cfg.range_gain, cfg.bearing_gain, s, c)
        r = max(math.hypot(q[0], q[1]), 1e-6)
        sb = self._sigma_b
        sigma_r = cfg.range_gain * sb * r * r / self.pattern.scale
        sigma_t = cfg.bearing_gain * sb * r
        return line_of_sight_covariance((q[0] * s + q[1] * c) / r, (q[1] * s - q[0] * c) / r, sigma_r, sigma_t)

    def _pattern_fit_covariance(self, q: tuple[float, float]) -> np.ndarray | None:
        """Camera-frame covariance (2, 2) of the pattern fit's (x, y), sigma_b^2 [(J^T J)^-1]_xy with J the bearing
        Jacobian (N, 3) in (x, y, psi) (``pattern_pose``) over the markers the fit took (``last_fit.assignment``;
        for the plain fit, this frame's tracked markers less the overlapping ones, as ``estimate_frame`` drops
        them); psi marginalized. None (the trifocal model then) when the fit in hand is not the estimate q, the
        markers are not known (point features: no tracking) or J is singular."""
        est = self.estimator
        fit = getattr(est, "last_fit", None)
        if fit is not None and fit.ok and self._is_estimate(fit.state, q):
            state, seen = np.asarray(fit.state, dtype=float), np.asarray(fit.assignment) >= 0
        else:
            state = getattr(est, "_last", None)  # the plain fit's pose (PatternPoseEstimator.estimate)
            fresh = getattr(self.tracker, "_age", None)
            if not self._is_estimate(state, q) or fresh is None or self.tracker.n_frames == 0:
                return None
            state = np.asarray(state, dtype=float)
            pixels = np.where((fresh == 0)[:, None], self.tracker.positions, np.nan)
            seen = np.isfinite(pixels[:, 0])
            keep = self.separated(pixels, math.hypot(state[0], state[1]))
            if np.count_nonzero(keep) >= est.min_points:
                seen = keep
        markers = est.markers_xy
        if len(seen) != len(markers) or np.count_nonzero(seen) < est.min_points:
            return None
        J = bearing_jacobian(state, markers[seen])
        H = J.T @ J
        if not all(map(math.isfinite, H.flat)) or _ill_conditioned(H):
            return None
        return self._sigma_b**2 * np.linalg.inv(H)[:2, :2]

    def _is_estimate(self, state: Any, q: tuple[float, float]) -> bool:
        """Whether the pattern pose ``state`` (x, y, psi; camera frame) is the one behind the estimate q."""
        if state is None or len(state) != 3:
            return False
        return abs(state[0] - q[0]) <= 1e-9 and abs(state[1] + self.camera.mount_offset - q[1]) <= 1e-9

    def _filter_now(self) -> tuple[float, float]:
        """The filter's position predicted to now (it runs ``latency_frames`` steps behind)."""
        f = self.filter
        if self.latency_frames == 0:
            return f.position
        return f.predicted_position(self.latency_frames * self.dt)

    def _predicted_state(self) -> tuple[float, float] | None:
        """Current reduced state predicted from the filter (or the last sighting) by odometry; None if never seen."""
        if self.filter is not None and self.filter.initialized:
            return self._to_reduced(self._filter_now())
        if self._last_seen is not None:
            return self._to_reduced(self._last_seen)
        return None

    def _fuse(self, status: int, raw: tuple[float, float]) -> tuple[int, tuple[float, float] | None]:
        """``(status, q)``: for an accepted estimate ``raw`` (STATUS_OK), the state the law uses, the filtered one
        (STATUS_REJECTED if ``raw`` fell outside the filter's gate) or ``raw`` itself without a filter (moved to
        the current reduced frame with latency); q None for any other status. ``raw`` is in the reduced frame
        of the capture, ``latency_frames`` steps ago, and is fused as a measurement of the evader then."""
        q: tuple[float, float] | None = None
        if status == STATUS_OK:
            q = raw
            pose = self._capture_pose()
            z = self._to_odometry(raw, pose)
            if self.filter is not None:
                R = self._measurement_cov(raw, pose)
                f = self.filter
                if not f.initialized or f.rejections >= self.filter_config.max_rejections:
                    f.start(z, R, self.params.v_evader)
                elif not f.update(z, R):
                    status = STATUS_REJECTED
                q = self._to_reduced(self._filter_now())
            elif self.latency_frames:
                q = self._to_reduced(z)
            self._last_seen = z
        return status, q

    def _advance(self, u1: float, u2: float) -> None:
        """Odometry and the filter's prediction to the next frame from wheel speeds (Eq. 3): the encoders'
        reading when the world gives one, else the pursuer's own command. With ``FilterConfig``'s odometry terms
        the expected slip is removed from the readings and the dead reckoning's error grows the filter's
        position noise (``odometry_process_noise``: measurements then pull a drifted estimate back)."""
        cfg = self.filter_config
        if cfg is not None and cfg.slip_bias:
            k = cfg.slip_correction
            u1, u2 = u1 * k, u2 * k
        nu, omega = 0.5 * (u1 + u2), (u2 - u1) / (2.0 * self.params.b)
        keep = self.latency_frames or getattr(self, "auto_latency", False)
        if keep and not self._poses:
            self._poses.append(self.pose)
        self.pose = ddr_pose_after_floats(*self.pose, nu, omega, self.dt)
        if keep:
            self._poses.append(self.pose)
        if self.filter is not None:
            self.filter.predict(self.dt)
            rel_var = cfg.odometry_variance
            if rel_var > 0.0 and self.filter.initialized:
                xp, yp, th = self.pose
                px, py = self.filter.position
                Q = odometry_process_noise(u1, u2, self.dt, self.params.b, th, px - xp, py - yp, rel_var)
                self.filter.add_position_noise(Q)


def _facing_markers(faces: list[tuple[float, float, list[list[float]]]], cx: float, cy: float) -> np.ndarray | None:
    """Whether each marker lies on a side face turned towards a camera at (cx, cy) (body frame), on Python floats;
    None where a face is within rounding of edge-on, whose sign the array form's matrix product (possibly fused
    multiply-adds) decides: the caller falls back to it, so the result is always the array form's."""
    out = []
    for bx, by, normals in faces:
        dx, dy = cx - bx, cy - by
        seen = False
        for nx, ny in normals:
            a, b = dx * nx, dy * ny
            v = a + b
            if abs(v) <= 1e-12 * (abs(a) + abs(b)):
                return None
            if v > 0.0:
                seen = True
        out.append(seen)
    return np.array(out, dtype=bool)


def _ill_conditioned(H: np.ndarray) -> bool:
    """``np.linalg.cond(H) > 1e12`` for a finite Gram matrix H = J^T J (3, 3). The SVD is skipped where
    trace^3 / (4 det), which bounds a positive semi-definite matrix's condition number (lambda_max <= trace,
    lambda_min >= 4 det / trace^2), is below 1e10: rounding moves neither that far."""
    (a, b, c), (d, e, f), (g, h, i) = H.tolist()
    trace = a + e + i
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if det > 0.0 and trace**3 < 4e10 * det:
        return False
    return bool(np.linalg.cond(H) > 1e12)


def _gained_to_odometry(
    cov: np.ndarray, q: tuple[float, float], range_gain: float, bearing_gain: float, s: float, c: float
) -> tuple[float, float, float, float]:
    """Camera-frame covariance (2, 2) of the estimate q with its radial / lateral stds scaled by the gains,
    rotated to the odometry frame of a pose with heading sin ``s``, cos ``c`` (row-major 2x2)."""
    r = max(math.hypot(q[0], q[1]), 1e-6)
    ux, uy = q[0] / r, q[1] / r  # n = (-uy, ux)
    # L diag(gains) L^T, L = [u n]
    txy = range_gain * (ux * uy) + bearing_gain * (-uy * ux)
    T = np.array(
        [
            [range_gain * (ux * ux) + bearing_gain * (uy * uy), txy],
            [range_gain * (uy * ux) + bearing_gain * (ux * -uy), range_gain * (uy * uy) + bearing_gain * (ux * ux)],
        ]
    )
    M = np.array([[s, c], [-c, s]])  # reduced (x right, y forward) -> odometry, as _to_odometry
    MT = M @ T
    (r00, r01), (r10, r11) = (MT @ cov @ MT.T).tolist()
    off = 0.5 * (r01 + r10)
    return r00, off, off, r11
